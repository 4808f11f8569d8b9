"""Sigma rules, Cp/Cpk and ppm against closed forms and scipy."""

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
    capability_from_moments,
    capability_from_samples,
    cp,
    cpk,
    monte_carlo,
    mvfo,
    ppm,
    ppm_interval,
    ppm_normal,
    ppm_of_sampling,
    sigma_from_tolerance,
    sigma_rule,
    tolerance_from_sigma,
)


def test_sigma_rules() -> None:
    assert sigma_rule("3sigma") == 3.0 and sigma_rule("4.5 sigma") == 4.5
    assert sigma_rule("6-Sigma") == 6.0 and sigma_rule(2) == 2.0
    assert sigma_rule("uniform") == pytest.approx(math.sqrt(3))
    # T = 3 Cpk sigma: a 0.2 mm tolerance at Cpk 1.33 is sigma = 0.2 / 3.99
    assert sigma_from_tolerance(0.2, cpk=1.33) == pytest.approx(0.2 / 3.99, rel=1e-15)
    assert sigma_from_tolerance(0.3, rule="uniform") == pytest.approx(0.3 / math.sqrt(3))
    assert tolerance_from_sigma(
        sigma_from_tolerance(0.7, rule="4sigma", cpk=1.67), rule="4sigma", cpk=1.67
    ) == pytest.approx(0.7)
    # a uniform on +-T has std T / sqrt(3)
    assert stats.uniform(-0.3, 0.6).std() == pytest.approx(
        sigma_from_tolerance(0.3, rule="uniform")
    )


def test_cp_cpk_ppm_closed_forms() -> None:
    assert cp(1.0, -3.0, 3.0) == pytest.approx(1.0)
    assert cpk(0.5, 1.0, -3.0, 3.0) == pytest.approx(2.5 / 3.0)
    assert cpk(0.5, 1.0, -math.inf, 3.0) == pytest.approx(2.5 / 3.0)  # Cpu
    assert cpk(0.5, 1.0, -3.0, math.inf) == pytest.approx(3.5 / 3.0)  # Cpl
    # centred, Cp = Cpk = 1: 2700 ppm (2 Phi(-3)); one-sided Cpk = 1.33: Phi(-3.99)
    assert ppm_normal(0.0, 1.0, -3.0, 3.0) == pytest.approx(2699.796, rel=1e-6)
    assert ppm_normal(0.0, 1.0, -math.inf, 3.99) == pytest.approx(1e6 * stats.norm.sf(3.99))
    assert ppm(0.003) == pytest.approx(3000.0)
    res = capability_from_moments(0.5, 1.0, -3.0, math.inf)
    assert math.isnan(res.cp) and res.cpk == pytest.approx(3.5 / 3)


def test_ppm_intervals_match_scipy() -> None:
    for k, n in ((0, 10000), (3, 10000), (250, 100000)):
        value, low, high = ppm_interval(k, n)
        exact = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
        assert value == pytest.approx(1e6 * k / n)
        assert low == pytest.approx(1e6 * exact.low, rel=1e-9, abs=1e-9)
        assert high == pytest.approx(1e6 * exact.high, rel=1e-9)
        _, wl, wh = ppm_interval(k, n, method="wilson")
        wilson = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert wl == pytest.approx(1e6 * wilson.low, rel=1e-9, abs=1e-9)
        assert wh == pytest.approx(1e6 * wilson.high, rel=1e-9)


def test_capability_from_samples_and_reliability_chain() -> None:
    rv = RandomVector((Normal(0.2, 0.5, "a"), Normal(0.0, 0.4, "b")))
    y = LimitState(lambda x: x[0] + x[1], lambda x: np.ones(2), g_batch=lambda X: X.sum(axis=1))
    lower, upper = -1.5, 1.5
    event = IntervalEvent(y, lower=lower, upper=upper)
    first = mvfo(event, rv)
    cap = capability_from_moments(first.mean, first.std, lower, upper)
    std = math.sqrt(0.25 + 0.16)
    assert cap.cp == pytest.approx(3.0 / (6 * std)) and cap.cpk == pytest.approx(1.3 / (3 * std))
    assert cap.ppm_normal == pytest.approx(1e6 * first.pf, rel=1e-12)
    mc = monte_carlo(event, rv, rng=3, target_cov=0.02)
    p, lo, hi = ppm_of_sampling(mc)
    assert lo < p < hi and p == pytest.approx(1e6 * mc.pf)
    assert abs(p - cap.ppm_normal) < 3e6 * mc.std_error  # 99.7 % band of the estimator
    samples = y.batch(rv.sample(40000, 4))
    sampled = capability_from_samples(samples, lower, upper)
    assert sampled.cp_low <= cap.cp <= sampled.cp_high
    assert sampled.cpk_low <= cap.cpk <= sampled.cpk_high
    assert sampled.ppm_low <= cap.ppm_normal <= sampled.ppm_high
    assert sampled.n_samples == 40000


def test_cpk_interval_coverage() -> None:
    # Bissell's interval: over 400 samples of n = 60 it covers the true Cpk ~95 % of the time
    rng = np.random.default_rng(5)
    true = cpk(0.3, 1.0, -4.0, 4.0)
    hits = sum(
        (r := capability_from_samples(rng.normal(0.3, 1.0, 60), -4.0, 4.0)).cpk_low
        <= true
        <= r.cpk_high
        for _ in range(400)
    )
    assert 0.91 <= hits / 400 <= 0.985


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: sigma_rule("three sigma"), r"sigma rule must look like '3sigma'"),
        (lambda: sigma_rule(-1.0), r"factor must be > 0"),
        (lambda: sigma_from_tolerance(0.0), r"tolerance must be > 0, got tolerance=0.0"),
        (lambda: sigma_from_tolerance(1.0, rule="uniform", cpk=1.33), r"not to 'uniform'"),
        (lambda: cp(1.0, -math.inf, 3.0), r"Cp needs a two-sided band"),
        (lambda: cpk(0.0, 0.0, -1.0, 1.0), r"std must be > 0"),
        (lambda: ppm_normal(0.0, 1.0, 1.0, -1.0), r"need lower < upper"),
        (lambda: ppm(1.5), r"probability must be in \[0, 1\]"),
        (lambda: ppm_interval(1, 10, method="normal"), r"'clopper-pearson' or 'wilson'"),
        (lambda: capability_from_samples([1.0], -1, 1), r"need >= 2 finite samples"),
    ],
)
def test_capability_errors(call, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()
