"""Vehicle parameters (wheelbase, CG height, brake and drive shares, axle, tyre rate, centre
line, brake location) for anti-geometry, Ackermann and ride rate, and their TOML file."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from macpherson.description.tolerances import (
    nearest,
    not_utf8_message,
    read_toml_text,
    refuse_unknown_keys,
)
from macpherson.exceptions import ModelError

__all__ = ["Vehicle", "load_vehicle"]


@dataclass(frozen=True)
class Vehicle:
    """Vehicle parameters for anti-geometry, Ackermann and ride rate (SI).

    Attributes:
        wheelbase, cg_height: [m].
        brake_front: Share of the braking force on the front axle (0..1).
        drive_front: Share of the drive force on the front axle (0..1).
        axle: ``"front"`` or ``"rear"``: which axle this suspension is.
        tyre_rate: Vertical tyre rate [N/m].
        centreline_y: Lateral position of the vehicle centre line [m] (roll centre, track).
        outboard_brakes: Brake torque reacted by the knuckle (at the contact patch) or, if
            false, by the body (at the wheel centre).
    """

    wheelbase: float = 2.7
    cg_height: float = 0.55
    brake_front: float = 0.7
    drive_front: float = 1.0
    axle: str = "front"
    tyre_rate: float = 250e3
    centreline_y: float = 0.0
    outboard_brakes: bool = True
    path: str = "<defaults>"


def load_vehicle(path: str | Path | None) -> Vehicle:
    """Read a vehicle parameter file (TOML, engineering units: ``wheelbase_mm``,
    ``cg_height_mm``, ``brake_front``, ``drive_front``, ``axle``, ``tyre_rate_N_per_mm``,
    ``centreline_y_mm``, ``outboard_brakes``); ``None`` gives the defaults.

    Raises:
        ModelError: one line naming the file: unreadable, not UTF-8, not TOML, an unknown
            (misspelled) key, or a value of the wrong type or outside its range.
    """
    if path is None:
        return Vehicle()
    p = Path(path)
    try:
        d = tomllib.loads(read_toml_text(p))
    except UnicodeDecodeError as exc:
        raise ModelError(f"{p}: {not_utf8_message(exc)}") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ModelError(f"{p}: cannot read the vehicle file ({exc})") from None
    numbers = (  # key, attribute, factor to SI, valid range in file units
        ("wheelbase_mm", "wheelbase", 1e-3, "> 0", lambda x: x > 0),
        ("cg_height_mm", "cg_height", 1e-3, "> 0", lambda x: x > 0),
        ("tyre_rate_N_per_mm", "tyre_rate", 1e3, "> 0", lambda x: x > 0),
        ("centreline_y_mm", "centreline_y", 1e-3, "any finite number", lambda x: True),
        ("brake_front", "brake_front", 1.0, "between 0 and 1", lambda x: 0 <= x <= 1),
        ("drive_front", "drive_front", 1.0, "between 0 and 1", lambda x: 0 <= x <= 1),
    )
    valid = [k[0] for k in numbers] + ["axle", "outboard_brakes"]

    def fail(msg: str) -> ModelError:
        return ModelError(f"{p}: {msg}")

    refuse_unknown_keys(d, valid, "the vehicle file", fail)
    vals = {}
    for key, attr, f, rng, ok in numbers:
        if key in d:
            x = d[key]
            number = isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            if not number:
                raise fail(f"{key} = {x!r} is not a number (valid: {rng})")
            if not ok(x):
                if rng.startswith(">"):
                    raise fail(f"{key} = {x!r} must be positive (valid: {rng})")
                raise fail(f"{key} = {x!r} must be {rng}")
            vals[attr] = float(x) * f
    if "axle" in d:
        if d["axle"] not in ("front", "rear"):
            hint = nearest(d["axle"], ("front", "rear")) if isinstance(d["axle"], str) else ""
            raise fail(f"axle = {d['axle']!r}{hint} must be 'front' or 'rear'")
        vals["axle"] = d["axle"]
    if "outboard_brakes" in d:
        if not isinstance(d["outboard_brakes"], bool):
            raise fail(f"outboard_brakes = {d['outboard_brakes']!r} must be true or false")
        vals["outboard_brakes"] = d["outboard_brakes"]
    return replace(Vehicle(), path=str(p), **vals)
