"""Sampling estimators of failure probabilities: Monte Carlo (crude, LHS, QMC), importance sampling.

All estimators share one engine, :func:`estimate_probability`, that draws batches until the
coefficient of variation of the estimator reaches ``target_cov`` (with at least
``min_failures`` failures) or ``max_samples`` is spent.

* Crude Monte Carlo: ``pf = n_f / n``, ``cov = sqrt((1 - pf) / (n pf))``. The confidence interval
  is the normal approximation ``pf +- z sqrt(pf (1 - pf) / n)``, Wilson's score interval, or the
  exact Clopper-Pearson interval ``[B(a/2; n_f, n - n_f + 1), B(1 - a/2; n_f + 1, n - n_f)]``
  (beta quantiles); ``"auto"`` uses Clopper-Pearson when fewer than 50 failures or successes.
* Importance sampling in standard space with the density ``h = N(u*, I)`` centred at the design
  point: ``pf = mean(1[G(U) <= 0] w(U))`` with ``w = phi(U) / h(U) = exp(-U.u* + |u*|^2 / 2)``;
  the variance is the sample variance of the weighted indicators over ``n`` (normal CI).

* Latin hypercube and scrambled Sobol' designs (``design="lhs"``/``"sobol"`` of the Monte Carlo
  functions): replicated randomizations with a Student interval over the replicates
  (:mod:`~reliability.designs`), widened to the Clopper-Pearson interval of the pooled counts
  when there are fewer than ``min_failures`` failures.

Randomness comes only from the ``rng`` argument, consumed batch after batch, so a seed and a
``batch_size`` determine the result.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats
from scipy.special import ndtri
from tqdm.auto import tqdm

from .designs import check_design, replicated_mean
from .exceptions import InputError
from .form import form
from .limit_state import LimitStateLike, as_limit_state
from .random_vector import RandomVector
from .results import SamplingResult
from .variables import RngLike, as_generator

__all__ = [
    "binomial_interval",
    "estimate_probability",
    "importance_sampling",
    "monte_carlo",
    "monte_carlo_system",
    "monte_carlo_two_sided",
]

IndicatorBatchFn = Callable[[int, np.random.Generator], ArrayLike]
_CI_METHODS = ("auto", "normal", "wilson", "clopper-pearson")


def binomial_interval(
    n_failures: int, n_samples: int, *, confidence: float = 0.95, method: str = "clopper-pearson"
) -> tuple[float, float]:
    """Confidence interval of a binomial proportion ``n_failures / n_samples``.

    Args:
        n_failures: Number of failures ``k``.
        n_samples: Number of trials ``n`` (> 0).
        confidence: Two-sided confidence level in (0, 1).
        method: ``"normal"``, ``"wilson"`` or ``"clopper-pearson"`` (exact, conservative).
    """
    k, n = int(n_failures), int(n_samples)
    if n <= 0 or not 0 <= k <= n:
        raise InputError(f"binomial_interval: need 0 <= n_failures <= n_samples, got {k}/{n}")
    a = 1.0 - confidence
    z = float(ndtri(1.0 - a / 2.0))
    p = k / n
    if method == "normal":
        half = z * math.sqrt(p * (1.0 - p) / n)
        return max(0.0, p - half), min(1.0, p + half)
    if method == "wilson":
        denom = 1.0 + z * z / n
        centre = (p + z * z / (2 * n)) / denom
        half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
        return max(0.0, centre - half), min(1.0, centre + half)
    if method == "clopper-pearson":
        low = 0.0 if k == 0 else float(stats.beta.ppf(a / 2.0, k, n - k + 1))
        high = 1.0 if k == n else float(stats.beta.ppf(1.0 - a / 2.0, k + 1, n - k))
        return low, high
    raise InputError(f"binomial_interval: unknown method {method!r}, expected one of {_CI_METHODS}")


def _check_options(
    target_cov: float,
    max_samples: int,
    batch_size: int,
    confidence: float,
    min_failures: int,
    ci_method: str,
) -> None:
    if not (isinstance(target_cov, (int, float)) and target_cov > 0 and math.isfinite(target_cov)):
        raise InputError(f"target_cov must be > 0, got target_cov={target_cov!r}")
    for key, value in (("max_samples", max_samples), ("batch_size", batch_size)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise InputError(f"{key} must be an integer >= 1, got {key}={value!r}")
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise InputError(f"confidence must be in (0, 1), got confidence={confidence!r}")
    if isinstance(min_failures, bool) or not isinstance(min_failures, (int, np.integer)):
        raise InputError(f"min_failures must be an integer >= 0, got {min_failures!r}")
    if min_failures < 0:
        raise InputError(f"min_failures must be an integer >= 0, got {min_failures!r}")
    if ci_method not in _CI_METHODS:
        raise InputError(f"ci_method must be one of {_CI_METHODS}, got ci_method={ci_method!r}")


def _run(
    batch_fn: Callable[[int, np.random.Generator], tuple[NDArray[np.float64], int]],
    *,
    weighted: bool,
    rng: RngLike,
    target_cov: float,
    max_samples: int,
    batch_size: int,
    confidence: float,
    min_failures: int,
    ci_method: str,
    progress: bool,
    method: str,
    design_point_u: NDArray[np.float64] | None = None,
) -> SamplingResult:
    """Batch loop shared by all estimators (Chan's update of mean and sum of squares)."""
    _check_options(target_cov, max_samples, batch_size, confidence, min_failures, ci_method)
    if weighted and ci_method not in ("auto", "normal"):
        raise InputError(f"{method}: only the normal interval applies, got ci_method={ci_method!r}")
    gen = as_generator(rng)
    n, n_f, mean, m2 = 0, 0, 0.0, 0.0
    pf, se, cov, converged = 0.0, 0.0, math.inf, False
    with tqdm(total=max_samples, disable=not progress, desc=method, unit="sample") as bar:
        while n < max_samples:
            m = int(min(batch_size, max_samples - n))
            values, failures = batch_fn(m, gen)
            b_mean = float(values.mean())
            b_m2 = float(((values - b_mean) ** 2).sum())
            delta = b_mean - mean
            total = n + m
            mean += delta * m / total
            m2 += b_m2 + delta * delta * n * m / total
            n, n_f = total, n_f + failures
            pf = mean
            if weighted:
                se = math.sqrt(m2 / (n - 1) / n) if n > 1 else math.inf
            else:
                se = math.sqrt(pf * (1.0 - pf) / n)
            cov = se / pf if pf > 0 else math.inf
            bar.update(m)
            bar.set_postfix(pf=f"{pf:.4g}", cov=f"{cov:.3g}", refresh=False)
            if n_f >= min_failures and cov <= target_cov:
                converged = True
                break
    if weighted:
        z = float(ndtri(0.5 + confidence / 2.0))
        ci_low, ci_high, used = max(0.0, pf - z * se), pf + z * se, "normal"
    else:
        used = ci_method
        if ci_method == "auto":
            used = "normal" if min(n_f, n - n_f) >= 50 else "clopper-pearson"
        ci_low, ci_high = binomial_interval(n_f, n, confidence=confidence, method=used)
    return SamplingResult(
        pf=pf,
        cov=cov,
        std_error=se,
        ci_low=ci_low,
        ci_high=ci_high,
        confidence=confidence,
        ci_method=used,
        n_samples=n,
        n_failures=n_f,
        converged=converged,
        target_cov=target_cov,
        method=method,
        design_point_u=design_point_u,
    )


def estimate_probability(
    indicator_batch_fn: IndicatorBatchFn,
    *,
    rng: RngLike,
    target_cov: float = 0.05,
    max_samples: int = 10**6,
    batch_size: int = 10**4,
    confidence: float = 0.95,
    min_failures: int = 10,
    ci_method: str = "auto",
    progress: bool = False,
    method: str = "monte carlo",
) -> SamplingResult:
    """Crude Monte Carlo estimate of ``P(failure)`` from a user batch sampler.

    This is the hook for callers with their own vectorized model: ``indicator_batch_fn(n, rng)``
    draws ``n`` samples with ``rng``, evaluates them (e.g. a batch solve with several
    responses) and returns a boolean array of shape ``(n,)``, True where the sample fails.

    Args:
        indicator_batch_fn: ``(n, rng) -> bool array (n,)``.
        rng: Generator or seed (see :func:`~reliability.as_generator`).
        target_cov: Stop when the estimator's coefficient of variation is at most this.
        max_samples: Sample budget; stop when reached (``converged=False`` then).
        batch_size: Samples per call of ``indicator_batch_fn`` (the last batch may be smaller).
        confidence: Level of the confidence interval.
        min_failures: Failures required before the ``target_cov`` criterion may stop the run.
        ci_method: ``"auto"``, ``"normal"``, ``"wilson"`` or ``"clopper-pearson"``.
        progress: Show a tqdm progress bar.
        method: Label stored in the result.

    Returns:
        :class:`~reliability.SamplingResult`.

    Raises:
        InputError: On invalid options or if ``indicator_batch_fn`` returns a wrong array.
    """

    def batch(m: int, gen: np.random.Generator) -> tuple[NDArray[np.float64], int]:
        out = np.asarray(indicator_batch_fn(m, gen))
        if out.shape != (m,):
            raise InputError(
                f"indicator_batch_fn({m}, rng) must return shape ({m},), got shape {out.shape}"
            )
        if out.dtype != bool:
            if not (np.issubdtype(out.dtype, np.number) and np.all((out == 0) | (out == 1))):
                raise InputError(
                    f"indicator_batch_fn must return booleans (True = failure), got dtype "
                    f"{out.dtype}"
                )
            out = out.astype(bool)
        return out.astype(float), int(out.sum())

    return _run(
        batch,
        weighted=False,
        rng=rng,
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method=ci_method,
        progress=progress,
        method=method,
    )


def monte_carlo(
    limit_state: LimitStateLike,
    variables: RandomVector,
    *,
    rng: RngLike,
    target_cov: float = 0.05,
    max_samples: int = 10**6,
    batch_size: int = 10**4,
    confidence: float = 0.95,
    min_failures: int = 10,
    ci_method: str = "auto",
    progress: bool = False,
    design: str = "mc",
    replicates: int = 16,
) -> SamplingResult:
    """Monte Carlo estimate of ``P(g(X) <= 0)``, vectorized through ``g_batch``.

    Args:
        limit_state: ``g(x)`` as a :class:`~reliability.LimitState` (give ``g_batch`` for speed).
        variables: The random variables (independent, or with a copula / random blocks).
        rng: Generator or seed.
        target_cov, max_samples, batch_size, confidence, min_failures, ci_method, progress:
            As in :func:`estimate_probability`.
        design: ``"mc"`` (crude, sequential with the ``target_cov`` stop), or ``"lhs"`` /
            ``"sobol"`` (Latin hypercube / scrambled Sobol', see :mod:`~reliability.designs`):
            ``replicates`` independent randomizations of ``max_samples // replicates`` points
            each (rounded down to a power of 2 for Sobol') and a Student interval over them.
        replicates: Number of randomizations of an ``"lhs"``/``"sobol"`` design.
    """
    ls = as_limit_state(limit_state)
    return _estimate(
        lambda X: ls.batch(X) <= 0.0,
        variables,
        design=design,
        replicates=replicates,
        method="monte carlo",
        rng=rng,
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method=ci_method,
        progress=progress,
    )


def monte_carlo_system(
    limit_states: Sequence[LimitStateLike],
    variables: RandomVector,
    *,
    rng: RngLike,
    kind: str = "series",
    target_cov: float = 0.05,
    max_samples: int = 10**6,
    batch_size: int = 10**4,
    confidence: float = 0.95,
    min_failures: int = 10,
    ci_method: str = "auto",
    progress: bool = False,
    design: str = "mc",
    replicates: int = 16,
) -> SamplingResult:
    """Monte Carlo for a system of limit states evaluated on the same samples.

    Args:
        limit_states: The component limit states ``g_k``.
        variables: The random variables (independent, or with a copula / random blocks).
        rng: Generator or seed.
        kind: ``"series"`` (failure if any ``g_k <= 0``) or ``"parallel"`` (if all).
        target_cov, max_samples, batch_size, confidence, min_failures, ci_method, progress:
            As in :func:`estimate_probability`.
        design, replicates: As in :func:`monte_carlo`.
    """
    if kind not in ("series", "parallel"):
        raise InputError(f"monte_carlo_system: kind must be 'series' or 'parallel', got {kind!r}")
    if len(limit_states) == 0:
        raise InputError("monte_carlo_system: needs at least one limit state, got none")
    comps = [as_limit_state(g, name=f"g{k + 1}") for k, g in enumerate(limit_states)]
    reduce = np.any if kind == "series" else np.all

    def indicator(X: NDArray[np.float64]) -> NDArray[np.bool_]:
        return reduce(np.stack([c.batch(X) <= 0.0 for c in comps]), axis=0)

    return _estimate(
        indicator,
        variables,
        design=design,
        replicates=replicates,
        rng=rng,
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method=ci_method,
        progress=progress,
        method=f"monte carlo ({kind} system)",
    )


def monte_carlo_two_sided(
    response: LimitStateLike,
    variables: RandomVector,
    *,
    lower: float,
    upper: float,
    rng: RngLike,
    target_cov: float = 0.05,
    max_samples: int = 10**6,
    batch_size: int = 10**4,
    confidence: float = 0.95,
    min_failures: int = 10,
    ci_method: str = "auto",
    progress: bool = False,
    design: str = "mc",
    replicates: int = 16,
) -> SamplingResult:
    """Monte Carlo of ``P(Y <= lower or Y >= upper)`` (exact counting of both tails).

    Args:
        response: ``Y(x)`` as a :class:`~reliability.LimitState` or callable.
        variables: The random variables (independent, or with a copula / random blocks).
        lower: Lower bound (``-inf`` for none).
        upper: Upper bound (``+inf`` for none).
        rng: Generator or seed.
        target_cov, max_samples, batch_size, confidence, min_failures, ci_method, progress:
            As in :func:`estimate_probability`.
        design, replicates: As in :func:`monte_carlo`.
    """
    lower, upper = float(lower), float(upper)
    if math.isnan(lower) or math.isnan(upper) or lower >= upper:
        raise InputError(f"monte_carlo_two_sided: need lower < upper, got {lower}, {upper}")
    ls = as_limit_state(response, name="Y")

    def indicator(X: NDArray[np.float64]) -> NDArray[np.bool_]:
        y = ls.batch(X)
        return (y <= lower) | (y >= upper)

    return _estimate(
        indicator,
        variables,
        design=design,
        replicates=replicates,
        rng=rng,
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method=ci_method,
        progress=progress,
        method="monte carlo (two-sided)",
    )


def _estimate(
    indicator_x: Callable[[NDArray[np.float64]], ArrayLike],
    variables: RandomVector,
    *,
    design: str,
    replicates: int,
    method: str,
    rng: RngLike,
    target_cov: float,
    max_samples: int,
    batch_size: int,
    confidence: float,
    min_failures: int,
    ci_method: str,
    progress: bool,
) -> SamplingResult:
    """Failure probability of ``indicator_x(X)`` by crude MC or a replicated design."""
    check_design(design)
    if design == "mc":
        return estimate_probability(
            lambda n, gen: indicator_x(variables.sample(n, gen)),
            rng=rng,
            target_cov=target_cov,
            max_samples=max_samples,
            batch_size=batch_size,
            confidence=confidence,
            min_failures=min_failures,
            ci_method=ci_method,
            progress=progress,
            method=method,
        )
    _check_options(target_cov, max_samples, batch_size, confidence, min_failures, ci_method)
    if isinstance(replicates, bool) or not isinstance(replicates, (int, np.integer)):
        raise InputError(f"replicates must be an integer >= 2, got replicates={replicates!r}")
    n = int(max_samples) // max(int(replicates), 1)
    if design == "sobol" and n >= 1:
        n = 1 << (n.bit_length() - 1)
    if n < 1:
        raise InputError(
            f"{method}: max_samples={max_samples} gives no point to each of the "
            f"replicates={replicates} replicates"
        )

    def h(X: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(indicator_x(X), dtype=bool).astype(float)

    est = replicated_mean(
        h,
        variables,
        n=n,
        replicates=replicates,
        design=design,
        rng=rng,
        confidence=confidence,
        batch_size=batch_size,
    )
    n_total = est.n_samples
    n_f = int(round(float(est.replicates.sum()) * n))
    pf = est.mean
    low, high = max(0.0, est.ci_low), min(1.0, est.ci_high)
    used = "student-t over replicates"
    if n_f < min_failures:
        # too few failures for the spread of the replicates to mean anything: widen to the
        # exact binomial interval of the pooled counts
        cp_low, cp_high = binomial_interval(n_f, n_total, confidence=confidence)
        low, high = min(low, cp_low), max(high, cp_high)
        used += " widened to clopper-pearson (few failures)"
    cov = est.std_error / pf if pf > 0 else math.inf
    return SamplingResult(
        pf=pf,
        cov=cov,
        std_error=est.std_error,
        ci_low=low,
        ci_high=high,
        confidence=confidence,
        ci_method=used,
        n_samples=n_total,
        n_failures=n_f,
        converged=bool(n_f >= min_failures and cov <= target_cov),
        target_cov=target_cov,
        method=f"{method} ({design}, {replicates} replicates of {n})",
    )


def importance_sampling(
    limit_state: LimitStateLike,
    variables: RandomVector,
    *,
    rng: RngLike,
    design_point_u: ArrayLike | None = None,
    form_options: Mapping[str, Any] | None = None,
    target_cov: float = 0.05,
    max_samples: int = 10**6,
    batch_size: int = 10**4,
    confidence: float = 0.95,
    min_failures: int = 10,
    progress: bool = False,
) -> SamplingResult:
    """Importance sampling with the density ``N(u*, I)`` centred at the design point.

    Args:
        limit_state: ``g(x)`` as a :class:`~reliability.LimitState` or callable.
        variables: The random variables (independent, or with a copula / random blocks).
        rng: Generator or seed.
        design_point_u: Centre ``u*`` in standard space; if None, :func:`~reliability.form` is
            run (with ``form_options``). The estimate is unbiased for any centre; a good one
            only lowers the variance.
        form_options: Options for :func:`~reliability.form` when it is run.
        target_cov: Stop when the estimator's coefficient of variation is at most this.
        max_samples: Sample budget.
        batch_size: Samples per batch.
        confidence: Level of the (normal) confidence interval.
        min_failures: Failures (hits) required before stopping on ``target_cov``.
        progress: Show a tqdm progress bar.

    Returns:
        :class:`~reliability.SamplingResult` with ``method="importance sampling"``.
    """
    ls = as_limit_state(limit_state)
    d = variables.dim
    if design_point_u is None:
        centre = np.array(form(ls, variables, **(form_options or {})).u_star)
    else:
        centre = np.array(design_point_u, dtype=float)
    if centre.shape != (d,) or not np.all(np.isfinite(centre)):
        raise InputError(
            f"importance_sampling: design_point_u must be finite of shape ({d},), "
            f"got {design_point_u!r}"
        )
    half_sq = 0.5 * float(centre @ centre)

    def batch(m: int, gen: np.random.Generator) -> tuple[NDArray[np.float64], int]:
        U = centre + gen.standard_normal((m, d))
        fail = ls.batch(variables.to_x(U)) <= 0.0
        weights = np.exp(half_sq - U @ centre)
        return np.where(fail, weights, 0.0), int(fail.sum())

    return _run(
        batch,
        weighted=True,
        rng=rng,
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method="normal",
        progress=progress,
        method="importance sampling",
        design_point_u=centre,
    )
