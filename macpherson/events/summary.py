"""The K&C summary at the design position, in the style of an Adams/Car suspension report."""

from __future__ import annotations

import math

import numpy as np

from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.description.vehicle import Vehicle
from macpherson.events.compliance import compliance_matrix
from macpherson.events.loads import load_sweep
from macpherson.events.steering import steering_sweep
from macpherson.model.model import SuspensionModel

__all__ = ["kc_summary"]


def kc_summary(
    sm: SuspensionModel, sweep_result, *, vehicle: Vehicle | None = None
) -> list[tuple[str, float, str, str]]:
    """The K&C summary at the design position, in the style of an Adams/Car suspension
    report: rows of (characteristic, value, unit, sign convention), engineering units."""
    veh = Vehicle() if vehicle is None else vehicle
    d = sweep_result.design
    rows: list[tuple[str, float, str, str]] = []
    for name in names(view="summary"):
        if name in d and np.isfinite(d[name]):
            ch = CHARACTERISTICS[name]
            rows.append((name, float(d[name] * ch.factor), ch.unit, ch.sign))
    deg = 180.0 / math.pi
    lat = load_sweep(sm, "lateral", np.linspace(-1000.0, 1000.0, 5))
    rows.append(
        (
            "lateral force compliance steer",
            lat.slopes["toe"] * deg * 1e3,
            "deg/kN",
            "toe-in per kN of lateral force to the left (ISO +y)",
        )
    )
    rows.append(
        (
            "lateral force compliance camber",
            lat.slopes["camber"] * deg * 1e3,
            "deg/kN",
            "top-out per kN to the left",
        )
    )
    rows.append(
        (
            "lateral force wheel-centre deflection",
            -lat.slopes["centre_y"] * 1e6,
            "mm/kN",
            "to the left per kN to the left",
        )
    )
    al = load_sweep(sm, "aligning", np.linspace(-100.0, 100.0, 5))
    rows.append(
        (
            "aligning torque compliance steer",
            al.slopes["toe"] * deg * 1e3,
            "deg/kNm",
            "toe-in per kN m of aligning torque turning the wheel left",
        )
    )
    br = load_sweep(sm, "longitudinal", np.linspace(-2000.0, 0.0, 5))
    rows.append(
        (
            "braking force compliance steer",
            -br.slopes["toe"] * deg * 1e3,
            "deg/kN",
            "toe-in per kN of braking force at the contact patch",
        )
    )
    rows.append(
        (
            "braking force wheel-centre recession",
            br.slopes["centre_x"] * -1e6,
            "mm/kN",
            "rearward per kN of braking force",
        )
    )
    if sm.spec.rack is not None:
        st = steering_sweep(sm, np.array([-0.02, 0.0, 0.02]), vehicle=veh)
        rows.append(
            (
                "steering ratio",
                st.ratio * 1e3 / deg,
                "mm/deg",
                "rack travel per degree of road-wheel steer (at the design position)",
            )
        )
        ok = np.isfinite(st.ackermann_percent)
        if np.any(ok):
            i = int(np.flatnonzero(ok)[-1])
            rows.append(
                (
                    f"Ackermann at {st.steer[i] * deg:.1f} deg outer",
                    float(st.ackermann_percent[i]),
                    "%",
                    f"of ideal, wheelbase {veh.wheelbase * 1e3:.0f} mm",
                )
            )
    c = compliance_matrix(sm)
    for i, (label, f, unit) in enumerate(
        (
            ("x", 1e6, "mm/kN"),
            ("y", 1e6, "mm/kN"),
            ("z", 1e6, "mm/kN"),
            ("rx", deg * 1e3, "deg/kNm"),
            ("ry", deg * 1e3, "deg/kNm"),
            ("rz", deg * 1e3, "deg/kNm"),
        )
    ):
        rows.append(
            (
                f"wheel-centre compliance {label}{label}",
                float(c[i, i] * f),
                unit,
                "vehicle axes, body fixed, against the spring",
            )
        )
    return rows
