"""FORM reliability constraints of the geometry design: the parametric sensitivities against
central differences of FORM re-solved on rebuilt geometries, FORM against MVFO where the limit
state is nearly linear, FORM against the project's position FORM, the file's refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from macpherson.analysis.design import DesignSetup
from macpherson.analysis.position_reliability import form_at
from macpherson.cli.main import main
from macpherson.description.design_problem import parse_design_problem, read_design_problem
from macpherson.exceptions import FormatError, ModelError
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel
from macpherson.solve.sweep import sweep
from tests.analysis.design_cases import (
    EXAMPLES,
    MOVE_MM,
    MOVE_OVERRIDES,
    central_constraints,
    moved_z,
    optimal_overrides,
    rebuilt,
)


def form_problem(**extra) -> dict:
    """The strut's tie-rod points (T.z, H.x, H.z), toe reliability by FORM, two positions,
    tolerances co-optimized."""
    data = {
        "suspension": "macpherson",
        "travel": {"from_mm": -40.0, "to_mm": 0.0, "step_mm": 40.0},
        "variable": [
            {"hardpoint": "T", "components": ["z"], "min_mm": -15.0, "max_mm": 15.0},
            {"hardpoint": "H", "components": ["x", "z"], "min_mm": -15.0, "max_mm": 15.0},
        ],
        "target": [{"characteristic": "toe", "change": True, "value": 0.0, "over_mm": [-40, 0]}],
        "reliability": {
            "target": 0.997,
            "characteristics": ["toe", "camber"],
            "method": {"toe": "form"},
        },
        "tolerances_optimization": {"optimize": True, "cost_cap": 1e9},
    }
    data.update(extra)
    return data


@pytest.fixture(scope="module")
def form_setup() -> DesignSetup:
    return DesignSetup(parse_design_problem(form_problem(), path="form.toml"))


def test_form_gradient_matches_central_differences_of_refitted_form(form_setup):
    """d(2 log beta_eq)/dz by FORM's parametric sensitivity (exact design sensitivities at
    the design point) against central differences of FORM re-solved on the rebuilt, re-solved
    geometries (hardpoints) and on the rescaled random vector (tolerances)."""
    s = form_setup
    npos = s.travel.size
    z = moved_z(s)
    g, jac = s.constraints(z)
    rows = np.arange(npos)  # toe is the first characteristic: the FORM rows
    assert s.form_rows == [0]
    for j in range(z.size):
        fd = central_constraints(s, z, j, rows=rows)
        scale = max(np.max(np.abs(jac[rows, j])), 1e-3 * np.max(np.abs(jac[rows])))
        assert np.max(np.abs(jac[rows, j] - fd)) <= 2e-4 * scale, (j, jac[rows, j], fd)
    assert np.max(np.abs(jac[rows, :3])) > 1e-3  # the hardpoint columns are not empty


def test_form_is_the_projects_position_form(form_setup):
    """The constraint's FORM reliability at a moved geometry equals the project's nonlinear
    position FORM (macpherson.analysis.position_reliability.form_at) on that geometry rebuilt
    from the files."""
    s = form_setup
    h = np.array(MOVE_MM)
    r = s.reliability(h, s.T0)
    spec, tol = rebuilt("macpherson", MOVE_OVERRIDES)
    sm = build_sensitivity_model(spec, tol)
    sw = sensitivity_sweep(sm, tol, s.travel).sweep
    band = tol.limit("toe").band
    for p, x in enumerate(s.travel):
        pm = PositionModel(sm, tol, float(x), q_guess=sw.q[p], lam_guess=sw.lam[p])
        c0 = sw.values["toe"][p]
        est = form_at(pm, "toe", c0 - band, c0 + band, form_tol=1e-8)[0]
        assert r[0, p] == pytest.approx(est.reliability, rel=1e-7)


def test_form_agrees_with_mvfo_where_nearly_linear(form_setup):
    """Tolerances at a tenth of the file's: the limit state is nearly linear over the design
    point's reach, and the FORM constraint and its gradient equal the MVFO ones (which the
    same setup gives for toe with method = "mvfo") to the nonlinearity's order."""
    s = form_setup
    mvfo = DesignSetup(
        parse_design_problem(
            form_problem(reliability={"target": 0.997, "characteristics": ["toe", "camber"]}),
            path="mvfo.toml",
        )
    )
    npos = s.travel.size
    for scale, tol in ((0.1, 2e-3), (1.0, 3e-2)):
        z = s.z0()
        z[:3] = [1.0, -1.0, 2.0]
        z[3:] = np.log(scale)
        gf, jf = s.constraints(z)
        gm, jm = mvfo.constraints(z)
        rows = np.arange(npos)
        np.testing.assert_allclose(gf[npos:], gm[npos:], rtol=1e-12)  # camber: MVFO in both
        assert np.max(np.abs(gf[rows] - gm[rows])) <= tol * np.max(np.abs(gm[rows])) + tol
        big = np.abs(jm[rows]).max()
        assert np.max(np.abs(jf[rows] - jm[rows])) <= 10 * tol * big
    # and they differ at the file's tolerances by more than round-off: FORM is not MVFO
    z = s.z0()
    assert (
        np.max(
            np.abs(
                s.constraints(z, jacobian=False)[rows] - mvfo.constraints(z, jacobian=False)[rows]
            )
        )
        > 1e-6
    )


def test_method_refusals(tmp_path):
    with pytest.raises(FormatError, match=r"method = 'sorm' \(valid: 'mvfo', 'form'"):
        parse_design_problem(form_problem(reliability={"method": "sorm"}), path="m.toml")
    with pytest.raises(FormatError, match=r"method\.toe = 'monte-carlo' \(valid"):
        parse_design_problem(
            form_problem(reliability={"method": {"toe": "monte-carlo"}}), path="m.toml"
        )
    with pytest.raises(ModelError, match=r"method\.caster: not a constrained characteristic"):
        DesignSetup(
            parse_design_problem(
                form_problem(
                    reliability={"characteristics": ["toe"], "method": {"caster": "form"}}
                ),
                path="m.toml",
            )
        )
    with pytest.raises(
        ModelError,
        match=r"^m\.toml: FORM reliability constraints need the exact design sensitivities at "
        r"the perturbed designs: second_order = 'central'$",
    ):
        DesignSetup(parse_design_problem(form_problem(), path="m.toml"), method="central")


def test_form_gradient_with_a_rotation_tolerance_at_a_moved_point():
    """D (with the conical clearance, rotations about axes through D) moved in x, y, z: the
    FORM constraints' gradient (the axis move at the design point's finite rotation,
    design_form.axis_move) against central differences of FORM re-solved on the rebuilt
    geometries; without the axis-move term it is wrong (D.z by its own size)."""
    data = form_problem(
        variable=[{"hardpoint": "D", "components": ["x", "y", "z"], "min_mm": -5.0, "max_mm": 5.0}]
    )
    s = DesignSetup(parse_design_problem(data, path="d.toml"))
    z = moved_z(s, (1.0, -0.5, 0.7))
    _, jac = s.constraints(z)
    rows = np.arange(s.travel.size)
    conical = [i for i, c in enumerate(s.tol0.components) if c.name.startswith("cyl_D_conical")]
    assert np.min(np.abs(s.form.state(*s.split(z)).u_star[..., conical])) > 1e-3  # turned
    for j in range(3):
        fd = central_constraints(s, z, j, h=0.02, rows=rows)
        assert np.max(np.abs(jac[rows, j] - fd)) <= 1e-6 * np.max(np.abs(jac[rows, j])), j
    plain = DesignSetup(parse_design_problem(data, path="d.toml"))
    plain.rotation_turns = lambda ev: []
    _, jac_plain = plain.constraints(z)
    assert np.max(np.abs(jac_plain[rows, 2] - jac[rows, 2])) > 0.5 * np.max(np.abs(jac[rows, 2]))


def test_form_example_reads_and_is_the_mvfo_example_with_form():
    """examples/geometry_rbdo_double_wishbone_form.toml is the MVFO double-wishbone example
    with every reliability constraint by FORM."""
    form = read_design_problem(EXAMPLES / "geometry_rbdo_double_wishbone_form.toml")
    mvfo = read_design_problem(EXAMPLES / "geometry_rbdo_double_wishbone.toml")
    assert form.reliability_method == "form" and mvfo.reliability_method == "mvfo"
    assert [form.method_of(n) for n in form.reliability_names] == ["form"] * 3

    def lines(name: str) -> list[str]:
        text = (EXAMPLES / name).read_text(encoding="utf-8")
        return [x.split("#")[0].strip() for x in text.splitlines() if x.split("#")[0].strip()]

    assert [x for x in lines(Path(form.path).name) if x != 'method = "form"'] == lines(
        Path(mvfo.path).name
    )


@pytest.fixture(scope="module")
def dw_form_run(tmp_path_factory):
    """The FORM double-wishbone example reduced to two positions (-50 mm, where every
    minimum is, and 0), solved through the CLI."""
    d = tmp_path_factory.mktemp("dwform")
    text = (EXAMPLES / "geometry_rbdo_double_wishbone_form.toml").read_text(encoding="utf-8")
    assert "step_mm = 10.0" in text and "to_mm = 50.0" in text
    text = text.replace("step_mm = 10.0", "step_mm = 50.0").replace("to_mm = 50.0", "to_mm = 0.0")
    problem = d / "dw_form.toml"
    problem.write_text(text, encoding="utf-8")
    status = main(["design", str(problem), "--json", str(d / "o.json"), "--quiet"])
    return status, json.loads((d / "o.json").read_text())


def test_form_optimum_resolved_from_scratch(dw_form_run):
    """The reported optimal hardpoints and tolerances, rebuilt from the bundled files and
    re-solved from scratch (a plain sweep for the objective; the project's position FORM,
    both tails on the full nonlinear model, for the reliabilities) reproduce the reported
    objective and FORM reliabilities; every constraint holds and the cost is at most the cap."""
    status, out = dw_form_run
    assert status == 0 and out["status"] == "optimal"
    opt, ini = out["optimal"], out["initial"]
    assert opt["objective"] < 1e-6 * ini["objective"]
    assert ini["min_reliability"]["toe"]["value"] < 0.99  # the tolerances had to change
    spec, tol = rebuilt("double_wishbone", optimal_overrides(opt))
    sm = build_sensitivity_model(spec, tol)
    sw = sweep(sm, [0.0])
    gain = sw.values["camber_gain"][0] * 180.0 / np.pi
    rc = sw.values["roll_centre_height"][0] * 1e3
    rc_out = max(rc - 90.0, 0.0) + min(rc - 60.0, 0.0)
    assert (gain + 20.0) ** 2 + 0.01 * rc_out**2 == pytest.approx(opt["objective"], abs=1e-9)
    T = np.array([opt["tolerances"][n] for n in tol.names])
    assert float(np.sum([v.cost_weight for v in tol.variables] / T)) <= out["cost_cap"] * (1 + 1e-9)
    travel = np.array(out["travel_mm"]) * 1e-3
    sens = sensitivity_sweep(sm, tol, travel).sweep
    for n in ("toe", "camber", "caster"):
        band = tol.limit(n).band
        r = []
        for p, x in enumerate(travel):
            pm = PositionModel(sm, tol, float(x), q_guess=sens.q[p], lam_guess=sens.lam[p])
            c0 = sens.values[n][p]
            r.append(form_at(pm, n, c0 - band, c0 + band, tolerances=T)[0].reliability)
        p = int(np.argmin(r))
        assert r[p] == pytest.approx(opt["min_reliability"][n]["value"], rel=1e-7)
        assert travel[p] * 1e3 == pytest.approx(opt["min_reliability"][n]["travel_mm"])
        assert r[p] >= 0.997 - 1e-6
