"""More marginals and random vector blocks: truncated normal, uniform-in-ball, Rayleigh magnitude.

* :class:`TruncatedNormal`: a normal process ``N(mu, sigma^2)`` restricted to ``[low, high]``
  (a part from a sorted batch); one-sided with an infinite bound. Closed-form moments
  (``alpha = (low - mu)/sigma``, ``beta = (high - mu)/sigma``, ``Z = Phi(beta) - Phi(alpha)``):
  ``mean = mu + sigma (phi(alpha) - phi(beta)) / Z`` and
  ``var = sigma^2 [1 + (alpha phi(alpha) - beta phi(beta))/Z - ((phi(alpha) - phi(beta))/Z)^2]``.
  The transform ``x = F^-1(Phi(u))`` is evaluated from the nearer tail, so it stays accurate
  far out in ``u``.
* :class:`UniformBall` and :class:`RayleighVector`: isotropic random vectors
  ``x = c + R n`` (direction ``n`` uniform on the sphere, magnitude ``R`` independent of it),
  e.g. a joint clearance. Their transform from ``d`` independent standard normals ``w`` takes
  the direction from the normals, ``n = w / |w|``, and the radius by matching the radial CDFs
  (Rosenblatt on the radius): ``F_R(R) = F_chi_d(|w|)``, ``F_chi_d(t) = P(d/2, t^2/2)``. For
  the ball ``F_R(r) = (r / radius)^d``; for the Rayleigh magnitude
  ``F_R(r) = 1 - exp(-r^2 / (2 sigma^2))``, which in 2-D is exactly two independent
  ``N(0, sigma^2)`` components (``R = sigma |w|``).
  The Jacobian is ``dx/dw = R'(t) n n^T + (R(t)/t) (I - n n^T)``, ``t = |w|``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import gammainc, gammaincc, gammainccinv, gammaincinv, gammaln, ndtr, ndtri

from .exceptions import InputError
from .variables import RandomBlock, RandomVariable, as_real, phi, var_label

__all__ = ["RayleighVector", "TruncatedNormal", "UniformBall"]


@dataclass(frozen=True)
class TruncatedNormal(RandomVariable):
    """Normal ``N(mu, sigma^2)`` truncated to ``[low, high]`` (one bound may be infinite).

    Args:
        mu: Mean of the parent (untruncated) normal, in the variable's unit.
        sigma: Standard deviation of the parent normal (> 0), same unit.
        low: Lower bound (``-inf`` for a one-sided truncation from above).
        high: Upper bound (> low; ``+inf`` for a one-sided truncation from below).
        name: Optional name.

    ``mean`` and ``std`` are those of the truncated variable itself.
    """

    mu: float
    sigma: float
    low: float = -math.inf
    high: float = math.inf
    name: str | None = None

    def __post_init__(self) -> None:
        kind = "TruncatedNormal"
        for key in ("mu", "sigma", "low", "high"):
            object.__setattr__(self, key, as_real(kind, self.name, key, getattr(self, key)))
        for key in ("mu", "sigma"):
            if not math.isfinite(getattr(self, key)):
                raise InputError(
                    f"{var_label(kind, self.name)}: {key} must be finite, got {getattr(self, key)}"
                )
        if self.sigma <= 0.0:
            raise InputError(f"{var_label(kind, self.name)}: sigma must be > 0, got {self.sigma}")
        if math.isnan(self.low) or math.isnan(self.high) or not self.low < self.high:
            raise InputError(
                f"{var_label(kind, self.name)}: low must be < high, got low={self.low}, "
                f"high={self.high}"
            )
        if math.isinf(self.low) and math.isinf(self.high):
            raise InputError(
                f"{var_label(kind, self.name)}: at least one bound must be finite (else use Normal)"
            )
        if self._mass <= 1e-300:
            raise InputError(
                f"{var_label(kind, self.name)}: [low, high] = [{self.low}, {self.high}] holds no "
                f"probability of N({self.mu}, {self.sigma}^2)"
            )

    @property
    def _a(self) -> float:
        return (self.low - self.mu) / self.sigma

    @property
    def _b(self) -> float:
        return (self.high - self.mu) / self.sigma

    @property
    def _mass(self) -> float:
        a, b = self._a, self._b
        if a > 0.0:  # both bounds in the upper tail: difference of survival functions
            return float(ndtr(-a) - ndtr(-b))
        return float(ndtr(b) - ndtr(a))

    @property
    def mean(self) -> float:
        """Mean of the truncated variable."""
        a, b, z = self._a, self._b, self._mass
        return self.mu + self.sigma * float(phi(np.float64(a)) - phi(np.float64(b))) / z

    @property
    def std(self) -> float:
        """Standard deviation of the truncated variable."""
        a, b, z = self._a, self._b, self._mass
        pa, pb = float(phi(np.float64(a))), float(phi(np.float64(b)))
        apa = a * pa if math.isfinite(a) else 0.0
        bpb = b * pb if math.isfinite(b) else 0.0
        var = 1.0 + (apa - bpb) / z - ((pa - pb) / z) ** 2
        return self.sigma * math.sqrt(max(var, 0.0))

    def _z(self, x: ArrayLike) -> NDArray[np.float64]:
        return (np.asarray(x, dtype=float) - self.mu) / self.sigma

    def pdf(self, x: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=float)
        inside = (x >= self.low) & (x <= self.high)
        return np.where(inside, phi(self._z(x)) / (self.sigma * self._mass), 0.0)

    def cdf(self, x: ArrayLike) -> NDArray[np.float64]:
        return ndtr(self.u_from_x(x))

    def ppf(self, q: ArrayLike) -> NDArray[np.float64]:
        q = np.asarray(q, dtype=float)
        return self._from_tails(q, 1.0 - q)

    def _from_tails(self, p_lo: NDArray[np.float64], p_hi: NDArray[np.float64]) -> NDArray:
        """Quantile from the lower-tail probability ``p_lo`` or, above 1/2, from ``p_hi``.

        Each side uses the normal tail that is small there, so no ``1 - tiny`` cancellation.
        """
        a, b, m = self._a, self._b, self._mass
        with np.errstate(invalid="ignore", divide="ignore"):
            if a > 0.0:
                from_lo = -ndtri(ndtr(-a) - p_lo * m)
            else:
                from_lo = ndtri(ndtr(a) + p_lo * m)
            if b < 0.0:
                from_hi = ndtri(ndtr(b) - p_hi * m)
            else:
                from_hi = -ndtri(ndtr(-b) + p_hi * m)
        zz = np.where(p_lo <= 0.5, from_lo, from_hi)
        return np.clip(self.mu + self.sigma * zz, self.low, self.high)

    def x_from_u(self, u: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=float)
        return self._from_tails(ndtr(u), ndtr(-u))

    def u_from_x(self, x: ArrayLike) -> NDArray[np.float64]:
        z = np.clip(self._z(x), self._a, self._b)
        a, b, m = self._a, self._b, self._mass
        if a > 0.0:
            cdf = (ndtr(-a) - ndtr(-z)) / m
        else:
            cdf = (ndtr(z) - ndtr(a)) / m
        if b < 0.0:
            sf = (ndtr(b) - ndtr(z)) / m
        else:
            sf = (ndtr(-z) - ndtr(-b)) / m
        with np.errstate(invalid="ignore", divide="ignore"):
            lower = ndtri(np.clip(cdf, 0.0, 1.0))
            upper = -ndtri(np.clip(sf, 0.0, 1.0))
        return np.where(cdf <= 0.5, lower, upper)

    def dx_du(self, u: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=float)
        z = self._z(self.x_from_u(u))
        return self.sigma * self._mass * np.exp(0.5 * (z * z - u * u))

    def d2x_du2(self, u: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=float)
        z = self._z(self.x_from_u(u))
        dx = self.sigma * self._mass * np.exp(0.5 * (z * z - u * u))
        return dx * (-u + z * dx / self.sigma)


_T_MIN = 1e-8  # below this |w| the radial map is linear to machine precision


class _RadialBlock(RandomBlock):
    """Isotropic vector ``x = center + R(|w|) w/|w|`` (subclasses define the radial law)."""

    center: tuple[float, ...]

    def _check(self, kind: str, scale_key: str) -> None:
        if isinstance(self.dim, bool) or not isinstance(self.dim, (int, np.integer)):
            raise InputError(f"{var_label(kind, self.name)}: dim must be an integer >= 1")
        if self.dim < 1:
            raise InputError(f"{var_label(kind, self.name)}: dim must be >= 1, got dim={self.dim}")
        scale = as_real(kind, self.name, scale_key, getattr(self, scale_key))
        if not (math.isfinite(scale) and scale > 0.0):
            raise InputError(
                f"{var_label(kind, self.name)}: {scale_key} must be > 0, got {scale_key}={scale}"
            )
        object.__setattr__(self, scale_key, scale)
        center = (0.0,) * self.dim if self.center is None else tuple(map(float, self.center))
        if len(center) != self.dim or not all(map(math.isfinite, center)):
            raise InputError(
                f"{var_label(kind, self.name)}: center must be {self.dim} finite values, "
                f"got center={self.center!r}"
            )
        object.__setattr__(self, "center", center)

    # radius from the chi_d lower/upper tail probabilities, and back
    def _radius(self, q: NDArray, s: NDArray) -> NDArray:
        raise NotImplementedError

    def _tails(self, r: NDArray) -> tuple[NDArray, NDArray]:
        raise NotImplementedError

    def _radius_pdf(self, r: NDArray) -> NDArray:
        raise NotImplementedError

    @property
    def _r_max(self) -> float:
        return math.inf

    @property
    def mean(self) -> NDArray[np.float64]:
        return np.array(self.center)

    def _second_moment(self) -> float:
        raise NotImplementedError

    @property
    def covariance(self) -> NDArray[np.float64]:
        return self._second_moment() / self.dim * np.eye(self.dim)

    def _chi_pdf(self, t: NDArray) -> NDArray:
        k = self.dim
        return np.exp(
            (k - 1) * np.log(t) - 0.5 * t * t - (0.5 * k - 1) * math.log(2.0) - gammaln(0.5 * k)
        )

    def _polar(self, w: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        w = np.asarray(w, dtype=float)
        t = np.linalg.norm(w, axis=-1)
        te = np.maximum(t, _T_MIN)
        half = 0.5 * self.dim
        r = self._radius(gammainc(half, 0.5 * te * te), gammaincc(half, 0.5 * te * te))
        return w, te, r

    def x_from_w(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        w, te, r = self._polar(w)
        return np.array(self.center) + (r / te)[..., None] * w

    def w_from_x(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        y = np.asarray(x, dtype=float) - np.array(self.center)
        r = np.linalg.norm(y, axis=-1)
        q, s = self._tails(np.maximum(r, 1e-300))
        half = 0.5 * self.dim
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.sqrt(2.0 * np.where(q <= 0.5, gammaincinv(half, q), gammainccinv(half, s)))
            t = np.where(r > self._r_max, np.inf, t)
            scale = np.where(r > 0.0, t / np.maximum(r, 1e-300), 0.0)
        return scale[..., None] * y

    def jacobian(self, w: NDArray[np.float64]) -> NDArray[np.float64]:
        w, te, r = self._polar(w)
        n = w / te[..., None]
        dr = self._chi_pdf(te) / self._radius_pdf(r)
        ratio = r / te
        eye = np.eye(self.dim)
        nn = n[..., :, None] * n[..., None, :]
        return (dr - ratio)[..., None, None] * nn + ratio[..., None, None] * eye


@dataclass(frozen=True)
class UniformBall(_RadialBlock):
    """Random vector uniformly distributed in a ``dim``-dimensional ball (e.g. a clearance).

    Args:
        radius: Radius of the ball (> 0), in the coordinates' unit.
        dim: Dimension ``d`` (>= 1; 1 is a uniform on ``[c - r, c + r]``).
        center: Centre, ``dim`` values; default the origin.
        name: Optional name (coordinates are named ``name[1]``, ...).

    Moments: ``mean = center``, ``Cov = radius^2 / (d + 2) I``; ``|x - c| / radius`` has CDF
    ``r^d``.
    """

    radius: float
    dim: int = 3
    center: tuple[float, ...] | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        self._check("UniformBall", "radius")

    def _radius(self, q: NDArray, s: NDArray) -> NDArray:
        d = self.dim
        with np.errstate(divide="ignore"):
            return self.radius * np.where(q <= 0.5, q ** (1.0 / d), np.exp(np.log1p(-s) / d))

    def _tails(self, r: NDArray) -> tuple[NDArray, NDArray]:
        q = np.minimum(r / self.radius, 1.0) ** self.dim
        return q, 1.0 - q

    @property
    def _r_max(self) -> float:
        return self.radius

    def _radius_pdf(self, r: NDArray) -> NDArray:
        return self.dim * r ** (self.dim - 1) / self.radius**self.dim

    def _second_moment(self) -> float:
        return self.dim / (self.dim + 2.0) * self.radius**2


@dataclass(frozen=True)
class RayleighVector(_RadialBlock):
    """Isotropic random vector whose magnitude is Rayleigh with scale ``sigma``.

    In 2-D this is exactly two independent ``N(0, sigma^2)`` components (the usual model of a
    radial positioning error); in other dimensions the direction is uniform and the magnitude
    keeps the Rayleigh law ``F(r) = 1 - exp(-r^2 / (2 sigma^2))``.

    Args:
        sigma: Rayleigh scale (> 0): the standard deviation of each component in 2-D.
        dim: Dimension ``d`` (>= 1), default 2.
        center: Centre, ``dim`` values; default the origin.
        name: Optional name.

    Moments: ``mean = center``, ``E|x - c|^2 = 2 sigma^2``, ``Cov = 2 sigma^2 / d I``.
    """

    sigma: float
    dim: int = 2
    center: tuple[float, ...] | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        self._check("RayleighVector", "sigma")

    def _radius(self, q: NDArray, s: NDArray) -> NDArray:
        with np.errstate(divide="ignore"):
            log_s = np.where(q <= 0.5, np.log1p(-q), np.log(s))
        return self.sigma * np.sqrt(-2.0 * log_s)

    def _tails(self, r: NDArray) -> tuple[NDArray, NDArray]:
        e = -0.5 * (r / self.sigma) ** 2
        return -np.expm1(e), np.exp(e)

    def _radius_pdf(self, r: NDArray) -> NDArray:
        return r / self.sigma**2 * np.exp(-0.5 * (r / self.sigma) ** 2)

    def _second_moment(self) -> float:
        return 2.0 * self.sigma**2
