"""Chrono::Vehicle importer on Chrono's own files (tests/data/chrono/, BSD-3, see README)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import macpherson as mp
from macpherson.description import HardpointWarning, build_urdf
from macpherson.description.chrono import load_chrono
from macpherson.exceptions import FormatError

from . import direct_solve

DATA = Path(__file__).resolve().parents[1] / "data" / "chrono"
TRAVEL = "-50:50:5"
ISO = np.array([-1.0, -1.0, 1.0])  # ISO 8855 -> project axes (a half turn about z)


def _raw_points(path: Path, side: int) -> tuple[dict, str]:
    """Hardpoints read straight from the JSON (left corner, ISO, m) -> project frame, side."""
    d = json.loads(path.read_text())
    mirror = np.array([1.0, 1.0 if side < 0 else -1.0, 1.0])

    def pt(sec, key):
        return ISO * mirror * np.array(d[sec][key], float)

    if d["Template"] == "MacPhersonStrut":
        arm = "Control Arm"
        pts = {
            "A": pt(arm, "Location Chassis Front"),
            "G": pt(arm, "Location Chassis Back"),
            "B": pt(arm, "Location Upright"),
            "C": pt("Spring", "Location Chassis"),
            "D": pt("Spring", "Location Upright"),
        }
        solve = direct_solve.macpherson
    elif d["Template"] == "MultiLink":  # the A-arm as two rods to its ball joint
        ua, lat, tl = "Upper Arm", "Lateral", "Trailing Link"
        pts = {
            "L1C": pt(lat, "Location Chassis"),
            "L1U": pt(lat, "Location Upright"),
            "L2C": pt(tl, "Location Chassis"),
            "L2U": pt(tl, "Location Upright"),
            "U1C": pt(ua, "Location Chassis Front"),
            "U2C": pt(ua, "Location Chassis Back"),
            "U1U": pt(ua, "Location Upright"),
            "U2U": pt(ua, "Location Upright"),
        }
        solve = direct_solve.five_link
    else:
        lo, up = "Lower Control Arm", "Upper Control Arm"
        pts = {
            "LF": pt(lo, "Location Chassis Front"),
            "LR": pt(lo, "Location Chassis Back"),
            "UF": pt(up, "Location Chassis Front"),
            "UR": pt(up, "Location Chassis Back"),
            "BL": pt(lo, "Location Upright"),
            "BU": pt(up, "Location Upright"),
        }
        solve = direct_solve.double_wishbone
    pts |= {
        "T": pt("Tierod", "Location Chassis"),
        "H": pt("Tierod", "Location Upright"),
        "E": pt("Spindle", "COM"),
    }
    return pts, solve


@pytest.mark.parametrize(
    "stem",
    ["MacPhersonStrut", "DoubleWishbone", "HMMWV_DoubleWishboneFront_bushings", "MultiLink"],
)
@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.filterwarnings("ignore::macpherson.description.HardpointWarning")
def test_import_loads_builds_and_sweeps_like_a_direct_solve(stem, side, tmp_path):
    path = DATA / f"{stem}.json"
    imp = load_chrono(path, side=side)
    out = tmp_path / "imported.urdf"
    out.write_text(build_urdf(imp.table))
    spec = mp.load_spec(out)
    assert spec.wheel.side == (1 if side == "right" else -1)
    res = mp.sweep(mp.build_model(spec, mode="kinematic"), mp.travel_grid(TRAVEL))
    s = 1 if side == "right" else -1
    pts, solve = _raw_points(path, s)
    toe_ref, camber_ref = solve(pts, res.travel, s)
    assert np.ptp(toe_ref) > 0.1 and np.ptp(camber_ref) > 0.5  # curves that can differ
    np.testing.assert_allclose(np.degrees(res.values["toe"]), toe_ref, atol=1e-6, rtol=0)
    np.testing.assert_allclose(np.degrees(res.values["camber"]), camber_ref, atol=1e-6, rtol=0)
    assert f"{side} wheel" in out.read_text().splitlines()[1]
    assert any("tyre radius 300 mm assumed" in n for n in imp.notes)
    assert any("Shock" in n for n in imp.notes)  # the damper is reported, not dropped


def test_multilink_universal_axes_and_spring_on_the_trailing_link():
    """Chrono's universal-joint axes are kept (chassis axis on the first revolute, the link's
    on the second) and the spring sits on the trailing link, as in ChMultiLink."""
    d = json.loads((DATA / "MultiLink.json").read_text())
    spec = mp.parse_spec(build_urdf(load_chrono(DATA / "MultiLink.json").table))
    mirror = np.array([1.0, -1.0, 1.0])  # right corner
    for rod, sec in (("L1", "Lateral"), ("L2", "Trailing Link")):
        for j, key in ((1, "Universal Joint Axis Chassis"), (2, "Universal Joint Axis Link")):
            v = ISO * mirror * np.array(d[sec][key])
            np.testing.assert_allclose(
                spec.joint(f"{rod}_{j}").axis, v / np.linalg.norm(v), atol=1e-9
            )
    (spring,) = spec.springs
    assert spring.link_b == "L2"
    tl_c = ISO * mirror * np.array(d["Trailing Link"]["Location Chassis"])
    seat = ISO * mirror * np.array(d["Spring"]["Location Link"])
    np.testing.assert_allclose(spring.point_b, seat - tl_c, atol=1e-12)
    assert spec.rack is None


def test_static_toe_and_camber_follow_chrono(tmp_path):
    """Chrono turns the spindle by Rz(toe) Rx(camber) (right side); toe-in and top-out are
    positive there as here."""
    d = json.loads((DATA / "DoubleWishbone.json").read_text())
    d["Toe Angle (deg)"], d["Camber Angle (deg)"] = 0.5, -1.25
    f = tmp_path / "dw.json"
    f.write_text(json.dumps(d))
    spec = mp.parse_spec(build_urdf(load_chrono(f).table))
    res = mp.sweep(mp.build_model(spec, mode="kinematic"), mp.travel_grid(TRAVEL))
    assert np.degrees(res.design["toe"]) == pytest.approx(0.5, abs=1e-9)
    assert np.degrees(res.design["camber"]) == pytest.approx(-1.25, abs=1e-9)
    # Chrono's right spindle y axis points left; the outboard spin axis is its opposite
    spin_iso = -Rotation.from_euler("ZX", np.radians([0.5, -1.25])).apply([0.0, 1.0, 0.0])
    pts, solve = _raw_points(f, 1)
    toe_ref, camber_ref = solve(pts, res.travel, 1, spin0=ISO * spin_iso)
    np.testing.assert_allclose(np.degrees(res.values["toe"]), toe_ref, atol=1e-6, rtol=0)
    np.testing.assert_allclose(np.degrees(res.values["camber"]), camber_ref, atol=1e-6, rtol=0)


def test_spring_pulling_at_design_warns():
    """Chrono's design position need not be a static equilibrium: its generic strut's spring
    is 34 mm longer than free at design; the build says so."""
    with pytest.warns(HardpointWarning, match=r"free length 306.0 mm is shorter than the design"):
        build_urdf(load_chrono(DATA / "MacPhersonStrut.json").table)


@pytest.mark.filterwarnings(
    "ignore:.*the spring pulls at design:macpherson.description.HardpointWarning"
)
def test_semi_trailing_arm_import(tmp_path):
    """One DOF, no steering: loads; the compliant sweep (stiff bushings) follows the rigid
    rotation about the pivot axis; the kinematic sweep is compared exactly once the one-DOF
    kinetics bug (issue 14, item 5) is fixed."""
    d = json.loads((DATA / "SemiTrailingArm.json").read_text())
    text = build_urdf(load_chrono(DATA / "SemiTrailingArm.json").table)
    out = tmp_path / "sta.urdf"
    out.write_text(text)
    spec = mp.load_spec(out)
    assert spec.rack is None and spec.joint("arm_mount").parent == "chassis"
    mirror = ISO * np.array([1.0, -1.0, 1.0])
    ta = d["Trailing Arm"]
    pts = {
        "PO": mirror * np.array(ta["Location Chassis Outer"]),
        "PI": mirror * np.array(ta["Location Chassis Inner"]),
        "E": mirror * np.array(d["Spindle"]["COM"]),
    }
    grid = mp.travel_grid(TRAVEL)
    comp = mp.sweep(mp.build_model(spec, mode="compliant"), grid)
    toe_ref, camber_ref = direct_solve.semi_trailing_arm(pts, comp.travel, 1)
    assert np.ptp(toe_ref) > 1.0 and np.ptp(camber_ref) > 2.0
    # bushing deflection under the spring (1e5 N/mm): hundredths of a degree at most
    np.testing.assert_allclose(np.degrees(comp.values["toe"]), toe_ref, atol=1e-3, rtol=0)
    np.testing.assert_allclose(np.degrees(comp.values["camber"]), camber_ref, atol=0.02, rtol=0)
    try:
        kin = mp.sweep(mp.build_model(spec, mode="kinematic"), grid)
    except ValueError as exc:  # the known one-DOF shape bug in kinetics.py, fixed elsewhere
        if "matmul" not in str(exc):
            raise
        pytest.xfail(f"one-DOF kinematic sweep: {exc}")
    np.testing.assert_allclose(np.degrees(kin.values["toe"]), toe_ref, atol=1e-6, rtol=0)
    np.testing.assert_allclose(np.degrees(kin.values["camber"]), camber_ref, atol=1e-6, rtol=0)


@pytest.mark.filterwarnings("ignore::macpherson.description.HardpointWarning")
def test_compliant_mode_of_an_import_is_close_to_kinematic():
    spec = mp.parse_spec(build_urdf(load_chrono(DATA / "MacPhersonStrut.json").table))
    grid = mp.travel_grid("-30:30:30")
    kin = mp.sweep(mp.build_model(spec, mode="kinematic"), grid)
    comp = mp.sweep(mp.build_model(spec, mode="compliant"), grid)
    np.testing.assert_allclose(comp.values["toe"], kin.values["toe"], atol=np.radians(0.01))


def test_unsupported_and_bad_files_refused(tmp_path):
    f = tmp_path / "irs.json"
    f.write_text(json.dumps({"Type": "Suspension", "Template": "ThreeLinkIRS"}))
    with pytest.raises(FormatError, match=r'"Template" = \'ThreeLinkIRS\' is not supported'):
        load_chrono(f)
    d = json.loads((DATA / "MacPhersonStrut.json").read_text())
    d["Control Arm"]["Location Chassis Front"] = [220.0, 520.0, -156.0]
    f.write_text(json.dumps(d))
    with pytest.raises(
        FormatError, match=r'"Control Arm"\."Location Chassis Front": .*looks like mm'
    ):
        load_chrono(f)
    d = json.loads((DATA / "MacPhersonStrut.json").read_text())
    d["Control Arm"]["Location Chasis Front"] = d["Control Arm"].pop("Location Chassis Front")
    f.write_text(json.dumps(d))
    with pytest.raises(FormatError, match=r'"Control Arm"\."Location Chassis Front": missing'):
        load_chrono(f)
    d = json.loads((DATA / "MacPhersonStrut.json").read_text())
    d["Anti-roll Bar"] = {"Stiffness": 1.0}
    f.write_text(json.dumps(d))
    with pytest.raises(
        FormatError, match=r"not understood by the importer \(refused, not ignored\)"
    ):
        load_chrono(f)


def test_nonlinear_spring_curve_is_replaced_by_its_tangent():
    imp = load_chrono(DATA / "HMMWV_DoubleWishboneFront_bushings.json")
    s = imp.table.spring
    length = float(np.linalg.norm(s.upper - s.lower))
    # the curve is 3629.923 N at +-0.02 m and 8991.945 N at +-0.04 m around 0; the design
    # deformation is length - 0.339 m, between -0.1 and -0.08 m: slope (52791.592 -
    # 31840.681) / 0.02 m there, force -(f(d)) as compression
    d = length - 0.339
    assert -0.1 < d < -0.08
    assert s.rate == pytest.approx((52791.592 - 31840.681) / 0.02, rel=1e-9)
    f_d = -52791.592 + (d + 0.1) / 0.02 * (52791.592 - 31840.681)
    assert s.rate * (s.free_length - length) == pytest.approx(-f_d, rel=1e-9)
    assert any("tangent at the design length" in n for n in imp.notes)
    assert any("Chrono bushing data" in n for n in imp.notes)


def test_arm_bushing_data_become_the_arm_bushings_rates(tmp_path):
    """Chrono's one revolute bushing per arm (7e7 N/m, 1e5 N m/rad, free about the arm axis)
    as the arm's two chassis bushings: half the linear rate each (the same translational
    stiffness), the ideal joint's torsion; written into the URDF; bad data refused."""
    from macpherson.description.chrono import IDEAL_BUSHING

    imp = load_chrono(DATA / "HMMWV_DoubleWishboneFront_bushings.json")
    tiny = IDEAL_BUSHING[1][0]
    for name in ("LF", "LR", "UF", "UR"):
        b = imp.table.bushings[name]
        assert b.force == pytest.approx((3.5e7, 3.5e7, 3.5e7))
        assert b.torque == pytest.approx((tiny, tiny, tiny))  # the pair's lever arm wins
    assert not any(n.startswith("ideal joints") for n in imp.notes)
    lower = next(n for n in imp.notes if n.startswith("Lower Control Arm"))
    # across the axis: the pair's lever arm 7e7 * d^2 / 4, d = |LF - LR| = 0.446 m
    assert "6.07555e+07 N mm/deg against Chrono's 1.74533e+06" in lower
    spec = mp.parse_spec(build_urdf(imp.table))
    rates = {b.name: b.force_stiffness for b in spec.bushings}
    assert rates["LF"] == pytest.approx((3.5e7,) * 3)
    res = mp.sweep(mp.build_model(spec), mp.travel_grid("-40:40:20"))
    assert np.all(np.isfinite(res.values["toe"]))
    # the generic file without bushing data keeps the ideal joints
    plain = load_chrono(DATA / "DoubleWishbone.json")
    assert plain.table.bushings["LF"].force == IDEAL_BUSHING[0]
    d = json.loads((DATA / "HMMWV_DoubleWishboneFront_bushings.json").read_text())
    d["Lower Control Arm"]["Bushing Data"]["Stiffness Linear"] = -1.0
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    with pytest.raises(FormatError, match=r'"Stiffness Linear": -1.0 must be > 0'):
        load_chrono(f)
    d["Lower Control Arm"]["Bushing Data"]["Stiffness Linear"] = 7e7
    d["Lower Control Arm"]["Bushing Data"]["Preload"] = 1.0
    f.write_text(json.dumps(d))
    with pytest.raises(FormatError, match=r'"Preload": not understood by the importer'):
        load_chrono(f)
