"""Random vectors: marginals and blocks, a Gaussian copula, and the transform to u-space.

A :class:`RandomVector` holds scalar marginals (:class:`~reliability.variables.RandomVariable`)
and random *blocks* (:class:`~reliability.variables.RandomBlock`, e.g. a clearance vector uniform
in a ball) with their own dense transform, and a :class:`~reliability.GaussianCopula` coupling
the scalar variables: ``x = T(L u)`` with ``L L^T = R`` and ``u ~ N(0, I)`` the independent
standard space. The Jacobian ``dx/du`` is diagonal for independent scalar variables and dense
otherwise (:meth:`RandomVector.jacobian`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_triangular

from .copula import GaussianCopula
from .exceptions import InputError
from .variables import Normal, RandomBlock, RandomVariable, RngLike, as_generator

__all__ = ["RandomVector"]


def _copula_for(
    copula: GaussianCopula | ArrayLike | None, names: tuple[str, ...]
) -> GaussianCopula:
    if copula is None:
        return GaussianCopula.independent(names)
    if isinstance(copula, GaussianCopula):
        if copula.dim != len(names):
            raise InputError(
                f"RandomVector: the copula has dimension {copula.dim}, the vector {len(names)}"
            )
        if copula.names is not None and copula.names != names:
            raise InputError(
                f"RandomVector: the copula's names {copula.names!r} differ from the vector's "
                f"{names!r}"
            )
        return GaussianCopula(copula.correlation, names)
    return GaussianCopula(np.asarray(copula, dtype=float), names)


@dataclass(frozen=True)
class RandomVector:
    """A vector of random variables with names, its dependence and its transform to u-space.

    The components are scalar :class:`RandomVariable` marginals and :class:`RandomBlock`
    vectors (a block of ``k`` coordinates takes ``k`` consecutive places). Dependence between
    scalar variables is a :class:`~reliability.GaussianCopula` (``x = T(L u)``, ``u ~ N(0, I)``
    the independent standard space of FORM/SORM/importance sampling); blocks are independent
    of everything else. Arrays of points have the coordinates along the last axis: a point is
    shape ``(d,)``, a batch of ``n`` points shape ``(n, d)``.

    Args:
        variables: The components, in order.
        names: Optional coordinate names (``d`` of them); default each variable's ``name``
            (``name[1]``, ``name[2]``, ... for a block), else ``"x1"``, ``"x2"``, ...
        copula: Optional :class:`~reliability.GaussianCopula` or ``(d, d)`` normal-space
            correlation matrix; default independent.

    Raises:
        InputError: If there is no variable, an element is of the wrong type, names are
            duplicated or of the wrong count, or the copula couples a block coordinate.
    """

    variables: tuple[RandomVariable | RandomBlock, ...]
    names: tuple[str, ...] | None = None
    copula: GaussianCopula | None = None

    def __post_init__(self) -> None:
        variables = tuple(self.variables)
        if not variables:
            raise InputError("RandomVector: needs at least one variable, got variables=()")
        slices, start = [], 0
        for i, var in enumerate(variables):
            if not isinstance(var, (RandomVariable, RandomBlock)):
                raise InputError(
                    f"RandomVector: variable {i} must be a RandomVariable (Normal, LogNormal, "
                    f"Uniform, TruncatedNormal) or a RandomBlock, got {var!r}"
                )
            k = var.dim if isinstance(var, RandomBlock) else 1
            slices.append(slice(start, start + k))
            start += k
        if self.names is None:
            names_list: list[str] = []
            for i, v in enumerate(variables):
                base = v.name or f"x{len(names_list) + 1}"
                if isinstance(v, RandomBlock):
                    names_list.extend(v.coordinate_names(v.name or f"b{i + 1}"))
                else:
                    names_list.append(base)
            names = tuple(names_list)
        else:
            names = tuple(str(n) for n in self.names)
            if len(names) != start:
                raise InputError(
                    f"RandomVector: got {len(names)} names for {start} variables: names={names!r}"
                )
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InputError(f"RandomVector: duplicated variable names {duplicates!r}")
        copula = _copula_for(self.copula, names)
        R = copula.correlation
        for var, sl in zip(variables, slices, strict=True):
            if isinstance(var, RandomBlock):
                block = np.zeros((sl.stop - sl.start, start))
                block[:, sl] = np.eye(sl.stop - sl.start)
                if not np.array_equal(R[sl, :], block):
                    raise InputError(
                        f"RandomVector: the copula may only couple scalar variables, but it "
                        f"correlates the block coordinate {names[sl.start]!r}"
                    )
        object.__setattr__(self, "variables", variables)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "copula", copula)
        object.__setattr__(self, "_slices", tuple(slices))
        object.__setattr__(self, "_dim", start)
        object.__setattr__(self, "_has_blocks", any(isinstance(v, RandomBlock) for v in variables))

    @classmethod
    def from_dict(
        cls,
        variables: Mapping[str, RandomVariable | RandomBlock],
        *,
        copula: GaussianCopula | ArrayLike | None = None,
    ) -> RandomVector:
        """Build from an ordered mapping ``{name: variable}`` (scalar variables only)."""
        return cls(tuple(variables.values()), tuple(variables.keys()), copula)

    def with_copula(self, copula: GaussianCopula | ArrayLike | None) -> RandomVector:
        """The same marginals with another copula (None: independent)."""
        return RandomVector(self.variables, self.names, copula)

    def __len__(self) -> int:
        return self._dim  # type: ignore[attr-defined]

    @property
    def dim(self) -> int:
        """Number of coordinates ``d``."""
        return self._dim  # type: ignore[attr-defined]

    @property
    def slices(self) -> tuple[slice, ...]:
        """Coordinates of each component (a slice of length 1 for a scalar variable)."""
        return self._slices  # type: ignore[attr-defined]

    @property
    def has_blocks(self) -> bool:
        """True if a component is a :class:`RandomBlock`."""
        return self._has_blocks  # type: ignore[attr-defined]

    @property
    def is_independent(self) -> bool:
        """True if all coordinates are independent (independent copula, no block)."""
        return self.copula.is_independent and not self.has_blocks  # type: ignore[union-attr]

    @property
    def is_componentwise(self) -> bool:
        """True if ``x_i`` depends on ``u_i`` only (diagonal Jacobian ``dx/du``)."""
        return self.is_independent

    @property
    def mean(self) -> NDArray[np.float64]:
        """Means, shape ``(d,)``."""
        return np.concatenate([np.atleast_1d(np.asarray(v.mean, float)) for v in self.variables])  # type: ignore[attr-defined]

    @property
    def std(self) -> NDArray[np.float64]:
        """Standard deviations, shape ``(d,)``."""
        return np.concatenate([np.atleast_1d(np.asarray(v.std, float)) for v in self.variables])  # type: ignore[attr-defined]

    @property
    def correlation(self) -> NDArray[np.float64]:
        """Linear correlation matrix of ``x``, shape ``(d, d)`` (see :attr:`covariance`)."""
        std = self.std
        corr = self.covariance / np.outer(std, std)
        np.fill_diagonal(corr, 1.0)
        return corr

    @property
    def covariance(self) -> NDArray[np.float64]:
        """Covariance matrix of ``x``, shape ``(d, d)``.

        Blocks contribute their own covariance. For two scalar variables of normal-space
        correlation ``rho`` the covariance is exact for normal marginals
        (``rho s_i s_j``) and otherwise ``E[x_i x_j] - m_i m_j`` by a 2-D Gauss-Hermite rule of
        64 x 64 points (the Nataf correlation; it differs from ``rho`` for non-normal
        marginals).
        """
        d = self.dim
        cov = np.zeros((d, d))
        std = self.std
        scalars = []
        for var, sl in zip(self.variables, self.slices, strict=True):
            if isinstance(var, RandomBlock):
                cov[sl, sl] = var.covariance
            else:
                cov[sl.start, sl.start] = std[sl.start] ** 2
                scalars.append((sl.start, var))
        R = self.copula.correlation  # type: ignore[union-attr]
        for a, (i, vi) in enumerate(scalars):
            for j, vj in scalars[:a]:
                rho = R[i, j]
                if rho == 0.0:
                    continue
                if isinstance(vi, Normal) and isinstance(vj, Normal):
                    c = rho * std[i] * std[j]
                else:
                    c = _gauss_hermite_covariance(vi, vj, rho)
                cov[i, j] = cov[j, i] = c
        return cov

    def _columns(self, a: ArrayLike, what: str) -> NDArray[np.float64]:
        arr = np.asarray(a, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.dim:
            raise InputError(
                f"RandomVector: {what} must have shape ({self.dim},) or (n, {self.dim}), "
                f"got shape {arr.shape}"
            )
        return arr

    def _marginal(self, method: str, a: NDArray[np.float64]) -> NDArray[np.float64]:
        """Apply the component transforms to correlated normal scores ``w`` (or back)."""
        out = np.empty_like(a)
        block_method = {"x_from_u": "x_from_w", "u_from_x": "w_from_x"}[method]
        for var, sl in zip(self.variables, self.slices, strict=True):
            if isinstance(var, RandomBlock):
                out[..., sl] = getattr(var, block_method)(a[..., sl])
            else:
                out[..., sl.start] = getattr(var, method)(a[..., sl.start])
        return out

    def _correlate(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """``w = L u`` (identity for the independent copula)."""
        if self.copula.is_independent:  # type: ignore[union-attr]
            return u
        return u @ self.copula.cholesky.T  # type: ignore[union-attr]

    def to_x(self, u: ArrayLike) -> NDArray[np.float64]:
        """Map standard normal points ``u`` (shape ``(d,)`` or ``(n, d)``) to physical space."""
        return self._marginal("x_from_u", self._correlate(self._columns(u, "u")))

    def to_u(self, x: ArrayLike) -> NDArray[np.float64]:
        """Map physical points ``x`` (shape ``(d,)`` or ``(n, d)``) to standard normal space."""
        w = self._marginal("u_from_x", self._columns(x, "x"))
        if self.copula.is_independent:  # type: ignore[union-attr]
            return w
        L = self.copula.cholesky  # type: ignore[union-attr]
        return solve_triangular(L, w.T, lower=True).T

    def _marginal_jacobian(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Block-diagonal ``dx/dw``, shape ``(d, d)`` for a point ``w`` of shape ``(d,)``."""
        jac = np.zeros((self.dim, self.dim))
        for var, sl in zip(self.variables, self.slices, strict=True):
            if isinstance(var, RandomBlock):
                jac[sl, sl] = var.jacobian(w[sl])
            else:
                jac[sl.start, sl.start] = var.dx_du(w[sl.start])
        return jac

    def jacobian(self, u: ArrayLike) -> NDArray[np.float64]:
        """Full Jacobian ``dx/du`` at one point ``u`` (shape ``(d,)``), shape ``(d, d)``.

        ``dx/du = D(w) L`` with ``w = L u`` and ``D`` the block-diagonal Jacobian of the
        component transforms; diagonal for independent scalar variables.
        """
        u = self._columns(u, "u")
        if u.ndim != 1:
            raise InputError(f"RandomVector.jacobian: u must have shape ({self.dim},)")
        jac = self._marginal_jacobian(self._correlate(u))
        if self.copula.is_independent:  # type: ignore[union-attr]
            return jac
        return jac @ self.copula.cholesky  # type: ignore[union-attr]

    def gradient_to_u(self, u: ArrayLike, gradient_x: ArrayLike) -> NDArray[np.float64]:
        """Chain rule ``dG/du = (dx/du)^T dg/dx`` at one point ``u``, shape ``(d,)``."""
        grad = np.asarray(gradient_x, dtype=float)
        if self.is_componentwise:
            return grad * self.jacobian_x_u(u)
        return self.jacobian(u).T @ grad

    def _apply(self, method: str, a: ArrayLike, what: str) -> NDArray[np.float64]:
        if not self.is_componentwise:
            raise InputError(
                f"RandomVector: {method} is component-wise and needs independent scalar "
                f"variables; use RandomVector.jacobian for a copula or a block"
            )
        arr = self._columns(a, what)
        out = np.empty_like(arr)
        for j, var in enumerate(self.variables):
            out[..., j] = getattr(var, method)(arr[..., j])
        return out

    def jacobian_x_u(self, u: ArrayLike) -> NDArray[np.float64]:
        """Diagonal of the Jacobian ``dx/du`` at ``u``, same shape as ``u``.

        Only for independent scalar variables (:attr:`is_componentwise`), where the full
        Jacobian is ``np.diag(jacobian_x_u(u))``; otherwise use :meth:`jacobian`.
        """
        return self._apply("dx_du", u, "u")

    def hessian_x_u(self, u: ArrayLike) -> NDArray[np.float64]:
        """Diagonal second derivatives ``d2x_i/du_i^2`` at ``u`` (component-wise vectors only)."""
        return self._apply("d2x_du2", u, "u")

    def sample(self, n: int, rng: RngLike) -> NDArray[np.float64]:
        """Draw ``n`` independent samples, shape ``(n, d)``, as ``T(L U)`` with ``U ~ N(0, I)``.

        Args:
            n: Number of samples (>= 0).
            rng: Generator or seed (see :func:`as_generator`).
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise InputError(f"RandomVector.sample: n must be an integer >= 0, got n={n!r}")
        gen = as_generator(rng)
        return self.to_x(gen.standard_normal((int(n), self.dim)))

    def index(self, name: str) -> int:
        """Position of the coordinate called ``name``."""
        try:
            return self.names.index(name)  # type: ignore[union-attr]
        except ValueError:
            raise InputError(f"RandomVector: no variable named {name!r}") from None

    def as_dict(self, values: Sequence[float] | NDArray[np.float64]) -> dict[str, float]:
        """Label a vector of ``d`` values with the coordinate names."""
        return dict(zip(self.names, (float(v) for v in values), strict=True))  # type: ignore[arg-type]


_GH_NODES, _GH_WEIGHTS = np.polynomial.hermite_e.hermegauss(64)
_GH_WEIGHTS = _GH_WEIGHTS / _GH_WEIGHTS.sum()


def _gauss_hermite_covariance(vi: RandomVariable, vj: RandomVariable, rho: float) -> float:
    """``Cov(x_i, x_j)`` for normal scores of correlation ``rho`` (64 x 64 Gauss-Hermite)."""
    z1, z2 = np.meshgrid(_GH_NODES, _GH_NODES, indexing="ij")
    w = np.outer(_GH_WEIGHTS, _GH_WEIGHTS)
    xi = vi.x_from_u(z1)
    xj = vj.x_from_u(rho * z1 + math.sqrt(1.0 - rho * rho) * z2)
    mi, mj = float(np.sum(w * xi)), float(np.sum(w * xj))
    return float(np.sum(w * (xi - mi) * (xj - mj)))
