"""Target curves of the geometry design: each target's values at its positions and their
exact gradients with respect to the design variables, over wheel travel (the design's sweep)
or over rack travel (steer-range targets: the steering event at a wheel travel,
:func:`~macpherson.events.steering.steering_sweep`, with its exact design sensitivities,
:func:`~macpherson.events.steering.steering_sensitivities`, eq. 15 at every steered
equilibrium with the design variables as extra position components)."""

from __future__ import annotations

import numpy as np

from macpherson.description.design_problem import Target
from macpherson.events.steering import steering_sensitivities, steering_sweep
from macpherson.exceptions import ModelError

__all__ = ["rack_sweeps", "target_curve"]

_MM = 1e-3


def rack_sweeps(
    sm, tol, targets: tuple[Target, ...], cols: np.ndarray, link: np.ndarray, *, where: str
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Values [SI] and gradients [SI per mm of the design variables] of every steer-range
    target (index into ``targets``) over its steering event's rack positions.

    Args:
        sm, tol: The design's sensitivity model and tolerance data (with the design
            variables' position components ``cols``).
        link: Coordinates -> design variables (the problem's link matrix).
        where: The problem file (for messages).

    Raises:
        ModelError: the suspension has no rack, or an Ackermann error target where the wheel
            is not the outer one.
    """
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    done: dict[tuple, tuple] = {}
    for k, t in enumerate(targets):
        if t.axis != "rack":
            continue
        key = (float(t.wheel_travel_mm), t.rack_mm.tobytes())
        if key not in done:
            try:
                st = steering_sweep(sm, t.rack_mm * _MM, travel=t.wheel_travel_mm * _MM)
            except ModelError as exc:
                raise ModelError(f"{where}: steer-range target #{k + 1}: {exc}") from None
            sens = steering_sensitivities(sm, tol, st)
            vals = dict(st.values)
            vals["steer"], vals["ackermann_error"] = st.steer, st.ackermann_error
            done[key] = (vals, sens)
        vals, sens = done[key]
        idx = np.searchsorted(t.rack_mm, t.travel_mm - 1e-9)
        v = np.asarray(vals[t.characteristic])
        if not np.all(np.isfinite(v[idx])):
            bad = t.travel_mm[~np.isfinite(v[idx])]
            raise ModelError(
                f"{where}: target #{k + 1}: {t.characteristic} is undefined at rack "
                f"{', '.join(f'{x:+g}' for x in bad)} mm (the Ackermann error is defined where "
                "this wheel is the outer one: choose the rack range of that side)"
            )
        out[k] = (v, np.asarray(sens[t.characteristic])[:, cols] * _MM @ link)
    return out


def target_curve(
    t: Target,
    values: np.ndarray,
    gradient: np.ndarray,
    grid: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The target's characteristic at its positions [its unit] (its change from 0 mm if
    ``change``) and the gradient (n_positions, n_var) [unit per mm].

    Args:
        values, gradient: Over ``grid`` [SI; SI per mm]: the design's travel positions, or
            the target's rack positions for a steer-range target.
        grid: Those positions [mm].
    """
    if t.axis == "rack":
        grid = t.rack_mm
    fac = t.factor
    idx = np.searchsorted(grid, t.travel_mm - 1e-9)
    zero = int(np.argmin(np.abs(grid)))
    c, g = np.asarray(values) * fac, np.asarray(gradient) * fac
    cv, gv = c[idx], g[idx]
    if t.change:
        cv, gv = cv - c[zero], gv - g[zero][None, :]
    return cv, gv
