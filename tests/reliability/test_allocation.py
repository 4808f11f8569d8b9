"""Tolerance allocation: gradients, KS soft-min, min-cost and paper formulations, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.special import ndtri

from reliability import (
    AllocationProblem,
    ConvergenceError,
    ConvergenceWarning,
    InputError,
    allocate_min_cost,
    allocate_target_matching,
    ks_min,
    mvfo_from_gradient,
    target_deviation_index,
    verify_allocation,
)

TARGET = 0.997
CV = np.array([0, 0, 0, 1, 1, 1, 2, 3, 4, 4])  # 5 variables, 10 components
FACTOR = np.array([1e-3, 1e-3, math.pi / 180.0, 1.0, 0.5])


def make_problem(seed: int = 0, n_p: int = 5, **overrides) -> AllocationProblem:
    """3 responses x n_p positions, 5 variables with 3, 3, 1, 1, 2 components."""
    rng = np.random.default_rng(seed)
    n_r = 3
    a = rng.normal(size=(n_r, n_p, CV.size)) * np.linspace(0.5, 1.5, n_p)[None, :, None]
    a /= FACTOR[CV]  # gradients per gradient unit: T f has unit "1"
    mean = rng.normal(scale=0.1, size=(n_r, n_p))
    kwargs = dict(
        gradients=a,
        mean=mean,
        lower=np.full((n_r, n_p), -1.0),
        upper=np.full((n_r, n_p), 1.2),
        component_variable=CV,
        tolerances=np.full(5, 0.3),
        t_min=np.full(5, 0.01),
        t_max=np.full(5, 5.0),
        factor=FACTOR,
        weights=[1.0, 2.0, 1.0, 0.5, 1.0],
        variable_names=("ball", "bush", "angle", "len", "pair"),
        response_names=("toe", "camber", "caster"),
    )
    kwargs.update(overrides)
    return AllocationProblem(**kwargs)


@pytest.fixture(scope="module")
def problem() -> AllocationProblem:
    return make_problem()


# --------------------------------------------------------------------------------------------
# Reliability, gradients, soft-min
# --------------------------------------------------------------------------------------------


def test_reliability_matches_two_sided_mvfo(problem) -> None:
    t = np.array([0.2, 0.4, 0.1, 0.3, 0.25])
    rel = problem.reliability(t)
    assert rel.shape == (3, 5)
    std = problem.component_std(t)
    np.testing.assert_allclose(std, t[CV] * FACTOR[CV] / 3.0, rtol=1e-15)
    for r in range(3):
        ref = mvfo_from_gradient(
            problem.mean[r], problem.gradients[r], std, lower=problem.lower[r],
            upper=problem.upper[r],
        )  # fmt: skip
        np.testing.assert_allclose(rel[r], ref.reliability, rtol=1e-13)
        np.testing.assert_allclose(problem.response_std(t)[r], ref.std, rtol=1e-13)
    rmin, pos = problem.min_reliability(t)
    np.testing.assert_array_equal(rmin, rel.min(axis=1))
    np.testing.assert_array_equal(pos, rel.argmin(axis=1))


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_reliability_gradient_matches_central_differences(problem, seed) -> None:
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.05, 0.6, size=5)
    grad = problem.reliability_gradient(t)
    assert grad.shape == (3, 5, 5)
    assert np.all(grad <= 0.0)
    fd = np.empty_like(grad)
    for v in range(5):
        h = 1e-6 * t[v]
        tp, tm = t.copy(), t.copy()
        tp[v] += h
        tm[v] -= h
        fd[..., v] = (problem.reliability(tp) - problem.reliability(tm)) / (2 * h)
    err = np.max(np.abs(grad - fd)) / np.max(np.abs(grad))
    assert err < 1e-7

    cost_fd = np.array(
        [
            (problem.cost(t + h * e) - problem.cost(t - h * e)) / (2 * h)
            for e, h in zip(np.eye(5), 1e-6 * t, strict=True)
        ]
    )
    np.testing.assert_allclose(problem.cost_gradient(t), cost_fd, rtol=1e-8)
    assert problem.cost(t) == pytest.approx(np.sum(np.array([1, 2, 1, 0.5, 1]) / t), rel=1e-15)


@pytest.mark.parametrize("rho", [5.0, 300.0, 1e6])
def test_ks_min_bounds_and_gradient(rho) -> None:
    rng = np.random.default_rng(7)
    values = rng.uniform(0.9, 1.0, size=(4, 6))
    ks, w = ks_min(values, rho)
    m = values.min(axis=1)
    assert np.all(ks <= m + 1e-15)
    assert np.all(ks >= m - math.log(6) / rho - 1e-15)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=1e-14)
    assert np.all(w >= 0.0)
    h = 1e-7 / max(rho, 1.0) ** 0.5
    for j in range(6):
        vp, vm = values.copy(), values.copy()
        vp[:, j] += h
        vm[:, j] -= h
        fd = (ks_min(vp, rho)[0] - ks_min(vm, rho)[0]) / (2 * h)
        np.testing.assert_allclose(w[:, j], fd, atol=1e-6)


def test_ks_min_edge_cases() -> None:
    # Equal values: the lower bound is attained exactly.
    ks, w = ks_min(np.full(4, 0.5), 10.0)
    assert ks == pytest.approx(0.5 - math.log(4) / 10.0, rel=1e-14)
    np.testing.assert_allclose(w, 0.25)
    # No overflow with the log-sum-exp shift (rho R ~ 1e9).
    ks, _ = ks_min(np.array([1e3, 2e3]), 1e6)
    assert ks == 1e3
    ks, w = ks_min(np.array([0.3, 0.1, 0.2]), math.inf)
    assert ks == 0.1
    np.testing.assert_array_equal(w, [0.0, 1.0, 0.0])
    with pytest.raises(InputError, match="rho must be > 0"):
        ks_min([1.0, 2.0], 0.0)
    with pytest.raises(InputError, match="non-empty"):
        ks_min(np.zeros((2, 0)), 1.0)


def test_ks_min_reliability_gradient_matches_central_differences(problem) -> None:
    t = np.array([0.2, 0.4, 0.1, 0.3, 0.25])
    rho = 200.0
    ks, g = problem.ks_min_reliability(t, rho)
    assert g.shape == (3, 5)
    rmin, _ = problem.min_reliability(t)
    assert np.all(ks <= rmin) and np.all(ks >= rmin - math.log(5) / rho)
    for v in range(5):
        h = 1e-6 * t[v]
        tp, tm = t.copy(), t.copy()
        tp[v] += h
        tm[v] -= h
        fd = (problem.ks_min_reliability(tp, rho)[0] - problem.ks_min_reliability(tm, rho)[0]) / (
            2 * h
        )
        np.testing.assert_allclose(g[:, v], fd, rtol=1e-6, atol=1e-9)


def test_admissible_std() -> None:
    b, target = 0.5, 0.997
    z = ndtri((1 + target) / 2)
    grads = np.array([[[1.0, 2.0]], [[1.0, -1.0]]])
    p = AllocationProblem(
        gradients=grads,
        mean=[[0.0], [0.3]],
        lower=[[-b], [-np.inf]],
        upper=[[b], [1.0]],
        component_variable=[0, 1],
        tolerances=[1.0, 1.0],
        t_min=[0.1, 0.1],
        t_max=[10.0, 10.0],
    )
    s = p.admissible_std(target)
    assert s[0, 0] == pytest.approx(b / z, rel=1e-14)
    assert s[1, 0] == pytest.approx(0.7 / ndtri(target), rel=1e-14)  # one-sided
    # R at sigma_Y = sigma* is the target: scale T so that sigma_Y = sigma*.
    for r in range(2):
        t = np.ones(2) * s[r, 0] / p.response_std(np.ones(2))[r, 0]
        assert p.reliability(t)[r, 0] == pytest.approx(target, abs=1e-14)


# --------------------------------------------------------------------------------------------
# Minimum cost
# --------------------------------------------------------------------------------------------


def test_min_cost_analytic_optimum() -> None:
    """One response, one position, band +-b: closed form from the Lagrange conditions.

    ``R >= target <=> sigma_Y <= S = b / z``, ``z = Phi^-1((1 + target)/2)``. With
    ``s_v = sum_{c in v} (a_c f_v / k)^2``: minimize ``sum w_v / T_v`` s.t.
    ``sum s_v T_v^2 <= S^2``; stationarity ``w_v / T_v^2 = 2 lambda s_v T_v`` gives
    ``T_v = C (w_v / s_v)^(1/3)`` and the active constraint
    ``C = S / sqrt(sum_u s_u (w_u / s_u)^(2/3))``.
    """
    a = np.array([0.8, -0.5, 1.7, 0.3, -0.9, 0.4])
    cv = np.array([0, 0, 1, 2, 2, 2])
    f = np.array([0.5, 2.0, 1.0])
    w = np.array([1.0, 3.0, 0.7])
    k, b = 3.0, 0.2
    s = np.bincount(cv, weights=(a * f[cv] / k) ** 2)
    big_s = b / ndtri((1 + TARGET) / 2)
    t_exact = big_s * (w / s) ** (1 / 3) / math.sqrt(np.sum(s * (w / s) ** (2 / 3)))
    p = AllocationProblem(
        gradients=a[None, None, :],
        mean=[[0.0]],
        lower=[[-b]],
        upper=[[b]],
        component_variable=cv,
        tolerances=[0.1, 0.1, 0.1],
        t_min=[1e-3] * 3,
        t_max=[10.0] * 3,
        factor=f,
        weights=w,
        sigma_rule=k,
    )
    for method, constraint in [
        ("SLSQP", "variance"),
        ("SLSQP", "reliability"),
        ("trust-constr", "variance"),
    ]:
        res = allocate_min_cost(p, target=TARGET, method=method, constraint=constraint)
        assert res.success, res.message
        np.testing.assert_allclose(res.T_opt, t_exact, rtol=1e-6)
        assert res.cost_optimal == pytest.approx(np.sum(w / t_exact), rel=1e-6)
        assert res.min_reliability_optimal[0] == pytest.approx(TARGET, abs=1e-9)
        assert res.worst_margin >= -1e-9
        assert np.all(res.T_opt > 2 * p.t_min) and np.all(res.T_opt < p.t_max / 2)


def test_min_cost_two_positions_both_active() -> None:
    """Position 0 is driven by v0, position 1 by v1: both constraints active at the optimum."""
    grads = np.array([[[1.0, 0.25], [0.3, 1.0]]])  # (1 response, 2 positions, 2 components)
    b = np.array([[0.1, 0.12]])
    p = AllocationProblem(
        gradients=grads,
        mean=np.zeros((1, 2)),
        lower=-b,
        upper=b,
        component_variable=[0, 1],
        tolerances=[0.05, 0.05],
        t_min=[1e-3, 1e-3],
        t_max=[1.0, 1.0],
        weights=[1.0, 1.0],
    )
    res = allocate_min_cost(p, target=TARGET)
    assert res.success, res.message
    check = verify_allocation(p, res.T_opt, target=TARGET)
    assert check.feasible and np.all(check.reliability >= TARGET - 1e-9)
    # Both active: T^2 solves the 2x2 linear system s @ T^2 = sigma*^2.
    s = p.variance_coefficients[0]
    t_both = np.sqrt(np.linalg.solve(s, p.admissible_std(TARGET)[0] ** 2))
    np.testing.assert_allclose(res.T_opt, t_both, rtol=1e-7)
    np.testing.assert_allclose(check.reliability[0], TARGET, atol=1e-9)
    # Not worse than any feasible point of a fine grid (hand-made points).
    g0, g1 = np.meshgrid(np.linspace(0.01, 0.15, 281), np.linspace(0.01, 0.15, 281))
    pts = np.stack([g0.ravel(), g1.ravel()], axis=1)
    feasible = np.all((pts**2) @ s.T <= p.admissible_std(TARGET)[0] ** 2, axis=1)
    best = np.min(np.sum(1.0 / pts[feasible], axis=1))
    assert res.cost_optimal <= best
    assert res.cost_optimal > 0.995 * best  # and the grid gets close
    # A single-variable tightening (v0 only) is feasible but more expensive.
    hand = np.array([t_both[0] * 0.8, t_both[1]])
    assert verify_allocation(p, hand, target=TARGET).feasible and p.cost(hand) > res.cost_optimal


def test_min_cost_random_problem(problem) -> None:
    res = allocate_min_cost(problem, target=TARGET)
    assert res.success, res.message
    assert res.formulation == "min_cost" and res.cost_cap is None
    check = verify_allocation(problem, res.T_opt, target=TARGET)
    assert check.feasible
    assert np.all(check.reliability >= TARGET - 1e-9)
    np.testing.assert_allclose(check.min_reliability, res.min_reliability_optimal)
    # The convex program: the reliability form and trust-constr reach the same optimum.
    for kw in ({"constraint": "reliability"}, {"method": "trust-constr"}):
        other = allocate_min_cost(problem, target=TARGET, **kw)
        assert other.success, other.message
        assert other.cost_optimal == pytest.approx(res.cost_optimal, rel=1e-7)
    # History: record 0 at T0, one per iteration, read-only arrays.
    assert len(res.history) == res.iterations + 1
    assert res.history[0].cost == pytest.approx(res.cost_initial)
    assert res.history[-1].objective == pytest.approx(res.cost_optimal, rel=1e-8)
    with pytest.raises(ValueError):
        res.T_opt[0] = 1.0


def test_min_cost_from_other_start_and_loose_bounds_active(problem) -> None:
    ref = allocate_min_cost(problem, target=TARGET)
    res = allocate_min_cost(problem, target=TARGET, T0=np.full(5, 1.0))
    assert res.success and res.cost_optimal == pytest.approx(ref.cost_optimal, rel=1e-7)
    # A binding upper bound: v2 cannot be loosened beyond half its optimum.
    cap2 = 0.5 * ref.T_opt[2]
    capped = make_problem(t_max=[5.0, 5.0, cap2, 5.0, 5.0], tolerances=[0.3, 0.3, cap2, 0.3, 0.3])
    out = allocate_min_cost(capped, target=TARGET)
    assert out.success, out.message
    assert out.T_opt[2] == pytest.approx(cap2, rel=1e-12)
    assert verify_allocation(capped, out.T_opt, target=TARGET).feasible
    assert out.cost_optimal >= ref.cost_optimal


def test_fixed_variable_is_left_alone() -> None:
    fixed = make_problem(
        t_min=[0.01, 0.01, 0.2, 0.01, 0.01],
        t_max=[5.0, 5.0, 0.2, 5.0, 5.0],
        tolerances=[0.3, 0.3, 0.2, 0.3, 0.3],
    )
    slsqp = allocate_min_cost(fixed, target=TARGET)
    trust = allocate_min_cost(fixed, target=TARGET, method="trust-constr")
    paper = allocate_target_matching(fixed, target=TARGET, cost_cap_ratio=0.89)
    for res in (slsqp, trust, paper):
        assert res.success, res.message
        assert res.T_opt[2] == 0.2
    assert trust.cost_optimal == pytest.approx(slsqp.cost_optimal, rel=1e-7)
    with pytest.raises(InputError, match="every variable is fixed"):
        allocate_target_matching(
            make_problem(t_min=0.3, t_max=0.3), target=TARGET, cost_cap_ratio=1.0
        )


def test_min_cost_infeasible_target_names_the_position() -> None:
    problem = make_problem(t_min=[0.2] * 5)
    rel = problem.reliability(problem.t_min)
    assert rel.min() < 0.99
    r, p = np.unravel_index(np.argmin(rel), rel.shape)
    name = problem.response_names[r]
    with pytest.raises(InputError, match=rf"response '{name}' \(index {r}\) at position {p}"):
        allocate_min_cost(problem, target=1.0 - 0.5 * (1.0 - rel.min()))


def test_min_cost_failure_is_reported(problem) -> None:
    with pytest.warns(ConvergenceWarning):
        res = allocate_min_cost(problem, target=TARGET, max_iter=1)
    assert not res.success
    with pytest.raises(ConvergenceError) as info:
        allocate_min_cost(problem, target=TARGET, max_iter=1, on_failure="raise")
    assert info.value.iterations >= 1


# --------------------------------------------------------------------------------------------
# Paper formulation
# --------------------------------------------------------------------------------------------


def witness_problem() -> tuple[AllocationProblem, np.ndarray]:
    """2 responses x 3 positions whose bands make ``Rmin_r(T*) = target`` exactly at ``T*``."""
    rng = np.random.default_rng(11)
    cv = np.array([0, 0, 1, 2, 2])
    grads = rng.normal(size=(2, 3, 5))
    t_star = np.array([0.2, 0.3, 0.25])
    base = AllocationProblem(
        gradients=grads,
        mean=np.zeros((2, 3)),
        lower=-np.ones((2, 3)),
        upper=np.ones((2, 3)),
        component_variable=cv,
        tolerances=t_star,
        t_min=[0.01] * 3,
        t_max=[2.0] * 3,
    )
    band = ndtri((1 + TARGET) / 2) * base.response_std(t_star).max(axis=1, keepdims=True)
    band = np.repeat(band, 3, axis=1)
    p = AllocationProblem(
        gradients=grads,
        mean=np.zeros((2, 3)),
        lower=-band,
        upper=band,
        component_variable=cv,
        tolerances=0.8 * t_star,  # tighter than needed: Rmin above target, Cost 1.25 Cost(T*)
        t_min=[0.01] * 3,
        t_max=[2.0] * 3,
    )
    return p, t_star


def test_paper_reaches_target_when_feasible() -> None:
    p, t_star = witness_problem()
    np.testing.assert_allclose(p.min_reliability(t_star)[0], TARGET, atol=1e-12)
    res = allocate_target_matching(p, target=TARGET, cost_cap_ratio=0.89)
    assert res.success, res.message
    assert res.formulation == "target_matching"
    assert res.cost_cap == pytest.approx(0.89 * p.cost(p.tolerances))
    assert res.cost_cap >= p.cost(t_star)  # T* proves I = 0 is reachable under the cap
    assert res.cost_optimal <= res.cost_cap * (1 + 1e-9)
    assert res.objective_initial > 1e-7
    assert res.objective_optimal < 1e-12
    np.testing.assert_allclose(res.min_reliability_optimal, TARGET, atol=1e-6)
    assert res.objective_optimal == pytest.approx(
        target_deviation_index(p, res.T_opt, target=TARGET), abs=1e-18
    )
    assert res.rho == pytest.approx(math.log(3) / (1e-6 * TARGET))
    assert res.ks_gap <= 1e-6 * TARGET * (1 + 1e-12)
    # History recorded through the callback; the best-so-far objective never increases.
    objectives = np.array([h.objective for h in res.history])
    assert len(res.history) == res.iterations + 1 >= 3
    assert objectives[0] == pytest.approx(res.objective_initial)
    best = np.minimum.accumulate(objectives)
    assert np.all(np.diff(best) <= 0.0) and best[-1] < 1e-3 * best[0]
    assert all(h.min_reliability.shape == (2,) for h in res.history)


def epigraph_reference(p: AllocationProblem, cap: float) -> np.ndarray:
    """Exact smooth reformulation, valid when every ``Rmin_r <= target`` at the optimum.

    ``min sum_r y_r^2`` s.t. ``(R_rp - target)/(1 - target) + y_r >= 0``, ``y_r >= 0``,
    ``Cost <= cap`` (trust-constr, a different algorithm, no soft-min).
    """
    n_v, n_r, n_p = p.n_variables, p.n_responses, p.n_positions
    sc, t0 = 1.0 - TARGET, p.tolerances

    def split(z):
        return t0 * np.exp(z[:n_v]), z[n_v:]

    def cons(z):
        t, y = split(z)
        rel = ((p.reliability(t) - TARGET) / sc + y[:, None]).ravel()
        return np.concatenate([rel, [math.log(cap) - math.log(p.cost(t))]])

    def cons_jac(z):
        t, _ = split(z)
        j = np.zeros((n_r, n_p, n_v + n_r))
        j[..., :n_v] = p.reliability_gradient(t) * t / sc
        for r in range(n_r):
            j[r, :, n_v + r] = 1.0
        jc = np.zeros((1, n_v + n_r))
        jc[0, :n_v] = (p.weights / t) / p.cost(t)
        return np.vstack([j.reshape(-1, n_v + n_r), jc])

    rmin, _ = p.min_reliability(t0)
    z0 = np.concatenate([np.zeros(n_v), np.maximum((TARGET - rmin) / sc, 0.0)])
    bounds = list(zip(np.log(p.t_min / t0), np.log(p.t_max / t0), strict=True))
    res = minimize(
        lambda z: float(np.sum(z[n_v:] ** 2)),
        z0,
        jac=lambda z: np.concatenate([np.zeros(n_v), 2 * z[n_v:]]),
        constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
        bounds=bounds + [(0.0, None)] * n_r,
        method="trust-constr",
        options={"maxiter": 2000},
    )
    return split(res.x)[0]


def test_paper_active_cap_matches_exact_epigraph(problem) -> None:
    res = allocate_target_matching(problem, target=TARGET, cost_cap_ratio=0.89)
    assert res.success, res.message
    assert res.cost_optimal == pytest.approx(res.cost_cap, rel=1e-9)  # the cap binds
    assert np.all(res.min_reliability_optimal < TARGET)  # epigraph reference is exact here
    t_ref = epigraph_reference(problem, res.cost_cap)
    assert problem.cost(t_ref) <= res.cost_cap * (1 + 1e-8)
    i_ref = target_deviation_index(problem, t_ref, target=TARGET)
    assert res.objective_optimal <= i_ref * (1 + 1e-8)
    assert res.objective_optimal == pytest.approx(i_ref, rel=1e-6)
    np.testing.assert_allclose(res.T_opt, t_ref, rtol=1e-5)
    # Without continuation the same point is found on this problem.
    direct = allocate_target_matching(
        problem, target=TARGET, cost_cap_ratio=0.89, continuation=False
    )
    assert direct.objective_optimal == pytest.approx(res.objective_optimal, rel=1e-8)


def test_paper_absolute_cap_and_single_position() -> None:
    p = make_problem(n_p=1)
    res = allocate_target_matching(p, target=TARGET, cost_cap=p.cost(p.tolerances))
    assert res.success, res.message
    assert res.rho is None and res.ks_gap is None  # n_p = 1: the min is the value itself
    assert res.cost_optimal <= res.cost_cap * (1 + 1e-9)
    assert res.objective_optimal < res.objective_initial


def test_paper_saturated_start(problem) -> None:
    # At T = 0.02 every beta is huge: R = 1 to double precision and I is flat (dI/dT ~ 0).
    t0 = np.full(5, 0.02)
    assert np.all(problem.reliability(t0) == 1.0)
    with pytest.warns(ConvergenceWarning, match="saturated"):
        stuck = allocate_target_matching(
            problem, target=TARGET, cost_cap_ratio=0.89, T0=t0, warm_start=False
        )
    assert not stuck.success and "NOT AN OPTIMUM" in stuck.message
    # The automatic warm start in u = -log pf leaves the plateau; I = 0 is then reached.
    res = allocate_target_matching(problem, target=TARGET, cost_cap_ratio=0.89, T0=t0)
    assert res.success, res.message
    assert "warm start (log pf)" in res.message
    assert res.objective_optimal < 1e-12 and res.cost_optimal <= res.cost_cap * (1 + 1e-9)
    np.testing.assert_allclose(res.min_reliability_optimal, TARGET, atol=1e-6)


def test_log_failure_probability(problem) -> None:
    t = np.array([0.2, 0.4, 0.1, 0.3, 0.25])
    log_pf, grad = problem.log_failure_probability(t)
    np.testing.assert_allclose(np.exp(log_pf), 1.0 - problem.reliability(t), rtol=1e-9, atol=1e-15)
    for v in range(5):
        h = 1e-6 * t[v]
        tp, tm = t.copy(), t.copy()
        tp[v] += h
        tm[v] -= h
        fd = (problem.log_failure_probability(tp)[0] - problem.log_failure_probability(tm)[0]) / (
            2 * h
        )
        np.testing.assert_allclose(grad[..., v], fd, rtol=1e-6, atol=1e-8)
    # Where R rounds to 1, log pf and its gradient stay finite and informative.
    log_pf, grad = problem.log_failure_probability(np.full(5, 0.02))
    assert np.all(np.isfinite(log_pf)) and np.all(log_pf < -40) and np.all(grad.sum(-1) > 0)


def test_paper_cap_errors(problem) -> None:
    with pytest.raises(InputError, match="exactly one of cost_cap and cost_cap_ratio"):
        allocate_target_matching(problem, target=TARGET)
    with pytest.raises(InputError, match="exactly one of cost_cap and cost_cap_ratio"):
        allocate_target_matching(problem, target=TARGET, cost_cap=10.0, cost_cap_ratio=0.9)
    with pytest.raises(InputError, match=r"below Cost\(t_max\)"):
        allocate_target_matching(problem, target=TARGET, cost_cap=0.1)
    with pytest.raises(InputError, match="cost_cap_ratio must be > 0"):
        allocate_target_matching(problem, target=TARGET, cost_cap_ratio=-1.0)


# --------------------------------------------------------------------------------------------
# Verification and input validation
# --------------------------------------------------------------------------------------------


def test_verify_allocation(problem) -> None:
    t = problem.tolerances
    check = verify_allocation(problem, t, target=TARGET)
    margin = problem.reliability(t) - TARGET
    assert check.worst_margin == pytest.approx(margin.min(), abs=0)
    r, p = np.unravel_index(np.argmin(margin), margin.shape)
    assert (check.worst_response, check.worst_position) == (r, p)
    assert check.within_bounds and check.feasible == (margin.min() >= -1e-9)
    assert check.cost == pytest.approx(problem.cost(t))
    outside = verify_allocation(problem, np.full(5, 6.0), target=TARGET)
    assert not outside.within_bounds and not outside.feasible


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"tolerances": [0.3, -0.1, 0.3, 0.3, 0.3]}, r"tolerances must be > 0, got tolerances\["),
        ({"t_min": [0.3] * 4}, r"t_min must have shape \(n_v,\) = \(5,\), got shape \(4,\)"),
        ({"gradients": np.zeros((3, 5))}, r"gradients must have shape \(n_r, n_p, n_c\)"),
        ({"mean": np.zeros((3, 4))}, r"mean must have shape \(3, 5\)"),
        ({"lower": np.full((3, 5), 2.0)}, r"lower must be < upper, got lower\[0, 0\]=2.0"),
        ({"mean": np.full((3, 5), 1.5)}, r"mean must lie strictly inside its band"),
        ({"upper": np.full((3, 5), np.nan)}, r"upper must not be NaN"),
        ({"upper": np.ones((2, 5))}, r"upper must have shape \(3, 5\) \(or broadcast to it\)"),
        ({"component_variable": CV[:-1]}, r"component_variable must have shape \(n_c,\)"),
        ({"component_variable": np.where(CV == 4, 5, CV)}, r"integers in \[0, 5\)"),
        ({"component_variable": CV + 0.5}, r"integers in \[0, 5\)"),
        ({"component_variable": np.where(CV == 2, 1, CV)}, r"variable 'angle' \(index 2\) owns"),
        ({"t_min": [0.01, 0.01, 0.0, 0.01, 0.01]}, r"t_min must be > 0, got t_min\[2\]=0.0"),
        ({"t_max": [5.0, 5.0, 5.0, 0.005, 5.0]}, r"t_min must be <= t_max, got t_min\[3\]"),
        ({"t_max": [5.0, 0.2, 5.0, 5.0, 5.0]}, r"tolerances\[1\]=0.3 outside \[0.01, 0.2\]"),
        ({"factor": [1.0, 1.0, -1.0, 1.0, 1.0]}, r"factor must be > 0, got factor\[2\]=-1.0"),
        ({"weights": [1.0, np.inf, 1.0, 1.0, 1.0]}, r"weights must be finite, got weights\[1\]"),
        ({"sigma_rule": 0.0}, r"sigma_rule must be a finite number > 0, got sigma_rule=0.0"),
        ({"response_names": ("a", "b")}, r"response_names must be 3 strings"),
        ({"variable_names": ("a",) * 5}, r"variable_names must be unique"),
    ],
)
def test_bad_problem_inputs(overrides, match) -> None:
    with pytest.raises(InputError, match=match):
        make_problem(**overrides)


def test_bad_gradient_values() -> None:
    a = make_problem().gradients.copy()
    a[1, 2, 3] = np.nan
    with pytest.raises(InputError, match=r"gradients must be finite, got gradients\[1, 2, 3\]"):
        make_problem(gradients=a)


def test_bad_call_arguments(problem) -> None:
    with pytest.raises(InputError, match=r"T must be > 0, got T\[0\]=-0.1 \(variable 'ball'\)"):
        problem.reliability([-0.1, 0.3, 0.3, 0.3, 0.3])
    with pytest.raises(InputError, match=r"T must have shape \(5,\)"):
        problem.cost([0.3, 0.3])
    with pytest.raises(InputError, match="target must be a reliability in"):
        allocate_min_cost(problem, target=1.0)
    with pytest.raises(InputError, match=r"T0\[4\]=9.0 outside"):
        allocate_min_cost(problem, target=TARGET, T0=[0.3, 0.3, 0.3, 0.3, 9.0])
    with pytest.raises(InputError, match="method must be one of"):
        allocate_min_cost(problem, target=TARGET, method="BFGS")
    with pytest.raises(InputError, match="constraint must be 'variance' or 'reliability'"):
        allocate_min_cost(problem, target=TARGET, constraint="min")
    with pytest.raises(InputError, match="on_failure must be"):
        allocate_target_matching(problem, target=TARGET, cost_cap_ratio=0.9, on_failure="ignore")


def test_problem_is_frozen(problem) -> None:
    assert problem.n_responses == 3 and problem.n_positions == 5
    assert problem.n_components == 10 and problem.n_variables == 5
    assert problem.component_variable.dtype == np.int64
    assert problem.describe(1, 2) == "response 'camber' (index 1) at position 2"
    with pytest.raises(ValueError):
        problem.gradients[0, 0, 0] = 1.0
    with pytest.raises(AttributeError):
        problem.sigma_rule = 2.0  # type: ignore[misc]
    bands = make_problem(lower=-1.0, upper=[[1.2], [1.2], [1.2]])  # broadcast to (3, 5)
    np.testing.assert_array_equal(bands.upper, problem.upper)
    np.testing.assert_array_equal(bands.lower, problem.lower)
    default = make_problem(variable_names=None, response_names=None, factor=None, weights=None)
    assert default.variable_names == ("v0", "v1", "v2", "v3", "v4")
    assert default.response_names == ("r0", "r1", "r2")
    np.testing.assert_array_equal(default.factor, 1.0)
