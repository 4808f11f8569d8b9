"""Optimizer plumbing shared by the allocation formulations: the log-scaled decision variable,
the iteration recorder, the start point, the scipy call and the failure report."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from ..exceptions import ConvergenceError, ConvergenceWarning, InputError
from .problem import AllocationProblem
from .results import AllocationRecord

__all__ = [
    "RESTORE_TOL",
    "IterationRecorder",
    "LogScale",
    "minimize_scaled",
    "report_failure",
    "start_tolerances",
]

RESTORE_TOL = 1e-6
"""A point that violates a constraint by at most this relative amount is pulled back inside."""


class IterationRecorder:
    """Callback collecting :class:`AllocationRecord` s; counts iterations across stages."""

    def __init__(self, to_t: Callable[[NDArray], NDArray], objective: Callable) -> None:
        self.to_t = to_t
        self.objective = objective
        self.records: list[AllocationRecord] = []

    def record(self, t: NDArray[np.float64], problem: AllocationProblem) -> None:
        """Append the record of tolerances ``t``."""
        self.records.append(
            AllocationRecord(
                iteration=len(self.records),
                objective=float(self.objective(t)),
                cost=problem.cost(t),
                min_reliability=problem.min_reliability(t)[0],
                tolerances=t,
            )
        )

    def callback(self, problem: AllocationProblem) -> Callable[..., None]:
        """A scipy ``callback`` recording each iterate (``x`` mapped by ``to_t``)."""

        def cb(xk: Any, *_: Any) -> None:
            x = xk.x if hasattr(xk, "x") else xk
            self.record(self.to_t(np.asarray(x, dtype=float)), problem)

        return cb


class LogScale:
    """``x = log(T / T0)`` over the free variables; a variable with ``t_min == t_max`` is fixed.

    Derivatives in ``x`` are ``T dF/dT`` restricted to the free variables (:meth:`grad`).
    """

    def __init__(self, problem: AllocationProblem, t0: NDArray[np.float64]) -> None:
        self.problem = problem
        self.free = problem.t_min < problem.t_max
        if not np.any(self.free):
            raise InputError("every variable is fixed (t_min == t_max): nothing to optimize")
        self.t0 = np.where(self.free, t0, problem.t_min)
        self.lo = np.log(problem.t_min[self.free] / self.t0[self.free])
        self.hi = np.log(problem.t_max[self.free] / self.t0[self.free])
        self.bounds = list(zip(self.lo, self.hi, strict=True))
        self.x0 = np.zeros(int(np.sum(self.free)))

    def raw(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tolerances ``T0 exp(x)`` (fixed variables at their value)."""
        t = self.t0.copy()
        t[self.free] = self.t0[self.free] * np.exp(x)
        return t

    def clipped(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`raw` clipped to ``[t_min, t_max]``."""
        return np.clip(self.raw(x), self.problem.t_min, self.problem.t_max)

    def clip_x(self, x: Any) -> NDArray[np.float64]:
        """``x`` clipped to the bounds in ``x``."""
        return np.clip(np.asarray(x, dtype=float), self.lo, self.hi)

    def grad(self, g_t: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dF/dx = T dF/dT`` on the free variables, from ``g_t = dF/dT`` (last axis ``n_v``)."""
        return (g_t * t)[..., self.free]


def start_tolerances(problem: AllocationProblem, T0: ArrayLike | None) -> NDArray[np.float64]:
    """The start point: ``problem.tolerances`` if ``T0`` is None, else ``T0`` checked.

    Raises:
        InputError: If ``T0`` is not a valid tolerance vector within the bounds.
    """
    if T0 is None:
        return np.array(problem.tolerances)
    t0 = problem.check_tolerances(T0, "T0")
    out = (t0 < problem.t_min) | (t0 > problem.t_max)
    if np.any(out):
        v = int(np.argmax(out))
        raise InputError(
            f"T0 must lie within [t_min, t_max], got T0[{v}]={t0[v]} outside "
            f"[{problem.t_min[v]}, {problem.t_max[v]}] (variable {problem.variable_names[v]!r})"
        )
    return t0


def minimize_scaled(
    fun: Callable,
    jac: Callable,
    x0: NDArray[np.float64],
    bounds: list[tuple[float, float]],
    constraints: list[dict[str, Any]],
    method: str,
    tol: float,
    max_iter: int,
    callback: Callable,
) -> Any:
    """:func:`scipy.optimize.minimize` with ``method``'s tolerance options (SLSQP: ``ftol``;
    trust-constr: ``gtol`` and ``xtol``), trust-constr's UserWarnings silenced."""
    if method == "SLSQP":
        options: dict[str, Any] = {"ftol": tol, "maxiter": max_iter}
    else:
        options = {"gtol": tol, "xtol": tol, "maxiter": max_iter}
    with warnings.catch_warnings():
        # trust-constr warns about equal bounds and about its own tolerance handling.
        warnings.simplefilter("ignore", UserWarning)
        return minimize(
            fun,
            x0,
            jac=jac,
            bounds=bounds,
            constraints=constraints,
            method=method,
            options=options,
            callback=callback,
        )


def report_failure(
    message: str, success: bool, on_failure: str, iterations: int, residual: float
) -> None:
    """Nothing if ``success``; else raise :class:`~reliability.ConvergenceError`
    (``on_failure="raise"``) or warn :class:`~reliability.ConvergenceWarning` at the caller of
    the formulation."""
    if success:
        return
    if on_failure == "raise":
        raise ConvergenceError(
            message, method="tolerance allocation", iterations=iterations, residual=residual
        )
    warnings.warn(message, ConvergenceWarning, stacklevel=3)
