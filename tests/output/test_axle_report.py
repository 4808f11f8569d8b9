"""The study report's axle section (``write_report(..., axle=...)``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from macpherson.axle.description import load_axle
from macpherson.axle.study import run_axle_study
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables
from macpherson.output.axle_report import AXLE_FIGURE, AXLE_JSON, AXLE_TITLE
from macpherson.output.report import ARTEFACTS, write_report

URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"


@pytest.mark.slow
def test_report_with_and_without_the_axle_section(coarse_strut_study, tmp_path, monkeypatch):
    from macpherson.output import report

    monkeypatch.setattr(report, "figures", lambda r: {})  # the corner's figures: not here
    spec = load_axle()
    atol = select_axle_variables(load_axle_tolerances(spec), only=("tie_rod_length",))
    axle = run_axle_study(spec, atol, np.array([-0.02, 0.0, 0.02]), roll=np.radians([0.0, 2.0]))
    plain, with_axle = tmp_path / "plain", tmp_path / "axle"
    write_report(coarse_strut_study, plain, viewer=False)
    write_report(coarse_strut_study, with_axle, viewer=False, axle=axle)
    names = {p.name for p in with_axle.iterdir()}
    assert names == {p.name for p in plain.iterdir()} | {AXLE_FIGURE, AXLE_JSON}
    assert {p.name for p in plain.iterdir()} <= set(ARTEFACTS)
    # the corner's files are the same with and without the axle section
    for name in ("study.json", "sweep.csv", "reliability.csv", "tolerances.csv"):
        assert (plain / name).read_bytes() == (with_axle / name).read_bytes()
    md = (with_axle / "report.md").read_text()
    assert f"## {AXLE_TITLE}" in md and md.index(AXLE_TITLE) < md.index("## Figures")
    assert AXLE_TITLE not in (plain / "report.md").read_text()
    assert AXLE_TITLE in (with_axle / "report.html").read_text()
    d = json.loads((with_axle / AXLE_JSON).read_text())
    assert d["compliant"]["total_toe"]["band_deg"] == pytest.approx(0.3)
    assert (with_axle / AXLE_FIGURE).read_bytes()[:4] == b"\x89PNG"
