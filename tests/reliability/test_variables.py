"""Marginal distributions, the isoprobabilistic transform and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from reliability import InputError, LogNormal, Normal, RandomVector, Uniform, as_generator
from tests.fd import central_columns

DISTRIBUTIONS = {
    "normal": (Normal(3.0, 0.5, "n"), stats.norm(3.0, 0.5)),
    # ln X ~ N(mu, s^2) with s^2 = ln(1 + 0.2^2), mu = ln(10) - s^2/2.
    "lognormal": (
        LogNormal(10.0, 2.0, "ln"),
        stats.lognorm(
            s=math.sqrt(math.log(1.04)), scale=math.exp(math.log(10.0) - 0.5 * math.log(1.04))
        ),
    ),
    "uniform": (Uniform(-1.0, 3.0, "un"), stats.uniform(-1.0, 4.0)),
}
U_GRID = np.linspace(-4.0, 4.0, 17)


@pytest.fixture(params=sorted(DISTRIBUTIONS))
def dist(request: pytest.FixtureRequest):
    return DISTRIBUTIONS[request.param]


def test_moments_match_scipy(dist) -> None:
    var, ref = dist
    assert var.mean == pytest.approx(ref.mean(), rel=1e-12)
    assert var.std == pytest.approx(ref.std(), rel=1e-12)


def test_pdf_cdf_ppf_match_scipy(dist) -> None:
    var, ref = dist
    x = ref.ppf(np.linspace(0.001, 0.999, 41))
    np.testing.assert_allclose(var.pdf(x), ref.pdf(x), rtol=1e-12)
    np.testing.assert_allclose(var.cdf(x), ref.cdf(x), rtol=1e-12)
    q = np.linspace(0.001, 0.999, 41)
    np.testing.assert_allclose(var.ppf(q), ref.ppf(q), rtol=1e-12)


def test_transform_round_trip_and_consistency(dist) -> None:
    var, ref = dist
    x = var.x_from_u(U_GRID)
    np.testing.assert_allclose(var.u_from_x(x), U_GRID, atol=1e-9)
    # x = F^-1(Phi(u)) computed independently with scipy.
    np.testing.assert_allclose(x, ref.ppf(stats.norm.cdf(U_GRID)), rtol=1e-9)


def test_jacobian_and_second_derivative_vs_finite_differences(dist) -> None:
    var, _ = dist
    h = 1e-5
    fd1 = (var.x_from_u(U_GRID + h) - var.x_from_u(U_GRID - h)) / (2 * h)
    np.testing.assert_allclose(var.dx_du(U_GRID), fd1, rtol=1e-7, atol=1e-12)
    h2 = 1e-4
    fd2 = (var.dx_du(U_GRID + h2) - var.dx_du(U_GRID - h2)) / (2 * h2)
    np.testing.assert_allclose(var.d2x_du2(U_GRID), fd2, rtol=1e-6, atol=1e-10)


def test_lognormal_from_log_params_round_trip() -> None:
    ln = LogNormal.from_log_params(1.2, 0.3, name="y")
    assert ln.mu_log == pytest.approx(1.2, rel=1e-13)
    assert ln.sigma_log == pytest.approx(0.3, rel=1e-13)
    assert ln.mean == pytest.approx(math.exp(1.2 + 0.045), rel=1e-13)
    assert ln.name == "y"


def test_random_vector_transform_jacobian_and_names() -> None:
    rv = RandomVector(tuple(v for v, _ in DISTRIBUTIONS.values()))
    assert rv.names == ("n", "ln", "un")
    assert rv.dim == 3 == len(rv)
    u = np.array([[0.3, -1.2, 2.0], [-2.5, 0.0, -0.7]])
    x = rv.to_x(u)
    np.testing.assert_allclose(rv.to_u(x), u, atol=1e-10)
    np.testing.assert_allclose(rv.to_x(u[0]), x[0])
    h = 1e-6
    jac = rv.jacobian_x_u(u[0])
    fd = central_columns(rv.to_x, u[0], h)
    np.testing.assert_allclose(np.diag(jac), fd, rtol=1e-6, atol=1e-9)  # diagonal Jacobian
    np.testing.assert_allclose(rv.mean, [3.0, 10.0, 1.0])
    np.testing.assert_allclose(rv.std, [0.5, 2.0, 4.0 / math.sqrt(12.0)])
    assert rv.as_dict([1, 2, 3]) == {"n": 1.0, "ln": 2.0, "un": 3.0}
    assert rv.index("un") == 2


def test_default_names_and_from_dict() -> None:
    rv = RandomVector((Normal(0, 1), Normal(0, 1)))
    assert rv.names == ("x1", "x2")
    rv2 = RandomVector.from_dict({"a": Normal(0, 1), "b": Uniform(0, 1)})
    assert rv2.names == ("a", "b")
    rv3 = RandomVector((Normal(0, 1, "p"),), names=("q",))
    assert rv3.names == ("q",)


def test_sample_moments_and_reproducibility() -> None:
    rv = RandomVector(tuple(v for v, _ in DISTRIBUTIONS.values()))
    a = rv.sample(200_000, 42)
    np.testing.assert_array_equal(a, rv.sample(200_000, np.random.default_rng(42)))
    assert not np.array_equal(a[:10], rv.sample(10, 43))
    assert a.shape == (200_000, 3)
    np.testing.assert_allclose(a.mean(axis=0), rv.mean, rtol=0.01)
    np.testing.assert_allclose(a.std(axis=0), rv.std, rtol=0.01)
    assert rv.sample(0, 1).shape == (0, 3)


def test_as_generator() -> None:
    gen = np.random.default_rng(1)
    assert as_generator(gen) is gen
    assert as_generator(5).random() == np.random.default_rng(5).random()
    with pytest.raises(InputError, match=r"rng must be .*got rng=None"):
        as_generator(None)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"got rng=True"):
        as_generator(True)


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Normal(1.0, -2.0, "E"), r"Normal 'E': std must be > 0, got std=-2\.0"),
        (lambda: Normal(1.0, 0.0, "E"), r"Normal 'E': std must be > 0, got std=0\.0"),
        (lambda: Normal(math.nan, 1.0, "E"), r"Normal 'E': mean must be finite, got mean=nan"),
        (lambda: Normal(1.0, math.inf, "E"), r"Normal 'E': std must be finite, got std=inf"),
        (lambda: Normal("a", 1.0, "E"), r"Normal 'E': mean must be a real number, got mean='a'"),
        (lambda: LogNormal(-1.0, 1.0, "k"), r"LogNormal 'k': mean must be > 0, got mean=-1\.0"),
        (lambda: LogNormal(1.0, -0.1, "k"), r"LogNormal 'k': std must be > 0, got std=-0\.1"),
        (lambda: LogNormal(1.0, math.nan, "k"), r"LogNormal 'k': std must be finite, got std=nan"),
        (
            lambda: LogNormal.from_log_params(0.0, 0.0, "k"),
            r"LogNormal 'k': sigma_log must be > 0, got sigma_log=0\.0",
        ),
        (
            lambda: LogNormal.from_log_params(math.nan, 1.0, "k"),
            r"LogNormal 'k': mu_log must be finite, got mu_log=nan",
        ),
        (
            lambda: Uniform(2.0, 2.0, "t"),
            r"Uniform 't': low must be < high, got low=2\.0, high=2\.0",
        ),
        (
            lambda: Uniform(3.0, 1.0, "t"),
            r"Uniform 't': low must be < high, got low=3\.0, high=1\.0",
        ),
        (lambda: Uniform(math.nan, 1.0, "t"), r"Uniform 't': low must be finite, got low=nan"),
        (lambda: Normal(0.0, -1.0), r"^Normal: std must be > 0, got std=-1\.0"),
    ],
)
def test_variable_input_errors(factory, match: str) -> None:
    with pytest.raises(InputError, match=match):
        factory()


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: RandomVector(()), r"needs at least one variable"),
        (lambda: RandomVector((Normal(0, 1), 3.0)), r"variable 1 must be .*got 3\.0"),
        (
            lambda: RandomVector((Normal(0, 1, "a"), Normal(0, 1, "a"))),
            r"duplicated variable names \['a'\]",
        ),
        (
            lambda: RandomVector((Normal(0, 1),), names=("a", "b")),
            r"got 2 names for 1 variables: names=\('a', 'b'\)",
        ),
        (lambda: RandomVector((Normal(0, 1),)).to_x(np.zeros(3)), r"u must have shape \(1,\)"),
        (lambda: RandomVector((Normal(0, 1),)).to_u(np.zeros((2, 2))), r"got shape \(2, 2\)"),
        (lambda: RandomVector((Normal(0, 1),)).sample(-1, 0), r"n must be an integer >= 0"),
        (lambda: RandomVector((Normal(0, 1),)).index("zz"), r"no variable named 'zz'"),
    ],
)
def test_random_vector_input_errors(factory, match: str) -> None:
    with pytest.raises(InputError, match=match):
        factory()


def test_variables_are_frozen() -> None:
    var = Normal(0.0, 1.0)
    with pytest.raises(AttributeError):
        var.std = 2.0  # type: ignore[misc]
