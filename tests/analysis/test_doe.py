"""``macpherson doe``: seeded runs independent of the workers, main effects against their
definition, the gradient ranking against central differences."""

from __future__ import annotations

import json

import numpy as np
import pytest

from macpherson.analysis.design import DesignSetup
from macpherson.analysis.doe import doe_samples, run_doe
from macpherson.cli.main import main
from macpherson.description.design_problem import parse_design_problem
from macpherson.exceptions import ModelError
from tests.analysis.design_cases import dw_problem, toml


def problem(**extra):
    data = dw_problem(
        variable=[{"hardpoint": "UF", "components": ["y", "z"], "min_mm": -10.0, "max_mm": 10.0}],
        link=[],
        travel={"from_mm": -40.0, "to_mm": 40.0, "step_mm": 40.0},
    )
    data.update(extra)
    return parse_design_problem(data, path="doe.toml")


def test_lhs_seeded_and_independent_of_workers():
    p = problem()
    one = run_doe(p, method="lhs", samples=8, seed=5, workers=1)
    two = run_doe(p, method="lhs", samples=8, seed=5, workers=2, executor="processes")
    np.testing.assert_array_equal(one.moves_mm, two.moves_mm)
    np.testing.assert_array_equal(one.values, two.values)
    other = doe_samples(p, "lhs", 8, 6)
    assert not np.allclose(other, one.moves_mm)
    # a Latin hypercube: one run in each of the 8 strata of every variable
    u = (one.moves_mm - p.lower_mm) / (p.upper_mm - p.lower_mm)
    for j in range(u.shape[1]):
        assert sorted(np.floor(u[:, j] * 8).astype(int)) == list(range(8))


def test_factorial_main_effects_are_the_classic_ones():
    """Two levels: the effect is mean(high) - mean(low) of each response, the level means
    are those means."""
    p = problem()
    r = run_doe(p, method="factorial", samples=2, seed=0)
    assert r.values.shape == (4, len(r.responses)) and not r.failed.any()
    for j in range(2):
        high = r.moves_mm[:, j] > 0
        classic = r.values[high].mean(axis=0) - r.values[~high].mean(axis=0)
        np.testing.assert_allclose(r.effects[j], classic, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(r.level_means[j, 1], r.values[high].mean(axis=0))
    np.testing.assert_allclose(r.share.sum(axis=0), 100.0)
    # camber gain depends on the upper arm's height much more than on its y
    k = r.responses.index("rms camber_gain #1")
    assert abs(r.effects[1, k]) > 5 * abs(r.effects[0, k])


def test_gradient_ranking_matches_central_differences():
    p = problem()
    r = run_doe(p, method="gradient")
    s = DesignSetup(p)
    for j in range(2):
        e = np.zeros(2)
        e[j] = 0.01
        fd = (s.objective(e)[0] - s.objective(-e)[0]) / 0.02
        assert r.effects[j, 0] == pytest.approx(fd * 20.0, rel=1e-5)
    assert r.ranking(0)[0][0] == "UF.z"


def test_factorial_too_large_refused():
    with pytest.raises(ModelError, match=r"factorial: 70 levels \^ 2 variables = 4900 runs"):
        run_doe(problem(), method="factorial", samples=70)


def test_cli_json(tmp_path, capsys):
    src = tmp_path / "p.toml"
    src.write_text(toml(dw_problem(travel={"from_mm": -40.0, "to_mm": 40.0, "step_mm": 40.0})))
    out = tmp_path / "doe.json"
    assert main(["doe", str(src), "--method", "lhs", "--samples", "4", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert len(doc["runs"]) == 4 and doc["ranking_objective"][0]["variable"] == "UF.z"
    assert "main effects" in capsys.readouterr().out
