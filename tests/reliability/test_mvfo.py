"""Mean-value first-order method on interval events (one- and two-sided), scalar and
vectorized."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from reliability import (
    InputError,
    IntervalEvent,
    LimitState,
    mvfo,
    mvfo_from_gradient,
)


def test_r_minus_s_is_exact(r_minus_s) -> None:
    ls, rv, ref = r_minus_s
    res = mvfo(ls, rv)
    assert res.beta == pytest.approx(3.5355339, rel=1e-4)
    assert res.beta == pytest.approx(ref["beta"], rel=1e-12)
    assert res.pf == pytest.approx(2.0348e-4, rel=1e-4)
    assert res.reliability == pytest.approx(1.0 - res.pf, rel=1e-15)
    assert res.mean == pytest.approx(5.0)
    assert res.std == pytest.approx(math.sqrt(2.0))
    np.testing.assert_allclose(res.importance, [0.5, 0.5])
    np.testing.assert_allclose(res.alpha, [-1 / math.sqrt(2), 1 / math.sqrt(2)])
    assert res.names == ("R", "S")
    assert res.n_calls == 1  # analytic gradient: only g(mean)


def test_cubic_mvfo_beta(cubic) -> None:
    ls, rv, ref = cubic
    res = mvfo(ls, rv)
    assert res.beta == pytest.approx(ref["beta_mvfo"], abs=1e-3)
    assert res.beta == pytest.approx(0.9295, abs=1e-3)
    assert res.beta == pytest.approx(ref["beta_mvfo_precise"], rel=1e-12)
    # mu_g = 10^3 + 9.9^3 - 18, a = 3 mu^2, importance = (a sigma)^2 / sigma_g^2.
    a = 3 * np.array([10.0, 9.9]) ** 2
    np.testing.assert_allclose(res.importance, a**2 / np.sum(a**2), rtol=1e-12)
    assert res.importance.sum() == pytest.approx(1.0)


def test_finite_difference_fallback_gives_same_mvfo(cubic) -> None:
    ls, rv, _ = cubic
    fd = mvfo(LimitState(ls.g_func), rv)
    assert fd.beta == pytest.approx(mvfo(ls, rv).beta, rel=1e-8)
    assert fd.n_calls == 1 + 2 * rv.dim


def test_mvfo_accepts_plain_callable(r_minus_s) -> None:
    _, rv, ref = r_minus_s
    res = mvfo(lambda x: x[0] - x[1], rv)
    assert res.beta == pytest.approx(ref["beta"], rel=1e-7)


def test_vectorized_from_gradient_matches_scalar_calls() -> None:
    rng = np.random.default_rng(0)
    m, d = 6, 4
    mean_g = rng.normal(3.0, 2.0, m)
    grad = rng.normal(0.0, 1.0, (m, d))
    std = rng.uniform(0.1, 2.0, d)
    vec = mvfo_from_gradient(mean_g, grad, std)
    assert vec.beta.shape == (m,) and vec.importance.shape == (m, d)
    for i in range(m):
        one = mvfo_from_gradient(mean_g[i], grad[i], std)
        assert isinstance(one.beta, float)
        assert vec.beta[i] == pytest.approx(one.beta, rel=1e-14)
        sigma = math.sqrt(np.sum((grad[i] * std) ** 2))
        assert one.beta == pytest.approx(mean_g[i] / sigma, rel=1e-12)
        assert one.pf == pytest.approx(stats.norm.cdf(-mean_g[i] / sigma), rel=1e-10)
    np.testing.assert_allclose(vec.importance.sum(axis=1), 1.0)


def test_zero_gradient_gives_infinite_beta_or_raises() -> None:
    res = mvfo_from_gradient(np.array([2.0, -1.0]), np.zeros((2, 2)), [1.0, 1.0])
    assert res.beta.tolist() == [math.inf, -math.inf]
    assert res.pf.tolist() == [0.0, 1.0]
    with pytest.raises(InputError, match=r"zero standard deviation .* undefined"):
        mvfo_from_gradient(0.0, np.zeros(2), [1.0, 1.0])


def test_two_sided_linear_gaussian_is_exact(r_minus_s) -> None:
    ls, rv, _ = r_minus_s
    res = mvfo(IntervalEvent(ls, lower=3.0, upper=8.0), rv)
    y = stats.norm(5.0, math.sqrt(2.0))
    assert res.reliability == pytest.approx(y.cdf(8.0) - y.cdf(3.0), rel=1e-12)
    assert res.pf_lower == pytest.approx(y.cdf(3.0), rel=1e-12)
    assert res.pf_upper == pytest.approx(y.sf(8.0), rel=1e-12)
    assert res.pf == pytest.approx(1.0 - res.reliability, rel=1e-12)
    assert res.beta_upper == pytest.approx(3.0 / math.sqrt(2.0))
    assert res.beta_lower == pytest.approx(2.0 / math.sqrt(2.0))
    assert res.beta == pytest.approx(-stats.norm.ppf(res.pf), rel=1e-12)  # generalized
    one_sided = mvfo(IntervalEvent(ls, lower=-math.inf, upper=8.0), rv)
    assert one_sided.pf == pytest.approx(y.sf(8.0), rel=1e-12)
    assert one_sided.beta == one_sided.beta_upper and one_sided.pf_lower == 0.0


def test_limit_state_is_the_event_g_le_0(r_minus_s) -> None:
    # a limit state and IntervalEvent(g, lower=0) are the same event, bit for bit, and give
    # the published R - S values (beta = 5/sqrt(2) = 3.5355339, pf = 2.0348e-4)
    ls, rv, ref = r_minus_s
    plain, event = mvfo(ls, rv), mvfo(IntervalEvent(ls, lower=0.0), rv)
    for key in ("beta", "pf", "reliability", "mean", "std", "beta_lower", "pf_lower"):
        assert getattr(plain, key) == getattr(event, key), key
    np.testing.assert_array_equal(plain.alpha, event.alpha)
    assert plain.beta == pytest.approx(3.5355339, rel=1e-7) and plain.pf_upper == 0.0
    assert plain.pf == pytest.approx(2.0348e-4, rel=1e-4)
    assert plain.upper == math.inf and plain.beta_upper == math.inf


def test_two_sided_is_the_sum_of_its_tails(cubic) -> None:
    # P(Y <= lower or Y >= upper) = P(Y <= lower) + P(Y >= upper): the interval event against
    # its two one-sided events, and the upper tail against the limit state upper - Y
    ls, rv, _ = cubic
    mu = ls(rv.mean)
    lower, upper = 0.4 * mu, 1.7 * mu
    both = mvfo(IntervalEvent(ls, lower=lower, upper=upper), rv)
    low = mvfo(IntervalEvent(ls, lower=lower), rv)
    up = mvfo(IntervalEvent(ls, upper=upper), rv)
    assert both.pf == low.pf + up.pf
    assert (both.pf_lower, both.pf_upper) == (low.pf, up.pf)
    assert both.reliability == pytest.approx(1.0 - both.pf, rel=1e-14)
    flipped = LimitState(lambda x: upper - ls(x), lambda x: -ls.gradient(x))
    ref = mvfo(flipped, rv)  # the old path: one-sided MVFO of g = upper - Y
    assert up.beta == pytest.approx(ref.beta, rel=1e-14) and up.pf == pytest.approx(ref.pf)
    np.testing.assert_allclose(up.alpha, ref.alpha, rtol=1e-14)  # towards the upper tail
    np.testing.assert_allclose(low.alpha, -up.alpha, rtol=1e-14)
    dominant = low if low.pf >= up.pf else up
    np.testing.assert_array_equal(both.alpha, dominant.alpha)


def test_two_sided_vectorized_matches_scalar() -> None:
    mean = np.array([0.0, 1.0, -0.5])
    grad = np.array([[1.0, 2.0], [0.5, 0.1], [3.0, -1.0]])
    std = np.array([0.2, 0.3])
    lower = np.array([-1.0, 0.0, -2.0])
    vec = mvfo_from_gradient(mean, grad, std, lower=lower, upper=1.5)
    for i in range(3):
        one = mvfo_from_gradient(mean[i], grad[i], std, lower=lower[i], upper=1.5)
        assert vec.pf[i] == pytest.approx(one.pf, rel=1e-14)
        s = math.sqrt(np.sum((grad[i] * std) ** 2))
        expected = (
            stats.norm.cdf((1.5 - mean[i]) / s) + stats.norm.cdf((mean[i] - lower[i]) / s) - 1
        )
        assert one.reliability == pytest.approx(expected, rel=1e-12)


def test_results_are_immutable(r_minus_s) -> None:
    res = mvfo(*r_minus_s[:2])
    with pytest.raises(ValueError, match="read-only"):
        res.gradient[0] = 3.0
    with pytest.raises(AttributeError):
        res.beta = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda: mvfo_from_gradient(1.0, [1.0, 2.0], [1.0, -0.5]),
            r"std must be > 0, got std=-0\.5",
        ),
        (
            lambda: mvfo_from_gradient(1.0, [1.0, 2.0], [1.0]),
            r"std has shape \(1,\), expected \(2,\)",
        ),
        (
            lambda: mvfo_from_gradient([1.0, 2.0], [1.0, 2.0], [1.0, 1.0]),
            r"mean has shape \(2,\)",
        ),
        (
            lambda: mvfo_from_gradient(math.nan, [1.0], [1.0]),
            r"mean must be finite, got a value nan",
        ),
        (
            lambda: mvfo_from_gradient(1.0, [[[1.0]]], [1.0]),
            r"gradient must have shape \(d,\) or \(m, d\)",
        ),
        (
            lambda: mvfo_from_gradient(0.0, [1.0], [1.0], lower=2.0, upper=1.0),
            r"lower must be < upper, got lower=2\.0, upper=1\.0",
        ),
        (
            lambda: mvfo_from_gradient(0.0, [1.0], [1.0], lower=math.nan, upper=1.0),
            r"bounds must not be NaN, got lower=nan",
        ),
        (
            lambda: mvfo_from_gradient(0.0, [1.0], [1.0], lower=-math.inf),
            r"give a finite lower and/or upper bound, got lower=-inf, upper=inf",
        ),
    ],
)
def test_mvfo_input_errors(call, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()
