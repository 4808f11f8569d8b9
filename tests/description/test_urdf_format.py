"""Parser: the bundled file reads as the paper's Table 1; every bad input names itself."""

from __future__ import annotations

import math
import re

import pytest

import macpherson as mp
from macpherson.exceptions import FormatError

from ..conftest import URDF_DIR

STRUT = (URDF_DIR / "macpherson.urdf").read_text()


def test_table1_values(strut_spec):
    s = strut_spec
    assert s.root == "chassis"
    b = {b.name: b for b in s.bushings}
    # Table 1: C 3000/3000/300 N/mm, 30000/30000/3000 N mm/deg
    assert b["C"].force_stiffness == pytest.approx((3e6, 3e6, 3e5))
    assert b["C"].torque_stiffness == pytest.approx(
        (30000e-3 * 180 / math.pi,) * 2 + (3000e-3 * 180 / math.pi,), rel=1e-9
    )
    assert b["G"].force_stiffness == pytest.approx((1e6, 1e6, 1e5))
    (spring,) = s.springs
    assert spring.stiffness == pytest.approx(21670.0)
    assert spring.free_length == pytest.approx(0.310)
    (h,) = s.closures
    assert math.dist(h.p_bq, (0, 0, 0)) == pytest.approx(0.34675, abs=1e-5)  # tie rod L
    assert s.joint("B").type == "spherical"
    assert s.wheel.side == 1


def _bad(text: str, match: str) -> None:
    with pytest.raises(FormatError, match=match):
        mp.parse_spec(text, path="bad.urdf")


def test_malformed_xml():
    _bad("<robot><link name='a'></robot>", r"bad\.urdf: not well-formed XML")


def test_not_a_robot():
    _bad("<model/>", r"root element is <model>")


@pytest.mark.parametrize(
    ("old", "new", "count", "match"),
    [
        pytest.param(
            '<child link="knuckle"/>',
            '<child link="knukle"/>',
            1,
            r"joint 'B': unknown link 'knukle'",
            id="unknown_link_in_joint",
        ),
        pytest.param(
            '<sus:bushing_frameC name="A_arm"/>',
            '<sus:bushing_frameC name="X"/>',
            -1,
            r"sus:linear_bushing 'A': unknown frame 'X'",
            id="bushing_on_unknown_frame",
        ),
        pytest.param(
            'value="2000000 2000000 200000"',
            'value="2000000 -2000000 200000"',
            -1,
            r"sus:linear_bushing 'A': sus:bushing_force_stiffness = .* must be positive",
            id="negative_stiffness",
        ),
        pytest.param(
            'stiffness="21670"',
            'stiffness="nan"',
            -1,
            r"sus:coil_spring 'spring': stiffness = 'nan' is not finite",
            id="nan_value",
        ),
        pytest.param(
            'free_length="0.31"',
            'free_length="0"',
            -1,
            r"free_length = 0.0 must be positive",
            id="zero_free_length",
        ),
        pytest.param(
            '<sus:ball_constraint_p_BQ value="-0.034 0.345 -0.0075"/>',
            "",
            -1,
            r"sus:ball_constraint 'H': missing child element <sus:ball_constraint_p_BQ>",
            id="missing_child_element",
        ),
        pytest.param(
            '<parent link="strut_slider"/><child link="strut_upper"/>',
            '<parent link="strut_slider"/><child link="knuckle"/>',
            -1,
            r"link 'knuckle' is the child of two joints",
            id="two_parents",
        ),
        pytest.param(
            "<sus:kinematic_lock",
            "<sus:kinematic_lok",
            -1,
            r"unknown extension element <sus:kinematic_lok>",
            id="unknown_extension",
        ),
        pytest.param(
            'spin_axis="0 1 0"',
            'spin_axis="0 1"',
            -1,
            r"sus:wheel: spin_axis = '0 1' needs 3 numbers, has 2",
            id="wrong_vector_length",
        ),
    ],
)
def test_edited_strut_names_its_error(old, new, count, match):
    """The bundled strut with ``old`` replaced by ``new`` (``count`` times; -1: everywhere)
    fails with a message naming the element and value."""
    _bad(STRUT.replace(old, new, count), match)


def test_missing_wheel():
    text = re.sub(r"<sus:wheel [^>]*/>", "", STRUT)
    _bad(text, r"exactly one <sus:wheel> is needed, found 0")


def test_missing_file(tmp_path):
    with pytest.raises(FormatError, match=r"nope\.urdf: cannot read file"):
        mp.load_spec(tmp_path / "nope.urdf")


def test_bundled_found():
    assert mp.bundled("macpherson.urdf").is_file()
    assert "macpherson.urdf" in mp.bundled_names()
    with pytest.raises(FileNotFoundError, match="no bundled file 'x.urdf'"):
        mp.bundled("x.urdf")
