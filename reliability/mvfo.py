"""Mean-value first-order (MVFO, a.k.a. FOSM / Cornell) reliability.

``g`` is linearized at the mean point ``mu_x`` of independent variables with standard deviations
``sigma_i``:

.. math::

    \\mu_g \\approx g(\\mu_x), \\quad
    \\sigma_g \\approx \\sqrt{\\textstyle\\sum_i (a_i \\sigma_i)^2}, \\quad
    a_i = \\partial g / \\partial x_i (\\mu_x), \\quad
    \\beta = \\mu_g / \\sigma_g, \\quad p_f = \\Phi(-\\beta),

and the variance share (importance) of variable ``i`` is ``(a_i sigma_i)^2 / sigma_g^2``. The
two-sided variant treats a response ``Y`` with bounds ``lower < Y < upper``:
``P(lower < Y < upper) = Phi(beta_upper) + Phi(beta_lower) - 1``.

The array entry points (``*_from_gradient``) take means and gradients computed elsewhere (e.g.
by an adjoint solver) and are vectorized over ``m`` limit states.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr

from .copula import validate_correlation
from .exceptions import InputError
from .limit_state import LimitStateLike, as_limit_state
from .random_vector import RandomVector
from .results import MVFOResult, TwoSidedMVFOResult

__all__ = [
    "mvfo",
    "mvfo_from_gradient",
    "mvfo_two_sided",
    "mvfo_two_sided_from_gradient",
]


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
    mean_g: ArrayLike,
    gradient: ArrayLike,
    std: ArrayLike,
    *,
    correlation: ArrayLike | None = None,
) -> MVFOResult:
    """MVFO from a mean value and gradient computed by the caller (vectorized).

    Args:
        mean_g: ``g(mu_x)``, scalar or shape ``(m,)`` for ``m`` limit states.
        gradient: ``dg/dx`` at ``mu_x``, shape ``(d,)`` or ``(m, d)``.
        std: Standard deviations ``sigma_i`` of the variables, shape ``(d,)`` (or ``(m, d)``).
        correlation: Optional ``(d, d)`` linear correlation matrix of the variables; then
            ``sigma_g^2 = sum_ij a_i s_i R_ij a_j s_j`` and the importances are the covariance
            shares ``c_i (R c)_i / sigma_g^2`` (``c = a * s``), which sum to 1.

    Returns:
        An :class:`MVFOResult`; its scalar fields are arrays of shape ``(m,)`` for array input.

    Raises:
        InputError: On inconsistent shapes, non-finite values, ``std <= 0``, or a limit state
            with zero gradient and zero mean.
    """
    mean_a, grad_a, sigma, alpha, shares = _linearize(mean_g, gradient, std, "mean_g", correlation)
    beta = _ratio(mean_a, sigma, "mvfo")
    return MVFOResult(
        beta=_out(beta),
        pf=_out(ndtr(-beta)),
        reliability=_out(ndtr(beta)),
        mean_g=_out(mean_a),
        std_g=_out(sigma),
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


def mvfo(limit_state: LimitStateLike, variables: RandomVector) -> MVFOResult:
    """Mean-value first-order reliability of ``g``: one ``g`` call plus one gradient.

    Args:
        limit_state: ``g(x)`` (safe if > 0), a :class:`~reliability.LimitState` or callable.
        variables: The random variables; with a copula the first-order variance is
            ``a^T Sigma a`` with the covariance ``Sigma`` of ``x``
            (:attr:`~reliability.RandomVector.covariance`).

    Returns:
        :class:`MVFOResult` with ``beta = g(mu) / sigma_g`` and ``pf = Phi(-beta)``.
    """
    ls = as_limit_state(limit_state)
    calls0 = ls.n_calls
    mean = variables.mean
    mean_g = ls(mean)
    grad = ls.gradient(mean)
    res = mvfo_from_gradient(mean_g, grad, variables.std, correlation=_correlation(variables))
    return MVFOResult(**{**res.__dict__, "n_calls": ls.n_calls - calls0, "names": variables.names})


def mvfo_two_sided_from_gradient(
    mean: ArrayLike,
    gradient: ArrayLike,
    std: ArrayLike,
    *,
    lower: ArrayLike,
    upper: ArrayLike,
    correlation: ArrayLike | None = None,
) -> TwoSidedMVFOResult:
    """Two-sided MVFO for ``lower < Y < upper`` from a mean and gradient (vectorized).

    Args:
        mean: ``Y(mu_x)``, scalar or shape ``(m,)``.
        gradient: ``dY/dx`` at ``mu_x``, shape ``(d,)`` or ``(m, d)``.
        std: Standard deviations of the variables, shape ``(d,)`` (or ``(m, d)``).
        lower: Lower bound(s), broadcastable to ``mean``; ``-inf`` for none.
        upper: Upper bound(s), broadcastable to ``mean``; ``+inf`` for none.
        correlation: Optional ``(d, d)`` correlation matrix of the variables (see
            :func:`mvfo_from_gradient`).

    Returns:
        :class:`TwoSidedMVFOResult`.

    Raises:
        InputError: On bad shapes, NaN bounds or ``lower >= upper``.
    """
    mean_a, grad_a, sigma, _, importance = _linearize(mean, gradient, std, "mean", correlation)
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
    beta_up = _ratio(up - mean_a, sigma, "mvfo_two_sided (upper)")
    beta_lo = _ratio(mean_a - lo, sigma, "mvfo_two_sided (lower)")
    pf_up, pf_lo = ndtr(-beta_up), ndtr(-beta_lo)
    return TwoSidedMVFOResult(
        mean=_out(mean_a),
        std=_out(sigma),
        lower=_out(np.array(lo)),
        upper=_out(np.array(up)),
        beta_lower=_out(beta_lo),
        beta_upper=_out(beta_up),
        pf_lower=_out(pf_lo),
        pf_upper=_out(pf_up),
        pf=_out(pf_lo + pf_up),
        reliability=_out(ndtr(beta_up) + ndtr(beta_lo) - 1.0),
        gradient=grad_a,
        importance=importance,
    )


def mvfo_two_sided(
    response: LimitStateLike,
    variables: RandomVector,
    *,
    lower: float,
    upper: float,
) -> TwoSidedMVFOResult:
    """Two-sided MVFO: probability that the response leaves ``(lower, upper)``.

    Args:
        response: ``Y(x)`` as a :class:`~reliability.LimitState` or callable.
        variables: The random variables (with a copula: see :func:`mvfo`).
        lower: Lower bound of ``Y`` (``-inf`` for none).
        upper: Upper bound of ``Y`` (``+inf`` for none).

    Returns:
        :class:`TwoSidedMVFOResult` with
        ``reliability = Phi((upper - mu_Y)/sigma_Y) + Phi((mu_Y - lower)/sigma_Y) - 1``.
    """
    ls = as_limit_state(response, name="Y")
    calls0 = ls.n_calls
    mean = variables.mean
    res = mvfo_two_sided_from_gradient(
        ls(mean),
        ls.gradient(mean),
        variables.std,
        lower=lower,
        upper=upper,
        correlation=_correlation(variables),
    )
    return TwoSidedMVFOResult(
        **{**res.__dict__, "n_calls": ls.n_calls - calls0, "names": variables.names}
    )
