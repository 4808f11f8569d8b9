"""Tolerance allocation: the minimum-cost formulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtri

from reliability import (
    AllocationProblem,
    ConvergenceError,
    ConvergenceWarning,
    InputError,
    allocate_min_cost,
    allocate_target_matching,
    verify_allocation,
)

from .allocation_cases import TARGET, make_problem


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
