"""``macpherson axle``: files, options and the error contract."""

from __future__ import annotations

import csv
import json

import pytest

from macpherson.cli.main import main


def test_axle_opposite_json_and_csv(tmp_path, capsys):
    js, cs = tmp_path / "o.json", tmp_path / "o.csv"
    assert (
        main(
            [
                "axle",
                "--event",
                "opposite",
                "--kinematic",
                "--travel",
                "-20:20:20",
                "--json",
                str(js),
                "--csv",
                str(cs),
            ]
        )
        == 0
    )
    d = json.loads(js.read_text())
    assert d["kind"] == "axle" and d["event"] == "opposite" and d["mode"] == "kinematic"
    assert d["travel_mm"] == [-20.0, 0.0, 20.0]
    assert len(d["left"]["toe_deg"]) == 3 and d["bar_torque_Nm"][1] == 0.0
    rows = list(csv.reader(cs.read_text().splitlines()))
    assert rows[0][0] == "travel_mm" and "left_toe_deg" in rows[0] and "right_camber_deg" in rows[0]
    assert "roll_stiffness_Nm_per_deg" in rows[0] and len(rows) == 4
    out = capsys.readouterr().out
    assert "opposite, kinematic mode, bar 21.7" in out


def test_axle_roll_without_bar(tmp_path):
    js = tmp_path / "r.json"
    assert main(["axle", "--event", "roll", "--roll", "-1:1:1", "--no-arb", "--json", str(js)]) == 0
    d = json.loads(js.read_text())
    assert d["abscissa"] == "roll_deg" and d["roll_deg"] == [-1.0, 0.0, 1.0]
    assert d["bar_torque_Nm"] == [0.0, 0.0, 0.0] and d["roll_stiffness_bar_Nm_per_deg"] == [0.0] * 3


def test_axle_bad_input_is_one_line_exit_2(tmp_path, capsys):
    from macpherson.resources import bundled

    bad = tmp_path / "bad.axle.toml"
    # a URDF corner that does not mirror into the other side (declared left, wheel at y > 0)
    strut = bundled("macpherson.urdf").read_text()
    (tmp_path / "bad.urdf").write_text(strut.replace('side="right"', 'side="left"'))
    bad.write_text('corner = "bad.urdf"\n')
    assert main(["axle", str(bad), "--event", "parallel", "--travel", "0:10:10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.urdf, sus:wheel: the wheel centre is at y" in err[0]
    bad.write_text('corner = "macpherson.urdf"\nfoo = 1\n')
    assert main(["axle", str(bad), "--event", "parallel", "--travel", "0:10:10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.axle.toml: unknown key 'foo'" in err[0]
    for argv in (["--event", "roll", "--roll", "a:b:c"], ["--event", "sideways"]):
        with pytest.raises(SystemExit) as exc:
            main(["axle", *argv])
        assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "argument --roll: roll angles 'a:b:c' is not FROM:TO:STEP in deg" in err


def test_axle_steer_and_load_events(tmp_path):
    js = tmp_path / "s.json"
    assert (
        main(["axle", "--event", "steer", "--kinematic", "--rack", "-10:10:10", "--json", str(js)])
        == 0
    )
    d = json.loads(js.read_text())
    assert d["abscissa"] == "rack_travel_mm" and d["ackermann_error_deg"][1] is None
    assert main(["axle", "--event", "load", "--lateral", "-1:1:1", "--json", str(js)]) == 0
    d = json.loads(js.read_text())
    assert d["abscissa"] == "load_N" and d["load_N"] == [-1000.0, 0.0, 1000.0]


def test_axle_load_needs_one_load(capsys):
    assert main(["axle", "--event", "load"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exactly one of --lateral" in err[0]
