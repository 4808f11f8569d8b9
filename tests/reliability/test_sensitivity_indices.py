"""Sobol indices (Saltelli 2010 first order, Jansen total) against closed forms."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from reliability import (
    GaussianCopula,
    InputError,
    LimitStateError,
    Normal,
    RandomVector,
    Uniform,
    UniformBall,
    sobol_indices,
)

A, B = 7.0, 0.1
ISHIGAMI = RandomVector(tuple(Uniform(-math.pi, math.pi, f"x{i + 1}") for i in range(3)))


def ishigami(X: np.ndarray) -> np.ndarray:
    return np.sin(X[:, 0]) + A * np.sin(X[:, 1]) ** 2 + B * X[:, 2] ** 4 * np.sin(X[:, 0])


def _ishigami_exact() -> tuple[np.ndarray, np.ndarray]:
    pi4 = math.pi**4
    v1 = 0.5 * (1 + B * pi4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_ishigami_closed_form_values() -> None:
    first, total = _ishigami_exact()
    np.testing.assert_allclose(first, [0.3139, 0.4424, 0.0], atol=5e-5)
    np.testing.assert_allclose(total, [0.5576, 0.4424, 0.2437], atol=5e-5)


@pytest.mark.parametrize(("design", "n", "tol"), [("mc", 20000, 0.03), ("sobol", 2**14, 0.012)])
def test_ishigami_indices(design: str, n: int, tol: float) -> None:
    first, total = _ishigami_exact()
    res = sobol_indices(ishigami, ISHIGAMI, n=n, rng=1, design=design, n_bootstrap=100)
    np.testing.assert_allclose(res.first[0], first, atol=tol)
    np.testing.assert_allclose(res.total[0], total, atol=tol)
    assert res.groups == ("x1", "x2", "x3") and res.n_evaluations == 5 * n
    assert np.all(res.first_low <= res.first) and np.all(res.first <= res.first_high)
    assert res.total_dict()["x3"] == pytest.approx(float(res.total[0, 2]))


def test_ishigami_bootstrap_interval_coverage() -> None:
    # 20 independent runs of n = 2000: each 90 % interval must cover the exact index in most
    # runs (>= 14/20 has probability > 0.98 for a true coverage of 0.9).
    first, total = _ishigami_exact()
    hits_f = np.zeros(3)
    hits_t = np.zeros(3)
    for seed in range(20):
        r = sobol_indices(ishigami, ISHIGAMI, n=2000, rng=seed, n_bootstrap=100, confidence=0.9)
        hits_f += (r.first_low[0] <= first) & (first <= r.first_high[0])
        hits_t += (r.total_low[0] <= total) & (total <= r.total_high[0])
    assert np.all(hits_f >= 14) and np.all(hits_t >= 14), (hits_f, hits_t)


def test_linear_model_closed_form_with_two_outputs() -> None:
    coef = np.array([1.0, -2.0, 0.5, 3.0])
    rv = RandomVector(
        (Normal(1.0, 1.0, "a"), Normal(0.0, 0.5, "b"), Uniform(0.0, 2.0, "c"), Normal(2, 0.1, "d"))
    )
    share = coef**2 * rv.std**2 / np.sum(coef**2 * rv.std**2)

    def model(X: np.ndarray) -> np.ndarray:
        return np.column_stack([X @ coef, X[:, 0]])

    res = sobol_indices(model, rv, n=2**13, rng=2, design="sobol", outputs=("y", "a_only"))
    np.testing.assert_allclose(res.first[0], share, atol=0.01)
    np.testing.assert_allclose(res.total[0], share, atol=0.01)
    np.testing.assert_allclose(res.first[1], [1, 0, 0, 0], atol=0.01)
    np.testing.assert_array_equal(res.total[1, 1:], 0.0)  # f(AB_i) = f(A) exactly
    assert res.first_dict("a_only")["a"] == pytest.approx(1.0, abs=0.01)
    assert res.variance[0] == pytest.approx(np.sum(coef**2 * rv.std**2), rel=0.02)


def test_groups_with_in_group_correlation_and_blocks() -> None:
    # Y = x1 + x2 + x3 + |ball|^2-free linear part: groups {x1, x2} correlated (rho) and {x3};
    # S_group = (s1^2 + s2^2 + 2 rho s1 s2) / Var(Y) for the linear model.
    rho = 0.6
    ball = UniformBall(0.5, 2, name="gap")
    names = ("x1", "x2", "x3", "gap[1]", "gap[2]")
    rv = RandomVector(
        (Normal(0, 1.0, "x1"), Normal(0, 2.0, "x2"), Normal(0, 1.5, "x3"), ball),
        copula=GaussianCopula.from_pairs(names, {("x1", "x2"): rho}),
    )

    def model(X: np.ndarray) -> np.ndarray:
        return X[:, 0] + X[:, 1] + X[:, 2] + 4.0 * X[:, 3]

    v12 = 1.0 + 4.0 + 2 * rho * 2.0
    v3 = 1.5**2
    vg = 16.0 * 0.25 / 4.0  # Var of 4 x, x one coordinate of a 2-D ball: r^2 / (d + 2)
    total = v12 + v3 + vg
    res = sobol_indices(
        model, rv, n=2**13, rng=3, design="sobol", groups={"fixture": ("x1", "x2"), "x3": ("x3",)}
    )
    np.testing.assert_allclose(res.first[0], [v12 / total, v3 / total], atol=0.01)
    default = sobol_indices(model, rv.with_copula(None), n=2**12, rng=3, design="sobol")
    assert default.groups == ("x1", "x2", "x3", "gap")
    assert default.members[3] == ("gap[1]", "gap[2]")
    np.testing.assert_allclose(default.first[0, 3], vg / (5.0 + v3 + vg), atol=0.01)


def test_result_independent_of_chunking_and_executor() -> None:
    ref = sobol_indices(ishigami, ISHIGAMI, n=1000, rng=7, batch_size=10**4)
    small = sobol_indices(ishigami, ISHIGAMI, n=1000, rng=7, batch_size=37)
    with ThreadPoolExecutor(2) as pool:
        pooled = sobol_indices(ishigami, ISHIGAMI, n=1000, rng=7, batch_size=250, map_fn=pool.map)
    for other in (small, pooled):
        for key in ("first", "total", "first_low", "total_high", "variance"):
            np.testing.assert_array_equal(getattr(other, key), getattr(ref, key))
    other_seed = sobol_indices(ishigami, ISHIGAMI, n=1000, rng=8)
    assert not np.array_equal(other_seed.first, ref.first)


def test_constant_output_warns_nan() -> None:
    with pytest.warns(RuntimeWarning, match=r"output 'y2' has zero variance"):
        res = sobol_indices(
            lambda X: np.column_stack([X[:, 0], np.ones(len(X))]), ISHIGAMI, n=64, rng=1
        )
    assert np.all(np.isnan(res.first[1])) and np.all(np.isfinite(res.first[0]))


CORRELATED = RandomVector((Normal(0, 1, "p"), Normal(0, 1, "q")), copula=[[1.0, 0.4], [0.4, 1.0]])


@pytest.mark.parametrize(
    ("call", "exc", "match"),
    [
        (
            lambda: sobol_indices(lambda X: X[:, 0], CORRELATED, n=8, rng=1),
            InputError,
            r"assume independent inputs, but 'p' and 'q' are correlated \(rho=0.4\)",
        ),
        (
            lambda: sobol_indices(
                lambda X: X[:, 0],
                RandomVector((UniformBall(1.0, 2, name="g"),)),
                n=8,
                rng=1,
                groups={"one": ("g[1]",)},
            ),
            InputError,
            r"coordinates \('g\[1\]', 'g\[2\]'\) of a random block are dependent",
        ),
        (
            lambda: sobol_indices(ishigami, ISHIGAMI, n=8, rng=1, groups={"a": ("x1", "zz")}),
            InputError,
            r"no variable named 'zz'",
        ),
        (
            lambda: sobol_indices(
                ishigami, ISHIGAMI, n=8, rng=1, groups={"a": ("x1",), "b": ("x1",)}
            ),
            InputError,
            r"variable 'x1' is in groups 'a' and 'b'",
        ),
        (
            lambda: sobol_indices(ishigami, ISHIGAMI, n=100, rng=1, design="sobol"),
            InputError,
            r"power of 2, got n=100",
        ),
        (
            lambda: sobol_indices(ishigami, ISHIGAMI, n=8, rng=1, design="lhs"),
            InputError,
            r"design must be 'mc' or 'sobol', got 'lhs'",
        ),
        (lambda: sobol_indices(ishigami, ISHIGAMI, n=1, rng=1), InputError, r"n must be"),
        (
            lambda: sobol_indices(ishigami, ISHIGAMI, n=8, rng=1, batch_size=0),
            InputError,
            r"batch_size must be an integer >= 1, got batch_size=0",
        ),
        (
            lambda: sobol_indices(lambda X: X[:, 0] / 0.0, ISHIGAMI, n=8, rng=1),
            LimitStateError,
            r"non-finite value",
        ),
        (
            lambda: sobol_indices(lambda X: X[:5], ISHIGAMI, n=8, rng=1),
            LimitStateError,
            r"f\(X\) must return shape",
        ),
    ],
)
def test_sobol_errors(call, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match), np.errstate(divide="ignore", invalid="ignore"):
        call()


@pytest.mark.parametrize("design", ["mc", "sobol"])
def test_indices_invariant_under_a_constant_shift(design: str) -> None:
    # Sobol indices of Y + 1e6 are those of Y: the outputs are centred before estimating
    # (without it the first-order estimator's variance grows with E[Y]^2 and S1 of Y + 1e6
    # is off by far more than 1). Both agree with the published Ishigami values (Saltelli
    # et al. 2008: S = 0.3139, 0.4424, 0; ST = 0.5576, 0.4424, 0.2437) within sampling error.
    n = 2**14
    res = sobol_indices(ishigami, ISHIGAMI, n=n, rng=3, design=design, n_bootstrap=50)
    shifted = sobol_indices(
        lambda X: ishigami(X) + 1e6, ISHIGAMI, n=n, rng=3, design=design, n_bootstrap=50
    )
    for key in ("first", "total", "first_low", "first_high", "total_low", "total_high"):
        np.testing.assert_allclose(getattr(shifted, key), getattr(res, key), rtol=0, atol=1e-12)
    np.testing.assert_allclose(shifted.variance, res.variance, rtol=1e-9)
    assert shifted.mean[0] == pytest.approx(res.mean[0] + 1e6, rel=1e-15)
    tol = 0.03 if design == "mc" else 0.012
    np.testing.assert_allclose(shifted.first[0], [0.3139, 0.4424, 0.0], atol=tol)
    np.testing.assert_allclose(shifted.total[0], [0.5576, 0.4424, 0.2437], atol=tol)
