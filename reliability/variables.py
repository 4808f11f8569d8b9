"""Random variables and vectors and their isoprobabilistic transform to standard normal space.

Each marginal ``X_i`` is mapped to a standard normal ``U_i`` by the marginal (Nataf, which for
independent variables is also the Rosenblatt) transform

.. math::

    x_i = T_i(u_i) = F_i^{-1}(\\Phi(u_i)), \\qquad u_i = T_i^{-1}(x_i) = \\Phi^{-1}(F_i(x_i)),

whose Jacobian is diagonal: ``dx_i/du_i = phi(u_i) / f_i(x_i)``. Closed forms are used for every
distribution (no numerical ``F^{-1}(Phi(u))`` in the tails).

Vectors of them, with random *blocks* (:class:`RandomBlock`, e.g. a clearance vector uniform
in a ball) and a :class:`~reliability.GaussianCopula`, are
:class:`~reliability.random_vector.RandomVector`.

Randomness always flows through an explicit generator; :func:`as_generator` turns a seed into a
:class:`numpy.random.Generator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr, ndtri

from .exceptions import InputError

__all__ = [
    "LogNormal",
    "Normal",
    "RandomBlock",
    "RandomVariable",
    "RngLike",
    "Uniform",
    "as_generator",
    "phi",
    "as_real",
    "var_label",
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


def phi(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Standard normal density ``phi(u) = exp(-u^2/2) / sqrt(2 pi)``, elementwise."""
    return _INV_SQRT_2PI * np.exp(-0.5 * u * u)


def var_label(kind: str, name: str | None) -> str:
    """``"Normal 'x1'"`` (kind and name) or ``"Normal"`` (unnamed), to start messages."""
    return f"{kind} {name!r}" if name else kind


def _check_finite(kind: str, name: str | None, **values: float) -> None:
    for key, value in values.items():
        if not math.isfinite(value):
            raise InputError(f"{var_label(kind, name)}: {key} must be finite, got {key}={value!r}")


def _check_positive(kind: str, name: str | None, **values: float) -> None:
    for key, value in values.items():
        if value <= 0.0:
            raise InputError(f"{var_label(kind, name)}: {key} must be > 0, got {key}={value}")


def _set_reals(obj: RandomVariable, kind: str, *keys: str) -> None:
    """Replace each field ``key`` of the frozen ``obj`` by its :func:`as_real` value."""
    for key in keys:
        object.__setattr__(obj, key, as_real(kind, obj.name, key, getattr(obj, key)))


def as_real(kind: str, name: str | None, key: str, value: object) -> float:
    """``float(value)`` of a distribution parameter ``key``.

    Raises:
        InputError: Naming the variable, ``key`` and ``value`` if it is not a real number.
    """
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(
            f"{var_label(kind, name)}: {key} must be a real number, got {key}={value!r}"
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
        _set_reals(self, "Normal", "mean", "std")
        _check_finite("Normal", self.name, mean=self.mean, std=self.std)
        _check_positive("Normal", self.name, std=self.std)

    def pdf(self, x: ArrayLike) -> NDArray[np.float64]:
        return phi((np.asarray(x, dtype=float) - self.mean) / self.std) / self.std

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
        _set_reals(self, "LogNormal", "mean", "std")
        _check_finite("LogNormal", self.name, mean=self.mean, std=self.std)
        _check_positive("LogNormal", self.name, mean=self.mean, std=self.std)

    @classmethod
    def from_log_params(cls, mu_log: float, sigma_log: float, name: str | None = None) -> LogNormal:
        """Build from the mean ``mu_log`` and standard deviation ``sigma_log`` of ``ln X``.

        Raises:
            InputError: If ``sigma_log`` is not > 0 or a parameter is not finite.
        """
        mu_log = as_real("LogNormal", name, "mu_log", mu_log)
        sigma_log = as_real("LogNormal", name, "sigma_log", sigma_log)
        _check_finite("LogNormal", name, mu_log=mu_log, sigma_log=sigma_log)
        _check_positive("LogNormal", name, sigma_log=sigma_log)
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
            out = phi(z) / (self.sigma_log * x)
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
        _set_reals(self, "Uniform", "low", "high")
        _check_finite("Uniform", self.name, low=self.low, high=self.high)
        if self.low >= self.high:
            raise InputError(
                f"{var_label('Uniform', self.name)}: low must be < high, "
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
        return (self.high - self.low) * phi(np.asarray(u, dtype=float))

    def d2x_du2(self, u: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=float)
        return -(self.high - self.low) * u * phi(u)


class RandomBlock:
    """Interface of a random *vector* block of ``dim`` dependent coordinates (e.g. a clearance).

    A block maps ``dim`` independent standard normals ``w`` to its physical coordinates ``x``
    with a dense, invertible transform. Implementations (frozen dataclasses) live in
    :mod:`~reliability.distributions`: :class:`~reliability.UniformBall`,
    :class:`~reliability.RayleighVector`.
    """

    name: str | None
    dim: int

    @property
    def mean(self) -> NDArray[np.float64]:
        """Mean vector, shape ``(dim,)``."""
        raise NotImplementedError

    @property
    def covariance(self) -> NDArray[np.float64]:
        """Covariance matrix, shape ``(dim, dim)``."""
        raise NotImplementedError

    @property
    def std(self) -> NDArray[np.float64]:
        """Standard deviations of the coordinates, shape ``(dim,)``."""
        return np.sqrt(np.diag(self.covariance))

    def x_from_w(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Physical coordinates of standard normal points ``w`` (shape ``(..., dim)``)."""
        raise NotImplementedError

    def w_from_x(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Standard normal points of physical coordinates ``x`` (shape ``(..., dim)``)."""
        raise NotImplementedError

    def jacobian(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """Jacobian ``dx/dw``, shape ``(..., dim, dim)``."""
        raise NotImplementedError

    def coordinate_names(self, base: str) -> tuple[str, ...]:
        """Names of the coordinates of a block called ``base``: ``base[1]``, ``base[2]``, ..."""
        return tuple(f"{base}[{i + 1}]" for i in range(self.dim))


def __getattr__(name: str) -> object:
    """``reliability.variables.RandomVector`` still works (it lives in :mod:`.random_vector`)."""
    if name == "RandomVector":
        from .random_vector import RandomVector

        return RandomVector
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
