"""``macpherson build``, ``templates`` and ``import-chrono`` on the command line."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

import macpherson as mp
from macpherson.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
STRUT = ROOT / "urdf" / "macpherson.hardpoints.toml"
CHRONO = ROOT / "tests" / "data" / "chrono"


def test_build_writes_urdf_and_tolerances(tmp_path, capsys):
    out, tol = tmp_path / "m.urdf", tmp_path / "m.tolerances.toml"
    assert (
        main(["build", "macpherson", str(STRUT), "-o", str(out), "--tolerances-out", str(tol)]) == 0
    )
    assert out.read_bytes() == (ROOT / "urdf" / "macpherson.urdf").read_bytes()
    mp.description.tolerances.load_tolerances(tol, mp.load_spec(out))
    assert tomllib.loads(tol.read_text())["suspension"] == "m.urdf"
    assert "wrote" in capsys.readouterr().out


def test_build_bad_table_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(STRUT.read_text().replace('frame = "project"', 'frame = "iso"'))
    out = tmp_path / "x.urdf"
    assert main(["build", "macpherson", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.toml, frame: frame = 'iso' must be one of" in err
    assert not out.exists()


def test_build_no_tolerance_section_writes_nothing(tmp_path, capsys):
    text = STRUT.read_text()
    tab = tmp_path / "t.toml"
    tab.write_text(text[: text.index("\n# Tolerances")] + "\n")
    out, tol = tmp_path / "x.urdf", tmp_path / "x.tol.toml"
    assert (
        main(["build", "macpherson", str(tab), "-o", str(out), "--tolerances-out", str(tol)]) == 2
    )
    assert "no [tolerances] section" in capsys.readouterr().err
    assert not out.exists() and not tol.exists()  # whole or not at all


def test_build_warning_is_one_line(tmp_path, capsys):
    tab = tmp_path / "t.toml"
    tab.write_text(STRUT.read_text().replace("tyre_radius = 300.0", "tyre_radius = 140.0"))
    assert main(["build", "macpherson", str(tab), "-o", str(tmp_path / "x.urdf")]) == 0
    err = capsys.readouterr().err
    assert err.startswith("macpherson build: warning: ") and err.count("\n") == 1


def test_templates_lists_required_points(capsys):
    assert main(["templates"]) == 0
    out = capsys.readouterr().out
    assert "macpherson:" in out and "double_wishbone:" in out and "hardpoints.BU" in out


def test_import_chrono_and_rebuild_from_its_table(tmp_path, capsys):
    out, tab = tmp_path / "dw.urdf", tmp_path / "dw.toml"
    argv = ["import-chrono", str(CHRONO / "DoubleWishbone.json"), "-o", str(out)]
    assert main([*argv, "--hardpoints-out", str(tab), "--tyre-radius", "320"]) == 0
    assert "# note: " in capsys.readouterr().out
    spec = mp.load_spec(out)
    assert spec.wheel.side == 1 and spec.wheel.tyre_radius == 0.32
    again = tmp_path / "again.urdf"
    assert main(["build", "double_wishbone", str(tab), "-o", str(again)]) == 0
    a, b = mp.load_spec(out), mp.load_spec(again)
    for ja, jb in zip(a.joints, b.joints, strict=True):
        assert ja.name == jb.name and np.allclose(ja.xyz, jb.xyz, rtol=0, atol=1e-12)


def test_import_chrono_unsupported_exits_2(tmp_path, capsys):
    f = tmp_path / "irs.json"
    f.write_text('{"Type": "Suspension", "Template": "ThreeLinkIRS"}')
    argv = ["import-chrono", str(f), "-o", str(tmp_path / "x.urdf")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not supported" in err


def test_build_other_side_is_the_mirror(tmp_path, capsys):
    out = tmp_path / "left.urdf"
    assert main(["build", "macpherson", str(STRUT), "-o", str(out), "--side", "left"]) == 0
    left, right = mp.load_spec(out), mp.load_spec(ROOT / "urdf" / "macpherson.urdf")
    assert left.wheel.side == -1
    assert "Table 1 of the paper" in out.read_text().splitlines()[1]
    assert "left wheel" in out.read_text().splitlines()[1]
    for a, b in zip(left.joints, right.joints, strict=True):
        assert np.allclose(a.xyz, np.array(b.xyz) * [1, -1, 1], rtol=0, atol=1e-12)
