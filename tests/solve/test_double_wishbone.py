"""The double wishbone (urdf/double_wishbone.urdf): kinematic invariants of its joints, the
sign of its camber gain, its steer axis through the two ball joints, its design values, and
that the file is what its generator writes."""

from __future__ import annotations

import importlib.util

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp

from ..conftest import URDF_DIR

PATH = URDF_DIR / "double_wishbone.urdf"
GENERATOR = URDF_DIR.parent / "tools" / "make_double_wishbone_urdf.py"
GRID = mp.travel_grid("-80:90:10")


@pytest.fixture(scope="module")
def dw_spec() -> mp.SuspensionSpec:
    return mp.load_spec(PATH)


@pytest.fixture(scope="module")
def dw_sweeps(dw_spec) -> dict[str, tuple[mp.SuspensionModel, mp.SweepResult]]:
    out = {}
    for mode in mp.model.model.MODES:
        sm = mp.build_model(dw_spec, mode=mode)
        out[mode] = (sm, mp.sweep(sm, GRID))
    return out


def _world(sm, data, link, xyz):
    a = sm.attachment(link, xyz)
    return data.oMi[a.joint].act(a.point)


def _ball_joints(sm, q):
    """World positions at q of: BL on the lower arm (the tree joint's origin) and on the
    upright, BU on the upper arm and on the upright (the two sides of the closure), H on the
    upright, and the data."""
    spec = sm.spec
    data = sm.model.createData()
    pin.forwardKinematics(sm.model, data, q)
    bl = spec.joint("BL")
    (bu,) = [c for c in spec.closures if c.name == "BU"]
    (h,) = [c for c in spec.closures if c.name == "H"]
    return {
        "BL_arm": _world(sm, data, bl.parent, bl.xyz),
        "BL": _world(sm, data, bl.child, (0.0, 0.0, 0.0)),
        "BU_arm": _world(sm, data, bu.body_b, bu.p_bq),
        "BU": _world(sm, data, bu.body_a, bu.p_ap),
        "H": _world(sm, data, h.body_a, h.p_ap),
    }


def _fixed(sm, name):
    """World position of a hardpoint on the chassis or on the (locked) rack."""
    (hp,) = [h for h in sm.spec.hardpoints if h.name == name]
    assert hp.link in (sm.spec.root, "rack")
    data = sm.model.createData()
    pin.forwardKinematics(sm.model, data, sm.q0)
    return _world(sm, data, hp.link, hp.xyz)


def test_kinematic_invariants(dw_spec, dw_sweeps):
    """Kinematic mode: each ball joint stays on its arm's hinge circle, the tie rod keeps its
    length and the two ball joints keep their distance, at every position (to 1e-9 m)."""
    sm, res = dw_sweeps["kinematic"]
    hinges = {
        "BL_arm": (_fixed(sm, "LF"), _fixed(sm, "LR")),
        "BU_arm": (_fixed(sm, "UF"), _fixed(sm, "UR")),
    }
    t = _fixed(sm, "T")
    # the rack is locked: its coordinate is not free and stays at zero
    rack = sm.model.joints[sm.model.getJointId(dw_spec.rack)]
    assert rack.idx_v not in sm.active
    assert np.all(res.q[:, rack.idx_q] == 0.0)
    p0 = _ball_joints(sm, sm.q0)

    def circle(p, front, rear):
        axis = (rear - front) / np.linalg.norm(rear - front)
        return np.linalg.norm(np.cross(p - front, axis)), (p - front) @ axis

    ref = {k: circle(p0[k], *hinges[k]) for k in hinges}
    tie0 = np.linalg.norm(p0["H"] - t)
    king0 = np.linalg.norm(p0["BU_arm"] - p0["BL_arm"])
    assert res.travel.size == GRID.size
    for q in res.q:
        p = _ball_joints(sm, q)
        for k, (front, rear) in hinges.items():
            radius, along = circle(p[k], front, rear)
            assert radius == pytest.approx(ref[k][0], abs=1e-9), k
            assert along == pytest.approx(ref[k][1], abs=1e-9), k
        # the closures and the spherical joint hold: both sides of each joint coincide
        assert np.linalg.norm(p["BU"] - p["BU_arm"]) < 1e-9
        assert np.linalg.norm(p["BL"] - p["BL_arm"]) < 1e-9
        assert np.linalg.norm(p["H"] - t) == pytest.approx(tie0, abs=1e-9)
        assert np.linalg.norm(p["BU_arm"] - p["BL_arm"]) == pytest.approx(king0, abs=1e-9)
    # the wheel really moved through the travel
    z = [_ball_joints(sm, q)["BL"][2] for q in res.q[[0, -1]]]
    assert z[1] - z[0] > 0.15


def test_short_long_arm_camber_gain_negative(dw_sweeps):
    """The upper arm is shorter than the lower one, so the top of the wheel is pulled inboard
    in bump: camber (top outward positive) falls with bump travel, in both modes."""
    sm, _ = dw_sweeps["kinematic"]
    p0 = _ball_joints(sm, sm.q0)

    def arm_length(p, front, rear):
        axis = (rear - front) / np.linalg.norm(rear - front)
        return np.linalg.norm(np.cross(p - front, axis))

    lower = arm_length(p0["BL_arm"], _fixed(sm, "LF"), _fixed(sm, "LR"))
    upper = arm_length(p0["BU_arm"], _fixed(sm, "UF"), _fixed(sm, "UR"))
    assert upper < 0.8 * lower
    zero = int(np.argmin(np.abs(GRID)))
    for mode, (_, res) in dw_sweeps.items():
        camber = res.values["camber"]
        bump = camber[zero:]
        assert np.all(np.diff(bump) < 0.0), mode  # falls monotonically in bump
        gain = (camber[zero + 1] - camber[zero - 1]) / (GRID[zero + 1] - GRID[zero - 1])
        assert np.degrees(gain) * 1e-3 < -0.005, mode  # deg/mm at design
        assert camber[-1] < camber[zero] - np.radians(1.0), mode  # over a degree at +90 mm


def test_steer_axis_is_lower_to_upper_ball_joint(dw_sweeps):
    """Caster and KPI of the sweep are the angles of the line from the lower ball joint to the
    upper one, recomputed here from the joints' positions on the arms."""
    for mode, (sm, res) in dw_sweeps.items():
        sa = sm.spec.steer_axis
        assert sa.lower_link == sa.upper_link == "upright"
        for i, q in enumerate(res.q):
            p = _ball_joints(sm, q)
            k = p["BU_arm"] - p["BL_arm"]
            assert k[2] > 0.3  # lower -> upper points up
            caster = np.arctan2(k[0], k[2])  # top rearward (+x) positive
            kpi = np.arctan2(-k[1], k[2])  # top inboard (-y, right wheel) positive
            assert res.values["caster"][i] == pytest.approx(caster, abs=1e-9), mode
            assert res.values["kpi"][i] == pytest.approx(kpi, abs=1e-9), mode


def test_design_values(dw_sweeps):
    """Plausible front-axle values at design: KPI 8-12 deg, caster 3-6 deg, small scrub
    radius, toe-in and camber near zero, static wheel load 3.5-4.5 kN; little bump steer."""
    for mode, (_, res) in dw_sweeps.items():
        d = res.design
        assert 8.0 < np.degrees(d["kpi"]) < 12.0, mode
        assert 3.0 < np.degrees(d["caster"]) < 6.0, mode
        assert 0.0 < d["scrub_radius"] < 0.03, mode
        assert 0.005 < d["trail"] < 0.03, mode
        assert abs(np.degrees(d["toe"])) < 0.2 and abs(np.degrees(d["camber"])) < 0.2, mode
        assert 3500.0 < d["wheel_load"] < 4500.0, mode
        assert np.ptp(np.degrees(res.values["toe"])) < 0.2, mode
    kin = dw_sweeps["kinematic"][1].design
    assert abs(kin["toe"]) < 1e-12 and abs(kin["camber"]) < 1e-12  # the URDF's statics


def test_tolerance_file_matches(dw_spec):
    from macpherson.description.tolerances import load_tolerances

    tol = load_tolerances(URDF_DIR / "double_wishbone.tolerances.toml", dw_spec)
    kinds = {v.kind for v in tol.variables}
    assert kinds == {
        "length",
        "position",
        "ball_clearance",
        "bushing_radial",
        "bushing_axial",
        "bushing_conical",
        "bushing_torsional",
    }
    assert {v.element for v in tol.variables if v.kind == "ball_clearance"} == {
        "BL",
        "BU:B",
        "H:B",
        "T_1",
    }
    assert {v.element for v in tol.variables if v.kind.startswith("bushing")} == {
        b.name for b in dw_spec.bushings
    }
    assert tol.sigma_rule == 3.0
    assert {lim.characteristic for lim in tol.limits} == {"toe", "camber", "caster"}


def test_generator_writes_this_file():
    """The URDF is the generator's output: edit the table in tools/, not the file."""
    spec = importlib.util.spec_from_file_location("make_double_wishbone_urdf", GENERATOR)
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert gen.build() == PATH.read_text()
