"""Axle K&C: the events against the single-corner sweep, the roll stiffness against the
wheel rate and an analytic U-bar, the asymmetric roll centre against an independent
intersection, the coupled tangent against central finite differences."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from macpherson import conventions as cv
from macpherson.axle.description import load_axle
from macpherson.axle.events import axle_event
from macpherson.axle.model import build_axle
from macpherson.axle.solve import AxleSolver, coupled_jacobian
from macpherson.elements.anti_roll_bar import arm_angle
from macpherson.solve.sweep import sweep

S = np.array([-0.04, 0.0, 0.03])  # coarse: the checks hold at every position


@pytest.fixture(scope="module")
def axle():
    return load_axle()


@pytest.fixture(scope="module", params=["kinematic", "compliant"])
def models(request, axle):
    return build_axle(axle, mode=request.param), build_axle(axle, mode=request.param, bar=False)


def test_bundled_axle_file(axle):
    assert axle.left.wheel.side == -1 and axle.right.wheel.side == 1
    assert axle.bar is not None and "not from the paper" in axle.bar.note.lower()
    # 20 mm steel bar, 1000 mm active: G pi d^4 / 32 l
    assert axle.bar.rate == pytest.approx(79.3e9 * math.pi * 0.02**4 / 32 / 1.0)
    assert axle.vehicle.wheelbase == pytest.approx(2.7)


def test_parallel_equals_the_single_corner_sweep(models):
    am, _ = models
    ev = axle_event(am, "parallel", S)
    for sm, vals in ((am.right, ev.right), (am.left, ev.left)):
        ref = sweep(sm, S)
        for name in ("toe", "camber", "caster", "wheel_load", "half_track_change"):
            assert np.allclose(vals[name], ref.values[name], rtol=1e-9, atol=1e-10), name
        # of the travel derivative: the sweep's is from its Newton's last factorization
        # (within the last step of the solution), the axle's at the solution itself
        for name in ("wheel_rate", "fv_ic_y", "bump_steer", "roll_centre_height"):
            assert np.allclose(vals[name], ref.values[name], rtol=1e-6, atol=1e-7), name
    assert np.allclose(ev.axle["bar_torque_Nm"], 0.0, atol=1e-9)
    # mirrored: the left wheel's toe and camber (toe-in, top-out positive each side) equal
    # the right wheel's, its lateral instant centre is the mirror image
    assert np.allclose(ev.left["toe"], ev.right["toe"], atol=1e-10)
    assert np.allclose(ev.left["fv_ic_y"], -ev.right["fv_ic_y"], atol=1e-9)
    assert np.allclose(ev.axle["roll_centre_lateral_mm"], 0.0, atol=1e-6)
    assert np.allclose(
        ev.axle["roll_centre_height_mm"], ref.values["roll_centre_height"] * 1e3, atol=1e-6
    )


def test_opposite_kinematic_equals_the_sweep_at_each_wheels_travel(axle):
    am = build_axle(axle, mode="kinematic")
    ev = axle_event(am, "opposite", S)
    ref = sweep(am.right, np.concatenate([S, -S]))
    n = S.size
    for name in ("toe", "camber"):
        # left at +s, right at -s; both sides' signs: toe-in, top-out positive
        assert np.allclose(ev.left[name], ref.values[name][:n], atol=1e-10), name
        assert np.allclose(ev.right[name], ref.values[name][n:], atol=1e-10), name
    assert np.allclose(ev.travel[:, 0], S) and np.allclose(ev.travel[:, 1], -S)
    # the bar only adds load in kinematic mode: the wheel loads differ, the positions not
    assert np.abs(ev.left["wheel_load"] - ref.values["wheel_load"][:n]).max() > 100.0


def test_roll_stiffness_from_wheel_rate_and_the_u_bar(models):
    am, bare = models
    k_w = sweep(bare.right, [0.0]).values["wheel_rate"][0]
    ev0 = axle_event(bare, "roll", np.radians([0.0]))
    st0 = AxleSolver(bare).solve(0.0, 0.0)
    x = st0.right.eq.q
    from macpherson.characteristics.features import features

    f = features(bare.right, bare.right.create_data(), x)
    track = 2.0 * cv.contact_point(f[0:3], f[3:6], bare.right.tyre_radius)[1]
    k_springs = k_w * track**2 / 2.0 * math.pi / 180.0  # N m/deg
    assert ev0.axle["roll_stiffness_Nm_per_deg"][0] == pytest.approx(k_springs, rel=1e-9)
    assert ev0.axle["roll_stiffness_bar_Nm_per_deg"][0] == 0.0
    # the bar: its rate times the motion ratio squared; the motion ratio by hand from the
    # drop link's lower end moving with the corner (central differences of a sweep) and the
    # arm angle of that point (closed form)
    side = am.sides[1]
    att = am.right.attachment(am.spec.bar.link)
    h = 1e-4
    phis = []
    for s in (h, -h):
        q = sweep(bare.right, [s], checks=False).q[0]
        data = bare.right.model.createData()
        pin.forwardKinematics(bare.right.model, data, q)
        p = data.oMi[att.joint].act(att.placement.act(_local(am, att)))
        phis.append(
            arm_angle(p, side.centre, side.e1, side.e2, side.radius, side.length, side.branch)
        )
    mr = (phis[0] - phis[1]) / (2 * h)  # rad per m of wheel travel
    ev = axle_event(am, "roll", np.radians([0.0]))
    assert ev.axle["bar_motion_ratio_right_deg_per_mm"][0] == pytest.approx(
        math.degrees(mr) * 1e-3, rel=1e-6
    )
    k_bar = am.bar_rate * mr**2 * track**2 * math.pi / 180.0
    total = ev.axle["roll_stiffness_Nm_per_deg"][0]
    if am.mode == "kinematic":
        assert total == pytest.approx(k_springs + k_bar, rel=1e-7)
    else:  # the corners' compliance in series with the bar takes a little of it
        assert k_springs + 0.9 * k_bar < total < k_springs + k_bar
    assert ev.axle["roll_stiffness_bar_Nm_per_deg"][0] + ev.axle[
        "roll_stiffness_springs_Nm_per_deg"
    ][0] + ev.axle["roll_stiffness_bushings_Nm_per_deg"][0] == pytest.approx(total)


def _local(am, att):
    """The drop link's lower end in its link's frame (from the axle's design point)."""
    sm = am.right
    data = sm.model.createData()
    pin.forwardKinematics(sm.model, data, sm.q0)
    return att.placement.actInv(data.oMi[att.joint].actInv(am.sides[1].attachment))


def test_asymmetric_roll_centre_from_both_instant_centres(axle):
    am = build_axle(axle, mode="kinematic")
    s = 0.035
    ev = axle_event(am, "opposite", np.array([s]))
    # independent: single-corner sweeps of each side at its travel, the lines contact patch
    # -> front-view instant centre in slope-intercept form
    lines = []
    for sm, t in ((am.left, s), (am.right, -s)):
        r = sweep(sm, [t])
        f = r.features[0]
        py, pz = cv.contact_point(f[0:3], f[3:6], sm.tyre_radius)[1:]
        iy, iz = r.values["fv_ic_y"][0], r.values["fv_ic_z"][0]
        m = (iz - pz) / (iy - py)
        lines.append((m, pz - m * py, py, pz))
    (m1, b1, y1, z1), (m2, b2, y2, z2) = lines
    y = (b2 - b1) / (m1 - m2)
    z = m1 * y + b1
    ground = z1 + (y - y1) * (z2 - z1) / (y2 - y1)
    assert ev.axle["roll_centre_lateral_mm"][0] == pytest.approx(y * 1e3, abs=1e-6)
    assert ev.axle["roll_centre_height_mm"][0] == pytest.approx((z - ground) * 1e3, abs=1e-6)
    assert abs(y) > 0.05  # asymmetric: the roll centre has left the centre line


def test_coupled_tangent_against_central_differences(axle):
    am = build_axle(axle, mode="compliant")
    sv = AxleSolver(am)
    st = sv.solve(0.03, -0.02)
    dtau, jac = coupled_jacobian(st, am.bar_rate)
    assert st.residual <= 1e-9 * max(1.0, abs(st.tau))
    h = 1e-5
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        p = AxleSolver(am).solve(*(np.array(st.travel) + e))
        m = AxleSolver(am).solve(*(np.array(st.travel) - e))
        assert (p.tau - m.tau) / (2 * h) == pytest.approx(dtau[j], rel=1e-6)
        fd = np.array([p.left.load - m.left.load, p.right.load - m.right.load]) / (2 * h)
        assert np.allclose(fd, jac[:, j], rtol=1e-6, atol=1e-3)
    # the bar's coupling is in it: the off-diagonal load derivatives are not zero
    assert abs(jac[0, 1]) > 1e3


def test_roll_event_keeps_the_axle_load_and_its_stiffness_is_the_moment_slope(axle):
    am = build_axle(axle, mode="compliant")
    th = np.radians([-1.0, 0.0, 1.0, 1.001, 0.999])
    ev = axle_event(am, "roll", th)
    w = ev.axle["total_wheel_load_N"]
    assert np.allclose(w, w[1], rtol=1e-9)
    m = ev.axle["roll_moment_Nm"]
    slope = (m[3] - m[4]) / 0.002  # N m per deg, central difference on the roll path
    assert ev.axle["roll_stiffness_Nm_per_deg"][2] == pytest.approx(slope, rel=1e-5)
    steer = 0.5 * (ev.right["toe"] - ev.left["toe"])
    assert ev.axle["roll_steer_deg_per_deg"][2] == pytest.approx(
        (steer[3] - steer[4]) / math.radians(0.002), rel=1e-4
    )
    assert np.allclose(ev.axle["roll_deg"], np.degrees(th))


def test_single_moves_one_wheel(axle):
    am = build_axle(axle, mode="kinematic", bar=False)
    ev = axle_event(am, "single", S, side="right")
    assert np.allclose(ev.travel[:, 0], 0.0) and np.allclose(ev.travel[:, 1], S)
    assert np.allclose(ev.left["toe"], ev.left["toe"][1])  # no bar: the left wheel stays


def test_double_wishbone_axle():
    am = build_axle(load_axle("double_wishbone.axle.toml"), mode="kinematic")
    ev = axle_event(am, "opposite", np.array([0.0, 0.02]))
    ref = sweep(am.right, [-0.02])
    assert ev.right["camber"][1] == pytest.approx(ref.values["camber"][0], abs=1e-12)
    assert ev.axle["bar_torque_Nm"][1] != 0.0


def test_json_layout(axle):
    am = build_axle(axle, mode="kinematic")
    d = axle_event(am, "opposite", S).to_dict()
    assert d["kind"] == "axle" and d["event"] == "opposite" and d["mode"] == "kinematic"
    assert d["abscissa"] == "travel_mm" and d["travel_mm"] == pytest.approx(S * 1e3)
    ref = sweep(am.right, S, vehicle=am.spec.vehicle).to_dict()
    assert (
        set(d["left"])
        == set(d["right"])
        == {k for k in ref if isinstance(ref[k], list) and k not in ("travel_mm", "warnings")}
    )
    for k in (
        "roll_deg",
        "roll_moment_Nm",
        "roll_stiffness_Nm_per_deg",
        "roll_stiffness_springs_Nm_per_deg",
        "roll_stiffness_bar_Nm_per_deg",
        "roll_stiffness_bushings_Nm_per_deg",
        "roll_steer_deg_per_deg",
        "roll_camber_deg_per_deg",
        "roll_centre_height_mm",
        "roll_centre_lateral_mm",
        "track_change_mm",
        "total_toe_deg",
        "cross_camber_deg",
        "cross_caster_deg",
        "bar_torque_Nm",
        "warnings",
    ):
        assert k in d, k
    assert d["total_toe_deg"] == pytest.approx(
        np.array(d["left"]["toe_deg"]) + d["right"]["toe_deg"]
    )
    assert d["cross_camber_deg"] == pytest.approx(
        np.array(d["left"]["camber_deg"]) - d["right"]["camber_deg"]
    )
    r = axle_event(am, "roll", np.radians([0.0, 1.0])).to_dict()
    assert r["abscissa"] == "roll_deg" and r["roll_deg"] == pytest.approx([0.0, 1.0])


def test_steer_ackermann_from_both_wheels(axle):
    from macpherson.events.steering import steering_sweep

    am = build_axle(axle, mode="kinematic")
    rack = np.array([-0.03, 0.0, 0.015, 0.03])
    ev = axle_event(am, "steer", rack)
    ref = steering_sweep(am.right, np.array([-0.03, 0.0, 0.03]), vehicle=axle.vehicle)
    # the right wheel's steer angle is the single corner's; the left wheel's, mirrored
    assert ev.axle["steer_right_deg"][[0, 1, 3]] == pytest.approx(np.degrees(ref.steer), abs=1e-9)
    assert ev.axle["steer_left_deg"][0] == pytest.approx(-np.degrees(ref.steer[2]), abs=1e-9)
    # true Ackermann from both wheels against the single corner's mirrored inner wheel
    assert ev.axle["ackermann_error_deg"][3] == pytest.approx(
        np.degrees(ref.ackermann_error[2]), abs=1e-9
    )
    assert ev.axle["ackermann_percent"][3] == pytest.approx(ref.ackermann_percent[2], rel=1e-9)
    assert ev.axle["ackermann_error_deg"][0] == pytest.approx(
        ev.axle["ackermann_error_deg"][3], abs=1e-9
    )
    assert np.isnan(ev.axle["ackermann_error_deg"][1])
    d = ev.to_dict()
    assert d["abscissa"] == "rack_travel_mm" and d["rack_travel_mm"] == pytest.approx(rack * 1e3)


def test_static_loads_on_both_patches(axle):
    from macpherson.events.loads import load_sweep

    f = np.array([-2000.0, 0.0, 2000.0])
    bare = build_axle(axle, mode="compliant", bar=False)
    ev = axle_event(bare, "load", f, load="lateral")
    for sm, vals in ((bare.right, ev.right), (bare.left, ev.left)):
        ref = load_sweep(sm, "lateral", f)
        assert np.allclose(vals["toe"], ref.values["toe"], atol=1e-12)
        assert np.allclose(vals["wheel_load"], ref.values["wheel_load"], rtol=1e-9)
    am = build_axle(axle, mode="compliant")
    ev2 = axle_event(am, "load", f, load="aligning")
    assert ev2.to_dict()["abscissa"] == "load_Nm"
    ev3 = axle_event(am, "load", f, load="lateral")
    assert abs(ev3.axle["bar_torque_Nm"][2]) > 0.1  # the loaded arms twist the bar


def test_event_errors(axle):
    from macpherson.exceptions import ModelError

    am = build_axle(axle, mode="kinematic", bar=False)
    with pytest.raises(ModelError, match=r"event 'bounce' is not one of parallel, opposite"):
        axle_event(am, "bounce", S)
    with pytest.raises(ModelError, match=r"side 'middle' must be 'left' or 'right'"):
        axle_event(am, "single", S, side="middle")
    with pytest.raises(ModelError, match=r"load kind 'twist' is not one of lateral"):
        axle_event(am, "load", S, load="twist")
    with pytest.raises(ModelError, match=r"must be finite numbers"):
        axle_event(am, "parallel", np.array([np.nan]))


def test_impossible_positions_are_warned_as_the_sweep_does(axle):
    am = build_axle(axle, mode="kinematic", bar=False)
    travel = np.array([-0.1, 0.0, 0.15])
    ev = axle_event(am, "parallel", travel)
    ref = sweep(am.right, travel).warnings
    assert ref and [w for w in ev.warnings if w.startswith("right wheel: ")] == [
        f"right wheel: {w}" for w in ref
    ]
    assert len(ev.warnings) == 2 * len(ref)
    assert ev.to_dict()["warnings"] == list(ev.warnings)
