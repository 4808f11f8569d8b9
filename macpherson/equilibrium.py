"""Static equilibrium of a suspension at one wheel-travel position.

Unknowns: the free coordinates ``q`` (on the configuration manifold, steps through
``pin.integrate``) and the multipliers ``lam`` of the loop closures and of the driving
constraint that imposes the wheel-centre height. Equations (paper eq. 7-8):

    Phi(q) = 0,            Phi = [closure residuals; z_E(q) - z_target]
    R(q, lam) = Phi_q^T lam - Q(q) = 0,

with ``Q`` the generalized forces of bushings and springs. Newton's matrix (the KKT matrix)

    [[ R_q, Phi_q^T ], [ Phi_q, 0 ]]

is assembled from exact derivatives: Pinocchio's ``computeStaticTorqueDerivatives`` for the
Jacobian-transpose term with wrenches held in the joint frames, plus the element stiffness and
the rotation of world-fixed forces (:mod:`macpherson.forces`). The multiplier of the driving
constraint is minus the vertical wheel load.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .exceptions import ConvergenceError, SingularConfigurationError
from .model import SuspensionData, SuspensionModel

__all__ = [
    "Evaluation",
    "Equilibrium",
    "evaluate",
    "solve_equilibrium",
    "wheel_centre_height",
    "kkt_solve",
    "is_singular",
]


@dataclass(frozen=True)
class Evaluation:
    """Residuals and exact derivatives at one ``(q, lam)``, over the full tangent space
    (free, locked and parameter coordinates alike).

    Attributes:
        residual: ``R = Phi_q^T lam - Q`` (nv,) [N or N m].
        phi: Constraint residual (m,) [m]; the last row is the driving constraint.
        phi_q: Constraint Jacobian (m, nv).
        tangent: ``dR/dq`` (nv, nv) at fixed ``lam`` (only when requested).
        q_forces: Generalized forces ``Q`` of the elements (nv,).
        aux: Intermediates (world points, point Jacobians, bushing kinematics) reused by
            the characteristics and the sensitivities.
    """

    residual: np.ndarray
    phi: np.ndarray
    phi_q: np.ndarray
    tangent: np.ndarray | None
    q_forces: np.ndarray
    aux: dict = field(default_factory=dict, repr=False)


@dataclass(frozen=True)
class Equilibrium:
    """A converged (or failed) static equilibrium.

    Attributes:
        q: Configuration (nq,).
        lam: Multipliers (m,): closures then the driving constraint.
        travel: Wheel travel [m] (wheel-centre height above its design value).
        converged: Whether the tolerances were met.
        iterations: Newton iterations.
        residual_norm: Max-norm of ``[R_free; Phi]`` at the solution.
        evaluation: Residuals and derivatives at the solution.
    """

    q: np.ndarray
    lam: np.ndarray
    travel: float
    converged: bool
    iterations: int
    residual_norm: float
    evaluation: Evaluation

    @property
    def wheel_load(self) -> float:
        """Vertical force of the ground on the wheel [N] (positive upward)."""
        return -float(self.lam[-1])


def _jacobians(sm: SuspensionModel, sd: SuspensionData, joints) -> dict[int, np.ndarray]:
    out = {}
    for j in joints:
        if j not in out:
            out[j] = (
                pin.getJointJacobian(sm.model, sd.data, j, pin.LOCAL)
                if j > 0
                else np.zeros((6, sm.nv))
            )
    return out


def wheel_centre_height(sm: SuspensionModel, sd: SuspensionData, q: np.ndarray) -> float:
    """Wheel-centre height [m] at configuration ``q``."""
    pin.forwardKinematics(sm.model, sd.data, q)
    a = sm.wheel_centre
    return float(sd.data.oMi[a.joint].act(a.point)[2])


def evaluate(
    sm: SuspensionModel,
    sd: SuspensionData,
    q: np.ndarray,
    lam: np.ndarray,
    z_target: float,
    *,
    tangent: bool = True,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    loads: np.ndarray | None = None,
) -> Evaluation:
    """Residuals of the equilibrium equations and their exact derivatives.

    Args:
        sm, sd: Model and workspace.
        q: Configuration (nq,).
        lam: Multipliers (m,), closures then the driving constraint.
        z_target: Imposed wheel-centre height [m].
        tangent: Also compute ``dR/dq``.
        rates: Optional ``(kt, kr)`` arrays (n_bushings, 3) [N/m, N m/rad] replacing the
            model's bushing rates (a sample of the stiffness design variables).
        loads: Optional (2, 6) external wheel loads (see :meth:`Kernel.evaluate`).
    """
    pin.computeJointJacobians(sm.model, sd.data, q)
    residual, q_forces, phi, phi_q, k, aux = sm.kernel.evaluate(
        sd.data, lam, z_target, tangent=tangent, rates=rates, loads=loads
    )
    return Evaluation(residual, phi, phi_q, k, q_forces, aux)


def _assemble_kkt(sm: SuspensionModel, sd: SuspensionData, ev: Evaluation) -> np.ndarray:
    a = sm.active
    na = a.size
    kkt = sd.kkt
    kkt[:na, :na] = ev.tangent[np.ix_(a, a)]
    kkt[:na, na:] = ev.phi_q[:, a].T
    kkt[na:, :na] = ev.phi_q[:, a]
    kkt[na:, na:] = 0.0
    return kkt


def is_singular(kkt: np.ndarray, *, rtol: float = 1e-12, zero: float = 1e-14) -> bool:
    """Whether a KKT matrix is numerically singular, independent of its mixed units.

    A row or column whose entries are all below ``zero`` times the largest entry of the
    matrix (roundoff zero) is an unrestrained motion (or a redundant constraint); otherwise
    the matrix is
    equilibrated (Ruiz scaling) and its LAPACK reciprocal condition number compared with
    ``rtol``.
    """
    a = np.abs(kkt)
    big = a.max()
    if big == 0.0 or np.any(a.max(axis=0) < zero * big) or np.any(a.max(axis=1) < zero * big):
        return True
    b = kkt.copy()
    for _ in range(8):
        r = 1.0 / np.sqrt(np.abs(b).max(axis=1))
        c = 1.0 / np.sqrt(np.abs(b).max(axis=0))
        b = r[:, None] * b * c[None, :]
    lu, _, info = lapack.dgetrf(b)
    if info != 0:
        return True
    rcond, _ = lapack.dgecon(lu, np.abs(b).sum(axis=0).max(), norm="1")
    return bool(rcond < rtol)


def _singular_error(travel: float, res: float, it: int) -> SingularConfigurationError:
    return SingularConfigurationError(
        "the equilibrium matrix is singular (a motion is unrestrained, a constraint is "
        "redundant, or the mechanism is at a dead point)",
        travel=travel,
        residual=res,
        iterations=it,
    )


def _factorize(sd: SuspensionData, kkt: np.ndarray, travel: float, res: float, it: int) -> None:
    lu, piv, info = lapack.dgetrf(kkt)
    if info != 0:
        raise _singular_error(travel, res, it)
    sd.lu, sd.piv = lu, piv


def kkt_solve(sd: SuspensionData, rhs: np.ndarray) -> np.ndarray:
    """Solve with the last factorized KKT matrix (``rhs``: (n,) or (n, k))."""
    x, info = lapack.dgetrs(sd.lu, sd.piv, rhs)
    if info != 0:  # pragma: no cover - dgetrs only fails on bad arguments
        raise RuntimeError(f"dgetrs info={info}")
    return x


def _scatter(sm: SuspensionModel, dv_active: np.ndarray) -> np.ndarray:
    dv = np.zeros(sm.nv)
    dv[sm.active] = dv_active
    return dv


def solve_equilibrium(
    sm: SuspensionModel,
    sd: SuspensionData,
    travel: float,
    *,
    q: np.ndarray | None = None,
    lam: np.ndarray | None = None,
    z_design: float | None = None,
    tol_force: float = 1e-7,
    tol_position: float = 1e-11,
    tol_step: float = 1e-13,
    max_iter: int = 30,
    max_step: float = 0.05,
    check_singular: bool = True,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    chord: bool = False,
    factorized: bool = False,
    chord_contraction: float = 0.1,
    loads: np.ndarray | None = None,
) -> Equilibrium:
    """Newton solve of the static equilibrium at one wheel travel.

    Args:
        sm, sd: Model and workspace (the workspace keeps the factorized KKT matrix of the
            solution, for sensitivities and continuation).
        travel: Wheel-centre height above design [m].
        q, lam: Starting point (default: design configuration, zero multipliers).
        z_design: Design wheel-centre height [m] (default: computed from ``sm.q0``).
        tol_force: Tolerance on the free-coordinate force residual [N, N m].
        tol_position: Tolerance on the constraint residual [m].
        tol_step: A Newton step below this [m, rad] is roundoff: the iterate is accepted
            (stiff elements can keep the force residual above ``tol_force``).
        max_iter: Newton iteration limit.
        max_step: Largest allowed norm of one step in the free coordinates [m or rad];
            longer steps are scaled down (damping far from the solution).
        rates: Bushing rates replacing the model's (see :func:`evaluate`).
        loads: External wheel loads (see :func:`evaluate`).
        check_singular: Check the first Newton matrix for singularity (an unrestrained
            motion) with :func:`is_singular`; a failed solve is always checked.
        chord: Factorize the Newton matrix once (at the starting point, e.g. a predictor)
            and take chord steps with it, refreshing it only when a step fails to contract
            by ``1 / chord_contraction`` (used for perturbed designs near a nominal one).

    Both iterations accept on step size: when the last step ``d_k`` and the one before
    satisfy ``|d_k|^2 / |d_(k-1)| <= tol_position / 10`` (an upper estimate of the remaining
    error of a contracting iteration), ``q + d_k`` is returned without a further evaluation;
    ``evaluation`` then belongs to the previous iterate (with Newton, also the factorization
    left in ``sd``, within ``|d_k|`` of the solution).
        chord_contraction: With ``chord``, re-evaluate the tangent and refactorize when a
            step is larger than this fraction of the previous one.
        factorized: With ``chord``, start from the Newton matrix already factorized in
            ``sd`` (e.g. the nominal design's, for a perturbed design near it) instead of
            evaluating a tangent at the starting point.

    Raises:
        ConvergenceError: no convergence within ``max_iter`` (travel out of reach).
        SingularConfigurationError: singular Newton matrix.
    """
    if not np.isfinite(travel):
        raise ConvergenceError(f"travel = {travel!r} is not a finite number")
    q = sm.q0.copy() if q is None else np.array(q, float)
    lam = np.zeros(sm.n_constraints) if lam is None else np.array(lam, float)
    if z_design is None:
        z_design = wheel_centre_height(sm, sd, sm.q0)
    target = z_design + travel
    na = sm.n_active
    res = np.inf
    kkt = None
    refresh = not (chord and factorized and sd.lu is not None)
    prev = np.inf
    for it in range(max_iter + 1):
        ev = evaluate(sm, sd, q, lam, target, rates=rates, tangent=refresh, loads=loads)
        r = np.concatenate([ev.residual[sm.active], ev.phi])
        if not np.all(np.isfinite(r)):
            raise ConvergenceError("residual is not finite", travel=travel, iterations=it)
        res_f = float(np.max(np.abs(r[:na]))) if na else 0.0
        res_p = float(np.max(np.abs(ev.phi)))
        res = max(res_f, res_p)
        if refresh:
            kkt = _assemble_kkt(sm, sd, ev)
            if it == 0 and check_singular and is_singular(kkt):
                raise _singular_error(travel, res, it)
            _factorize(sd, kkt, travel, res, it)
        if res_f <= tol_force and res_p <= tol_position:
            return Equilibrium(q, lam, travel, True, it, res, ev)
        if it == max_iter:
            break
        step = -kkt_solve(sd, r)
        dv = step[:na]
        size = float(np.max(np.abs(dv))) if na else 0.0
        if it > 0 and res_p <= 10.0 * tol_position and size <= tol_step:
            # roundoff-limited: very stiff elements turn 1e-16 m into more than tol_force
            return Equilibrium(q, lam, travel, True, it, res, ev)
        nrm = float(np.linalg.norm(dv))
        scale = 1.0 if nrm <= max_step else max_step / nrm
        q = pin.integrate(sm.model, q, _scatter(sm, scale * dv))
        lam = lam + scale * step[na:]
        if scale == 1.0 and it > 0 and size * size <= 0.1 * tol_position * prev:
            # contracting fast enough that the remaining error is below tol_position / 10:
            # accept on step size (Newton: the factorization in sd is from the iterate just
            # before, within |d_k| of the solution)
            return Equilibrium(q, lam, travel, True, it + 1, res, ev)
        if chord:
            refresh = size > chord_contraction * prev
        prev = size
    if kkt is not None and is_singular(kkt):
        raise _singular_error(travel, res, max_iter)
    raise ConvergenceError(
        "Newton did not converge (the travel may be out of the mechanism's reach)",
        travel=travel,
        residual=res,
        iterations=max_iter,
    )
