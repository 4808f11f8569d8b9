"""Hardpoint tables: strict reading, frames and sides, the plausibility checks."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from macpherson.description import HardpointWarning, build_urdf, load_hardpoints
from macpherson.description.hardpoints import parse_hardpoints
from macpherson.exceptions import FormatError

URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"
STRUT = URDF_DIR / "macpherson.hardpoints.toml"


def strut_data() -> dict:
    return tomllib.loads(STRUT.read_text())


def test_reads_table1_in_metres_project_frame():
    t = load_hardpoints(STRUT)
    np.testing.assert_allclose(t.point("A"), [1.014, 0.351, -0.005])
    np.testing.assert_allclose(t.wheel.centre, [0.98, 0.72, 0.10])
    assert t.side == 1 and t.spring.rate == pytest.approx(21670.0)
    assert t.bushings["C"].force == pytest.approx((3e6, 3e6, 3e5))
    assert t.bushings["C"].torque[2] == pytest.approx(3000e-3 / np.radians(1.0))


def test_unknown_key_suggests_the_nearest():
    d = strut_data()
    d["wheel"]["tyre_raduis"] = d["wheel"].pop("tyre_radius")
    with pytest.raises(FormatError, match=r"wheel\.tyre_raduis: unknown key .*'tyre_radius'"):
        parse_hardpoints(d, path="t.toml")
    d = strut_data()
    d["sprng"] = d.pop("spring")
    with pytest.raises(FormatError, match=r"t\.toml, table\.sprng: .*did you mean 'spring'"):
        parse_hardpoints(d, path="t.toml")


def test_unknown_hardpoint_for_the_template():
    d = strut_data()
    d["hardpoints"]["Q"] = d["hardpoints"].pop("G")
    with pytest.raises(FormatError, match=r"hardpoints\.Q: template 'macpherson' has no hardpoint"):
        build_urdf(parse_hardpoints(d, path="t.toml"))


def test_wrong_frame_name_refused():
    d = strut_data()
    d["frame"] = "ISO"
    with pytest.raises(FormatError, match=r"t\.toml, frame: frame = 'ISO' must be one of"):
        parse_hardpoints(d, path="t.toml")


def test_bad_number_names_key_value_and_range():
    d = strut_data()
    d["spring"]["rate"] = -3
    with pytest.raises(FormatError, match=r"spring\.rate: rate = -3 is out of range \(must be > 0"):
        parse_hardpoints(d, path="t.toml")


def test_iso8855_left_table_is_the_mirror_and_half_turn():
    """The same corner written in ISO 8855 as the left wheel builds the mirror image."""
    d = strut_data()
    for sec, keys in (("hardpoints", None), ("wheel", ("centre",)), ("spring", ("upper", "lower"))):
        for k in keys or list(d[sec]):
            x, y, z = d[sec][k]
            d[sec][k] = [-x, y, z]  # project right -> ISO left: x forward, y left (mirror)
    d["frame"], d["side"] = "iso8855", "left"
    d["rack"]["axis"] = [0, 1, 0]
    left = parse_hardpoints(d, path="iso.toml")
    right = load_hardpoints(STRUT)
    for k in right.points:
        np.testing.assert_allclose(left.point(k), right.point(k) * [1, -1, 1], atol=1e-15)
    assert left.side == -1
    back = left.mirrored()
    for k in right.points:
        np.testing.assert_allclose(back.point(k), right.point(k), atol=1e-15)


def test_mm_in_a_metre_file_refused():
    d = strut_data()
    d["unit"] = "m"
    with pytest.raises(FormatError, match=r"looks like mm in a metre file"):
        build_urdf(parse_hardpoints(d, path="t.toml"))


def test_metres_in_a_mm_file_refused():
    d = strut_data()
    for sec, keys in (("hardpoints", None), ("wheel", ("centre",)), ("spring", ("upper", "lower"))):
        for k in keys or list(d[sec]):
            d[sec][k] = [v / 1000 for v in d[sec][k]]
    with pytest.raises(FormatError, match=r"look like metres in a mm file"):
        build_urdf(parse_hardpoints(d, path="t.toml"))


def test_inboard_wheel_refused():
    """ISO left-corner coordinates declared as the right corner: wheel on the wrong side."""
    d = strut_data()
    d["side"] = "left"
    with pytest.raises(
        FormatError, match=r"wheel\.centre: wheel centre y = 720.0 mm is not on the left"
    ):
        build_urdf(parse_hardpoints(d, path="t.toml"))
    d = strut_data()
    d["wheel"]["centre"] = [980.0, 300.0, 100.0]
    with pytest.raises(FormatError, match=r"inboard of body point A"):
        build_urdf(parse_hardpoints(d, path="t.toml"))


def test_iso_pasted_as_project_warns_on_caster():
    d = strut_data()
    for sec, keys in (("hardpoints", None), ("wheel", ("centre",)), ("spring", ("upper", "lower"))):
        for k in keys or list(d[sec]):
            x, y, z = d[sec][k]
            d[sec][k] = [2000.0 - x, y, z]  # x flipped (forward)
    with pytest.warns(HardpointWarning, match=r"design caster -[0-9.]+ deg .*iso8855"):
        build_urdf(parse_hardpoints(d, path="t.toml"))


def test_coincident_spring_seats_refused():
    d = strut_data()
    d["spring"]["lower"] = list(d["spring"]["upper"])
    with pytest.raises(FormatError, match=r"spring\.lower: spring seats .* coincide"):
        build_urdf(parse_hardpoints(d, path="t.toml"))


def test_tyre_radius_checks():
    d = strut_data()
    d["wheel"]["tyre_radius"] = 300000.0
    with pytest.raises(FormatError, match=r"wheel\.tyre_radius: tyre_radius = 300000 mm .*150-600"):
        build_urdf(parse_hardpoints(d, path="t.toml"))
    d["wheel"]["tyre_radius"] = 130.0
    with pytest.warns(HardpointWarning, match=r"130 mm is outside the usual 150-600 mm"):
        build_urdf(parse_hardpoints(d, path="t.toml"))


# ---------------------------------------------------------------------------------------
# [bump_stops.NAME]


def _stop(**changes) -> dict:
    d = strut_data()
    d["bump_stops"]["jounce_bumper"].update(changes)
    return d


def test_stops_read_in_si_and_mirrored():
    t = load_hardpoints(STRUT)
    st = t.stops["jounce_bumper"]
    assert (st.stop, st.upper, st.lower, st.on) == ("bump", "C", "D", None)
    assert st.clearance == 0.093 and st.force_N[-1] == 5000.0 and st.deflection_mm[-1] == 30.0
    upper, lower = t.stop_ends("jounce_bumper")
    np.testing.assert_allclose(upper, t.point("C")) and np.testing.assert_allclose(
        lower, t.point("D")
    )
    d = _stop(upper=[1000.0, 551.0, 605.0], lower=[990.2, 575.6, 352.5])
    d["frame"] = "iso8855"
    for sec, keys in (("hardpoints", None), ("wheel", ("centre",)), ("spring", ("upper", "lower"))):
        for k in keys or list(d[sec]):
            x, y, z = d[sec][k]
            d[sec][k] = [-x, -y, z]
    st = d["bump_stops"]["jounce_bumper"]
    st["upper"], st["lower"] = ([-x, -y, z] for x, y, z in (st["upper"], st["lower"]))
    d["rack"]["axis"] = [0, -1, 0]
    iso = parse_hardpoints(d, path="iso.toml")
    for a, b in zip(iso.stop_ends("jounce_bumper"), t.stop_ends("jounce_bumper"), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-15)  # coordinates: the frame's half turn
    left = iso.mirrored()
    for a, b in zip(left.stop_ends("jounce_bumper"), t.stop_ends("jounce_bumper"), strict=True):
        np.testing.assert_allclose(a, b * [1, -1, 1], atol=1e-15)
    for a, b in zip(
        t.mirrored().stop_ends("rebound_stop"), t.stop_ends("rebound_stop"), strict=True
    ):
        np.testing.assert_allclose(a, b * [1, -1, 1], atol=1e-15)  # names: mirrored points


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        (
            {"type": "jounce"},
            r"bump_stops\.jounce_bumper\.type: type = 'jounce' \(valid: bump, rebound\)",
        ),
        ({"upper": "Cx"}, r"jounce_bumper\.upper: upper = 'Cx' is not a point .*'C'"),
        ({"lower": [1, 2]}, r"jounce_bumper\.lower: lower = \[1, 2\] must be \[x, y, z\]"),
        ({"clearance": -1.0}, r"jounce_bumper\.clearance: clearance = -1.0 is out of range"),
        ({"clearance": "5"}, r"clearance = '5' is not a finite number"),
        ({"colour": 1}, r"jounce_bumper\.colour: unknown key 'colour'"),
        ({"force_N": [0, 1]}, r"jounce_bumper: deflection_mm = .* same length .*0 mm, 0 N"),
        ({"deflection_mm": [0, 5, 5, 6, 7, 8, 9]}, r"deflection_mm = \[.*\] must increase"),
        ({"force_N": [0, 150, 100, 800, 1500, 2800, 5000]}, r"force_N = .* must not decrease"),
        ({"force_N": [0, 0, 0, 0, 0, 0, 0]}, r"must end above 0 N"),
        ({"deflection_mm": "0 5"}, r"deflection_mm = '0 5' must be a list of numbers"),
    ],
)
def test_stop_errors_are_one_line(changes, match):
    with pytest.raises(FormatError, match=match) as exc:
        parse_hardpoints(_stop(**changes), path="t.toml")
    assert str(exc.value).startswith("t.toml, bump_stops.jounce_bumper") and "\n" not in str(
        exc.value
    )
    d = strut_data()
    d["bump_stops"] = {"x": 3}
    with pytest.raises(FormatError, match=r"bump_stops\.x: bump_stops\.x = 3 must be a table"):
        parse_hardpoints(d, path="t.toml")


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"on": "lower_arm"}, r"\.on: on = 'lower_arm' is not a link a stop can act on .*knuckle"),
        ({"upper": "B"}, r"\.upper: upper = 'B' is not a body point of template 'macpherson'"),
        ({"lower": "A"}, r"\.lower: lower = 'A' is a body point .*on the knuckle"),
        ({"clearance": 300.0}, r"clearance = 300 mm is out of range .*\[0, 253\.88"),
        ({"upper": [990.2, 575.6, 352.5]}, r"jounce_bumper: the ends are 0 mm apart"),
    ],
)
def test_stop_errors_against_the_template(changes, match):
    with pytest.raises(FormatError, match=match):
        build_urdf(parse_hardpoints(_stop(**changes), path="t.toml"))
