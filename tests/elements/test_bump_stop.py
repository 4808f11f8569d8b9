"""Bump and rebound stops: the curve (C1, monotone, zero at contact, linear beyond), the
element's tangent against central differences, engagement only beyond the clearance, nothing
changed when disengaged, and the reader's errors."""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp
from macpherson.description.hardpoints import parse_hardpoints
from macpherson.elements.bump_stop import check_curve, curve
from macpherson.exceptions import FormatError
from macpherson.solve.equilibrium import evaluate

from ..conftest import URDF_DIR
from ..fd import rel_err, tangent_fd

#: The bundled strut without its own stops (beyond its travel; these tests add their own).
BUNDLED = re.sub(
    r"<sus:bump_stop .*?</sus:bump_stop>",
    "",
    (URDF_DIR / "macpherson.urdf").read_text(),
    flags=re.S,
)
#: The bundled strut's spring seats: the damper's compression (seat distance 145.3 mm at
#: design, 59.0 mm at +90 mm and 219.9 mm at -80 mm of wheel travel).
ENDS = (
    '<sus:end_A link="chassis" xyz="0.9982 0.567 0.558"/>'
    '<sus:end_B link="knuckle" xyz="0.0173 -0.0883 0.444"/>'
)
CURVE = '<sus:curve deflection_mm="0 5 10 20 30" force_N="0 250 1000 4500 12000"/>'


def stop_xml(name="jounce", stop="bump", clearance="0.06", ends=ENDS, curve_xml=CURVE) -> str:
    return (
        f'<sus:bump_stop name="{name}" type="{stop}" clearance="{clearance}">'
        f"{ends}{curve_xml}</sus:bump_stop>"
    )


def strut_with(*stops: str) -> mp.SuspensionSpec:
    """The bundled strut with stops added (a test URDF: the bundled file is generated from
    its hardpoint table and carries none)."""
    text = BUNDLED.replace("</robot>", "".join(stops) + "\n</robot>")
    return mp.parse_spec(text, path="strut_with_stops.urdf")


def test_curve_is_c1_monotone_and_linear_beyond_the_last_point():
    sm = mp.build_model(strut_with(stop_xml()))
    (st,) = sm.elements["bump_stop"]
    d = np.linspace(-0.01, 0.05, 6001)
    f, df = curve(st, d)
    assert np.all(f[d <= 0.0] == 0.0) and np.all(df[d <= 0.0] == 0.0)
    assert np.all(np.diff(f) >= 0.0)  # monotone
    knots = np.array(st.deflection)
    assert np.allclose(curve(st, knots)[0], st.force, rtol=1e-12, atol=1e-9)
    # C1: value and slope continuous at every knot
    for x in knots:
        (f_lo, f_hi), (s_lo, s_hi) = curve(st, np.array([x - 1e-10, x + 1e-10]))
        assert abs(f_hi - f_lo) <= 2e-10 * 7.5e5 * 1.001  # [N]: no jump beyond slope * 2e-10
        assert abs(s_hi - s_lo) < 1e-6 * 7.5e5  # [N/m], against the largest slope
    # derivative is the slope of the force (central differences)
    h = 1e-7
    x = np.array([0.002, 0.007, 0.015, 0.025, 0.04])
    fd = (curve(st, x + h)[0] - curve(st, x - h)[0]) / (2 * h)
    assert rel_err(curve(st, x)[1], fd) < 1e-6
    # linear beyond the last point with the last segment's slope
    slope = (12000.0 - 4500.0) / 0.010
    assert np.allclose(
        curve(st, np.array([0.04, 0.05]))[0], 12000.0 + slope * np.array([0.01, 0.02])
    )


@pytest.mark.parametrize("stop,clearance", [("bump", "0.03"), ("rebound", "0.02")])
def test_tangent_vs_fd_when_engaged(rng, stop, clearance):
    """The whole assembly's tangent with an engaged stop against central differences."""
    spec = strut_with(stop_xml(stop=stop, clearance=clearance))
    sm = mp.build_model(spec)
    sd = sm.create_data()
    travel = 0.06 if stop == "bump" else -0.055
    eq = mp.solve_equilibrium(sm, sd, travel)
    asm = evaluate(sm, sd, eq.q, eq.lam, eq.target if hasattr(eq, "target") else 0.0)
    (st,) = sm.elements["bump_stop"]
    pin.forwardKinematics(sm.model, sd.data, eq.q)
    o = sd.data.oMi
    length = np.linalg.norm(o[st.b.joint].act(st.b.point) - o[st.a.joint].act(st.a.point))
    defl = st.sign * (st.contact_length - length)
    assert 0.005 < defl < 0.05  # engaged
    for spread in (0.0, 1e-3):
        q = pin.integrate(sm.model, eq.q, spread * rng.standard_normal(sm.nv))
        lam = eq.lam
        ev = evaluate(sm, sd, q, lam, 0.0)
        k_fd = tangent_fd(
            sm.model, q, lambda x, lam=lam: evaluate(sm, sd, x, lam, 0.0, tangent=False).residual
        )
        assert rel_err(ev.tangent, k_fd) < 1e-7
    del asm


def _stop_forces(sm, q):
    """Generalized forces of the stops alone (the model minus the same model without)."""
    sd = sm.create_data()
    lam = np.zeros(sm.n_constraints)
    return evaluate(sm, sd, q, lam, 0.0, tangent=True)


def test_stop_element_tangent_alone_vs_fd(rng):
    """The stop's own generalized force and stiffness (difference of two models that differ
    only by the stop) against central differences, engaged."""
    with_stop = mp.build_model(strut_with(stop_xml(clearance="0.03")))
    without = mp.build_model(mp.parse_spec(BUNDLED, path="strut.urdf"))
    assert with_stop.nv == without.nv
    eq = mp.solve_equilibrium(with_stop, with_stop.create_data(), 0.07)
    sd1, sd0 = with_stop.create_data(), without.create_data()
    lam = np.zeros(with_stop.n_constraints)

    def q_stop(x):
        return (
            evaluate(with_stop, sd1, x, lam, 0.0, tangent=False).q_forces
            - evaluate(without, sd0, x, lam, 0.0, tangent=False).q_forces
        )

    q = pin.integrate(with_stop.model, eq.q, 1e-3 * rng.standard_normal(with_stop.nv))
    k = evaluate(with_stop, sd1, q, lam, 0.0).tangent - evaluate(without, sd0, q, lam, 0.0).tangent
    k_fd = tangent_fd(with_stop.model, q, lambda x: -q_stop(x))
    assert np.max(np.abs(q_stop(q))) > 100.0  # engaged: hundreds of N
    assert rel_err(k, k_fd) < 1e-7


def test_engages_only_beyond_its_clearance_and_changes_the_curves_there():
    grid = mp.travel_grid("-80:90:5")
    plain = mp.sweep(mp.build_model(mp.parse_spec(BUNDLED, path="strut.urdf")), grid)
    stopped = mp.sweep(mp.build_model(strut_with(stop_xml(clearance="0.06"))), grid)
    # the seats close by 60 mm at about +63 mm of wheel travel
    compression = plain.values["spring_length"][grid == 0.0] - plain.values["spring_length"]
    free = compression < 0.06 - 1e-4
    engaged = compression > 0.06 + 1e-4
    assert free.sum() > 20 and engaged.sum() >= 4
    for key in ("wheel_load", "toe", "camber", "spring_length"):
        a, b = plain.values[key], stopped.values[key]
        # the same equilibria (the sweep's continuation from other starts: solver precision)
        assert np.allclose(a[free], b[free], rtol=1e-9, atol=1e-12), key
    extra = stopped.values["wheel_load"][engaged] - plain.values["wheel_load"][engaged]
    assert np.all(extra > 0.0) and np.all(np.diff(extra) > 0.0)  # the stop carries load
    assert not np.allclose(stopped.values["toe"][engaged], plain.values["toe"][engaged])


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_stops_beyond_the_travel_change_nothing(mode):
    """Bump (95 mm) and rebound (85 mm) stops beyond the -80..+90 mm travel: every curve of
    the sweep bit for bit as without them."""
    grid = mp.travel_grid("-80:90:1")
    plain = mp.sweep(mp.build_model(mp.parse_spec(BUNDLED, path="s.urdf"), mode=mode), grid)
    spec = strut_with(stop_xml("jounce", "bump", "0.095"), stop_xml("rebound", "rebound", "0.085"))
    stopped = mp.sweep(mp.build_model(spec, mode=mode), grid)
    for key, val in plain.values.items():
        assert np.array_equal(val, stopped.values[key]), key


@pytest.mark.parametrize(
    "xml,match",
    [
        (stop_xml(stop="bumper"), r"type = 'bumper' \(valid: bump, rebound\)"),
        (stop_xml(clearance="-0.01"), r"clearance = -0.01 m must be >= 0 m"),
        (stop_xml(clearance="0.2"), r"clearance = 0.2 m must be below the ends' design"),
        (
            stop_xml(curve_xml='<sus:curve deflection_mm="1 5" force_N="0 250"/>'),
            r"deflection_mm = \[1, 5\] and force_N = \[0, 250\] must be two lists of the same "
            r"length \(at least 2\) starting at 0 mm, 0 N",
        ),
        (
            stop_xml(curve_xml='<sus:curve deflection_mm="0 5 5" force_N="0 250 300"/>'),
            r"deflection_mm = \[0, 5, 5\] must increase strictly \(valid: 0 < d1 < d2",
        ),
        (
            stop_xml(curve_xml='<sus:curve deflection_mm="0 5 9" force_N="0 250 200"/>'),
            r"force_N = \[0, 250, 200\] must not decrease .*\(valid: 0 <= f1 <= f2",
        ),
        (
            stop_xml(curve_xml='<sus:curve deflection_mm="0 5 9" force_N="0 250"/>'),
            r"sus:curve force_N = '0 250' needs 3 numbers, has 2",
        ),
        (
            stop_xml(ends='<sus:end_A link="chassis"/><sus:end_B link="chassis" xyz="0 0 1"/>'),
            r"both ends are on link 'chassis'",
        ),
        (stop_xml().replace("type=", "kind="), r"unknown attribute 'kind' on <sus:bump_stop>"),
        (stop_xml() + stop_xml(), r"duplicate sus:bump_stop name\(s\) \['jounce'\]"),
    ],
)
def test_reader_errors(xml, match):
    text = BUNDLED.replace("</robot>", xml + "</robot>")
    with pytest.raises(FormatError, match=match):
        mp.parse_spec(text, path="stops.urdf")


@pytest.mark.parametrize(
    ("d_mm", "f_n", "match"),
    [
        ([1, 5], [0, 250], r"same length \(at least 2\) starting at 0 mm, 0 N"),
        ([0], [0], r"same length \(at least 2\) starting at 0 mm, 0 N"),
        ([0, 5, 5], [0, 250, 300], r"deflection_mm = \[0, 5, 5\] must increase strictly"),
        ([0, 5, 9], [0, 250, 200], r"force_N = \[0, 250, 200\] must not decrease"),
        ([0, 5, 9], [0, 0, 0], r"force_N = \[0, 0, 0\] must not decrease and must end above"),
    ],
)
def test_both_readers_check_the_curve_with_the_same_message(d_mm, f_n, match):
    """The URDF reader and the hardpoint-table reader refuse a bad curve with the same
    one-line message (:func:`check_curve`), naming the file and each its own element."""
    fmt = " ".join(f"{x:g}" for x in d_mm), " ".join(f"{x:g}" for x in f_n)
    xml = stop_xml(curve_xml=f'<sus:curve deflection_mm="{fmt[0]}" force_N="{fmt[1]}"/>')
    with pytest.raises(FormatError, match=match) as urdf:
        mp.parse_spec(BUNDLED.replace("</robot>", xml + "</robot>"), path="stops.urdf")
    table = tomllib.loads((URDF_DIR / "macpherson.hardpoints.toml").read_text())
    table["bump_stops"]["jounce_bumper"].update(deflection_mm=d_mm, force_N=f_n)
    with pytest.raises(FormatError, match=match) as toml:
        parse_hardpoints(table, path="t.toml")
    head_u, head_t = "stops.urdf, sus:bump_stop 'jounce': ", "t.toml, bump_stops.jounce_bumper: "
    assert str(urdf.value).startswith(head_u) and str(toml.value).startswith(head_t)
    assert str(urdf.value)[len(head_u) :] == str(toml.value)[len(head_t) :]
    assert "\n" not in str(urdf.value)
    with pytest.raises(FormatError, match=match) as direct:
        check_curve(d_mm, f_n, path="stops.urdf", element="sus:bump_stop 'jounce'")
    assert str(direct.value) == str(urdf.value)


def test_both_readers_check_the_type_with_the_same_message():
    with pytest.raises(FormatError, match=r"type = 'bumper' \(valid: bump, rebound\)") as urdf:
        mp.parse_spec(BUNDLED.replace("</robot>", stop_xml(stop="bumper") + "</robot>"))
    table = tomllib.loads((URDF_DIR / "macpherson.hardpoints.toml").read_text())
    table["bump_stops"]["jounce_bumper"]["type"] = "bumper"
    with pytest.raises(FormatError, match=r"jounce_bumper\.type: type = 'bumper'") as toml:
        parse_hardpoints(table, path="t.toml")
    assert str(urdf.value).partition(": ")[2] == str(toml.value).partition(": ")[2]


def test_viewer_draws_the_stop_from_its_primitives():
    """The scene asks each element for its primitives: the stop is a segment between its ends
    (its node's local z scaled by the ends' distance)."""
    from macpherson.viewer.scene import frame_transforms, node_paths

    sm = mp.build_model(strut_with(stop_xml()))
    paths = node_paths(sm)
    node = "suspension/bump_stops/jounce"
    assert node in paths and "suspension/springs/spring" in paths
    (st,) = sm.elements["bump_stop"]
    t = frame_transforms(sm, None, sm.q0)[node]
    sd = sm.create_data()
    pin.forwardKinematics(sm.model, sd.data, sm.q0)
    o = sd.data.oMi
    pa, pb = o[st.a.joint].act(st.a.point), o[st.b.joint].act(st.b.point)
    assert np.allclose(t[:3, 3], pa) and np.linalg.norm(t[:3, 2]) == pytest.approx(
        np.linalg.norm(pb - pa), rel=1e-12
    )
