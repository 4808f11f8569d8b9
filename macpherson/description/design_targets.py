"""The targets of a geometry design problem file (:mod:`macpherson.description.design_problem`):
a characteristic's value, curve or band over wheel-travel positions, or over rack travel in
the steering event (steer-range targets, ``over_rack_mm``), and their validation."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from macpherson.characteristics.features import CHARACTERISTICS
from macpherson.description.tolerances import is_number, nearest
from reliability.results import freeze_fields

__all__ = [
    "TARGET_CHARACTERISTICS",
    "RACK_ONLY",
    "RACK_TARGETS",
    "RackReliability",
    "Target",
    "parse_rack_reliability",
    "parse_target",
    "rack_range",
]

_TARGET = (
    "characteristic",
    "change",
    "value",
    "curve",
    "band",
    "over_mm",
    "at_mm",
    "weight",
    "over_rack_mm",
    "rack_step_mm",
    "travel_mm",
)
_DEG = 180.0 / math.pi
#: Steer-range targets: characteristic -> (unit, factor SI -> unit) of those the steering
#: event has besides the configuration's (:mod:`macpherson.events.steering`).
RACK_ONLY = {"steer": ("deg", _DEG), "ackermann_error": ("deg", _DEG)}
#: Characteristics a steer-range target (``over_rack_mm``) may name.
RACK_TARGETS = (
    "steer",
    "ackermann_error",
    "toe",
    "camber",
    "caster",
    "kpi",
    "scrub_radius",
    "trail",
)


def _target_characteristics() -> tuple[str, ...]:
    from macpherson.sensitivity.direct import DERIVED, SENSITIVITY_CHARACTERISTICS

    return tuple(SENSITIVITY_CHARACTERISTICS) + tuple(DERIVED)


#: Characteristics a target may name (those with exact design sensitivities).
TARGET_CHARACTERISTICS = _target_characteristics()


@dataclass(frozen=True)
class Target:
    """A target on a characteristic over travel positions (values in its engineering unit).

    Attributes:
        characteristic: Name (:data:`TARGET_CHARACTERISTICS`).
        kind: ``"value"``, ``"curve"`` or ``"band"``.
        data: The value (1,), the curve (n, 2) [mm, unit] or the band (lo, hi).
        travel_mm: Positions where it is evaluated [mm]: wheel travel, or rack travel for
            a steer-range target (``axis = "rack"``).
        change: Relative to the characteristic's value at 0 mm (travel or rack).
        weight: Weight in the objective.
        axis: ``"travel"`` or ``"rack"`` (the steering event at ``wheel_travel_mm``).
        rack_mm: The steering event's rack positions [mm] (the target's, mirrored, and 0).
        wheel_travel_mm: Wheel travel of the steering event [mm].
    """

    characteristic: str
    kind: str
    data: np.ndarray
    travel_mm: np.ndarray
    change: bool
    weight: float
    axis: str = "travel"
    rack_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wheel_travel_mm: float = 0.0

    def __post_init__(self) -> None:
        freeze_fields(self)

    @property
    def unit(self) -> str:
        if self.characteristic in RACK_ONLY:
            return RACK_ONLY[self.characteristic][0]
        return CHARACTERISTICS[self.characteristic].unit

    @property
    def factor(self) -> float:
        """SI -> the target's unit."""
        if self.characteristic in RACK_ONLY:
            return RACK_ONLY[self.characteristic][1]
        return CHARACTERISTICS[self.characteristic].factor

    def reference(self) -> np.ndarray:
        """Target value at each position (the band's centre for a band) [unit]."""
        if self.kind == "curve":
            return np.interp(self.travel_mm, self.data[:, 0], self.data[:, 1])
        if self.kind == "band":
            return np.full(self.travel_mm.shape, 0.5 * (self.data[0] + self.data[1]))
        return np.full(self.travel_mm.shape, float(self.data[0]))


def _target_data(row, where, fail, number) -> tuple[str, np.ndarray]:
    """The target's kind and data (value, band or curve)."""
    given = [k for k in ("value", "curve", "band") if k in row]
    if len(given) != 1:
        raise fail(where, f"give exactly one of value, curve, band (got {given or 'none'})")
    kind = given[0]
    v = row[kind]
    if kind == "value":
        return kind, np.array([number(row, "value", where)])
    if kind == "band":
        if not (
            isinstance(v, list) and len(v) == 2 and all(is_number(x) for x in v) and v[0] < v[1]
        ):
            raise fail(f"{where} 'band'", f"band = {v!r} (valid: [low, high] with low < high)")
        return kind, np.array(v, float)
    ok = (
        isinstance(v, list)
        and len(v) >= 2
        and all(isinstance(r, list) and len(r) == 2 and all(is_number(x) for x in r) for r in v)
    )
    if not ok or np.any(np.diff([r[0] for r in v]) <= 0):
        raise fail(
            f"{where} 'curve'",
            f"curve = {v!r} (valid: [[mm, value], ...] with increasing mm, >= 2 points)",
        )
    return kind, np.array(v, float)


def _rack_target(row, where, fail, number) -> Target:
    """A steer-range target: ``over_rack_mm = [from, to]`` by ``rack_step_mm`` at the wheel
    travel ``travel_mm`` (the steering event)."""
    name = row.get("characteristic")
    if name not in RACK_TARGETS:
        raise fail(
            f"{where} 'characteristic'",
            f"characteristic = {name!r}{nearest(str(name), RACK_TARGETS)} over rack travel "
            f"(valid: {', '.join(RACK_TARGETS)})",
        )
    for k in ("over_mm", "at_mm"):
        if k in row:
            raise fail(f"{where} '{k}'", f"{k} with over_rack_mm: give one axis (wheel or rack)")
    pos = rack_range(row, where, fail, number)
    kind, data = _target_data(row, where, fail, number)
    change = row.get("change", False)
    if not isinstance(change, bool):
        raise fail(f"{where} 'change'", f"change = {change!r} (valid: true or false)")
    if kind == "curve" and (pos[0] < data[0, 0] - 1e-9 or pos[-1] > data[-1, 0] + 1e-9):
        raise fail(
            f"{where} 'curve'",
            f"the curve covers {data[0, 0]:g} .. {data[-1, 0]:g} mm of rack, the target "
            f"{pos[0]:g} .. {pos[-1]:g} mm",
        )
    rack = np.union1d(np.union1d(pos, -pos), [0.0])  # mirrored (Ackermann) and rack 0
    return Target(
        name,
        kind,
        data,
        pos,
        change,
        number(row, "weight", where, default=1.0, positive=True),
        axis="rack",
        rack_mm=rack,
        wheel_travel_mm=number(row, "travel_mm", where, default=0.0),
    )


def rack_range(row, where: str, fail, number) -> np.ndarray:
    """The rack positions [mm] of ``over_rack_mm = [from, to]`` by ``rack_step_mm`` (default
    10 mm) in a table ``row``."""
    o = row.get("over_rack_mm")
    if not (isinstance(o, list) and len(o) == 2 and all(is_number(x) for x in o) and o[0] < o[1]):
        raise fail(
            f"{where} 'over_rack_mm'", f"over_rack_mm = {o!r} (valid: [from, to] mm, from < to)"
        )
    step = number(row, "rack_step_mm", where, default=10.0, positive=True)
    n = int(round((o[1] - o[0]) / step))
    if abs(o[0] + n * step - o[1]) > 1e-9 * max(1.0, abs(o[1])) or n > 200:
        raise fail(
            f"{where} 'rack_step_mm'",
            f"rack_step_mm = {step} must divide the rack range into <= 200 steps",
        )
    return np.linspace(o[0], o[1], n + 1)


_RACK_REL = ("characteristics", "over_rack_mm", "rack_step_mm", "travel_mm")


@dataclass(frozen=True)
class RackReliability:
    """Reliability constraints over rack travel (a ``[[rack_reliability]]`` table): ``R >=
    [reliability] target`` of each of ``names`` (empty: the ``[reliability]``
    characteristics) at every rack position ``rack_mm`` [mm] of the steering event at the
    wheel travel ``travel_mm`` [mm]."""

    names: tuple[str, ...]
    rack_mm: np.ndarray
    travel_mm: float = 0.0

    def __post_init__(self) -> None:
        freeze_fields(self)


def parse_rack_reliability(row, where: str, fail, keys, number) -> RackReliability:
    """One ``[[rack_reliability]]`` table (the reader's helpers as :func:`parse_target`)."""
    keys(row, _RACK_REL, where)
    names = row.get("characteristics", [])
    if not isinstance(names, list) or any(n not in RACK_TARGETS or n in RACK_ONLY for n in names):
        valid = ", ".join(n for n in RACK_TARGETS if n not in RACK_ONLY)
        raise fail(
            f"{where} 'characteristics'",
            f"characteristics = {names!r} (valid: limited characteristics of the steering "
            f"event: {valid})",
        )
    return RackReliability(
        tuple(names),
        rack_range(row, where, fail, number),
        number(row, "travel_mm", where, default=0.0),
    )


def parse_target(row, where: str, grid: np.ndarray, fail, keys, number) -> Target:
    """One ``[[target]]`` table (``where`` names it; ``grid`` the ``[travel]`` positions
    [mm]; ``fail``/``keys``/``number`` the reader's refusal and validation helpers)."""
    keys(row, _TARGET, where)
    name = row.get("characteristic")
    if "over_rack_mm" in row:
        return _rack_target(row, where, fail, number)
    for k in ("rack_step_mm", "travel_mm"):
        if k in row:
            raise fail(f"{where} '{k}'", f"{k} belongs to a steer-range target (over_rack_mm)")
    if name not in TARGET_CHARACTERISTICS:
        raise fail(
            f"{where} 'characteristic'",
            f"characteristic = {name!r}{nearest(str(name), TARGET_CHARACTERISTICS)} (valid: "
            f"{', '.join(TARGET_CHARACTERISTICS)})",
        )
    kind, data = _target_data(row, where, fail, number)
    if ("over_mm" in row) == ("at_mm" in row):
        raise fail(where, "give exactly one of over_mm = [from, to] or at_mm")
    if "at_mm" in row:
        at = number(row, "at_mm", where)
        hit = grid[np.isclose(grid, at, atol=1e-9)]
        if hit.size != 1:
            raise fail(
                f"{where} 'at_mm'",
                f"at_mm = {at} is not a [travel] position (valid: {grid[0]:g} .. "
                f"{grid[-1]:g} by the step, or 0)",
            )
        travel = hit
    else:
        o = row["over_mm"]
        if not (
            isinstance(o, list) and len(o) == 2 and all(is_number(x) for x in o) and o[0] < o[1]
        ):
            raise fail(
                f"{where} 'over_mm'", f"over_mm = {o!r} (valid: [from, to] mm with from < to)"
            )
        if o[0] < grid[0] - 1e-9 or o[1] > grid[-1] + 1e-9:
            raise fail(
                f"{where} 'over_mm'",
                f"over_mm = {o!r} is outside [travel] ({grid[0]:g} .. {grid[-1]:g} mm)",
            )
        travel = grid[(grid >= o[0] - 1e-9) & (grid <= o[1] + 1e-9)]
    if kind == "curve" and (travel[0] < data[0, 0] - 1e-9 or travel[-1] > data[-1, 0] + 1e-9):
        raise fail(
            f"{where} 'curve'",
            f"the curve covers {data[0, 0]:g} .. {data[-1, 0]:g} mm, the target positions "
            f"{travel[0]:g} .. {travel[-1]:g} mm",
        )
    change = row.get("change", False)
    if not isinstance(change, bool):
        raise fail(f"{where} 'change'", f"change = {change!r} (valid: true or false)")
    weight = number(row, "weight", where, default=1.0, positive=True)
    if not math.isfinite(weight):  # pragma: no cover - number() checks
        raise fail(where, "weight")
    return Target(name, kind, data, travel, change, weight)
