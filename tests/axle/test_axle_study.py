"""The axle section of the study: both modes, the axle's Table 4, the JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from macpherson.axle.description import load_axle
from macpherson.axle.reliability import axle_travel_reliability
from macpherson.axle.study import MODES, axle_summary, axle_table, run_axle_study
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables

TRAVEL = np.array([-0.02, 0.0, 0.02])
ROLL = np.radians([-2.0, 0.0, 2.0])


@pytest.fixture(scope="module")
def study():
    spec = load_axle()
    atol = select_axle_variables(
        load_axle_tolerances(spec), only=("tie_rod_length", "cyl_D_conical_clearance")
    )
    return run_axle_study(spec, atol, TRAVEL, roll=ROLL)


def test_axle_study_runs_both_modes_as_the_reliability(study):
    for mode in MODES:
        ref = axle_travel_reliability(study.spec, study.tolerances, TRAVEL, mode=mode, roll=ROLL)[1]
        for name, t in ref.items():
            assert np.array_equal(study.reliability[mode][name].reliability, t.reliability)
    assert np.array_equal(study.travel, TRAVEL)
    assert study.sweep("compliant", "roll").event == "roll"


def test_axle_table_and_summary(study):
    head, rows = axle_table(study)
    assert head[:3] == ["axle characteristic", "band", "R initial (compliant)"]
    assert [r[0] for r in rows] == ["total_toe", "cross_camber", "cross_caster", "roll_steer"]
    t = study.reliability["kinematic"]["total_toe"]
    assert rows[0][1] == "+-0.3 deg"
    assert rows[0][4] == f"{t.min_value:.4f}" and rows[0][5] == f"{t.min_travel * 1e3:+.0f} mm"
    assert rows[3][3].endswith(" deg")  # roll steer: where, as a roll angle
    d = json.loads(json.dumps(axle_summary(study)))
    assert d["travel_mm"] == [-20.0, 0.0, 20.0] and d["anti_roll_bar"] is True
    c = d["compliant"]
    assert set(c["curves"]) >= {"total_toe_deg", "cross_camber_deg", "left.toe_deg"}
    assert c["roll_deg"] == pytest.approx([-2.0, 0.0, 2.0])
    assert c["roll_steer"]["band_deg_per_deg"] == 0.005
    assert c["total_toe"]["min_mvfo"]["value"] == pytest.approx(
        study.reliability["compliant"]["total_toe"].min_value
    )
    assert "roll_deg" in c["roll_steer"]["min_mvfo"] and "travel_mm" in c["total_toe"]["min_mvfo"]
