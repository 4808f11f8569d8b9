"""The axle section of ``macpherson study --axle``: the axle characteristics over travel and
the reliability of the axle specifications with the initial tolerances, in both modes.

Per mode (compliant, kinematic): the parallel-travel sweep of the axle characteristics (total
toe, cross camber, cross caster and each side's toe, camber, caster), their MVFO reliability
against ``[axle_limits]`` over the travel, and roll steer's over the roll event
(:func:`~macpherson.axle.reliability.axle_travel_reliability`). :func:`axle_table` is the
axle's counterpart of the corner's Table 4 (minimum reliability with the initial tolerances
and where it is); :func:`axle_summary` the JSON (units in the keys).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from macpherson.analysis.travel_reliability import TravelReliability
from macpherson.axle.description import AxleSpec
from macpherson.axle.reliability import axle_travel_reliability
from macpherson.axle.sensitivity import AxleSensitivity
from macpherson.axle.tolerances import AXLE_LIMITS, AxleToleranceSpec
from macpherson.characteristics.registry import unit_key
from reliability.results import freeze_fields

__all__ = ["MODES", "AxleStudy", "axle_summary", "axle_table", "run_axle_study"]

#: The modes of the axle study, in table order.
MODES = ("compliant", "kinematic")
_DEG = 180.0 / np.pi


@dataclass(frozen=True)
class AxleStudy:
    """The axle section's results.

    Attributes:
        spec: The axle; tolerances: both sides' tolerances; bar: with the anti-roll bar.
        sweeps: Mode -> the sensitivity sweeps (parallel travel, then the roll event when
            roll steer is limited).
        reliability: Mode -> characteristic -> :class:`TravelReliability` (roll steer's
            ``travel`` the roll angles [rad]).
    """

    spec: AxleSpec
    tolerances: AxleToleranceSpec
    bar: bool
    sweeps: dict = field(repr=False)
    reliability: dict = field(repr=False)

    def __post_init__(self) -> None:
        freeze_fields(self)

    @property
    def travel(self) -> np.ndarray:
        """The parallel travel [m]."""
        return self.sweeps[MODES[0]][0].travel

    def sweep(self, mode: str, event: str = "parallel") -> AxleSensitivity | None:
        """The sensitivity sweep of ``mode`` over ``event`` (None if not run)."""
        return next((s for s in self.sweeps[mode] if s.event == event), None)


def run_axle_study(
    spec: AxleSpec,
    atol: AxleToleranceSpec,
    travel: np.ndarray,
    *,
    roll: np.ndarray | None = None,
    bar: bool = True,
) -> AxleStudy:
    """Both modes' axle sweeps and reliability (``travel`` [m], ``roll`` [rad], default
    -3..3 deg in 0.5 deg steps).

    Raises:
        ToleranceFileError: the tolerances have no ``[axle_limits]``.
    """
    sweeps, rel = {}, {}
    for mode in MODES:
        sweeps[mode], rel[mode] = axle_travel_reliability(
            spec, atol, travel, mode=mode, bar=bar, roll=roll
        )
    return AxleStudy(spec, atol, bar, sweeps, rel)


def _where(name: str, t: TravelReliability) -> str:
    if AXLE_LIMITS[name][2] == "roll":
        return f"{t.min_travel * _DEG:+.1f} deg"
    return f"{t.min_travel * 1e3:+.0f} mm"


def axle_table(st: AxleStudy) -> tuple[list[str], list[list[str]]]:
    """The axle's Table 4: per limited axle characteristic, its band and the minimum
    reliability with the initial tolerances (MVFO) in each mode, and where it is."""
    head = ["axle characteristic", "band"]
    for mode in MODES:
        head += [f"R initial ({mode})", f"at ({mode})"]
    rows = []
    for name, (unit, f, _) in AXLE_LIMITS.items():
        if name not in st.reliability[MODES[0]]:
            continue
        t0 = st.reliability[MODES[0]][name]
        row = [name, f"+-{t0.band * f:.3g} {unit}"]
        for mode in MODES:
            t = st.reliability[mode][name]
            row += [f"{t.min_value:.4f}", _where(name, t)]
        rows.append(row)
    return head, rows


def axle_summary(st: AxleStudy) -> dict:
    """The axle section as JSON (units in the keys): the axle file, the side correlation,
    per mode the parallel-travel curves of the axle characteristics and per limited
    characteristic its band, nominal curve, MVFO reliability, std and minimum."""
    out: dict = {
        "axle": st.spec.path,
        "tolerances": st.tolerances.path,
        "anti_roll_bar": st.bar,
        "side_correlation": st.tolerances.side_correlation,
        "travel_mm": (st.travel * 1e3).tolist(),
    }
    for mode in MODES:
        sens = st.sweep(mode)
        m: dict = {
            "curves": {
                f"{name}_deg": (np.asarray(sens.values[name]) * _DEG).tolist()
                for name in sens.values
                if name.split(".")[-1] in ("toe", "camber", "caster")
                or name in ("total_toe", "cross_camber", "cross_caster")
            }
        }
        roll = st.sweep(mode, "roll")
        if roll is not None:
            m["roll_deg"] = (roll.travel * _DEG).tolist()
            m["curves"]["roll_steer_deg_per_deg"] = roll.values["roll_steer"].tolist()
        for name, t in st.reliability[mode].items():
            unit, f, event = AXLE_LIMITS[name]
            u = unit_key(unit)
            at, af = ("roll_deg", _DEG) if event == "roll" else ("travel_mm", 1e3)
            m[name] = {
                "event": event,
                f"band_{u}": t.band * f,
                f"nominal_{u}": (t.nominal * f).tolist(),
                f"std_mvfo_{u}": (t.std * f).tolist(),
                "reliability_mvfo": t.reliability.tolist(),
                "min_mvfo": {"value": t.min_value, at: t.min_travel * af},
            }
        out[mode] = m
    return out
