"""Static load events of the K&C rig: a wheel load swept at fixed wheel-centre height, its
least-squares compliance slopes and their exact design sensitivities.

Loads act at the contact patch (a point fixed in the wheel at its design position) or at the
wheel centre. ISO 8855 signs at this interface: x forward, y left, z up (our vehicle axes are
x rearward, y right); a positive lateral force pushes the wheel to the left, a positive
longitudinal force forward (traction, at the wheel centre; a negative one is braking, at the
contact patch), a positive aligning torque turns the wheel to the left.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from macpherson.characteristics.features import (
    feature_context,
    features,
    geometric_gradients,
    geometric_values,
)
from macpherson.characteristics.steer_axis import instantaneous_values
from macpherson.events.rig import reference_equilibrium
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionModel
from macpherson.sensitivity.direct import feature_sensitivities
from macpherson.solve.equilibrium import Equilibrium, solve_equilibrium
from macpherson.solve.newton import NewtonOptions
from reliability.results import freeze_fields

__all__ = [
    "LOAD_KINDS",
    "LOAD_QUANTITIES",
    "LOAD_SIGNS",
    "LoadSweep",
    "least_squares_slope",
    "load_array",
    "load_sensitivities",
    "load_sweep",
]

_ISO_X = np.array([-1.0, 0.0, 0.0])  # ISO forward in our axes
_ISO_Y = np.array([0.0, -1.0, 0.0])  # ISO left
_ISO_Z = np.array([0.0, 0.0, 1.0])
#: kind -> (loads row: 0 contact patch, 1 wheel centre; force or couple; ISO direction)
LOAD_KINDS = {
    "lateral": ("force", _ISO_Y),
    "longitudinal": ("force", _ISO_X),
    "aligning": ("couple", _ISO_Z),
    "vertical": ("force", _ISO_Z),
}


#: kind -> its sign at this interface (ISO 8855), one phrase (help texts and plot labels).
LOAD_SIGNS = {
    "lateral": "ISO: + to the left",
    "longitudinal": "+ traction at the wheel centre, - braking at the contact patch",
    "aligning": "ISO: + turns the wheel left",
    "vertical": "at the contact patch, + up",
}
#: The load event's own quantities (not registered characteristics): name -> (unit, sign or
#: definition); their JSON keys are ``name + "_" + unit`` (``centre_dx_mm``).
LOAD_QUANTITIES = {
    "centre_dx": ("mm", "wheel-centre x from the zero load, rearward positive"),
    "centre_dy": ("mm", "wheel-centre y from the zero load, outboard positive"),
    "centre_dz": ("mm", "wheel-centre z from the zero load, upward positive"),
}


def load_array(kind: str, value: float) -> np.ndarray:
    """The (2, 6) loads of :func:`~macpherson.solve.assembly.assemble` (row 0: contact patch,
    row 1: wheel centre) for one level of a load ``kind``."""
    what, direction = LOAD_KINDS[kind]
    loads = np.zeros((2, 6))
    if what == "couple":
        loads[0, 3:] = value * direction
    elif kind == "longitudinal" and value > 0:
        loads[1, :3] = value * direction  # traction at the wheel centre
    else:
        loads[0, :3] = value * direction  # at the contact patch
    return loads


@dataclass(frozen=True)
class LoadSweep:
    """A static load event at one travel position.

    Attributes:
        kind: ``lateral``, ``longitudinal``, ``aligning`` or ``vertical``.
        load: Load levels [N or N m] (ISO signs).
        travel: Wheel travel [m].
        values: Characteristic name -> (n,) SI (toe, camber, ..., wheel load).
        centre: Wheel-centre position (n, 3) [m]; rotation: knuckle rotation vector (n, 3)
            [rad] relative to the unloaded state, both in vehicle axes.
        slopes: Least-squares slopes over the load range: ``toe``, ``camber`` [rad per N or
            per N m], ``centre_x``, ``centre_y``, ``centre_z`` [m per N or per N m].
        equilibria: The solved equilibria (for sensitivities).
    """

    kind: str
    load: np.ndarray
    travel: float
    values: dict[str, np.ndarray]
    centre: np.ndarray
    rotation: np.ndarray
    slopes: dict[str, float]
    equilibria: tuple[Equilibrium, ...] = field(repr=False, default=())

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


def least_squares_slope(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of ``y`` on ``x`` (NaN for a constant ``x``)."""
    xm = x - x.mean()
    den = float(xm @ xm)
    return float(xm @ (y - y.mean()) / den) if den > 0 else float("nan")


def load_sweep(
    sm: SuspensionModel,
    kind: str,
    loads: np.ndarray,
    *,
    travel: float = 0.0,
    q_start: np.ndarray | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    options: NewtonOptions | None = None,
) -> LoadSweep:
    """Sweep a wheel load at fixed wheel-centre height (the K&C rig's load events).

    Args:
        sm: Model.
        kind: One of :data:`LOAD_KINDS`.
        loads: Load levels [N, or N m for ``aligning``], ISO signs.
        travel: Wheel travel at which the wheel-centre height is held [m].
        q_start, rates: A perturbed design (as for :func:`~macpherson.solve.sweep.sweep`).
        options: Newton's rules (:class:`~macpherson.solve.newton.NewtonOptions`).
    """
    if kind not in LOAD_KINDS:
        raise ModelError(f"load kind '{kind}' is not one of {tuple(LOAD_KINDS)}")
    loads = np.asarray(loads, float)
    if loads.ndim != 1 or loads.size < 2 or not np.all(np.isfinite(loads)):
        raise ModelError(f"loads must be at least two finite levels, got {loads!r}")
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    eq0, z0 = reference_equilibrium(sm, sd, travel, q=q_start, rates=rates, options=options)
    opt = replace(NewtonOptions() if options is None else options, check_singular=False)
    pin.forwardKinematics(sm.model, sd.data, eq0.q)
    r0 = sd.data.oMi[sm.wheel_centre.joint].rotation.copy()
    order = np.argsort(np.abs(loads))
    eqs: list[Equilibrium | None] = [None] * loads.size
    xs = np.zeros((loads.size, 18))
    rot = np.zeros((loads.size, 3))
    wl = np.zeros(loads.size)
    prev_pos, prev_neg = eq0, eq0
    for i in order:
        start = prev_pos if loads[i] >= 0 else prev_neg
        eq = solve_equilibrium(
            sm,
            sd,
            travel,
            q=start.q,
            lam=start.lam,
            z_design=z0,
            loads=load_array(kind, loads[i]),
            rates=rates,
            options=opt,
        )
        eqs[i] = eq
        if loads[i] >= 0:
            prev_pos = eq
        else:
            prev_neg = eq
        xs[i] = features(sm, sd, eq.q)
        rot[i] = pin.log3(sd.data.oMi[sm.wheel_centre.joint].rotation @ r0.T)
        wl[i] = eq.wheel_load
    values = geometric_values(xs, ctx)
    if sm.steer_mode == "instantaneous":  # the kingpin at each loaded equilibrium
        inst = [
            instantaneous_values(
                sm, sd, e.q, e.lam, xs[i], ctx, rates=rates, loads=load_array(kind, loads[i])
            )
            for i, e in enumerate(eqs)
        ]
        values.update({k: np.array([v[k] for v in inst]) for k in inst[0]})
    values["wheel_load"] = wl
    centre = xs[:, 0:3]
    slopes = {
        "toe": least_squares_slope(loads, values["toe"]),
        "camber": least_squares_slope(loads, values["camber"]),
        "centre_x": least_squares_slope(loads, centre[:, 0]),
        "centre_y": least_squares_slope(loads, centre[:, 1]),
        "centre_z": least_squares_slope(loads, centre[:, 2]),
    }
    return LoadSweep(kind, loads, float(travel), values, centre, rot, slopes, tuple(eqs))


def load_sensitivities(
    sm: SuspensionModel, tol, ls: LoadSweep
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Exact design sensitivities of a load sweep: per load level (n, n_components) for every
    characteristic (eq. 15 at each loaded equilibrium, the load in the tangent), and of the
    least-squares slopes (``toe``, ``camber``: the compliance steer and camber; ``centre_x``,
    ``centre_y``, ``centre_z``), which are linear in the levels' values."""
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    per: dict[str, list] = {}
    dcentre = []
    for level, eq in zip(ls.load, ls.equilibria, strict=True):
        x, dx, dload = feature_sensitivities(sm, sd, eq, tol, None, load_array(ls.kind, level))
        g = geometric_gradients(x, ctx)
        for k, v in g.items():
            per.setdefault(k, []).append(v @ dx)
        per.setdefault("wheel_load", []).append(dload)
        dcentre.append(dx[0:3])
    levels = {k: np.array(v) for k, v in per.items()}
    w = ls.load - ls.load.mean()
    w = w / float(w @ w)
    dc = np.array(dcentre)  # (n, 3, n_components)
    slopes = {
        "toe": w @ levels["toe"],
        "camber": w @ levels["camber"],
        "centre_x": w @ dc[:, 0],
        "centre_y": w @ dc[:, 1],
        "centre_z": w @ dc[:, 2],
    }
    return levels, slopes
