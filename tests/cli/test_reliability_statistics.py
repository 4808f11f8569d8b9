"""``macpherson reliability``: variable selection, ppm/Cpk, Sobol indices and sample export on
the command line, checked against the Python API on the same inputs (same seed)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import quality
from macpherson.analysis import reliability as ra
from macpherson.analysis.global_sensitivity import sobol_at
from macpherson.cli.main import main
from macpherson.description.tolerances import load_tolerances
from macpherson.output import figures, report
from macpherson.sensitivity.direct import build_sensitivity_model
from macpherson.sensitivity.perturbed import PositionModel

TRAVEL = "--travel=-80:90:85"
GRID = mp.travel_grid("-80:90:85")
ARM = ["tie_rod_length", "lower_arm_Fx", "lower_arm_Fy", "lower_arm_Fz"]


@pytest.fixture(scope="module")
def strut():
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    return spec, load_tolerances(mp.bundled("macpherson.tolerances.toml"), spec)


def _run(tmp_path, *argv: str) -> dict:
    js = tmp_path / "r.json"
    args = ["reliability", TRAVEL, "--no-progress", "--workers", "1", "--json", str(js), *argv]
    assert main(args) == 0
    return json.loads(js.read_text())


def _error(capsys, *argv: str) -> str:
    try:
        status = main(["reliability", TRAVEL, "--no-progress", *argv])
    except SystemExit as exc:  # argparse: a bad option value
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err  # one line
    return err


# --- item 1: --only / --exclude ------------------------------------------------------------


def test_only_restricts_the_mvfo_to_the_named_variables(tmp_path, strut):
    spec, tol = strut
    d = _run(tmp_path, "--only", ",".join(ARM))
    assert d["variables"] == ARM
    ref = ra.travel_reliability(spec, tol.select(ARM), GRID)
    full = ra.travel_reliability(spec, tol, GRID)
    for name in ("toe", "camber", "caster"):
        assert set(d[name]["importance_mvfo"]) == set(ARM)
        np.testing.assert_allclose(d[name]["reliability_mvfo"], ref[name].reliability, rtol=1e-12)
        assert "paper_min" not in d[name]  # the paper varies every tolerance
    assert not np.allclose(ref["toe"].reliability, full["toe"].reliability, atol=1e-3)


def test_exclude_holds_the_named_variables_at_nominal(tmp_path, strut):
    spec, tol = strut
    d = _run(tmp_path, "--exclude", "cyl_D_conical_clearance,tie_rod_length")
    keep = [n for n in tol.names if n not in ("cyl_D_conical_clearance", "tie_rod_length")]
    assert d["variables"] == keep
    ref = ra.travel_reliability(
        spec, tol.exclude(["cyl_D_conical_clearance", "tie_rod_length"]), GRID
    )
    np.testing.assert_allclose(d["toe"]["reliability_mvfo"], ref["toe"].reliability, rtol=1e-12)


def test_the_selection_reaches_the_monte_carlo_workers(tmp_path, strut):
    spec, tol = strut
    d = _run(
        tmp_path,
        "--only",
        "tie_rod_length",
        "--method",
        "mc",
        "--samples",
        "60",
        "--whole-samples",
        "4",
    )
    sel = tol.select(["tie_rod_length"])
    tr = ra.travel_reliability(spec, sel, GRID)
    pos = [p * 1e-3 for p in d["nonlinear_positions_mm"]]
    lim = {n: v for n, v in ra.band_limits(tr, pos).items() if n in ("toe", "camber", "caster")}
    ref = ra.monte_carlo_at(spec, sel, pos, lim, n_samples=60, seed=0, workers=1)
    full = ra.monte_carlo_at(spec, tol, pos, lim, n_samples=60, seed=0, workers=1)
    assert d["toe"]["reliability_mc"]["value"] == [e.reliability for e in ref["toe"]]
    assert [e.details["std"] for e in ref["toe"]] != [e.details["std"] for e in full["toe"]]


def test_unknown_only_name_is_one_line_with_the_nearest(capsys):
    err = _error(capsys, "--only", "tie_rod_lenght")
    assert "--only: no variable 'tie_rod_lenght' (did you mean 'tie_rod_length'?)" in err


def test_unknown_exclude_name_and_empty_selection(capsys):
    assert "--exclude: no variable 'bush_X'" in _error(capsys, "--exclude", "bush_X")
    assert "not allowed with argument --only" in _error(
        capsys, "--only", "tie_rod_length", "--exclude", "lower_arm_Fx"
    )
    assert "leaves no variable" in _error(
        capsys,
        "--exclude",
        ",".join(
            load_tolerances(
                mp.bundled("macpherson.tolerances.toml"),
                mp.load_spec(mp.bundled("macpherson.urdf")),
            ).names
        ),
    )
    assert "comma list" in _error(capsys, "--only", "tie_rod_length,,x")


# --- item 2: ppm and Cpk ----------------------------------------------------------------


@pytest.fixture(scope="module")
def all_methods(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("all")
    js = tmp / "r.json"
    argv = ["reliability", TRAVEL, "--no-progress", "--workers", "1", "--json", str(js)]
    assert main([*argv, "--method", "all", "--samples", "80", "--whole-samples", "4"]) == 0
    return json.loads(js.read_text())


def test_mvfo_ppm_and_cpk_over_the_travel(all_methods, strut):
    spec, tol = strut
    tr = ra.travel_reliability(spec, tol, GRID)
    for name in ("toe", "camber", "caster"):
        d, t = all_methods[name], tr[name]
        np.testing.assert_allclose(d["ppm_mvfo"], t.ppm, rtol=1e-12)
        np.testing.assert_allclose(d["cpk_mvfo"], t.cpk, rtol=1e-12)
        # ppm is 1e6 (1 - R) of the same estimate (from the tails: exact far out too)
        np.testing.assert_allclose(
            d["ppm_mvfo"], 1e6 * (1 - np.array(d["reliability_mvfo"])), rtol=1e-6, atol=1e-6
        )
        m = d["min_mvfo"]
        assert m["ppm"] == pytest.approx(max(t.ppm), rel=1e-12)
        assert m["cpk"] == pytest.approx(t.cpk[t.min_index], rel=1e-12)
    # toe's worst position: first-order normal, Cpk = beta / 3
    assert all_methods["toe"]["min_mvfo"]["cpk"] < 1.0


def test_every_estimate_carries_ppm_and_its_interval(all_methods):
    for name in ("toe", "camber", "caster"):
        d = all_methods[name]
        for key in ("form", "sorm", "is", "mc"):
            r, m = d[f"reliability_{key}"], d[f"min_{key}"]
            assert r["ppm"] == pytest.approx([1e6 * (1 - v) for v in r["value"]], rel=1e-12)
            assert m["ppm"] == pytest.approx(1e6 * (1 - m["value"]), rel=1e-12)
            if key in ("is", "mc"):
                for (lo, hi), (plo, phi) in zip(r["ci"], r["ppm_ci"], strict=True):
                    assert (plo, phi) == pytest.approx((1e6 * (1 - hi), 1e6 * (1 - lo)))
                    assert plo <= 1e6 * (1 - hi) + 1e-6 and phi >= 0
                assert m["ppm_ci"][0] <= m["ppm"] <= m["ppm_ci"][1]
            else:
                assert "ppm_ci" not in r
        for key in ("whole_travel_mc", "whole_travel_linear"):
            w = d[key]
            assert w["ppm"] == pytest.approx(1e6 * (1 - w["value"]), rel=1e-12)
            assert w["ppm_ci"] == pytest.approx([1e6 * (1 - w["ci"][1]), 1e6 * (1 - w["ci"][0])])


def test_importance_sampling_is_the_python_api(all_methods, strut):
    spec, tol = strut
    sm = build_sensitivity_model(spec, tol)
    tr = ra.travel_reliability(spec, tol, GRID)
    pos = [p * 1e-3 for p in all_methods["nonlinear_positions_mm"]]
    lim = ra.band_limits(tr, pos)
    for j, p in enumerate(pos):
        pm = PositionModel(sm, tol, p)
        e = ra.importance_sampling_at(pm, "toe", lim["toe"][0][j], lim["toe"][1][j], n_samples=80)
        d = all_methods["toe"]["reliability_is"]
        assert d["value"][j] == pytest.approx(e.reliability, rel=1e-9)
        assert d["ppm"][j] == pytest.approx(e.ppm, rel=1e-6)


def test_the_text_table_has_a_ppm_column(capsys, strut):
    assert main(["reliability", TRAVEL, "--no-progress"]) == 0
    out = capsys.readouterr().out
    head = next(line for line in out.splitlines() if line.startswith("characteristic"))
    assert head.split()[:6] == ["characteristic", "method", "travel", "[mm]", "R", "ppm"]
    toe = next(line for line in out.splitlines() if line.startswith("toe ") and "MVFO" in line)
    worst = ra.travel_reliability(*strut, GRID)["toe"].ppm.max()
    assert toe.split()[4] == f"{worst:.0f}"


# --- item 3: --method sobol ----------------------------------------------------------------


def test_sobol_indices_are_the_python_api_at_the_worst_position(tmp_path, strut):
    spec, tol = strut
    d = _run(tmp_path, "--method", "sobol", "--samples", "64", "--seed", "3")
    assert d["methods"] == ["mvfo", "sobol"]
    sm = build_sensitivity_model(spec, tol)
    tr = ra.travel_reliability(spec, tol, GRID)
    for name in ("toe", "camber", "caster"):
        s = d[name]
        assert s["sobol"]["travel_mm"] == d[name]["min_mvfo"]["travel_mm"]
        assert s["sobol"]["evaluations"] == (len(tol.variables) + 2) * 64
        ref = sobol_at(PositionModel(sm, tol, tr[name].min_travel), [name], n=64, seed=3)[name]
        assert list(s["sobol_first"]) == tol.names == list(s["sobol_total"])
        for k in tol.names:
            assert s["sobol_first"][k] == pytest.approx(ref.first[k], rel=1e-6, abs=1e-9)
            assert s["sobol_total"][k] == pytest.approx(ref.total[k], rel=1e-6, abs=1e-9)
            assert s["sobol_ci"]["first"][k] == pytest.approx(ref.first_ci[k], abs=1e-9)
            assert s["sobol_ci"]["total"][k] == pytest.approx(ref.total_ci[k], abs=1e-9)
        assert s["sobol_ci"]["confidence"] == 0.95


def test_sobol_matches_the_mvfo_shares_on_the_nearly_linear_strut(tmp_path, capsys):
    d = _run(tmp_path, "--method", "sobol", "--samples", "1024", "--only", ",".join(ARM))
    out = capsys.readouterr().out
    assert "toe: Sobol indices at -80 mm (1024 base samples, 6144 solves" in out
    for name in ("toe", "camber", "caster"):
        assert set(d[name]["sobol_first"]) == set(ARM)
        for k in ARM:
            share = d[name]["importance_mvfo"][k]
            assert d[name]["sobol_first"][k] == pytest.approx(share, abs=0.1)  # Saltelli: noisy
            assert d[name]["sobol_total"][k] == pytest.approx(share, abs=0.06)  # Jansen


@pytest.mark.parametrize("executor", ["processes", "dask"])
def test_sobol_honours_workers_and_does_not_depend_on_them(tmp_path, executor, monkeypatch):
    """``--method sobol --workers 2`` runs its chunks on two local processes (or, with
    MACPHERSON's executor forced to dask, a LocalCluster) and gives the indices of one
    worker to 1e-12 absolute (the same chunks)."""
    from macpherson.analysis import global_sensitivity as gs

    argv = ("--method", "sobol", "--samples", "32", "--only", ",".join(ARM))
    one = _run(tmp_path, *argv)
    used = []
    real = gs.run_chunks

    def spy(*a, **kw):
        used.append(kw["workers"])
        return real(*a, **{**kw, "executor": executor})

    monkeypatch.setattr(gs, "run_chunks", spy)
    js = tmp_path / "two.json"
    args = ["reliability", TRAVEL, "--no-progress", "--workers", "2", "--json", str(js), *argv]
    assert main(args) == 0
    two = json.loads(js.read_text())
    assert used and set(used) == {2}
    for name in ("toe", "camber", "caster"):
        for key in ("sobol_first", "sobol_total"):
            for k in ARM:
                # indices in [0, 1]: 1e-12 absolute (a Dask worker re-solves the nominal
                # equilibrium from the sweep's: ~1e-13 apart; local processes: identical)
                assert two[name][key][k] == pytest.approx(one[name][key][k], rel=0, abs=1e-12)


@pytest.mark.parametrize("design", ["lhs", "sobol"])
def test_mc_design_on_the_command_line_is_the_python_api(tmp_path, strut, design):
    """``--design lhs|sobol --replicates R``: the JSON names the design and the interval
    (Student over the replicates) and equals monte_carlo_at with the same options."""
    spec, tol = strut
    d = _run(
        tmp_path,
        *("--method", "mc", "--samples", "64", "--whole-samples", "16"),
        *("--design", design, "--replicates", "4", "--seed", "5"),
    )
    m = d["toe"]["reliability_mc"]
    assert m["design"] == design and m["replicates"] == 4 and m["per_replicate"] == 16
    assert m["ci_method"].startswith("student-t over replicates")
    assert d["toe"]["whole_travel_mc"]["design"] == design
    tr = ra.travel_reliability(spec, tol, GRID)
    pos = [p * 1e-3 for p in d["nonlinear_positions_mm"]]
    lim = ra.band_limits({"toe": tr["toe"]}, pos)
    ref = ra.monte_carlo_at(
        spec, tol, pos, lim, n_samples=64, seed=5, design=design, replicates=4, workers=1
    )["toe"]
    assert m["value"] == pytest.approx([e.reliability for e in ref], abs=1e-12)
    np.testing.assert_allclose(m["ci"], [list(e.ci) for e in ref], atol=1e-12)
    assert np.isfinite(m["mean_deg"]).all()
    # the Bissell interval assumes independent samples: none for a design
    assert all(c == [None, None] for c in d["toe"]["cpk_mc_ci"])


def test_mc_design_errors_are_one_line(capsys):
    err = _error(capsys, "--method", "mc", "--design", "lhs", "--replicates", "1")
    assert "--replicates 1: an lhs design needs at least 2" in err
    err = _error(capsys, "--method", "mc", "--design", "sobol", "--samples", "8")
    assert "--design sobol: 8 samples for --replicates 16: needs at least one sample" in err
    err = _error(capsys, "--method", "mc", "--design", "halton")
    assert "invalid choice: 'halton'" in err


def test_sobol_is_not_part_of_all(all_methods, capsys):
    assert "sobol" not in all_methods["methods"]
    assert "sobol_first" not in all_methods["toe"]
    with pytest.raises(SystemExit):
        main(["reliability", "--help"])
    helptext = " ".join(capsys.readouterr().out.split())
    assert "sobol is left out of all" in helptext


# --- item 4: --samples-out, sampled Cpk ------------------------------------------------------


def _mc_reference(d, spec, tol, n):
    tr = ra.travel_reliability(spec, tol, GRID)
    pos = [p * 1e-3 for p in d["nonlinear_positions_mm"]]
    return ra.monte_carlo_at(
        spec,
        tol,
        pos,
        ra.band_limits(tr, pos),
        n_samples=n,
        seed=0,
        workers=1,
        return_samples=True,
    )


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_samples_out_writes_the_monte_carlo_samples(tmp_path, strut, suffix):
    spec, tol = strut
    f = tmp_path / f"samples{suffix}"
    d = _run(
        tmp_path,
        "--method",
        "mc",
        "--samples",
        "40",
        "--whole-samples",
        "3",
        "--samples-out",
        str(f),
    )
    _, samples = _mc_reference(d, spec, tol, 40)
    ref = quality.sample_columns(samples)
    if suffix == ".csv":
        with f.open(newline="") as fh:
            rows = list(csv.reader(fh))
        got = {h: np.array([float(r[i]) for r in rows[1:]]) for i, h in enumerate(rows[0])}
    else:
        pq = pytest.importorskip("pyarrow.parquet")
        got = {k: np.asarray(v) for k, v in pq.read_table(f).to_pydict().items()}
    assert list(got) == list(ref)
    assert "toe@-80.0mm [deg]" in got and "tie_rod_length [mm]" in got
    # the CSV keeps 10 significant digits; the outputs agree to the solver's precision (the
    # command starts Newton from the sweep's equilibria)
    for k, v in ref.items():
        np.testing.assert_allclose(got[k], v, rtol=1e-9, atol=1e-15, err_msg=k)


def test_samples_out_with_a_selection_has_only_its_inputs(tmp_path):
    f = tmp_path / "s.csv"
    _run(
        tmp_path,
        "--method",
        "mc",
        "--samples",
        "10",
        "--whole-samples",
        "2",
        "--only",
        ",".join(ARM),
        "--samples-out",
        str(f),
    )
    head = f.read_text().splitlines()[0].split(",")
    assert [h for h in head if h.endswith("[mm]") and "@" not in h] == [f"{a} [mm]" for a in ARM]
    assert len(f.read_text().splitlines()) == 11


def test_sampled_cpk_is_the_quality_module(tmp_path, strut):
    spec, tol = strut
    d = _run(tmp_path, "--method", "mc", "--samples", "60", "--whole-samples", "3")
    est, samples = _mc_reference(d, spec, tol, 60)
    cap = quality.sampled_capability(samples)
    for name in ("toe", "camber", "caster"):
        rows = cap[name]
        assert d[name]["cpk_mc"] == pytest.approx([r.cpk for r in rows], rel=1e-12)
        np.testing.assert_allclose(
            d[name]["cpk_mc_ci"],
            [[r.capability.cpk_low, r.capability.cpk_high] for r in rows],
            rtol=1e-12,
        )
        for (lo, hi), c in zip(d[name]["cpk_mc_ci"], d[name]["cpk_mc"], strict=True):
            assert lo < c < hi
        j = d[name]["reliability_mc"]["travel_mm"].index(d[name]["min_mc"]["travel_mm"])
        assert d[name]["min_mc"]["cpk"] == d[name]["cpk_mc"][j]
        assert d[name]["reliability_mc"]["ppm"] == pytest.approx([e.ppm for e in est[name]])


def test_samples_out_needs_monte_carlo_and_a_known_suffix(tmp_path, capsys):
    f = tmp_path / "s.csv"
    err = _error(capsys, "--method", "form", "--samples-out", str(f))
    assert f"--samples-out {f}: the samples are Monte Carlo's; use --method mc or all" in err
    assert "must end in .csv or .parquet (not '.txt')" in _error(
        capsys, "--method", "mc", "--samples-out", str(tmp_path / "s.txt")
    )
    assert "--samples-out" in _error(capsys, "--method", "mc", "--samples-out", str(tmp_path))
    assert not f.exists() and list(tmp_path.iterdir()) == []


def test_samples_out_is_a_registered_output(capsys):
    from macpherson.cli.main import build_parser

    args = build_parser().parse_args(["reliability", "--samples-out", "x.csv"])
    assert ("samples_out", "--samples-out", "file") in args.output_args


# --- item 5: the study report in ppm ----------------------------------------------------


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    from macpherson.analysis.study import StudyOptions, run_study

    opts = StudyOptions(travel=GRID, mc_samples=60, whole_samples=3, workers=1, progress=False)
    res = run_study(
        mp.bundled("macpherson.urdf"), mp.bundled("macpherson.tolerances.toml"), options=opts
    )
    out = tmp_path_factory.mktemp("report") / "rep"
    report.write_report(res, out, viewer=False)
    return res, out


def test_reliability_figure_is_ppm_on_a_log_axis_with_the_target(small_study, monkeypatch):
    res, _ = small_study
    figs = []
    monkeypatch.setattr(figures, "png_bytes", lambda fig: figs.append(fig) or b"")
    figures.fig_reliability(res)
    axes = figs[0].axes
    assert [ax.get_yscale() for ax in axes] == ["log"] * len(res.initial)
    for ax, name in zip(axes, res.initial, strict=True):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        target = next(v for k, v in lines.items() if k.startswith("target"))
        assert target.get_ydata()[0] == pytest.approx(1e6 * (1 - res.options.target))
        initial = lines["initial (MVFO)"].get_ydata()
        np.testing.assert_allclose(
            initial,
            np.maximum(1e6 * (1 - res.initial[name].reliability), figures.PPM_FLOOR),
            rtol=1e-6,
        )


def test_report_has_the_ppm_and_cpk_table(small_study):
    res, out = small_study
    md = (out / "report.md").read_text()
    assert "## ppm and Cpk at the worst position" in md
    html = (out / "report.html").read_text()
    assert "<h2>ppm and Cpk at the worst position</h2>" in html
    rows = [ln for ln in md.splitlines() if ln.startswith("| toe | initial |")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    tr = res.initial["toe"]
    assert cells[2] == f"{tr.min_travel * 1e3:+.0f}"
    assert float(cells[4]) == pytest.approx(1e6 * (1 - tr.min_value), abs=0.5)
    assert float(cells[5]) == pytest.approx(tr.cpk[tr.min_index], abs=5e-4)
    mc = next(e for e in res.initial_mc["toe"] if abs(e.travel - tr.min_travel) < 1e-9)
    assert cells[6].startswith(f"{mc.ppm:.0f} [")
    assert "Sobol" not in md.split("## ppm and Cpk")[1].split("##")[0]
