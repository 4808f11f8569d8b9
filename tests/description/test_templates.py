"""Installed templates: the bundled URDFs regenerate byte for byte from their tables."""

from __future__ import annotations

from pathlib import Path

import pytest

import macpherson as mp
from macpherson.description import TEMPLATES, build_urdf, load_hardpoints
from macpherson.exceptions import FormatError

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
    assert set(TEMPLATES) >= {"macpherson", "double_wishbone"}
    assert TEMPLATES["macpherson"].hardpoint_names == ("A", "G", "C", "T", "B", "D", "H")


def test_left_corner_builds_and_loads():
    t = load_hardpoints(URDF_DIR / "double_wishbone.hardpoints.toml").mirrored()
    spec = mp.parse_spec(build_urdf(t))
    assert spec.wheel.side == -1 and spec.wheel.spin_axis == (0.0, -1.0, 0.0)
