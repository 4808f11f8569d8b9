"""Exact design sensitivities of the axle's roll steer over the roll event.

Roll steer is a derivative over the roll event (:mod:`macpherson.axle.events`): at roll
angle ``theta``, with the design half tracks ``t_L``, ``t_R`` and the coupled tangent,

    roll_steer = (r_R - r_L) / 2,   r_i = dtoe_i/dspin . (omega_i x spin_i),
    omega_i = knuckle angular velocity of dv_i = d_s,i ds_i + sgn_i d_tau,i dtau,
    ds = (dh - t_L sec^2, dh + t_R sec^2),  dh = sec^2 (col_L t_L - col_R t_R) / (col_L + col_R),
    dtau = (k c_L ds_L - k c_R ds_R) / (1 - k (e_L + e_R)),

``col`` the column sums of the coupled wheel-load Jacobian (built from each corner's
``a, b, c, e``, :func:`~macpherson.axle.solve.coupled_jacobian`), ``d_s``, ``d_tau`` each
corner's travel and torque derivatives (``KKT d_s = e``, ``KKT d_tau = -[dphi/dq; 0]``).

Its design derivative is this definition differentiated: every input moves with a design
variable ``p``, (1) at fixed state through eq. 15, and (2) through the state itself: the roll
state ``s_L = h - t_L tan(theta)``, ``s_R = h + t_R tan(theta)`` keeps the axle load at its
design value, so the heave ``h``, the half tracks ``t_i`` (contact patches at design), the
design load and the bar torque all move (first-order, exact: :func:`~macpherson.axle.
sensitivity.coupled_design` at the design state and at ``theta``). Along that total direction
of each corner's solution (coordinates, multipliers, bushing rates, its bar torque) the
derivatives of the KKT matrix and of ``dphi/dq`` come from the complex step on the batched
assembly, whose kinematic inputs are moved analytically
(:func:`~macpherson.sensitivity.direct.input_directions`, as the corner's
travel-derivative sensitivities do); then ``d(d_s) = -KKT^-1 dKKT d_s`` and
``d(d_tau) = -KKT^-1 (dKKT d_tau + [d(dphi/dq); 0])``, and the definition above is evaluated
in complex arithmetic: exact to rounding, no finite differences.
"""

from __future__ import annotations

import math

import numpy as np

from macpherson import conventions as cv
from macpherson.axle.events import event_states
from macpherson.axle.model import AxleModel
from macpherson.axle.sensitivity import (
    AxleSensitivity,
    CornerDesign,
    CoupledDesign,
    coupled_design,
)
from macpherson.axle.solve import AxleSolver, AxleState, CornerState, coupled_jacobian
from macpherson.axle.tolerances import AxleToleranceSpec
from macpherson.characteristics.features import COMPLEX_STEP
from macpherson.characteristics.screw import knuckle_twist
from macpherson.description.tolerances import ToleranceSpec
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionModel
from macpherson.sensitivity.direct import design_inputs, input_directions
from macpherson.solve.assembly import assemble
from macpherson.solve.newton import kkt_matrix

__all__ = ["roll_steer_sensitivity"]

_H = COMPLEX_STEP


def _half_track_gradients(
    am: AxleModel, st0: AxleState, cd0: CoupledDesign
) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives (n,) of the design half tracks ``t_L``, ``t_R`` (contact patch to the
    centre line at the design state), by the complex step on the contact point."""
    yc = am.spec.vehicle.centreline_y
    out = []
    for i, sm in enumerate(am.corners):
        x = cd0.corners[i].x
        xc = x[None, :] + 1j * _H * cd0.dx[i].T  # (n, 18)
        y = cv.contact_point(xc[:, 0:3], xc[:, 3:6], sm.tyre_radius)[:, 1]
        sign = 1.0 if float(np.real(y[0])) - yc >= 0.0 else -1.0
        out.append(sign * np.imag(y) / _H)
    return out[0], out[1]


def _path(k, a, b, c, e, t_l, t_r, theta):
    """The roll path's ``ds`` (2,) and ``dtau`` per unit roll (events' definition), for
    real or complex inputs (``a, b, c, e``: per corner, left then right)."""
    sec2 = 1.0 / math.cos(theta) ** 2
    den = 1.0 - k * (e[0] + e[1])
    dtv = (k * c[0] / den, -k * c[1] / den)
    col0 = a[0] + b[0] * dtv[0] - b[1] * dtv[0]
    col1 = b[0] * dtv[1] + a[1] - b[1] * dtv[1]
    dh = sec2 * (col0 * t_l - col1 * t_r) / (col0 + col1)
    ds = (dh - t_l * sec2, dh + t_r * sec2)
    return ds, dtv[0] * ds[0] + dtv[1] * ds[1]


def _toe_rate(sm: SuspensionModel, spin, omega):
    """d(toe)/d(path) from the spin axis and the knuckle's angular velocity."""
    return np.sum(cv.toe_gradient(spin, sm.side) * np.cross(omega, spin), axis=-1)


def _corner_complex(
    sm: SuspensionModel,
    cs: CornerState,
    d: CornerDesign,
    tol: ToleranceSpec,
    own: int | None,
    direction: np.ndarray,
    dtau_i: float,
    dspin: np.ndarray,
    rates=None,
):
    """One corner's inputs of the roll-steer definition moved by ``i h`` along one total
    design direction: ``direction`` (n_active + m,) of the solution, ``own`` the corner's
    component (its parameter site or bushing rate moves too) or None, ``dtau_i`` of its bar
    torque, ``dspin`` of its spin axis (``rates``: the bushing rates of a perturbed design,
    or None). Returns complex ``(a, b, c, e, spin, jw, d_s, d_tau)``."""
    na = sm.n_active
    jw, rot, tr, fac = d.kinematics
    lam = cs.eq.lam[None]
    if own is not None:
        sol = np.zeros((1, direction.size, len(tol.components)))
        sol[0, :, own] = direction
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, own, rates)
    else:
        u = np.zeros((1, sm.nv))
        u[0, sm.active] = direction[:na]
        djw, drot, dtr = input_directions(sm, jw, rot, tr, u)
        jwc, rotc, trc = jw + 1j * _H * djw, rot + 1j * _H * drot, tr + 1j * _H * dtr
        lamc = lam + 1j * _H * direction[None, na:]
    bar = "arb_link" in sm.elements
    tau_c = cs.tau + 1j * _H * dtau_i
    ov = {"arb_link": np.array([tau_c])} if bar else None
    asm = assemble(sm.kernel, jwc, rotc, trc, lamc, np.zeros(1), rates=rates, overrides=ov)
    dk = kkt_matrix(sm, asm.tangent, asm.phi_q).imag / _H
    d_s, d_t = cs.d_travel, cs.d_tau
    dd_s = -fac.solve((dk @ d_s)[:, :, None])[0, :, 0]
    grad = d.grad[sm.active].astype(complex)
    if bar:
        r1 = assemble(
            sm.kernel,
            jwc,
            rotc,
            trc,
            lamc,
            np.zeros(1),
            tangent=False,
            rates=rates,
            overrides={"arb_link": np.array([tau_c + 1.0])},
        ).residual
        dgrad = ((r1 - asm.residual)[0, sm.active]).imag / _H
        rhs = dk @ d_t + np.concatenate([dgrad, np.zeros(sm.n_constraints)])[None]
        dd_t = -fac.solve(rhs[:, :, None])[0, :, 0]
        grad = grad + 1j * _H * dgrad
    else:
        dd_t = np.zeros_like(d_t)
    ds_c = d_s + 1j * _H * dd_s
    dt_c = d_t + 1j * _H * dd_t
    a = -ds_c[-1]
    b = -dt_c[-1]
    c = grad @ ds_c[:na]
    e = grad @ dt_c[:na]
    spin = d.x[3:6] + 1j * _H * dspin
    return a, b, c, e, spin, jwc[0], ds_c, dt_c


def _roll_steer(am: AxleModel, parts, t_l, t_r, theta):
    """The roll steer [rad/rad] (events' definition) from both corners' (complex) parts."""
    a, b, c, e = (tuple(p[j] for p in parts) for j in range(4))
    ds, dtau = _path(am.bar_rate, a, b, c, e, t_l, t_r, theta)
    rates = []
    for i, (sm, p) in enumerate(zip(am.corners, parts, strict=True)):
        spin, jw, d_s, d_t = p[4:]
        sgn = 1.0 if i == 0 else -1.0
        dv = np.zeros(sm.nv, dtype=complex)
        dv[sm.active] = d_s[: sm.n_active] * ds[i] + sgn * d_t[: sm.n_active] * dtau
        omega = knuckle_twist(sm, jw, dv)[3:]
        rates.append(_toe_rate(sm, spin, omega))
    return 0.5 * (rates[1] - rates[0])


def _at_state(am, atol, st, theta, half, dhalf, dload0, rates):
    """Roll steer and its gradient (n,) at one roll state (``rates``: each corner's bushing
    rates of the design, or None)."""
    cd = coupled_design(am, st, atol, rates=rates)
    nl, n = atol.n_left, len(atol.components)
    k = am.bar_rate
    tn = math.tan(theta)
    dtv, jac = coupled_jacobian(st, k)
    col = jac.sum(axis=0)
    # the state's first-order change: axle load kept, half tracks and design load moved
    dh = (dload0 - cd.dload[0] - cd.dload[1] - tn * (col[1] * dhalf[1] - col[0] * dhalf[0])) / (
        col[0] + col[1]
    )
    ds = (dh - tn * dhalf[0], dh + tn * dhalf[1])
    dtau = cd.dtau + dtv[0] * ds[0] + dtv[1] * ds[1]
    tols = (atol.left, atol.right)
    real = []
    for cs, d in zip(st.corners, cd.corners, strict=True):
        real.append((cs.a, cs.b, cs.c, cs.e, d.x[3:6], cs.jw, cs.d_travel, cs.d_tau))
    value = float(np.real(_roll_steer(am, real, half[0], half[1], theta)))
    grad = np.zeros(n)
    for col_j in range(n):
        parts = []
        for i, (sm, cs, d, tol) in enumerate(
            zip(am.corners, st.corners, cd.corners, tols, strict=True)
        ):
            sgn = 1.0 if i == 0 else -1.0
            own_range = range(0, nl) if i == 0 else range(nl, n)
            own = col_j - own_range.start if col_j in own_range else None
            direction = cs.d_travel * ds[i][col_j] + cs.d_tau * sgn * dtau[col_j]
            if own is not None:
                direction = direction + d.sol[:, own]
            dspin = (
                cd.dx[i][3:6, col_j]
                + cs.dx_travel[3:6] * ds[i][col_j]
                + sgn * cs.dx_tau[3:6] * (dtau[col_j] - cd.dtau[col_j])
            )
            parts.append(
                _corner_complex(sm, cs, d, tol, own, direction, sgn * dtau[col_j], dspin, rates[i])
            )
        t_l = half[0] + 1j * _H * dhalf[0][col_j]
        t_r = half[1] + 1j * _H * dhalf[1][col_j]
        grad[col_j] = float(np.imag(_roll_steer(am, parts, t_l, t_r, theta)) / _H)
    return value, grad


def roll_steer_sensitivity(
    am: AxleModel,
    atol: AxleToleranceSpec,
    roll: np.ndarray,
    *,
    options=None,
    designs=None,
) -> AxleSensitivity:
    """Roll steer and its exact design gradients over the roll event (module docstring).

    Args:
        am: Axle built by :func:`~macpherson.axle.sensitivity.build_axle_sensitivity_model`
            with ``atol``.
        atol: The axle tolerances.
        roll: Roll angles [rad].
        options: Newton's rules for the corners.
        designs: A perturbed design of each corner, ``((q, rates) left, (q, rates)
            right)`` (:class:`~macpherson.axle.solve.AxleSolver`'s ``designs``): the roll
            event of that design (its own design state, half tracks and axle load, as the
            axle's Monte Carlo runs it) and the gradients there, its bushing rates
            included; default the nominal design.

    Returns:
        An :class:`~macpherson.axle.sensitivity.AxleSensitivity` of event ``roll`` (its
        ``travel`` the roll angles [rad]) with ``roll_steer`` [rad/rad].

    Raises:
        ModelError: no finite roll angles.
        AssemblyError, ConvergenceError: the design's axle does not reach a roll angle.
    """
    roll = np.asarray(roll, float)
    if roll.ndim != 1 or roll.size == 0 or not np.all(np.isfinite(roll)):
        raise ModelError(f"the roll angles must be finite numbers, got {roll!r}")
    solver = AxleSolver(am, options=options, designs=designs)
    rates = (None, None) if designs is None else (designs[0][1], designs[1][1])
    st0, half, states = event_states(solver, "roll", roll)
    cd0 = coupled_design(am, st0, atol, rates=rates)
    dhalf = _half_track_gradients(am, st0, cd0)
    dload0 = cd0.dload[0] + cd0.dload[1]
    rows = [
        _at_state(am, atol, st, float(th), half, dhalf, dload0, rates)
        for st, th in zip(states, roll, strict=True)
    ]
    return AxleSensitivity(
        "roll",
        am.mode,
        roll,
        atol,
        {"roll_steer": np.array([r[0] for r in rows])},
        {"roll_steer": np.array([r[1] for r in rows])},
    )
