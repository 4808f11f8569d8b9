"""SORM: curvatures, Breitung / Hohenbichler-Rackwitz / Tvedt against exact values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from reliability import (
    ConvergenceError,
    InputError,
    IntervalEvent,
    LimitState,
    LogNormal,
    Normal,
    RandomVector,
    Uniform,
    form,
    main_curvatures,
    sorm,
    sorm_probabilities,
)
from reliability import usecases as uc


@pytest.fixture(scope="session")
def rp22_sorm(rp22):
    return sorm(rp22.limit_state, rp22.variables)


def _paraboloid_pf(beta: float, kappa: float) -> float:
    """Exact P(v1 >= beta + kappa v2^2 / 2) for iid standard normals (1-D quadrature)."""
    value, _ = integrate.quad(
        lambda v: stats.norm.pdf(v) * stats.norm.sf(beta + 0.5 * kappa * v * v),
        -np.inf,
        np.inf,
        epsabs=1e-15,
    )
    return value


def test_rp22_tvedt_close_to_reference(rp22, rp22_sorm) -> None:
    _, _, ref = rp22
    # Measured: Tvedt 4.1951e-3, i.e. -0.29 % from the reference 4.2073e-3.
    assert rp22_sorm.pf_tvedt == pytest.approx(4.2073e-3, rel=0.01)
    assert rp22_sorm.pf_tvedt == pytest.approx(ref["pf"], rel=0.01)
    assert rp22_sorm.pf_tvedt == pytest.approx(4.19512e-3, rel=1e-5)
    assert rp22_sorm.beta_tvedt == pytest.approx(-stats.norm.ppf(rp22_sorm.pf_tvedt))


def test_rp22_breitung_and_curvature_are_exact(rp22_sorm) -> None:
    np.testing.assert_allclose(rp22_sorm.curvatures, [0.4], rtol=1e-12)
    assert rp22_sorm.pf_breitung == pytest.approx(stats.norm.sf(2.5) / math.sqrt(2.0), rel=1e-10)
    psi = stats.norm.pdf(2.5) / stats.norm.sf(2.5)
    assert rp22_sorm.pf_hr == pytest.approx(
        stats.norm.sf(2.5) / math.sqrt(1 + 0.4 * psi), rel=1e-10
    )
    assert rp22_sorm.form.beta == pytest.approx(2.5, abs=1e-6)


def test_finite_difference_hessian_matches_analytic(rp22, rp22_sorm) -> None:
    fd = LimitState(rp22.limit_state.g_func)
    res = sorm(fd, rp22.variables)
    np.testing.assert_allclose(res.curvatures, rp22_sorm.curvatures, rtol=1e-5)
    assert res.pf_tvedt == pytest.approx(rp22_sorm.pf_tvedt, rel=1e-5)
    assert res.n_calls > 0 and rp22_sorm.n_calls == 0


def test_cubic_curvature_matches_openturns() -> None:
    # OpenTURNS 1.27 by hand: curvature 3.39925, Tvedt 3.940322237827e-3.
    ls, rv, _ = uc.cubic()
    res = sorm(ls, rv)
    np.testing.assert_allclose(res.curvatures, [3.39925], rtol=1e-5)
    assert res.pf_tvedt == pytest.approx(3.940322237827e-3, rel=1e-8)


def test_mixed_distributions_against_openturns() -> None:
    # OpenTURNS 1.27 by hand (SQP + SORM): Breitung 3.328001669e-2, HR 3.131530981e-2,
    # Tvedt 3.047790667e-2, curvatures (0.058463, 0.446268).
    rv = RandomVector((LogNormal(10.0, 2.0, "R"), Uniform(2.0, 6.0, "S"), Normal(1.0, 0.5, "T")))
    res = sorm(LimitState(lambda x: x[0] - x[1] * x[2]), rv)
    assert res.pf_breitung == pytest.approx(3.328001669e-2, rel=1e-5)
    assert res.pf_hr == pytest.approx(3.131530981e-2, rel=1e-5)
    assert res.pf_tvedt == pytest.approx(3.047790667e-2, rel=1e-5)
    np.testing.assert_allclose(res.curvatures, [0.058463, 0.446268], atol=1e-5)


@pytest.mark.parametrize("kappa", [-0.1, 0.1, 0.4, 1.0])
def test_formulas_against_exact_paraboloid(kappa: float) -> None:
    beta = 3.0
    exact = _paraboloid_pf(beta, kappa)
    breitung, hr, tvedt = sorm_probabilities(beta, np.array([kappa]))
    assert tvedt == pytest.approx(exact, rel=0.01)
    assert hr == pytest.approx(exact, rel=0.02)
    assert breitung == pytest.approx(exact, rel=0.06)
    assert abs(tvedt - exact) < abs(hr - exact) < abs(breitung - exact)


def test_negative_beta_uses_complement() -> None:
    rv = RandomVector((Normal(0, 1), Normal(0, 1)))
    # Failure domain v1 <= 1 + 0.1 v2^2 contains the origin; P = 1 - P(v1 > 1 + 0.1 v2^2).
    s2 = math.sqrt(2.0)
    ls = LimitState(lambda x: (x[0] + x[1]) / s2 - 1.0 - 0.05 * (x[0] - x[1]) ** 2)
    res = sorm(ls, rv)
    assert res.form.beta == pytest.approx(-1.0, abs=1e-7)
    exact = 1.0 - _paraboloid_pf(1.0, 0.2)
    assert res.pf_tvedt == pytest.approx(exact, rel=0.01)
    assert res.pf_breitung == pytest.approx(1.0 - stats.norm.sf(1.0) / math.sqrt(1.2), rel=1e-6)


def test_linear_limit_state_sorm_equals_form() -> None:
    ls, rv, ref = uc.r_minus_s()
    res = sorm(ls, rv)
    for pf in (res.pf_breitung, res.pf_hr, res.pf_tvedt):
        assert pf == pytest.approx(ref["pf"], rel=1e-10)


def test_invalid_asymptotic_formula_returns_nan_with_warning() -> None:
    with pytest.warns(RuntimeWarning, match=r"1 \+ c kappa_i <= 0"):
        breitung, _, tvedt = sorm_probabilities(3.0, np.array([-0.5]))
    assert math.isnan(breitung) and math.isnan(tvedt)


def test_sorm_requires_converged_form(rp22) -> None:
    ls, rv, _ = rp22
    with pytest.warns(UserWarning):
        bad = form(ls, rv, u0=np.array([3.0, -2.0]), max_iter=1)
    with pytest.raises(ConvergenceError, match=r"SORM needs a converged FORM design point"):
        sorm(ls, rv, form_result=bad)


def test_interval_event_sums_the_tails(rp22, rp22_sorm) -> None:
    # RP22's published tail g <= 0 with an upper bound g >= 3.5 (FORM beta 1, curvature
    # -0.4: 1 + (beta + 1) kappa = 0.2 > 0, all three formulas hold): the interval SORM is
    # the sum of the one-sided SORM of g (the old path, published pf 4.2073e-3) and of
    # 3.5 - g, bit for bit
    ls, rv, ref = rp22
    event = IntervalEvent(ls, lower=0.0, upper=3.5)
    res = sorm(event, rv)
    upper = sorm(ls.affine(3.5, -1.0), rv)
    assert res.tail("lower").pf_tvedt == rp22_sorm.pf_tvedt
    assert rp22_sorm.pf_tvedt == pytest.approx(ref["pf"], rel=0.01)
    assert res.tail("upper").pf_tvedt == upper.pf_tvedt
    np.testing.assert_allclose(upper.curvatures, [-0.4], rtol=1e-6)
    for key in ("pf_breitung", "pf_hr", "pf_tvedt"):
        assert getattr(res, key) == getattr(rp22_sorm, key) + getattr(upper, key), key
    assert res.beta_tvedt == pytest.approx(-stats.norm.ppf(res.pf_tvedt), rel=1e-12)
    assert res.form.side == "interval" and len(res.tails) == 2
    dominant = max((rp22_sorm, upper), key=lambda r: r.form.pf)
    np.testing.assert_array_equal(res.curvatures, dominant.curvatures)
    # the FORM result of the interval is accepted, a one-tail one is not
    again = sorm(event, rv, form_result=form(event, rv))
    assert again.pf_tvedt == res.pf_tvedt
    with pytest.raises(InputError, match=r"form_result has the tails \('lower',\), the event"):
        sorm(event, rv, form_result=rp22_sorm.form)


def test_linear_interval_is_exact() -> None:
    # R - S in (0, 10): both tails at the published beta = 5/sqrt(2), pf = 2 x 2.0348e-4
    ls, rv, ref = uc.r_minus_s()
    res = sorm(IntervalEvent(ls, lower=0.0, upper=10.0), rv)
    assert res.pf_tvedt == pytest.approx(2.0 * ref["pf"], rel=1e-9)
    assert res.pf_tvedt == pytest.approx(2 * 2.0348e-4, rel=1e-4)
    assert res.pf_breitung == pytest.approx(res.form.pf, rel=1e-9)


def test_sorm_input_errors(rp22) -> None:
    with pytest.raises(InputError, match=r"hessian_step must be > 0, got hessian_step=-1"):
        sorm(rp22.limit_state, rp22.variables, hessian_step=-1.0)
    with pytest.raises(InputError, match=r"the gradient is zero"):
        main_curvatures(np.eye(2), np.zeros(2))


def test_form_options_are_passed_through(rp22) -> None:
    ls, rv, _ = rp22
    with pytest.warns(UserWarning, match="did not converge"):
        with pytest.raises(ConvergenceError, match=r"after 1 iterations"):
            sorm(ls, rv, form_options={"u0": np.array([3.0, -2.0]), "max_iter": 1})
