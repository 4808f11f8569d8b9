"""Distributions, random blocks and the Gaussian copula against closed forms and scipy.stats."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats
from scipy.special import ndtr, ndtri

from reliability import (
    GaussianCopula,
    InputError,
    LimitState,
    LogNormal,
    Normal,
    RandomVector,
    RayleighVector,
    TruncatedNormal,
    Uniform,
    UniformBall,
    form,
    importance_sampling,
    monte_carlo,
    mvfo,
    sorm,
)
from tests.fd import central_columns

TRUNCATED = {
    "two-sided": (TruncatedNormal(1.0, 0.5, 0.2, 1.6), stats.truncnorm(-1.6, 1.2, 1.0, 0.5)),
    "below": (TruncatedNormal(10.0, 2.0, low=9.0), stats.truncnorm(-0.5, np.inf, 10.0, 2.0)),
    "above": (TruncatedNormal(0.0, 1.0, high=-2.5), stats.truncnorm(-np.inf, -2.5, 0.0, 1.0)),
    "upper tail": (TruncatedNormal(0.0, 1.0, 3.0, 4.0), stats.truncnorm(3.0, 4.0)),
}
MARGINALS = {
    **TRUNCATED,
    "lognormal": (
        LogNormal(20.0, 3.0),
        stats.lognorm(
            s=math.sqrt(math.log1p(0.15**2)),
            scale=20.0 / math.sqrt(1 + 0.15**2),
        ),
    ),
    "uniform": (Uniform(-1.0, 3.0), stats.uniform(-1.0, 4.0)),
}


@pytest.mark.parametrize("key", MARGINALS)
def test_marginal_against_scipy(key: str) -> None:
    var, ref = MARGINALS[key]
    assert var.mean == pytest.approx(ref.mean(), rel=1e-12, abs=1e-12)
    assert var.std == pytest.approx(ref.std(), rel=1e-10)
    q = np.array([1e-9, 1e-4, 0.1, 0.5, 0.9, 1 - 1e-4])
    x = ref.ppf(q)
    np.testing.assert_allclose(var.ppf(q), x, rtol=1e-9)
    np.testing.assert_allclose(var.cdf(x), q, rtol=1e-7, atol=1e-13)  # x is rounded
    np.testing.assert_allclose(var.pdf(x), ref.pdf(x), rtol=1e-9)
    u = ndtri(q)
    np.testing.assert_allclose(var.x_from_u(u), x, rtol=1e-9)
    np.testing.assert_allclose(var.u_from_x(x), u, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("key", TRUNCATED)
def test_truncated_normal_transform_derivatives(key: str) -> None:
    var, _ = TRUNCATED[key]
    u = np.linspace(-4.0, 4.0, 17)
    h = 1e-5
    fd1 = (var.x_from_u(u + h) - var.x_from_u(u - h)) / (2 * h)
    np.testing.assert_allclose(var.dx_du(u), fd1, rtol=1e-6, atol=1e-12)
    fd2 = (var.dx_du(u + h) - var.dx_du(u - h)) / (2 * h)
    np.testing.assert_allclose(var.d2x_du2(u), fd2, rtol=1e-5, atol=1e-10)
    # far tails stay inside the bounds and monotone
    x = var.x_from_u(np.array([-30.0, -8.0, 8.0, 30.0]))
    assert np.all(np.diff(x) >= 0) and x[0] >= var.low and x[-1] <= var.high


def test_truncated_normal_moments_closed_form() -> None:
    # One-sided at the mean: half-normal, mean = mu + sigma sqrt(2/pi), var = sigma^2 (1 - 2/pi)
    var = TruncatedNormal(5.0, 2.0, low=5.0)
    assert var.mean == pytest.approx(5.0 + 2.0 * math.sqrt(2 / math.pi), rel=1e-14)
    assert var.std == pytest.approx(2.0 * math.sqrt(1 - 2 / math.pi), rel=1e-14)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: TruncatedNormal(0, 1, 1.0, 0.0), r"TruncatedNormal: low must be < high"),
        (lambda: TruncatedNormal(0, 0.0, 0.0, 1.0), r"sigma must be > 0, got 0\.0"),
        (lambda: TruncatedNormal(0, 1), r"at least one bound must be finite"),
        (lambda: TruncatedNormal(0, 1, 60.0, 70.0), r"holds no probability"),
        (lambda: UniformBall(-1.0), r"UniformBall: radius must be > 0"),
        (lambda: UniformBall(1.0, 2, (0.0,)), r"center must be 2 finite values"),
        (lambda: RayleighVector(1.0, 0), r"RayleighVector: dim must be >= 1"),
    ],
)
def test_distribution_errors(build, match: str) -> None:
    with pytest.raises(InputError, match=match):
        build()


@pytest.mark.parametrize("dim", [1, 2, 3, 5])
def test_uniform_ball(dim: int) -> None:
    ball = UniformBall(2.0, dim, center=tuple(range(dim)))
    rng = np.random.default_rng(1)
    w = rng.standard_normal((20000, dim))
    x = ball.x_from_w(w)
    r = np.linalg.norm(x - ball.mean, axis=1)
    assert r.max() <= 2.0
    # radius CDF r^d exactly: |w| at chi_d quantile q maps to radius 2 q^(1/d)
    t = np.linalg.norm(w, axis=1)
    q = stats.chi(dim).cdf(t)
    np.testing.assert_allclose(r, 2.0 * q ** (1.0 / dim), rtol=1e-10)
    np.testing.assert_allclose(ball.w_from_x(x), w, atol=1e-8)
    np.testing.assert_allclose(ball.covariance, 4.0 / (dim + 2) * np.eye(dim))
    np.testing.assert_allclose(np.cov(x.T).reshape(dim, dim), ball.covariance, atol=0.04)
    for point in (w[0], w[1], np.full(dim, 1e-3)):
        np.testing.assert_allclose(
            ball.jacobian(point), central_columns(ball.x_from_w, point, 1e-6), rtol=1e-6, atol=1e-8
        )
    assert np.all(np.isinf(ball.w_from_x(np.array([ball.mean + 2.5]))))


def test_rayleigh_vector() -> None:
    rng = np.random.default_rng(2)
    w2 = rng.standard_normal((1000, 2))
    ray2 = RayleighVector(0.3, 2, center=(1.0, -1.0))
    # In 2-D: exactly independent normal components of std sigma
    np.testing.assert_allclose(ray2.x_from_w(w2), np.array([1.0, -1.0]) + 0.3 * w2, atol=1e-12)
    np.testing.assert_allclose(ray2.std, [0.3, 0.3])
    ray3 = RayleighVector(0.3, 3)
    w3 = rng.standard_normal((1000, 3))
    x3 = ray3.x_from_w(w3)
    q = stats.chi(3).cdf(np.linalg.norm(w3, axis=1))
    np.testing.assert_allclose(
        np.linalg.norm(x3, axis=1), stats.rayleigh(scale=0.3).ppf(q), rtol=1e-8
    )
    np.testing.assert_allclose(ray3.w_from_x(x3), w3, atol=1e-8)
    np.testing.assert_allclose(
        ray3.jacobian(w3[0]), central_columns(ray3.x_from_w, w3[0], 1e-6), rtol=1e-6
    )
    np.testing.assert_allclose(ray3.covariance, 2 * 0.09 / 3 * np.eye(3))


def test_random_vector_with_block_and_copula() -> None:
    ball = UniformBall(0.5, 3, name="gap")
    rv = RandomVector(
        (LogNormal(10.0, 1.0, "k"), ball, TruncatedNormal(0.0, 1.0, -2.0, 3.0, "t")),
        copula=GaussianCopula.from_pairs(
            ("k", "gap[1]", "gap[2]", "gap[3]", "t"), {("k", "t"): 0.6}
        ),
    )
    assert rv.names == ("k", "gap[1]", "gap[2]", "gap[3]", "t")
    assert rv.dim == len(rv) == 5 and not rv.is_componentwise
    u = np.random.default_rng(3).standard_normal((4, 5))
    np.testing.assert_allclose(rv.to_u(rv.to_x(u)), u, atol=1e-9)
    np.testing.assert_allclose(
        rv.jacobian(u[0]), central_columns(rv.to_x, u[0], 1e-6), rtol=1e-6, atol=1e-9
    )
    grad = np.arange(1.0, 6.0)
    np.testing.assert_allclose(rv.gradient_to_u(u[0], grad), rv.jacobian(u[0]).T @ grad)
    with pytest.raises(InputError, match=r"needs independent scalar variables; use .*jacobian"):
        rv.jacobian_x_u(u[0])
    x = rv.sample(20000, 4)
    assert np.all(np.linalg.norm(x[:, 1:4], axis=1) <= 0.5)
    cov = rv.covariance
    np.testing.assert_allclose(np.cov(x.T), cov, atol=0.02, rtol=0.05)
    with pytest.raises(InputError, match=r"only couple scalar variables.*'gap\[1\]'"):
        coupled = np.eye(4)
        coupled[0, 1] = coupled[1, 0] = 0.3
        RandomVector((Normal(0, 1, "a"), ball), copula=coupled)


def test_copula_validation_messages() -> None:
    names = ("a", "b", "c")
    with pytest.raises(InputError, match=r"^correlation of 'a' and 'b' must be in \(-1, 1\)"):
        GaussianCopula(np.array([[1, 1.2, 0], [1.2, 1, 0], [0, 0, 1.0]]), names)
    with pytest.raises(InputError, match=r"not symmetric: 'b'/'a' is 0.5 but 'a'/'b' is 0.4"):
        GaussianCopula(np.array([[1, 0.4, 0], [0.5, 1, 0], [0, 0, 1.0]]), names)
    bad = np.array([[1, 0.9, 0.9], [0.9, 1, -0.9], [0.9, -0.9, 1.0]])
    with pytest.raises(InputError, match=r"not positive definite: 'a' and 'c' \(rho=0.9\)"):
        GaussianCopula(bad, names)
    with pytest.raises(InputError, match=r"correlation pair \('a', 'z'\): no variable named 'z'"):
        GaussianCopula.from_pairs(names, {("a", "z"): 0.1})
    with pytest.raises(InputError, match=r"group 'batch': rho must be in \[0, 1\), got 1.5"):
        GaussianCopula.from_groups(names, {"batch": (("a", "b"), 1.5)})
    with pytest.raises(InputError, match=r"correlation of 'a' and 'b' must be in \(-1, 1\)"):
        GaussianCopula.from_groups(names, {"g1": (("a", "b"), 0.6), "g2": (("a", "b"), 0.5)})
    g = GaussianCopula.from_groups(
        names, {"same fixture": (("a", "b"), 0.5), "same batch": (("b", "c"), 0.2)}
    )
    np.testing.assert_array_equal(g.correlation, [[1, 0.5, 0], [0.5, 1, 0.2], [0, 0.2, 1]])
    np.testing.assert_allclose(g.cholesky @ g.cholesky.T, g.correlation)
    assert "\n" not in str(pytest.raises(InputError, GaussianCopula, bad, names).value)


def test_nataf_covariance_of_lognormals_closed_form() -> None:
    # Corr(X1, X2) = (exp(rho s1 s2) - 1) / sqrt((exp(s1^2) - 1)(exp(s2^2) - 1))
    a, b, rho = LogNormal(1.0, 0.5), LogNormal(2.0, 0.8), 0.7
    rv = RandomVector((a, b), copula=[[1, rho], [rho, 1]])
    s1, s2 = a.sigma_log, b.sigma_log
    exact = math.expm1(rho * s1 * s2) / math.sqrt(math.expm1(s1**2) * math.expm1(s2**2))
    assert rv.correlation[0, 1] == pytest.approx(exact, rel=1e-9)
    rv_n = RandomVector((Normal(0, 2), Normal(1, 3)), copula=[[1, -0.3], [-0.3, 1]])
    np.testing.assert_allclose(rv_n.covariance, [[4, -1.8], [-1.8, 9]])


CORRELATED_NORMAL = RandomVector(
    (Normal(5.0, 1.0, "a"), Normal(2.0, 0.5, "b"), Normal(1.0, 0.8, "c")),
    copula=GaussianCopula.from_pairs(("a", "b", "c"), {("a", "b"): 0.6, ("b", "c"): -0.4}),
)
COEF = np.array([1.0, -2.0, 1.5])


def _linear() -> LimitState:
    return LimitState(
        lambda x: float(COEF @ x) - 1.0,
        lambda x: COEF.copy(),
        g_batch=lambda X: X @ COEF - 1.0,
    )


def _beta_linear() -> float:
    cov = CORRELATED_NORMAL.covariance
    return float((COEF @ CORRELATED_NORMAL.mean - 1.0) / math.sqrt(COEF @ cov @ COEF))


def test_correlated_linear_normal_closed_form() -> None:
    beta = _beta_linear()
    res = mvfo(_linear(), CORRELATED_NORMAL)
    assert res.beta == pytest.approx(beta, rel=1e-12)
    assert float(np.sum(res.importance)) == pytest.approx(1.0)
    fr = form(_linear(), CORRELATED_NORMAL)
    assert fr.converged and fr.beta == pytest.approx(beta, rel=1e-9)
    np.testing.assert_allclose(fr.alpha, res.alpha, atol=1e-9)
    assert _linear()(fr.x_star) == pytest.approx(0.0, abs=1e-9)
    sr = sorm(_linear(), CORRELATED_NORMAL, form_result=fr)
    assert sr.pf_breitung == pytest.approx(fr.pf, rel=1e-5)
    pf = float(ndtr(-beta))
    mc = monte_carlo(_linear(), CORRELATED_NORMAL, rng=5, target_cov=0.02)
    assert mc.ci_low <= pf <= mc.ci_high
    is_ = importance_sampling(_linear(), CORRELATED_NORMAL, rng=6, target_cov=0.01)
    assert is_.ci_low <= pf <= is_.ci_high
    # the independent vector gives another answer: the copula is really used
    assert mvfo(_linear(), CORRELATED_NORMAL.with_copula(None)).beta != pytest.approx(beta, 1e-3)


RHO = 0.5
LOGNORMALS = RandomVector(
    (LogNormal(10.0, 2.0, "R"), LogNormal(5.0, 1.5, "S")), copula=[[1, RHO], [RHO, 1]]
)


def test_correlated_lognormal_ratio_exact() -> None:
    # g = R - S fails iff ln R - ln S <= 0, a hyperplane in the correlated normal scores:
    # beta = (mu_lR - mu_lS) / sqrt(sR^2 + sS^2 - 2 rho sR sS) exactly, and FORM is exact.
    r, s = LOGNORMALS.variables
    beta = (r.mu_log - s.mu_log) / math.sqrt(
        r.sigma_log**2 + s.sigma_log**2 - 2 * RHO * r.sigma_log * s.sigma_log
    )
    ls = LimitState(lambda x: x[0] - x[1], lambda x: np.array([1.0, -1.0]))
    assert form(ls, LOGNORMALS).beta == pytest.approx(beta, rel=1e-8)


def test_correlated_lognormal_sum_against_quadrature() -> None:
    # pf = P(R + S <= c) by 1-D quadrature over the normal score w1 of R,
    # with w2 | w1 ~ N(rho w1, 1 - rho^2)
    c = 11.0
    r, s = LOGNORMALS.variables

    def integrand(w1: float) -> float:
        rest = c - float(r.x_from_u(w1))
        if rest <= 0.0:
            return 0.0
        w2 = float(s.u_from_x(rest))
        return stats.norm.pdf(w1) * float(ndtr((w2 - RHO * w1) / math.sqrt(1 - RHO**2)))

    pf, _ = integrate.quad(integrand, -12, 12, epsabs=1e-14, limit=200)
    ls = LimitState(
        lambda x: x[0] + x[1] - c,
        lambda x: np.ones(2),
        g_batch=lambda X: X.sum(axis=1) - c,
        hessian=lambda x: np.zeros((2, 2)),
    )
    fr = form(ls, LOGNORMALS)
    sr = sorm(ls, LOGNORMALS, form_result=fr)
    assert fr.pf == pytest.approx(pf, rel=0.25)  # first order only
    assert sr.pf_tvedt == pytest.approx(pf, rel=0.03)
    assert abs(sr.pf_tvedt - pf) < abs(fr.pf - pf)
    mc = monte_carlo(ls, LOGNORMALS, rng=7, target_cov=0.02)
    assert mc.ci_low <= pf <= mc.ci_high
    is_ = importance_sampling(ls, LOGNORMALS, rng=8, design_point_u=fr.u_star, target_cov=0.01)
    assert is_.ci_low <= pf <= is_.ci_high
    # MVFO uses the Nataf covariance: first-order std of R + S
    cov = LOGNORMALS.covariance
    assert mvfo(ls, LOGNORMALS).std == pytest.approx(math.sqrt(cov.sum()), rel=1e-12)


def test_clearance_ball_through_form_and_sampling() -> None:
    # 2-D clearance disk of radius 0.5: P(x1 >= c) is the circular segment
    # (R^2 acos(c/R) - c sqrt(R^2 - c^2)) / (pi R^2)
    radius, c = 0.5, 0.35
    rv = RandomVector((UniformBall(radius, 2, name="gap"), Normal(0.0, 1.0, "z")))
    exact = (radius**2 * math.acos(c / radius) - c * math.sqrt(radius**2 - c**2)) / (
        math.pi * radius**2
    )
    ls = LimitState(
        lambda x: c - x[0], lambda x: np.array([-1.0, 0.0, 0.0]), g_batch=lambda X: c - X[:, 0]
    )
    mc = monte_carlo(ls, rv, rng=9, target_cov=0.01)
    assert mc.ci_low <= exact <= mc.ci_high
    fr = form(ls, rv, on_failure="raise")
    assert fr.x_star[0] == pytest.approx(c, abs=1e-9) and abs(fr.x_star[1]) < 1e-6
    # the plane x1 = c is curved in u-space: FORM is off by ~30 %, SORM (Tvedt) by < 2 %
    assert fr.pf == pytest.approx(exact, rel=0.4)
    sr = sorm(ls, rv, form_result=fr)
    assert sr.pf_tvedt == pytest.approx(exact, rel=0.02)
    is_ = importance_sampling(ls, rv, rng=10, design_point_u=fr.u_star, target_cov=0.01)
    assert is_.ci_low <= exact <= is_.ci_high
    assert mvfo(ls, rv).std == pytest.approx(radius / 2.0)  # sqrt(r^2 / (d + 2))


def test_mvfo_arrays_with_correlation() -> None:
    from reliability import IntervalEvent, mvfo_from_gradient

    cov = CORRELATED_NORMAL.covariance
    R, std = CORRELATED_NORMAL.correlation, CORRELATED_NORMAL.std
    grads = np.array([COEF, [0.5, 1.0, -1.0], [0.0, 0.0, 2.0]])
    means = np.array([1.0, -0.5, 2.0])
    res = mvfo_from_gradient(means, grads, std, correlation=R)
    for k in range(3):
        single = mvfo_from_gradient(means[k], grads[k], std, correlation=R)
        assert res.beta[k] == pytest.approx(single.beta, rel=1e-14)
        assert res.std[k] == pytest.approx(math.sqrt(grads[k] @ cov @ grads[k]), rel=1e-12)
        np.testing.assert_allclose(np.sum(res.importance[k]), 1.0)
        assert np.linalg.norm(res.alpha[k]) == pytest.approx(1.0)
    y = LimitState(lambda x: float(COEF @ x), lambda x: COEF.copy())
    two = mvfo(IntervalEvent(y, lower=-2.0, upper=3.0), CORRELATED_NORMAL)
    s = math.sqrt(COEF @ cov @ COEF)
    m = float(COEF @ CORRELATED_NORMAL.mean)
    assert two.pf == pytest.approx(float(ndtr((-2.0 - m) / s) + ndtr((m - 3.0) / s)), rel=1e-12)
    with pytest.raises(InputError, match=r"correlation has shape \(2, 2\), expected \(3, 3\)"):
        mvfo_from_gradient(1.0, COEF, std, correlation=np.eye(2))
