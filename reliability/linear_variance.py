"""Variance of linear responses of correlated components grouped into tolerance variables.

A response ``Y = a . x`` of ``n_c`` components with standard deviations ``sigma_c`` and linear
correlation ``R`` has the first-order variance ``Var Y = a^T Sigma a`` with
``Sigma = D R D``, ``D = diag(sigma)``. When component ``c`` belongs to variable ``v(c)`` and
``sigma_c = T_{v(c)} f_{v(c)} / k`` (tolerance ``T_v``, unit factor ``f_v``, sigma rule ``k``),

.. math::

    \\operatorname{Var} Y = \\sum_{v, w} Q_{vw} T_v T_w, \\quad
    Q_{vw} = \\sum_{c \\in v} \\sum_{c' \\in w} b_c R_{cc'} b_{c'}, \\quad
    b_c = a_c f_{v(c)} / k,

a quadratic form in the tolerances with the exact gradient
``d Var Y / d T_v = 2 (Q T)_v``. ``Q`` is symmetric positive semi-definite (``R`` is); its
diagonal ``Q_vv`` is the independent model's coefficient ``s_v = sum_{c in v} b_c^2`` when the
components of one variable are uncorrelated among themselves. With ``R = I``, ``Q = diag(s)``.
A negative correlation (or gradients of opposite signs with a positive one) makes off-diagonal
entries negative: the variance is then not increasing in every tolerance.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InputError

__all__ = [
    "check_correlation",
    "variance_matrices",
    "quadratic_variance",
    "quadratic_variance_half_gradient",
]


def check_correlation(correlation: ArrayLike, n: int, *, tol: float = 1e-10) -> NDArray:
    """A valid ``(n, n)`` correlation matrix: finite, symmetric, unit diagonal, entries in
    ``[-1, 1]``, positive semi-definite (eigenvalues ``>= -tol``); a read-only copy.

    Raises:
        InputError: one line naming what is wrong.
    """
    r = np.array(correlation, dtype=float)
    if r.shape != (n, n):
        raise InputError(f"correlation must have shape ({n}, {n}), got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise InputError("correlation must be finite")
    if not np.allclose(r, r.T, rtol=0.0, atol=1e-12):
        i, j = np.unravel_index(int(np.argmax(np.abs(r - r.T))), r.shape)
        raise InputError(
            f"correlation must be symmetric, got correlation[{i}, {j}]={r[i, j]} and "
            f"correlation[{j}, {i}]={r[j, i]}"
        )
    if not np.allclose(np.diag(r), 1.0, rtol=0.0, atol=1e-12):
        i = int(np.argmax(np.abs(np.diag(r) - 1.0)))
        raise InputError(
            f"correlation must have a unit diagonal, got correlation[{i}, {i}]={r[i, i]}"
        )
    if np.any(np.abs(r) > 1.0 + 1e-12):
        i, j = np.unravel_index(int(np.argmax(np.abs(r))), r.shape)
        raise InputError(
            f"correlation entries must be in [-1, 1], got correlation[{i}, {j}]={r[i, j]}"
        )
    low = float(np.linalg.eigvalsh(0.5 * (r + r.T))[0])
    if low < -tol:
        raise InputError(
            f"correlation must be positive semi-definite, got the smallest eigenvalue {low:.3g}"
        )
    r.setflags(write=False)
    return r


def variance_matrices(
    scaled_gradients: ArrayLike,
    component_variable: ArrayLike,
    n_variables: int,
    correlation: ArrayLike,
) -> NDArray[np.float64]:
    """``Q[..., v, w] = sum_{c in v, c' in w} b[..., c] R[c, c'] b[..., c']``.

    Args:
        scaled_gradients: ``b[..., c] = a[..., c] f_{v(c)} / k``, shape ``(..., n_c)``.
        component_variable: ``v(c)``, integers in ``[0, n_variables)``, shape ``(n_c,)``.
        n_variables: ``n_v``.
        correlation: ``R``, shape ``(n_c, n_c)`` (valid: :func:`check_correlation`).

    Returns:
        Array ``(..., n_v, n_v)``, symmetric positive semi-definite in the last two axes.
    """
    b = np.asarray(scaled_gradients, dtype=float)
    cv = np.asarray(component_variable, dtype=np.int64)
    onehot = np.zeros((cv.size, int(n_variables)))
    onehot[np.arange(cv.size), cv] = 1.0
    w = b[..., :, None] * onehot  # (..., n_c, n_v): column v holds b_c for c in v
    q = np.einsum("...cv,cd,...dw->...vw", w, np.asarray(correlation, dtype=float), w)
    return 0.5 * (q + np.swapaxes(q, -1, -2))  # exactly symmetric


def quadratic_variance(q: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Var = T^T Q T`` over the leading axes of ``q`` ``(..., n_v, n_v)``; ``t`` ``(n_v,)``."""
    return np.einsum("...vw,v,w->...", q, t, t)


def quadratic_variance_half_gradient(
    q: NDArray[np.float64], t: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``(1/2) d Var / d T = Q T``, shape ``(..., n_v)``."""
    return np.einsum("...vw,w->...v", q, t)
