"""Tolerance allocation: target matching under a cost cap (the paper's eq. 32-34)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.special import ndtri

from reliability import (
    AllocationProblem,
    ConvergenceWarning,
    InputError,
    allocate_target_matching,
    target_deviation_index,
)

from .allocation_cases import TARGET, make_problem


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


def test_target_matching_reaches_target_when_feasible() -> None:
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


def test_target_matching_active_cap_matches_exact_epigraph(problem) -> None:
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


def test_target_matching_absolute_cap_and_single_position() -> None:
    p = make_problem(n_p=1)
    res = allocate_target_matching(p, target=TARGET, cost_cap=p.cost(p.tolerances))
    assert res.success, res.message
    assert res.rho is None and res.ks_gap is None  # n_p = 1: the min is the value itself
    assert res.cost_optimal <= res.cost_cap * (1 + 1e-9)
    assert res.objective_optimal < res.objective_initial


def test_target_matching_saturated_start(problem) -> None:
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


def test_target_matching_cap_errors(problem) -> None:
    with pytest.raises(InputError, match="exactly one of cost_cap and cost_cap_ratio"):
        allocate_target_matching(problem, target=TARGET)
    with pytest.raises(InputError, match="exactly one of cost_cap and cost_cap_ratio"):
        allocate_target_matching(problem, target=TARGET, cost_cap=10.0, cost_cap_ratio=0.9)
    with pytest.raises(InputError, match=r"below Cost\(t_max\)"):
        allocate_target_matching(problem, target=TARGET, cost_cap=0.1)
    with pytest.raises(InputError, match="cost_cap_ratio must be > 0"):
        allocate_target_matching(problem, target=TARGET, cost_cap_ratio=-1.0)
