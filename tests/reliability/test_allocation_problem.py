"""Tolerance allocation: the problem (reliability, exact gradients, log pf, admissible
spreads), its verification and input validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtri

from reliability import (
    AllocationProblem,
    InputError,
    allocate_min_cost,
    allocate_target_matching,
    mvfo_from_gradient,
    verify_allocation,
)
from tests.fd import central_columns

from .allocation_cases import CV, FACTOR, TARGET, make_problem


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


def fd_reliability_gradient(problem: AllocationProblem, t: np.ndarray) -> np.ndarray:
    """Central differences of ``problem.reliability`` in each tolerance (step 1e-6 T_v)."""
    return central_columns(problem.reliability, t, 1e-6 * t)


def test_per_variable_sigma_rules() -> None:
    """One sigma rule per variable: ``sigma_c = T f / k_v(c)``, the reliability the MVFO of
    those stds (also with a correlation), the reliability gradient the central differences;
    one rule repeated is the scalar rule."""
    k = np.array([3.0, 4.5, 3.0, 1.7320508075688772, 6.0])
    corr = np.eye(CV.size)
    corr[0, 5] = corr[5, 0] = 0.4
    t = np.array([0.2, 0.4, 0.1, 0.3, 0.25])
    for problem in (make_problem(sigma_rule=k), make_problem(sigma_rule=k, correlation=corr)):
        std = problem.component_std(t)
        np.testing.assert_allclose(std, t[CV] * FACTOR[CV] / k[CV], rtol=1e-15)
        cov = np.outer(std, std) * (np.eye(CV.size) if problem.correlation is None else corr)
        for r in range(3):
            sigma = np.sqrt(
                np.einsum("pc,cd,pd->p", problem.gradients[r], cov, problem.gradients[r])
            )
            np.testing.assert_allclose(problem.response_std(t)[r], sigma, rtol=1e-13)
        grad = problem.reliability_gradient(t)
        assert (
            np.max(np.abs(grad - fd_reliability_gradient(problem, t))) / np.max(np.abs(grad)) < 1e-7
        )
    assert isinstance(make_problem().sigma_rule, float)
    per_var = make_problem(sigma_rule=[3.0] * 5)
    assert not per_var.sigma_rule.flags.writeable
    np.testing.assert_array_equal(per_var.reliability(t), make_problem().reliability(t))


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_reliability_gradient_matches_central_differences(problem, seed) -> None:
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.05, 0.6, size=5)
    grad = problem.reliability_gradient(t)
    assert grad.shape == (3, 5, 5)
    assert np.all(grad <= 0.0)
    err = np.max(np.abs(grad - fd_reliability_gradient(problem, t))) / np.max(np.abs(grad))
    assert err < 1e-7

    cost_fd = np.array(
        [
            (problem.cost(t + h * e) - problem.cost(t - h * e)) / (2 * h)
            for e, h in zip(np.eye(5), 1e-6 * t, strict=True)
        ]
    )
    np.testing.assert_allclose(problem.cost_gradient(t), cost_fd, rtol=1e-8)
    assert problem.cost(t) == pytest.approx(np.sum(np.array([1, 2, 1, 0.5, 1]) / t), rel=1e-15)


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
        ({"sigma_rule": [3.0, 3.0, 0.0, 3.0, 3.0]}, r"sigma_rule must be > 0, got sigma_rule\[2\]"),
        ({"sigma_rule": [3.0] * 4}, r"sigma_rule must have shape \(n_v,\) = \(5,\)"),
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
