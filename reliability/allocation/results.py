"""Frozen records of a tolerance allocation and the independent check of an allocation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from ..results import FrozenResult
from .checks import check_target
from .problem import AllocationProblem

__all__ = [
    "AllocationCheck",
    "AllocationRecord",
    "AllocationResult",
    "allocation_result",
    "verify_allocation",
]


@dataclass(frozen=True, eq=False)
class AllocationRecord(FrozenResult):
    """One optimizer iteration (record 0 is the start point).

    Attributes:
        iteration: 0 for the start point, then 1, 2, ... (counted across continuation stages).
        objective: Objective of the formulation: ``Cost`` for min-cost, ``I`` with the true
            ``min`` for target matching (:func:`~reliability.target_deviation_index`).
        cost: ``Cost(T)``.
        min_reliability: ``Rmin_r``, shape ``(n_r,)``.
        tolerances: ``T`` of the iterate (clipped to the bounds), shape ``(n_v,)``.
    """

    iteration: int
    objective: float
    cost: float
    min_reliability: NDArray[np.float64]
    tolerances: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class AllocationResult(FrozenResult):
    """Result of :func:`allocate_min_cost` or :func:`allocate_target_matching`.

    A result with ``success=False`` holds the last iterate, not an optimum; ``message`` says
    why (optimizer failure, violated reliability constraint or cost cap).

    Attributes:
        success: The optimizer converged *and* the final point was verified feasible (every
            ``R[r, p] >= target - feasibility_tol`` for min-cost; ``Cost <= cap`` for target
            matching; bounds for both).
        message: Optimizer message, followed by the verification outcome.
        formulation: ``"min_cost"`` or ``"target_matching"``.
        method: The scipy method, e.g. ``"SLSQP"``.
        target: Target reliability.
        T0: Start tolerances.
        T_opt: Final tolerances.
        cost_initial: ``Cost(T0)``.
        cost_optimal: ``Cost(T_opt)``.
        min_reliability_initial: ``Rmin_r(T0)``, shape ``(n_r,)``.
        min_position_initial: Positions of those minima, shape ``(n_r,)``.
        min_reliability_optimal: ``Rmin_r(T_opt)``.
        min_position_optimal: Positions of those minima.
        objective_initial: Formulation objective at ``T0`` (``Cost`` or ``I`` with true min).
        objective_optimal: Formulation objective at ``T_opt``.
        worst_margin: ``min_{r,p} (R[r, p](T_opt) - target)``.
        iterations: Optimizer iterations (summed over continuation stages).
        n_evaluations: Objective evaluations.
        history: Per-iteration records, record 0 at ``T0``.
        cost_cap: The cost cap (target matching), else None.
        rho: KS sharpness of the last stage (target matching with ``n_p > 1``), else None.
        ks_gap: Bound ``log(n_p)/rho`` on ``Rmin - KS`` at the last stage, else None.
        variable_names: Names of the variables.
        response_names: Names of the responses.
    """

    success: bool
    message: str
    formulation: str
    method: str
    target: float
    T0: NDArray[np.float64]
    T_opt: NDArray[np.float64]
    cost_initial: float
    cost_optimal: float
    min_reliability_initial: NDArray[np.float64]
    min_position_initial: NDArray[np.int64]
    min_reliability_optimal: NDArray[np.float64]
    min_position_optimal: NDArray[np.int64]
    objective_initial: float
    objective_optimal: float
    worst_margin: float
    iterations: int
    n_evaluations: int
    history: tuple[AllocationRecord, ...]
    cost_cap: float | None = None
    rho: float | None = None
    ks_gap: float | None = None
    variable_names: tuple[str, ...] = ()
    response_names: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class AllocationCheck(FrozenResult):
    """Independent verification of a tolerance vector (:func:`verify_allocation`).

    Attributes:
        reliability: ``R[r, p]``, shape ``(n_r, n_p)``.
        min_reliability: ``Rmin_r``, shape ``(n_r,)``.
        min_position: Position of each minimum, shape ``(n_r,)``.
        worst_margin: ``min_{r,p} (R[r, p] - target)``.
        worst_response: Response index of the worst margin.
        worst_position: Position index of the worst margin.
        cost: ``Cost(T)``.
        within_bounds: ``t_min <= T <= t_max`` (to ``1e-12`` relative).
        feasible: ``within_bounds`` and ``worst_margin >= -tol``.
        target: The target used.
        tol: The tolerance used.
    """

    reliability: NDArray[np.float64]
    min_reliability: NDArray[np.float64]
    min_position: NDArray[np.int64]
    worst_margin: float
    worst_response: int
    worst_position: int
    cost: float
    within_bounds: bool
    feasible: bool
    target: float
    tol: float


def verify_allocation(
    problem: AllocationProblem, T: ArrayLike, *, target: float, tol: float = 1e-9
) -> AllocationCheck:
    """Recompute every ``R[r, p]`` at ``T`` and compare with ``target``.

    Args:
        problem: The allocation problem.
        T: Tolerances, shape ``(n_v,)``.
        target: Target reliability in ``(0, 1)``.
        tol: Allowed shortfall: feasible if ``R[r, p] >= target - tol`` everywhere.

    Returns:
        :class:`AllocationCheck`.
    """
    target = check_target(target)
    if not (isinstance(tol, int | float) and tol >= 0):
        raise InputError(f"verify_allocation: tol must be >= 0, got tol={tol!r}")
    t = problem.check_tolerances(T)
    rel = problem.reliability(t)
    margin = rel - target
    r, p = np.unravel_index(int(np.argmin(margin)), margin.shape)
    slack = 1e-12 * np.maximum(problem.t_max, 1.0)
    within = bool(np.all(t >= problem.t_min - slack) and np.all(t <= problem.t_max + slack))
    worst = float(margin[r, p])
    return AllocationCheck(
        reliability=rel,
        min_reliability=np.min(rel, axis=1),
        min_position=np.argmin(rel, axis=1),
        worst_margin=worst,
        worst_response=int(r),
        worst_position=int(p),
        cost=problem.cost(t),
        within_bounds=within,
        feasible=within and worst >= -tol,
        target=target,
        tol=float(tol),
    )


def allocation_result(
    problem: AllocationProblem,
    check: AllocationCheck,
    *,
    success: bool,
    message: str,
    formulation: str,
    method: str,
    target: float,
    T0: NDArray[np.float64],
    T_opt: NDArray[np.float64],
    cost_initial: float,
    objective_initial: float,
    objective_optimal: float,
    iterations: int,
    n_evaluations: int,
    history: tuple[AllocationRecord, ...],
    cost_cap: float | None = None,
    rho: float | None = None,
    ks_gap: float | None = None,
) -> AllocationResult:
    """The :class:`AllocationResult` of a formulation: the final point's cost, minima and worst
    margin from its ``check`` (:func:`verify_allocation` at ``T_opt``), the minima at ``T0``
    and the problem's names; the other fields as given (as in :class:`AllocationResult`)."""
    rmin0, pos0 = problem.min_reliability(T0)
    return AllocationResult(
        success=success,
        message=message,
        formulation=formulation,
        method=method,
        target=target,
        T0=T0,
        T_opt=T_opt,
        cost_initial=cost_initial,
        cost_optimal=check.cost,
        min_reliability_initial=rmin0,
        min_position_initial=pos0,
        min_reliability_optimal=check.min_reliability,
        min_position_optimal=check.min_position,
        objective_initial=objective_initial,
        objective_optimal=objective_optimal,
        worst_margin=check.worst_margin,
        iterations=iterations,
        n_evaluations=n_evaluations,
        history=history,
        cost_cap=cost_cap,
        rho=rho,
        ks_gap=ks_gap,
        variable_names=problem.variable_names,
        response_names=problem.response_names,
    )
