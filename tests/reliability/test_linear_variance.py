"""Tolerance allocation with correlated components: the variance T^T Q T (Sigma = D R D, D the
tolerance-driven standard deviations), its exact gradient against central differences, the
MVFO reliability against Monte Carlo of the correlated linear model, and the allocation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reliability import AllocationProblem, InputError, allocate_min_cost, verify_allocation
from reliability.linear_variance import check_correlation, variance_matrices
from tests.fd import central_columns

CV = np.array([0, 0, 1, 2, 3])  # 4 variables, 5 components (variable 0 a 2-vector)
FACTOR = np.array([1e-3, 1e-3, math.pi / 180.0, 2.0])
K = 3.0


def _correlation() -> np.ndarray:
    """Components 2, 3 and 4 correlated (one negative pair), the clearance's two components
    independent of each other and correlated with component 2."""
    r = np.eye(5)
    for (i, j), rho in {(2, 3): 0.6, (3, 4): -0.5, (2, 4): -0.2, (0, 2): 0.3}.items():
        r[i, j] = r[j, i] = rho
    assert np.linalg.eigvalsh(r)[0] > 0
    return r


def _problem(correlation=None, seed: int = 3) -> AllocationProblem:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(2, 3, CV.size)) / FACTOR[CV]
    return AllocationProblem(
        gradients=a,
        mean=rng.normal(scale=0.05, size=(2, 3)),
        lower=-0.6,
        upper=0.7,
        component_variable=CV,
        tolerances=np.array([0.3, 0.2, 0.4, 0.1]),
        t_min=0.01,
        t_max=3.0,
        factor=FACTOR,
        weights=[1.0, 2.0, 1.0, 0.5],
        sigma_rule=K,
        correlation=correlation,
    )


def test_variance_is_g_sigma_g_with_sigma_d_r_d():
    """sigma_Y^2 = a^T D R D a with D = diag(T_v(c) f_v(c) / k), at any T."""
    r = _correlation()
    p = _problem(r)
    t = np.array([0.5, 0.1, 0.2, 0.3])
    d = t[CV] * FACTOR[CV] / K
    sigma = np.diag(d) @ r @ np.diag(d)
    ref = np.einsum("rpc,cd,rpd->rp", p.gradients, sigma, p.gradients)
    np.testing.assert_allclose(p.response_variance(t), ref, rtol=1e-13)
    np.testing.assert_allclose(p.response_std(t), np.sqrt(ref), rtol=1e-13)
    # the diagonal is the independent model's coefficients
    indep = _problem()
    np.testing.assert_allclose(p.variance_coefficients, indep.variance_coefficients, rtol=1e-13)


@pytest.mark.parametrize("what", ["reliability", "log_failure_probability", "variance"])
def test_exact_gradient_against_central_differences(what):
    p = _problem(_correlation())
    t = np.array([0.5, 0.15, 0.25, 0.3])
    if what == "reliability":
        f, g = p.reliability, p.reliability_gradient(t)
    elif what == "log_failure_probability":
        f, g = (lambda x: p.log_failure_probability(x)[0]), p.log_failure_probability(t)[1]
    else:
        f, g = p.response_variance, 2.0 * p.response_variance_half_gradient(t)
    worst = 0.0
    fds = central_columns(f, t, 1e-5 * t)
    for v in range(t.size):
        fd = fds[..., v]
        # relative to the largest entry of the column (entries at R ~ 1 are round-off)
        worst = max(worst, float(np.max(np.abs(fd - g[..., v])) / np.max(np.abs(g[..., v]))))
    assert worst < 1e-7, worst  # measured: 2e-9 (R), 4e-10 (log pf), 1e-9 (variance)


def test_mvfo_reliability_against_monte_carlo_of_the_correlated_linear_model():
    """Y = mean + a . x with x ~ N(0, D R D): the sampled std and P(lower < Y < upper)
    (400,000 samples) match the problem's std to 0.5 % and its reliability within the
    sampling interval; the independent model does not."""
    r = _correlation()
    p = _problem(r)
    t = p.tolerances
    d = t[CV] * FACTOR[CV] / K
    rng = np.random.default_rng(11)
    x = rng.multivariate_normal(np.zeros(CV.size), np.diag(d) @ r @ np.diag(d), 400_000)
    y = p.mean[..., None] + np.einsum("rpc,nc->rpn", p.gradients, x)
    np.testing.assert_allclose(y.std(axis=-1), p.response_std(t), rtol=5e-3)
    inside = np.mean((y > p.lower[..., None]) & (y < p.upper[..., None]), axis=-1)
    half = 4.0 * np.sqrt(inside * (1 - inside) / y.shape[-1]) + 1e-6
    assert np.all(np.abs(inside - p.reliability(t)) < half)
    indep = _problem().reliability(t)
    assert np.max(np.abs(inside - indep) / half) > 5  # the correlation matters here


def test_identity_correlation_is_the_independent_problem_bit_for_bit():
    a, b = _problem(np.eye(5)), _problem()
    t = np.array([0.5, 0.15, 0.25, 0.3])
    assert a.correlation is None and a.variance_matrices is None
    assert np.array_equal(a.reliability(t), b.reliability(t))
    assert np.array_equal(a.reliability_gradient(t), b.reliability_gradient(t))


def test_min_cost_allocation_honours_the_correlation():
    """The correlated optimum is feasible for the correlated reliability (verified), the
    constraint is active, and it differs from the independent optimum."""
    target = 0.99
    pc, pi = _problem(_correlation()), _problem()
    rc = allocate_min_cost(pc, target=target)
    ri = allocate_min_cost(pi, target=target)
    assert rc.success and ri.success
    assert verify_allocation(pc, rc.T_opt, target=target, tol=1e-9).feasible
    assert np.max(np.abs(rc.T_opt / ri.T_opt - 1)) > 0.05
    # the constraint is active: some (response, position) sits at the target
    assert float(np.min(pc.reliability(rc.T_opt))) == pytest.approx(target, abs=1e-6)
    # the variance and reliability formulations of the constraint agree
    rr = allocate_min_cost(pc, target=target, constraint="reliability")
    np.testing.assert_allclose(rr.T_opt, rc.T_opt, rtol=1e-4)


def test_variance_matrices_are_symmetric_psd():
    rng = np.random.default_rng(0)
    q = variance_matrices(rng.normal(size=(3, 5)), CV, 4, _correlation())
    assert q.shape == (3, 4, 4)
    assert np.array_equal(q, np.swapaxes(q, -1, -2))
    assert np.min(np.linalg.eigvalsh(q)) > -1e-12


@pytest.mark.parametrize(
    "r, match",
    [
        (np.eye(4), r"correlation must have shape \(5, 5\), got shape \(4, 4\)"),
        (np.eye(5) * 2, r"correlation must have a unit diagonal, got correlation\[0, 0\]=2.0"),
        (np.eye(5) + np.eye(5, k=1) * 0.3, r"correlation must be symmetric"),
        (
            np.full((5, 5), -0.5) + 1.5 * np.eye(5),
            r"correlation must be positive semi-definite, got the smallest eigenvalue -1",
        ),
    ],
)
def test_bad_correlation_is_one_line(r, match):
    with pytest.raises(InputError, match=match):
        check_correlation(r, 5)
    with pytest.raises(InputError, match=match):
        _problem(r)
