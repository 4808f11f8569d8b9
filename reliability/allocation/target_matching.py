"""Target matching under a cost cap (eq. 32-34 of the RBDO suspension paper): the minimum
reliability of every response as close to the target as a cost cap allows, by KS soft-min
continuation, with a ``-log pf`` warm start off plateaus."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from .checks import check_solver_options, check_target
from .problem import AllocationProblem
from .results import AllocationResult, allocation_result, verify_allocation
from .softmin import ks_min
from .solver import (
    RESTORE_TOL,
    IterationRecorder,
    LogScale,
    minimize_scaled,
    report_failure,
    start_tolerances,
)

__all__ = ["allocate_target_matching", "target_deviation_index"]


def _saturated(problem: AllocationProblem, t: NDArray[np.float64], target: float) -> list[int]:
    """Responses stuck on a plateau of ``R``: off target, movable, but insensitive.

    Response ``r`` is flagged when ``|Rmin_r - target| > 1e-3 (1 - target)``, the variables that
    act on it at its worst position could still move towards the target (some below ``t_max``
    if ``Rmin_r`` is above it, some above ``t_min`` if below), and yet
    ``max_v |T_v dRmin_r/dT_v| < 1e-10 (1 - target)``: ``R`` is saturated (``beta`` so large or
    so small that ``phi(beta)`` vanishes) and the optimizer stopped on a flat objective.
    """
    rel = problem.reliability(t)
    grad = problem.reliability_gradient(t)
    out = []
    for r in range(problem.n_responses):
        p = int(np.argmin(rel[r]))
        dev = rel[r, p] - target
        acts = problem.variance_coefficients[r, p] > 0.0
        movable = t < problem.t_max if dev > 0 else t > problem.t_min
        sensitivity = np.max(np.abs(grad[r, p] * t))
        if abs(dev) > 1e-3 * (1 - target) and np.any(acts & movable):
            if sensitivity < 1e-10 * (1 - target):
                out.append(r)
    return out


def _run_warm_start(
    problem: AllocationProblem,
    target: float,
    sc: LogScale,
    x0: NDArray[np.float64],
    constraints: list[dict[str, Any]],
    tol: float,
    max_iter: int,
    callback: Callable[..., None],
) -> Any:
    """Warm start off a plateau: target matching in ``u = -log pf`` instead of ``R``.

    Minimizes ``sum_r ((KS_r(u) - u_t) / u_t)^2``, ``u_t = -log(1 - target)``, with the KS
    soft-min of ``u_rp = -log pf_rp`` over the positions (``rho = 100 log n_p``: within 0.01
    of the minimum), subject to the same cost cap and bounds. Its zero set is that of ``I``
    (``Rmin_r = target``) but its gradient does not vanish where ``R`` rounds to 1.
    """
    u_t = -math.log(1.0 - target)
    n_p = problem.n_positions
    rho = 100.0 * math.log(n_p) if n_p > 1 else math.inf
    log_pf0, _ = problem.log_failure_probability(sc.raw(x0))
    keep = np.isfinite(log_pf0)  # pf = 0 identically elsewhere (no sensitivity, no limit)
    rows = [r for r in range(problem.n_responses) if np.any(keep[r])]

    def parts(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        t = sc.raw(x)
        log_pf, grad = problem.log_failure_probability(t)
        dev = np.empty(len(rows))
        d_dev = np.empty((len(rows), x.size))
        for i, r in enumerate(rows):
            ks, w = ks_min(-log_pf[r, keep[r]], rho)
            dev[i] = (ks - u_t) / u_t
            d_dev[i] = sc.grad(-(w @ grad[r, keep[r]]), t) / u_t
        return dev, d_dev

    ref = max(float(np.sum(parts(x0)[0] ** 2)), 1.0)

    def fun(x: NDArray[np.float64]) -> float:
        return float(np.sum(parts(x)[0] ** 2)) / ref

    def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        dev, d_dev = parts(x)
        return 2.0 * dev @ d_dev / ref

    return minimize_scaled(fun, jac, x0, sc.bounds, constraints, "SLSQP", tol, max_iter, callback)


def target_deviation_index(problem: AllocationProblem, T: ArrayLike, *, target: float) -> float:
    """Target-deviation index (the paper's eq. 33) with the true minimum over the positions:
    ``I = sum_r ((Rmin_r - target)/target)^2``; 0 when every ``Rmin_r`` equals ``target``."""
    target = check_target(target)
    rmin, _ = problem.min_reliability(T)
    return float(np.sum(((rmin - target) / target) ** 2))


def allocate_target_matching(
    problem: AllocationProblem,
    *,
    target: float,
    cost_cap: float | None = None,
    cost_cap_ratio: float | None = None,
    T0: ArrayLike | None = None,
    ks_gap: float = 1e-6,
    continuation: bool = True,
    warm_start: bool | None = None,
    tol: float = 1e-12,
    max_iter: int = 500,
    cost_tol: float = 1e-9,
    on_failure: str = "warn",
) -> AllocationResult:
    """Target matching under a cost cap (eq. 32-34 of the RBDO suspension paper): the minimum
    reliability of every response as close to ``target`` as the cap allows.

    .. math::

        \\min_T \\; I(T) = \\sum_r \\left(\\frac{R_{min,r}(T) - R_t}{R_t}\\right)^2, \\quad
        R_{min,r} = \\min_p R_{rp}, \\quad \\text{s.t.} \\quad \\sum_v w_v / T_v \\le C_{cap},
        \\quad T_{min} \\le T \\le T_{max}.

    ``I`` penalizes a minimum reliability above the target as well as below it, so an
    epigraph reformulation of ``min`` (which only bounds it from above) is not exact. The
    ``min`` over positions is therefore replaced by the KS soft-min (:func:`ks_min`):
    ``Rmin_r - log(n_p)/rho <= KS_r <= Rmin_r``, with ``rho = log(n_p) / (ks_gap * target)``
    so that ``0 <= Rmin_r - KS_r <= ks_gap * target``; the deviation ``(Rmin_r - R_t)/R_t``
    inside ``I`` is thus off by at most ``ks_gap`` (``1e-6``). With ``continuation=True``
    (default) the problem is solved for ``rho`` growing by factors of 10 from 1000 times smaller
    up to that value, each stage warm-started (a sharp KS alone is nearly as kinked as ``min``).
    ``n_p = 1`` needs no smoothing. SLSQP minimizes the positive multiple
    ``sum_r ((KS_r - R_t)/(1 - R_t))^2 = I (R_t/(1 - R_t))^2`` (same minimizers, O(1) values)
    in ``x = log(T / T0)`` with analytic gradients
    ``dKS_r/dx_v = T_v sum_p w_rp dR_rp/dT_v`` and the constraint
    ``log(C_cap) - log(Cost(T)) >= 0``. ``I`` is reported with the true ``min``; at any
    point the deviations ``(KS_r - R_t)/R_t`` and ``(Rmin_r - R_t)/R_t`` differ by at most
    ``ks_gap``.

    If the cap allows ``Rmin_r = target`` for every response, the minimum is ``I = 0`` (reached
    on a whole manifold of allocations: which one is returned depends on ``T0``); otherwise
    ``I > 0`` at a compromise set by the cap, the bounds or responses sharing variables.

    Plateaus: where ``beta`` is large, ``R`` rounds to 1 and ``dR/dT ~ beta phi(beta)``
    vanishes, so ``I`` is flat and SLSQP stops at once (e.g. when ``T0`` is much tighter than
    needed). With ``warm_start=None`` (default) this is detected at ``T0`` and a first stage
    minimizes ``sum_r ((KS_r(u) - u_t)/u_t)^2`` in ``u = -log pf`` (``pf = 1 - R`` from
    ``log Phi``, :meth:`AllocationProblem.log_failure_probability`; ``u_t = -log(1 - target)``),
    which has the same zero set and a non-vanishing gradient; the KS stages follow from its
    result. A final point still on a plateau (a response off target, movable, but with
    ``max_v |T_v dRmin_r/dT_v| < 1e-10 (1 - target)``) gives ``success=False``.

    Args:
        problem: The allocation problem.
        target: Target reliability in ``(0, 1)`` (required: the application's choice; the
            paper's text uses 0.997, its eq. 33 prints 0.977).
        cost_cap: Absolute cap ``C_cap`` on ``Cost``.
        cost_cap_ratio: Cap as a fraction of ``Cost(T0)`` (e.g. the paper's
            ``690/775.34 = 0.89``).
            Give exactly one of ``cost_cap`` and ``cost_cap_ratio``.
        T0: Start tolerances, within the bounds; default ``problem.tolerances``.
        ks_gap: Relative KS gap bound ``log(n_p)/(rho target)`` of the last stage.
        continuation: Solve a sequence of growing ``rho`` (default) or the final ``rho`` only.
        warm_start: Run the ``-log pf`` stage first: None (default) when a response is on a
            plateau at ``T0``, True always, False never.
        tol: SLSQP ``ftol``.
        max_iter: Iteration budget per stage.
        cost_tol: Allowed relative excess of ``Cost`` over the cap in the final check.
        on_failure: ``"warn"`` or ``"raise"``, as in :func:`~reliability.allocate_min_cost`.

    Returns:
        :class:`AllocationResult` with ``formulation="target_matching"``, ``objective = I``
        (true min), ``cost_cap``, ``rho`` and ``ks_gap`` (``log(n_p)/rho``).

    Raises:
        InputError: On bad options, or a cap below ``Cost(t_max)`` (no allocation is that
            cheap).
        ConvergenceError: If not successful and ``on_failure="raise"``.
    """
    target = check_target(target)
    check_solver_options("allocate_target_matching", tol, max_iter, on_failure)
    if not (isinstance(ks_gap, int | float) and 0 < ks_gap < 1):
        raise InputError(
            f"allocate_target_matching: ks_gap must be in (0, 1), got ks_gap={ks_gap!r}"
        )
    if not (isinstance(cost_tol, int | float) and cost_tol >= 0):
        raise InputError(
            f"allocate_target_matching: cost_tol must be >= 0, got cost_tol={cost_tol!r}"
        )
    t0 = start_tolerances(problem, T0)
    c0 = problem.cost(t0)
    if (cost_cap is None) == (cost_cap_ratio is None):
        raise InputError(
            f"allocate_target_matching: give exactly one of cost_cap and cost_cap_ratio, got "
            f"cost_cap={cost_cap!r}, cost_cap_ratio={cost_cap_ratio!r}"
        )
    if cost_cap_ratio is not None:
        if not (isinstance(cost_cap_ratio, int | float) and 0 < cost_cap_ratio < math.inf):
            raise InputError(f"cost_cap_ratio must be > 0, got cost_cap_ratio={cost_cap_ratio!r}")
        cap = float(cost_cap_ratio) * c0
    else:
        if not (isinstance(cost_cap, int | float) and 0 < cost_cap < math.inf):
            raise InputError(f"cost_cap must be a finite number > 0, got cost_cap={cost_cap!r}")
        cap = float(cost_cap)
    cheapest = problem.cost(problem.t_max)
    if cap < cheapest:
        raise InputError(
            f"cost_cap={cap:.6g} is below Cost(t_max)={cheapest:.6g}, the cheapest allocation "
            f"within the bounds"
        )

    n_p = problem.n_positions
    rho_final = math.log(n_p) / (ks_gap * target) if n_p > 1 else math.inf
    if math.isinf(rho_final) or not continuation:
        rhos = [rho_final]
    else:
        rhos = [rho_final * 10.0**-k for k in (3, 2, 1, 0)]
    scale = 1.0 - target
    sc = LogScale(problem, t0)

    def cfun(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.array([math.log(cap) - math.log(problem.cost(sc.raw(x)))])

    def cjac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        t = sc.raw(x)
        return sc.grad(-problem.cost_gradient(t) / problem.cost(t), t)[None, :]

    def objective(t: NDArray[np.float64]) -> float:
        return target_deviation_index(problem, t, target=target)

    constraints = [{"type": "ineq", "fun": cfun, "jac": cjac}]
    recorder = IterationRecorder(sc.clipped, objective)
    recorder.record(t0, problem)
    cb = recorder.callback(problem)
    x = sc.x0
    iterations = evaluations = 0
    messages = []
    ok = True
    if warm_start is None:
        warm_start = bool(_saturated(problem, t0, target))
    if warm_start:
        res = _run_warm_start(problem, target, sc, x, constraints, tol, max_iter, cb)
        x = sc.clip_x(res.x)
        iterations += int(res.nit)
        evaluations += int(res.nfev)
        messages.append(f"warm start (log pf): {res.message}")
    # O(1) objective for SLSQP's absolute ftol: J / max(J(x), 1), J = I (R_t / (1 - R_t))^2.
    j_ref = max(objective(sc.raw(x)) * (target / scale) ** 2, 1.0)
    for rho in rhos:

        def fun(x: NDArray[np.float64], rho: float = rho) -> float:
            ks, _ = ks_min(problem.reliability(sc.raw(x)), rho)
            return float(np.sum(((ks - target) / scale) ** 2)) / j_ref

        def jac(x: NDArray[np.float64], rho: float = rho) -> NDArray[np.float64]:
            t = sc.raw(x)
            ks, g = problem.ks_min_reliability(t, rho)
            return sc.grad((2.0 * (ks - target) / scale**2) @ g, t) / j_ref

        res = minimize_scaled(fun, jac, x, sc.bounds, constraints, "SLSQP", tol, max_iter, cb)
        x = sc.clip_x(res.x)
        iterations += int(res.nit)
        evaluations += int(res.nfev)
        ok = bool(res.success)
        messages.append(f"rho={rho:.3g}: {res.message}")

    t = sc.clipped(x)
    excess = problem.cost(t) / cap
    if 1.0 < excess <= 1.0 + RESTORE_TOL:
        t = np.minimum(t * excess, problem.t_max)
    check = verify_allocation(problem, t, target=target)
    cost_ok = check.cost <= cap * (1.0 + cost_tol)
    flat = _saturated(problem, t, target)
    success = ok and cost_ok and check.within_bounds and not flat
    message = "SLSQP " + "; ".join(messages)
    if cost_ok and check.within_bounds:
        message += f"; verified: Cost={check.cost:.10g} <= cap={cap:.10g}"
    else:
        message += (
            f"; NOT FEASIBLE: Cost={check.cost:.10g} exceeds cap={cap:.10g}"
            if not cost_ok
            else "; NOT FEASIBLE: tolerances outside their bounds"
        )
    for r in flat:
        message += (
            f"; NOT AN OPTIMUM: response {problem.response_names[r]!r} (index {r}) is saturated "
            f"at Rmin={check.min_reliability[r]:.17g}: its reliability no longer responds to "
            f"the tolerances (the objective is flat there); start from a T0 with "
            f"Rmin closer to the target, or use allocate_min_cost"
        )
    report_failure(message, success, on_failure, iterations, max(check.cost / cap - 1.0, 0.0))
    return allocation_result(
        problem,
        check,
        success=success,
        message=message,
        formulation="target_matching",
        method="SLSQP",
        target=target,
        T0=t0,
        T_opt=t,
        cost_initial=c0,
        objective_initial=objective(t0),
        objective_optimal=objective(t),
        iterations=iterations,
        n_evaluations=evaluations,
        history=tuple(recorder.records),
        cost_cap=cap,
        rho=None if math.isinf(rho_final) else rho_final,
        ks_gap=None if math.isinf(rho_final) else math.log(n_p) / rho_final,
    )
