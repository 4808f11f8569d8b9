"""Vehicle-frame design changes: tolerance variables on hardpoint coordinates (exact
sensitivities against re-solved, rebuilt designs) and ``macpherson batch`` hardpoint overrides."""

from __future__ import annotations

import csv
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import batch
from macpherson.analysis import reliability as ra
from macpherson.cli.main import main
from macpherson.description.hardpoint_binding import (
    bind_hardpoint,
    hardpoint_position,
    move_hardpoint,
    unbound_hardpoints,
)
from macpherson.description.spec import Hardpoint
from macpherson.description.tolerances import parse_tolerances
from macpherson.exceptions import ModelError, ToleranceFileError
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel
from macpherson.solve.equilibrium import wheel_centre_height

from ..tables import add_hardpoint_variables

ROOT = Path(__file__).resolve().parents[2] / "urdf"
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
    return add_hardpoint_variables(_data(), spec, points)


@pytest.fixture(scope="module")
def strut():
    return mp.load_spec(URDF)


def test_binding_of_the_bundled_strut(strut):
    """Which URDF entities each hardpoint name binds (docs/tolerances.md)."""
    targets = {h.name: dict(bind_hardpoint(strut, h.name).targets) for h in strut.hardpoints}
    assert targets["A"] == {"frame:A_chassis": 1.0, "frame:A_arm": 1.0}  # bushing: both sides
    assert targets["B"] == {"joint:B": 1.0, "child:B": -1.0, "steer:lower": 1.0}
    stops = ("jounce_bumper", "rebound_stop")  # the strut's stops, top mount C to D
    assert targets["C"] == {
        "frame:C_chassis": 1.0,
        "frame:C_strut": 1.0,
        "steer:upper": 1.0,
        **{f"bump_stop:{s}:A": 1.0 for s in stops},
    }
    assert targets["D"] == {
        "joint:D_slide": 1.0,
        "child:D_slide": -1.0,
        "joint:D_spin": 1.0,
        "child:D_spin": -1.0,
        **{f"bump_stop:{s}:B": 1.0 for s in stops},
    }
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
    # a sweep says so (a hardpoint moved in the file alone moves nothing)
    (w,) = mp.sweep(mp.build_model(spec), [0.0, 0.01]).warnings
    assert "sus:hardpoint 'Z'" in w and "changes nothing" in w
    assert mp.sweep(mp.build_model(strut), [0.0, 0.01]).warnings == ()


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


DW_POINTS = [("LF", "z"), ("UR", "x"), ("BU", "y"), ("BL", "z"), ("H", "z"), ("S1", "x")]


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_double_wishbone_hardpoint_sensitivities_match_rebuilt_designs(mode):
    """A second topology: bushing pickups, the lower ball joint (a tree joint), the upper one
    (a loop closure, with the steer axis's upper point), the tie-rod end, a spring seat."""
    spec = mp.load_spec(ROOT / "double_wishbone.urdf")
    data = tomllib.loads((ROOT / "double_wishbone.tolerances.toml").read_text(encoding="utf-8"))
    add_hardpoint_variables(data, spec, DW_POINTS)
    tol = parse_tolerances(data, spec)
    sm = build_sensitivity_model(spec, tol, mode=mode)
    sens = sensitivity_sweep(sm, tol, TRAVEL)
    z0 = wheel_centre_height(sm, sm.create_data(), sm.q0)
    h = 1e-5
    for n, comp in DW_POINTS:
        col = tol.variables[tol.names.index(f"hp_{n}_{comp}")].components[0]
        d = np.zeros(3)
        d["xyz".index(comp)] = h
        plus, minus = (_rebuilt(spec, mode, n, s * d, z0) for s in (1.0, -1.0))
        for c in NAMES:
            fd = (plus[c] - minus[c]) / (2 * h)
            assert np.allclose(sens.gradient[c][:, col], fd, rtol=1e-5, atol=2e-8), (n, c)


def test_travel_derivative_sensitivities_of_hardpoint_variables(strut):
    """Bump steer, camber gain, wheel rate and roll-centre height (the travel-derivative
    quantities, complex step along the sites' joint direction) against rebuilt designs."""
    points = [("B", "z"), ("T", "z"), ("A", "x"), ("E", "z")]
    tol = parse_tolerances(_with_hardpoints(strut, points), strut)
    sm = build_sensitivity_model(strut, tol)
    sens = sensitivity_sweep(sm, tol, TRAVEL, travel_derivatives=True)
    z0 = wheel_centre_height(sm, sm.create_data(), sm.q0)
    h = 1e-5
    for name, comp in points:
        col = tol.variables[tol.names.index(f"hp_{name}_{comp}")].components[0]
        d = np.zeros(3)
        d["xyz".index(comp)] = h
        plus, minus = (_rebuilt(strut, "compliant", name, s * d, z0) for s in (1.0, -1.0))
        for c in ("bump_steer", "camber_gain", "wheel_rate", "roll_centre_height"):
            fd = (plus[c] - minus[c]) / (2 * h)
            scale = np.abs(fd).max()
            assert np.allclose(sens.gradient[c][:, col], fd, rtol=1e-5, atol=1e-7 * scale), c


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


# ---------------------------------------------------------------------------------------
# macpherson batch: vehicle-frame hardpoint overrides

GRID = np.array([-0.04, 0.0, 0.04])


def _edited_urdf_b_forward(tmp_path: Path) -> Path:
    """The bundled strut with B moved 5 mm along vehicle x, edited by hand: joint B's origin
    in the lower arm, and every other knuckle coordinate compensated (the knuckle's frame is
    at B)."""
    text = URDF.read_text(encoding="utf-8")
    edits = [
        ('origin xyz="-0.0386 0.3423 -0.021"', 'origin xyz="-0.0336 0.3423 -0.021"'),  # joint B
        ('origin xyz="0.0046 0.0267 0.126"', 'origin xyz="-0.0004 0.0267 0.126"'),  # wheel E
        ('origin xyz="0.0148 -0.1177 0.3785"', 'origin xyz="0.0098 -0.1177 0.3785"'),  # D_slide
        ('value="0.1266 -0.0523 0.1765"', 'value="0.1216 -0.0523 0.1765"'),  # H on the knuckle
        ('link="knuckle" xyz="0.0173 -0.0883 0.444"', 'link="knuckle" xyz="0.0123 -0.0883 0.444"'),
        (
            'link="knuckle" xyz="0.0148 -0.1177 0.3785"',
            'link="knuckle" xyz="0.0098 -0.1177 0.3785"',
        ),
        (
            'link="knuckle" xyz="0.1266 -0.0523 0.1765"',
            'link="knuckle" xyz="0.1216 -0.0523 0.1765"',
        ),
        ('link="knuckle" xyz="0.0046 0.0267 0.126"', 'link="knuckle" xyz="-0.0004 0.0267 0.126"'),
    ]
    for old, new in edits:
        assert text.count(old) >= 1, old
        text = text.replace(old, new)
    out = tmp_path / "b_forward.urdf"
    out.write_text(text, encoding="utf-8")
    return out


def _edited_urdf_c_up(tmp_path: Path) -> Path:
    """The bundled strut with the top mount C (a chassis point) 5 mm higher, edited by hand:
    both bushing frames, the steer axis's upper point and the hardpoint."""
    text = URDF.read_text(encoding="utf-8")
    edits = [
        ('link="chassis" xyz="1 0.551 0.605"', 'link="chassis" xyz="1 0.551 0.61"'),
        (
            'link="strut_upper" xyz="0.0098 -0.0246 0.2525"',
            'link="strut_upper" xyz="0.0098 -0.0246 0.2575"',
        ),
    ]
    for old, new in edits:
        assert text.count(old) >= 1, old
        text = text.replace(old, new)
    out = tmp_path / "c_up.urdf"
    out.write_text(text, encoding="utf-8")
    return out


def _same_sweep(a, b) -> None:
    ra_, rb = mp.sweep(mp.build_model(a), GRID), mp.sweep(mp.build_model(b), GRID)
    for c in NAMES + ("wheel_load",):
        assert np.allclose(ra_.values[c], rb.values[c], rtol=1e-9, atol=1e-10), c


def test_override_absolute_table1_value_equals_the_edited_urdf(strut, tmp_path):
    """``B.x=980.4`` (vehicle frame, Table 1's 975.4 + 5) is the hand-edited URDF."""
    new, data = batch.apply_overrides(strut, _data(), {"B.x": 980.4})
    assert np.allclose(hardpoint_position(new, "B"), [0.9804, 0.6933, -0.026])
    _same_sweep(new, mp.load_spec(_edited_urdf_b_forward(tmp_path)))
    nominal = {v["name"]: v["nominal"] for v in data["variable"]}
    assert nominal["lower_arm_Fx"] == pytest.approx(-33.6)  # the tolerance file follows
    parse_tolerances(data, new)  # and still agrees with the suspension


def test_override_delta_on_a_chassis_point_equals_the_edited_urdf(strut, tmp_path):
    new, _ = batch.apply_overrides(strut, _data(), {"C.z+=": 5.0})
    assert np.allclose(hardpoint_position(new, "C"), [1.0, 0.551, 0.610])
    _same_sweep(new, mp.load_spec(_edited_urdf_c_up(tmp_path)))
    same, _ = batch.apply_overrides(strut, _data(), {"C.z": 610.0})
    _same_sweep(new, same)
    spaced, _ = batch.apply_overrides(strut, _data(), {" C.z +=": 5.0})  # a CSV header as typed
    assert np.allclose(hardpoint_position(spaced, "C"), [1.0, 0.551, 0.610])


def test_hardpoint_then_link_frame_override(strut):
    """A link-frame override applies to the geometry the hardpoint overrides left."""
    new, _ = batch.apply_overrides(strut, _data(), {"B.x+=": 5.0, "joint:B.z": -20.0})
    assert np.allclose(new.joint("B").xyz, [-0.0336, 0.3423, -0.020])
    assert np.allclose(hardpoint_position(new, "B"), [0.9804, 0.6933, -0.025])


def test_csv_hardpoint_variants_run_closed(tmp_path, strut):
    """A CSV of vehicle-frame overrides: absolute, ``+=``/``-=`` cells, a delta column, a
    chassis point; the variants keep the closure check and run."""
    table = tmp_path / "v.csv"
    table.write_text(
        "variant,B.x,A.z,C.z+=,G.y\n"
        "strut,,,,\n"
        "b_back,980.4,,,\n"
        "a_down,,-=3,,\n"
        "c_up,,,5,\n"
        "g_in,,,,341\n"
    )
    vs = batch.load_variants(table)
    assert [v.require_closed for v in vs] == [True] * 5
    assert np.allclose(hardpoint_position(vs[2].spec, "A"), [1.014, 0.351, -0.008])
    assert np.allclose(hardpoint_position(vs[4].spec, "G"), [1.322, 0.341, 0.003])
    _same_sweep(vs[3].spec, mp.load_spec(_edited_urdf_c_up(tmp_path)))
    res = batch.run_batch(table, batch.BatchOptions(travel=GRID, workers=1))
    assert all(v.error is None for v in res.variants)
    caster = [v.design["caster"] for v in res.variants]
    assert len({round(c, 9) for c in caster}) == 5  # every override changes the design
    # the old link-frame forms keep working, without the closure check
    old = tmp_path / "old.csv"
    old.write_text("variant,joint:B.x,H:A.z\nv,-33.6,181.5\n")
    (v,) = batch.load_variants(old)
    assert v.require_closed is False and v.spec.joint("B").xyz[0] == pytest.approx(-0.0336)


def test_override_errors(strut, tmp_path, capsys):
    data = _data()
    with pytest.raises(
        ModelError, match=r"row 3: column 'Q.x': 'Q' is not a hardpoint \(hardpoints: A"
    ):
        batch.apply_overrides(strut, data, {"Q.x": 1.0}, where="row 3")
    with pytest.raises(ModelError, match=r"column 'B.w' is not <hardpoint>.<x\|y\|z>"):
        batch.apply_overrides(strut, data, {"B.w": 1.0})
    with pytest.raises(ModelError, match=r"column 'B.x\+' is not <hardpoint>"):
        batch.apply_overrides(strut, data, {"B.x+": 1.0})
    spec = replace(
        strut, hardpoints=strut.hardpoints + (Hardpoint("Z", "chassis", (1.0, 0.5, 0.2)),)
    )
    with pytest.raises(ModelError, match="column 'Z.x': .*'Z' .*coincides with no joint origin"):
        batch.apply_overrides(spec, data, {"Z.x": 1.0})
    cases = [
        ("variant,A.z\nv,+=abc\n", "column 'A.z': '+=abc' is not a number"),
        ("variant,A.z\nv,=+5\n", "column 'A.z': '=+5' is not a number"),
        ("variant,A.z+=\nv,+=5\n", "the column already holds changes"),
        ("variant,Q.z\nv,5\n", "'Q' is not a hardpoint"),
        ("variant,A.q\nv,5\n", "column 'A.q' is not <hardpoint>"),
    ]
    for text, message in cases:
        table = tmp_path / "bad.csv"
        table.write_text(text)
        argv = ["batch", str(table), "--no-progress", "--out", str(tmp_path / "o.csv")]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err and "row 2" in err, err
        assert not (tmp_path / "o.csv").exists()


def test_shipped_variants_table_is_the_documented_one_and_runs_by_name(tmp_path, monkeypatch):
    """docs/parallel.md's example table is shipped (``macpherson.variants.csv``) and runs by
    name from any directory."""
    shipped = mp.bundled("macpherson.variants.csv").read_text(encoding="utf-8")
    doc = (ROOT.parent / "docs" / "parallel.md").read_text(encoding="utf-8")
    block = doc.split("```\nvariant,", 1)[1].split("```", 1)[0]
    assert "variant," + block == shipped
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "summary.csv"
    argv = ["batch", "macpherson.variants.csv", "--travel=-40:40:40", "--workers", "1"]
    assert main(argv + ["--no-progress", "--out", str(out)]) == 0
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["variant"] for r in rows][:3] == ["strut", "b_rearward", "b_up"]
    assert len(rows) == 7 and all(r["error"] == "" for r in rows)
    assert len({r["caster_deg"] for r in rows}) == 7


def test_a_frame_shared_by_two_bushings_is_refused_for_a_hardpoint(strut):
    """A parameter site is inserted once: a bushing frame shared by two bushings cannot carry
    a hardpoint's motion for both (one line, not a silently free parameter joint)."""
    g = next(b for b in strut.bushings if b.name == "G")
    spec = replace(
        strut,
        bushings=tuple(replace(b, frame_c="A_arm") if b is g else b for b in strut.bushings),
    )
    site = bind_hardpoint(spec, "A").sites("A_x", (1.0, 0.0, 0.0))
    with pytest.raises(
        ModelError, match="parameter site 'A_x@frame:A_arm' would be inserted twice"
    ):
        mp.build_model(spec, parameter_sites=site, require_closed=False)
