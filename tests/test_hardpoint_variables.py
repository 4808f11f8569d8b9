"""Vehicle-frame design changes: tolerance variables on hardpoint coordinates (exact
sensitivities against re-solved, rebuilt designs) and ``macpherson batch`` hardpoint overrides."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import macpherson as mp
from macpherson import reliability_analysis as ra
from macpherson.cli import main
from macpherson.equilibrium import wheel_centre_height
from macpherson.exceptions import ModelError, ToleranceFileError
from macpherson.hardpoint_binding import (
    bind_hardpoint,
    hardpoint_position,
    move_hardpoint,
    unbound_hardpoints,
)
from macpherson.perturbed import PositionModel
from macpherson.sensitivity import build_sensitivity_model, sensitivity_sweep
from macpherson.spec import Hardpoint
from macpherson.tolerances import parse_tolerances

ROOT = Path(__file__).resolve().parents[1] / "urdf"
URDF = ROOT / "macpherson.urdf"
TOL = ROOT / "macpherson.tolerances.toml"
TRAVEL = np.array([-0.06, 0.0, 0.05])
NAMES = ("toe", "camber", "caster", "kpi")
#: (hardpoint, component): chassis pickups (bushings A, G, C; rack T; spring seat S0) and
#: link points (ball joints B, H; strut D; wheel centre E; spring seat S1).
POINTS = [
    ("A", "x"),
    ("A", "z"),
    ("G", "z"),
    ("C", "y"),
    ("T", "z"),
    ("S0", "x"),
    ("B", "x"),
    ("B", "z"),
    ("H", "x"),
    ("D", "y"),
    ("E", "z"),
    ("S1", "z"),
]


def _data() -> dict:
    return tomllib.loads(TOL.read_text(encoding="utf-8"))


def _with_hardpoints(spec, points=POINTS) -> dict:
    data = _data()
    for n, c in points:
        p = hardpoint_position(spec, n)
        data["variable"].append(
            {
                "name": f"hp_{n}_{c}",
                "kind": "position",
                "element": f"hardpoint:{n}",
                "component": c,
                "unit": "mm",
                "nominal": float(p["xyz".index(c)] * 1e3),
                "tolerance": 0.5,
            }
        )
    return data


@pytest.fixture(scope="module")
def strut():
    return mp.load_spec(URDF)


def test_binding_of_the_bundled_strut(strut):
    """Which URDF entities each hardpoint name binds (docs/tolerances.md)."""
    targets = {h.name: dict(bind_hardpoint(strut, h.name).targets) for h in strut.hardpoints}
    assert targets["A"] == {"frame:A_chassis": 1.0, "frame:A_arm": 1.0}  # bushing: both sides
    assert targets["B"] == {"joint:B": 1.0, "child:B": -1.0, "steer:lower": 1.0}
    assert targets["C"] == {"frame:C_chassis": 1.0, "frame:C_strut": 1.0, "steer:upper": 1.0}
    assert targets["H"] == {"closure:H:A": 1.0, "closure:H:B": 1.0}
    assert targets["E"] == {"joint:wheel_mount": 1.0}  # fixed joint: the wheel moves with it
    assert targets["S0"] == {"spring:spring:A": 1.0}
    assert set(targets["T"]) == {
        f"{k}:{j}" for j in ("rack", "T_1", "T_2") for k in ("joint", "child")
    }
    assert np.allclose(hardpoint_position(strut, "B"), [0.9754, 0.6933, -0.026])  # Table 1
    assert unbound_hardpoints(strut) == ()


def test_a_label_only_hardpoint_is_refused(strut):
    spec = replace(
        strut, hardpoints=strut.hardpoints + (Hardpoint("Z", "chassis", (1.0, 0.5, 0.2)),)
    )
    assert unbound_hardpoints(spec) == ("Z",)
    with pytest.raises(ModelError, match="hardpoint 'Z' .*coincides with no joint origin"):
        bind_hardpoint(spec, "Z")
    with pytest.raises(ModelError, match="no sus:hardpoint 'Q' \\(hardpoints: A, G, C"):
        move_hardpoint(spec, "Q", (0.0, 0.0, 0.001))


@pytest.mark.parametrize("name", ["A", "G", "C", "T", "S0", "B", "D", "H", "E", "S1"])
def test_moved_hardpoint_keeps_every_loop_closed(strut, name):
    """Moving a hardpoint edits every entity at it: the moved design assembles at its file
    geometry (closure check on), the point is where it was asked, the other hardpoints stay."""
    d = np.array([0.003, -0.002, 0.004])
    moved = move_hardpoint(strut, name, d)
    mp.build_model(moved, mode="compliant")  # require_closed=True
    for h in strut.hardpoints:
        want = hardpoint_position(strut, h.name) + (d if h.name == name else 0.0)
        assert np.allclose(hardpoint_position(moved, h.name), want, atol=1e-12)


@pytest.fixture(scope="module", params=["compliant", "kinematic"])
def hp_problem(request, strut):
    tol = parse_tolerances(_with_hardpoints(strut), strut, path=str(TOL))
    sm = build_sensitivity_model(strut, tol, mode=request.param)
    return request.param, tol, sm, sensitivity_sweep(sm, tol, TRAVEL)


def _rebuilt(spec, mode, name, delta, z_nominal):
    """Characteristics of the design with hardpoint ``name`` moved, rebuilt from its edited
    description and swept at the same absolute wheel-centre heights as the nominal."""
    sm = mp.build_model(move_hardpoint(spec, name, delta), mode=mode)
    z = wheel_centre_height(sm, sm.create_data(), sm.q0)
    return mp.sweep(sm, TRAVEL + (z_nominal - z)).values


@pytest.mark.parametrize(("name", "comp"), POINTS)
def test_hardpoint_sensitivities_match_rebuilt_designs(strut, hp_problem, name, comp):
    """Eq. 15 for a hardpoint coordinate against central differences of re-solved designs
    with the point moved by +-h in the rebuilt description."""
    mode, tol, sm, sens = hp_problem
    col = tol.variables[tol.names.index(f"hp_{name}_{comp}")].components[0]
    z0 = wheel_centre_height(sm, sm.create_data(), sm.q0)
    h = 1e-5
    d = np.zeros(3)
    d["xyz".index(comp)] = h
    plus, minus = (_rebuilt(strut, mode, name, s * d, z0) for s in (1.0, -1.0))
    for c in NAMES:
        fd = (plus[c] - minus[c]) / (2 * h)
        assert np.allclose(sens.gradient[c][:, col], fd, rtol=1e-5, atol=2e-8), (c, mode)


def test_hardpoint_gradients_are_not_trivial(hp_problem):
    """The check above is not on zeros: B and T move toe by about 1 deg per mm here."""
    _, tol, _, sens = hp_problem
    g = sens.gradient_file_units("toe")
    assert np.abs(g[:, tol.variables[tol.names.index("hp_B_z")].components[0]]).max() > 0.01
    assert np.abs(g[:, tol.variables[tol.names.index("hp_T_z")].components[0]]).max() > 0.01


def test_perturbed_design_on_a_hardpoint_is_the_rebuilt_design(strut):
    """The nonlinear model at a hardpoint offset (all its sites at the same value) is the
    rebuilt design with the point moved."""
    tol = parse_tolerances(_with_hardpoints(strut, [("B", "z"), ("C", "x")]), strut)
    sm = build_sensitivity_model(strut, tol)
    pm = PositionModel(sm, tol, 0.03)
    x = pm.x0.copy()
    cb = tol.variables[tol.names.index("hp_B_z")].components[0]
    cc = tol.variables[tol.names.index("hp_C_x")].components[0]
    x[cb], x[cc] = 0.002, -0.0015
    got = pm.values(x)
    spec = move_hardpoint(move_hardpoint(strut, "B", (0, 0, 0.002)), "C", (-0.0015, 0, 0))
    ref = mp.build_model(spec)
    z = wheel_centre_height(ref, ref.create_data(), ref.q0)
    want = mp.sweep(ref, [0.03 + pm.z0 - z]).values
    for c in NAMES:
        assert got[c] == pytest.approx(float(want[c][0]), abs=1e-10)


def test_mvfo_over_travel_accepts_hardpoint_variables(strut, hp_problem):
    """MVFO over the travel with hardpoint variables: their variance adds to the file's
    (the reliability drops) and B's height is a visible share of the toe variance."""
    mode, tol, _, sens = hp_problem
    tr = ra.mvfo_over_travel(sens)
    base_tol = parse_tolerances(_data(), strut)
    base = ra.mvfo_over_travel(
        sensitivity_sweep(build_sensitivity_model(strut, base_tol, mode=mode), base_tol, TRAVEL)
    )
    assert set(tr) == set(base) == {"toe", "camber", "caster"}
    for name, t in tr.items():
        assert 0.0 < t.min_value < base[name].min_value
    k = tol.names.index("hp_B_z")
    share = sens.contributions("toe")[:, k] / sens.contributions("toe").sum(axis=1)
    assert share[0] > 1e-3 and share[2] > 1e-3  # away from the design position


def test_hardpoint_variable_errors(strut, tmp_path, capsys):
    def bad(**changes):
        data = _with_hardpoints(strut, [("B", "z")])
        data["variable"][-1].update(changes)
        return data

    with pytest.raises(ToleranceFileError, match="no sus:hardpoint 'Bx' .*did you mean 'B'"):
        parse_tolerances(bad(element="hardpoint:Bx"), strut)
    with pytest.raises(ToleranceFileError, match="component = 'w' must be 'x', 'y' or 'z'"):
        parse_tolerances(bad(component="w"), strut)
    with pytest.raises(
        ToleranceFileError, match="nominal = 0.0 mm but the suspension file has -26"
    ):
        parse_tolerances(bad(nominal=0.0), strut)
    spec = replace(
        strut, hardpoints=strut.hardpoints + (Hardpoint("Z", "chassis", (1.0, 0.5, 0.2)),)
    )
    with pytest.raises(ToleranceFileError, match="hardpoint:Z.*coincides with no joint origin"):
        parse_tolerances(bad(element="hardpoint:Z", nominal=200.0), spec)
    text = TOL.read_text(encoding="utf-8") + (
        '\n[[variable]]\nname = "hp"\nkind = "position"\nelement = "hardpoint:Q"\n'
        'component = "z"\nunit = "mm"\nnominal = 1.0\ntolerance = 0.5\n'
    )
    (tmp_path / "t.toml").write_text(text.replace('suspension = "macpherson.urdf"', ""))
    argv = ["sensitivity", str(URDF), "--tolerances", str(tmp_path / "t.toml"), "--travel=0:0:1"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "variable 'hp'" in err and "no sus:hardpoint 'Q'" in err


def test_kind_position_on_a_joint_is_unchanged(strut):
    """The link-frame form (element = a joint) keeps its meaning: B.x of the lower arm."""
    tol = parse_tolerances(_data(), strut)
    v = tol.variables[tol.names.index("lower_arm_Fx")]
    assert tol.components[v.components[0]].site.target == "joint:B"
    assert tol.components[v.components[0]].extra_sites == ()
