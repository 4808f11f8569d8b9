"""``macpherson reliability --axle``."""

from __future__ import annotations

import json

import pytest

from macpherson.cli.main import main


def test_reliability_axle_json(tmp_path, capsys):
    out = tmp_path / "axle.json"
    argv = ["reliability", "--axle", "--travel=-20:20:20", "--roll=0:2:2", "--kinematic"]
    argv += ["--only", "tie_rod_length,lower_arm_Fy,cyl_D_conical_clearance", "--json", str(out)]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    assert d["kind"] == "axle" and d["mode"] == "kinematic" and d["anti_roll_bar"] is True
    assert d["travel_mm"] == [-20.0, 0.0, 20.0]
    assert d["variables"][0].startswith("left.") and d["variables"][-1].startswith("right.")
    assert d["roll_deg"] == [0.0, 2.0]
    r = d["roll_steer"]
    assert r["event"] == "roll" and r["roll_deg"] == [0.0, 2.0] and r["band_deg_per_deg"] == 0.005
    assert len(r["std_mvfo_deg_per_deg"]) == 2 and "roll_deg" in r["min_mvfo"]
    for name in ("total_toe", "cross_camber", "cross_caster"):
        e = d[name]
        assert e["band_deg"] > 0
        for key in ("reliability_mvfo", "ppm_mvfo", "cpk_mvfo", "std_mvfo_deg", "nominal_deg"):
            assert len(e[key]) == 3
        assert set(e["min_mvfo"]) == {"value", "ppm", "cpk", "travel_mm"}
        assert sum(e["importance_mvfo"].values()) == pytest.approx(1.0)
        assert 0.0 <= e["whole_travel_linear"]["value"] <= 1.0
    text = capsys.readouterr().out
    assert "total_toe: band +-0.3 deg; MVFO min" in text
    assert "roll_steer: band +-0.005 deg/deg; MVFO min" in text


def test_reliability_axle_options(tmp_path):
    out = tmp_path / "a.json"
    argv = ["reliability", "--axle", "--travel=0:10:10", "--roll=0:1:1", "--kinematic", "--no-arb"]
    argv += ["--side-correlation", "0.5", "--only", "tie_rod_length", "--json", str(out)]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    assert d["anti_roll_bar"] is False and d["side_correlation"] == 0.5
    assert d["variables"] == ["left.tie_rod_length", "right.tie_rod_length"]


def test_reliability_axle_form(tmp_path, capsys):
    out = tmp_path / "form.json"
    argv = ["reliability", "--axle", "--travel=0:10:10", "--roll=0:1:1", "--kinematic"]
    argv += ["--only", "tie_rod_length,lower_arm_Fy", "--method", "form", "--json", str(out)]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    assert d["methods"] == ["form", "mvfo"]
    e = d["total_toe"]["min_form"]
    assert e["converged"] and e["travel_mm"] == d["total_toe"]["min_mvfo"]["travel_mm"]
    assert e["value"] == pytest.approx(d["total_toe"]["min_mvfo"]["value"], abs=2e-3)
    r = d["roll_steer"]["min_form"]
    assert "form_note" not in d["roll_steer"]
    assert r["converged"] and r["roll_deg"] == d["roll_steer"]["min_mvfo"]["roll_deg"]
    assert r["value"] == pytest.approx(d["roll_steer"]["min_mvfo"]["value"], abs=2e-3)
    assert set(d["roll_steer"]["importance_form"]) == set(d["variables"])
    assert set(r) - {"roll_deg"} == set(e) - {"travel_mm"}  # the same layout
    text = capsys.readouterr().out
    assert text.count("FORM on the nonlinear axle at the MVFO minimum") == 4


def test_reliability_axle_monte_carlo(tmp_path):
    out = tmp_path / "mc.json"
    argv = ["reliability", "--axle", "--travel=0:10:10", "--roll=0:1:1", "--kinematic"]
    argv += ["--no-arb", "--only", "tie_rod_length", "--method", "mc", "--samples", "8"]
    argv += ["--workers", "1", "--quiet", "--json", str(out)]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    assert d["methods"] == ["mc", "mvfo"]
    e = d["total_toe"]["min_mc"]
    assert e["travel_mm"] == d["total_toe"]["min_mvfo"]["travel_mm"] and e["samples"] == 8
    assert 0.0 <= e["value"] <= 1.0 and len(e["ci"]) == 2
    assert (e["retried_samples"], e["failed_samples"]) == (0, 0)  # tolerance-sized: none
    assert "roll_deg" in d["roll_steer"]["min_mc"]


def test_axle_summary_names_retried_and_failed_samples(capsys):
    from macpherson.cli.tables import print_axle_reliability

    mc = {"samples": 6, "value": 0.5, "ci": [0.1, 0.9], "failed_samples": 1}
    entry = {
        "band_deg": 0.3,
        "min_mvfo": {"value": 0.8, "travel_mm": -80.0},
        "whole_travel_linear": {"value": 0.8, "samples": 100},
        "importance_mvfo": {"left.tie_rod_length": 1.0},
    }
    out = {"travel_mm": [-80.0], "roll_deg": [0.0], "mode": "compliant", "anti_roll_bar": True}
    out |= {"side_correlation": 0.0, "methods": ["mc", "mvfo"]}
    print_axle_reliability(out | {"total_toe": entry | {"min_mc": mc | {"retried_samples": 3}}})
    assert (
        "(3 retried by continuation from the nominal design, 1 of them did not assemble even "
        "so: outside)" in capsys.readouterr().out
    )
    print_axle_reliability(out | {"total_toe": entry | {"min_mc": mc}})
    assert "(1 did not assemble)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "msg"),
    [
        (["--axle", "--method", "sorm"], "--axle: --method sorm is not available at axle level"),
        (["--axle", "--relative"], "--axle: --relative applies to a corner only"),
        (["macpherson", "--axle"], "--axle and a suspension (macpherson) exclude each other"),
        (["--no-arb"], "--no-arb needs --axle"),
        (["--side-correlation", "0.2"], "--side-correlation needs --axle"),
        (["--roll=0:1:1"], "--roll needs --axle"),
        (["--axle", "--side-correlation", "1"], r"side_correlation = 1.0 must be a number in"),
        (["--axle", "--only", "nope"], "--only: no variable 'nope'"),
    ],
)
def test_reliability_axle_errors(argv, msg, capsys):
    assert main(["reliability", "--travel=0:10:10", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and msg in err[0]


@pytest.mark.parametrize(
    ("argv", "msg"),
    [
        (["--no-arb"], "--no-arb needs --axle"),
        (["--axle", "--side-correlation", "2"], "side_correlation = 2.0 must be a number in"),
    ],
)
def test_study_axle_options_are_checked_first(argv, msg, capsys, tmp_path):
    out = tmp_path / "s"
    assert main(["study", "--travel=0:10:10", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and msg in err[0]
    assert not out.exists()
