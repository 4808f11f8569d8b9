"""SamplingOptions: one frozen object for the sampling estimators' common options."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reliability import (
    InputError,
    IntervalEvent,
    SamplingOptions,
    estimate_probability,
    importance_sampling,
    monte_carlo,
    monte_carlo_system,
)
from reliability import usecases as uc


def test_defaults_and_frozen() -> None:
    opts = SamplingOptions()
    assert (opts.max_samples, opts.target_cov, opts.confidence, opts.design) == (
        10**6,
        0.05,
        0.95,
        "mc",
    )
    assert (opts.batch_size, opts.min_failures, opts.replicates, opts.seed) == (10**4, 10, 16, None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.max_samples = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        SamplingOptions(1000)  # type: ignore[misc]  # keyword-only
    assert opts.as_dict()["ci_method"] == "auto"


@pytest.mark.parametrize("design", ["mc", "lhs", "sobol"])
def test_options_equal_keywords(design: str) -> None:
    ls, rv, _ = uc.rp22()
    kw = {"max_samples": 2**15, "batch_size": 5000, "confidence": 0.9, "design": design}
    by_keywords = monte_carlo(ls, rv, rng=3, **kw)
    by_options = monte_carlo(ls, rv, options=SamplingOptions(seed=3, **kw))
    with_rng = monte_carlo(ls, rv, rng=3, options=SamplingOptions(**kw))
    for r in (by_options, with_rng):
        assert (r.pf, r.ci_low, r.ci_high, r.n_samples, r.method) == (
            by_keywords.pf,
            by_keywords.ci_low,
            by_keywords.ci_high,
            by_keywords.n_samples,
            by_keywords.method,
        )
    assert by_keywords.confidence == 0.9


def test_the_other_estimators_take_options() -> None:
    ls, rv, _ = uc.rp22()
    opts = SamplingOptions(seed=5, max_samples=20_000, target_cov=0.03)
    a = importance_sampling(ls, rv, options=opts)
    b = importance_sampling(ls, rv, rng=5, max_samples=20_000, target_cov=0.03)
    assert a.pf == b.pf and a.n_samples == b.n_samples
    branches, rv4, _ = uc.four_branch_system()
    s1 = monte_carlo_system(branches, rv4, options=SamplingOptions(seed=1, max_samples=30_000))
    s2 = monte_carlo_system(branches, rv4, rng=1, max_samples=30_000)
    assert s1.pf == s2.pf
    e1 = estimate_probability(lambda n, g: g.random(n) < 0.1, options=SamplingOptions(seed=2))
    e2 = estimate_probability(lambda n, g: g.random(n) < 0.1, rng=2)
    assert e1.pf == e2.pf
    two = IntervalEvent(ls, lower=0.0, upper=3.5)
    t1 = monte_carlo(two, rv, options=SamplingOptions(seed=4, max_samples=50_000))
    t2 = monte_carlo(two, rv, rng=4, max_samples=50_000)
    assert t1.pf == t2.pf


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seed": -1}, r"seed must be a non-negative integer or a SeedSequence, got seed=-1"),
        ({"seed": 1.5}, r"seed must be a non-negative integer"),
        ({"max_samples": 0}, r"max_samples must be an integer >= 1, got max_samples=0"),
        ({"batch_size": 2.5}, r"batch_size must be an integer >= 1, got batch_size=2\.5"),
        ({"target_cov": -0.1}, r"target_cov must be > 0, got target_cov=-0\.1"),
        ({"target_cov": float("inf")}, r"target_cov must be > 0, got target_cov=inf"),
        ({"confidence": 1.0}, r"confidence must be in \(0, 1\), got confidence=1\.0"),
        ({"min_failures": -2}, r"min_failures must be an integer >= 0, got -2"),
        ({"ci_method": "exact"}, r"ci_method must be one of .*got ci_method='exact'"),
        ({"design": "halton"}, r"design must be one of \('mc', 'lhs', 'sobol'\)"),
        ({"replicates": 1}, r"replicates must be an integer >= 2, got replicates=1"),
        ({"progress": "yes"}, r"progress must be True or False, got progress='yes'"),
    ],
)
def test_option_errors(kwargs, match: str) -> None:
    with pytest.raises(InputError, match=match):
        SamplingOptions(**kwargs)


def test_ambiguous_or_missing_sources_are_refused() -> None:
    ls, rv, _ = uc.rp22()
    with pytest.raises(InputError, match=r"give rng= or SamplingOptions\(seed=\.\.\.\), not both"):
        monte_carlo(ls, rv, rng=1, options=SamplingOptions(seed=2))
    with pytest.raises(InputError, match=r"rng must be a numpy\.random\.Generator or an integer"):
        monte_carlo(ls, rv, options=SamplingOptions())
    with pytest.raises(InputError, match=r"not both \(got options and max_samples\)"):
        monte_carlo(ls, rv, rng=1, options=SamplingOptions(), max_samples=10)
    with pytest.raises(InputError, match=r"options must be a SamplingOptions, got \{"):
        monte_carlo(ls, rv, rng=1, options={"max_samples": 10})  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"importance sampling: draws its own samples, the"):
        importance_sampling(ls, rv, options=SamplingOptions(seed=1, design="lhs"))
    with pytest.raises(InputError, match=r"only the normal interval applies"):
        importance_sampling(ls, rv, options=SamplingOptions(seed=1, ci_method="wilson"))
    seq = np.random.SeedSequence(3)
    assert SamplingOptions(seed=seq).random_source(None) is seq
