"""The axle file (TOML, mm, vehicle axes): two corners, the body fixed, an anti-roll bar.

```toml
name = "macpherson_axle"
corner = "macpherson.hardpoints.toml"   # one corner (a table or a URDF), mirrored about the
                                        # vehicle centre line (y = centreline_y_mm, default 0)
# or two separate descriptions (URDF or hardpoint tables):
# left = "left.urdf"
# right = "right.urdf"
vehicle = "macpherson.vehicle.toml"     # optional: wheelbase, centre line (description/vehicle.py)
tolerances = "macpherson.tolerances.toml"  # optional: the corner's tolerance file (both sides)
side_correlation = 0.0                  # optional: left/right correlation of the tolerances, [0, 1)

[anti_roll_bar]                         # optional; the right side's points, the left mirrored
note = "example bar, not from the paper"
link = "lower_arm"                      # the corner's link carrying the drop link's lower end
attachment = [1080.0, 560.0, -10.0]     # drop link's lower end on that link (design)
arm_end = [1180.0, 540.0, 120.0]        # drop link's upper end = the bar arm's end (design)
pivot = [1180.0, 400.0, 10.0]           # a point of the bar axis (its bushing); axis along y
torsion_rate_Nm_per_deg = 20.0          # or: diameter_mm, shear_modulus_GPa, active_length_mm
```

Paths are relative to the axle file, or bundled names. A mirrored ``corner`` and the bar's
left side are mirrored about the vehicle centre plane ``y = c`` (``centreline_y_mm`` of the
vehicle file, default 0): points ``y -> 2c - y``, directions ``y -> -y``. The axle about a
centre line ``c`` is the one about 0 shifted by ``c``. The bar is a U-bar: its axis is the
line through ``pivot`` and its mirror image (parallel to y), each arm turns about it with the
arm end on a circle, the drop link is rigid. Its torsion rate is given, or computed as
``G J / l`` with ``J = pi d^4 / 32`` (``shear_modulus_GPa`` default 79.3, steel;
``active_length_mm`` default the distance between the two arms' planes, ``2 (arm_end y - c)``).

``tolerances`` names the corner's tolerance file, applied to each side
(:mod:`macpherson.axle.tolerances`); ``side_correlation`` is the normal-score correlation of
each tolerance component with its mirror image on the other side (parts from one batch;
default 0: the sides independent).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from macpherson.description.hardpoints import HardpointTable, load_hardpoints
from macpherson.description.keys import is_number, refuse_unknown_keys
from macpherson.description.load import Suspension, is_table, load_suspension, resolve
from macpherson.description.spec import SuspensionSpec
from macpherson.description.templates import build_urdf
from macpherson.description.tolerances import not_utf8_message, read_toml_text
from macpherson.description.urdf_format import parse_spec
from macpherson.description.urdf_mirror import load_mirrored
from macpherson.description.vehicle import Vehicle, load_vehicle
from macpherson.exceptions import FormatError
from macpherson.resources import bundled

__all__ = [
    "AXLE_FILE",
    "AntiRollBar",
    "AxleSpec",
    "is_axle_file",
    "load_axle",
    "steel_rate",
]

#: The bundled axle file.
AXLE_FILE = "macpherson.axle.toml"
_TOP = (
    "name",
    "title",
    "corner",
    "left",
    "right",
    "vehicle",
    "anti_roll_bar",
    "tolerances",
    "side_correlation",
)
_BAR = (
    "note",
    "link",
    "attachment",
    "arm_end",
    "pivot",
    "torsion_rate_Nm_per_deg",
    "diameter_mm",
    "shear_modulus_GPa",
    "active_length_mm",
)
#: Shear modulus of steel [Pa], the default of ``shear_modulus_GPa``.
STEEL_G = 79.3e9


@dataclass(frozen=True)
class AntiRollBar:
    """A U-bar (SI, vehicle axes; the right side's points, the left side mirrored).

    Attributes:
        link: The corner link carrying the drop link's lower end.
        attachment: Drop link's lower end at design [m].
        arm_end: Drop link's upper end (the arm's end) at design [m].
        pivot: A point of the bar axis [m]; the axis is parallel to y.
        rate: Torsion rate of the bar [N m/rad] (twist = left arm angle - right arm angle).
        note: Where the bar comes from (printed nowhere, kept for the file's reader).
    """

    link: str
    attachment: np.ndarray
    arm_end: np.ndarray
    pivot: np.ndarray
    rate: float
    note: str = ""


@dataclass(frozen=True)
class AxleSpec:
    """An axle as its file gives it.

    Attributes:
        name, path: Name and file.
        left, right: Corner descriptions (the left one ``side = -1``).
        bar: The anti-roll bar, or None.
        vehicle: Vehicle parameters (defaults when the file names none).
        tolerances: The corner tolerance file named by the axle file (resolved), or None.
        side_correlation: Left/right correlation of the tolerances, in [0, 1).
        mirror_plane_y: The plane ``y`` [m] the left side was mirrored about (a ``corner``,
            the bar's points): the vehicle's centre line when read; None when nothing is
            mirrored (two corners, no bar).

    Raises:
        FormatError: on construction (also by ``dataclasses.replace(spec, vehicle=...)``):
            a vehicle centre line other than ``mirror_plane_y`` (the left side would be
            mirrored about another plane than the axle's centre line: half tracks, roll
            moment and roll centre silently wrong).
    """

    name: str
    path: str
    left: SuspensionSpec
    right: SuspensionSpec
    bar: AntiRollBar | None
    vehicle: Vehicle
    tolerances: str | None = None
    side_correlation: float = 0.0
    mirror_plane_y: float | None = None

    def __post_init__(self) -> None:
        c, plane = self.vehicle.centreline_y, self.mirror_plane_y
        if plane is not None and c != plane:
            raise FormatError(
                f"centreline_y_mm = {c * 1e3:.6g} must be {plane * 1e3:.6g} for the axle "
                f"{self.path} (its left side is mirrored about y = {plane * 1e3:.6g} mm: read "
                "the axle with this vehicle file instead)",
                path=self.vehicle.path,
            )


def steel_rate(diameter: float, length: float, shear_modulus: float = STEEL_G) -> float:
    """Torsion rate ``G pi d^4 / (32 l)`` [N m/rad] of a solid round bar of ``diameter`` [m]
    and active ``length`` [m]."""
    return shear_modulus * math.pi * diameter**4 / (32.0 * length)


def _spec_of_table(table: HardpointTable, path: str) -> SuspensionSpec:
    return parse_spec(build_urdf(table), path=path)


def is_axle_file(source: str | Path) -> bool:
    """Whether ``source`` (a path or a bundled name) names an axle file: ``*.axle.toml``, or
    a TOML file with ``corner`` or ``left`` and ``right`` at its top (a hardpoint table has
    neither). An unreadable file is not one: its own reader says why."""
    name = str(source).lower()
    if name.endswith(".axle.toml"):
        return True
    if not name.endswith(".toml"):
        return False
    try:
        d = tomllib.loads(read_toml_text(resolve(source, what="axle", suffixes=(".toml",))))
    except (FormatError, OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return "corner" in d or ("left" in d and "right" in d)


def load_axle(path: str | Path | None = None) -> AxleSpec:
    """Read an axle file (see the module docstring); ``None``: the bundled one.

    Raises:
        FormatError: one line naming the file and key: unreadable or not TOML, an unknown key,
            no corners or both ``corner`` and ``left``/``right``, a ``corner`` URDF that
            cannot be mirrored (:func:`macpherson.description.urdf_mirror.mirror_urdf`),
            corners on the wrong sides, a bar point or rate of the wrong type or outside its
            range, a bar link the corners do not have; a corner or bar point not outboard
            of the vehicle centre line.
    """
    p = bundled(AXLE_FILE) if path is None else resolve(path, what="axle", suffixes=(".toml",))
    where = str(p)

    def fail(msg: str) -> FormatError:
        return FormatError(msg, path=where)

    try:
        d = tomllib.loads(read_toml_text(p))
    except UnicodeDecodeError as exc:
        raise fail(not_utf8_message(exc)) from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise fail(f"cannot read the axle file ({exc})") from None
    refuse_unknown_keys(d, _TOP, "the axle file", fail)

    def source(key: str) -> Path:
        val = d[key]
        if not isinstance(val, str) or not val:
            raise fail(f"{key} = {val!r} must be a file name (a path or a bundled name)")
        cand = p.parent / val
        return resolve(cand if cand.is_file() else val)

    vehicle = Vehicle()
    if "vehicle" in d:
        vehicle = load_vehicle(source_path(p, d["vehicle"], fail))
    c = vehicle.centreline_y
    if "corner" in d:
        if "left" in d or "right" in d:
            raise fail("give either 'corner' (mirrored) or 'left' and 'right', not both")
        src = source("corner")
        if is_table(src):
            table = load_hardpoints(src)
            right_t = table if table.side == 1 else table.mirrored(centreline_y=c)
            right = _spec_of_table(right_t, str(src))
            left = _spec_of_table(right_t.mirrored(centreline_y=c), str(src))
        else:
            given, other = load_mirrored(src, centreline_y=c)
            left, right = (other, given) if given.wheel.side > 0 else (given, other)
    elif "left" in d and "right" in d:
        left = _load_corner(source("left"))
        right = _load_corner(source("right"))
    else:
        raise fail("no corners: give 'corner' (one corner, mirrored) or 'left' and 'right'")
    for key, spec, side in (("left", left, -1), ("right", right, 1)):
        if spec.wheel is None or spec.wheel.side != side:
            want = 'left (side = "left")' if side < 0 else 'right (side = "right")'
            raise fail(f"the {key} corner ({spec.path}) is not a {want} corner")
    bar = _read_bar(d["anti_roll_bar"], fail, right, c) if "anti_roll_bar" in d else None
    name = d.get("name", p.stem)
    if not isinstance(name, str):
        raise fail(f"name = {name!r} must be a string")
    tols = None
    if "tolerances" in d:
        tols = str(source_path(p, d["tolerances"], fail, what="tolerance file"))
    rho = d.get("side_correlation", 0.0)
    if not is_number(rho) or not 0.0 <= rho < 1.0:
        raise fail(f"side_correlation = {rho!r} must be a number in [0, 1)")
    plane = c if "corner" in d or bar is not None else None
    return AxleSpec(name, where, left, right, bar, vehicle, tols, float(rho), plane)


def source_path(axle: Path, val, fail, *, what: str = "vehicle file") -> Path:
    """A file named in the axle file: relative to it, else a bundled name."""
    if not isinstance(val, str) or not val:
        raise fail(f"{val!r} must be a file name (a path or a bundled name)")
    cand = axle.parent / val
    return cand if cand.is_file() else resolve(val, what=what, suffixes=(".toml",))


def _load_corner(path: Path) -> SuspensionSpec:
    susp: Suspension = load_suspension(path)
    return susp.spec


def _point(t: dict, key: str, fail) -> np.ndarray:
    val = t.get(key)
    if val is None:
        raise fail(f"[anti_roll_bar] needs {key} = [x, y, z] (mm)")
    if not (isinstance(val, list) and len(val) == 3 and all(is_number(v) for v in val)):
        raise fail(f"[anti_roll_bar] {key} = {val!r} must be three numbers [x, y, z] (mm)")
    return np.array(val, float) * 1e-3


def _positive(t: dict, key: str, fail) -> float:
    val = t[key]
    if not is_number(val) or val <= 0:
        raise fail(f"[anti_roll_bar] {key} = {val!r} must be a positive number")
    return float(val)


def _read_bar(t, fail, right: SuspensionSpec, centreline_y: float) -> AntiRollBar:
    if not isinstance(t, dict):
        raise fail("anti_roll_bar must be a table [anti_roll_bar]")
    refuse_unknown_keys(t, _BAR, "[anti_roll_bar]", fail)
    link = t.get("link")
    links = [lk.name for lk in right.links if lk.name != right.root]
    if link not in links:
        raise fail(
            f"[anti_roll_bar] link = {link!r} is not a moving link of the corner "
            f"(valid: {', '.join(links)})"
        )
    att, end, piv = (_point(t, k, fail) for k in ("attachment", "arm_end", "pivot"))
    c = centreline_y
    if not piv[1] > c or not end[1] > c or not att[1] > c:
        raise fail(
            f"[anti_roll_bar] give the right side's points (y > {c * 1e3:.6g} mm, the vehicle "
            "centre line); the left is mirrored"
        )
    radius = math.hypot(end[0] - piv[0], end[2] - piv[2])
    if radius < 0.01:
        raise fail(
            f"[anti_roll_bar] arm_end is {radius * 1e3:.3g} mm from the bar axis: an arm "
            "needs at least 10 mm"
        )
    link_len = float(np.linalg.norm(end - att))
    if link_len < 0.01:
        raise fail(
            f"[anti_roll_bar] attachment and arm_end are {link_len * 1e3:.3g} mm apart: a "
            "drop link needs at least 10 mm"
        )
    arm = np.array([end[0] - piv[0], 0.0, end[2] - piv[2]]) / radius
    u = (end - att) / link_len
    if abs(float(np.cross(arm, u)[1])) < math.sin(math.radians(5.0)):
        raise fail(
            "[anti_roll_bar] the drop link is within 5 deg of the arm's line (a dead point): "
            "the arm angle is not defined by the link"
        )
    given = [k for k in ("torsion_rate_Nm_per_deg", "diameter_mm") if k in t]
    if len(given) != 1:
        raise fail(
            "[anti_roll_bar] give exactly one of torsion_rate_Nm_per_deg or diameter_mm "
            f"(got {', '.join(given) or 'neither'})"
        )
    if given[0] == "torsion_rate_Nm_per_deg":
        for k in ("shear_modulus_GPa", "active_length_mm"):
            if k in t:
                raise fail(f"[anti_roll_bar] {k} applies with diameter_mm, not with a given rate")
        rate = _positive(t, "torsion_rate_Nm_per_deg", fail) * 180.0 / math.pi
    else:
        dia = _positive(t, "diameter_mm", fail) * 1e-3
        g = _positive(t, "shear_modulus_GPa", fail) * 1e9 if "shear_modulus_GPa" in t else STEEL_G
        length = (
            _positive(t, "active_length_mm", fail) * 1e-3
            if "active_length_mm" in t
            else 2.0 * float(end[1] - c)
        )
        rate = steel_rate(dia, length, g)
    note = t.get("note", "")
    if not isinstance(note, str):
        raise fail(f"[anti_roll_bar] note = {note!r} must be a string")
    return AntiRollBar(link, att, end, piv, rate, note)
