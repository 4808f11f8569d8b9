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
in complex arithmetic: exact to rounding, no finite differences. All design columns of a
corner go through one batched assembly over its active coordinates; the bar torque enters it
real and its direction is added through ``dKKT/dtau`` at the state (one complex step on the
torque; exact: the tangent is affine in it).

At a perturbed design (``designs``: each corner's parameter coordinates and bushing rates,
what FORM's iterates need, :mod:`macpherson.axle.roll_model`) the same holds with that
design's own roll event (design state, half tracks, axle load) and its bushing rates in every
assembly and in eq. 15.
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
from macpherson.sensitivity.direct import complex_step_rates, input_directions
from macpherson.solve.assembly import assemble
from macpherson.solve.newton import active_kernel, kkt_matrix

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


def _torque_kkt(sm: SuspensionModel, d: CornerDesign, cs: CornerState, rates) -> np.ndarray:
    """d KKT / d tau (na + m, na + m) at the corner's (real) state, by the complex step on
    the bar torque (exact to rounding, no cancellation)."""
    jw, rot, tr, _ = d.kinematics
    asm = assemble(  # complex inputs: the torque's complex forces need complex arrays
        active_kernel(sm),
        jw[..., sm.active].astype(complex),
        rot.astype(complex),
        tr.astype(complex),
        cs.eq.lam[None],
        np.zeros(1),
        rates=rates,
        overrides={"arb_link": np.array([cs.tau + 1j * _H])},
    )
    return kkt_matrix(sm, asm.tangent, asm.phi_q)[0].imag / _H


def _corner_complex(
    sm: SuspensionModel,
    cs: CornerState,
    d: CornerDesign,
    tol: ToleranceSpec,
    own: np.ndarray,
    direction: np.ndarray,
    dtau_i: np.ndarray,
    dspin: np.ndarray,
    rates=None,
    dkkt_tau: np.ndarray | None = None,
):
    """One corner's inputs of the roll-steer definition moved by ``i h`` along B total
    design directions at once (one batched assembly): ``direction`` (B, n_active + m) of the
    solution, ``own`` (B,) the corner's component of each (its parameter site or bushing
    rate moves too) or -1, ``dtau_i`` (B,) of its bar torque, ``dspin`` (B, 3) of its spin
    axis (``rates``: the bushing rates of a perturbed design, or None; ``dkkt_tau``: d KKT
    / d tau at the state, :func:`_torque_kkt`, with a bar). The torque enters the assembly
    real: the tangent is affine in it, so its direction adds ``dtau_i dkkt_tau`` exactly.
    Returns complex ``(a, b, c, e, spin, jw, d_s, d_tau)``, each with the leading axis B."""
    na, nb = sm.n_active, direction.shape[0]
    act = sm.active
    jw, rot, tr, fac = d.kinematics
    u = np.zeros((nb, sm.nv))
    u[:, act] = direction[:, :na]
    kin = np.array([o >= 0 and tol.components[o].site is not None for o in own], bool)
    if kin.any():
        u[np.ix_(kin, sm.parameters)] += tol.site_matrix()[:, own[kin]].T
    jwb = np.broadcast_to(jw, (nb,) + jw.shape[1:])
    rotb = np.broadcast_to(rot, (nb,) + rot.shape[1:])
    trb = np.broadcast_to(tr, (nb,) + tr.shape[1:])
    djw, drot, dtr = input_directions(sm, jwb, rotb, trb, u)
    jwc, rotc, trc = jwb + 1j * _H * djw, rotb + 1j * _H * drot, trb + 1j * _H * dtr
    lamc = cs.eq.lam[None] + 1j * _H * direction[:, na:]
    # i h on each own bushing component's rate
    own_rows = [(r, tol.components[o]) for r, o in enumerate(own) if o >= 0]
    rates = complex_step_rates(sm, own_rows, nb, rates)
    bar = "arb_link" in sm.elements
    ov = {"arb_link": np.array([cs.tau])} if bar else None
    akern = active_kernel(sm)
    jwa = jwc[..., act]
    asm = assemble(akern, jwa, rotc, trc, lamc, np.zeros(nb), rates=rates, overrides=ov)
    dk = kkt_matrix(sm, asm.tangent, asm.phi_q).imag / _H
    if bar:
        dk = dk + dtau_i[:, None, None] * dkkt_tau[None]
    d_s, d_t = cs.d_travel, cs.d_tau
    dd_s = -fac.solve((dk @ d_s).T[None])[0].T
    grad = np.broadcast_to(d.grad[act], (nb, na)).astype(complex)
    if bar:
        r1 = assemble(
            akern,
            jwa,
            rotc,
            trc,
            lamc,
            np.zeros(nb),
            tangent=False,
            rates=rates,
            overrides={"arb_link": np.array([cs.tau + 1.0])},
        ).residual
        dgrad = (r1 - asm.residual).imag / _H  # d(dphi/dq) (B, na)
        rhs = dk @ d_t + np.concatenate([dgrad, np.zeros((nb, sm.n_constraints))], axis=1)
        dd_t = -fac.solve(rhs.T[None])[0].T
        grad = grad + 1j * _H * dgrad
    else:
        dd_t = np.zeros((nb, d_t.size))
    ds_c = d_s[None] + 1j * _H * dd_s
    dt_c = d_t[None] + 1j * _H * dd_t
    a = -ds_c[:, -1]
    b = -dt_c[:, -1]
    c = np.sum(grad * ds_c[:, :na], axis=1)
    e = np.sum(grad * dt_c[:, :na], axis=1)
    spin = d.x[3:6][None] + 1j * _H * dspin
    return a, b, c, e, spin, jwc, ds_c, dt_c


def _roll_steer(am: AxleModel, parts, t_l, t_r, theta):
    """The roll steer [rad/rad] (events' definition) from both corners' (complex) parts."""
    a, b, c, e = (tuple(p[j] for p in parts) for j in range(4))
    ds, dtau = _path(am.bar_rate, a, b, c, e, t_l, t_r, theta)
    rates = []
    for i, (sm, p) in enumerate(zip(am.corners, parts, strict=True)):
        spin, jw, d_s, d_t = p[4:]
        sgn = 1.0 if i == 0 else -1.0
        na = sm.n_active
        dv = np.zeros(np.shape(d_s)[:-1] + (sm.nv,), dtype=complex)
        dv[..., sm.active] = (
            d_s[..., :na] * np.asarray(ds[i])[..., None]
            + sgn * d_t[..., :na] * np.asarray(dtau)[..., None]
        )
        omega = knuckle_twist(sm, jw, dv)[..., 3:]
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
    parts = []
    cols = np.arange(n)
    for i, (sm, cs, d, tol) in enumerate(
        zip(am.corners, st.corners, cd.corners, tols, strict=True)
    ):
        sgn = 1.0 if i == 0 else -1.0
        mine = slice(0, nl) if i == 0 else slice(nl, n)
        own = np.full(n, -1)
        own[mine] = np.arange(len(tol.components))
        # the total direction of each column: the state's change and the own design's
        direction = np.outer(ds[i], cs.d_travel) + sgn * np.outer(dtau, cs.d_tau)
        direction[mine] += d.sol.T
        dspin = (
            cd.dx[i][3:6].T
            + np.outer(ds[i], cs.dx_travel[3:6])
            + sgn * np.outer(dtau - cd.dtau, cs.dx_tau[3:6])
        )
        dk_tau = _torque_kkt(sm, d, cs, rates[i]) if "arb_link" in sm.elements else None
        parts.append(
            _corner_complex(sm, cs, d, tol, own, direction, sgn * dtau, dspin, rates[i], dk_tau)
        )
    t_l = half[0] + 1j * _H * dhalf[0][cols]
    t_r = half[1] + 1j * _H * dhalf[1][cols]
    grad = np.imag(_roll_steer(am, parts, t_l, t_r, theta)) / _H
    return value, grad


def roll_steer_sensitivity(
    am: AxleModel,
    atol: AxleToleranceSpec,
    roll: np.ndarray,
    *,
    options=None,
    designs=None,
    event: tuple | None = None,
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
        event: That design's roll event at ``roll`` already solved, ``(design state, half
            tracks, states)`` as :func:`~macpherson.axle.events.event_states` returns it
            (default: solved here).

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
    rates = (None, None) if designs is None else (designs[0][1], designs[1][1])
    if event is None:
        event = event_states(AxleSolver(am, options=options, designs=designs), "roll", roll)
    st0, half, states = event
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
