"""Command line: tables, files, and clear errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from macpherson.cli.main import main


def test_sweep_json_csv(tmp_path, capsys):
    js, cs = tmp_path / "s.json", tmp_path / "s.csv"
    assert main(["sweep", "--travel=-80:90:10", "--json", str(js), "--csv", str(cs)]) == 0
    out = capsys.readouterr().out
    assert "compliant mode, 18 positions" in out and "[deg]" in out
    d = json.loads(js.read_text())
    for key in (
        "travel_mm",
        "toe_deg",
        "camber_deg",
        "caster_deg",
        "kpi_deg",
        "scrub_radius_mm",
        "trail_mm",
        "wheel_load_N",
    ):
        assert len(d[key]) == 18, key
    assert d["mode"] == "compliant" and d["travel_mm"][0] == pytest.approx(-80.0)
    assert cs.read_text().splitlines()[0].startswith("travel_mm,toe_deg,camber_deg")


def test_sweep_kinematic_mode(tmp_path):
    js = tmp_path / "k.json"
    assert main(["sweep", "--kinematic", "--travel=-10:10:5", "--json", str(js)]) == 0
    d = json.loads(js.read_text())
    assert d["mode"] == "kinematic" and len(d["travel_mm"]) == 5
    assert d["design"]["toe_deg"] == pytest.approx(0.0, abs=1e-9)


def test_bad_file_message(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/></robot>")
    assert main(["sweep", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.urdf" in err and "exactly one <sus:wheel>" in err


def test_out_of_reach_message(capsys):
    assert main(["sweep", "--travel=0:900:300"]) == 2
    assert "travel = +" in capsys.readouterr().err


def test_bad_travel_argument(capsys):
    with pytest.raises(SystemExit):
        main(["sweep", "--travel=5:1:1"])
    assert "FROM <= TO" in capsys.readouterr().err


@pytest.mark.slow
def test_python_dash_m():
    r = subprocess.run(
        [sys.executable, "-m", "macpherson", "sweep", "--travel=-5:5:5"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    assert "3 positions" in r.stdout
