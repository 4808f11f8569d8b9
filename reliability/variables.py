"""Independent random variables and their isoprobabilistic transform to standard normal space.

Each marginal ``X_i`` is mapped to a standard normal ``U_i`` by the marginal (Nataf, which for
independent variables is also the Rosenblatt) transform

.. math::

    x_i = T_i(u_i) = F_i^{-1}(\\Phi(u_i)), \\qquad u_i = T_i^{-1}(x_i) = \\Phi^{-1}(F_i(x_i)),

whose Jacobian is diagonal: ``dx_i/du_i = phi(u_i) / f_i(x_i)``. Closed forms are used for every
distribution (no numerical ``F^{-1}(Phi(u))`` in the tails).

Randomness always flows through an explicit generator; :func:`as_generator` turns a seed into a
:class:`numpy.random.Generator`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr, ndtri

from .exceptions import InputError

__all__ = [
    "LogNormal",
    "Normal",
    "RandomVariable",
    "RandomVector",
    "RngLike",
    "Uniform",
    "as_generator",
]

RngLike = np.random.Generator | int | np.integer | np.random.SeedSequence
"""Anything :func:`as_generator` accepts: a Generator, an integer seed or a SeedSequence."""

_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


def as_generator(rng: RngLike) -> np.random.Generator:
    """Return a :class:`numpy.random.Generator` from a generator or a seed.

    Args:
        rng: A Generator (returned as is), a non-negative integer seed or a SeedSequence.
            ``None`` is refused on purpose: every result of the package must be reproducible.

    Raises:
        InputError: If ``rng`` is None or of another type.
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer, np.random.SeedSequence)) and not isinstance(rng, bool):
        return np.random.default_rng(rng)
    raise InputError(
        f"rng must be a numpy.random.Generator or an integer seed (for reproducibility), "
        f"got rng={rng!r}"
    )


def _phi(u: NDArray[np.float64]) -> NDArray[np.float64]:
    return _INV_SQRT_2PI * np.exp(-0.5 * u * u)


def _label(kind: str, name: str | None) -> str:
    return f"{kind} {name!r}" if name else kind


def _check_finite(kind: str, name: str | None, **values: float) -> None:
    for key, value in values.items():
        if not math.isfinite(value):
            raise InputError(f"{_label(kind, name)}: {key} must be finite, got {key}={value!r}")


def _as_float(kind: str, name: str | None, key: str, value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(
            f"{_label(kind, name)}: {key} must be a real number, got {key}={value!r}"
        ) from None


class RandomVariable:
    """Interface shared by the marginal distributions (all SI units are the user's).

    Subclasses are frozen dataclasses exposing ``mean`` and ``std`` (of the variable itself),
    ``name``, the ``pdf``/``cdf``/``ppf`` and the transform ``x_from_u``/``u_from_x`` with its
    first and second derivatives ``dx_du``/``d2x_du2``. All methods are vectorized.
    """

    name: str | None

    def pdf(self, x: ArrayLike) -> NDArray[np.float64]:
        """Probability density function at ``x``."""
        raise NotImplementedError

    def cdf(self, x: ArrayLike) -> NDArray[np.float64]:
        """Cumulative distribution function at ``x``."""
        raise NotImplementedError

    def ppf(self, q: ArrayLike) -> NDArray[np.float64]:
        """Quantile function (inverse CDF) at probabilities ``q`` in [0, 1]."""
        raise NotImplementedError

    def x_from_u(self, u: ArrayLike) -> NDArray[np.float64]:
        """Physical value ``x = F^-1(Phi(u))`` of the standard normal value ``u``."""
        raise NotImplementedError

    def u_from_x(self, x: ArrayLike) -> NDArray[np.float64]:
        """Standard normal value ``u = Phi^-1(F(x))`` of the physical value ``x``."""
        raise NotImplementedError

    def dx_du(self, u: ArrayLike) -> NDArray[np.float64]:
        """Derivative ``dx/du`` of the transform at ``u`` (always > 0)."""
        raise NotImplementedError

    def d2x_du2(self, u: ArrayLike) -> NDArray[np.float64]:
        """Second derivative ``d2x/du2`` of the transform at ``u`` (used by SORM)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Normal(RandomVariable):
    """Normal (Gaussian) variable ``N(mean, std^2)``.

    Args:
        mean: Mean value, in the variable's unit.
        std: Standard deviation (> 0), same unit.
        name: Optional name used in messages and by :class:`RandomVector`.
    """

    mean: float
    std: float
    name: str | None = None

    def __post_init__(self) -> None:
        for key in ("mean", "std"):
            object.__setattr__(self, key, _as_float("Normal", self.name, key, getattr(self, key)))
        _check_finite("Normal", self.name, mean=self.mean, std=self.std)
        if self.std <= 0.0:
            raise InputError(f"{_label('Normal', self.name)}: std must be > 0, got std={self.std}")

    def pdf(self, x: ArrayLike) -> NDArray[np.float64]:
        return _phi((np.asarray(x, dtype=float) - self.mean) / self.std) / self.std

    def cdf(self, x: ArrayLike) -> NDArray[np.float64]:
        return ndtr((np.asarray(x, dtype=float) - self.mean) / self.std)

    def ppf(self, q: ArrayLike) -> NDArray[np.float64]:
        return self.mean + self.std * ndtri(np.asarray(q, dtype=float))

    def x_from_u(self, u: ArrayLike) -> NDArray[np.float64]:
        return self.mean + self.std * np.asarray(u, dtype=float)

    def u_from_x(self, x: ArrayLike) -> NDArray[np.float64]:
        return (np.asarray(x, dtype=float) - self.mean) / self.std

    def dx_du(self, u: ArrayLike) -> NDArray[np.float64]:
        return np.full(np.shape(u), self.std)

    def d2x_du2(self, u: ArrayLike) -> NDArray[np.float64]:
        return np.zeros(np.shape(u))


@dataclass(frozen=True)
class LogNormal(RandomVariable):
    """Log-normal variable given by the mean and standard deviation of the variable itself.

    ``ln X ~ N(mu_log, sigma_log^2)`` with ``sigma_log^2 = ln(1 + (std/mean)^2)`` and
    ``mu_log = ln(mean) - sigma_log^2 / 2``. Use :meth:`from_log_params` to give
    ``mu_log, sigma_log`` directly.

    Args:
        mean: Mean of ``X`` (> 0), in the variable's unit.
        std: Standard deviation of ``X`` (> 0), same unit.
        name: Optional name used in messages and by :class:`RandomVector`.
    """

    mean: float
    std: float
    name: str | None = None

    def __post_init__(self) -> None:
        for key in ("mean", "std"):
            value = _as_float("LogNormal", self.name, key, getattr(self, key))
            object.__setattr__(self, key, value)
        _check_finite("LogNormal", self.name, mean=self.mean, std=self.std)
        if self.mean <= 0.0:
            raise InputError(
                f"{_label('LogNormal', self.name)}: mean must be > 0, got mean={self.mean}"
            )
        if self.std <= 0.0:
            raise InputError(
                f"{_label('LogNormal', self.name)}: std must be > 0, got std={self.std}"
            )

    @classmethod
    def from_log_params(cls, mu_log: float, sigma_log: float, name: str | None = None) -> LogNormal:
        """Build from the mean ``mu_log`` and standard deviation ``sigma_log`` of ``ln X``.

        Raises:
            InputError: If ``sigma_log`` is not > 0 or a parameter is not finite.
        """
        mu_log = _as_float("LogNormal", name, "mu_log", mu_log)
        sigma_log = _as_float("LogNormal", name, "sigma_log", sigma_log)
        _check_finite("LogNormal", name, mu_log=mu_log, sigma_log=sigma_log)
        if sigma_log <= 0.0:
            raise InputError(
                f"{_label('LogNormal', name)}: sigma_log must be > 0, got sigma_log={sigma_log}"
            )
        mean = math.exp(mu_log + 0.5 * sigma_log**2)
        std = mean * math.sqrt(math.expm1(sigma_log**2))
        return cls(mean, std, name)

    @property
    def sigma_log(self) -> float:
        """Standard deviation of ``ln X``."""
        return math.sqrt(math.log1p((self.std / self.mean) ** 2))

    @property
    def mu_log(self) -> float:
        """Mean of ``ln X``."""
        return math.log(self.mean) - 0.5 * self.sigma_log**2

    def pdf(self, x: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = (np.log(x) - self.mu_log) / self.sigma_log
            out = _phi(z) / (self.sigma_log * x)
        return np.where(x > 0.0, out, 0.0)

    def cdf(self, x: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            out = ndtr((np.log(x) - self.mu_log) / self.sigma_log)
        return np.where(x > 0.0, out, 0.0)

    def ppf(self, q: ArrayLike) -> NDArray[np.float64]:
        return np.exp(self.mu_log + self.sigma_log * ndtri(np.asarray(q, dtype=float)))

    def x_from_u(self, u: ArrayLike) -> NDArray[np.float64]:
        return np.exp(self.mu_log + self.sigma_log * np.asarray(u, dtype=float))

    def u_from_x(self, x: ArrayLike) -> NDArray[np.float64]:
        with np.errstate(divide="ignore", invalid="ignore"):
            return (np.log(np.asarray(x, dtype=float)) - self.mu_log) / self.sigma_log

    def dx_du(self, u: ArrayLike) -> NDArray[np.float64]:
        return self.sigma_log * self.x_from_u(u)

    def d2x_du2(self, u: ArrayLike) -> NDArray[np.float64]:
        return self.sigma_log**2 * self.x_from_u(u)


@dataclass(frozen=True)
class Uniform(RandomVariable):
    """Uniform variable on ``[low, high]``.

    Args:
        low: Lower bound, in the variable's unit.
        high: Upper bound (> low), same unit.
        name: Optional name used in messages and by :class:`RandomVector`.
    """

    low: float
    high: float
    name: str | None = None

    def __post_init__(self) -> None:
        for key in ("low", "high"):
            object.__setattr__(self, key, _as_float("Uniform", self.name, key, getattr(self, key)))
        _check_finite("Uniform", self.name, low=self.low, high=self.high)
        if self.low >= self.high:
            raise InputError(
                f"{_label('Uniform', self.name)}: low must be < high, "
                f"got low={self.low}, high={self.high}"
            )

    @property
    def mean(self) -> float:
        """Mean ``(low + high) / 2``."""
        return 0.5 * (self.low + self.high)

    @property
    def std(self) -> float:
        """Standard deviation ``(high - low) / sqrt(12)``."""
        return (self.high - self.low) / math.sqrt(12.0)

    def pdf(self, x: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=float)
        inside = (x >= self.low) & (x <= self.high)
        return np.where(inside, 1.0 / (self.high - self.low), 0.0)

    def cdf(self, x: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=float)
        return np.clip((x - self.low) / (self.high - self.low), 0.0, 1.0)

    def ppf(self, q: ArrayLike) -> NDArray[np.float64]:
        return self.low + (self.high - self.low) * np.asarray(q, dtype=float)

    def x_from_u(self, u: ArrayLike) -> NDArray[np.float64]:
        return self.low + (self.high - self.low) * ndtr(np.asarray(u, dtype=float))

    def u_from_x(self, x: ArrayLike) -> NDArray[np.float64]:
        return ndtri(self.cdf(x))

    def dx_du(self, u: ArrayLike) -> NDArray[np.float64]:
        return (self.high - self.low) * _phi(np.asarray(u, dtype=float))

    def d2x_du2(self, u: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=float)
        return -(self.high - self.low) * u * _phi(u)


@dataclass(frozen=True)
class RandomVector:
    """A vector of independent random variables with names, and its transform to u-space.

    Arrays of points have the variables along the last axis: a point is shape ``(d,)``, a batch
    of ``n`` points shape ``(n, d)``.

    Args:
        variables: The marginals, in order.
        names: Optional names; default to each variable's ``name``, else ``"x1"``, ``"x2"``, ...

    Raises:
        InputError: If there is no variable, an element is not a :class:`RandomVariable`, or
            names are duplicated or of the wrong count.
    """

    variables: tuple[RandomVariable, ...]
    names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        variables = tuple(self.variables)
        if not variables:
            raise InputError("RandomVector: needs at least one variable, got variables=()")
        for i, var in enumerate(variables):
            if not isinstance(var, RandomVariable):
                raise InputError(
                    f"RandomVector: variable {i} must be a Normal, LogNormal or Uniform, "
                    f"got {var!r}"
                )
        if self.names is None:
            names = tuple(v.name or f"x{i + 1}" for i, v in enumerate(variables))
        else:
            names = tuple(str(n) for n in self.names)
            if len(names) != len(variables):
                raise InputError(
                    f"RandomVector: got {len(names)} names for {len(variables)} variables: "
                    f"names={names!r}"
                )
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InputError(f"RandomVector: duplicated variable names {duplicates!r}")
        object.__setattr__(self, "variables", variables)
        object.__setattr__(self, "names", names)

    @classmethod
    def from_dict(cls, variables: Mapping[str, RandomVariable]) -> RandomVector:
        """Build from an ordered mapping ``{name: variable}``."""
        return cls(tuple(variables.values()), tuple(variables.keys()))

    def __len__(self) -> int:
        return len(self.variables)

    @property
    def dim(self) -> int:
        """Number of variables ``d``."""
        return len(self.variables)

    @property
    def mean(self) -> NDArray[np.float64]:
        """Means, shape ``(d,)``."""
        return np.array([v.mean for v in self.variables])  # type: ignore[attr-defined]

    @property
    def std(self) -> NDArray[np.float64]:
        """Standard deviations, shape ``(d,)``."""
        return np.array([v.std for v in self.variables])  # type: ignore[attr-defined]

    def _columns(self, a: ArrayLike, what: str) -> NDArray[np.float64]:
        arr = np.asarray(a, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.dim:
            raise InputError(
                f"RandomVector: {what} must have shape ({self.dim},) or (n, {self.dim}), "
                f"got shape {arr.shape}"
            )
        return arr

    def _apply(self, method: str, a: ArrayLike, what: str) -> NDArray[np.float64]:
        arr = self._columns(a, what)
        out = np.empty_like(arr)
        for j, var in enumerate(self.variables):
            out[..., j] = getattr(var, method)(arr[..., j])
        return out

    def to_x(self, u: ArrayLike) -> NDArray[np.float64]:
        """Map standard normal points ``u`` (shape ``(d,)`` or ``(n, d)``) to physical space."""
        return self._apply("x_from_u", u, "u")

    def to_u(self, x: ArrayLike) -> NDArray[np.float64]:
        """Map physical points ``x`` (shape ``(d,)`` or ``(n, d)``) to standard normal space."""
        return self._apply("u_from_x", x, "x")

    def jacobian_x_u(self, u: ArrayLike) -> NDArray[np.float64]:
        """Diagonal of the Jacobian ``dx/du`` at ``u``, same shape as ``u``.

        The transform of independent variables is component-wise, so the full Jacobian is
        ``np.diag(jacobian_x_u(u))``; the chain rule reads ``dG/du_i = dg/dx_i * dx_i/du_i``.
        """
        return self._apply("dx_du", u, "u")

    def hessian_x_u(self, u: ArrayLike) -> NDArray[np.float64]:
        """Diagonal second derivatives ``d2x_i/du_i^2`` at ``u``, same shape as ``u``."""
        return self._apply("d2x_du2", u, "u")

    def sample(self, n: int, rng: RngLike) -> NDArray[np.float64]:
        """Draw ``n`` independent samples, shape ``(n, d)``, as ``T(U)`` with ``U ~ N(0, I)``.

        Args:
            n: Number of samples (>= 0).
            rng: Generator or seed (see :func:`as_generator`).
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise InputError(f"RandomVector.sample: n must be an integer >= 0, got n={n!r}")
        gen = as_generator(rng)
        return self.to_x(gen.standard_normal((int(n), self.dim)))

    def index(self, name: str) -> int:
        """Position of the variable called ``name``."""
        try:
            return self.names.index(name)  # type: ignore[union-attr]
        except ValueError:
            raise InputError(f"RandomVector: no variable named {name!r}") from None

    def as_dict(self, values: Sequence[float] | NDArray[np.float64]) -> dict[str, float]:
        """Label a vector of ``d`` values with the variable names."""
        return dict(zip(self.names, (float(v) for v in values), strict=True))  # type: ignore[arg-type]
