"""Mean-value first-order (MVFO, a.k.a. FOSM / Cornell) reliability of an interval event.

The response ``Y`` is linearized at the mean point ``mu_x`` of variables with standard
deviations ``sigma_i``:

.. math::

    \\mu_Y \approx Y(\\mu_x), \\quad
    \\sigma_Y \approx \\sqrt{\textstyle\\sum_i (a_i \\sigma_i)^2}, \\quad
    a_i = \\partial Y / \\partial x_i (\\mu_x),

and the event ``Y <= lower or Y >= upper`` (:class:`~reliability.IntervalEvent`) has the two
disjoint tails

.. math::

    \beta_l = (\\mu_Y - l) / \\sigma_Y, \\quad \beta_u = (u - \\mu_Y) / \\sigma_Y, \\quad
    p_f = \\Phi(-\beta_l) + \\Phi(-\beta_u),

so ``P(lower < Y < upper) = Phi(beta_u) + Phi(beta_l) - 1``. A limit state ``g`` is the event
``lower = 0``: ``beta = mu_g / sigma_g``, ``pf = Phi(-beta)``. The variance share (importance)
of variable ``i`` is ``(a_i sigma_i)^2 / sigma_Y^2``.

The array entry point :func:`mvfo_from_gradient` takes means and gradients computed elsewhere
(e.g. by an adjoint solver) and is vectorized over ``m`` responses.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr, ndtri

from .copula import validate_correlation
from .events import EventLike, as_event
from .exceptions import InputError
from .random_vector import RandomVector
from .results import MVFOResult

__all__ = ["mvfo", "mvfo_from_gradient"]


def _finite(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].reshape(-1)[0]
        raise InputError(f"{name} must be finite, got a value {bad} in {name}")
    return arr


def _linearize(
    mean: ArrayLike,
    gradient: ArrayLike,
    std: ArrayLike,
    what: str,
    correlation: ArrayLike | None = None,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]:
    """Validate shapes; return mean (m?), gradient (m?, d), sigma_g, alpha, variance shares.

    With a correlation ``R`` of ``x``: ``sigma_g^2 = c^T R c`` (``c = a * sigma``), the
    shares are ``c_i (R c)_i / sigma_g^2`` (they sum to 1 and may be negative) and
    ``alpha = -L^T c / sigma_g`` (``L L^T = R``), a unit vector of the independent standard space.
    """
    mean_a = _finite(f"{what}", mean)
    grad_a = _finite("gradient", gradient)
    std_a = _finite("std", std)
    if grad_a.ndim not in (1, 2):
        raise InputError(f"gradient must have shape (d,) or (m, d), got shape {grad_a.shape}")
    if mean_a.shape != grad_a.shape[:-1]:
        raise InputError(
            f"{what} has shape {mean_a.shape} but gradient has shape {grad_a.shape}: expected "
            f"{what} of shape {grad_a.shape[:-1]}"
        )
    if std_a.ndim == 0 or std_a.shape[-1] != grad_a.shape[-1] or std_a.ndim > grad_a.ndim:
        raise InputError(
            f"std has shape {std_a.shape}, expected ({grad_a.shape[-1]},) or {grad_a.shape}"
        )
    if np.any(std_a <= 0.0):
        raise InputError(f"std must be > 0, got std={std_a.reshape(-1)[np.argmin(std_a)]}")
    contrib = grad_a * std_a
    if correlation is None:
        weighted, rotated = contrib, contrib
    else:
        R, L = validate_correlation(correlation)
        if R.shape[0] != grad_a.shape[-1]:
            raise InputError(
                f"correlation has shape {R.shape}, expected ({grad_a.shape[-1]}, "
                f"{grad_a.shape[-1]})"
            )
        weighted, rotated = contrib @ R, contrib @ L
    sigma = np.sqrt(np.maximum(np.sum(contrib * weighted, axis=-1), 0.0))
    zero = sigma[..., None] == 0.0
    safe = np.where(sigma == 0.0, 1.0, sigma)[..., None]
    alpha = np.where(zero, 0.0, -rotated / safe)
    shares = np.where(zero, 0.0, contrib * weighted / safe**2)
    return mean_a, grad_a, sigma, alpha, shares


def _ratio(num: NDArray[np.float64], sigma: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    """``num / sigma`` with ``±inf`` for ``sigma == 0`` (NaN for 0/0 raises)."""
    zero = sigma == 0.0
    if np.any(zero & (num == 0.0)):
        raise InputError(
            f"{what}: zero standard deviation (zero gradient) with the mean on the limit, "
            f"the reliability index is undefined"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(zero, np.copysign(np.inf, num), num / np.where(zero, 1.0, sigma))


def _out(a: NDArray[np.float64]) -> float | NDArray[np.float64]:
    return float(a) if a.ndim == 0 else a


def mvfo_from_gradient(
    mean: ArrayLike,
    gradient: ArrayLike,
    std: ArrayLike,
    *,
    lower: ArrayLike = 0.0,
    upper: ArrayLike = math.inf,
    correlation: ArrayLike | None = None,
) -> MVFOResult:
    """MVFO of the event ``Y <= lower or Y >= upper`` from a mean and gradient (vectorized).

    The array counterpart of :func:`mvfo` for values computed elsewhere (e.g. by an adjoint
    solver). The default bounds ``lower = 0``, ``upper = inf`` make it the limit-state event
    ``g <= 0`` of ``g = Y``.

    Args:
        mean: ``Y(mu_x)``, scalar or shape ``(m,)`` for ``m`` responses.
        gradient: ``dY/dx`` at ``mu_x``, shape ``(d,)`` or ``(m, d)``.
        std: Standard deviations ``sigma_i`` of the variables, shape ``(d,)`` (or ``(m, d)``).
        lower: Lower bound(s) of the safe interval, broadcastable to ``mean``; ``-inf`` for
            none.
        upper: Upper bound(s), broadcastable to ``mean``; ``+inf`` for none.
        correlation: Optional ``(d, d)`` linear correlation matrix of the variables; then
            ``sigma_Y^2 = sum_ij a_i s_i R_ij a_j s_j`` and the importances are the covariance
            shares ``c_i (R c)_i / sigma_Y^2`` (``c = a * s``), which sum to 1.

    Returns:
        An :class:`MVFOResult`; its scalar fields are arrays of shape ``(m,)`` for array input.

    Raises:
        InputError: On inconsistent shapes, non-finite values, ``std <= 0``, NaN bounds,
            ``lower >= upper``, both bounds infinite, or a zero gradient with the mean on a
            bound.
    """
    mean_a, grad_a, sigma, alpha, shares = _linearize(mean, gradient, std, "mean", correlation)
    lo = np.asarray(lower, dtype=float)
    up = np.asarray(upper, dtype=float)
    if np.any(np.isnan(lo)) or np.any(np.isnan(up)):
        raise InputError(f"bounds must not be NaN, got lower={lower!r}, upper={upper!r}")
    try:
        lo, up, _ = np.broadcast_arrays(lo, up, mean_a)
    except ValueError:
        raise InputError(
            f"lower/upper of shapes {lo.shape}/{up.shape} do not broadcast to mean {mean_a.shape}"
        ) from None
    if np.any(lo >= up):
        raise InputError(f"lower must be < upper, got lower={lower!r}, upper={upper!r}")
    has_lo, has_up = np.isfinite(lo), np.isfinite(up)
    if not np.all(has_lo | has_up):
        raise InputError(
            f"give a finite lower and/or upper bound, got lower={lower!r}, upper={upper!r}"
        )
    beta_lo = _ratio(mean_a - lo, sigma, "mvfo (lower)")
    beta_up = _ratio(up - mean_a, sigma, "mvfo (upper)")
    pf_lo, pf_up = ndtr(-beta_lo), ndtr(-beta_up)
    pf = pf_lo + pf_up
    one_sided = ~(has_lo & has_up)
    beta = np.where(has_lo & ~has_up, beta_lo, np.where(has_up & ~has_lo, beta_up, -ndtri(pf)))
    reliability = np.where(
        one_sided, ndtr(np.where(has_lo, beta_lo, beta_up)), ndtr(beta_up) + ndtr(beta_lo) - 1.0
    )
    # alpha points towards the failure of the more probable tail: + for the upper tail
    upper_dominates = (pf_up > pf_lo)[..., None]
    alpha = np.where(upper_dominates, -alpha, alpha)
    return MVFOResult(
        beta=_out(beta),
        pf=_out(pf),
        reliability=_out(reliability),
        mean=_out(mean_a),
        std=_out(sigma),
        lower=_out(np.array(lo)),
        upper=_out(np.array(up)),
        beta_lower=_out(beta_lo),
        beta_upper=_out(beta_up),
        pf_lower=_out(pf_lo),
        pf_upper=_out(pf_up),
        gradient=grad_a,
        alpha=alpha,
        importance=shares,
    )


def _correlation(variables: RandomVector) -> NDArray[np.float64] | None:
    """Linear correlation of ``x`` (None when the coordinates are uncorrelated)."""
    if variables.is_independent:
        return None
    R = variables.correlation
    return None if np.array_equal(R, np.eye(variables.dim)) else R


def mvfo(event: EventLike, variables: RandomVector) -> MVFOResult:
    """Mean-value first-order probability of an event: one call of ``Y`` plus one gradient.

    Args:
        event: An :class:`~reliability.IntervalEvent` ``Y <= lower or Y >= upper``, or a limit
            state ``g`` (the event ``g <= 0``) as a :class:`~reliability.LimitState` or
            callable.
        variables: The random variables; with a copula the first-order variance is
            ``a^T Sigma a`` with the covariance ``Sigma`` of ``x``
            (:attr:`~reliability.RandomVector.covariance`).

    Returns:
        :class:`MVFOResult`: ``beta_lower = (mu_Y - lower) / sigma_Y``,
        ``beta_upper = (upper - mu_Y) / sigma_Y``, ``pf = Phi(-beta_lower) + Phi(-beta_upper)``;
        for a limit state ``beta = g(mu) / sigma_g`` and ``pf = Phi(-beta)``.
    """
    ev = as_event(event)
    ls = ev.response
    calls0 = ls.n_calls
    mean = variables.mean
    res = mvfo_from_gradient(
        ls(mean),
        ls.gradient(mean),
        variables.std,
        lower=ev.lower,
        upper=ev.upper,
        correlation=_correlation(variables),
    )
    return MVFOResult(**{**res.__dict__, "n_calls": ls.n_calls - calls0, "names": variables.names})
