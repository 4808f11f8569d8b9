"""K&C events against hand-checkable cases: the compliance matrix against finite-difference
loading and the wheel rate, load sweeps against the compliance matrix, the steering ratio
against finite differences and the steering-arm geometry, the instant centre against the arm
lines of a double wishbone where that construction is exact."""

from __future__ import annotations

import numpy as np
import pytest

import macpherson as mp
from macpherson.characteristics.screw import screw_geometry
from macpherson.description.vehicle import load_vehicle
from macpherson.events.compliance import compliance_matrix, compliance_sensitivities
from macpherson.events.loads import load_sensitivities, load_sweep
from macpherson.events.steering import (
    CENTRED_STEER,
    steering_ratio_sensitivities,
    steering_sensitivities,
    steering_sweep,
)
from macpherson.solve.equilibrium import solve_equilibrium, wheel_centre_height
from macpherson.solve.newton import NewtonOptions

from ..kc_fixtures import P, planar_double_wishbone


@pytest.fixture(scope="module")
def strut(strut_spec):
    return mp.build_model(strut_spec, mode="compliant")


def test_free_vertical_compliance_is_inverse_wheel_rate(strut):
    c = compliance_matrix(strut, travel=0.02)
    rate = mp.sweep(strut, [0.02]).values["wheel_rate"][0]
    assert c[2, 2] == pytest.approx(1.0 / rate, rel=1e-6)
    # holding the height conditions the free compliance on dz = 0 (Schur complement)
    held = compliance_matrix(strut, travel=0.02, hold_height=True)
    cond = c - np.outer(c[:, 2], c[2, :]) / c[2, 2]
    assert np.allclose(held, cond, rtol=1e-6, atol=1e-12 * np.abs(c).max())
    assert np.allclose(c, c.T, rtol=1e-6, atol=1e-12 * np.abs(c).max())  # reciprocity


def test_held_compliance_vs_finite_difference_loading(strut):
    held = compliance_matrix(strut, hold_height=True)
    sd = strut.create_data()
    z0 = wheel_centre_height(strut, sd, strut.q0)
    eq0 = solve_equilibrium(strut, sd, 0.0)
    import pinocchio as pin

    def response(loads):
        eq = solve_equilibrium(
            strut,
            sd,
            0.0,
            q=eq0.q,
            lam=eq0.lam,
            z_design=z0,
            loads=loads,
            options=NewtonOptions(tol_force=1e-10, tol_position=1e-14),
        )
        pin.forwardKinematics(strut.model, sd.data, eq.q)
        m = sd.data.oMi[strut.wheel_centre.joint]
        return m.act(strut.wheel_centre.point), m.rotation.copy()

    _, r0 = response(np.zeros((2, 6)))
    for k, h in ((0, 50.0), (1, 50.0), (3, 5.0), (4, 5.0), (5, 5.0)):
        lp, lm = np.zeros((2, 6)), np.zeros((2, 6))
        lp[1, k], lm[1, k] = h, -h
        (ep, rp), (em, rm) = response(lp), response(lm)
        dpos = (ep - em) / (2 * h)
        drot = (pin.log3(rp @ r0.T) - pin.log3(rm @ r0.T)) / (2 * h)
        col = np.concatenate([dpos, drot])
        assert np.allclose(held[:, k], col, rtol=1e-4, atol=1e-5 * np.abs(held[:, k]).max())


def test_lateral_load_sweep_matches_compliance(strut):
    """Small loads: the wheel-centre deflection slope of a contact-patch lateral force equals
    the held compliance applied to the equivalent wheel-centre wrench."""
    ls = load_sweep(strut, "lateral", np.linspace(-100.0, 100.0, 5))
    held = compliance_matrix(strut, hold_height=True)
    sd = strut.create_data()
    eq = solve_equilibrium(strut, sd, 0.0)
    import pinocchio as pin

    pin.forwardKinematics(strut.model, sd.data, eq.q)
    m = sd.data.oMi[strut.wheel_centre.joint]
    centre = m.act(strut.wheel_centre.point)
    contact = m.act(strut.contact_patch.point)
    f = np.array([0.0, -1.0, 0.0])  # ISO +y (left) per newton
    wrench = np.concatenate([f, np.cross(contact - centre, f)])
    pred = held @ wrench
    got = np.array([ls.slopes["centre_x"], ls.slopes["centre_y"], ls.slopes["centre_z"]])
    assert np.allclose(got, pred[:3], rtol=2e-3, atol=1e-3 * np.abs(pred[:3]).max())


def test_load_kinds_and_errors(strut):
    al = load_sweep(strut, "aligning", [-20.0, 0.0, 20.0])
    assert np.all(np.isfinite(al.values["toe"]))
    assert al.slopes["centre_z"] == pytest.approx(0.0, abs=1e-12)  # height held
    with pytest.raises(mp.ModelError, match="load kind 'side' is not one of"):
        load_sweep(strut, "side", [0.0, 1.0])
    with pytest.raises(mp.ModelError, match="at least two finite levels"):
        load_sweep(strut, "lateral", [1.0])


def test_steering_ratio_vs_finite_differences_and_geometry(strut):
    h = 1e-4
    st = steering_sweep(strut, np.array([-h, 0.0, h]))
    fd = (2 * h) / (st.steer[2] - st.steer[0])
    assert st.ratio == pytest.approx(fd, rel=1e-5)
    # geometry: rack motion / steering-arm rotation ~ the perpendicular lever arm of the tie
    # rod about the steer axis (B->C), projected on the rack direction
    b, c, h_pt, t = (
        np.array(x) * 1e-3
        for x in ((975.4, 693.3, -26), (1000, 551, 605), (1102, 641, 150.5), (1136, 296, 158))
    )
    k = (c - b) / np.linalg.norm(c - b)
    rod = (h_pt - t) / np.linalg.norm(h_pt - t)
    lever = np.cross(k, h_pt - b)  # velocity of H per unit steer rotation
    ratio_geo = (lever @ rod) / rod[1]  # rack travel (along y) giving that rod motion
    assert abs(st.ratio) == pytest.approx(abs(ratio_geo), rel=0.1)


def test_ackermann_needs_symmetric_rack(strut):
    st = steering_sweep(strut, np.array([-0.02, 0.0, 0.02]))
    outer = st.steer > CENTRED_STEER  # a steer within rounding of zero is centred
    assert abs(st.steer[1]) <= CENTRED_STEER  # rack 0 steers by rounding only
    assert np.all(np.isfinite(st.ackermann_error[outer]))
    assert np.all(np.isnan(st.ackermann_error[~outer]))


def test_no_rack_raises():
    spec = planar_double_wishbone()
    with pytest.raises(mp.ModelError, match="no <sus:rack>"):
        steering_sweep(mp.build_model(spec), np.array([0.0]))


def test_instant_centre_is_arm_line_intersection():
    spec = planar_double_wishbone()
    sm = mp.build_model(spec, mode="kinematic")
    res = mp.sweep(sm, [0.0])
    g = screw_geometry(sm, res)

    def line_intersection(a1, b1, a2, b2):
        m = np.array([b1 - a1, a2 - b2]).T
        t = np.linalg.solve(m, a2 - a1)
        return a1 + t[0] * (b1 - a1)

    yz = {k: P[k][1:] for k in P}
    ic = line_intersection(yz["LF"], yz["BL"], yz["UF"], yz["BU"])
    assert np.allclose([g["fv_ic_y"][0], g["fv_ic_z"][0]], ic, atol=1e-9)
    # roll centre: the line from the contact patch through the IC, at the centre line
    p = np.array([P["E"][1], P["E"][2] - 0.3])
    rc = p[1] + (ic[1] - p[1]) * (0.0 - p[0]) / (ic[0] - p[0]) - p[1]
    assert g["roll_centre_height"][0] == pytest.approx(rc, abs=1e-9)
    # swing arms: horizontal (default) and the straight patch-to-IC distance, IC inboard positive
    side = sm.side
    assert g["fvsa_length"][0] == pytest.approx(side * (p[0] - ic[0]), abs=1e-9)
    inclined = np.sign(side * (p[0] - ic[0])) * np.hypot(*(ic - p))
    assert g["fvsa_length_inclined"][0] == pytest.approx(inclined, abs=1e-9)
    assert abs(g["fvsa_length_inclined"][0]) > abs(g["fvsa_length"][0])


def test_vehicle_file_errors(tmp_path):
    bad = tmp_path / "v.toml"
    bad.write_text("wheelbase_mm = -5\n")
    with pytest.raises(mp.ModelError, match=r"v\.toml: wheelbase_mm = -5 must be positive"):
        load_vehicle(bad)
    bad.write_text('axle = "middle"\n')
    with pytest.raises(mp.ModelError, match="axle = 'middle' must be 'front' or 'rear'"):
        load_vehicle(bad)


def _perturbed_start(sm, tol, k, h):
    c = tol.components[k]
    q, rates = sm.q0.copy(), None
    if c.site is not None:
        q[sm.model.joints[sm.model.getJointId("param:" + c.site.name)].idx_q] += h
    else:
        kt = np.array([b.kt for b in sm.bushings])
        kr = np.array([b.kr for b in sm.bushings])
        i = [b.name for b in sm.bushings].index(c.bushing)
        for ax in c.axes:
            (kt if c.translational else kr)[i, ax] += h
        rates = (kt, kr)
    return q, rates


TIGHT = {"options": NewtonOptions(tol_force=1e-10, tol_position=1e-14)}


@pytest.mark.parametrize(
    "name", ["tie_rod_length", "lower_arm_Fy", "bush_C_radial", "bush_A_conical"]
)
def test_compliance_steer_sensitivity_vs_fd(strut_spec, name):
    """The lateral-force compliance steer (least-squares slope of toe over the load sweep) is
    a characteristic like toe: its design sensitivity is exact (eq. 15 at each loaded
    equilibrium) and agrees with central differences of re-solved perturbed designs."""
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    from ..conftest import URDF_DIR

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    loads = np.linspace(-3000.0, 3000.0, 5)
    _, slopes = load_sensitivities(sm, tol, load_sweep(sm, "lateral", loads))
    v = tol.variables[tol.names.index(name)]
    k = v.components[0]
    h = 1e-6 if tol.components[k].site is not None else 1e-5 * v.nominal * v.factor
    (qp, rp), (qm, rm) = _perturbed_start(sm, tol, k, h), _perturbed_start(sm, tol, k, -h)
    sp = load_sweep(sm, "lateral", loads, q_start=qp, rates=rp, **TIGHT)
    sn = load_sweep(sm, "lateral", loads, q_start=qm, rates=rm, **TIGHT)
    for key in ("toe", "camber", "centre_y"):
        fd = (sp.slopes[key] - sn.slopes[key]) / (2 * h)
        assert slopes[key][k] == pytest.approx(fd, rel=1e-5), key


def test_steer_angle_sensitivity_vs_fd(strut_spec):
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    from ..conftest import URDF_DIR

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    rack = np.array([-0.02, 0.0, 0.02])
    sens = steering_sensitivities(sm, tol, steering_sweep(sm, rack))
    for name in ("tie_rod_length", "lower_arm_Fx"):
        k = tol.variables[tol.names.index(name)].components[0]
        h = 1e-6
        (qp, _), (qm, _) = _perturbed_start(sm, tol, k, h), _perturbed_start(sm, tol, k, -h)
        fd = (
            steering_sweep(sm, rack, q_start=qp, **TIGHT).steer
            - steering_sweep(sm, rack, q_start=qm, **TIGHT).steer
        ) / (2 * h)
        assert np.allclose(sens["steer"][:, k], fd, rtol=1e-5, atol=1e-8)


def test_events_cli(tmp_path, capsys):
    import json

    from macpherson.cli.main import main

    js = tmp_path / "s.json"
    assert main(["steer", "--rack=-20:20:20", "--json", str(js)]) == 0
    d = json.loads(js.read_text())
    assert d["steering_ratio_mm_per_deg"] == pytest.approx(2.06, rel=0.05)
    assert len(d["steer_deg"]) == 3 and d["ackermann_error_deg"][0] is None
    js = tmp_path / "l.json"
    assert (
        main(["load", "--lateral=-2:2:1", "--json", str(js), "--csv", str(tmp_path / "l.csv")]) == 0
    )
    d = json.loads(js.read_text())
    assert "toe_deg_per_kN" in d["slopes"] and len(d["toe_deg"]) == 5
    js = tmp_path / "c.json"
    assert main(["compliance", "--json", str(js)]) == 0
    d = json.loads(js.read_text())
    assert len(d["matrix"]) == 6 and d["diagonal"][2] > 0
    out = capsys.readouterr().out
    assert "mm of rack per deg" in out and "deg/kN" in out


def test_events_cli_errors(capsys):
    from macpherson.cli.main import main

    with pytest.raises(SystemExit):
        main(["load"])
    assert "one of the arguments --lateral" in capsys.readouterr().err


def test_compliance_sensitivities_vs_fd(strut_spec):
    """The compliance matrix carries exact design sensitivities (complex step through the
    batched assembly), against central differences of perturbed designs' matrices."""
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    from ..conftest import URDF_DIR

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    dc = compliance_sensitivities(sm, tol, travel=0.02)
    for name in ("tie_rod_length", "lower_arm_Fy", "bush_C_radial", "bush_G_axial"):
        v = tol.variables[tol.names.index(name)]
        k = v.components[0]
        h = 1e-6 if tol.components[k].site is not None else 1e-5 * v.nominal * v.factor
        (qp, rp), (qm, rm) = _perturbed_start(sm, tol, k, h), _perturbed_start(sm, tol, k, -h)
        fd = (
            compliance_matrix(sm, travel=0.02, q_start=qp, rates=rp)
            - compliance_matrix(sm, travel=0.02, q_start=qm, rates=rm)
        ) / (2 * h)
        assert np.max(np.abs(dc[k] - fd)) < 1e-5 * np.max(np.abs(fd)), name


def test_compliance_steer_enters_the_optimization(strut_spec):
    """An event characteristic is a response like toe: its MVFO reliability and a minimum-cost
    tolerance allocation from its exact sensitivities (here the lateral-force compliance
    steer, limited to +-20 % of its nominal value)."""
    import reliability as rel
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    from ..conftest import URDF_DIR

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    ls = load_sweep(sm, "lateral", np.linspace(-1000.0, 1000.0, 5))
    _, slopes = load_sensitivities(sm, tol, ls)
    mean = np.array([[ls.slopes["toe"]]])
    band = 0.2 * abs(ls.slopes["toe"])
    t0 = np.array([v.tolerance for v in tol.variables])
    prob = rel.AllocationProblem(
        gradients=slopes["toe"][None, None, :],
        mean=mean,
        lower=mean - band,
        upper=mean + band,
        component_variable=np.array([c.variable for c in tol.components]),
        tolerances=t0,
        t_min=0.1 * t0,
        t_max=10 * t0,
        factor=np.array([v.factor for v in tol.variables]),
        sigma_rule=tol.sigma_rule,
    )
    r0 = prob.reliability(t0)[0, 0]
    assert 0.0 < r0 < 1.0
    res = rel.allocate_min_cost(prob, target=0.99, tol=1e-9, max_iter=2000)
    assert res.success and prob.reliability(res.T_opt)[0, 0] >= 0.99 - 1e-9


def test_steering_ratio_and_ackermann_sensitivities_vs_fd(strut_spec):
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    from ..conftest import URDF_DIR

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    rack = np.array([-0.02, 0.0, 0.02])
    ratio = steering_ratio_sensitivities(sm, tol)
    ack = steering_sensitivities(sm, tol, steering_sweep(sm, rack))["ackermann_error"]
    for name in ("tie_rod_length", "lower_arm_Fx", "ball_T_clearance", "bush_C_radial"):
        v = tol.variables[tol.names.index(name)]
        k = v.components[0]
        h = 1e-6 if tol.components[k].site is not None else 1e-5 * v.nominal * v.factor
        (qp, rp), (qm, rm) = _perturbed_start(sm, tol, k, h), _perturbed_start(sm, tol, k, -h)
        sp = steering_sweep(sm, rack, q_start=qp, rates=rp, **TIGHT)
        sn = steering_sweep(sm, rack, q_start=qm, rates=rm, **TIGHT)
        fd = (sp.ratio - sn.ratio) / (2 * h)
        assert ratio[k] == pytest.approx(fd, rel=1e-5, abs=1e-9 * abs(sp.ratio)), name
        fd_ack = (sp.ackermann_error[2] - sn.ackermann_error[2]) / (2 * h)
        assert ack[2, k] == pytest.approx(fd_ack, rel=1e-5, abs=1e-9), name
