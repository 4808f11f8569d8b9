"""Latin hypercube and scrambled Sobol' designs with replicated confidence intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtr

from reliability import (
    GaussianCopula,
    InputError,
    IntervalEvent,
    LimitState,
    Normal,
    RandomVector,
    monte_carlo,
    replicated_mean,
    standard_normal_design,
)

RV = RandomVector(
    (Normal(1.0, 1.0, "a"), Normal(0.0, 2.0, "b")),
    copula=GaussianCopula.from_pairs(("a", "b"), {("a", "b"): 0.3}),
)
COEF = np.array([1.0, 0.5])
LIMIT = 3.5


def _linear() -> LimitState:
    return LimitState(None, g_batch=lambda X: LIMIT - X @ COEF)


def _pf() -> float:
    std = math.sqrt(COEF @ RV.covariance @ COEF)
    return float(ndtr(-(LIMIT - COEF @ RV.mean) / std))


@pytest.mark.parametrize("design", ["lhs", "sobol"])
def test_design_ci_covers_closed_form(design: str) -> None:
    res = monte_carlo(_linear(), RV, rng=11, design=design, max_samples=2**18, replicates=16)
    assert res.ci_low <= _pf() <= res.ci_high
    assert (
        res.n_samples == 2**18 and res.method == f"monte carlo ({design}, 16 replicates of 16384)"
    )
    assert res.ci_method == "student-t over replicates"
    two = monte_carlo(
        IntervalEvent(LimitState(None, g_batch=lambda X: X @ COEF), upper=LIMIT),
        RV,
        rng=11,
        design=design,
        max_samples=2**18,
        replicates=16,
    )
    assert two.pf == res.pf


def test_sobol_interval_coverage_is_honest() -> None:
    # 60 independent runs: the 95 % Student intervals over 8 replicates must cover ~95 % of
    # the time (binomial: >= 50/60 with probability > 0.99 if the true coverage is 0.95).
    pf = _pf()
    runs = [
        monte_carlo(_linear(), RV, rng=seed, design="sobol", max_samples=8 * 1024, replicates=8)
        for seed in range(60)
    ]
    covered = sum(r.ci_low <= pf <= r.ci_high for r in runs)
    assert covered >= 50


def test_qmc_variance_lower_than_mc_on_smooth_case() -> None:
    def smooth(X: np.ndarray) -> np.ndarray:
        return np.exp(0.3 * X @ COEF)

    exact = math.exp(0.3 * COEF @ RV.mean + 0.045 * COEF @ RV.covariance @ COEF)
    est = {
        d: replicated_mean(smooth, RV, n=1024, replicates=16, design=d, rng=5)
        for d in ("mc", "lhs", "sobol")
    }
    for e in est.values():
        assert e.ci_low <= exact <= e.ci_high
    assert est["lhs"].std_error < 0.7 * est["mc"].std_error
    assert est["sobol"].std_error < 0.1 * est["mc"].std_error


def test_designs_are_seeded_and_chunking_invariant() -> None:
    a = monte_carlo(_linear(), RV, rng=3, design="sobol", max_samples=2**14, batch_size=1000)
    b = monte_carlo(_linear(), RV, rng=3, design="sobol", max_samples=2**14, batch_size=77)
    c = monte_carlo(_linear(), RV, rng=4, design="sobol", max_samples=2**14)
    assert a.pf == b.pf and a.ci_high == b.ci_high
    assert a.pf != c.pf
    u = standard_normal_design(256, 3, design="lhs", rng=np.random.SeedSequence(9))
    np.testing.assert_array_equal(u, standard_normal_design(256, 3, design="lhs", rng=9))
    # a Latin hypercube has exactly one point per stratum of each coordinate
    strata = np.floor(ndtr(u) * 256).astype(int)
    for j in range(3):
        assert sorted(strata[:, j]) == list(range(256))


def test_few_failures_widen_to_clopper_pearson() -> None:
    rare = LimitState(None, g_batch=lambda X: 12.0 - X[:, 0])
    res = monte_carlo(rare, RV, rng=1, design="sobol", max_samples=2**12, replicates=4)
    assert res.n_failures == 0 and res.pf == 0.0
    assert res.ci_low == 0.0 and res.ci_high > 5e-4
    assert "clopper-pearson" in res.ci_method and not res.converged


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: monte_carlo(_linear(), RV, rng=1, design="halton"), r"design must be one of"),
        (lambda: standard_normal_design(100, 2, design="sobol", rng=1), r"power of 2, got n=100"),
        (
            lambda: monte_carlo(_linear(), RV, rng=1, design="lhs", replicates=1),
            r"replicates must be an integer >= 2, got replicates=1",
        ),
        (
            lambda: monte_carlo(_linear(), RV, rng=1, design="lhs", max_samples=3, replicates=4),
            r"max_samples=3 gives no point to each of the replicates=4",
        ),
        (
            lambda: replicated_mean(lambda X: X, RV, n=8, design="lhs", rng=1),
            r"h\(X\) must return shape \(8,\), got shape \(8, 2\)",
        ),
        (lambda: standard_normal_design(8, 2, design="mc", rng=None), r"rng must be"),
    ],
)
def test_design_errors(call, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()


def test_series_system_with_design() -> None:
    # union of two disjoint tails x_a > 4 or x_a < -2 of N(1, 1): pf = 2 Phi(-3)
    comps = [
        LimitState(None, g_batch=lambda X: 4.0 - X[:, 0]),
        LimitState(None, g_batch=lambda X: X[:, 0] + 2.0),
    ]
    from reliability import monte_carlo_system

    res = monte_carlo_system(comps, RV, rng=2, design="lhs", max_samples=2**18, replicates=8)
    assert res.ci_low <= 2 * ndtr(-3.0) <= res.ci_high
    assert res.method == "monte carlo (series system) (lhs, 8 replicates of 32768)"
