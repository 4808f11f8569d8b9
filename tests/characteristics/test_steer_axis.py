"""The instantaneous steer axis (issue 14 item 5): the upright's screw axis under rack motion
against central finite differences of the upright's pose with respect to the rack, its exact
design sensitivities against finite differences of re-solved designs, fixed against
instantaneous axes on the bundled strut, double wishbone and five-link, the axis checked
through the ball joints of a real kingpin, and no steering characteristics without a rack."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp
from macpherson.characteristics.features import feature_context
from macpherson.characteristics.registry import names
from macpherson.characteristics.steer_axis import (
    axis_values,
    instantaneous_axis,
    instantaneous_features,
    steer_axis_names,
)
from macpherson.description import build_urdf, load_hardpoints, parse_hardpoints
from macpherson.description.tolerances import parse_tolerances
from macpherson.description.urdf_format import parse_spec
from macpherson.events.steering import steering_sweep
from macpherson.exceptions import FormatError, ModelError
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.solve.newton import NewtonOptions

from ..conftest import URDF_DIR
from ..tables import semi_trailing_arm_table

TIGHT = NewtonOptions(tol_force=1e-10, tol_position=1e-14)
DEG = 180.0 / np.pi


def _text(name: str) -> str:
    if name == "five_link":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return build_urdf(load_hardpoints(URDF_DIR / "five_link.hardpoints.toml"))
    return (URDF_DIR / f"{name}.urdf").read_text()


def _instantaneous(text: str) -> str:
    out = re.sub(
        r"<sus:steer_axis>.*?</sus:steer_axis>",
        '<sus:steer_axis mode="instantaneous"/>',
        text,
        flags=re.S,
    )
    assert out != text
    return out


def _spec(name: str, instantaneous: bool) -> mp.SuspensionSpec:
    text = _text(name)
    return parse_spec(_instantaneous(text) if instantaneous else text, path=f"<{name}>")


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
@pytest.mark.parametrize("name", ["macpherson", "five_link"])
def test_instantaneous_axis_vs_finite_differences_of_the_upright_pose(name, mode):
    """The axis from the exact rack derivative equals the screw axis of the upright's pose
    differenced over +-h of rack at the held wheel-centre height."""
    sm = mp.build_model(_spec(name, True), mode=mode)
    assert sm.steer_mode == "instantaneous"
    travel = np.array([-0.05, 0.0, 0.04])
    res = mp.sweep(sm, travel, options=TIGHT)
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    h = 1e-5
    w = sm.wheel_centre
    worst = {}
    for i, s in enumerate(travel):
        st = steering_sweep(sm, np.array([-h, h]), travel=float(s), options=TIGHT)
        poses = []
        for eq in st.equilibria:
            pin.forwardKinematics(sm.model, sd.data, eq.q)
            m = sd.data.oMi[w.joint]
            poses.append((m.rotation.copy(), m.act(w.point)))
        (rm, cm), (rp, cp) = poses
        omega = pin.log3(rp @ rm.T) / (2 * h)
        v_centre = (cp - cm) / (2 * h)
        centre = res.features[i, 0:3]
        twist = np.concatenate([v_centre - np.cross(omega, centre), omega])
        x = instantaneous_features(res.features[i], twist)
        fd = axis_values(x, ctx)
        for k in steer_axis_names():
            worst[k] = max(worst.get(k, 0.0), abs(res.values[k][i] - fd[k]))
    print(name, mode, {k: f"{e:.1e}" for k, e in worst.items()})
    for k, err in worst.items():  # rad or m; the central difference's own error is O(h^2)
        assert err < 1e-8, (k, err)


def test_instantaneous_axis_points():
    """A pure rotation about a known line: the axis' foot nearest the centre and its
    direction, oriented upward."""
    a = np.array([0.1, 0.7, -0.2])
    u = np.array([0.05, -0.2, 1.0])
    u /= np.linalg.norm(u)
    omega = -3.0 * u  # downward: the axis is still oriented upward
    twist = np.concatenate([np.cross(a, omega), omega])  # v at the origin = omega x (0 - a)
    centre = np.array([0.0, 0.75, 0.0])
    lower, upper = instantaneous_axis(twist, centre)
    assert np.allclose(upper - lower, u)
    assert np.allclose(np.cross(lower - a, u), 0.0, atol=1e-15)  # on the line
    assert abs((centre - lower) @ u) < 1e-15  # the foot nearest the centre


#: Largest |instantaneous - fixed| over -80..+90 mm allowed: caster, KPI [deg], scrub, trail
#: [mm] (measured values in docs/conventions.md).
AXIS_BOUNDS = {
    ("macpherson", "kinematic"): (0.06, 0.03, 0.4, 1.1),
    ("macpherson", "compliant"): (0.08, 0.6, 8.0, 1.3),
    ("double_wishbone", "kinematic"): (0.13, 0.02, 0.5, 2.0),
    ("double_wishbone", "compliant"): (0.14, 1.4, 9.5, 1.9),
}


@pytest.mark.parametrize(("name", "mode"), list(AXIS_BOUNDS))
def test_real_kingpin_fixed_and_instantaneous_axes_agree_closely(name, mode):
    """A kingpin through two ball joints (the strut's B and top mount C, the double
    wishbone's ball joints): the instantaneous axis stays within about a tenth of a degree of
    caster of the fixed one (kinematic: what holding the wheel-centre height adds; compliant:
    plus the bushings' deflection under steering)."""
    travel = np.linspace(-0.08, 0.09, 18)
    fixed = mp.sweep(mp.build_model(_spec(name, False), mode=mode), travel)
    inst = mp.sweep(mp.build_model(_spec(name, True), mode=mode), travel)
    diff = []
    for k, f in (("caster", DEG), ("kpi", DEG), ("scrub_radius", 1e3), ("trail", 1e3)):
        d = np.abs(inst.values[k] - fixed.values[k]) * f
        diff.append(float(np.max(d)))
        d0 = abs(inst.design[k] - fixed.design[k]) * f
        print(f"{name} {mode} {k}: max {np.max(d):.4f}, design {d0:.4f}")
    assert all(d < b for d, b in zip(diff, AXIS_BOUNDS[name, mode], strict=True)), diff


def test_screw_axis_through_the_ball_joints_with_the_arm_held():
    """Independent check of the screw-axis construction: steering the kinematic double
    wishbone with its lower arm held (instead of the wheel-centre height), the upright turns
    about the line through its two ball joints, so that line is the screw axis to rounding."""
    from macpherson.characteristics.steer_axis import rack_column
    from macpherson.solve.assembly import assemble, gather
    from macpherson.solve.newton import kkt_matrix

    sm = mp.build_model(_spec("double_wishbone", True), mode="kinematic")
    model = sm.model
    res = mp.sweep(sm, [-0.06, 0.0, 0.05])
    a, col = sm.active, rack_column(sm)
    arm = list(a).index(model.joints[model.getJointId("lower_arm_mount")].idx_v)
    sd = sm.create_data()
    for q, lam in zip(res.q, res.lam, strict=True):
        jw, rot, tr = gather(sm.kernel, model, sd.data, q[None])
        asm = assemble(sm.kernel, jw, rot, tr, lam[None], np.zeros(1))
        kkt = kkt_matrix(sm, asm.tangent, asm.phi_q)[0]
        kkt[-1, :], kkt[:, -1] = 0.0, 0.0  # the drive row becomes "lower arm held"
        kkt[-1, arm] = kkt[arm, -1] = 1.0
        rhs = np.concatenate([asm.tangent[0][a, col], asm.phi_q[0][:-1, col], [0.0]])
        t = -np.linalg.solve(kkt, rhs)
        dv = np.zeros(sm.nv)
        dv[a], dv[col] = t[: a.size], 1.0
        twist = (jw[0] * sm.kernel.wheel_mask) @ dv
        pin.forwardKinematics(model, sd.data, q)
        upright = sd.data.oMi[model.getJointId("BL")]
        bl, bu = upright.act(np.zeros(3)), upright.act(np.array([0.031, -0.073, 0.39]))
        lower, upper = instantaneous_axis(twist, bl)
        for p in (bl, bu):
            assert np.linalg.norm(np.cross(p - lower, upper - lower)) < 1e-12


def test_virtual_kingpin_differs_from_the_design_axis():
    """The five-link's design axis (fixed in the upright through the design virtual kingpin)
    and its instantaneous axis agree closely only at the design position and drift apart over
    travel (caster by 0.75 deg at -80 mm, KPI by 0.61 deg at +90 mm)."""
    travel = np.linspace(-0.08, 0.09, 18)
    fixed = mp.sweep(mp.build_model(_spec("five_link", False), mode="kinematic"), travel)
    inst = mp.sweep(mp.build_model(_spec("five_link", True), mode="kinematic"), travel)
    for k, f in (("caster", DEG), ("kpi", DEG), ("scrub_radius", 1e3), ("trail", 1e3)):
        d = np.abs(inst.values[k] - fixed.values[k]) * f
        d0 = abs(inst.design[k] - fixed.design[k]) * f
        print(f"five_link kinematic {k}: max {np.max(d):.4f}, design {d0:.4f}")
    d_caster = np.abs(inst.values["caster"] - fixed.values["caster"]) * DEG
    d_kpi = np.abs(inst.values["kpi"] - fixed.values["kpi"]) * DEG
    i0 = int(np.argmin(np.abs(travel)))
    assert d_caster[i0] < 0.1 and d_kpi[i0] < 0.15
    assert np.max(d_caster) > 0.5 and np.max(d_kpi) > 0.5


def _perturbed_sweep(sm, tol, k, h, travel):
    c = tol.components[k]
    q = sm.q0.copy()
    rates = None
    if c.site is not None:
        q[sm.model.joints[sm.model.getJointId("param:" + c.site.name)].idx_q] += h
    else:
        if not sm.bushings:
            return None
        kt = np.array([b.kt for b in sm.bushings])
        kr = np.array([b.kr for b in sm.bushings])
        i = [b.name for b in sm.bushings].index(c.bushing)
        for ax in c.axes:
            (kt if c.translational else kr)[i, ax] += h
        rates = (kt, kr)
    return mp.sweep(sm, travel, q_start=q, rates=rates, options=TIGHT)


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
@pytest.mark.parametrize("name", ["macpherson", "double_wishbone"])
def test_instantaneous_axis_sensitivities_vs_finite_differences(name, mode):
    spec = _spec(name, True)
    tol = mp.load_tolerances(URDF_DIR / f"{name}.tolerances.toml", spec)
    sm = build_sensitivity_model(spec, tol, mode=mode)
    travel = np.array([-0.04, 0.0, 0.05])
    res = sensitivity_sweep(sm, tol, travel, options=TIGHT)
    worst = 0.0
    for k, c in enumerate(tol.components):
        if c.site is not None:
            h = 1e-5
        else:
            b = [x for x in sm.spec.bushings if x.name == c.bushing][0]
            h = 1e-4 * (b.force_stiffness if c.translational else b.torque_stiffness)[c.axes[0]]
        rp, rm = _perturbed_sweep(sm, tol, k, h, travel), _perturbed_sweep(sm, tol, k, -h, travel)
        for name_ in steer_axis_names():
            an = res.gradient[name_][:, k]
            if rp is None:  # kinematic mode: bushing rates do not exist
                assert np.all(np.abs(an) < 1e-12), (c.name, name_)
                continue
            fd = (rp.values[name_] - rm.values[name_]) / (2 * h)
            scale = np.max(np.abs(res.gradient[name_]))
            for i in range(travel.size):
                if abs(fd[i]) > 1e-3 * scale:
                    err = abs(an[i] - fd[i]) / abs(fd[i])
                    worst = max(worst, err)
                    assert err < 1e-5, (c.name, name_, travel[i], an[i], fd[i])
                else:
                    assert abs(an[i] - fd[i]) < 1e-7 * scale, (c.name, name_, an[i], fd[i])
    print(f"worst relative FD disagreement: {worst:.2e}")


def test_no_rack_no_steering_characteristics():
    """A semi-trailing arm (one DOF, no rack, no sus:steer_axis): the steer-axis
    characteristics are absent from the sweep, its files and its sensitivities."""
    table = semi_trailing_arm_table()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        text = build_urdf(parse_hardpoints(table, path="sta.toml"))
    assert "<sus:steer_axis" not in text and "<sus:rack" not in text
    spec = parse_spec(text, path="<semi_trailing_arm>")
    sm = mp.build_model(spec)
    assert sm.steer_mode is None
    res = mp.sweep(sm, np.linspace(-0.05, 0.05, 11))
    for k in steer_axis_names():
        assert k not in res.values and k not in res.design
        assert f"{k}_mm" not in res.to_dict() and f"{k}_deg" not in res.to_dict()
    assert {"toe", "camber", "camber_projected", "bump_steer"} <= res.values.keys()
    assert np.all(np.isfinite(res.values["toe"]))
    bush = {"kind": "bushing_radial", "element": "PO", "unit": "N/mm"}
    data = {
        "sigma_rule": 3.0,
        "limits": {"toe": {"band": 0.2, "unit": "deg"}},
        "variable": [{"name": "po_radial", **bush, "nominal": 1e4, "tolerance": 1e3}],
    }
    tol = parse_tolerances(data, spec, path="sta.tolerances.toml")
    sens = sensitivity_sweep(build_sensitivity_model(spec, tol), tol, [-0.02, 0.0, 0.02])
    assert "toe" in sens.gradient and not set(steer_axis_names()) & sens.gradient.keys()
    data["limits"]["caster"] = {"band": 0.1, "unit": "deg"}
    tol = parse_tolerances(data, spec, path="sta.tolerances.toml")
    with pytest.raises(ModelError, match=r"\[limits\] caster: <semi_trailing_arm> has no steer"):
        sensitivity_sweep(build_sensitivity_model(spec, tol), tol, [0.0])


def test_steer_axis_element_errors():
    text = _text("macpherson")
    inst = _instantaneous(text)
    bad = inst.replace('mode="instantaneous"', 'mode="virtual"')
    with pytest.raises(FormatError, match=r"mode = 'virtual' must be 'fixed' or 'instantaneous'"):
        parse_spec(bad)
    with_points = re.sub(
        r"<sus:steer_axis>", '<sus:steer_axis mode="instantaneous">', text, count=1
    )
    with pytest.raises(FormatError, match="takes no lower/upper points"):
        parse_spec(with_points)
    no_rack = re.sub(r"<sus:rack[^>]*/>", "", inst)
    with pytest.raises(FormatError, match="needs a <sus:rack>"):
        parse_spec(no_rack)
    two = text.replace("</robot>", '<sus:steer_axis mode="instantaneous"/></robot>')
    with pytest.raises(FormatError, match="at most one <sus:steer_axis>, found 2"):
        parse_spec(two)
    # without the element and with a rack: the instantaneous axis
    absent = re.sub(r"<sus:steer_axis>.*?</sus:steer_axis>", "", text, flags=re.S)
    assert mp.build_model(parse_spec(absent)).steer_mode == "instantaneous"
    assert mp.build_model(parse_spec(text)).steer_mode == "fixed"


def test_definitions_of_camber_scrub_and_trail():
    """The projected camber follows tan = tan(camber) / cos(toe); the ISO scrub and trail
    equal the vehicle-axis ones at zero toe and rotate with the steered wheel."""
    sm = mp.build_model(_spec("macpherson", False))
    st = steering_sweep(sm, np.array([-0.02, 0.0, 0.02]))
    v = mp.sweep(sm, [0.0]).design
    assert np.tan(v["camber_projected"]) == pytest.approx(
        np.tan(v["camber"]) / np.cos(v["toe"]), rel=1e-12
    )
    for i in range(3):
        toe = st.values["toe"][i]
        # the offset vector resolved in the steered wheel's ground axes (rotation by toe)
        sx, tx = st.values["scrub_radius"][i], st.values["trail"][i]
        c, s = np.cos(toe), np.sin(toe)
        assert st.values["scrub_iso"][i] == pytest.approx(c * sx - s * tx, abs=1e-12)
        assert st.values["trail_iso"][i] == pytest.approx(c * tx + s * sx, abs=1e-12)
    assert "camber_projected" in names(kind="wheel")
    assert {"scrub_iso", "trail_iso"} <= set(steer_axis_names())


def test_perturbed_designs_carry_the_instantaneous_axis():
    """The nonlinear model of the reliability methods (a perturbed design, bushing rates
    included): one-by-one and batched values agree, and the exact gradients at a design away
    from nominal agree with central differences of the re-solved values."""
    from macpherson.sensitivity.perturbed import PositionModel

    spec = _spec("double_wishbone", True)
    tol = mp.load_tolerances(URDF_DIR / "double_wishbone.tolerances.toml", spec)
    sm = build_sensitivity_model(spec, tol)
    pm = PositionModel(sm, tol, 0.03)
    sig = tol.sigma()
    x = pm.x0 + 1.5 * sig * np.where(np.arange(sig.size) % 2, 1.0, -1.0)
    vals, grads = pm.values_and_gradients(x)
    batch = pm.values_batch(np.array([x, pm.x0]))
    for k in steer_axis_names():
        assert batch[k][0] == pytest.approx(vals[k], abs=1e-9)
        assert batch[k][1] == pytest.approx(pm.values(pm.x0)[k], abs=1e-9)
    worst = 0.0
    for c in range(sig.size):
        h = 1e-2 * sig[c]
        e = np.zeros(sig.size)
        e[c] = h
        vp, vm = (
            pm.values(x + e, start=(x, pm.solve(x)[0])),
            pm.values(x - e, start=(x, pm.solve(x)[0])),
        )
        for k in steer_axis_names():
            fd = (vp[k] - vm[k]) / (2 * h)
            scale = np.max(np.abs(grads[k] * sig))
            err = abs(grads[k][c] - fd) * sig[c]
            worst = max(worst, err / scale)
            assert err < 1e-5 * scale, (tol.components[c].name, k, grads[k][c], fd)
    print(f"worst FD disagreement (relative to the largest sigma-scaled gradient): {worst:.1e}")


def test_events_carry_the_instantaneous_axis():
    """Steering and load events report the instantaneous kingpin at each of their
    equilibria: at rack 0 / zero load, the sweep's value at that travel."""
    from macpherson.events.loads import load_sweep

    sm = mp.build_model(_spec("double_wishbone", True))
    ref = mp.sweep(sm, [0.02], options=TIGHT)
    st = steering_sweep(sm, np.array([-0.01, 0.0, 0.01]), travel=0.02, options=TIGHT)
    ls = load_sweep(sm, "lateral", np.array([-500.0, 0.0, 500.0]), travel=0.02, options=TIGHT)
    for k in steer_axis_names():
        assert st.values[k][1] == pytest.approx(ref.values[k][0], abs=1e-9)
        assert ls.values[k][1] == pytest.approx(ref.values[k][0], abs=1e-9)
        assert np.all(np.isfinite(st.values[k])) and np.all(np.isfinite(ls.values[k]))
    assert abs(st.values["caster"][2] - st.values["caster"][0]) > 1e-4  # it moves with steer
