"""Kreisselmeier-Steinhauser soft minimum, the smooth stand-in for ``min`` over positions."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError

__all__ = ["ks_min"]


def ks_min(values: ArrayLike, rho: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Kreisselmeier-Steinhauser soft minimum over the last axis, and its gradient.

    .. math::

        KS_\\rho(R) = -\\frac{1}{\\rho} \\log \\sum_p e^{-\\rho R_p}
        = m - \\frac{1}{\\rho} \\log \\sum_p e^{-\\rho (R_p - m)}, \\quad m = \\min_p R_p,

    evaluated with the shift ``m`` (log-sum-exp) so that no exponential overflows. Since the sum
    holds the term ``e^0 = 1`` and at most ``n`` terms ``<= 1``,
    ``m - log(n)/rho <= KS_rho(R) <= m`` (equality on the left when all ``R_p`` are equal).
    The gradient is the soft-max weight vector
    ``dKS/dR_p = e^{-rho (R_p - m)} / sum_q e^{-rho (R_q - m)}`` (positive, summing to 1).

    Args:
        values: Array ``(..., n)``; the minimum is taken over the last axis.
        rho: Sharpness ``> 0``; ``inf`` gives the exact minimum (weights on the first argmin).

    Returns:
        ``(ks, weights)``: ``ks`` of shape ``(...)`` and ``dks/dvalues`` of shape ``(..., n)``.

    Raises:
        InputError: If ``values`` is empty or not finite, or ``rho <= 0``.
    """
    r = np.asarray(values, dtype=float)
    if r.ndim == 0 or r.shape[-1] == 0:
        raise InputError(f"ks_min: values must have a non-empty last axis, got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise InputError(f"ks_min: values must be finite, got {r[~np.isfinite(r)][0]}")
    if not (isinstance(rho, int | float | np.floating) and rho > 0):
        raise InputError(f"ks_min: rho must be > 0, got rho={rho!r}")
    m = np.min(r, axis=-1, keepdims=True)
    if math.isinf(rho):
        weights = np.zeros_like(r)
        np.put_along_axis(weights, np.argmin(r, axis=-1)[..., None], 1.0, axis=-1)
        return m[..., 0], weights
    e = np.exp(-rho * (r - m))
    total = np.sum(e, axis=-1, keepdims=True)
    ks = m - np.log(total) / rho
    return ks[..., 0], e / total
