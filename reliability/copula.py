"""Gaussian copula: dependence between random variables through a normal-space correlation.

A :class:`GaussianCopula` with correlation matrix ``R`` couples the marginals ``F_i`` of a
:class:`~reliability.RandomVector` as

.. math::

    x_i = F_i^{-1}(\\Phi(w_i)), \\qquad w = L u, \\qquad L L^T = R, \\qquad u \\sim N(0, I),

that is, ``R`` *is* the correlation of the normal scores ``w_i = Phi^-1(F_i(x_i))`` (the
definition of the Gaussian copula, OpenTURNS' ``NormalCopula``). For normal marginals it is
also the correlation of ``x``; for other marginals the correlation of ``x`` differs slightly
(Nataf) and is computed by :meth:`~reliability.RandomVector.covariance`. The standard space in
which FORM/SORM and importance sampling work is the independent ``u``.

Correlations are given as a full matrix, as named pairs (:meth:`GaussianCopula.from_pairs`) or
as named groups (:meth:`GaussianCopula.from_groups`, a one-factor model per group: variables
sharing groups ``g`` get ``rho_ij = sum_g rho_g``, e.g. "same fixture", "same batch").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InputError

__all__ = ["GaussianCopula", "validate_correlation"]


def _name(names: Sequence[str] | None, i: int) -> str:
    return repr(names[i]) if names is not None else f"#{i}"


def validate_correlation(
    matrix: ArrayLike, *, names: Sequence[str] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Check a correlation matrix and return it with its Cholesky factor ``L`` (``L L^T = R``).

    Args:
        matrix: Square matrix, unit diagonal, symmetric, entries in [-1, 1], positive definite.
        names: Optional variable names used in the messages.

    Returns:
        ``(R, L)`` as new read-only arrays.

    Raises:
        InputError: One line naming the offending entry or pair of variables.
    """
    R = np.array(matrix, dtype=float)
    if R.ndim != 2 or R.shape[0] != R.shape[1] or R.shape[0] == 0:
        raise InputError(f"correlation matrix must be square and non-empty, got shape {R.shape}")
    d = R.shape[0]
    if names is not None and len(names) != d:
        raise InputError(f"correlation matrix is {d} x {d} but {len(names)} names were given")
    if not np.all(np.isfinite(R)):
        i, j = np.argwhere(~np.isfinite(R))[0]
        raise InputError(
            f"correlation of {_name(names, i)} and {_name(names, j)} must be finite, got {R[i, j]}"
        )
    for i in range(d):
        if R[i, i] != 1.0:
            raise InputError(
                f"correlation of {_name(names, i)} with itself must be 1, got {R[i, i]}"
            )
    for i in range(d):
        for j in range(i):
            if R[i, j] != R[j, i]:
                raise InputError(
                    f"correlation matrix is not symmetric: {_name(names, i)}/{_name(names, j)} "
                    f"is {R[i, j]} but {_name(names, j)}/{_name(names, i)} is {R[j, i]}"
                )
            if not -1.0 < R[i, j] < 1.0:
                raise InputError(
                    f"correlation of {_name(names, j)} and {_name(names, i)} must be in (-1, 1), "
                    f"got {R[i, j]}"
                )
    try:
        L = np.linalg.cholesky(R)
    except np.linalg.LinAlgError:
        L = None
    if L is None or np.min(np.diag(L)) < 1e-10:
        # The first leading minor that fails names the variable; its strongest partner the pair.
        k = next(
            k for k in range(1, d + 1) if np.linalg.eigvalsh(R[:k, :k]).min() <= 1e-20 * k or k == d
        )
        i = k - 1
        j = int(np.argmax(np.abs(R[i, :i]))) if i > 0 else 0
        raise InputError(
            f"correlation matrix is not positive definite: {_name(names, j)} and "
            f"{_name(names, i)} (rho={R[i, j]:g}) are inconsistent with the correlations before "
            f"them (smallest eigenvalue of the first {k} variables "
            f"{np.linalg.eigvalsh(R[:k, :k]).min():.3g})"
        )
    R.setflags(write=False)
    L.setflags(write=False)
    return R, L


@dataclass(frozen=True, eq=False)
class GaussianCopula:
    """Gaussian (normal) copula given by its normal-space correlation matrix.

    Args:
        correlation: ``(d, d)`` correlation of the normal scores; validated (symmetric, unit
            diagonal, positive definite).
        names: Optional names of the ``d`` variables, in order (used in messages and by the
            named builders).

    Attributes:
        cholesky: Lower-triangular ``L`` with ``L L^T = correlation``.
    """

    correlation: NDArray[np.float64]
    names: tuple[str, ...] | None = None
    cholesky: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        names = None if self.names is None else tuple(str(n) for n in self.names)
        R, L = validate_correlation(self.correlation, names=names)
        object.__setattr__(self, "correlation", R)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "cholesky", L)
        object.__setattr__(self, "_independent", bool(np.array_equal(R, np.eye(R.shape[0]))))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GaussianCopula):
            return NotImplemented
        return self.names == other.names and np.array_equal(self.correlation, other.correlation)

    def __hash__(self) -> int:
        return hash((self.names, self.correlation.tobytes()))

    @property
    def dim(self) -> int:
        """Number of variables ``d``."""
        return int(self.correlation.shape[0])

    @property
    def is_independent(self) -> bool:
        """True if the correlation is the identity."""
        return self._independent  # type: ignore[attr-defined]

    @classmethod
    def independent(cls, names: Sequence[str]) -> GaussianCopula:
        """The independent copula on ``names``."""
        return cls(np.eye(len(names)), tuple(names))

    @classmethod
    def from_pairs(
        cls, names: Sequence[str], pairs: Mapping[tuple[str, str], float]
    ) -> GaussianCopula:
        """Correlation matrix from named pairs ``{("a", "b"): rho}`` (others 0).

        Raises:
            InputError: On an unknown name, a pair given twice or a non-positive-definite result.
        """
        names = tuple(names)
        index = {n: i for i, n in enumerate(names)}
        R = np.eye(len(names))
        for pair, rho in pairs.items():
            a, b = pair
            for n in (a, b):
                if n not in index:
                    raise InputError(f"correlation pair ({a!r}, {b!r}): no variable named {n!r}")
            i, j = index[a], index[b]
            if i == j:
                raise InputError(f"correlation pair ({a!r}, {b!r}): a variable with itself")
            if R[i, j] != 0.0:
                raise InputError(f"correlation pair ({a!r}, {b!r}) given twice")
            R[i, j] = R[j, i] = float(rho)
        return cls(R, names)

    @classmethod
    def from_groups(
        cls, names: Sequence[str], groups: Mapping[str, tuple[Sequence[str], float]]
    ) -> GaussianCopula:
        """Block correlation matrix from named groups ``{"same fixture": (members, rho)}``.

        Each group is a common factor: two variables get the sum of the ``rho`` of the groups
        they share (``rho_ij = sum_g rho_g``), a variable in no common group with another is
        independent of it. With ``rho_g >= 0`` and ``sum_g rho_g < 1`` per variable the
        matrix is positive definite by construction.

        Raises:
            InputError: On an unknown member, ``rho`` outside [0, 1), or a variable whose groups
                add up to 1 or more (the offending pair is named).
        """
        names = tuple(names)
        index = {n: i for i, n in enumerate(names)}
        R = np.eye(len(names))
        for group, (members, rho) in groups.items():
            rho = float(rho)
            if not 0.0 <= rho < 1.0:
                raise InputError(f"correlation group {group!r}: rho must be in [0, 1), got {rho}")
            idx = []
            for m in members:
                if m not in index:
                    raise InputError(f"correlation group {group!r}: no variable named {m!r}")
                idx.append(index[m])
            for a in idx:
                for b in idx:
                    if a != b:
                        R[a, b] += rho
        return cls(R, names)
