"""Second-order reliability method (SORM) from the main curvatures at the FORM design point.

At the design point ``u* = beta alpha`` the Hessian ``H`` of ``G(u) = g(T(u))`` is rotated into
an orthonormal basis ``P`` whose last vector is ``alpha`` (a Householder reflection). The main
curvatures ``kappa_i`` are the eigenvalues of the leading ``(d-1) x (d-1)`` block of
``P^T H P / |grad G(u*)|`` (positive when the surface bends away from the origin). Then

* Breitung (1984): ``pf = Phi(-beta) prod_i (1 + beta kappa_i)^(-1/2)``,
* Hohenbichler-Rackwitz (1988): ``beta`` replaced by ``psi = phi(beta)/Phi(-beta)`` in the
  product,
* Tvedt (1984), three terms ``A1 + A2 + A3`` with ``A1`` = Breitung,
  ``A2 = [beta Phi(-beta) - phi(beta)] [prod(1 + beta k)^-1/2 - prod(1 + (beta + 1) k)^-1/2]``,
  ``A3 = (beta + 1) [beta Phi(-beta) - phi(beta)]
  [prod(1 + beta k)^-1/2 - Re prod(1 + (beta + i) k)^-1/2]``.

For ``beta < 0`` (origin in the failure domain) the formulas are applied to the safe domain
(``-beta``, ``-kappa``) and ``pf = 1 - P_safe``. ``H`` is the analytic Hessian mapped to u-space
when the limit state has one, else central differences of the u-space gradient.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr, ndtri

from .events import EventLike, as_event
from .exceptions import ConvergenceError, InputError
from .form import form, ustar_gradient
from .limit_state import LimitState
from .random_vector import RandomVector
from .results import FORMResult, SORMResult

__all__ = ["hessian_u", "main_curvatures", "sorm", "sorm_probabilities"]

_PHI0 = 1.0 / math.sqrt(2.0 * math.pi)


def hessian_u(
    ls: LimitState, variables: RandomVector, u: NDArray[np.float64], *, step: float = 1e-4
) -> NDArray[np.float64]:
    """Hessian of ``G(u) = g(T(u))`` at ``u``, shape ``(d, d)``.

    Analytic when ``ls`` has a Hessian:
    ``H_u = J H_x J + diag(dg/dx * d2x/du2)`` with ``J = diag(dx/du)``; otherwise central
    differences of the u-gradient with step ``step``, symmetrized (also with a copula or a
    random block, whose transform has a dense Jacobian: the u-gradient then uses the exact
    x-gradient and the exact Jacobian ``dx/du``).
    """
    if ls.has_hessian and variables.is_componentwise:
        x = variables.to_x(u)
        jac = variables.jacobian_x_u(u)
        h = jac[:, None] * ls.hessian(x) * jac[None, :]
        return h + np.diag(ls.gradient(x) * variables.hessian_x_u(u))
    d = u.size
    h = np.empty((d, d))
    for j in range(d):
        e = np.zeros(d)
        e[j] = step
        h[:, j] = (ustar_gradient(ls, variables, u + e) - ustar_gradient(ls, variables, u - e)) / (
            2.0 * step
        )
    return 0.5 * (h + h.T)


def main_curvatures(
    hessian: NDArray[np.float64], gradient_u: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Main curvatures (``d - 1`` values, ascending) of ``G = 0`` at a point.

    Args:
        hessian: Hessian of ``G`` in u-space, ``(d, d)``.
        gradient_u: Gradient of ``G`` in u-space there, ``(d,)``.
    """
    norm = float(np.linalg.norm(gradient_u))
    if norm == 0.0:
        raise InputError("main_curvatures: the gradient is zero, curvatures are undefined")
    alpha = -gradient_u / norm
    d = alpha.size
    v = alpha.copy()
    v[-1] -= 1.0
    vv = float(v @ v)
    basis = np.eye(d) if vv < 1e-24 else np.eye(d) - 2.0 * np.outer(v, v) / vv
    rotated = basis.T @ hessian @ basis / norm
    return np.linalg.eigvalsh(0.5 * (rotated[:-1, :-1] + rotated[:-1, :-1].T))


def _prod_inv_sqrt(factor: float, kappa: NDArray[np.float64]) -> float:
    """``prod_i (1 + factor kappa_i)^(-1/2)``, NaN if a term is not positive."""
    terms = 1.0 + factor * kappa
    return math.nan if np.any(terms <= 0.0) else float(np.prod(terms**-0.5))


def sorm_probabilities(beta: float, curvatures: NDArray[np.float64]) -> tuple[float, float, float]:
    """Breitung, Hohenbichler-Rackwitz and Tvedt failure probabilities.

    Args:
        beta: Signed FORM index.
        curvatures: Main curvatures ``kappa_i``.

    Returns:
        ``(pf_breitung, pf_hr, pf_tvedt)``. A formula whose factors ``1 + c kappa_i`` are not
        all positive (strongly concave failure domain) is invalid and returned as NaN, with a
        warning.
    """
    kappa = np.asarray(curvatures, dtype=float)
    flip = beta < 0.0
    b, k = (-beta, -kappa) if flip else (beta, kappa)
    tail = float(ndtr(-b))
    dens = _PHI0 * math.exp(-0.5 * b * b)
    p_b = _prod_inv_sqrt(b, k)
    p_hr = _prod_inv_sqrt(dens / tail, k)
    p_b1 = _prod_inv_sqrt(b + 1.0, k)
    p_bi = complex(np.prod((1.0 + (b + 1j) * k.astype(complex)) ** -0.5)).real
    t = b * tail - dens
    breitung = tail * p_b
    hr = tail * p_hr
    tvedt = breitung + t * (p_b - p_b1) + (b + 1.0) * t * (p_b - p_bi)
    out = (breitung, hr, tvedt)
    if any(math.isnan(v) for v in out):
        warnings.warn(
            f"SORM: some 1 + c kappa_i <= 0 for beta={beta:.6g}, curvatures={kappa!r}; "
            f"the affected asymptotic formulas are invalid and returned as NaN",
            RuntimeWarning,
            stacklevel=3,
        )
    return tuple(1.0 - v for v in out) if flip else out  # type: ignore[return-value]


def _gen_beta(pf: float) -> float:
    return math.nan if math.isnan(pf) else float(-ndtri(pf))


def sorm(
    event: EventLike,
    variables: RandomVector,
    *,
    form_result: FORMResult | None = None,
    hessian_step: float = 1e-4,
    form_options: Mapping[str, Any] | None = None,
) -> SORMResult:
    """SORM (Breitung, Hohenbichler-Rackwitz, Tvedt) at the FORM design point(s).

    A two-sided :class:`~reliability.IntervalEvent` is handled tail by tail, as
    :func:`~reliability.form` does: its two disjoint tails' probabilities are added, and the
    result holds both tail results in ``tails``.

    Args:
        event: An :class:`~reliability.IntervalEvent`, or a limit state ``g`` (failure
            ``g <= 0``) as a :class:`~reliability.LimitState` or callable.
        variables: The random variables (independent, or with a copula / random blocks).
        form_result: A converged FORM result of this event: a one-tail result for a
            one-sided event, the ``side="interval"`` result of :func:`~reliability.form` for a
            two-sided one; computed if None.
        hessian_step: u-space step of the finite-difference Hessian (no analytic Hessian).
        form_options: Keyword options of :func:`~reliability.form`, used when ``form_result`` is
            None.

    Returns:
        :class:`SORMResult`; ``n_calls`` counts only the Hessian's evaluations.

    Raises:
        ConvergenceError: If the FORM result did not converge.
        InputError: If ``hessian_step <= 0`` or ``form_result`` has other tails than the event.
    """
    if not (math.isfinite(hessian_step) and hessian_step > 0):
        raise InputError(f"sorm: hessian_step must be > 0, got hessian_step={hessian_step!r}")
    ev = as_event(event)
    fr = form(ev, variables, **(form_options or {})) if form_result is None else form_result
    # one tail: any one-tail result (a limit state's own FORM is side "lower" whatever it
    # came from); two tails: the interval result with both
    tails = (fr,) if len(ev.sides) == 1 else tuple(fr.tail(side) for side in ev.sides)
    if any(t is None or t.side == "interval" for t in tails):
        have = (fr.side,) if fr.side != "interval" else tuple(t.side for t in fr.tails)
        raise InputError(f"sorm: form_result has the tails {have}, the event has {ev.sides}")
    results = tuple(
        _sorm_tail(ev.limit_state(side), variables, t, hessian_step)  # type: ignore[arg-type]
        for side, t in zip(ev.sides, tails, strict=True)
    )
    if len(results) == 1:
        return results[0]
    pfs = tuple(sum(getattr(r, k) for r in results) for k in _PF_KEYS)
    dom = max(results, key=lambda r: r.form.pf)
    return _result(pfs, dom.curvatures, fr, sum(r.n_calls for r in results), tails=results)


_PF_KEYS = ("pf_breitung", "pf_hr", "pf_tvedt")


def _sorm_tail(
    ls: LimitState, variables: RandomVector, fr: FORMResult, hessian_step: float
) -> SORMResult:
    """SORM of one limit state at its FORM result."""
    if not fr.converged:
        raise ConvergenceError(
            "SORM needs a converged FORM design point, got converged=False "
            f"after {fr.iterations} iterations",
            method="SORM",
            iterations=fr.iterations,
            residual=fr.residual,
        )
    calls0 = ls.n_calls
    u = np.array(fr.u_star)
    hess = hessian_u(ls, variables, u, step=hessian_step)
    grad = ustar_gradient(ls, variables, u) if ls.has_hessian else np.array(fr.gradient_u)
    kappa = main_curvatures(hess, grad)
    return _result(sorm_probabilities(fr.beta, kappa), kappa, fr, ls.n_calls - calls0)


def _result(
    pfs: Sequence[float],
    curvatures: NDArray[np.float64],
    fr: FORMResult,
    n_calls: int,
    *,
    tails: Sequence[SORMResult] = (),
) -> SORMResult:
    """The result of the three probabilities ``pfs`` (Breitung, Hohenbichler-Rackwitz, Tvedt)
    with their generalized indices."""
    pf_b, pf_hr, pf_t = pfs
    return SORMResult(
        beta_breitung=_gen_beta(pf_b),
        pf_breitung=pf_b,
        beta_hr=_gen_beta(pf_hr),
        pf_hr=pf_hr,
        beta_tvedt=_gen_beta(pf_t),
        pf_tvedt=pf_t,
        curvatures=curvatures,
        form=fr,
        n_calls=n_calls,
        tails=tails,
    )
