"""First-order reliability method (FORM) by the improved HL-RF algorithm.

The design point is the point of the limit-state surface ``G(u) = g(T(u)) = 0`` closest to the
origin of standard normal space. Starting from ``u_0`` (default: the origin, i.e. the median
point), iHL-RF (Zhang & Der Kiureghian, 1995) iterates

.. math::

    d_k = \\frac{\\nabla G_k \\cdot u_k - G_k}{|\\nabla G_k|^2} \\nabla G_k - u_k, \\qquad
    u_{k+1} = u_k + \\lambda_k d_k,

where ``d_k`` is the HL-RF step and ``lambda_k = 2^-j`` is the largest step satisfying the
Armijo condition on the merit function ``m(u) = |u|^2/2 + c_k |G(u)|``,
``m(u_k + lambda d_k) <= m(u_k) + a lambda (grad m . d_k)``, with
``c_k = gamma max(|u_k|, |u_k + d_k|) / |grad G_k| > |u_k| / |grad G_k|`` so that ``d_k`` is a
descent direction (``grad m . d_k = u_k . d_k - c_k |G_k| < 0``).

Convergence requires both ``|d_k| <= tol max(1, |u_k|)`` (the HL-RF step would not move the
point) and ``|G(u_k)| <= tol max(|G(u_0)|, |grad G(u_0)|)`` (the second term, the change of
``g`` over one standard deviation, keeps the test meaningful when ``u_0`` is close to the
surface). Then ``alpha = -grad G / |grad G|``,
``beta = alpha . u*`` (negative when the origin is in the failure domain), ``pf = Phi(-beta)``.

The event is an :class:`~reliability.IntervalEvent` (or a limit state ``g``, the event
``g <= 0``); a two-sided one is solved tail by tail and its disjoint tails' probabilities are
added (:func:`combine_tails`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate
from scipy.special import ndtr, ndtri

from .events import EventLike, as_event
from .exceptions import ConvergenceError, ConvergenceWarning, InputError, LimitStateError
from .limit_state import LimitState
from .random_vector import RandomVector
from .results import FORMResult, FORMSystemResult

__all__ = ["combine_tails", "form", "form_series_bounds", "ustar_gradient"]

METHOD = "FORM (iHL-RF)"


def ustar_gradient(
    ls: LimitState, variables: RandomVector, u: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Gradient of ``G(u) = g(T(u))`` in standard space: ``(dx/du)^T dg/dx``.

    ``dx/du`` is diagonal for independent variables (``dg/dx_i * dx_i/du_i``) and dense with a
    copula or a random block (:meth:`~reliability.RandomVector.jacobian`).
    """
    return variables.gradient_to_u(u, ls.gradient(variables.to_x(u)))


def _check_options(tol: float, max_iter: int, on_failure: str) -> None:
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise InputError(f"form: tol must be > 0, got tol={tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise InputError(f"form: max_iter must be an integer >= 1, got max_iter={max_iter!r}")
    if on_failure not in ("warn", "raise"):
        raise InputError(f"form: on_failure must be 'warn' or 'raise', got {on_failure!r}")


def form(
    event: EventLike,
    variables: RandomVector,
    *,
    u0: ArrayLike | None = None,
    tol: float = 1e-8,
    max_iter: int = 100,
    on_failure: str = "warn",
    gamma: float = 2.0,
    armijo: float = 0.5,
    max_halvings: int = 30,
) -> FORMResult:
    """FORM by iHL-RF with an Armijo line search on ``m(u) = |u|^2/2 + c|G(u)|``.

    A two-sided :class:`~reliability.IntervalEvent` is the union of its two tails
    ``Y <= lower`` and ``Y >= upper``; they are disjoint, so FORM runs on each tail's limit
    state (``Y - lower`` and ``upper - Y``, the same options and ``u0`` for both) and the
    result (``side="interval"``) has ``pf = pf_lower + pf_upper`` with both tail results in
    ``tails`` (:meth:`FORMResult.tail`, ``.lower``, ``.upper``). The sum neglects nothing of
    the union; what it inherits is each tail's first-order error.

    Args:
        event: An :class:`~reliability.IntervalEvent`, or a limit state ``g`` (failure
            ``g <= 0``) as a :class:`~reliability.LimitState` or callable.
        variables: The random variables (independent, or with a copula / random blocks).
        u0: Starting point in standard space, shape ``(d,)``; default the origin.
        tol: Tolerance of both criteria: ``|d| <= tol max(1, |u|)`` and
            ``|G(u)| <= tol max(|G(u0)|, |grad G(u0)|)``.
        max_iter: Maximum number of iterations (line-search updates).
        on_failure: ``"warn"``: return ``converged=False`` and emit a
            :class:`~reliability.ConvergenceWarning`; ``"raise"``: raise
            :class:`~reliability.ConvergenceError`.
        gamma: Factor (> 1) of the merit-function penalty ``c``.
        armijo: Armijo sufficient-decrease parameter ``a`` in (0, 1).
        max_halvings: Maximum step halvings per line search.

    Returns:
        :class:`FORMResult`. When ``converged`` is False its numbers are the last iterate.

    Raises:
        InputError: On invalid options or ``u0`` of the wrong shape.
        ConvergenceError: If not converged and ``on_failure="raise"``.
    """
    _check_options(tol, max_iter, on_failure)
    if not (gamma > 1.0 and 0.0 < armijo < 1.0):
        raise InputError(f"form: need gamma > 1 and 0 < armijo < 1, got {gamma=}, {armijo=}")
    if isinstance(max_halvings, bool) or not isinstance(max_halvings, int) or max_halvings < 0:
        raise InputError(f"form: max_halvings must be an integer >= 0, got {max_halvings!r}")
    ev = as_event(event)
    tails = tuple(
        _form_tail(
            ev.limit_state(side),
            variables,
            side=side,
            u0=u0,
            tol=tol,
            max_iter=max_iter,
            on_failure=on_failure,
            gamma=gamma,
            armijo=armijo,
            max_halvings=max_halvings,
        )
        for side in ev.sides
    )
    return tails[0] if len(tails) == 1 else combine_tails(tails)


def combine_tails(tails: Sequence[FORMResult]) -> FORMResult:
    """The FORM result of a two-sided event from those of its disjoint tails.

    ``pf = sum pf_k``, ``reliability = 1 - pf``, ``beta = -Phi^-1(pf)``; counts summed,
    ``converged`` if all, ``residual`` the largest; the design-point fields are those of the
    more probable tail (the first on a tie).

    Raises:
        InputError: Unless ``tails`` are one-tail results of distinct sides.
    """
    sides = [t.side for t in tails]
    if len(tails) < 2 or len(set(sides)) != len(sides) or "interval" in sides:
        raise InputError(f"combine_tails: needs one-tail results of distinct sides, got {sides}")
    pf = sum(t.pf for t in tails)
    dom = max(tails, key=lambda t: t.pf)
    return FORMResult(
        beta=float(-ndtri(pf)),
        pf=pf,
        reliability=1.0 - pf,
        u_star=dom.u_star,
        x_star=dom.x_star,
        alpha=dom.alpha,
        importance=dom.importance,
        g_star=dom.g_star,
        gradient_u=dom.gradient_u,
        iterations=sum(t.iterations for t in tails),
        n_calls=sum(t.n_calls for t in tails),
        n_grad_calls=sum(t.n_grad_calls for t in tails),
        converged=all(t.converged for t in tails),
        residual=max(t.residual for t in tails),
        names=dom.names,
        side="interval",
        tails=tuple(tails),
    )


def _form_tail(
    ls: LimitState,
    variables: RandomVector,
    *,
    side: str,
    u0: ArrayLike | None,
    tol: float,
    max_iter: int,
    on_failure: str,
    gamma: float,
    armijo: float,
    max_halvings: int,
) -> FORMResult:
    """iHL-RF on one limit state (options already checked)."""
    d = variables.dim
    u = np.zeros(d) if u0 is None else np.array(u0, dtype=float)
    if u.shape != (d,) or not np.all(np.isfinite(u)):
        raise InputError(f"form: u0 must be finite of shape ({d},), got u0={u0!r}")
    calls0, grads0 = ls.n_calls, ls.n_grad_calls

    def G(v: NDArray[np.float64]) -> float:
        return ls(variables.to_x(v))

    g = G(u)
    grad = ustar_gradient(ls, variables, u)
    g_scale = max(abs(g), float(np.linalg.norm(grad))) or 1.0
    iterations, converged, residual, reason = 0, False, math.inf, ""
    while True:
        norm_grad = float(np.linalg.norm(grad))
        if norm_grad == 0.0:
            reason = f"zero gradient of g at u={u!r}"
            break
        step = (grad @ u - g) / norm_grad**2 * grad - u
        norm_u = float(np.linalg.norm(u))
        residual = max(float(np.linalg.norm(step)) / max(1.0, norm_u), abs(g) / g_scale) / tol
        if residual <= 1.0:
            converged = True
            break
        if iterations >= max_iter:
            reason = f"no convergence in {max_iter} iterations"
            break
        c = gamma * max(norm_u, float(np.linalg.norm(u + step))) / norm_grad
        merit0 = 0.5 * norm_u**2 + c * abs(g)
        slope = float(u @ step) - c * abs(g)
        lam, best = 1.0, None
        for _ in range(max_halvings + 1):
            trial = u + lam * step
            try:
                g_trial = G(trial)
            except LimitStateError:
                lam *= 0.5
                continue
            merit = 0.5 * float(trial @ trial) + c * abs(g_trial)
            if best is None or merit < best[0]:
                best = (merit, trial, g_trial)
            if merit <= merit0 + armijo * lam * slope:
                break
            lam *= 0.5
        if best is None:
            reason = f"g could not be evaluated along the search direction from u={u!r}"
            break
        _, u, g = best
        grad = ustar_gradient(ls, variables, u)
        iterations += 1

    norm_grad = float(np.linalg.norm(grad))
    alpha = -grad / norm_grad if norm_grad > 0 else np.zeros(d)
    beta = float(alpha @ u)
    if not converged:
        message = (
            f"{METHOD} did not converge for limit state {ls.name!r}: {reason} "
            f"(residual {residual:.3g} x tol, beta of the last iterate {beta:.6g})"
        )
        if on_failure == "raise":
            raise ConvergenceError(message, method=METHOD, iterations=iterations, residual=residual)
        warnings.warn(message, ConvergenceWarning, stacklevel=4)
    return FORMResult(
        beta=beta,
        pf=float(ndtr(-beta)),
        reliability=float(ndtr(beta)),
        u_star=u,
        x_star=variables.to_x(u),
        alpha=alpha,
        importance=alpha**2,
        g_star=float(g),
        gradient_u=grad,
        iterations=iterations,
        n_calls=ls.n_calls - calls0,
        n_grad_calls=ls.n_grad_calls - grads0,
        converged=converged,
        residual=float(residual),
        names=variables.names,
        side=side,
    )


def _bivariate_tail(beta_1: float, beta_2: float, rho: float) -> float:
    """``P(U1 > beta_1, U2 > beta_2)`` for standard normals of correlation ``rho``."""
    if rho >= 1.0 - 1e-12:
        return float(ndtr(-max(beta_1, beta_2)))
    if rho <= -1.0 + 1e-12:
        return max(0.0, float(ndtr(-beta_1) + ndtr(-beta_2)) - 1.0)
    s = math.sqrt(1.0 - rho * rho)

    def integrand(t: float) -> float:
        return math.exp(-0.5 * t * t) / math.sqrt(2 * math.pi) * float(ndtr((rho * t - beta_2) / s))

    value, _ = integrate.quad(integrand, beta_1, math.inf, epsabs=1e-15, epsrel=1e-10)
    return value


def form_series_bounds(
    events: Sequence[EventLike],
    variables: RandomVector,
    *,
    form_options: Mapping[str, Any] | None = None,
) -> FORMSystemResult:
    """First-order bounds on a series system ``F = union_k {g_k <= 0}``.

    Each component is linearized at its FORM design point, with correlations
    ``rho_kl = alpha_k . alpha_l`` and joint tails ``P_kl = Phi_2(-beta_k, -beta_l; rho_kl)``.
    Components sorted by decreasing ``pf``, Ditlevsen's bounds are

    .. math::

        p_1 + \\sum_{k\\ge2} \\max(0, p_k - \\sum_{l<k} P_{kl}) \\le P_f
        \\le \\sum_k p_k - \\sum_{k\\ge2} \\max_{l<k} P_{kl},

    inside the uni-modal bounds ``max_k p_k <= P_f <= sum_k p_k``. They bound the probability of
    the *linearized* system; curvature of the components is not accounted for.

    Args:
        events: The components: limit states ``g_k`` (failure ``g_k <= 0``) or
            :class:`~reliability.IntervalEvent` s, a two-sided event counting as its two tails
            (two components).
        variables: The random variables (independent, or with a copula / random blocks).
        form_options: Keyword options of :func:`form`, used for each component.
    """
    if len(events) == 0:
        raise InputError("form_series_bounds: needs at least one event, got none")
    comps = tuple(
        form(ls, variables, **(form_options or {}))
        for k, e in enumerate(events)
        for ls in as_event(e, name=f"g{k + 1}").limit_states()
    )
    alphas = np.array([c.alpha for c in comps])
    rho = np.clip(alphas @ alphas.T, -1.0, 1.0)
    order = np.argsort([-c.pf for c in comps], kind="stable")
    p = np.array([comps[k].pf for k in order])
    b = np.array([comps[k].beta for k in order])
    r = rho[np.ix_(order, order)]
    lower, upper = float(p[0]), float(p[0])
    for k in range(1, len(p)):
        joint = [_bivariate_tail(b[k], b[l], r[k, l]) for l in range(k)]
        lower += max(0.0, float(p[k]) - sum(joint))
        upper += float(p[k]) - max(joint)
    return FORMSystemResult(
        pf_lower_unimodal=float(p.max()),
        pf_upper_unimodal=float(min(1.0, p.sum())),
        pf_lower_ditlevsen=min(1.0, lower),
        pf_upper_ditlevsen=min(1.0, upper),
        correlation=rho,
        components=comps,
    )
