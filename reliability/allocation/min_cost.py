"""The standard formulation: the cheapest tolerances meeting the target reliability at every
response and position (a convex problem in ``log T``)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from .checks import check_solver_options, check_target
from .problem import AllocationProblem
from .results import AllocationResult, allocation_result, verify_allocation
from .solver import (
    RESTORE_TOL,
    IterationRecorder,
    LogScale,
    minimize_scaled,
    report_failure,
    start_tolerances,
)

__all__ = ["allocate_min_cost"]

_METHODS = ("SLSQP", "trust-constr")


def allocate_min_cost(
    problem: AllocationProblem,
    *,
    target: float,
    T0: ArrayLike | None = None,
    method: str = "SLSQP",
    constraint: str = "variance",
    tol: float = 1e-12,
    max_iter: int = 500,
    feasibility_tol: float = 1e-9,
    on_failure: str = "warn",
) -> AllocationResult:
    """Cheapest tolerances meeting the target reliability at every response and position.

    .. math::

        \\min_T \\; \\sum_v w_v / T_v \\quad \\text{s.t.} \\quad R_{rp}(T) \\ge R_t \\;
        \\forall r, p, \\qquad T_{min} \\le T \\le T_{max}.

    One smooth constraint per ``(r, p)``, no ``min``: exact. The optimizer works in
    ``x_v = log(T_v / T0_v)`` with the objective ``Cost(T) / Cost(T0)``
    (``dCost/dx_v = -w_v / T_v``). ``constraint="variance"`` (default) uses the equivalent
    ``c_rp = log(sigma*_rp^2) - log(sigma_Y,rp^2) >= 0`` (``sigma*`` from
    :meth:`AllocationProblem.admissible_std`, ``dc/dx_v = -2 s_rpv T_v^2 / sigma_Y^2``), which
    makes the problem convex; ``constraint="reliability"`` uses
    ``c_rp = (R_rp - target) / (1 - target) >= 0`` with ``dR/dx_v = T_v dR/dT_v``.
    Both have analytic Jacobians and the same solution.

    Before optimizing, ``R`` is evaluated at ``T = t_min``: ``R`` decreases with every ``T_v``,
    so if some ``R_rp(t_min) < target`` no allocation can meet the target and
    :class:`~reliability.InputError` names that response and position. After optimizing, the
    point is clipped to the bounds; if it exceeds some ``sigma*`` by at most ``1e-6`` relative
    (optimizer tolerance) it is scaled by ``min(sigma*/sigma_Y)`` (which raises every ``R``,
    never below ``t_min``). It is then verified with :func:`verify_allocation`: success requires
    the optimizer's success *and* ``R_rp >= target - feasibility_tol`` everywhere.

    Args:
        problem: The allocation problem.
        target: Target reliability in ``(0, 1)`` (required: the application's choice).
        T0: Start tolerances, within the bounds; default ``problem.tolerances``.
        method: ``"SLSQP"`` (default) or ``"trust-constr"``.
        constraint: ``"variance"`` (default) or ``"reliability"``.
        tol: Optimizer tolerance (SLSQP ``ftol`` on ``Cost/Cost(T0)``; trust-constr
            ``gtol``/``xtol``).
        max_iter: Iteration budget.
        feasibility_tol: Allowed shortfall of ``R`` below ``target`` in the final check.
        on_failure: ``"warn"`` returns ``success=False`` with a
            :class:`~reliability.ConvergenceWarning`; ``"raise"`` raises
            :class:`~reliability.ConvergenceError`.

    Returns:
        :class:`AllocationResult` with ``formulation="min_cost"``, ``objective = Cost``.

    Raises:
        InputError: On bad options, or a target that cannot be met even at ``t_min``.
        ConvergenceError: If not successful and ``on_failure="raise"``.
    """
    target = check_target(target)
    check_solver_options("allocate_min_cost", tol, max_iter, on_failure)
    if method not in _METHODS:
        raise InputError(f"allocate_min_cost: method must be one of {_METHODS}, got {method!r}")
    if constraint not in ("variance", "reliability"):
        raise InputError(
            f"allocate_min_cost: constraint must be 'variance' or 'reliability', got {constraint!r}"
        )
    if not (isinstance(feasibility_tol, int | float) and feasibility_tol >= 0):
        raise InputError(f"feasibility_tol must be >= 0, got feasibility_tol={feasibility_tol!r}")
    t0 = start_tolerances(problem, T0)

    # Reachability: R is largest with every tolerance at its lower bound.
    r_best = problem.reliability(problem.t_min)
    short = r_best < target
    if np.any(short):
        r, p = np.unravel_index(int(np.argmin(r_best)), r_best.shape)
        raise InputError(
            f"target={target} cannot be met: {problem.describe(int(r), int(p))} reaches only "
            f"R={r_best[r, p]:.6g} with every tolerance at t_min ({int(np.sum(short))} "
            f"(response, position) pair(s) short of the target)"
        )

    s = problem.variance_coefficients
    s_adm = problem.admissible_std(target)
    keep = np.isfinite(s_adm) & np.any(s > 0.0, axis=-1)  # others hold for any T
    log_adm2 = 2.0 * np.log(s_adm[keep])
    c0 = problem.cost(t0)
    sc = LogScale(problem, t0)

    def fun(x: NDArray[np.float64]) -> float:
        return problem.cost(sc.raw(x)) / c0

    def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        t = sc.raw(x)
        return sc.grad(problem.cost_gradient(t), t) / c0

    if constraint == "variance":

        def cfun(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return log_adm2 - np.log(problem.response_variance(sc.raw(x))[keep])

        def cjac(x: NDArray[np.float64]) -> NDArray[np.float64]:
            t = sc.raw(x)
            var = problem.response_variance(t)[keep]
            half = problem.response_variance_half_gradient(t)[keep]
            return sc.grad(-2.0 * half / var[:, None], t)

    else:

        def cfun(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return (problem.reliability(sc.raw(x))[keep] - target) / (1.0 - target)

        def cjac(x: NDArray[np.float64]) -> NDArray[np.float64]:
            t = sc.raw(x)
            return sc.grad(problem.reliability_gradient(t)[keep], t) / (1.0 - target)

    constraints = [{"type": "ineq", "fun": cfun, "jac": cjac}] if np.any(keep) else []
    recorder = IterationRecorder(sc.clipped, problem.cost)
    recorder.record(t0, problem)
    cb = recorder.callback(problem)
    res = minimize_scaled(fun, jac, sc.x0, sc.bounds, constraints, method, tol, max_iter, cb)

    t = sc.clipped(sc.clip_x(res.x))
    if np.any(keep):
        q = float(np.max(np.sqrt(problem.response_variance(t)[keep]) / s_adm[keep]))
        if 1.0 < q <= 1.0 + RESTORE_TOL:
            t = np.maximum(t / q, problem.t_min)
    check = verify_allocation(problem, t, target=target, tol=feasibility_tol)
    success = bool(res.success) and check.feasible
    message = f"{method}: {res.message}"
    if check.feasible:
        message += f"; verified: every R >= target - {feasibility_tol:g} at every position"
    else:
        message += (
            f"; NOT FEASIBLE: {problem.describe(check.worst_response, check.worst_position)} "
            f"has R={check.reliability[check.worst_response, check.worst_position]:.12g} < "
            f"target={target} (margin {check.worst_margin:.3g})"
            + ("" if check.within_bounds else "; tolerances outside their bounds")
        )
    iterations = int(getattr(res, "nit", len(recorder.records) - 1))
    report_failure(message, success, on_failure, iterations, -check.worst_margin)
    return allocation_result(
        problem,
        check,
        success=success,
        message=message,
        formulation="min_cost",
        method=method,
        target=target,
        T0=t0,
        T_opt=t,
        cost_initial=c0,
        objective_initial=c0,
        objective_optimal=check.cost,
        iterations=iterations,
        n_evaluations=int(getattr(res, "nfev", 0)),
        history=tuple(recorder.records),
    )
