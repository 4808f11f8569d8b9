"""Monte Carlo, importance sampling, the generic estimator and confidence intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from reliability import (
    InputError,
    IntervalEvent,
    LimitState,
    Normal,
    RandomVector,
    binomial_interval,
    estimate_probability,
    importance_sampling,
    monte_carlo,
    monte_carlo_system,
)
from reliability import usecases as uc

SEED = 20240611


@pytest.fixture(scope="session")
def four_branch_mc():
    ls, rv, ref = uc.four_branch()
    return monte_carlo(ls, rv, rng=SEED), ref


def _within(res, reference: float, n_cov: float = 3.0) -> None:
    assert res.converged
    assert abs(res.pf - reference) <= n_cov * res.cov * reference, (res.pf, res.cov, reference)


def test_four_branch_monte_carlo(four_branch_mc) -> None:
    res, ref = four_branch_mc
    assert ref["pf"] == 2.2228e-3
    assert res.ci_low <= 2.2228e-3 <= res.ci_high
    _within(res, 2.2228e-3)
    assert res.cov <= 0.05 and res.n_failures >= 10
    assert res.ci_method == "normal"
    assert res.n_samples % 10**4 == 0  # stopped at the end of a batch, before the budget


def test_system_monte_carlo_equals_min_limit_state(four_branch_mc) -> None:
    branches, rv, _ = uc.four_branch_system()
    res = monte_carlo_system(branches, rv, rng=SEED)
    assert res.pf == four_branch_mc[0].pf  # same samples, same failures
    assert res.n_samples == four_branch_mc[0].n_samples
    assert res.method == "monte carlo (series system)"


def test_parallel_system() -> None:
    rv = RandomVector((Normal(0, 1), Normal(0, 1)))
    comps = [
        LimitState(None, g_batch=lambda X: 1.0 - X[:, 0]),
        LimitState(None, g_batch=lambda X: 1.0 - X[:, 1]),
    ]
    res = monte_carlo_system(comps, rv, rng=3, kind="parallel", target_cov=0.02)
    _within(res, stats.norm.sf(1.0) ** 2)


@pytest.mark.parametrize(
    ("case", "key", "options"),
    [
        (uc.r_minus_s, "pf", {"max_samples": 4 * 10**6, "batch_size": 10**5}),
        (uc.rp22, "pf", {}),
        (uc.cubic, "pf_quadrature", {}),
    ],
)
def test_monte_carlo_references(case, key: str, options) -> None:
    ls, rv, ref = case()
    res = monte_carlo(ls, rv, rng=SEED, **options)
    _within(res, ref[key])
    assert res.ci_low <= ref[key] <= res.ci_high


@pytest.mark.parametrize(
    ("case", "key"), [(uc.r_minus_s, "pf"), (uc.rp22, "pf"), (uc.cubic, "pf_quadrature")]
)
def test_importance_sampling_references(case, key: str) -> None:
    ls, rv, ref = case()
    res = importance_sampling(ls, rv, rng=SEED, target_cov=0.02)
    _within(res, ref[key])
    assert res.method == "importance sampling"
    assert res.n_samples <= 10**5  # far cheaper than crude MC
    assert res.design_point_u is not None


def test_importance_sampling_with_given_centre() -> None:
    ls, rv, ref = uc.rp22()
    res = importance_sampling(ls, rv, rng=1, design_point_u=[1.5, 1.5], target_cov=0.03)
    _within(res, ref["pf"])
    np.testing.assert_array_equal(res.design_point_u, [1.5, 1.5])


def test_reproducibility_and_seed_dependence() -> None:
    ls, rv, _ = uc.rp22()
    a = monte_carlo(ls, rv, rng=7, max_samples=50_000)
    b = monte_carlo(ls, rv, rng=np.random.default_rng(7), max_samples=50_000)
    c = monte_carlo(ls, rv, rng=8, max_samples=50_000)
    assert (a.pf, a.n_failures, a.ci_low, a.ci_high) == (b.pf, b.n_failures, b.ci_low, b.ci_high)
    assert a.pf != c.pf
    i1 = importance_sampling(ls, rv, rng=7, max_samples=5_000)
    i2 = importance_sampling(ls, rv, rng=7, max_samples=5_000)
    i3 = importance_sampling(ls, rv, rng=9, max_samples=5_000)
    assert i1.pf == i2.pf and i1.pf != i3.pf


def test_budget_exhaustion_is_not_converged() -> None:
    ls, rv, _ = uc.r_minus_s()
    res = monte_carlo(ls, rv, rng=1, max_samples=25_000, batch_size=10_000)
    assert not res.converged
    assert res.n_samples == 25_000
    assert res.ci_method == "clopper-pearson"  # few failures
    lo, hi = binomial_interval(res.n_failures, res.n_samples, method="clopper-pearson")
    assert (res.ci_low, res.ci_high) == (lo, hi)


def test_zero_failures() -> None:
    res = estimate_probability(lambda n, rng: np.zeros(n, dtype=bool), rng=0, max_samples=1000)
    assert res.pf == 0.0 and res.n_failures == 0 and math.isinf(res.cov) and not res.converged
    assert res.ci_low == 0.0
    assert res.ci_high == pytest.approx(1.0 - 0.025 ** (1 / 1000), rel=1e-10)


def test_estimate_probability_with_user_sampler() -> None:
    p = 0.01

    def indicator(n: int, rng: np.random.Generator) -> np.ndarray:
        return (rng.random(n) < p).astype(int)  # 0/1 integers are accepted

    res = estimate_probability(indicator, rng=11, target_cov=0.03, batch_size=5000)
    _within(res, p)
    assert res.cov == pytest.approx(math.sqrt((1 - res.pf) / (res.n_samples * res.pf)))


def test_confidence_interval_coverage() -> None:
    p, n = 0.02, 2000
    gen = np.random.default_rng(123)
    covered = {"normal": 0, "wilson": 0, "clopper-pearson": 0}
    runs = 300
    for _ in range(runs):
        k = int(gen.binomial(n, p))
        for method in covered:
            lo, hi = binomial_interval(k, n, method=method)
            covered[method] += lo <= p <= hi
    assert covered["clopper-pearson"] / runs >= 0.95  # exact interval is conservative
    assert covered["wilson"] / runs >= 0.92
    assert covered["normal"] / runs >= 0.90


@pytest.mark.parametrize(("k", "n"), [(0, 50), (3, 1000), (40, 1000), (999, 1000)])
def test_binomial_intervals_match_scipy(k: int, n: int) -> None:
    bt = stats.binomtest(k, n)
    exact = bt.proportion_ci(confidence_level=0.95, method="exact")
    wilson = bt.proportion_ci(confidence_level=0.95, method="wilson")
    np.testing.assert_allclose(
        binomial_interval(k, n), (exact.low, exact.high), rtol=1e-8, atol=1e-14
    )
    np.testing.assert_allclose(
        binomial_interval(k, n, method="wilson"), (wilson.low, wilson.high), rtol=1e-10, atol=1e-14
    )
    p = k / n
    half = 1.959963984540054 * math.sqrt(p * (1 - p) / n)
    np.testing.assert_allclose(
        binomial_interval(k, n, method="normal"), (max(0, p - half), min(1, p + half)), rtol=1e-12
    )


def test_two_sided_monte_carlo_exact_counting() -> None:
    ls, rv, _ = uc.r_minus_s()
    y = stats.norm(5.0, math.sqrt(2.0))
    res = monte_carlo(IntervalEvent(ls, lower=3.0, upper=8.0), rv, rng=5, target_cov=0.02)
    _within(res, y.cdf(3.0) + y.sf(8.0))
    assert res.method == "monte carlo (two-sided)"


@pytest.mark.parametrize("design", ["mc", "lhs", "sobol"])
def test_interval_counts_are_the_sums_of_the_tails(design: str) -> None:
    # the same samples (same seed, the whole budget spent): the failures of the interval are
    # those of its two disjoint one-sided events, P(Y <= l or Y >= u) = P(Y <= l) + P(Y >= u)
    ls, rv, _ = uc.r_minus_s()
    kw = {"rng": 4, "max_samples": 2**16, "target_cov": 1e-9, "design": design}
    both = monte_carlo(IntervalEvent(ls, lower=3.0, upper=8.0), rv, **kw)
    low = monte_carlo(IntervalEvent(ls, lower=3.0), rv, **kw)
    up = monte_carlo(IntervalEvent(ls, upper=8.0), rv, **kw)
    assert both.n_samples == low.n_samples == up.n_samples == 2**16
    assert both.n_failures == low.n_failures + up.n_failures > 0
    assert both.pf == pytest.approx(low.pf + up.pf, rel=1e-14)
    # the limit state g is the event g <= 0 (the old path), bit for bit
    plain, event = monte_carlo(ls, rv, **kw), monte_carlo(IntervalEvent(ls, lower=0.0), rv, **kw)
    assert (plain.pf, plain.ci_low, plain.ci_high) == (event.pf, event.ci_low, event.ci_high)


def test_two_sided_importance_sampling() -> None:
    # each tail around its own design point, one after the other from the same generator:
    # the sum of the two one-sided runs, within 3 CoV of the exact two-sided probability
    ls, rv, _ = uc.r_minus_s()
    y = stats.norm(5.0, math.sqrt(2.0))
    event = IntervalEvent(ls, lower=3.0, upper=8.0)
    res = importance_sampling(event, rv, rng=6, target_cov=0.02)
    _within(res, y.cdf(3.0) + y.sf(8.0))
    gen = np.random.default_rng(6)
    tails = [
        importance_sampling(event.limit_state(side), rv, rng=gen, target_cov=0.02)
        for side in ("lower", "upper")
    ]
    assert res.pf == tails[0].pf + tails[1].pf
    assert res.std_error == pytest.approx(math.hypot(*(t.std_error for t in tails)), rel=1e-14)
    assert res.n_samples == sum(t.n_samples for t in tails)
    assert res.method == "importance sampling (two-sided)"
    np.testing.assert_array_equal(res.design_point_u, tails[0].design_point_u)  # dominant
    centres = np.array([t.design_point_u for t in tails])
    given = importance_sampling(event, rv, rng=6, target_cov=0.02, design_point_u=centres)
    assert given.pf == res.pf
    with pytest.raises(InputError, match=r"design_point_u must be finite of shape \(2, 2\)"):
        importance_sampling(event, rv, rng=6, design_point_u=centres[0])


def test_progress_bar(capsys) -> None:
    ls, rv, _ = uc.rp22()
    monte_carlo(ls, rv, rng=1, max_samples=20_000, progress=True)
    assert "monte carlo" in capsys.readouterr().err
    monte_carlo(ls, rv, rng=1, max_samples=20_000)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"target_cov": 0.0}, r"target_cov must be > 0, got target_cov=0\.0"),
        ({"max_samples": 0}, r"max_samples must be an integer >= 1, got max_samples=0"),
        ({"batch_size": 2.5}, r"batch_size must be an integer >= 1, got batch_size=2\.5"),
        ({"confidence": 1.5}, r"confidence must be in \(0, 1\), got confidence=1\.5"),
        ({"min_failures": -1}, r"min_failures must be an integer >= 0, got -1"),
        ({"ci_method": "bogus"}, r"ci_method must be one of .*got ci_method='bogus'"),
        ({"rng": None}, r"rng must be a numpy\.random\.Generator or an integer seed"),
    ],
)
def test_sampling_option_errors(options, match: str) -> None:
    ls, rv, _ = uc.rp22()
    kwargs = {"rng": 1, **options}
    with pytest.raises(InputError, match=match):
        monte_carlo(ls, rv, **kwargs)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda: estimate_probability(lambda n, g: np.zeros(n + 1, bool), rng=1),
            r"indicator_batch_fn\(10000, rng\) must return shape \(10000,\), got shape \(10001,\)",
        ),
        (
            lambda: estimate_probability(lambda n, g: np.full(n, 0.5), rng=1),
            r"must return booleans \(True = failure\), got dtype float64",
        ),
        (
            lambda: importance_sampling(*uc.rp22()[:2], rng=1, design_point_u=[1.0]),
            r"design_point_u must be finite of shape \(2,\), got \[1\.0\]",
        ),
        (
            lambda: monte_carlo_system([], uc.rp22().variables, rng=1),
            r"needs at least one limit state or event",
        ),
        (
            lambda: monte_carlo_system(*uc.four_branch_system()[:2], rng=1, kind="mixed"),
            r"kind must be 'series' or 'parallel', got 'mixed'",
        ),
        (
            lambda: monte_carlo(IntervalEvent(uc.rp22()[0], lower=1.0, upper=1.0), uc.rp22()[1]),
            r"need lower < upper, got 1\.0, 1\.0",
        ),
        (lambda: binomial_interval(5, 3), r"need 0 <= n_failures <= n_samples, got 5/3"),
        (lambda: binomial_interval(1, 3, method="agresti"), r"unknown method 'agresti'"),
    ],
)
def test_sampling_input_errors(call, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()
