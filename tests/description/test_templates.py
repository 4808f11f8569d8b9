"""Installed templates: the bundled URDFs regenerate byte for byte from their tables."""

from __future__ import annotations

import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import macpherson as mp
import macpherson.description
import macpherson.description.tolerances
from macpherson.description import TEMPLATES, build_urdf, load_hardpoints, parse_hardpoints
from macpherson.exceptions import FormatError

from ..tables import semi_trailing_arm_table
from . import direct_solve

URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"


@pytest.mark.parametrize("name", ["macpherson", "double_wishbone"])
def test_bundled_urdf_reproduced_byte_for_byte(name):
    text = build_urdf(load_hardpoints(URDF_DIR / f"{name}.hardpoints.toml"))
    assert text.encode() == (URDF_DIR / f"{name}.urdf").read_bytes()


def test_template_mismatch_and_unknown_template():
    t = load_hardpoints(URDF_DIR / "macpherson.hardpoints.toml")
    with pytest.raises(FormatError, match=r"template = 'macpherson' in the table, but"):
        build_urdf(t, "double_wishbone")
    with pytest.raises(FormatError, match=r"unknown template 'macpherso' \(did you mean"):
        build_urdf(t.__class__(**{**t.__dict__, "template": None}), "macpherso")


def test_registry_lists_required_points():
    assert set(TEMPLATES) >= {"macpherson", "double_wishbone", "multilink"}
    assert TEMPLATES["macpherson"].hardpoint_names == ("A", "G", "C", "T", "B", "D", "H")


def test_left_corner_builds_and_loads():
    t = load_hardpoints(URDF_DIR / "double_wishbone.hardpoints.toml").mirrored()
    spec = mp.parse_spec(build_urdf(t))
    assert spec.wheel.side == -1 and spec.wheel.spin_axis == (0.0, -1.0, 0.0)


TRAVEL = "-50:50:5"


def _table_points(path: Path) -> dict:
    """Points straight from the TOML (project frame, mm -> m), not through the reader."""
    d = tomllib.loads(path.read_text())
    pts = {k: np.array(v) / 1000.0 for k, v in d["hardpoints"].items()}
    pts["E"] = np.array(d["wheel"]["centre"]) / 1000.0
    return pts


def _kinematic_sweep(urdf_text: str):
    model = mp.build_model(mp.parse_spec(urdf_text), mode="kinematic")
    res = mp.sweep(model, mp.travel_grid(TRAVEL))
    return res.travel, np.degrees(res.values["toe"]), np.degrees(res.values["camber"])


@pytest.mark.parametrize(
    ("name", "solve"),
    [
        ("macpherson", direct_solve.macpherson),
        ("double_wishbone", direct_solve.double_wishbone),
        ("five_link", direct_solve.five_link),
    ],
)
@pytest.mark.parametrize("mirror", [False, True], ids=["right", "left"])
def test_template_sweep_matches_direct_constraint_solve(name, solve, mirror):
    path = URDF_DIR / f"{name}.hardpoints.toml"
    table = load_hardpoints(path)
    side = 1
    pts = _table_points(path)
    if mirror:
        table, side = table.mirrored(), -1
        pts = {k: v * [1, -1, 1] for k, v in pts.items()}
    travel, toe, camber = _kinematic_sweep(build_urdf(table))
    toe_ref, camber_ref = solve(pts, travel, side)
    # curves far from flat compared with the tolerance (the wishbone's bump steer is tuned small)
    assert np.ptp(toe_ref) > 5e-3 and np.ptp(camber_ref) > 0.05
    np.testing.assert_allclose(toe, toe_ref, atol=1e-6, rtol=0)
    np.testing.assert_allclose(camber, camber_ref, atol=1e-6, rtol=0)


def test_coil_over_on_the_upper_arm():
    """Moving the coil-over's lower eye to the upper arm changes the load path, not the
    kinematics; the spring seat is written in the upper arm's frame."""
    path = URDF_DIR / "double_wishbone.hardpoints.toml"
    d = tomllib.loads(path.read_text())
    d["spring"]["on"] = "upper_arm"
    d["spring"]["lower"] = [1000.0, 560.0, 222.0]
    d["spring"]["upper"] = [1000.0, 520.0, 420.0]
    spec = mp.parse_spec(build_urdf(parse_hardpoints(d, path="upper.toml")))
    (spring,) = spec.springs
    assert spring.link_b == "upper_arm"
    np.testing.assert_allclose(spring.point_b, np.array([120.0, 155.0, 8.0]) / 1000, atol=1e-12)
    res = mp.sweep(mp.build_model(spec, mode="compliant"), mp.travel_grid("-20:20:20"))
    assert np.all(res.values["spring_force"] > 0)
    travel, toe, camber = _kinematic_sweep(build_urdf(parse_hardpoints(d, path="upper.toml")))
    toe_ref, camber_ref = direct_solve.double_wishbone(_table_points(path), travel)
    np.testing.assert_allclose(toe, toe_ref, atol=1e-6, rtol=0)


def test_tolerances_out_nominals_match_the_bundled_files():
    """The written tolerance file validates against the built URDF and its nominals agree
    with the bundled tolerance files (which hold the paper's rounded values)."""
    from macpherson.description.tolerance_table import tolerance_text

    for name in ("macpherson", "double_wishbone"):
        table = load_hardpoints(URDF_DIR / f"{name}.hardpoints.toml")
        spec = mp.parse_spec(build_urdf(table))
        ours = tomllib.loads(tolerance_text(table, spec, f"{name}.urdf"))
        ref = tomllib.loads((URDF_DIR / f"{name}.tolerances.toml").read_text())
        assert [v["name"] for v in ours["variable"]] == [v["name"] for v in ref["variable"]]
        for a, b in zip(ours["variable"], ref["variable"], strict=True):
            assert a["nominal"] == pytest.approx(b["nominal"], abs=0.005), a["name"]
            assert a["tolerance"] == b["tolerance"]
        mp.description.tolerances.parse_tolerances(ours, mp.load_spec(URDF_DIR / f"{name}.urdf"))


def test_tolerances_out_follows_a_moved_hardpoint():
    from macpherson.description.tolerance_table import tolerance_text

    d = tomllib.loads((URDF_DIR / "macpherson.hardpoints.toml").read_text())
    d["hardpoints"]["B"][0] += 5.0
    table = parse_hardpoints(d, path="moved.toml")
    spec = mp.parse_spec(build_urdf(table))
    var = {v["name"]: v for v in tomllib.loads(tolerance_text(table, spec, "m.urdf"))["variable"]}
    assert var["lower_arm_Fx"]["nominal"] == pytest.approx(-38.6 + 5.0, abs=1e-9)
    d["tolerances"]["variable"][0]["nominal"] = 346.75
    with pytest.raises(FormatError, match=r"variable\[0\]\.nominal: nominal is computed"):
        tolerance_text(parse_hardpoints(d, path="t.toml"), spec, "m.urdf")


def test_five_link_without_rack_and_parallel_rods():
    """Without [rack] the toe link sits on the body (a rear axle); parallel lower rods give
    no virtual kingpin and are refused."""
    path = URDF_DIR / "five_link.hardpoints.toml"
    d = tomllib.loads(path.read_text())
    del d["rack"]
    spec = mp.parse_spec(build_urdf(parse_hardpoints(d, path="rear.toml")))
    assert spec.rack is None and spec.joint("T_1").parent == "chassis"
    travel, toe, camber = _kinematic_sweep(build_urdf(parse_hardpoints(d, path="rear.toml")))
    toe_ref, _ = direct_solve.five_link(_table_points(path), travel)
    np.testing.assert_allclose(toe, toe_ref, atol=1e-6, rtol=0)
    lf, lu = np.array(d["hardpoints"]["L1C"]), np.array(d["hardpoints"]["L1U"])
    d["hardpoints"]["L2C"] = (lf + [200.0, 0, 0]).tolist()
    d["hardpoints"]["L2U"] = (lu + [200.0, 0, 0]).tolist()
    with pytest.raises(FormatError, match=r"rods L1, L2 are parallel"):
        build_urdf(parse_hardpoints(d, path="par.toml"))


def test_five_link_steer_axis_is_the_virtual_kingpin():
    """The steer axis runs from the midpoint of the shortest segment between the lower rods'
    lines to that of the upper rods' lines (least squares here, not the template's formula)."""
    path = URDF_DIR / "five_link.hardpoints.toml"
    spec = mp.parse_spec(build_urdf(load_hardpoints(path)))
    p = _table_points(path)

    def closest(a, b):
        d1, d2 = p[f"{a}U"] - p[f"{a}C"], p[f"{b}U"] - p[f"{b}C"]
        (t, s), *_ = np.linalg.lstsq(np.column_stack([d1, -d2]), p[f"{b}C"] - p[f"{a}C"])
        return 0.5 * (p[f"{a}C"] + t * d1 + p[f"{b}C"] + s * d2)

    ax = spec.steer_axis
    assert ax.lower_link == ax.upper_link == "upright"
    np.testing.assert_allclose(np.array(ax.lower_xyz) + p["L1U"], closest("L1", "L2"), atol=1e-9)
    np.testing.assert_allclose(np.array(ax.upper_xyz) + p["L1U"], closest("U1", "U2"), atol=1e-9)


def test_semi_trailing_arm_table_refuses_a_rack():
    d = {**semi_trailing_arm_table(), "rack": {}}
    with pytest.raises(FormatError, match=r"rack: template 'semi_trailing_arm' has no steering"):
        build_urdf(parse_hardpoints(d, path="sta.toml"))
    del d["rack"]
    spec = mp.parse_spec(build_urdf(parse_hardpoints(d, path="sta.toml")))
    assert spec.steer_axis is None  # no steering: no steer axis (issue 14 item 5)
    assert [b.name for b in spec.bushings] == ["PO", "PI"]


STOP = {"type": "bump", "clearance": 40.0, "deflection_mm": [0, 10, 20], "force_N": [0, 500, 3000]}


@pytest.mark.parametrize(
    ("data", "on", "upper", "lower"),
    [
        ("macpherson", None, "C", "D"),
        ("double_wishbone", None, "spring.upper", "spring.lower"),
        ("double_wishbone", "upper_arm", [1000.0, 520.0, 420.0], [1000.0, 560.0, 222.0]),
        ("five_link", "L2", "spring.upper", [1100.0, 600.0, 0.0]),
        ("five_link", None, "spring.upper", "spring.lower"),
        ("semi_trailing_arm", None, "spring.upper", "spring.lower"),
    ],
)
@pytest.mark.parametrize("mirror", [False, True], ids=["right", "left"])
def test_every_template_writes_the_stops(data, on, upper, lower, mirror):
    """Each template writes ``[bump_stops]`` as ``sus:bump_stop`` elements: end A on the
    chassis, end B on the stop's link, both at the table's points at the design position."""
    from macpherson.description.hardpoint_binding import design_placements

    if data == "semi_trailing_arm":
        d = semi_trailing_arm_table()
    else:
        d = tomllib.loads((URDF_DIR / f"{data}.hardpoints.toml").read_text())
    d["bump_stops"] = {"s": {**STOP, "upper": upper, "lower": lower}}
    if on is not None:
        d["bump_stops"]["s"]["on"] = on
    table = parse_hardpoints(d, path="t.toml")
    if mirror:
        table = table.mirrored()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mp.description.HardpointWarning)
        spec = mp.parse_spec(build_urdf(table))
    (st,) = spec.elements
    world = design_placements(spec)
    a, b = table.stop_ends("s")
    assert st.link_a == "chassis" and st.link_b == (on or TEMPLATES[table.template].spring_on[0])
    np.testing.assert_allclose(world[st.link_a].act(np.array(st.point_a)), a, atol=1e-12)
    np.testing.assert_allclose(world[st.link_b].act(np.array(st.point_b)), b, atol=1e-12)
    assert st.contact_length == pytest.approx(np.linalg.norm(a - b) - 0.040, abs=1e-12)
    assert st.deflection == (0.0, 0.01, 0.02) and st.force == (0.0, 500.0, 3000.0)
