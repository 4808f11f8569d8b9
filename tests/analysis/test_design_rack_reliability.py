"""Reliability constraints over rack travel (``[[rack_reliability]]``): the MVFO of the
steering event of the rebuilt geometry, the exact second order at the steered equilibria
against central differences, the constraint Jacobian against central differences of the full
computation, an infeasible problem naming a rack constraint, the reader's refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.special import ndtr

from macpherson.analysis.design import DesignOptions, DesignSetup, run_design
from macpherson.analysis.travel_reliability import first_order_moments
from macpherson.cli.main import main
from macpherson.description.design_problem import parse_design_problem
from macpherson.events.steering import steering_sensitivities, steering_sweep
from macpherson.exceptions import FormatError, ModelError
from macpherson.output.design_report import design_summary, write_design_report
from macpherson.output.io import write_json
from macpherson.sensitivity.direct import build_sensitivity_model
from tests.analysis.design_cases import (
    MOVE_MM,
    MOVE_OVERRIDES,
    central_constraints,
    moved_z,
    rebuilt,
    strut_problem,
    toml,
)

RACK = {
    "characteristics": ["toe", "camber"],
    "over_rack_mm": [-30.0, 30.0],
    "rack_step_mm": 30.0,
    "travel_mm": 20.0,
}


@pytest.fixture(scope="module")
def rack_setup() -> DesignSetup:
    data = strut_problem(packaging={}, rack_reliability=[RACK])
    return DesignSetup(parse_design_problem(data, path="r.toml"))


def test_rack_reliability_is_the_mvfo_of_the_rebuilt_steering_event(rack_setup):
    """At a moved geometry and scaled tolerances: R = 1 - 2 Phi(-b / sigma), sigma^2 =
    sum (a_c std_c)^2 with a the exact sensitivities of the steering event (rack -30, 0,
    +30 mm at +20 mm wheel travel) of the geometry rebuilt from the bundled files, std the
    project's MVFO moments."""
    s = rack_setup
    h = np.array(MOVE_MM)
    T = s.T0 * np.exp(0.2 * np.sin(np.arange(s.T0.size)))
    r = s.rack_reliability(h, T)
    assert [(n, x) for _, n, x, _ in s.rack_rows] == [
        (n, x) for n in ("toe", "camber") for x in (-30.0, 0.0, 30.0)
    ]
    spec, tol = rebuilt("macpherson", MOVE_OVERRIDES)
    sm = build_sensitivity_model(spec, tol)
    st = steering_sweep(sm, np.array([-30.0, 0.0, 30.0]) * 1e-3, travel=20e-3)
    sens = steering_sensitivities(sm, tol, st)
    std = first_order_moments(tol)[0] * (T / s.T0)[[c.variable for c in tol.components]]
    by_hand = []
    for n in ("toe", "camber"):
        sigma = np.sqrt(((sens[n] * std) ** 2).sum(axis=-1))
        by_hand += list(1.0 - 2.0 * ndtr(-tol.limit(n).band / sigma))
    np.testing.assert_allclose(r, by_hand, rtol=1e-9)
    assert 0.5 < r.min() < 0.99  # informative: the rack travel lowers toe's reliability


def test_rack_second_order_matches_central_differences(rack_setup):
    """The exact second order at the steered equilibria against central differences of the
    exact first-order steering sensitivities of rebuilt, re-steered designs."""
    s = rack_setup
    h = np.array([2.0, -3.0, 1.5])
    d_exact = s.rack_second_order(h)
    d_central = DesignSetup(s.problem, method="central", step_mm=0.02).rack_second_order(h)
    assert d_exact.shape == (3, 6, s.n_tc)
    assert np.max(np.abs(d_exact - d_central)) <= 1e-6 * np.max(np.abs(d_central))


def test_rack_constraint_jacobian_matches_central_differences(rack_setup):
    """The rack rows of the constraint Jacobian, hardpoint and tolerance columns, against
    central differences of the full computation (rebuilt, re-solved, re-steered)."""
    s = rack_setup
    z = moved_z(s)
    g, jac = s.constraints(z)
    names = s.constraint_names()
    assert len(names) == g.size
    rows = [i for i, n in enumerate(names) if " at rack " in n]
    assert names[rows[0]] == "reliability of 'toe' at rack -30 mm (wheel travel +20 mm)"
    for j in range(z.size):
        fd = central_constraints(s, z, j, rows=rows)
        scale = max(np.max(np.abs(jac[rows, j])), 1e-3 * np.max(np.abs(jac[rows])))
        assert np.max(np.abs(jac[rows, j] - fd)) <= 1e-6 * scale, j
    assert np.max(np.abs(jac[rows, :3])) > 1e-3


def test_rack_reliability_design_and_infeasible_message(tmp_path, capsys):
    """With the file's tolerances and only caster constrained over wheel travel, toe over
    rack travel cannot reach 0.997 by the tie-rod points' heights: exit 3 naming the rack
    constraint; with the tolerances co-optimized (no effective cap) the design ends feasible
    there, the JSON and the report carrying the rack minima."""
    base = strut_problem(
        packaging={},
        variable=[
            {"hardpoint": h, "components": ["z"], "min_mm": -15.0, "max_mm": 15.0} for h in "TH"
        ],
        reliability={"target": 0.997, "characteristics": ["caster"]},
        rack_reliability=[
            {"characteristics": ["toe"], "over_rack_mm": [-30.0, 30.0], "rack_step_mm": 30.0}
        ],
        tolerances_optimization={"optimize": True, "cost_cap": 1e9},
    )
    fixed = dict(base)
    fixed.pop("tolerances_optimization")
    problem = tmp_path / "rack.toml"
    problem.write_text(toml(fixed), encoding="utf-8")
    status = main(["design", str(problem), "--json", str(tmp_path / "f.json"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 3 and len(err) == 1
    assert (
        err[0].startswith("macpherson design: infeasible: reliability of 'toe' at rack ")
        and "(wheel travel +0 mm) is 0." in err[0]
    )
    p = parse_design_problem(base, path="rack.toml")
    r = run_design(p, options=DesignOptions(max_iter=30))
    assert r.status in ("optimal", "not_converged")
    (key,) = r.optimal.rack_reliability
    assert key == "toe #1"
    assert r.initial.rack_reliability[key][0] < 0.99
    assert r.optimal.rack_reliability[key][0] >= 0.997 - 1e-6
    out = tmp_path / "report"
    write_design_report(r, out)
    write_json(tmp_path / "o.json", design_summary(r))
    summary = json.loads((tmp_path / "o.json").read_text())
    assert set(summary["optimal"]["min_rack_reliability"]["toe #1"]) == {"value", "rack_mm"}
    assert "| toe #1 (rack, MVFO) |" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    ("table", "error", "message"),
    [
        (
            {"over_rack_mm": [30.0, -30.0]},
            FormatError,
            r"r\.toml, \[\[rack_reliability\]\] #1 'over_rack_mm': "
            r"over_rack_mm = \[30\.0, -30\.0\] \(valid: \[from, to\] mm, from < to\)",
        ),
        (
            {"over_rack_mm": [-30.0, 30.0], "characteristics": ["steer"]},
            FormatError,
            r"characteristics = \['steer'\] \(valid: limited characteristics of the steering event",
        ),
        (
            {"over_rack_mm": [-30.0, 30.0], "at_mm": 0.0},
            FormatError,
            r"\[\[rack_reliability\]\] #1: unknown key 'at_mm'",
        ),
        (
            {"over_rack_mm": [-30.0, 30.0], "characteristics": ["kpi"]},
            ModelError,
            r"r\.toml: \[\[rack_reliability\]\] #1: 'kpi' has no band in .* \[limits\] or is not "
            r"a characteristic of the steering event \(valid: toe, camber, caster\)",
        ),
    ],
)
def test_rack_reliability_refusals(table, error, message):
    data = strut_problem(packaging={}, rack_reliability=[table])
    with pytest.raises(error, match=message):
        DesignSetup(parse_design_problem(data, path="r.toml"))
