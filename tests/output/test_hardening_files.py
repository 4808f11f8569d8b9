"""Bad input files are refused in one line naming the file, element, value and valid range
(issue 12, items 6, 7, 10, 12): URDF, tolerance and vehicle files built by mutating the bundled
ones; over-constrained mechanisms; encodings; parsing time linear in the number of elements."""

from __future__ import annotations

import gc
import re
import subprocess
import sys
import time

import pytest

import macpherson as mp
from macpherson.description.tolerances import load_tolerances
from macpherson.description.vehicle import load_vehicle
from macpherson.exceptions import FormatError, ModelError, ToleranceFileError
from macpherson.model.model import build_model

from ..conftest import URDF_DIR

STRUT = (URDF_DIR / "macpherson.urdf").read_text()
TOLS = (URDF_DIR / "macpherson.tolerances.toml").read_text()
VEHICLE = (URDF_DIR / "macpherson.vehicle.toml").read_text()


def _mutate(text: str, old: str, new: str) -> str:
    assert old in text, old  # the mutation must apply to the bundled file
    return text.replace(old, new, 1)


def _closure(name: str, p_knuckle: str, p_chassis: str) -> str:
    """An extra ball closure of the knuckle to the body (chassis) at one point."""
    return (
        f'<sus:ball_constraint name="{name}">'
        '<sus:ball_constraint_body_A name="knuckle"/>'
        '<sus:ball_constraint_body_B name="chassis"/>'
        f'<sus:ball_constraint_p_AP value="{p_knuckle}"/>'
        f'<sus:ball_constraint_p_BQ value="{p_chassis}"/>'
        "</sus:ball_constraint><sus:kinematic_lock"
    )


# ---------------------------------------------------------------------------------------
# URDF contents (item 7)

URDF_CASES = [
    (
        'static_toe="0"',
        'static_toe="1e10"',
        r"bad\.urdf, sus:wheel: static_toe = 1e10 rad is outside the valid range "
        r"\[-0\.174533, 0\.174533\] rad \(\|static_toe\| <= 10 deg\)",
    ),
    (
        'static_camber="0"',
        'static_camber="-0.5"',
        r"sus:wheel: static_camber = -0\.5 rad is outside the valid range",
    ),
    (
        'rgba="0.1 0.1 0.1 0.6"',
        'rgba="5 -3 1e9 0.6"',
        r"link 'wheel': color rgba = '5 -3 1e9 0\.6' is outside the valid range: each value "
        r"in \[0, 1\]",
    ),
    (
        'tyre_radius="0.3"',
        'tyre_radus="0.3"',
        r"sus:wheel: unknown attribute 'tyre_radus' on <sus:wheel> \(did you mean "
        r"'tyre_radius'\?\)",
    ),
    (
        '<sus:seat_A link="chassis"',
        '<sus:seat_a link="chassis"',
        r"sus:coil_spring 'spring': unknown child element <sus:seat_a> in <sus:coil_spring> "
        r"\(did you mean 'sus:seat_A'\?\)",
    ),
    (
        '<sus:frame name="A_arm" link="lower_arm" xyz=',
        '<sus:frame name="A_arm" link="lower_arm" xzy=',
        r"sus:frame 'A_arm': unknown attribute 'xzy' on <sus:frame> \(did you mean 'xyz'\?\)",
    ),
    (
        '<sus:kinematic_joint type="revolute" axis="0 0 1"/>',
        '<sus:kinematic_joint type="revolute" axes="0 0 1"/>',
        r"sus:linear_bushing 'A': unknown attribute 'axes' on <sus:kinematic_joint> \(did you "
        r"mean 'axis'\?\)",
    ),
    (
        '<sus:hardpoint name="A"',
        '<sus:hardpont name="A"',
        r"unknown extension element <sus:hardpont> \(did you mean 'sus:hardpoint'\?\)",
    ),
    (
        '<sus:kinematic_joint type="none"/>',
        '<sus:kinematic_joint type="none"/><sus:kinematic_joint type="none"/>',
        r"sus:linear_bushing 'G': <sus:kinematic_joint> is given twice",
    ),
    (
        '<link name="rack">',
        '<link name="rack"><sus:hardpoint name="X" link="rack" xyz="0 0 0"/>',
        r"extension element <sus:hardpoint> inside <link>",
    ),
    (  # the two steer-axis points coincide at design (on different links)
        '<sus:upper link="strut_upper" xyz="0.0098 -0.0246 0.2525"/>',
        '<sus:upper link="lower_arm" xyz="-0.0386 0.3423 -0.021"/>',
        r"sus:steer_axis: the lower and upper points are 0 mm apart at the design position: "
        r"a steer axis needs them at least 1 mm apart",
    ),
    (  # nearly coincident
        '<sus:upper link="strut_upper" xyz="0.0098 -0.0246 0.2525"/>',
        '<sus:upper link="knuckle" xyz="0 0.0005 0"/>',
        r"sus:steer_axis: the lower and upper points are 0\.5 mm apart",
    ),
    (
        '<sus:seat_B link="knuckle" xyz="0.0173 -0.0883 0.444"/>',
        '<sus:seat_B link="knuckle" xyz="0.0228 -0.1263 0.584"/>',  # = seat A
        r"sus:coil_spring 'spring': the seats are 0 mm apart at the design position",
    ),
    (  # millimetres where metres are expected
        '<sus:hardpoint name="A" link="chassis" xyz="1.014 0.351 -0.005"/>',
        '<sus:hardpoint name="A" link="chassis" xyz="1014 351 -5"/>',
        r"sus:hardpoint 'A': xyz = '1014 351 -5' is outside the valid range: each value in "
        r"\[-100, 100\] m",
    ),
    (
        '<origin xyz="0.0046 0.0267 0.126" rpy="0 0 0"/>',
        '<origin xyz="0.0046 0.0267 0.126" rpy="0 1e10 0"/>',
        r"joint 'wheel_mount': origin rpy = '0 1e10 0' is outside the valid range",
    ),
    (
        '<sphere radius="0.03"/>',
        '<box size="0.1 0 0.1"/>',
        r"link 'strut_upper': box size = '0\.1 0 0\.1' m must be positive",
    ),
    (
        '<sus:bushing_frameC name="A_arm"/>',
        '<sus:bushing_frameC name="G_chassis"/>',
        r"sus:linear_bushing 'A': frames 'A_chassis' and 'G_chassis' are both on link 'chassis'",
    ),
    (
        '<sus:ball_constraint_body_B name="tie_rod"/>',
        '<sus:ball_constraint_body_B name="knuckle"/>',
        r"sus:ball_constraint 'H': body_A and body_B are both link 'knuckle'",
    ),
    (
        '<sus:seat_A link="chassis" xyz="0.9982 0.567 0.558"/>',
        '<sus:seat_A link="knuckle" xyz="0.0173 -0.0883 0.5"/>',
        r"sus:coil_spring 'spring': both seats are on link 'knuckle'",
    ),
]


@pytest.mark.parametrize(("old", "new", "match"), URDF_CASES)
def test_urdf_bad_values(old, new, match):
    with pytest.raises(FormatError, match=match):
        mp.parse_spec(_mutate(STRUT, old, new), path="bad.urdf")


# ---------------------------------------------------------------------------------------
# Over-constraint (item 6)

OVER = [
    (  # knuckle to body at the tie-rod ball H: two of the closure rows repeat H's
        _closure("X", "0.1266 -0.0523 0.1765", "1.102 0.641 0.1505"),
        "compliant",
        r"over-constrained in compliant mode: sus:ball_constraint 'X' \(1 of its 3 rows\)",
    ),
    (  # knuckle to body at the lower ball joint B: fights the bushings (the reported case)
        _closure("X", "0 0 0", "0.9754 0.6933 -0.026"),
        "compliant",
        r"over-constrained with every bushing replaced by its sus:kinematic_joint .*"
        r"sus:ball_constraint 'X' \(2 of its 3 rows\)",
    ),
    (
        _closure("X", "0 0 0", "0.9754 0.6933 -0.026"),
        "kinematic",
        r"over-constrained in kinematic mode: sus:ball_constraint 'X' \(2 of its 3 rows\)",
    ),
    (  # knuckle to body at the wheel centre: the wheel cannot travel
        _closure("X", "0.0046 0.0267 0.126", "0.98 0.72 0.1"),
        "compliant",
        r"the loop closures 'H', 'X' leave the wheel centre no vertical travel",
    ),
    (  # no extra closure: the wheel fixed to the body
        "<sus:kinematic_lock",
        "compliant",
        r"the joints leave the wheel centre \(link 'chassis'\) no vertical travel",
    ),
]


@pytest.mark.parametrize(("closure", "mode", "match"), OVER)
def test_over_constrained_refused(closure, mode, match):
    text = _mutate(STRUT, "<sus:kinematic_lock", closure)
    if closure == "<sus:kinematic_lock":
        text = _mutate(text, '<sus:wheel link="wheel"', '<sus:wheel link="chassis"')
    spec = mp.parse_spec(text, path="over.urdf")
    with pytest.raises(ModelError, match=r"over\.urdf: " + match):
        build_model(spec, mode=mode)


@pytest.mark.parametrize("name", ["macpherson.urdf", "double_wishbone.urdf"])
@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_bundled_files_are_not_over_constrained(name, mode):
    """Guard (passes before and after): the rank check accepts the bundled mechanisms."""
    sm = build_model(mp.load_spec(URDF_DIR / name), mode=mode)
    assert sm.n_constraints == 3 * len(sm.closures) + 1


# ---------------------------------------------------------------------------------------
# Encodings (item 10)

LATIN1_DECL = '<?xml version="1.0" encoding="ISO-8859-1"?>'


def _latin1(text: str) -> bytes:
    return text.replace("Lower control arm", "Bras inférieur (côté roue)").encode("latin-1")


def test_latin1_urdf_with_its_declaration_reads(tmp_path):
    path = tmp_path / "latin1.urdf"
    path.write_bytes(_latin1(_mutate(STRUT, '<?xml version="1.0"?>', LATIN1_DECL)))
    spec = mp.load_spec(path)
    assert spec == mp.parse_spec(STRUT, path=str(path))


@pytest.mark.parametrize("bom_declared", [False, True])
def test_utf16_urdf_with_bom_reads(tmp_path, bom_declared):
    text = STRUT
    if bom_declared:
        text = _mutate(text, '<?xml version="1.0"?>', '<?xml version="1.0" encoding="UTF-16"?>')
    path = tmp_path / "utf16.urdf"
    path.write_bytes(text.encode("utf-16"))  # with its byte-order mark
    assert mp.load_spec(path) == mp.parse_spec(STRUT, path=str(path))


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_latin1(STRUT), r"latin\.urdf: the file is not UTF-8 \(byte 0xe9 on line 15\); UTF-8 is"),
        (STRUT.encode("utf-32"), r"latin\.urdf: the file is UTF-32: save it as UTF-8"),
        (
            _mutate(
                STRUT, '<?xml version="1.0"?>', '<?xml version="1.0" encoding="klingon"?>'
            ).encode(),
            r"latin\.urdf: the XML declaration names an unknown encoding: klingon: save the file "
            r"as UTF-8",
        ),
    ],
)
def test_undeclared_encoding_refused(tmp_path, data, match):
    path = tmp_path / "latin.urdf"
    path.write_bytes(data)
    with pytest.raises(FormatError, match=match):
        mp.load_spec(path)


def test_entity_attacks_still_refused():
    """Guard (passes before and after): bytes go to the same parser, which neither fetches
    external entities nor expands entities without bound."""
    xxe = (
        b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        b'<robot name="&x;"/>'
    )
    with pytest.raises(FormatError, match=r"not well-formed XML \(reference to external"):
        mp.parse_spec(xxe, path="x.urdf")
    levels = "".join(
        f'<!ENTITY e{i} "{("&e" + str(i - 1) + ";") * 10 if i else "x" * 10}">' for i in range(8)
    )
    laughs = f'<?xml version="1.0"?><!DOCTYPE r [{levels}]><robot name="&e7;"/>'.encode()
    with pytest.raises(FormatError, match=r"not well-formed XML \(limit on input amplification"):
        mp.parse_spec(laughs, path="x.urdf")


# ---------------------------------------------------------------------------------------
# Tolerance files (item 7)

DUPLICATE = """
[[variable]]
name = "arm_Fx_again"
kind = "position"
element = "B"
component = "x"
unit = "mm"
nominal = -38.6
tolerance = 0.5
"""

TOL_CASES = [
    (
        TOLS + DUPLICATE,
        r"variables 'lower_arm_Fx' and 'arm_Fx_again' are the same kind 'position' on element "
        r"'B' component 'x'",
    ),
    (
        _mutate(TOLS, "sigma_rule = 3.0", "sigma_rule = true"),
        r"t\.toml: sigma_rule = True must be a positive number \(valid: finite, > 0",
    ),
    (
        _mutate(TOLS, "tolerance = 0.5\n", "tolerance = 0.5\ncost_weight = true\n"),
        r"variable 'tie_rod_length': cost_weight = True must be positive \(valid: finite, > 0\)",
    ),
    (
        _mutate(TOLS, "tolerance = 0.5\n", 'tolerance = 0.5\ntolerance_min = "0.1"\n'),
        r"variable 'tie_rod_length': tolerance_min = '0\.1' must be a positive number "
        r"\(valid: > 0 mm\)",
    ),
    (
        _mutate(TOLS, "toe = { band = 0.2,", "toe = { band = true,"),
        r"\[limits\] toe: band = True must be positive \(valid: a finite number > 0 deg\)",
    ),
    (
        _mutate(TOLS, "toe = { band = 0.2,", "toe = { band = inf,"),
        r"\[limits\] toe: band = inf must be positive",
    ),
    (
        _mutate(TOLS, 'toe = { band = 0.2, unit = "deg" }', 'toe = { band = 0.2, unti = "deg" }'),
        r"unknown key 'unti' in \[limits\] toe \(did you mean 'unit'\?\)",
    ),
    (
        _mutate(TOLS, "camber = { band", "cambre = { band"),
        r"unknown characteristic 'cambre' \(did you mean 'camber'\?\)",
    ),
    (
        _mutate(TOLS, "tolerance = 0.5\n", 'tolerance = 0.5\ndistributon = "uniform"\n'),
        r"variable 'tie_rod_length': unknown key 'distributon' in \[\[variable\]\] \(did you "
        r"mean 'distribution'\?\)",
    ),
    (
        _mutate(TOLS, "tolerance = 0.5\n", "tolerance = 0.5\ncost_wieght = 2.0\n"),
        r"unknown key 'cost_wieght' in \[\[variable\]\] \(did you mean 'cost_weight'\?\)",
    ),
    (
        _mutate(TOLS, "sigma_rule = 3.0", "sigma_rul = 3.0"),
        r"t\.toml: unknown key 'sigma_rul' in the file's top level \(did you mean 'sigma_rule'",
    ),
    (
        _mutate(TOLS, 'element = "H:B"            #', 'component = "x"\nelement = "H:B"  #'),
        r"variable 'tie_rod_length': component = 'x': only kind 'position' takes one",
    ),
]


@pytest.mark.parametrize(("text", "match"), TOL_CASES)
def test_tolerance_file_bad_values(tmp_path, strut_spec, text, match):
    path = tmp_path / "t.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ToleranceFileError, match=match):
        load_tolerances(path, strut_spec)


def test_tolerance_file_latin1_refused(tmp_path, strut_spec):
    path = tmp_path / "t.toml"
    path.write_bytes(
        _mutate(TOLS, '"Tie rod length"', '"Longueur de biellette (côté)"').encode("latin-1")
    )
    with pytest.raises(ToleranceFileError, match=r"t\.toml: the file is not UTF-8 \(byte 0xf4"):
        load_tolerances(path, strut_spec)


def _no_limits(tmp_path) -> str:
    text = TOLS
    for line in ("[limits]", "toe = {", "camber = {", "caster = {"):
        start = text.index(line)
        text = text[:start] + text[text.index("\n", start) + 1 :]
    path = tmp_path / "nolimits.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_require_limits(tmp_path, strut_spec):
    tol = load_tolerances(_no_limits(tmp_path), strut_spec)
    with pytest.raises(ToleranceFileError, match=r"nolimits\.toml: no \[limits\] table"):
        tol.require_limits()
    full = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    full.require_limits(("toe", "camber"))
    with pytest.raises(ToleranceFileError, match=r"\[limits\] has no band for kingpin"):
        full.require_limits(("toe", "kingpin_inclination"))


# ---------------------------------------------------------------------------------------
# Vehicle file (item 7, load_vehicle)


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        (
            "wheelbase_mm = 2700",
            "wheelbse_mm = 2700",
            r"unknown key 'wheelbse_mm' in the vehicle "
            r"file \(did you mean 'wheelbase_mm'\?\)",
        ),
        (
            "brake_front = 0.70",
            "brake_front = true",
            r"brake_front = True is not a number "
            r"\(valid: between 0 and 1\)",
        ),
        (
            "cg_height_mm = 550",
            'cg_height_mm = "550"',
            r"cg_height_mm = '550' is not a number \(valid: > 0\)",
        ),
        (
            "outboard_brakes = true",
            'outboard_brakes = "no"',
            r"outboard_brakes = 'no' must be "
            r"true or false",
        ),
        (
            "tyre_rate_N_per_mm = 250 ",
            "tyre_rate_N_per_mm = -250 ",
            r"tyre_rate_N_per_mm = -250 must be positive \(valid: > 0\)",
        ),
    ],
)
def test_vehicle_file_bad_values(tmp_path, old, new, match):
    path = tmp_path / "v.toml"
    path.write_text(_mutate(VEHICLE, old, new), encoding="utf-8")
    with pytest.raises(ModelError, match=r"v\.toml: " + match):
        load_vehicle(path)


def test_vehicle_file_latin1_refused(tmp_path):
    path = tmp_path / "v.toml"
    path.write_bytes(("# véhicule\n" + VEHICLE).encode("latin-1"))
    with pytest.raises(ModelError, match=r"v\.toml: the file is not UTF-8 \(byte 0xe9 on line 1"):
        load_vehicle(path)


# ---------------------------------------------------------------------------------------
# The CLI: exit 2, one line, no traceback


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "macpherson", *args], capture_output=True, text=True, timeout=120
    )


def _one_line_error(proc: subprocess.CompletedProcess, match: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert re.search(match, lines[0]), lines[0]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_mutate(STRUT, 'static_toe="0"', 'static_toe="1e10"').encode(), r"static_toe = 1e10"),
        (_latin1(STRUT), r"the file is not UTF-8"),
        (
            _mutate(
                STRUT, "<sus:kinematic_lock", _closure("X", "0 0 0", "0.9754 0.6933 -0.026")
            ).encode(),
            r"over-constrained .* sus:ball_constraint 'X'",
        ),
        (
            _mutate(
                STRUT,
                '<sus:upper link="strut_upper" xyz="0.0098 -0.0246 0.2525"/>',
                '<sus:upper link="knuckle" xyz="0 0 0"/>',
            ).encode(),
            r"sus:steer_axis: the lower and upper points are 0 mm apart",
        ),
    ],
)
def test_cli_sweep_refuses_bad_urdf(tmp_path, data, match):
    path = tmp_path / "bad.urdf"
    path.write_bytes(data)
    _one_line_error(_run("sweep", str(path)), r"bad\.urdf.*" + match)


@pytest.mark.slow
def test_cli_reliability_without_limits(tmp_path):
    tol = _no_limits(tmp_path)
    _one_line_error(
        _run("reliability", str(URDF_DIR / "macpherson.urdf"), "--tolerances", tol),
        r"nolimits\.toml: no \[limits\] table",
    )


# ---------------------------------------------------------------------------------------
# Scale (item 12): parsing time linear in the number of elements


def _links(n: int) -> str:
    chain = "".join(
        f'<link name="x{i}"/><joint name="jx{i}" type="fixed">'
        f'<parent link="{"chassis" if i == 0 else f"x{i - 1}"}"/><child link="x{i}"/></joint>'
        for i in range(n)
    )
    return _mutate(STRUT, "<!-- ===== Extension", chain + "<!-- ===== Extension")


def _hardpoints(n: int) -> str:
    pts = "".join(f'<sus:hardpoint name="h{i}" link="chassis" xyz="0 0 0"/>' for i in range(n))
    return _mutate(STRUT, "<!-- ===== Extension", pts + "<!-- ===== Extension")


def _best_time(text: str, repeat: int = 3) -> float:
    """Best of ``repeat`` parses, with the cyclic garbage collector off (its passes over a
    growing heap, and other processes on a shared machine, are not the parser's cost)."""
    best = float("inf")
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeat):
            t = time.perf_counter()
            mp.parse_spec(text)
            best = min(best, time.perf_counter() - t)
    finally:
        gc.enable()
    return best


@pytest.mark.slow
@pytest.mark.parametrize(("make", "small"), [(_links, 800), (_hardpoints, 1500)])
def test_parsing_is_linear(make, small):
    """Ten times the elements take well under 45 times as long (quadratic: 100 times; the
    margin above 10 covers cache effects and a loaded machine)."""
    big_text = make(10 * small)
    assert len(mp.parse_spec(big_text).links + mp.parse_spec(big_text).hardpoints) > 10 * small
    ratio = _best_time(big_text) / _best_time(make(small))
    assert ratio < 45.0, f"time(10 n) / time(n) = {ratio:.1f}"


def test_steer_axis_length_in_rotated_link_frames():
    """The steer-axis check places points through rotated joint origins as Pinocchio does:
    an upper point on the damper rod put (through Pinocchio) where the lower point is, with
    rotated joint frames on the way, is 0 mm from it."""
    import numpy as np
    import pinocchio as pin

    from macpherson.model.model import _build

    text = STRUT
    for old, new in (
        ('<origin xyz="1.014 0.351 -0.005" rpy="0 0 0"/>', 'rpy="0.3 -0.2 0.5"'),
        ('<origin xyz="-0.0386 0.3423 -0.021" rpy="0 0 0"/>', 'rpy="-0.7 0.4 1.1"'),
    ):
        text = _mutate(text, old, old.replace('rpy="0 0 0"', new))
    sm = _build(mp.parse_spec(text), require_closed=False)
    data = sm.model.createData()
    pin.forwardKinematics(sm.model, data, sm.q0)
    b = sm.attachment("knuckle")
    lower_w = data.oMi[b.joint].act(b.point)
    j, m = sm.link_frames["strut_upper"]
    local = (data.oMi[j] * m).actInv(lower_w)
    upper = " ".join(f"{x:.12g}" for x in local)
    assert np.linalg.norm(local - [0.0098, -0.0246, 0.2525]) > 0.05  # a different point
    bad = _mutate(
        text,
        '<sus:upper link="strut_upper" xyz="0.0098 -0.0246 0.2525"/>',
        f'<sus:upper link="strut_upper" xyz="{upper}"/>',
    )
    with pytest.raises(FormatError, match=r"sus:steer_axis: the lower and upper points are 0 mm"):
        mp.parse_spec(bad, path="bad.urdf")


def test_batch_folder_without_limits(tmp_path):
    """A batch variant's tolerance file without [limits] is refused before the batch runs."""
    folder = tmp_path / "variants"
    folder.mkdir()
    (folder / "v.urdf").write_text(STRUT, encoding="utf-8")
    with open(_no_limits(tmp_path), encoding="utf-8") as fh:
        (folder / "v.tolerances.toml").write_text(fh.read(), encoding="utf-8")
    _one_line_error(
        _run("batch", str(folder), "--no-progress", "--workers", "1"),
        r"v\.tolerances\.toml: no \[limits\] table",
    )


def test_batch_latin1_files(tmp_path):
    """Latin-1 tolerance file of a folder variant, and a Latin-1 CSV table: one line each."""
    folder = tmp_path / "variants"
    folder.mkdir()
    (folder / "v.urdf").write_text(STRUT, encoding="utf-8")
    (folder / "v.tolerances.toml").write_bytes(("# d\xe9port\n" + TOLS).encode("latin-1"))
    _one_line_error(
        _run("batch", str(folder), "--no-progress", "--workers", "1"),
        r"v\.tolerances\.toml: the file is not UTF-8 \(byte 0xe9 on line 1\)",
    )
    table = tmp_path / "v.csv"
    table.write_bytes("variant,B.x\nd\xe9port,975.4\n".encode("latin-1"))
    _one_line_error(
        _run("batch", str(table), "--no-progress", "--workers", "1"),
        r"v\.csv: the file is not UTF-8 \(byte 0xe9 on line 2\): CSV files must be UTF-8",
    )
