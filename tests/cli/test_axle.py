"""``macpherson axle``: files, options and the error contract."""

from __future__ import annotations

import csv
import json
import re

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


def test_axle_load_option_with_another_event_is_refused(tmp_path, capsys):
    """A load option with a non-load event would be ignored: exit 2, one line, no file."""
    js = tmp_path / "p.json"
    argv = ["axle", "--event", "parallel", "--travel", "0:10:10", "--lateral=1:1:1"]
    assert main([*argv, "--json", str(js)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(
        r"--lateral is an option of the axles' load event \(--event load\), not of "
        r"--event parallel",
        err[0],
    ), err
    assert not js.exists()


@pytest.mark.parametrize(
    ("event", "extra"), [("steer", ["--rack", "-10:10:10"]), ("load", ["--vertical=0:1:1"])]
)
def test_axle_held_travel_is_recorded(event, extra, tmp_path):
    """The steer and load events record the travel both wheels are held at (``--at``)."""
    js = tmp_path / "h.json"
    argv = ["axle", "--event", event, "--kinematic", "--at", "12.5", *extra, "--json", str(js)]
    assert main(argv) == 0
    d = json.loads(js.read_text())
    assert d["held_travel_mm"] == pytest.approx(12.5, abs=1e-9)
    pj = tmp_path / "p.json"
    argv = ["axle", "--event", "parallel", "--kinematic", "--travel", "0:10:10"]
    assert main([*argv, "--json", str(pj)]) == 0
    assert "held_travel_mm" not in json.loads(pj.read_text())
