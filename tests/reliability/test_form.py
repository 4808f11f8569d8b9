"""FORM by iHL-RF: reference problems, design point, non-convergence, interval events and
systems."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from reliability import (
    ConvergenceError,
    ConvergenceWarning,
    InputError,
    IntervalEvent,
    LimitState,
    LogNormal,
    Normal,
    RandomVector,
    Uniform,
    form,
    form_series_bounds,
)
from reliability import usecases as uc


@pytest.fixture(scope="session")
def cubic_form(cubic):
    return form(cubic.limit_state, cubic.variables)


def _check_design_point(res, ls, rv) -> None:
    assert res.converged
    assert np.linalg.norm(res.u_star) == pytest.approx(abs(res.beta), rel=1e-8)
    np.testing.assert_allclose(res.u_star, res.beta * res.alpha, atol=1e-7)
    np.testing.assert_allclose(res.x_star, rv.to_x(res.u_star))
    assert abs(ls(res.x_star)) <= 1e-6 * max(1.0, abs(ls(rv.mean)))
    assert res.importance.sum() == pytest.approx(1.0)
    assert res.pf == pytest.approx(stats.norm.sf(res.beta), rel=1e-12)


def test_r_minus_s_is_exact(r_minus_s) -> None:
    ls, rv, ref = r_minus_s
    res = form(ls, rv)
    assert res.beta == pytest.approx(3.5355339, rel=1e-4)
    assert res.beta == pytest.approx(ref["beta"], rel=1e-12)
    assert res.pf == pytest.approx(2.0348e-4, rel=1e-4)
    np.testing.assert_allclose(res.x_star, [4.5, 4.5], rtol=1e-10)
    assert res.iterations == 1
    assert res.names == ("R", "S")
    _check_design_point(res, ls, rv)


def test_rp22_beta(rp22) -> None:
    ls, rv, ref = rp22
    res = form(ls, rv)
    assert res.beta == pytest.approx(2.5, abs=1e-6)
    assert res.beta == pytest.approx(ref["beta_form"], abs=1e-6)
    np.testing.assert_allclose(res.x_star, [2.5 / math.sqrt(2)] * 2, atol=1e-6)
    _check_design_point(res, ls, rv)
    # From an off-axis start the line search has to handle kappa * beta = 1 (plain HL-RF's
    # fixed point is then only marginally stable).
    off = form(ls, rv, u0=np.array([2.0, 0.5]))
    assert off.converged and off.beta == pytest.approx(2.5, abs=1e-6)


def test_cubic_beta(cubic, cubic_form) -> None:
    ls, rv, ref = cubic
    assert cubic_form.beta == pytest.approx(ref["beta_form"], abs=1e-3)
    assert cubic_form.beta == pytest.approx(2.2260, abs=1e-3)
    assert cubic_form.beta == pytest.approx(ref["beta_form_precise"], abs=1e-7)
    _check_design_point(cubic_form, ls, rv)
    assert cubic_form.n_calls >= cubic_form.iterations + 1


def test_finite_difference_gradient_gives_same_design_point(cubic, cubic_form) -> None:
    _, rv, _ = cubic
    fd = form(LimitState(cubic.limit_state.g_func), rv)
    assert fd.converged
    assert fd.beta == pytest.approx(cubic_form.beta, abs=1e-7)
    assert fd.n_calls > cubic_form.n_calls  # 2 d extra evaluations per gradient


def test_mixed_distributions_against_openturns() -> None:
    # Reference computed by hand with OpenTURNS 1.27 (SQP, FORM): beta = 1.683318094148,
    # x* = (8.39694, 5.20591, 1.61296). Not a dependency of the package or the tests.
    rv = RandomVector((LogNormal(10.0, 2.0, "R"), Uniform(2.0, 6.0, "S"), Normal(1.0, 0.5, "T")))
    ls = LimitState(lambda x: x[0] - x[1] * x[2])
    res = form(ls, rv)
    assert res.beta == pytest.approx(1.683318094148, abs=1e-8)
    np.testing.assert_allclose(res.x_star, [8.39694, 5.20591, 1.61296], atol=1e-5)
    _check_design_point(res, ls, rv)


def test_beta_is_negative_when_mean_fails(r_minus_s) -> None:
    _, rv, ref = r_minus_s
    res = form(LimitState(lambda x: x[1] - x[0]), rv)
    assert res.converged
    assert res.beta == pytest.approx(-ref["beta"], rel=1e-8)
    assert res.pf == pytest.approx(1.0 - ref["pf"], rel=1e-10)


def test_non_convergence_warns_and_flags(cubic) -> None:
    ls, rv, _ = cubic
    with pytest.warns(ConvergenceWarning, match=r"did not converge .*no convergence in 3 iter"):
        res = form(ls, rv, max_iter=3)
    assert res.converged is False
    assert res.iterations == 3
    assert res.residual > 1.0
    with pytest.raises(ConvergenceError, match=r"did not converge for limit state 'cubic'") as err:
        form(ls, rv, max_iter=3, on_failure="raise")
    assert err.value.method == "FORM (iHL-RF)"
    assert err.value.iterations == 3
    assert err.value.residual > 1.0


def test_no_failure_domain_does_not_converge() -> None:
    rv = RandomVector((Normal(0, 1), Normal(0, 1)))
    never_fails = LimitState(lambda x: 5.0 + x[0] ** 2 + x[1] ** 2, lambda x: 2 * x)
    with pytest.warns(ConvergenceWarning, match=r"did not converge"):
        res = form(never_fails, rv, u0=np.array([0.5, 0.2]), max_iter=50)
    assert not res.converged
    with pytest.raises(ConvergenceError, match=r"zero gradient"):
        form(never_fails, rv, on_failure="raise")  # gradient vanishes at the origin


def test_converged_result_emits_no_warning(rp22) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert form(rp22.limit_state, rp22.variables).converged


def test_two_sided_linear_gaussian(r_minus_s) -> None:
    ls, rv, _ = r_minus_s
    res = form(IntervalEvent(ls, lower=3.0, upper=8.0), rv)
    y = stats.norm(5.0, math.sqrt(2.0))
    assert res.converged
    assert res.lower.pf == pytest.approx(y.cdf(3.0), rel=1e-9)
    assert res.upper.pf == pytest.approx(y.sf(8.0), rel=1e-9)
    assert res.pf == pytest.approx(y.cdf(3.0) + y.sf(8.0), rel=1e-9)
    assert res.reliability == pytest.approx(1.0 - res.pf)
    up_only = form(IntervalEvent(ls, lower=-math.inf, upper=8.0), rv)
    assert up_only.lower is None and up_only.pf == pytest.approx(y.sf(8.0), rel=1e-9)
    assert up_only.side == "upper" and up_only.upper is up_only and up_only.tails == ()


def test_interval_event_is_the_sum_of_its_disjoint_tails(rp22) -> None:
    # RP22 with the published tail g <= 0 (FORM beta = 2.5) and a far upper bound g >= 8:
    # the interval result is the sum of the two one-sided FORM runs of the old path (g itself
    # and the limit state 8 - g), bit for bit
    ls, rv, ref = rp22
    res = form(IntervalEvent(ls, lower=0.0, upper=8.0), rv)
    lower = form(ls, rv)
    upper = form(ls.affine(8.0, -1.0), rv)
    assert res.side == "interval" and res.tails == (res.lower, res.upper) and res.converged
    assert res.lower.beta == lower.beta == pytest.approx(ref["beta_form"], abs=1e-6)
    assert res.lower.pf == pytest.approx(ref["pf_form"], rel=1e-6)
    assert res.upper.beta == upper.beta and res.upper.side == "upper"
    np.testing.assert_array_equal(res.upper.u_star, upper.u_star)
    assert res.pf == lower.pf + upper.pf and res.reliability == 1.0 - res.pf
    assert res.beta == pytest.approx(-stats.norm.ppf(res.pf), rel=1e-12)
    np.testing.assert_array_equal(res.u_star, lower.u_star)  # the more probable tail
    assert res.n_calls == lower.n_calls + upper.n_calls
    assert res.iterations == lower.iterations + upper.iterations


def test_series_bounds_count_both_tails_of_an_interval(r_minus_s) -> None:
    ls, rv, _ = r_minus_s
    y = stats.norm(5.0, math.sqrt(2.0))
    res = form_series_bounds([IntervalEvent(ls, lower=3.0, upper=8.0)], rv)
    assert len(res.components) == 2 and res.correlation[0, 1] == pytest.approx(-1.0)
    # disjoint tails: the series bounds close on the sum
    exact = y.cdf(3.0) + y.sf(8.0)
    assert res.pf_lower_ditlevsen == pytest.approx(exact, rel=1e-9)
    assert res.pf_upper_ditlevsen == pytest.approx(exact, rel=1e-9)


def test_series_bounds_contain_exact_linear_system() -> None:
    # Four-branch system without curvature: failure iff |v1| >= 3 or |v2| >= 3.5.
    s2 = math.sqrt(2.0)
    comps = [
        LimitState(lambda x: 3.0 - (x[0] + x[1]) / s2, lambda x: -np.ones(2) / s2),
        LimitState(lambda x: 3.0 + (x[0] + x[1]) / s2, lambda x: np.ones(2) / s2),
        LimitState(lambda x: (x[0] - x[1]) + 7 / s2, lambda x: np.array([1.0, -1.0])),
        LimitState(lambda x: (x[1] - x[0]) + 7 / s2, lambda x: np.array([-1.0, 1.0])),
    ]
    rv = RandomVector((Normal(0, 1), Normal(0, 1)))
    exact = 1.0 - (1.0 - 2 * stats.norm.sf(3.0)) * (1.0 - 2 * stats.norm.sf(3.5))
    res = form_series_bounds(comps, rv)
    assert res.pf_lower_unimodal <= res.pf_lower_ditlevsen <= exact <= res.pf_upper_ditlevsen
    assert res.pf_upper_ditlevsen <= res.pf_upper_unimodal
    assert res.pf_upper_ditlevsen - res.pf_lower_ditlevsen < 1e-3 * exact
    np.testing.assert_allclose(np.diag(res.correlation), 1.0)
    assert res.correlation[0, 1] == pytest.approx(-1.0)
    assert res.correlation[0, 2] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tol": 0.0}, r"tol must be > 0, got tol=0\.0"),
        ({"max_iter": 0}, r"max_iter must be an integer >= 1, got max_iter=0"),
        ({"on_failure": "ignore"}, r"on_failure must be 'warn' or 'raise', got 'ignore'"),
        ({"u0": np.zeros(3)}, r"u0 must be finite of shape \(2,\)"),
        ({"u0": np.array([0.0, math.nan])}, r"u0 must be finite of shape \(2,\), got u0=array"),
        ({"gamma": 0.5}, r"need gamma > 1 and 0 < armijo < 1, got gamma=0\.5"),
    ],
)
def test_form_input_errors(r_minus_s, kwargs, match: str) -> None:
    with pytest.raises(InputError, match=match):
        form(r_minus_s.limit_state, r_minus_s.variables, **kwargs)


def test_line_search_converges_where_plain_hlrf_cycles() -> None:
    # Branch 1 of the four-branch system: beta = 3, curvature 0.4, beta * kappa = 1.2 > 1.
    branches, rv, _ = uc.four_branch_system()
    g1 = branches[0]
    u = np.array([2.0, 0.5])
    for _ in range(200):  # plain HL-RF: u <- (grad.u - g) / |grad|^2 grad
        grad = g1.gradient(u)
        u = (grad @ u - g1(u)) / (grad @ grad) * grad
    assert abs(g1(u)) > 0.1  # stuck on a 2-cycle off the surface
    res = form(g1, rv, u0=np.array([2.0, 0.5]))
    assert res.converged
    assert res.beta == pytest.approx(3.0, abs=1e-8)
    np.testing.assert_allclose(res.u_star, [3 / math.sqrt(2)] * 2, atol=1e-7)
