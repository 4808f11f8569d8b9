"""Correlated and non-normal tolerance files in the geometry design's MVFO constraints: the
variance against Monte Carlo of the linearized responses and against the project's MVFO,
the gradients against central differences, the second-moment note, the off-centre refusal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import reliability as rel
from macpherson.analysis import reliability as ra
from macpherson.analysis.design import DesignSetup
from macpherson.description.design_problem import parse_design_problem
from macpherson.exceptions import ModelError
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from tests.analysis.design_cases import (
    MOVE_MM,
    MOVE_OVERRIDES,
    central_constraints,
    moved_z,
    rebuilt,
    strut_problem,
)

URDF = Path(__file__).resolve().parents[2] / "urdf"
CORRELATION = (  # the lower arm and the tie rod from one fixture: toe's variance -25 %
    '\n[[correlation.group]]\nname = "same fixture"\nvariables = ["lower_arm_Fx", '
    '"lower_arm_Fy", "lower_arm_Fz", "tie_rod_length"]\nrho = 0.6\n'
)


def _tolerances(tmp_path, *, extra: str = CORRELATION, uniform: bool = True) -> str:
    text = (URDF / "macpherson.tolerances.toml").read_text()
    if uniform:  # the tie rod's length uniform (same sigma)
        text = text.replace(
            "nominal = 346.75\ntolerance = 0.5\n",
            'nominal = 346.75\ntolerance = 0.5\ndistribution = "uniform"\n',
            1,
        )
        assert 'distribution = "uniform"' in text
    path = tmp_path / "stat.tolerances.toml"
    path.write_text(text + extra, encoding="utf-8")
    return str(path)


@pytest.fixture(scope="module")
def stat_setup(tmp_path_factory) -> DesignSetup:
    tol = _tolerances(tmp_path_factory.mktemp("stat"))
    return DesignSetup(parse_design_problem(strut_problem(tolerances=tol), path="stat.toml"))


def test_variance_is_the_correlated_one_against_monte_carlo(stat_setup):
    """sigma^2 = b^T R b at a moved geometry: the variance of a . (X - x0) over 400,000
    seeded samples of the file's random vector (uniform marginal, Gaussian copula) agrees
    to the sampling error, and the independent variance does not."""
    s = stat_setup
    h = np.array([2.0, -1.0, 3.0])
    var, terms = s.variance(h, s.T0)
    np.testing.assert_allclose(terms.sum(axis=-1), var, rtol=1e-12)
    ev = s.evaluate(h)
    x = s.tol0.random_vector().sample(400_000, np.random.default_rng(7))
    x -= s.tol0.nominal_values()
    indep = np.stack([(ev.a[n] * s.std0) ** 2 for n in s.names]).sum(axis=-1)
    for i, n in enumerate(s.names):
        y = x @ ev.a[n].T  # (n_samples, n_p)
        mc = y.var(axis=0)
        np.testing.assert_allclose(var[i], mc, rtol=0.012)  # 3 sigma of a variance: 0.7 %
        if n == "toe":  # the correlation matters here
            assert np.min(np.abs(indep[i] / mc - 1)) > 0.2


def test_variance_is_the_projects_mvfo(stat_setup):
    """The constraint's reliability equals mvfo_over_travel (correlation and the uniform's
    std) on the moved geometry rebuilt from the files."""
    s = stat_setup
    h = np.array(MOVE_MM)
    r = s.reliability(h, s.T0)
    spec, tol = rebuilt("macpherson", MOVE_OVERRIDES, tolerances=s.problem.tolerances)
    tr = ra.mvfo_over_travel(sensitivity_sweep(build_sensitivity_model(spec, tol), tol, s.travel))
    for i, n in enumerate(s.names):
        np.testing.assert_allclose(r[i], tr[n].reliability, rtol=1e-9, atol=1e-12)


def test_correlated_gradients_match_central_differences(stat_setup):
    s = stat_setup
    z = moved_z(s)
    g, jac = s.constraints(z)
    nrel = len(s.names) * s.travel.size
    for j in (0, 2, 3, 4, 6):  # T.z, H.z, tie rod (correlated, uniform), lower arm Fx, Fz
        fd = central_constraints(s, z, j)
        scale = max(np.max(np.abs(jac[:nrel, j])), 1e-12)
        assert np.max(np.abs(jac[:nrel, j] - fd[:nrel])) <= 1e-5 * scale, j


def test_non_normal_note_and_off_centre_refusal(stat_setup, tmp_path):
    assert any("tie_rod_length not normal" in n and "second-moment" in n for n in stat_setup.notes)
    off = _tolerances(tmp_path, extra="", uniform=False)
    text = (
        open(off)
        .read()
        .replace(
            "nominal = 346.75\ntolerance = 0.5\n",
            'nominal = 346.75\ntolerance = 0.5\ndistribution = "truncated_normal"\nlow = 346.6\n',
            1,
        )
    )
    open(off, "w").write(text)
    with pytest.raises(ModelError, match=r"tie_rod_length's mean is off its nominal"):
        DesignSetup(parse_design_problem(strut_problem(tolerances=off), path="o.toml"))


def test_min_cost_cap_honours_each_variables_capability(tmp_path):
    """``cost_cap = "min_cost"`` with a tolerance file where the tie rod's length has its own
    ``cpk = 1.5`` (sigma = T / (3 * 1.5)): the cap is the cost of the minimum-cost allocation
    whose tolerances put the design's own MVFO (built from the variables' moments) exactly at
    the target on the binding constraint and nowhere below it; a cap taken with the file's
    sigma rule for every variable would over-tighten the tie rod (R above the target there,
    and a higher cost than the file without the cpk allows)."""
    text = (URDF / "macpherson.tolerances.toml").read_text()
    tie = "nominal = 346.75\ntolerance = 0.5\n"
    assert text.count(tie) == 1
    path = tmp_path / "cpk.tolerances.toml"
    path.write_text(text.replace(tie, tie + "cpk = 1.5\n"), encoding="utf-8")
    s = DesignSetup(parse_design_problem(strut_problem(tolerances=str(path)), path="cpk.toml"))
    plain = DesignSetup(parse_design_problem(strut_problem(), path="plain.toml"))
    v = s.tol0.variable("tie_rod_length")
    assert v.cpk == 1.5
    c = v.components[0]
    assert s.std0[c] == pytest.approx(v.tolerance * v.factor / (3.0 * 1.5), rel=1e-12)
    h0 = np.zeros(s.n_var)
    res = rel.allocate_min_cost(s.allocation(h0), target=0.997)
    assert res.success
    assert s.cost_cap == pytest.approx(float(np.sum(s.weights / res.T_opt)), rel=1e-12)
    r = s.reliability(h0, np.asarray(res.T_opt))  # the design's own MVFO, by the moments
    assert r.min() == pytest.approx(0.997, abs=1e-6)
    assert r.min() >= 0.997 - 1e-6
    # the capability is used: the tie rod is allowed a wider tolerance, the cap is lower
    ref = rel.allocate_min_cost(plain.allocation(h0), target=0.997)
    i = s.tol0.names.index("tie_rod_length")
    assert res.T_opt[i] > 1.05 * ref.T_opt[i]
    assert s.cost_cap < plain.cost_cap
