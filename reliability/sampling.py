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

Every estimator takes an event (:class:`~reliability.IntervalEvent`, or a limit state ``g``
as the event ``g <= 0``) and its options as one :class:`~reliability.SamplingOptions` or as the
same keywords. Randomness comes only from the ``rng`` argument (or ``SamplingOptions.seed``),
consumed batch after batch, so a seed and a ``batch_size`` determine the result.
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

from .designs import replicated_mean
from .events import EventLike, as_event
from .exceptions import InputError
from .form import form
from .limit_state import LimitState
from .random_vector import RandomVector
from .results import SamplingResult
from .sampling_options import CI_METHODS, SamplingOptions
from .variables import RngLike, as_generator

__all__ = [
    "binomial_interval",
    "estimate_probability",
    "importance_sampling",
    "monte_carlo",
    "monte_carlo_system",
]

IndicatorBatchFn = Callable[[int, np.random.Generator], ArrayLike]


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
    raise InputError(f"binomial_interval: unknown method {method!r}, expected one of {CI_METHODS}")


def _run(
    batch_fn: Callable[[int, np.random.Generator], tuple[NDArray[np.float64], int]],
    *,
    weighted: bool,
    opts: SamplingOptions,
    rng: RngLike,
    method: str,
    design_point_u: NDArray[np.float64] | None = None,
) -> SamplingResult:
    """Batch loop shared by all estimators (Chan's update of mean and sum of squares)."""
    if weighted and opts.ci_method not in ("auto", "normal"):
        raise InputError(
            f"{method}: only the normal interval applies, got ci_method={opts.ci_method!r}"
        )
    if opts.design != "mc":
        raise InputError(
            f"{method}: draws its own samples, the design must be 'mc', got {opts.design!r}"
        )
    gen = as_generator(rng)
    max_samples, confidence = opts.max_samples, opts.confidence
    n, n_f, mean, m2 = 0, 0, 0.0, 0.0
    pf, se, cov, converged = 0.0, 0.0, math.inf, False
    with tqdm(total=max_samples, disable=not opts.progress, desc=method, unit="sample") as bar:
        while n < max_samples:
            m = int(min(opts.batch_size, max_samples - n))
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
            if n_f >= opts.min_failures and cov <= opts.target_cov:
                converged = True
                break
    if weighted:
        z = float(ndtri(0.5 + confidence / 2.0))
        ci_low, ci_high, used = max(0.0, pf - z * se), pf + z * se, "normal"
    else:
        used = opts.ci_method
        if used == "auto":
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
        target_cov=opts.target_cov,
        method=method,
        design_point_u=design_point_u,
    )


def estimate_probability(
    indicator_batch_fn: IndicatorBatchFn,
    *,
    rng: RngLike | None = None,
    options: SamplingOptions | None = None,
    target_cov: float | None = None,
    max_samples: int | None = None,
    batch_size: int | None = None,
    confidence: float | None = None,
    min_failures: int | None = None,
    ci_method: str | None = None,
    progress: bool | None = None,
    method: str = "monte carlo",
) -> SamplingResult:
    """Crude Monte Carlo estimate of ``P(failure)`` from a user batch sampler.

    This is the hook for callers with their own vectorized model: ``indicator_batch_fn(n, rng)``
    draws ``n`` samples with ``rng``, evaluates them (e.g. a batch solve with several
    responses) and returns a boolean array of shape ``(n,)``, True where the sample fails.

    Args:
        indicator_batch_fn: ``(n, rng) -> bool array (n,)``.
        rng: Generator or seed (see :func:`~reliability.as_generator`); or give
            ``options.seed``.
        options: The sampling options (:class:`~reliability.SamplingOptions`; its design must
            be ``"mc"``: the sampler is the caller's). Or give them as the keywords below
            (defaults: those of :class:`~reliability.SamplingOptions`), not both.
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
    opts = SamplingOptions.merged(
        options,
        "estimate_probability",
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method=ci_method,
        progress=progress,
    )
    return _estimate_crude(indicator_batch_fn, opts, opts.random_source(rng), method)


def _estimate_crude(
    indicator_batch_fn: IndicatorBatchFn, opts: SamplingOptions, rng: RngLike, method: str
) -> SamplingResult:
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

    return _run(batch, weighted=False, opts=opts, rng=rng, method=method)


def monte_carlo(
    event: EventLike,
    variables: RandomVector,
    *,
    rng: RngLike | None = None,
    options: SamplingOptions | None = None,
    target_cov: float | None = None,
    max_samples: int | None = None,
    batch_size: int | None = None,
    confidence: float | None = None,
    min_failures: int | None = None,
    ci_method: str | None = None,
    progress: bool | None = None,
    design: str | None = None,
    replicates: int | None = None,
) -> SamplingResult:
    """Monte Carlo estimate of the probability of an event, vectorized through ``g_batch``.

    A two-sided :class:`~reliability.IntervalEvent` is counted exactly on the same samples,
    ``Y <= lower or Y >= upper``.

    Args:
        event: An :class:`~reliability.IntervalEvent`, or a limit state ``g`` (failure
            ``g <= 0``; give it a ``g_batch`` for speed).
        variables: The random variables (independent, or with a copula / random blocks).
        rng: Generator or seed; or give ``options.seed``.
        options: The sampling options (:class:`~reliability.SamplingOptions`), or the same as
            keywords (not both).
        target_cov, max_samples, batch_size, confidence, min_failures, ci_method, progress:
            As in :func:`estimate_probability`.
        design: ``"mc"`` (crude, sequential with the ``target_cov`` stop), or ``"lhs"`` /
            ``"sobol"`` (Latin hypercube / scrambled Sobol', see :mod:`~reliability.designs`):
            ``replicates`` independent randomizations of ``max_samples // replicates`` points
            each (rounded down to a power of 2 for Sobol') and a Student interval over them.
        replicates: Number of randomizations of an ``"lhs"``/``"sobol"`` design.
    """
    ev = as_event(event)
    opts = SamplingOptions.merged(
        options,
        "monte_carlo",
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method=ci_method,
        progress=progress,
        design=design,
        replicates=replicates,
    )
    label = "monte carlo (two-sided)" if ev.is_two_sided else "monte carlo"
    return _estimate(ev.failure_batch, variables, opts, opts.random_source(rng), label)


def monte_carlo_system(
    events: Sequence[EventLike],
    variables: RandomVector,
    *,
    rng: RngLike | None = None,
    kind: str = "series",
    options: SamplingOptions | None = None,
    target_cov: float | None = None,
    max_samples: int | None = None,
    batch_size: int | None = None,
    confidence: float | None = None,
    min_failures: int | None = None,
    ci_method: str | None = None,
    progress: bool | None = None,
    design: str | None = None,
    replicates: int | None = None,
) -> SamplingResult:
    """Monte Carlo for a system of events evaluated on the same samples.

    Args:
        events: The components: limit states ``g_k`` (failure ``g_k <= 0``) or
            :class:`~reliability.IntervalEvent` s.
        variables: The random variables (independent, or with a copula / random blocks).
        rng: Generator or seed; or give ``options.seed``.
        kind: ``"series"`` (failure if any component fails) or ``"parallel"`` (if all do).
        options: The sampling options, or the same as keywords (not both).
        target_cov, max_samples, batch_size, confidence, min_failures, ci_method, progress:
            As in :func:`estimate_probability`.
        design, replicates: As in :func:`monte_carlo`.
    """
    if kind not in ("series", "parallel"):
        raise InputError(f"monte_carlo_system: kind must be 'series' or 'parallel', got {kind!r}")
    if len(events) == 0:
        raise InputError("monte_carlo_system: needs at least one limit state or event, got none")
    comps = [as_event(e, name=f"g{k + 1}") for k, e in enumerate(events)]
    reduce = np.any if kind == "series" else np.all
    opts = SamplingOptions.merged(
        options,
        "monte_carlo_system",
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        ci_method=ci_method,
        progress=progress,
        design=design,
        replicates=replicates,
    )

    def indicator(X: NDArray[np.float64]) -> NDArray[np.bool_]:
        return reduce(np.stack([c.failure_batch(X) for c in comps]), axis=0)

    rng = opts.random_source(rng)
    return _estimate(indicator, variables, opts, rng, f"monte carlo ({kind} system)")


def _estimate(
    indicator_x: Callable[[NDArray[np.float64]], ArrayLike],
    variables: RandomVector,
    opts: SamplingOptions,
    rng: RngLike,
    method: str,
) -> SamplingResult:
    """Failure probability of ``indicator_x(X)`` by crude MC or a replicated design."""
    if opts.design == "mc":
        return _estimate_crude(
            lambda n, gen: indicator_x(variables.sample(n, gen)), opts, rng, method
        )
    design, replicates, max_samples = opts.design, opts.replicates, opts.max_samples
    confidence, min_failures = opts.confidence, opts.min_failures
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
        batch_size=opts.batch_size,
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
        converged=bool(n_f >= min_failures and cov <= opts.target_cov),
        target_cov=opts.target_cov,
        method=f"{method} ({design}, {replicates} replicates of {n})",
    )


def importance_sampling(
    event: EventLike,
    variables: RandomVector,
    *,
    rng: RngLike | None = None,
    design_point_u: ArrayLike | None = None,
    form_options: Mapping[str, Any] | None = None,
    options: SamplingOptions | None = None,
    target_cov: float | None = None,
    max_samples: int | None = None,
    batch_size: int | None = None,
    confidence: float | None = None,
    min_failures: int | None = None,
    progress: bool | None = None,
) -> SamplingResult:
    """Importance sampling with the density ``N(u*, I)`` centred at the design point.

    A two-sided :class:`~reliability.IntervalEvent` is sampled tail by tail, each tail around
    its own design point with the full options (budget ``max_samples`` and ``target_cov`` per
    tail), one after the other from the same generator; the tails are disjoint, so the
    estimate is ``pf_lower + pf_upper`` with the variance ``se_lower^2 + se_upper^2`` of
    independent runs and a normal interval (``design_point_u`` of the result: the more
    probable tail's centre).

    Args:
        event: An :class:`~reliability.IntervalEvent`, or a limit state ``g`` (failure
            ``g <= 0``) as a :class:`~reliability.LimitState` or callable.
        variables: The random variables (independent, or with a copula / random blocks).
        rng: Generator or seed; or give ``options.seed``.
        design_point_u: Centre ``u*`` in standard space, shape ``(d,)``; for a two-sided event
            shape ``(2, d)``, the lower tail's first. If None, :func:`~reliability.form` is run
            (with ``form_options``). The estimate is unbiased for any centre; a good one only
            lowers the variance.
        form_options: Options for :func:`~reliability.form` when it is run.
        options: The sampling options (:class:`~reliability.SamplingOptions`; design ``"mc"``
            and the normal interval), or the same as keywords (not both).
        target_cov: Stop when the estimator's coefficient of variation is at most this.
        max_samples: Sample budget (per tail).
        batch_size: Samples per batch.
        confidence: Level of the (normal) confidence interval.
        min_failures: Failures (hits) required before stopping on ``target_cov``.
        progress: Show a tqdm progress bar.

    Returns:
        :class:`~reliability.SamplingResult` with ``method="importance sampling"`` (``"...
        (two-sided)"`` for two tails).
    """
    ev = as_event(event)
    opts = SamplingOptions.merged(
        options,
        "importance_sampling",
        target_cov=target_cov,
        max_samples=max_samples,
        batch_size=batch_size,
        confidence=confidence,
        min_failures=min_failures,
        progress=progress,
    )
    rng = opts.random_source(rng)
    d, k = variables.dim, len(ev.sides)
    if design_point_u is None:
        fr = form(ev, variables, **(form_options or {}))
        centres = np.array([np.array(fr.tail(side).u_star) for side in ev.sides])  # type: ignore[union-attr]
    else:
        centres = np.array(design_point_u, dtype=float)
        if k == 1 and centres.shape == (d,):
            centres = centres[None, :]
    if centres.shape != (k, d) or not np.all(np.isfinite(centres)):
        expected = f"({d},)" if k == 1 else f"({k}, {d})"
        raise InputError(
            f"importance_sampling: design_point_u must be finite of shape {expected}, "
            f"got {design_point_u!r}"
        )
    gen = as_generator(rng)
    tails = [
        _importance_tail(ls, variables, c, opts, gen)
        for ls, c in zip(ev.limit_states(), centres, strict=True)
    ]
    return tails[0] if k == 1 else _sum_tails(tails, opts)


def _importance_tail(
    ls: LimitState,
    variables: RandomVector,
    centre: NDArray[np.float64],
    opts: SamplingOptions,
    gen: np.random.Generator,
) -> SamplingResult:
    d = variables.dim
    half_sq = 0.5 * float(centre @ centre)

    def batch(m: int, g: np.random.Generator) -> tuple[NDArray[np.float64], int]:
        U = centre + g.standard_normal((m, d))
        fail = ls.batch(variables.to_x(U)) <= 0.0
        weights = np.exp(half_sq - U @ centre)
        return np.where(fail, weights, 0.0), int(fail.sum())

    return _run(
        batch,
        weighted=True,
        opts=opts,
        rng=gen,
        method="importance sampling",
        design_point_u=centre,
    )


def _sum_tails(tails: Sequence[SamplingResult], opts: SamplingOptions) -> SamplingResult:
    """Estimate of a union of disjoint events from independent estimates of each."""
    pf = sum(t.pf for t in tails)
    se = math.sqrt(sum(t.std_error**2 for t in tails))
    z = float(ndtri(0.5 + opts.confidence / 2.0))
    dom = max(tails, key=lambda t: t.pf)
    return SamplingResult(
        pf=pf,
        cov=se / pf if pf > 0 else math.inf,
        std_error=se,
        ci_low=max(0.0, pf - z * se),
        ci_high=pf + z * se,
        confidence=opts.confidence,
        ci_method="normal",
        n_samples=sum(t.n_samples for t in tails),
        n_failures=sum(t.n_failures for t in tails),
        converged=all(t.converged for t in tails),
        target_cov=opts.target_cov,
        method=f"{dom.method} (two-sided)",
        design_point_u=dom.design_point_u,
    )
