"""The axle's tolerance model: each side's variables, the side correlation, the axle limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from macpherson.axle.description import load_axle
from macpherson.axle.tolerances import (
    load_axle_tolerances,
    parse_axle_limits,
    select_axle_variables,
)
from macpherson.exceptions import FormatError, ToleranceFileError
from macpherson.resources import bundled


@pytest.fixture(scope="module")
def atol(spec):
    return load_axle_tolerances(spec)


def test_each_side_has_the_corner_file_prefixed(atol):
    right = atol.right
    assert atol.names == [f"left.{n}" for n in right.names] + [f"right.{n}" for n in right.names]
    assert len(atol.components) == 2 * len(right.components)
    assert atol.component_names[0] == "left." + right.component_names[0]
    # the left corner reads the lateral nominals mirrored
    assert atol.left.variable("lower_arm_Fy").nominal == -right.variable("lower_arm_Fy").nominal
    assert np.allclose(atol.sigma(), np.concatenate([atol.left.sigma(), right.sigma()]))
    assert atol.is_independent
    assert np.array_equal(atol.correlation_matrix(), np.eye(len(atol.components)))
    lim = {a.characteristic: a.band_file for a in atol.axle_limits}
    assert lim == {
        "total_toe": 0.3,
        "cross_camber": 0.15,
        "cross_caster": 0.15,
        "roll_steer": 0.005,
    }
    assert atol.axle_limit("total_toe").band == pytest.approx(math.radians(0.3))


def test_side_correlation_couples_each_component_with_its_mirror_image(spec):
    atol = load_axle_tolerances(spec, side_correlation=0.4)
    sign = dict(atol.mirror)
    assert sign["tie_rod_length"] == 1.0  # a length is mirror-invariant
    assert sign["lower_arm_Fy"] == -1.0  # +y is outboard on the right, inboard on the left
    assert sign["lower_arm_Fx"] == 1.0 and sign["lower_arm_Fz"] == 1.0
    assert sign["ball_B_clearance[y]"] == -1.0 and sign["ball_B_clearance[x]"] == 1.0
    assert sign["bush_C_radial"] == 1.0
    cov = atol.random_vector().covariance
    nl = atol.n_left
    names = atol.right.component_names
    s = atol.right.sigma()
    for k in (names.index("tie_rod_length"), names.index("lower_arm_Fy")):
        assert cov[k, nl + k] == pytest.approx(0.4 * sign[names[k]] * s[k] ** 2, rel=1e-9)
    j = names.index("lower_arm_Fx")
    assert cov[k, nl + j] == 0.0  # only counterparts are coupled
    # the axle file's coefficient is the default, the argument overrides it
    assert load_axle_tolerances(spec).side_correlation == 0.0


def test_side_correlation_errors(spec, tmp_path):
    for rho in (-0.1, 1.0, float("nan")):
        with pytest.raises(
            ToleranceFileError, match=r"side_correlation = .* must be a number in \[0, 1\)"
        ):
            load_axle_tolerances(spec, side_correlation=rho)
    text = bundled("macpherson.axle.toml").read_text()
    bad = tmp_path / "bad.axle.toml"
    bad.write_text(text.replace("side_correlation = 0.0", "side_correlation = 1.5"))
    with pytest.raises(
        FormatError, match=r"bad\.axle\.toml.*side_correlation = 1\.5 must be a number in \[0, 1\)"
    ):
        load_axle(bad)


def test_axle_limits_errors():
    cases = [
        ({"total_tow": {"band": 0.2}}, r"unknown axle characteristic 'total_tow'.*total_toe"),
        ({"total_toe": {"band": -1.0}}, r"total_toe: band = -1\.0 must be positive"),
        ({"total_toe": {"band": 0.2, "unit": "rad"}}, r"total_toe: unit = 'rad', expected 'deg'"),
        (
            {"roll_steer": {"band": 0.01, "unit": "deg"}},
            r"roll_steer: unit = 'deg', expected 'deg/deg'",
        ),
        ({"total_toe": 0.2}, r"total_toe needs \{ band = \.\.\."),
        ({"total_toe": {"band": 0.2, "width": 1}}, r"width"),
        ([1, 2], r"\[axle_limits\] must be a table"),
    ]
    for raw, msg in cases:
        with pytest.raises(ToleranceFileError, match=r"f\.toml.*" + msg):
            parse_axle_limits({"axle_limits": raw}, path="f.toml")
    assert parse_axle_limits({}, path="f.toml") == ()


def test_missing_tolerances_and_limits(spec, tmp_path):
    from dataclasses import replace

    with pytest.raises(ToleranceFileError, match="names no tolerance file"):
        load_axle_tolerances(replace(spec, tolerances=None))
    text = bundled("macpherson.tolerances.toml").read_text()
    start = text.index("[axle_limits]")
    end = text.index("[[variable]]", start)
    plain = tmp_path / "plain.tolerances.toml"
    plain.write_text(text[:start] + text[end:])
    atol = load_axle_tolerances(spec, plain)
    with pytest.raises(ToleranceFileError, match=r"plain\.tolerances\.toml.*no \[axle_limits\]"):
        atol.require_axle_limits()
    with pytest.raises(ToleranceFileError, match=r"no band for total_toe"):
        atol.axle_limit("total_toe")
    wrong = tmp_path / "wrong.tolerances.toml"
    wrong.write_text(text.replace("nominal = 346.75", "nominal = 340.0"))
    with pytest.raises(
        ToleranceFileError,
        match=r"^\S*wrong\.tolerances\.toml: left corner: variable 'tie_rod_length': nominal",
    ):
        load_axle_tolerances(spec, wrong)


def test_select_axle_variables(atol):
    both = select_axle_variables(atol, only=("tie_rod_length",))
    assert both.names == ["left.tie_rod_length", "right.tie_rod_length"]
    one = select_axle_variables(atol, only=("tie_rod_length", "left.lower_arm_Fy"))
    assert one.names == ["left.tie_rod_length", "left.lower_arm_Fy", "right.tie_rod_length"]
    ex = select_axle_variables(atol, exclude=("right.bush_C_radial",))
    assert "right.bush_C_radial" not in ex.names and "left.bush_C_radial" in ex.names
    assert select_axle_variables(atol) is atol
    with pytest.raises(
        ToleranceFileError, match=r"--only: no variable 'tie_rod_lenght'.*tie_rod_length"
    ):
        select_axle_variables(atol, only=("tie_rod_lenght",))
    with pytest.raises(ToleranceFileError, match=r"no variable on the right side"):
        select_axle_variables(atol, only=("left.tie_rod_length",))
