"""The axle file: its error paths (one line naming the file and key) and its options."""

from __future__ import annotations

import math

import numpy as np
import pytest

from macpherson.axle.description import load_axle, steel_rate
from macpherson.axle.model import build_axle
from macpherson.exceptions import FormatError

BAR = """
[anti_roll_bar]
link = "lower_arm"
attachment = [1040.0, 600.0, -18.0]
arm_end = [1040.0, 590.0, 150.0]
pivot = [1250.0, 420.0, 150.0]
"""


def _file(tmp_path, text: str):
    p = tmp_path / "a.axle.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, match",
    [
        ('corner = "macpherson.hardpoints.toml"\nfoo = 1\n', r"a\.axle\.toml: unknown key 'foo'"),
        ("name = 'x'\n", r"no corners: give 'corner'"),
        (
            'corner = "macpherson.hardpoints.toml"\nleft = "macpherson.urdf"\n',
            r"either 'corner' \(mirrored\) or 'left' and 'right'",
        ),
        (
            'left = "macpherson.urdf"\nright = "macpherson.urdf"\n',
            r"the left corner \(.*macpherson.urdf\) is not a left",
        ),
        ('corner = "nothing.toml"\n', r"no such file"),
        (
            'corner = "macpherson.hardpoints.toml"\n' + BAR,
            r"exactly one of torsion_rate_Nm_per_deg or diameter_mm \(got neither\)",
        ),
        (
            'corner = "macpherson.hardpoints.toml"\n' + BAR + "torsion_rate_Nm_per_deg = -3\n",
            r"torsion_rate_Nm_per_deg = -3 must be a positive number",
        ),
        (
            'corner = "macpherson.hardpoints.toml"\n'
            + BAR.replace('"lower_arm"', '"lower_arn"')
            + "torsion_rate_Nm_per_deg = 3\n",
            r"link = 'lower_arn' is not a moving link of the corner \(valid: .*lower_arm",
        ),
        (
            'corner = "macpherson.hardpoints.toml"\n'
            + BAR.replace("[1250.0, 420.0, 150.0]", "[1250.0, 420.0]")
            + "torsion_rate_Nm_per_deg = 3\n",
            r"pivot = \[1250.0, 420.0\] must be three numbers",
        ),
        (
            'corner = "macpherson.hardpoints.toml"\n'
            + BAR.replace("[1040.0, 590.0, 150.0]", "[1040.0, 590.0, -18.0]")
            .replace("[1040.0, 600.0, -18.0]", "[1040.0, 600.0, -118.0]")
            .replace("[1250.0, 420.0, 150.0]", "[1250.0, 420.0, -18.0]")
            + "torsion_rate_Nm_per_deg = 3\n",
            r"",
        ),
        (
            'corner = "macpherson.hardpoints.toml"\n'
            + BAR.replace("[1040.0, 600.0, -18.0]", "[1300.0, 600.0, 150.0]")
            + "torsion_rate_Nm_per_deg = 3\n",
            r"within 5 deg of the arm's line \(a dead point\)",
        ),
        (
            'corner = "macpherson.hardpoints.toml"\n'
            + BAR.replace("[1040.0, 600.0, -18.0]", "[1040.0, -600.0, -18.0]")
            + "torsion_rate_Nm_per_deg = 3\n",
            r"give the right side's points \(y > 0 mm",
        ),
        (
            'corner = "macpherson.hardpoints.toml"\n'
            + BAR
            + "torsion_rate_Nm_per_deg = 3\nactive_length_mm = 900\n",
            r"active_length_mm applies with diameter_mm",
        ),
        ("corner = [\n", r"cannot read the axle file"),
    ],
)
def test_axle_file_errors(tmp_path, text, match):
    if match == "":  # a valid geometry (link vertical, arm horizontal at z = -18): loads
        assert load_axle(_file(tmp_path, text)).bar is not None
        return
    with pytest.raises(FormatError, match=match):
        load_axle(_file(tmp_path, text))


def test_a_urdf_corner_is_mirrored(tmp_path):
    """``corner = "x.urdf"``: the URDF mirrored (description.urdf_mirror) gives the axle the
    hardpoint table gives (the bundled wishbone axle, same bar): its events agree."""
    from dataclasses import replace

    from macpherson.axle.events import axle_event
    from macpherson.resources import bundled

    text = bundled("double_wishbone.axle.toml").read_text()
    assert 'corner = "double_wishbone.hardpoints.toml"' in text
    urdf = tmp_path / "dw.axle.toml"
    urdf.write_text(
        text.replace("double_wishbone.hardpoints.toml", str(bundled("double_wishbone.urdf")))
    )
    by_urdf, by_table = load_axle(urdf), load_axle(bundled("double_wishbone.axle.toml"))
    assert by_urdf.left.wheel.side == -1 and by_urdf.left.path == str(
        bundled("double_wishbone.urdf")
    )
    assert by_urdf.right == replace(by_table.right, path=by_urdf.right.path)  # the same file
    s = np.array([-0.05, 0.0, 0.04])
    for mode, event in (
        ("kinematic", "parallel"),
        ("compliant", "parallel"),
        ("compliant", "opposite"),
    ):
        ea = axle_event(build_axle(by_urdf, mode=mode), event, s)
        eb = axle_event(build_axle(by_table, mode=mode), event, s)
        for part in ("left", "right", "axle"):
            a, b = getattr(ea, part), getattr(eb, part)
            assert a.keys() == b.keys() and len(b) > 10
            for key, vb in b.items():
                np.testing.assert_allclose(a[key], vb, rtol=1e-9, atol=1e-9, err_msg=key)
        assert ea.warnings == eb.warnings
    assert np.ptp(eb.axle["bar_torque_Nm"]) > 1.0  # opposite travel twists the bar
    # a URDF that is no corner of its side (declared left, wheel at y > 0) is refused
    (tmp_path / "bad.urdf").write_text(
        bundled("double_wishbone.urdf").read_text().replace('side="right"', 'side="left"')
    )
    with pytest.raises(
        FormatError, match=r"bad\.urdf, sus:wheel: the wheel centre is at y = .* a left corner"
    ):
        load_axle(_file(tmp_path, 'corner = "bad.urdf"\n'))


def test_rate_from_the_bar_and_defaults(tmp_path):
    ax = load_axle(
        _file(tmp_path, 'corner = "macpherson.hardpoints.toml"\n' + BAR + "diameter_mm = 22\n")
    )
    # active length default: the distance between the arms' planes, 2 x 590 mm; steel
    assert ax.bar.rate == pytest.approx(steel_rate(0.022, 1.18))
    assert ax.bar.rate == pytest.approx(79.3e9 * math.pi * 0.022**4 / 32 / 1.18)
    assert load_axle(_file(tmp_path, 'corner = "macpherson.hardpoints.toml"\n')).bar is None


def test_left_and_right_descriptions(tmp_path):
    from macpherson.description.hardpoints import load_hardpoints
    from macpherson.description.templates import build_urdf
    from macpherson.description.writer import table_toml
    from macpherson.resources import bundled

    right = load_hardpoints(bundled("macpherson.hardpoints.toml"))
    # a left corner table as `corner`: mirrored to the right one
    (tmp_path / "l.hardpoints.toml").write_text(table_toml(right.mirrored()))
    ax = load_axle(_file(tmp_path, 'corner = "l.hardpoints.toml"\n'))
    assert ax.left.wheel.side == -1 and ax.right.wheel.side == 1
    # two separate descriptions, URDF for the left one
    (tmp_path / "l.urdf").write_text(build_urdf(right.mirrored()))
    ax2 = load_axle(
        _file(
            tmp_path,
            'left = "l.urdf"\nright = "macpherson.urdf"\n' + BAR + "torsion_rate_Nm_per_deg = 20\n",
        )
    )
    am = build_axle(ax2, mode="kinematic")
    assert am.left.side == -1 and am.right.side == 1 and am.has_bar
    st = __import__("macpherson.axle.solve", fromlist=["AxleSolver"]).AxleSolver(am).solve(0.0, 0.0)
    assert st.tau == pytest.approx(0.0, abs=1e-9) and st.left.phi == pytest.approx(0.0, abs=1e-9)
    swapped = 'left = "macpherson.urdf"\nright = "l.urdf"\n'
    with pytest.raises(FormatError, match=r"the left corner .* is not a left"):
        load_axle(_file(tmp_path, swapped))


def _vehicle(tmp_path, centreline_mm: float):
    p = tmp_path / "v.vehicle.toml"
    p.write_text(f"centreline_y_mm = {centreline_mm!r}\n")
    return p


def _shifted(table, dy: float):
    """``table`` moved by ``dy`` [m] along y (every point; directions unchanged)."""
    from dataclasses import replace
    from types import MappingProxyType

    d = np.array([0.0, dy, 0.0])
    return replace(
        table,
        points=MappingProxyType({k: np.asarray(v) + d for k, v in table.points.items()}),
        wheel=replace(table.wheel, centre=table.wheel.centre + d),
        spring=replace(table.spring, upper=table.spring.upper + d, lower=table.spring.lower + d),
    )


def _shift_bar(text: str, dy_mm: float) -> str:
    """The bundled axle file's bar points moved by ``dy_mm`` along y."""
    for key, y in (("attachment", "600.0"), ("arm_end", "590.0"), ("pivot", "420.0")):
        old = f"{key} = [" + {"attachment": "1040.0", "arm_end": "1040.0", "pivot": "1250.0"}[key]
        assert f"{old}, {y}," in text
        text = text.replace(f"{old}, {y},", f"{old}, {float(y) + dy_mm!r},")
    return text


T_Y = """
[[variable]]
name = "T_y"
kind = "position"
element = "hardpoint:T"
component = "y"
unit = "mm"
nominal = {nominal!r}
tolerance = 0.3
"""


@pytest.mark.parametrize("corners", ["table", "urdf", "left and right"])
def test_an_axle_about_a_shifted_centre_line_is_the_shifted_axle(tmp_path, corners):
    """The bundled axle with its corner (a table, a URDF, or two described corners), its bar
    and its tolerances moved by c along y, about a vehicle centre line c: the left side is
    mirrored about y = c, and every characteristic and axle key equals the bundled axle's
    (the front-view instant centres' y shifted by c); a tolerance variable in vehicle
    coordinates (hardpoint:T, y) reads on the left corner at 2c - y (the reader checks the
    nominal against the mirrored corner)."""
    from macpherson.axle.events import axle_event
    from macpherson.axle.tolerances import load_axle_tolerances
    from macpherson.description.hardpoints import load_hardpoints
    from macpherson.description.templates import build_urdf
    from macpherson.description.writer import table_toml
    from macpherson.resources import bundled

    c = 0.035
    right = load_hardpoints(bundled("macpherson.hardpoints.toml"))
    moved = _shifted(right, c)
    if corners == "table":
        (tmp_path / "r.hardpoints.toml").write_text(table_toml(moved))
        files = 'corner = "r.hardpoints.toml"\n'
    elif corners == "urdf":
        (tmp_path / "r.urdf").write_text(build_urdf(moved))
        files = 'corner = "r.urdf"\n'
    else:
        (tmp_path / "l.urdf").write_text(build_urdf(_shifted(right.mirrored(), c)))
        (tmp_path / "r.urdf").write_text(build_urdf(moved))
        files = 'left = "l.urdf"\nright = "r.urdf"\n'
    text = bundled("macpherson.vehicle.toml").read_text()
    assert "centreline_y_mm = 0 " in text
    (tmp_path / "v.vehicle.toml").write_text(
        text.replace("centreline_y_mm = 0 ", "centreline_y_mm = 35 ")
    )
    tol_text = bundled("macpherson.tolerances.toml").read_text()
    t_y = float(right.point("T")[1]) * 1e3
    (tmp_path / "t.tolerances.toml").write_text(tol_text + T_Y.format(nominal=t_y + 35.0))
    (tmp_path / "t0.tolerances.toml").write_text(tol_text + T_Y.format(nominal=t_y))
    axle = bundled("macpherson.axle.toml").read_text()
    body = axle[axle.index("[anti_roll_bar]") :]
    head = 'vehicle = "v.vehicle.toml"\ntolerances = "t.tolerances.toml"\n'
    shifted = load_axle(_file(tmp_path, head + files + _shift_bar(body, 35.0)))
    base = load_axle()
    assert shifted.vehicle.centreline_y == pytest.approx(c) and shifted.mirror_plane_y == c
    for event, values in (("roll", np.radians([0.0, 1.5])), ("opposite", np.array([0.0, 0.03]))):
        ea = axle_event(build_axle(shifted, mode="compliant"), event, values)
        eb = axle_event(build_axle(base, mode="compliant"), event, values)
        for part in ("left", "right", "axle"):
            a, b = getattr(ea, part), getattr(eb, part)
            assert a.keys() == b.keys() and len(b) > 10
            for key, vb in b.items():
                want = vb + c if key == "fv_ic_y" else vb
                np.testing.assert_allclose(a[key], want, rtol=1e-7, atol=1e-9, err_msg=key)
    assert abs(eb.axle["roll_centre_lateral_mm"][1]) > 1.0  # off the centre line in roll
    assert np.ptp(eb.axle["bar_torque_Nm"]) > 1.0  # the bar twists: its mirror matters
    left_t = load_axle_tolerances(shifted).left.variable("T_y")
    assert left_t.nominal == pytest.approx(2 * 35.0 - (t_y + 35.0))
    base_t = load_axle_tolerances(base, tmp_path / "t0.tolerances.toml").left.variable("T_y")
    assert base_t.nominal == pytest.approx(-t_y)


def test_a_vehicle_replaced_off_the_mirror_plane_is_refused():
    """The left side was mirrored about the centre line the axle was read with: a vehicle
    with another one (the Python API's dataclasses.replace) is refused, naming the vehicle,
    the key, its value and the valid one."""
    from dataclasses import replace

    from macpherson.description.vehicle import Vehicle

    spec = load_axle()
    assert spec.mirror_plane_y == 0.0
    with pytest.raises(
        FormatError,
        match=r"^<defaults>: centreline_y_mm = -20 must be 0 for the axle .*macpherson\.axle"
        r"\.toml \(its left side is mirrored about y = 0 mm: read the axle with this vehicle "
        r"file instead\)$",
    ):
        replace(spec, vehicle=Vehicle(centreline_y=-0.02))
    assert replace(spec, vehicle=Vehicle(wheelbase=3.0)).vehicle.wheelbase == 3.0
