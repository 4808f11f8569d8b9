"""The study end to end on a coarse grid: every artefact, constraints at every position,
errors for bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from macpherson.analysis.study import allocation_problem
from macpherson.cli.main import main
from macpherson.output.report import ARTEFACTS

from ..conftest import URDF_DIR


@pytest.fixture(scope="module")
def study(small_study):
    return small_study("study", mc_samples=200, whole_samples=8, workers=2)


@pytest.mark.slow
def test_every_artefact_written(study):
    _, out = study
    for name in ARTEFACTS:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and 'href="viewer.html"' in html
    assert "http://" not in html.split("<body>")[1] and "https://" not in html
    d = json.loads((out / "study.json").read_text())
    assert d["optimum_min_cost"]["success"] and "history" in d["optimum_paper"]


@pytest.mark.slow
def test_min_cost_optimum_meets_every_position(study):
    res, _ = study
    o = res.optima["min_cost"]
    assert o.allocation.success
    for tr in o.mvfo.values():
        assert np.all(tr.reliability >= res.options.target - 1e-9)
    prob = allocation_problem(res.sensitivity, res.options)
    assert np.all(prob.reliability(o.allocation.T_opt) >= res.options.target - 1e-9)


@pytest.mark.slow
def test_paper_formulation_respects_cap(study):
    res, _ = study
    a = res.optima["paper"].allocation
    assert a.cost_optimal <= a.cost_cap * (1 + 1e-9)
    assert a.cost_cap == pytest.approx(a.cost_initial * 690 / 775.34)
    assert a.history[-1].objective <= a.history[0].objective


@pytest.mark.slow
def test_kinematic_pattern_matches_paper(study):
    """The tolerances the paper tightened (tie rod, lower-arm y, conical clearance) are the
    ones ours tighten too (not tuned: a consequence of the sensitivities)."""
    res, _ = study
    t = dict(zip(res.tolerances.names, res.optima["min_cost"].allocation.T_opt, strict=True))
    for name in ("tie_rod_length", "lower_arm_Fy", "cyl_D_conical_clearance"):
        assert t[name] < 0.5
    for name in ("lower_arm_Fx", "lower_arm_Fz"):
        assert t[name] > 0.5


def _quick_study(tmp_path, *extra: str) -> list[str]:
    """``macpherson study`` arguments of a quick run (three positions, 20 samples, no whole-
    assembly check, no viewer, quiet) into ``tmp_path / "s"``, with ``extra``."""
    return [
        "study",
        *extra,
        "--travel=-80:90:85",
        "--samples",
        "20",
        "--whole-samples",
        "0",
        "--no-viewer",
        "--quiet",
        "--out",
        str(tmp_path / "s"),
    ]


def test_infeasible_target_message(capsys, tmp_path):
    """With the conical clearance of D held at 0.5 deg, camber cannot reach 0.997."""
    text = (URDF_DIR / "macpherson.tolerances.toml").read_text()
    text = text.replace(
        'unit = "deg"\nnominal = 0.0\ntolerance = 0.5',
        'unit = "deg"\nnominal = 0.0\ntolerance = 0.5\ntolerance_min = 0.5',
    )
    assert "tolerance_min = 0.5" in text
    tol = tmp_path / "t.toml"
    tol.write_text(text)
    args = _quick_study(tmp_path, str(URDF_DIR / "macpherson.urdf"), "--tolerances", str(tol))
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "error" in err and "camber" in err and "cannot" in err


def test_bad_tolerance_file(capsys, tmp_path):
    bad = tmp_path / "t.toml"
    bad.write_text('[[variable]]\nname = "L"\n')
    out = str(tmp_path / "s")  # not tmp_path: it holds t.toml (a report folder is replaced whole)
    assert main(["study", "--tolerances", str(bad), "--quiet", "--out", out]) == 2
    assert "t.toml, variable 'L': missing field 'kind'" in capsys.readouterr().err


def test_study_bad_scheduler_message(capsys, tmp_path, monkeypatch):
    """The scheduler is checked before any computation (not after the whole study)."""
    import macpherson.analysis.study as study

    def computed(*args, **kwargs):
        raise AssertionError("the study computed before checking its scheduler")

    monkeypatch.setattr(study, "sweep", computed)
    monkeypatch.setattr(study, "_study", computed, raising=False)
    args = _quick_study(tmp_path, "--scheduler", "tcp://127.0.0.1:9")
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "cannot reach a Dask scheduler at tcp://127.0.0.1:9 (Connection refused)" in err
    assert len(err.strip().splitlines()) == 1
