"""Geometry design (``macpherson design``): gradients against central differences of the full
nonlinear computation, the optimum re-solved from scratch, the infeasible problem's message."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from macpherson.analysis import reliability as ra
from macpherson.analysis.design import DesignOptions, DesignSetup, design_spec, run_design
from macpherson.cli.main import main
from macpherson.description.design_problem import parse_design_problem, read_design_problem
from macpherson.description.tolerances import parse_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.solve.sweep import sweep
from tests.analysis.design_cases import (
    EXAMPLES,
    MOVE_MM,
    MOVE_OVERRIDES,
    central_constraints,
    central_objective,
    dw_problem,
    moved_z,
    optimal_overrides,
    rebuilt,
    strut_problem,
    toml,
)

_DEG = 180.0 / np.pi


@pytest.fixture(scope="module")
def strut_setup() -> DesignSetup:
    return DesignSetup(parse_design_problem(strut_problem(), path="strut.toml"))


def test_gradients_match_central_differences_of_the_full_computation(strut_setup):
    """Objective gradient (exact, eq. 15) and constraint Jacobian (reliability with second
    order by central differences of exact sensitivities, cost, box, length) against central
    differences of the full nonlinear computation: every side rebuilds the suspension with the
    points moved, re-solves it and recomputes its exact first-order sensitivities."""
    s = strut_setup
    z = moved_z(s)
    f, grad, _ = s.objective(z)
    g, jac = s.constraints(z)
    assert jac.shape == (g.size, z.size)
    for j in range(z.size):  # steps: mm for the hardpoints, log(T) for the tolerances
        fd_f = central_objective(s, z, j)
        fd_g = central_constraints(s, z, j)
        assert grad[j] == pytest.approx(fd_f, rel=1e-5, abs=1e-9 * abs(f))
        scale = max(np.max(np.abs(jac[:, j])), 1e-12)
        assert np.max(np.abs(jac[:, j] - fd_g)) <= 1e-5 * scale, j
    assert np.max(np.abs(jac[:, :3])) > 0.01  # the hardpoint columns are not trivially zero


def test_exact_second_order_matches_central_differences(strut_setup):
    """Direct differentiation of eq. 15 (the default) against central differences of the
    exact first-order sensitivities of rebuilt, re-solved designs: T and H move the tie rod's
    length direction too (its correction term is checked here)."""
    s = strut_setup
    h = np.array([1.0, 2.0, -1.0])
    exact = s.second_order(h)
    central = DesignSetup(s.problem, method="central", step_mm=0.02).second_order(h)
    assert s.method == "exact"
    scale = np.max(np.abs(central), axis=(0, 1, 2))
    err = np.max(np.abs(exact - central), axis=(0, 1, 2))
    big = scale > 1e-9 * scale.max()
    assert np.all(err[big] <= 1e-6 * scale[big])
    assert np.max(np.abs(exact[..., 0])) > 1e-3  # the tie-rod length's column is not empty


def test_length_direction_correction_is_its_own_term(strut_setup):
    """The tie rod's length sensitivity is its closure point's along the rod, and the point's
    motion across the rod does nothing (a two-ball-joint rod): the correction term vanishes
    here, so the exact second order is the fixed-site one."""
    s = strut_setup
    ev = s.evaluate(np.zeros(3))
    spec, _, tol, _, _, helpers, full = ev.model
    c = next(x for x in spec.closures if x.name == "H")
    u = np.asarray(c.p_bq) / np.linalg.norm(c.p_bq)
    for n in s.names:
        a_e = full[n][:, helpers[0]]
        np.testing.assert_allclose(full[n][:, 0], a_e @ u, atol=1e-12 * np.abs(a_e).max())
        np.testing.assert_allclose(a_e, np.outer(a_e @ u, u), atol=1e-12 * np.abs(a_e).max())


def test_second_order_step_independence(strut_setup):
    """The central-difference second order does not depend on its step (0.02 to 0.2 mm)."""
    s = strut_setup
    h = np.array([1.0, 2.0, -1.0])
    p = s.problem
    coarse = DesignSetup(p, step_mm=0.2, method="central").second_order(h)
    fine = DesignSetup(p, step_mm=0.02, method="central").second_order(h)
    assert np.max(np.abs(coarse - fine)) <= 1e-4 * np.max(np.abs(fine))


def test_reliability_is_the_projects_mvfo(strut_setup):
    """The constraint's reliability at a moved geometry equals mvfo_over_travel on that
    geometry rebuilt from the files (tolerance nominals following the move)."""
    s = strut_setup
    h = np.array(MOVE_MM)
    r = s.reliability(h, s.T0)
    spec, tol = rebuilt("macpherson", MOVE_OVERRIDES)
    sens = sensitivity_sweep(build_sensitivity_model(spec, tol), tol, s.travel)
    tr = ra.mvfo_over_travel(sens)
    for i, n in enumerate(s.names):
        np.testing.assert_allclose(r[i], tr[n].reliability, rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def dw_run(tmp_path_factory):
    """The double-wishbone problem solved through the CLI (report folder and JSON)."""
    d = tmp_path_factory.mktemp("dw")
    problem = d / "dw.toml"
    problem.write_text(toml(dw_problem()), encoding="utf-8")
    status = main(
        [
            "design",
            str(problem),
            "--out",
            str(d / "report"),
            "--json",
            str(d / "dw.json"),
            "--quiet",
        ]
    )
    return status, json.loads((d / "dw.json").read_text()), d


def test_optimum_resolved_from_scratch(dw_run):
    """The reported optimal hardpoints, rebuilt from the bundled files and re-solved with a
    plain sweep and the project's MVFO, give the reported objective and reliabilities."""
    status, out, _ = dw_run
    assert status == 0 and out["status"] == "optimal"
    opt, ini = out["optimal"], out["initial"]
    assert opt["objective"] < 1e-6 * ini["objective"]  # -18 deg/m reached
    spec, tol = rebuilt("double_wishbone", optimal_overrides(opt))
    sm = build_sensitivity_model(spec, tol)
    travel = np.array(out["travel_mm"]) * 1e-3
    gain = sweep(sm, [0.0]).values["camber_gain"][0] * _DEG
    assert (gain + 18.0) ** 2 == pytest.approx(opt["objective"], abs=1e-9)
    tr = ra.mvfo_over_travel(sensitivity_sweep(sm, tol, travel))
    for n in ("camber", "caster"):
        assert tr[n].min_value == pytest.approx(opt["min_reliability"][n]["value"], rel=1e-9)
        assert tr[n].min_value >= 0.997 - 1e-9
        assert tr[n].min_travel * 1e3 == pytest.approx(opt["min_reliability"][n]["travel_mm"])
    # the follower moved with its leader; x untouched
    d_uf = np.subtract(opt["hardpoints_mm"]["UF"], ini["hardpoints_mm"]["UF"])
    d_ur = np.subtract(opt["hardpoints_mm"]["UR"], ini["hardpoints_mm"]["UR"])
    np.testing.assert_allclose(d_uf, d_ur, atol=1e-9)
    assert d_uf[0] == 0.0 and d_uf[1] == 0.0 and abs(d_uf[2]) > 1.0


def test_output_json_and_report(dw_run):
    _, out, d = dw_run
    for key in ("initial", "optimal"):
        assert set(out[key]) >= {"objective", "min_reliability", "hardpoints_mm"}
        assert "tolerances" not in out[key]  # not co-optimized
        assert set(out[key]["min_reliability"]["camber"]) == {"value", "travel_mm"}
    assert out["history"][0]["iteration"] == 0 and len(out["history"]) >= 2
    assert out["history"][-1]["objective"] == pytest.approx(out["optimal"]["objective"])
    assert sorted(p.name for p in (d / "report").iterdir()) == sorted(
        [
            "report.md",
            "design.json",
            "fig_curves.png",
            "fig_reliability.png",
            "fig_history.png",
            "viewer.html",
        ]
    )
    assert "| UF |" in (d / "report" / "report.md").read_text()


def test_infeasible_names_the_binding_constraint(tmp_path, capsys):
    """With the file's tolerances the double wishbone's toe reaches 0.953 at -50 mm and the
    upper arm's axis cannot fix it: exit 3, one line naming the toe constraint."""
    problem = tmp_path / "dw.toml"
    data = dw_problem(reliability={"target": 0.997, "characteristics": ["toe", "camber"]})
    problem.write_text(toml(data), encoding="utf-8")
    status = main(["design", str(problem), "--json", str(tmp_path / "o.json"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 3
    assert len(err) == 1
    assert err[0].startswith("macpherson design: infeasible: reliability of 'toe' at -50 mm")
    assert json.loads((tmp_path / "o.json").read_text())["status"] == "infeasible"


def test_strut_example_reads():
    p = read_design_problem(EXAMPLES / "geometry_rbdo.toml")
    assert p.variables == ("T.x", "T.y", "T.z", "H.x", "H.y", "H.z")
    assert p.optimize_tolerances and p.cost_cap == "min_cost"
    assert p.reliability_names == ("toe", "camber", "caster")
    q = read_design_problem(EXAMPLES / "geometry_rbdo_double_wishbone.toml")
    assert [c.key for c in q.coordinates] == ["UF.y", "UF.z", "UR.y", "UR.z"]


def test_run_design_strut_improves_bump_steer():
    """The small strut problem (tolerances co-optimized under the min-cost cap): bump steer
    reduced (the box holds H.z >= 140 mm: it ends on that face), every reliability at target,
    the cost within the cap, the box and length kept."""
    p = parse_design_problem(strut_problem(), path="strut.toml")
    r = run_design(p, options=DesignOptions(max_iter=40))
    assert r.status in ("optimal", "not_converged")
    assert r.optimal.objective < 0.8 * r.initial.objective
    assert all(v >= 0.997 - 1e-6 for v, _ in r.optimal.min_reliability.values())
    assert r.optimal.cost <= r.cost_cap * (1 + 1e-6)
    h = r.optimal.hardpoints_mm["H"]
    assert 1090 - 1e-6 <= h[0] <= 1120 + 1e-6 and 140 - 1e-6 <= h[2] <= 170 + 1e-6
    assert h[2] == pytest.approx(140.0, abs=1e-3)  # the binding face
    t = np.array(r.optimal.hardpoints_mm["T"])
    assert np.linalg.norm(np.array(h) - t) >= 330 - 1e-6
    # the optimum rebuilt from the bundled files (design_spec: the reported hardpoints) and
    # re-solved from scratch: the reported bump steer and MVFO reliabilities at the optimal
    # tolerances
    spec, data = design_spec(p, r.optimal)
    tol = parse_tolerances(data, spec, path="macpherson.tolerances.toml")
    travel = p.travel_mm * 1e-3
    sens = sensitivity_sweep(build_sensitivity_model(spec, tol), tol, travel)
    toe = sens.sweep.values["toe"] * _DEG
    change = toe - toe[list(p.travel_mm).index(0.0)]
    assert np.mean(change**2) == pytest.approx(r.optimal.objective, rel=1e-9, abs=1e-12)
    T = np.array([r.optimal.tolerances[n] for n in tol.names])
    mvfo = ra.mvfo_over_travel(sens, tolerances=T)
    for n in ("toe", "camber", "caster"):
        assert mvfo[n].min_value == pytest.approx(r.optimal.min_reliability[n][0], rel=1e-9)


@pytest.fixture(scope="module")
def rotation_setup() -> DesignSetup:
    """D (the strut's cylindrical joint, with its conical clearance: rotations about axes
    through D) moved in x, y and z."""
    data = strut_problem(
        variable=[{"hardpoint": "D", "components": ["x", "y", "z"], "min_mm": -5.0, "max_mm": 5.0}],
        packaging={},
    )
    return DesignSetup(parse_design_problem(data, path="d.toml"))


def test_rotation_tolerance_at_a_moved_point_exact_second_order(rotation_setup):
    """Moving D moves the conical clearance's axes: the exact second order (with the axis
    move, DesignGeometry.rotation_turns) agrees with central differences of the exact
    first-order sensitivities of rebuilt, re-solved designs in every component; without the
    axis-move term the conical clearance's columns are wrong by their own size."""
    s = rotation_setup
    assert s.method == "exact" and s.notes == [] and s.rotation_joints == ("D_slide",)
    h = np.array([1.0, -0.5, 0.7])
    d_exact = s.second_order(h)
    d_central = DesignSetup(s.problem, method="central", step_mm=0.02).second_order(h)
    conical = [i for i, c in enumerate(s.tol0.components) if c.name.startswith("cyl_D_conical")]
    assert len(conical) == 2
    for c in range(s.n_tc):
        scale = np.max(np.abs(d_central[..., c]))
        if scale > 1e-6:  # the kinematic columns (the rates' are ~1e-9 and below)
            assert np.max(np.abs(d_exact[..., c] - d_central[..., c])) <= 1e-6 * scale, c
    plain = DesignSetup(s.problem)
    plain.rotation_turns = lambda ev: []
    d_plain = plain.second_order(h)
    for c in conical:
        scale = np.max(np.abs(d_central[..., c]))
        assert np.max(np.abs(d_plain[..., c] - d_central[..., c])) > 0.5 * scale


def test_rotation_tolerance_constraint_jacobian_matches_central_differences(rotation_setup):
    """The reliability constraints' D columns against central differences of the full
    computation (each side rebuilt with D moved, re-solved, its sensitivities recomputed)."""
    s = rotation_setup
    z = moved_z(s, (1.0, -0.5, 0.7))
    _, jac = s.constraints(z)
    n = len(s.names) * s.travel.size
    for j in range(3):
        fd = central_constraints(s, z, j, h=0.02, rows=slice(None, n))
        assert np.max(np.abs(jac[:n, j] - fd)) <= 1e-6 * np.max(np.abs(jac[:n, j])), j


def test_length_direction_term_where_it_matters(tmp_path):
    """A length tolerance on the knuckle's side of H (from the knuckle origin B: the knuckle
    cannot turn it away) makes the direction term non-zero when H moves: the exact second
    order with it agrees with central differences of rebuilt designs, without it it does not."""
    text = (Path(__file__).resolve().parents[2] / "urdf" / "macpherson.tolerances.toml").read_text()
    assert 'element = "H:B"            # ball closure H' in text
    text = text.replace('element = "H:B"            # ball closure H', 'element = "H:A"  # H', 1)
    text = text.replace("nominal = 346.75", "nominal = 223.4169", 1)
    tol = tmp_path / "ha.tolerances.toml"
    tol.write_text(text, encoding="utf-8")
    data = strut_problem(
        tolerances=str(tol),
        variable=[{"hardpoint": "H", "components": ["x", "z"], "min_mm": -5.0, "max_mm": 5.0}],
        packaging={},
    )
    p = parse_design_problem(data, path="ha.toml")
    exact = DesignSetup(p)
    h = np.array([1.0, -1.0])
    d_exact = exact.second_order(h)
    d_central = DesignSetup(p, method="central", step_mm=0.02).second_order(h)
    ev = exact.evaluate(h)
    spec, _, _, _, _, helpers, full = ev.model
    c = next(x for x in spec.closures if x.name == "H")
    u = np.asarray(c.p_ap) / np.linalg.norm(c.p_ap)
    a_e = full["toe"][:, helpers[0]]
    assert np.max(np.abs(a_e - np.outer(a_e @ u, u))) > 1e-3 * np.abs(a_e).max()  # not a rod
    scale = np.max(np.abs(d_central[..., 0]))
    assert np.max(np.abs(d_exact[..., 0] - d_central[..., 0])) <= 1e-6 * scale


def test_a_design_that_does_not_assemble_is_named():
    """A move that puts the steering arm 400 mm up: the sweep fails, and the error says which
    design."""
    from macpherson.exceptions import AssemblyError

    s = DesignSetup(parse_design_problem(strut_problem(packaging={}), path="s.toml"))
    with pytest.raises(
        AssemblyError,
        match=r"s\.toml: the design with moves \(T\.z \+0, H\.x -200, H\.z \+400\) mm",
    ):
        s.evaluate(np.array([0.0, -200.0, 400.0]))
