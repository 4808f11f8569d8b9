"""The axle's static equilibrium at imposed wheel-centre heights, the bar solved exactly.

Each corner is solved by the project's one Newton (:func:`~macpherson.solve.equilibrium.
solve_equilibrium`, the driving constraint imposing its wheel travel ``s_i``) with the bar's
torque on its arm as an input (``tau_L = tau``, ``tau_R = -tau``: the potential
``1/2 k_t (phi_L - phi_R)^2`` differentiated). The bar closes the loop with one scalar
equation, ``g(tau) = tau - k_t (phi_L - phi_R) = 0``, solved by Newton with its exact
derivative ``g' = 1 - k_t (e_L + e_R)`` from the corners' tangents (``e_i = d phi_i / d
tau_i`` at fixed travel, one back-substitution on each corner's factorized KKT matrix):
quadratic convergence, to the corners' own precision. In kinematic mode the corners'
positions do not depend on ``tau`` (``e_i = 0``): one step, the bar changes loads only.

Per corner at a solution (:class:`CornerState`): the travel and torque derivatives of the
solution, the arm angle ``phi`` and its derivatives ``c = d phi / d s``, ``e = d phi /
d tau``, the wheel load ``F`` and ``a = d F / d s``, ``b = d F / d tau``. The coupled
derivatives (:func:`coupled_jacobian`) follow in closed form:
``d tau = k_t (c_L ds_L - c_R ds_R) / (1 - k_t (e_L + e_R))``,
``dF_L = a_L ds_L + b_L d tau``, ``dF_R = a_R ds_R - b_R d tau``.

``dR/dtau`` is the residual's exact derivative (the residual is linear in the torque: two
evaluations at the same configuration); it is also the gradient of ``phi`` in the
generalized coordinates, so ``c`` and ``e`` are its products with the solution's
derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from macpherson.axle.model import AxleModel
from macpherson.characteristics.features import feature_jacobian
from macpherson.exceptions import ConvergenceError, ModelError
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.solve.equilibrium import (
    Equilibrium,
    evaluate,
    factorize,
    kkt_solve,
    solve_equilibrium,
    wheel_centre_height,
)
from macpherson.solve.newton import NewtonOptions

__all__ = [
    "AxleSolver",
    "AxleState",
    "CornerState",
    "coupled_jacobian",
    "solve_corner",
]

#: Bar-torque tolerance of the outer Newton [N m] (relative to max(1, |tau|)).
TOL_TORQUE = 1e-9
#: Iteration limit of the outer Newton on the bar torque.
MAX_OUTER = 20


@dataclass(frozen=True)
class CornerState:
    """One corner's equilibrium at travel ``travel`` [m] under bar torque ``tau`` [N m].

    Attributes:
        eq: The equilibrium.
        tau: The torque input of this corner's drop link (``tau_L = tau``, ``tau_R = -tau``).
        d_travel, d_tau: Derivatives of the solution (free coordinates, multipliers) with
            respect to the travel [per m] and to ``tau`` [per N m].
        phi, c, e: Arm angle [rad], d phi/d travel [rad/m], d phi/d tau [rad/(N m)] (0 and 0
            without a bar).
        load, a, b: Wheel load [N], d load/d travel [N/m] (the corner's wheel rate, torque
            held), d load/d tau [N/(N m)].
        jw: WORLD Jacobians (6, nv) at the solution (for the screw characteristics).
        dx_travel, dx_tau: Derivatives of the 18 features with respect to the travel and tau.
    """

    eq: Equilibrium
    tau: float
    d_travel: np.ndarray
    d_tau: np.ndarray
    phi: float
    c: float
    e: float
    load: float
    a: float
    b: float
    jw: np.ndarray
    dx_travel: np.ndarray
    dx_tau: np.ndarray


def _overrides(sm: SuspensionModel, tau: float) -> dict | None:
    return {"arb_link": np.array([tau])} if "arb_link" in sm.elements else None


def solve_corner(
    sm: SuspensionModel,
    sd: SuspensionData,
    z0: float,
    travel: float,
    tau: float,
    *,
    start: tuple[np.ndarray, np.ndarray] | None = None,
    rack: tuple[int, float] | None = None,
    loads: np.ndarray | None = None,
    options: NewtonOptions | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
) -> CornerState:
    """Solve one corner at ``travel`` [m] under bar torque ``tau`` [N m] and differentiate
    (``start``: the starting ``(q, lam)``; ``rack``: ``(q index, value)`` of the held rack
    coordinate; ``loads``: external wheel loads, ``rates``: bushing rates of a perturbed
    design, as for :func:`~macpherson.solve.assembly.assemble`).

    Raises:
        AssemblyError: as :func:`~macpherson.solve.equilibrium.solve_equilibrium`.
    """
    ov = _overrides(sm, tau)
    q, lam = (sm.q0.copy(), None) if start is None else start
    if rack is not None:  # the held rack coordinate
        q = np.array(q, float)
        q[rack[0]] = rack[1]
    eq = solve_equilibrium(
        sm,
        sd,
        travel,
        q=q,
        lam=lam,
        z_design=z0,
        rates=rates,
        loads=loads,
        overrides=ov,
        options=options,
    )
    ev = evaluate(sm, sd, eq.q, eq.lam, z0 + travel, rates=rates, loads=loads, overrides=ov)
    factorize(sm, sd, ev, travel=travel)
    na, m = sm.n_active, sm.n_constraints
    e_rhs = np.zeros(na + m)
    e_rhs[-1] = 1.0  # d(Phi_drive)/d(travel) = -1 (as the sweep's derivative)
    d_s = kkt_solve(sd, e_rhs)
    jw = np.reshape(sd.data.J, (6, sm.nv)).copy()
    jx = feature_jacobian(sm, sd)[:, sm.active]
    if ov is None:
        d_t = np.zeros(na + m)
        phi = c = e = 0.0
    else:
        r1 = evaluate(
            sm,
            sd,
            eq.q,
            eq.lam,
            z0 + travel,
            tangent=False,
            rates=rates,
            loads=loads,
            overrides={"arb_link": np.array([tau + 1.0])},
        ).residual
        grad = (r1 - ev.residual)[sm.active]  # dR/dtau = d phi/dq (linear in tau)
        d_t = -kkt_solve(sd, np.concatenate([grad, np.zeros(m)]))
        phi = float(sm.kernel.kinds["arb_link"].angles(ev.aux["points"])[0][0])
        c = float(grad @ d_s[:na])
        e = float(grad @ d_t[:na])
    return CornerState(
        eq,
        float(tau),
        d_s,
        d_t,
        phi,
        c,
        e,
        eq.wheel_load,
        float(-d_s[-1]),
        float(-d_t[-1]),
        jw,
        jx @ d_s[:na],
        jx @ d_t[:na],
    )


def _with_params(q: np.ndarray, design_q: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``q`` with the parameter coordinates ``idx`` of ``design_q``."""
    if not idx.size:
        return q
    q = np.array(q, float)
    q[idx] = design_q[idx]
    return q


def _predict(sm: SuspensionModel, st: CornerState, ds: float, dtau: float):
    na = sm.n_active
    step = st.d_travel * ds + st.d_tau * dtau
    dv = np.zeros(sm.nv)
    dv[sm.active] = step[:na]
    return pin.integrate(sm.model, st.eq.q, dv), st.eq.lam + step[na:]


@dataclass(frozen=True)
class AxleState:
    """The axle's equilibrium at wheel travels ``(s_L, s_R)`` [m].

    Attributes:
        travel: ``(s_L, s_R)`` [m].
        rack: Rack travel [m] (along the right corner's rack axis; 0 without a rack).
        tau: Bar torque [N m] (``k_t (phi_L - phi_R)``; 0 without a bar).
        left, right: The corners' states.
        iterations: Outer Newton iterations on the bar torque.
        residual: ``|g(tau)|`` at the solution [N m].
        loads: The external wheel loads on both wheels (2, 6), or None.
    """

    travel: tuple[float, float]
    rack: float
    tau: float
    left: CornerState
    right: CornerState
    iterations: int
    residual: float
    loads: np.ndarray | None = None

    @property
    def corners(self) -> tuple[CornerState, CornerState]:
        """``(left, right)``."""
        return self.left, self.right


def coupled_jacobian(st: AxleState, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact derivatives of the coupled solution with respect to ``(s_L, s_R)``: the bar
    torque's (2,) [N m/m] and the wheel loads' (2, 2) [N/m] (rows left, right)."""
    lf, rt = st.left, st.right
    den = 1.0 - rate * (lf.e + rt.e)
    dtau = np.array([rate * lf.c, -rate * rt.c]) / den
    jac = np.array(
        [
            [lf.a + lf.b * dtau[0], lf.b * dtau[1]],
            [-rt.b * dtau[0], rt.a - rt.b * dtau[1]],
        ]
    )
    return dtau, jac


class AxleSolver:
    """Continuation of the axle's equilibrium: each solve starts from the last one's
    first-order prediction (the corners' travel and torque derivatives).

    Args:
        am: The axle model.
        options: Newton's rules for the corners.
        designs: A perturbed design of each corner, ``((q, rates) left, (q, rates) right)``:
            its configuration with the parameter coordinates set (the start) and its bushing
            rates or None (:meth:`macpherson.sensitivity.perturbed.DesignMap.apply`); travel
            stays measured from the nominal design heights. A start predicted from a state
            (``last``, e.g. the nominal design's at that position) takes the design's
            parameter coordinates.
    """

    def __init__(
        self, am: AxleModel, *, options: NewtonOptions | None = None, designs=None
    ) -> None:
        self.am = am
        self.designs = designs
        # the parameter coordinates of each corner: a design's values replace a predicted
        # start's (a start predicted from another design's state, e.g. the nominal one)
        self._params = tuple(
            np.array(
                [
                    sm.model.joints[j].idx_q
                    for j, name in enumerate(sm.model.names)
                    if name.startswith("param:")
                ],
                int,
            )
            for sm in am.corners
        )
        self.data = (am.left.create_data(), am.right.create_data())
        self.z0 = tuple(
            wheel_centre_height(sm, sd, sm.q0) for sm, sd in zip(am.corners, self.data, strict=True)
        )
        opt = NewtonOptions() if options is None else options
        self.options = replace(opt, check_singular=False)
        self.last: AxleState | None = None

    def _corners(self, s, tau, starts, rack, loads):
        racks = (None, None)
        if self.am.rack is not None:
            racks = tuple((iq, f * rack) for iq, f in self.am.rack)
        designs = self.designs or ((None, None), (None, None))
        starts = tuple(
            st if st is None or dq is None else (_with_params(st[0], dq, ip), st[1])
            for st, (dq, _), ip in zip(starts, designs, self._params, strict=True)
        )
        return tuple(
            solve_corner(
                sm,
                sd,
                z0,
                float(si),
                ti,
                start=(dq, None) if st is None and dq is not None else st,
                rack=rk,
                loads=loads,
                options=self.options,
                rates=dr,
            )
            for sm, sd, z0, si, ti, st, rk, (dq, dr) in zip(
                self.am.corners,
                self.data,
                self.z0,
                s,
                (tau, -tau),
                starts,
                racks,
                designs,
                strict=True,
            )
        )

    def solve(
        self,
        s_left: float,
        s_right: float,
        *,
        rack: float = 0.0,
        loads: np.ndarray | None = None,
        restart: bool = False,
    ) -> AxleState:
        """The axle's equilibrium at wheel travels ``s_left``, ``s_right`` [m] and rack
        travel ``rack`` [m] (held; along the right corner's rack axis), with the same
        external ``loads`` (2, 6) on both wheels (world: the same direction on both, see
        :func:`~macpherson.events.loads.load_array`).

        Raises:
            AssemblyError: a corner cannot reach its position; ConvergenceError: the bar
                torque does not converge.
        """
        s = (float(s_left), float(s_right))
        k = self.am.bar_rate
        last = None if restart else self.last
        if last is None:
            tau = 0.0
            starts = (None, None)
        else:
            dtau, _ = coupled_jacobian(last, k) if self.am.has_bar else (np.zeros(2), None)
            ds = np.subtract(s, last.travel)
            tau = last.tau + float(dtau @ ds)
            starts = tuple(
                _predict(sm, cs, float(d), sgn * (tau - last.tau))
                for sm, cs, d, sgn in zip(
                    self.am.corners, last.corners, ds, (1.0, -1.0), strict=True
                )
            )
        if rack != 0.0 and self.am.rack is None:
            raise ModelError(f"{self.am.spec.path}: the corners have no rack to steer")
        cl, cr = self._corners(s, tau, starts, rack, loads)
        it, g = 0, 0.0
        if self.am.has_bar:
            for it in range(1, MAX_OUTER + 1):  # noqa: B007 - the count is reported
                g = tau - k * (cl.phi - cr.phi)
                if abs(g) <= TOL_TORQUE * max(1.0, abs(tau)):
                    break
                step = -g / (1.0 - k * (cl.e + cr.e))
                tau += step
                starts = (
                    _predict(self.am.left, cl, 0.0, step),
                    _predict(self.am.right, cr, 0.0, -step),
                )
                cl, cr = self._corners(s, tau, starts, rack, loads)
            else:
                raise ConvergenceError(
                    f"bar torque did not converge (|g| = {abs(g):.3g} N m)",
                    travel=s[0],
                    iterations=it,
                )
        st = AxleState(s, float(rack), float(tau), cl, cr, it, float(abs(g)), loads)
        self.last = st
        return st
