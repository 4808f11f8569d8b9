"""Quality measures: sigma rules, process capability (Cp, Cpk) and ppm outside a band.

Conventions of the quality engineer (ISO 22514-2, AIAG SPC manual):

* A tolerance ``T`` is the half-width of the band ``nominal +- T``. A sigma rule ``k`` (``"3sigma"``
  by default) with a capability ``Cpk`` means ``T = k Cpk sigma``
  (:func:`sigma_from_tolerance`); ``"uniform"`` means a uniform on ``+-T``,
  ``sigma = T / sqrt(3)``.
* ``Cp = (U - L) / (6 sigma)`` (two-sided bands only) and
  ``Cpk = min(U - mu, mu - L) / (3 sigma)``; with a one-sided band ``Cpk`` is the one-sided
  ``Cpu = (U - mu) / (3 sigma)`` or ``Cpl = (mu - L) / (3 sigma)``.
* ppm = parts per million outside the band: ``1e6 (1 - R)`` for a reliability ``R``; for a
  normal characteristic ``1e6 [Phi((L - mu)/sigma) + Phi((mu - U)/sigma)]``.

Sampled estimates carry intervals: ppm by the exact Clopper-Pearson binomial interval (default;
conservative and defined for zero failures) or Wilson's score interval; ``Cp`` by the exact
chi-square interval ``Cp sqrt(chi2_{a/2, n-1} / (n-1)) .. Cp sqrt(chi2_{1-a/2, n-1} / (n-1))``;
``Cpk`` by Bissell's (1990) normal approximation ``Cpk +- z sqrt(1/(9n) + Cpk^2 / (2(n-1)))``.
These intervals assume independent samples (crude Monte Carlo), not a QMC design.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats
from scipy.special import ndtr, ndtri

from .exceptions import InputError
from .results import FrozenResult, SamplingResult
from .sampling import binomial_interval

__all__ = [
    "CapabilityResult",
    "capability_from_moments",
    "capability_from_samples",
    "cp",
    "cpk",
    "ppm",
    "ppm_interval",
    "ppm_normal",
    "ppm_of_sampling",
    "sigma_from_tolerance",
    "sigma_rule",
    "tolerance_from_sigma",
]

_RULE = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*-?\s*sigma\s*$", re.IGNORECASE)


def sigma_rule(rule: str | float) -> float:
    """The factor ``k`` of a sigma rule ``T = k sigma``.

    Args:
        rule: ``"3sigma"``, ``"4.5 sigma"``, ``"6-sigma"``, a positive number, or ``"uniform"``
            (``k = sqrt(3)``: ``T`` is the half-width of a uniform distribution).

    Raises:
        InputError: On anything else.
    """
    if isinstance(rule, str):
        if rule.strip().lower() == "uniform":
            return math.sqrt(3.0)
        m = _RULE.match(rule)
        if m is None:
            raise InputError(
                f"sigma rule must look like '3sigma' or be 'uniform' or a number > 0, got {rule!r}"
            )
        k = float(m.group(1))
    elif isinstance(rule, (int, float)) and not isinstance(rule, bool):
        k = float(rule)
    else:
        raise InputError(f"sigma rule must be a string or a number > 0, got {rule!r}")
    if not (math.isfinite(k) and k > 0.0):
        raise InputError(f"sigma rule factor must be > 0, got {rule!r}")
    return k


def _positive(key: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise InputError(f"{key} must be > 0, got {key}={value!r}")
    return value


def _rule_factor(rule: str | float, capability: float) -> float:
    capability = _positive("cpk", capability)
    if isinstance(rule, str) and rule.strip().lower() == "uniform" and capability != 1.0:
        raise InputError(
            f"a capability applies to a sigma rule, not to 'uniform' (cpk={capability})"
        )
    return sigma_rule(rule) * capability


def sigma_from_tolerance(
    tolerance: float, *, rule: str | float = "3sigma", cpk: float = 1.0
) -> float:
    """Standard deviation ``sigma = T / (k Cpk)`` of a tolerance ``+-T``.

    Args:
        tolerance: Half-width ``T`` of the band (> 0), in the variable's unit.
        rule: Sigma rule (see :func:`sigma_rule`), default ``"3sigma"``.
        cpk: Process capability ``Cpk`` (> 0) of the centred process, default 1.
    """
    return _positive("tolerance", tolerance) / _rule_factor(rule, cpk)


def tolerance_from_sigma(sigma: float, *, rule: str | float = "3sigma", cpk: float = 1.0) -> float:
    """Tolerance half-width ``T = k Cpk sigma`` (the inverse of :func:`sigma_from_tolerance`)."""
    return _positive("sigma", sigma) * _rule_factor(rule, cpk)


def _band(lower: float, upper: float) -> tuple[float, float]:
    lower, upper = float(lower), float(upper)
    if math.isnan(lower) or math.isnan(upper) or not lower < upper:
        raise InputError(f"band: need lower < upper, got lower={lower}, upper={upper}")
    if math.isinf(lower) and math.isinf(upper):
        raise InputError("band: at least one bound must be finite, got both infinite")
    return lower, upper


def cp(std: float, lower: float, upper: float) -> float:
    """Potential capability ``Cp = (U - L) / (6 sigma)`` of a two-sided band.

    Raises:
        InputError: If ``std <= 0`` or a bound is infinite (``Cp`` needs both).
    """
    lower, upper = _band(lower, upper)
    if math.isinf(lower) or math.isinf(upper):
        raise InputError(f"Cp needs a two-sided band, got lower={lower}, upper={upper}")
    return (upper - lower) / (6.0 * _positive("std", std))


def cpk(mean: float, std: float, lower: float, upper: float) -> float:
    """``Cpk = min(U - mu, mu - L) / (3 sigma)``; one-sided ``Cpu``/``Cpl`` for a one-sided band."""
    lower, upper = _band(lower, upper)
    s = _positive("std", std)
    return min((upper - float(mean)) / (3.0 * s), (float(mean) - lower) / (3.0 * s))


def ppm(pf: float) -> float:
    """Parts per million ``1e6 pf`` of a probability outside the band ``pf`` in [0, 1]."""
    pf = float(pf)
    if not 0.0 <= pf <= 1.0:
        raise InputError(f"ppm: the probability must be in [0, 1], got {pf!r}")
    return 1e6 * pf


def ppm_normal(mean: float, std: float, lower: float, upper: float) -> float:
    """ppm of a normal characteristic outside ``(lower, upper)`` (both tails, exact)."""
    lower, upper = _band(lower, upper)
    s = _positive("std", std)
    return 1e6 * float(ndtr((lower - float(mean)) / s) + ndtr((float(mean) - upper) / s))


def ppm_interval(
    n_outside: int,
    n_samples: int,
    *,
    confidence: float = 0.95,
    method: str = "clopper-pearson",
) -> tuple[float, float, float]:
    """Sampled ppm with its confidence interval: ``(ppm, low, high)``.

    Args:
        n_outside: Samples outside the band.
        n_samples: Samples drawn (independent).
        confidence: Two-sided level.
        method: ``"clopper-pearson"`` (exact, default) or ``"wilson"``.
    """
    if method not in ("clopper-pearson", "wilson"):
        raise InputError(
            f"ppm_interval: method must be 'clopper-pearson' or 'wilson', got {method!r}"
        )
    low, high = binomial_interval(n_outside, n_samples, confidence=confidence, method=method)
    return 1e6 * n_outside / n_samples, 1e6 * low, 1e6 * high


def ppm_of_sampling(result: SamplingResult) -> tuple[float, float, float]:
    """``(ppm, low, high)`` of a :class:`~reliability.SamplingResult` (its own interval)."""
    return 1e6 * result.pf, 1e6 * result.ci_low, 1e6 * result.ci_high


@dataclass(frozen=True, eq=False)
class CapabilityResult(FrozenResult):
    """Capability of one characteristic against a band (NaN where not defined or not sampled).

    Attributes:
        mean: Mean of the characteristic (sample mean, or the first-order mean).
        std: Standard deviation (sample, ``ddof=1``, or first-order).
        lower: Lower limit (``-inf`` for none).
        upper: Upper limit (``+inf`` for none).
        cp: ``Cp`` (NaN for a one-sided band).
        cpk: ``Cpk`` (``Cpu``/``Cpl`` for a one-sided band).
        ppm_normal: ppm outside the band of a normal with this mean and std.
        ppm: Observed ppm (samples only).
        ppm_low, ppm_high: Clopper-Pearson interval of ``ppm``.
        cp_low, cp_high: Chi-square interval of ``Cp``.
        cpk_low, cpk_high: Bissell interval of ``Cpk``.
        n_samples: Number of samples (0 for moments).
        confidence: Level of the intervals.
    """

    mean: float
    std: float
    lower: float
    upper: float
    cp: float
    cpk: float
    ppm_normal: float
    ppm: float = math.nan
    ppm_low: float = math.nan
    ppm_high: float = math.nan
    cp_low: float = math.nan
    cp_high: float = math.nan
    cpk_low: float = math.nan
    cpk_high: float = math.nan
    n_samples: int = 0
    confidence: float = math.nan


def capability_from_moments(
    mean: float, std: float, lower: float, upper: float
) -> CapabilityResult:
    """Capability from a mean and a standard deviation (e.g. the MVFO first-order moments)."""
    lower, upper = _band(lower, upper)
    two_sided = math.isfinite(lower) and math.isfinite(upper)
    return CapabilityResult(
        mean=float(mean),
        std=float(std),
        lower=lower,
        upper=upper,
        cp=cp(std, lower, upper) if two_sided else math.nan,
        cpk=cpk(mean, std, lower, upper),
        ppm_normal=ppm_normal(mean, std, lower, upper),
    )


def capability_from_samples(
    samples: ArrayLike, lower: float, upper: float, *, confidence: float = 0.95
) -> CapabilityResult:
    """Capability of sampled values of a characteristic, with confidence intervals.

    Args:
        samples: Independent samples of the characteristic, shape ``(n,)``, ``n >= 2``.
        lower: Lower limit (``-inf`` for none).
        upper: Upper limit (``+inf`` for none).
        confidence: Two-sided level of the intervals.
    """
    y = np.asarray(samples, dtype=float).reshape(-1)
    if y.size < 2 or not np.all(np.isfinite(y)):
        raise InputError(f"capability_from_samples: need >= 2 finite samples, got {y.size} values")
    if not 0.0 < confidence < 1.0:
        raise InputError(f"capability_from_samples: confidence must be in (0, 1), got {confidence}")
    base = capability_from_moments(float(y.mean()), float(y.std(ddof=1)), lower, upper)
    n = y.size
    outside = int(np.count_nonzero((y <= base.lower) | (y >= base.upper)))
    p, p_lo, p_hi = ppm_interval(outside, n, confidence=confidence)
    a = 1.0 - confidence
    cp_lo = base.cp * math.sqrt(stats.chi2.ppf(a / 2, n - 1) / (n - 1))
    cp_hi = base.cp * math.sqrt(stats.chi2.ppf(1 - a / 2, n - 1) / (n - 1))
    half = float(ndtri(1 - a / 2)) * math.sqrt(1.0 / (9 * n) + base.cpk**2 / (2.0 * (n - 1)))
    return CapabilityResult(
        **{
            **{f: getattr(base, f) for f in ("mean", "std", "lower", "upper", "cp", "cpk")},
            "ppm_normal": base.ppm_normal,
            "ppm": p,
            "ppm_low": p_lo,
            "ppm_high": p_hi,
            "cp_low": cp_lo,
            "cp_high": cp_hi,
            "cpk_low": base.cpk - half,
            "cpk_high": base.cpk + half,
            "n_samples": n,
            "confidence": float(confidence),
        }
    )
