"""Static equilibrium of a suspension at one wheel-travel position.

Unknowns: the free coordinates ``q`` (on the configuration manifold, steps through
``pin.integrate``) and the multipliers ``lam`` of the loop closures and of the driving
constraint that imposes the wheel-centre height. Equations (paper eq. 7-8):

    Phi(q) = 0,            Phi = [closure residuals; z_E(q) - z_target]
    R(q, lam) = Phi_q^T lam - Q(q) = 0,

with ``Q`` the generalized forces of bushings, springs and external loads. Newton's matrix
(the KKT matrix) ``[[ R_q, Phi_q^T ], [ Phi_q, 0 ]]`` is assembled from the exact world-frame
tangent of :mod:`macpherson.solve.assembly` (the same batched assembly for one configuration and
for many). This module is the one-position face of the numerical core: :func:`evaluate` and
:func:`solve_equilibrium` are the batched :func:`~macpherson.solve.assembly.assemble` and
:func:`~macpherson.solve.newton.newton` with a batch of one. The multiplier of the driving
constraint is minus the vertical wheel load.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from macpherson.exceptions import ConvergenceError
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.solve.assembly import assemble, gather
from macpherson.solve.newton import NewtonOptions, is_singular, kkt_matrix, lu_factor, newton

__all__ = [
    "Evaluation",
    "Equilibrium",
    "evaluate",
    "solve_equilibrium",
    "wheel_centre_height",
    "factorize",
    "kkt_solve",
    "is_singular",
    "NewtonOptions",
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
    overrides: dict | None = None,
) -> Evaluation:
    """Residuals of the equilibrium equations and their exact derivatives at one
    configuration (the batched :func:`~macpherson.solve.assembly.assemble` with a batch of one;
    ``sd`` is left with the kinematics and Jacobians of ``q``).

    Args:
        sm, sd: Model and workspace.
        q: Configuration (nq,).
        lam: Multipliers (m,), closures then the driving constraint.
        z_target: Imposed wheel-centre height [m].
        tangent: Also compute ``dR/dq``.
        rates: Optional ``(kt, kr)`` arrays (n_bushings, 3) [N/m, N m/rad] replacing the
            model's bushing rates (a sample of the stiffness design variables).
        loads: Optional (2, 6) external wheel loads (see
            :func:`~macpherson.solve.assembly.assemble`).
        overrides: Per-kind element inputs (see :func:`~macpherson.solve.assembly.assemble`).
    """
    jw, rot, tr = gather(sm.kernel, sm.model, sd.data, q)
    a = assemble(
        sm.kernel,
        jw[0],
        rot[0],
        tr[0],
        np.asarray(lam, float),
        float(z_target),
        tangent=tangent,
        rates=rates,
        loads=loads,
        overrides=overrides,
    )
    return Evaluation(a.residual, a.phi, a.phi_q, a.tangent, a.q_forces, a.aux)


def _single(a) -> Evaluation:
    """The first configuration of a batched assembly as an :class:`Evaluation`."""
    aux = {k: v[0] for k, v in a.aux.items()}
    return Evaluation(
        a.residual[0],
        a.phi[0],
        a.phi_q[0],
        None if a.tangent is None else a.tangent[0],
        a.q_forces[0],
        aux,
    )


def factorize(
    sm: SuspensionModel, sd: SuspensionData, ev: Evaluation, *, travel: float = float("nan")
) -> np.ndarray:
    """Assemble the Newton (KKT) matrix of an evaluation (with its tangent), factorize it
    into ``sd`` (for :func:`kkt_solve`) and return it (na + m, na + m).

    Raises:
        SingularConfigurationError: the matrix is exactly singular.
    """
    kkt = kkt_matrix(sm, ev.tangent[None], ev.phi_q[None])
    f = lu_factor(kkt, travel=np.array([travel]))
    sd.lu, sd.piv = f.lu[0], f.piv[0]
    return kkt[0]


def kkt_solve(sd: SuspensionData, rhs: np.ndarray) -> np.ndarray:
    """Solve with the last factorized KKT matrix (``rhs``: (n,) or (n, k))."""
    x, info = lapack.dgetrs(sd.lu, sd.piv, rhs)
    if info != 0:  # pragma: no cover - dgetrs only fails on bad arguments
        raise RuntimeError(f"dgetrs info={info}")
    return x


def solve_equilibrium(
    sm: SuspensionModel,
    sd: SuspensionData,
    travel: float,
    *,
    q: np.ndarray | None = None,
    lam: np.ndarray | None = None,
    z_design: float | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    loads: np.ndarray | None = None,
    overrides: dict | None = None,
    options: NewtonOptions | None = None,
) -> Equilibrium:
    """Newton solve of the static equilibrium at one wheel travel (:func:`~macpherson.solve.newton.
    newton` with a batch of one).

    Args:
        sm, sd: Model and workspace (the workspace keeps the factorized KKT matrix of the
            solution's last evaluated iterate, for sensitivities and continuation).
        travel: Wheel-centre height above design [m].
        q, lam: Starting point (default: design configuration, zero multipliers).
        z_design: Design wheel-centre height [m] (default: computed from ``sm.q0``).
        rates: Bushing rates replacing the model's (see :func:`evaluate`).
        loads: External wheel loads (see :func:`evaluate`).
        overrides: Per-kind element inputs (see :func:`evaluate`).
        options: Tolerances, iteration limit, damping, chord steps
            (:class:`~macpherson.solve.newton.NewtonOptions`).

    Returns:
        The equilibrium; ``evaluation`` is the assembly at its last evaluated iterate
        (within the last accepted step of ``q``).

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
    res = newton(
        sm,
        sd.data,
        q[None],
        lam[None],
        np.array([z_design + travel]),
        np.array([float(travel)]),
        options=options,
        rates=rates,
        loads=loads,
        overrides=overrides,
        columns="all",  # the evaluation returned is the full one
    )
    sd.lu, sd.piv = res.factors.lu[0], res.factors.piv[0]
    return Equilibrium(
        res.q[0],
        res.lam[0],
        float(travel),
        True,
        int(res.iterations[0]),
        float(res.residual[0]),
        _single(res.assembly),
    )
