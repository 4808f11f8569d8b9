"""The study's statistics: the initial design's Monte Carlo samples and their histograms in
the report (issue 16)."""

from __future__ import annotations

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis.study import StudyOptions, run_study
from macpherson.output.report import ARTEFACTS

from ..conftest import URDF_DIR


@pytest.fixture(scope="module")
def study(small_study):
    return small_study("study_stats", mc_samples=120, whole_samples=0, workers=1)


@pytest.mark.slow
def test_initial_samples_are_those_of_the_check(study):
    res, _ = study
    s = res.initial_samples
    assert s is not None and s.n_samples == 120
    for name, ests in res.initial_mc.items():
        tr = res.initial[name]
        assert any(abs(p - tr.min_travel) < 1e-9 for p in s.positions), name
        for j, e in enumerate(ests):
            assert e.travel == pytest.approx(s.positions[j])
            y = s.values(name, j)
            lo, up = s.limits[name][0][j], s.limits[name][1][j]
            inside = int(np.count_nonzero((y > lo) & (y < up)))
            assert inside / s.n_samples == pytest.approx(e.reliability), (name, j)


@pytest.mark.slow
def test_histogram_figure_written_and_embedded(study):
    _, out = study
    assert "fig_histograms.png" in ARTEFACTS
    png = out / "fig_histograms.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "![histograms](fig_histograms.png)" in (out / "report.md").read_text()
    assert 'alt="fig_histograms.png"' in (out / "report.html").read_text()


@pytest.mark.slow
def test_study_json_ppm_and_cpk_per_design(study):
    import json

    res, out = study
    d = json.loads((out / "study.json").read_text())
    designs = [(d[n]["quality"], res.initial[n], res.initial_samples) for n in res.initial]
    for key, o in res.optima.items():
        designs += [(d[f"optimum_{key}"]["quality"][n], o.mvfo[n], o.samples) for n in o.mvfo]
    assert len(designs) == 3 * len(res.initial)
    for q, tr, s in designs:
        i = tr.min_index
        assert q["travel_mm"] == pytest.approx(tr.min_travel * 1e3)
        assert q["first_order"]["ppm"] == pytest.approx(float(tr.ppm[i]))
        assert q["first_order"]["cpk"] == pytest.approx(float(tr.cpk[i]))
        j = int(np.argmin(np.abs(np.asarray(s.positions) - tr.min_travel)))
        y = s.values(tr.name, j)
        y = y[np.isfinite(y)]
        lo, up = s.limits[tr.name][0][j], s.limits[tr.name][1][j]
        cpk = min(up - y.mean(), y.mean() - lo) / (3 * y.std(ddof=1))
        assert q["sampled"]["cpk"] == pytest.approx(cpk, rel=1e-9)
        lo_ci, hi_ci = q["sampled"]["cpk_ci"]
        assert lo_ci < q["sampled"]["cpk"] < hi_ci
        outside = np.count_nonzero(~((s.values(tr.name, j) > lo) & (s.values(tr.name, j) < up)))
        assert q["sampled"]["ppm"] == pytest.approx(1e6 * outside / s.n_samples)


def test_sobol_samples_refused_when_negative():
    from macpherson.exceptions import ModelError

    with pytest.raises(ModelError, match=r"sobol_samples = -1: must be a whole number >= 0"):
        run_study(
            URDF_DIR / "macpherson.urdf",
            URDF_DIR / "macpherson.tolerances.toml",
            options=StudyOptions(sobol_samples=-1, progress=False),
        )


@pytest.mark.slow
def test_study_sobol_beside_mvfo_shares(tmp_path):
    import json

    from macpherson.cli.main import main

    out = tmp_path / "study"
    rc = main(
        [
            "study",
            str(URDF_DIR / "macpherson.urdf"),
            "--travel=-80:90:85",
            "--samples",
            "60",
            "--whole-samples",
            "0",
            "--sobol-samples",
            "256",
            "--workers",
            "1",
            "--no-viewer",
            "--quiet",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    d = json.loads((out / "study.json").read_text())
    md = (out / "report.md").read_text()
    assert "## Sobol indices at the worst position" in md
    assert "<h2>Sobol indices at the worst position</h2>" in (out / "report.html").read_text()
    for name in ("toe", "camber"):
        so, share = d[name]["sobol"], d[name]["importance_mvfo"]
        assert so["travel_mm"] == pytest.approx(d[name]["min_mvfo"]["travel_mm"])
        assert so["base_samples"] == 256 and set(so["first"]) == set(share)
        top = max(share, key=share.get)
        # nearly linear strut: the same dominant variable, its first-order index near its MVFO
        # share (256 base samples: a few hundredths of sampling error, the wiring is checked
        # here; tests/analysis/test_statistics.py checks the match at 1,024 samples)
        assert max(so["total"], key=so["total"].get) == top
        assert so["first"][top] == pytest.approx(share[top], abs=0.15)
        lo, hi = so["total_ci"][top]
        assert lo <= so["total"][top] <= hi


def test_correlated_allocation_uses_the_correlation(tmp_path, capsys):
    """A correlated file: the allocation problem's first-order std at the file's tolerances
    is the MVFO one with the correlation (a^T D R D a) at every position, not the
    independent one; the study no longer warns that the optimization ignores it."""
    from macpherson.analysis import reliability as ra
    from macpherson.analysis.study import allocation_problem, allocation_warnings
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep

    text = (URDF_DIR / "macpherson.tolerances.toml").read_text()
    path = tmp_path / "correlated.tolerances.toml"
    path.write_text(
        text + '\n[[correlation.group]]\nname = "same fixture"\n'
        'variables = ["lower_arm_Fx", "lower_arm_Fy", "tie_rod_length"]\nrho = 0.6\n'
        '\n[[correlation.pair]]\nvariables = ["lower_arm_Fz", "tie_rod_length"]\nrho = -0.4\n'
    )
    spec = mp.load_spec(URDF_DIR / "macpherson.urdf")
    tol = load_tolerances(path, spec)
    travel = np.arange(-80, 91, 34) * 1e-3
    sens = sensitivity_sweep(build_sensitivity_model(spec, tol), tol, travel)
    opts = StudyOptions(travel=travel, progress=False)
    problem = allocation_problem(sens, opts)
    assert problem.correlation is not None
    mvfo = ra.mvfo_over_travel(sens)
    t0 = problem.tolerances
    for r, name in enumerate(problem.response_names):
        np.testing.assert_allclose(problem.response_std(t0)[r], mvfo[name].std, rtol=1e-10)
        np.testing.assert_allclose(
            problem.reliability(t0)[r], mvfo[name].reliability, rtol=1e-10, atol=1e-14
        )
    independent = np.sqrt(problem.variance_coefficients @ t0**2)  # the diagonal of Q only
    assert np.max(np.abs(independent / problem.response_std(t0) - 1)) > 0.05
    assert allocation_warnings(tol) == []


def test_sobol_refused_at_once_for_a_correlated_file(tmp_path):
    from macpherson.exceptions import ModelError

    tol = tmp_path / "correlated.tolerances.toml"
    tol.write_text(
        (URDF_DIR / "macpherson.tolerances.toml").read_text()
        + '\n[[correlation.group]]\nname = "same fixture"\n'
        'variables = ["lower_arm_Fx", "lower_arm_Fy"]\nrho = 0.5\n'
    )
    with pytest.raises(ModelError, match=r"correlated.tolerances.toml: \[correlation\] with "):
        run_study(
            URDF_DIR / "macpherson.urdf",
            tol,
            options=StudyOptions(sobol_samples=8, progress=False),
        )


def test_study_monte_carlo_checks_use_the_design(monkeypatch):
    """StudyOptions(mc_design, mc_replicates) reach every Monte Carlo check as one
    SamplingOptions (with the study's seed, samples and executor); a bad design is refused
    before anything is computed."""
    from macpherson.analysis import reliability as ra
    from macpherson.exceptions import ModelError

    seen = []
    real = ra.monte_carlo_at

    def spy(*a, options=None, **kw):
        seen.append(options)
        return real(*a, options=options, **kw)

    monkeypatch.setattr(ra, "monte_carlo_at", spy)
    opts = StudyOptions(
        travel=np.arange(-80, 91, 85) * 1e-3,
        mc_samples=32,
        whole_samples=0,
        workers=1,
        progress=False,
        mc_design="lhs",
        mc_replicates=4,
    )
    res = run_study(
        URDF_DIR / "macpherson.urdf", URDF_DIR / "macpherson.tolerances.toml", options=opts
    )
    assert len(seen) == 3  # the initial design and both optima
    assert all(o.design == "lhs" and o.replicates == 4 and o.n_samples == 32 for o in seen)
    assert [o.seed for o in seen] == [0, 10, 11]
    e = res.initial_mc["toe"][0]
    assert e.details["design"] == "lhs" and e.details["per_replicate"] == 8
    with pytest.raises(ModelError, match="design = 'halton': must be one of random, lhs, sobol"):
        run_study(
            URDF_DIR / "macpherson.urdf",
            URDF_DIR / "macpherson.tolerances.toml",
            options=StudyOptions(mc_design="halton", progress=False),
        )


def test_allocation_honours_each_variables_own_sigma(tmp_path):
    """A variable with its own ``cpk`` and one truncated normal: the allocation problem's MVFO
    reliability, at the file's tolerances and at half of them, is the one computed by hand
    from the gradients (sigma = T / (3 cpk); a normal truncated at +-3 sigma has
    ``truncnorm(-3, 3).std()`` sigma) and the travel's MVFO (it used 3 for every variable)."""
    from scipy.special import ndtr
    from scipy.stats import truncnorm

    from macpherson.analysis import reliability as ra
    from macpherson.analysis.study import allocation_problem, allocation_warnings
    from macpherson.description.tolerances import load_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep

    text = (URDF_DIR / "macpherson.tolerances.toml").read_text()
    tie = (
        'element = "H:B"            # ball closure H, the tie-rod side: moves H along the rod T->H'
    )
    assert tie in text and "nominal = 342.3\ntolerance = 0.5\n" in text
    text = text.replace(tie, tie + "\ncpk = 1.5").replace(
        "nominal = 342.3\ntolerance = 0.5\n",
        'nominal = 342.3\ntolerance = 0.5\ndistribution = "truncated_normal"\n',
    )
    path = tmp_path / "own_cpk.tolerances.toml"
    path.write_text(text)
    spec = mp.load_spec(URDF_DIR / "macpherson.urdf")
    tol = load_tolerances(path, spec)
    assert tol.variable("tie_rod_length").cpk == 1.5
    travel = np.arange(-80, 91, 34) * 1e-3
    sens = sensitivity_sweep(build_sensitivity_model(spec, tol), tol, travel)
    problem = allocation_problem(sens, StudyOptions(travel=travel, progress=False))
    shrink = {"tie_rod_length": 1.0 / (3.0 * 1.5), "lower_arm_Fy": truncnorm(-3, 3).std() / 3}
    per_var = np.array([shrink.get(v.name, 1.0 / 3.0) * v.factor for v in tol.variables])
    comp_var = [c.variable for c in tol.components]
    for scale in (1.0, 0.5):
        t = scale * problem.tolerances
        std_c = (t * per_var)[comp_var]  # sigma of every component [SI], by hand
        mvfo = ra.mvfo_over_travel(sens, tolerances=t)
        for r, name in enumerate(problem.response_names):
            sigma_y = np.sqrt(((sens.gradient[name] * std_c) ** 2).sum(axis=-1))
            band = tol.limit(name).band
            by_hand = 1.0 - 2.0 * ndtr(-band / sigma_y)
            np.testing.assert_allclose(problem.response_std(t)[r], sigma_y, rtol=1e-12)
            np.testing.assert_allclose(problem.reliability(t)[r], by_hand, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(
                problem.reliability(t)[r], mvfo[name].reliability, rtol=1e-12, atol=1e-15
            )
    assert allocation_warnings(tol) == []
    bounded = tmp_path / "bounded.tolerances.toml"
    bounded.write_text(text.replace('"truncated_normal"\n', '"truncated_normal"\nlow = 341.9\n'))
    (warning,) = allocation_warnings(load_tolerances(bounded, spec))
    assert "'lower_arm_Fy': truncated_normal with its own low/high" in warning
