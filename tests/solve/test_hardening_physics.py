"""Issue 12, items 4, 5 and 8: batch folder variants get the closure check, variant names
with control characters are refused, travel beyond the mechanism's reach carries warnings,
and a Monte Carlo sample that does not assemble is retried, then counted, not fatal."""

from __future__ import annotations

import csv
import json
import logging
import re
import shutil
from dataclasses import replace

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import batch
from macpherson.analysis import monte_carlo as mcm
from macpherson.analysis import reliability as ra
from macpherson.cli.main import main
from macpherson.description.tolerances import load_tolerances, read_tolerance_data
from macpherson.exceptions import AssemblyError, ConvergenceError, ModelError, SuspensionError
from macpherson.execution.parallel import chunk_seeds
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import DesignMap, PositionModel, random_vector
from macpherson.solve.physical_checks import check_sweep

from ..conftest import URDF_DIR

URDF = URDF_DIR / "macpherson.urdf"
TOL = URDF_DIR / "macpherson.tolerances.toml"
GRID = mp.travel_grid("-80:90:34")
H_AP = '<sus:ball_constraint_p_AP value="0.1266 -0.0523 0.1765"/>'


def _variant(folder, stem: str, text: str) -> None:
    (folder / f"{stem}.urdf").write_text(text)
    shutil.copy(TOL, folder / f"{stem}.tolerances.toml")


# ---------------------------------------------------------------------------------------
# item 4: batch


def test_batch_folder_open_loop_is_an_error_row(tmp_path):
    text = URDF.read_text()
    assert text.count(H_AP) == 1
    _variant(tmp_path, "a_good", text)
    # tie-rod ball joint H on the knuckle 200 mm higher: the loop is open by 200 mm
    _variant(tmp_path, "b_open", text.replace(H_AP, H_AP.replace("0.1765", "0.3765")))
    _variant(tmp_path, "c_good", text)
    res = batch.run_batch(tmp_path, batch.BatchOptions(travel=GRID, workers=1))
    rows = {v.name: v for v in res.variants}
    assert rows["a_good"].error is None and rows["c_good"].error is None
    err = rows["b_open"].error
    assert err is not None and "loop closure 'H' is open by 200.000 mm" in err
    assert not rows["b_open"].mvfo and not rows["b_open"].design
    assert rows["a_good"].mvfo == rows["c_good"].mvfo and rows["a_good"].mvfo
    head, table = res.table()
    assert table[1][head.index("error")].startswith("AssemblyError: ")
    assert table[0][head.index("warnings")] == ""


def test_batch_csv_override_opening_a_closure_still_runs(tmp_path):
    """CSV overrides may move one side of a closure: no closure check there (as before)."""
    table = tmp_path / "v.csv"
    table.write_text("variant,H:A.z\nhigh_h,186.5\n")
    res = batch.run_batch(table, batch.BatchOptions(travel=GRID, workers=1))
    assert res.variants[0].error is None
    assert batch.load_variants(table)[0].require_closed is False


@pytest.mark.parametrize("name", ["evil\x1b[31m", "tab\there", "nl\nx", "bidi\u202ex"])
def test_batch_csv_variant_name_with_control_characters_is_refused(tmp_path, name):
    table = tmp_path / "v.csv"
    with table.open("w", newline="") as f:
        csv.writer(f).writerows([["variant", "B.x"], [name, "-30"]])
    with pytest.raises(ModelError, match=r"row 2: variant name .* non-printable") as exc:
        batch.load_variants(table)
    assert str(exc.value).isprintable()
    assert f"U+{ord(next(c for c in name if not c.isprintable())):04X}" in str(exc.value)


def test_batch_folder_variant_name_with_control_characters_is_refused(tmp_path, capsys):
    _variant(tmp_path, "ok", URDF.read_text())
    _variant(tmp_path, "bad\x07bell", URDF.read_text())
    with pytest.raises(ModelError, match=r"variant name 'bad\\x07bell' .* U\+0007"):
        batch.load_variants(tmp_path)
    assert main(["batch", str(tmp_path), "--travel=-80:90:34", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "non-printable" in err and "\x07" not in err


def test_batch_variant_objects_with_control_characters_are_refused(strut_spec):
    v = batch.Variant("x\x1by", strut_spec, read_tolerance_data(TOL), str(TOL), "api")
    with pytest.raises(ModelError, match=r"api: variant name 'x\\x1by' contains .* U\+001B"):
        batch.run_batch([v], batch.BatchOptions(travel=GRID, workers=1))


# ---------------------------------------------------------------------------------------
# item 5: physical checks over the travel


def test_sweep_beyond_reach_warns_at_first_bad_position(tmp_path, capsys):
    out = tmp_path / "s.json"
    # the strut without its bump and rebound stops (with them, +250 mm is out of reach: the
    # jounce bumper is solid and Newton refuses, tests/description/test_bundled_stops.py)
    bare = tmp_path / "bare.urdf"
    text = re.sub(r"<sus:bump_stop .*?</sus:bump_stop>", "", URDF.read_text(), flags=re.S)
    bare.write_text(text)
    assert main(["sweep", str(bare), "--travel=-350:350:50", "--json", str(out)]) == 0
    w = json.loads(out.read_text())["warnings"]
    err = capsys.readouterr().err
    assert w and all(f"macpherson sweep: warning: {x}" in err for x in w)
    text = "\n".join(w)
    # bump: the spring seats pass each other from +150 mm; rebound: the wheel lifts off from
    # -200 mm; the damper stroke (D_slide limit +-200 mm) from -250 and +200 mm
    assert "spring 'spring' length -6.0 mm at or below zero" in text
    assert "from travel +150.0 mm" in text
    assert "wheel load -851.3 N below zero" in text and "from travel -200.0 mm" in text
    assert "joint 'D_slide' at +229.3 mm beyond its limit [-200.0, +200.0] mm" in text
    assert "joint 'D_slide' at -212.8 mm beyond its limit" in text
    assert "wheel rate -5.01 N/mm below zero" in text and "from travel +100.0 mm" in text


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
@pytest.mark.parametrize("stem", ["macpherson", "double_wishbone"])
def test_default_travel_has_no_warnings(tmp_path, mode, stem):
    out = tmp_path / "s.json"
    argv = ["sweep", str(URDF_DIR / f"{stem}.urdf"), "--json", str(out)]
    assert main(argv + (["--kinematic"] if mode == "kinematic" else [])) == 0
    assert json.loads(out.read_text())["warnings"] == []


def _strut_text(**subs: str) -> str:
    text = URDF.read_text()
    for old, new in subs.items():
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def test_solid_length_and_joint_limits_from_the_urdf(tmp_path):
    """The spring's solid length and a joint limit read from the file: the first position
    beyond each is named with the value."""
    path = tmp_path / "s.urdf"
    path.write_text(
        _strut_text(
            **{
                'free_length="0.31"': 'free_length="0.31" solid_length="0.1"',
                '<limit lower="-0.2" upper="0.2"': '<limit lower="-0.06" upper="0.07"',
            }
        )
    )
    sm = mp.build_model(mp.load_spec(path))
    res = mp.sweep(sm, mp.travel_grid("-80:90:10"))
    text = "\n".join(res.warnings)
    assert len(res.warnings) == 3, text
    # the length along the design seat axis: a little below the seat distance that the
    # spring force gives (the strut tilts with the travel)
    m = re.search(
        r"spring 'spring' length (\S+) mm below its solid length 100.0 mm from travel "
        r"\+50.0 mm",
        text,
    )
    i = int(np.flatnonzero(np.isclose(res.travel, 0.05))[0])
    distance = 0.31 - res.values["spring_force"][i] / 21670
    assert m and 0.99 * distance * 1e3 < float(m.group(1)) <= distance * 1e3 + 0.05
    assert "beyond its limit [-60.0, +70.0] mm from travel -80.0 mm" in text
    assert "beyond its limit [-60.0, +70.0] mm from travel +70.0 mm" in text


def test_design_position_outside_a_limit_is_refused(tmp_path):
    path = tmp_path / "s.urdf"
    path.write_text(_strut_text(**{'free_length="0.31"': 'free_length="0.31" solid_length="0.2"'}))
    sm = mp.build_model(mp.load_spec(path))
    with pytest.raises(ModelError, match=r"s.urdf, sus:coil_spring 'spring': length 145.\d mm"):
        mp.sweep(sm, [0.0])
    assert main(["sweep", str(path)]) == 2
    path.write_text(_strut_text(**{'<limit lower="-0.2"': '<limit lower="0.01"'}))
    with pytest.raises(ModelError, match=r"joint 'D_slide': \+0.\d mm at the design .* \[\+10.0"):
        mp.sweep(mp.build_model(mp.load_spec(path)), [0.0])


@pytest.mark.parametrize(
    "attrs, match",
    [
        ('free_length="0.31" solid_length="0.31"', r"solid_length = 0.31 must be in \[0, free"),
        ('free_length="0.31" solid_length="-1"', r"solid_length = -1.0 must be in"),
    ],
)
def test_bad_solid_length_is_a_file_error(tmp_path, attrs, match):
    path = tmp_path / "s.urdf"
    path.write_text(_strut_text(**{'free_length="0.31"': attrs}))
    with pytest.raises(mp.FormatError, match=match):
        mp.load_spec(path)


def test_dead_point_is_a_change_of_sign_of_the_equilibrium_matrix(strut_sweeps):
    """Positions whose KKT determinant has the other sign from the design's (here the last
    two, flipped through a monkeypatched determinant) are named from the first; the true
    signs of a normal sweep give nothing."""
    res = strut_sweeps["compliant"]
    sm = mp.build_model(mp.load_spec(URDF))
    i0 = int(np.argmin(np.abs(res.travel)))
    kw = dict(design_q=res.q[i0], design_lam=res.lam[i0], design_rate=res.design["wheel_rate"])
    assert check_sweep(sm, res.travel, res.q, res.lam, res.values["wheel_rate"], **kw) == ()
    import macpherson.solve.physical_checks as pc

    real = pc._kkt_signs
    flip = res.travel >= res.travel[-2] - 1e-12  # the last two positions

    def fake(sm_, sd, q, lam, z, rates):
        s = real(sm_, sd, q, lam, z, rates)
        s[1:][flip] *= -1.0  # row 0: the design
        return s

    pc._kkt_signs = fake
    try:
        w = check_sweep(sm, res.travel, res.q, res.lam, res.values["wheel_rate"], **kw)
    finally:
        pc._kkt_signs = real
    assert len(w) == 1 and "dead point" in w[0]
    assert w[0].endswith(f"from travel {res.travel[-2] * 1e3:+.1f} mm")


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_kkt_signs_equal_the_one_by_one_determinants(strut_spec, mode):
    """The batched signs against numpy's determinant of the matrix assembled position by
    position from :func:`macpherson.solve.equilibrium.evaluate` (the unbatched kernel)."""
    import macpherson.solve.physical_checks as pc
    from macpherson.solve.equilibrium import evaluate, wheel_centre_height

    sm = mp.build_model(strut_spec, mode=mode)
    res = mp.sweep(sm, mp.travel_grid("-80:90:17"))
    sd = sm.create_data()
    z = wheel_centre_height(sm, sd, sm.q0) + res.travel
    a, m = sm.active, sm.n_constraints
    want = []
    for i in range(res.travel.size):
        ev = evaluate(sm, sd, res.q[i], res.lam[i], z[i])
        kkt = np.block(
            [[ev.tangent[np.ix_(a, a)], ev.phi_q[:, a].T], [ev.phi_q[:, a], np.zeros((m, m))]]
        )
        want.append(np.sign(np.linalg.det(kkt)))
    got = pc._kkt_signs(sm, sd, res.q, res.lam, z, None)
    assert got.tolist() == want and set(want) == {want[0]}


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_newton_det_signs_equal_the_assembled_ones(strut_spec, mode):
    """The signs of det KKT the sweep's dead-point check takes from the Newton's LU factors
    (``NewtonResult.det_sign``: U's diagonal and the row interchanges) equal numpy's at the
    same matrices (:func:`macpherson.solve.physical_checks._kkt_signs`), also for a matrix whose
    sign is flipped by swapping two of its rows."""
    from scipy.linalg import lapack

    import macpherson.solve.physical_checks as pc
    from macpherson.solve.equilibrium import wheel_centre_height
    from macpherson.solve.newton import det_signs, newton

    sm = mp.build_model(strut_spec, mode=mode)
    res = mp.sweep(sm, mp.travel_grid("-80:90:17"))
    sd = sm.create_data()
    z = wheel_centre_height(sm, sd, sm.q0) + res.travel
    sol = newton(sm, sd.data, res.q, res.lam, z, res.travel)  # converged: factorized there
    want = pc._kkt_signs(sm, sd, res.q, res.lam, z, None)
    assert sol.det_sign.tolist() == want.tolist()
    m = np.random.default_rng(0).standard_normal((6, 6))
    f = [lapack.dgetrf(x)[:2] for x in (m, m[[1, 0, 2, 3, 4, 5]])]
    got = det_signs([x[0] for x in f], [x[1] for x in f])
    assert got.tolist() == [np.sign(np.linalg.det(m)), -np.sign(np.linalg.det(m))]


# ---------------------------------------------------------------------------------------
# item 8: Monte Carlo samples that do not assemble


@pytest.fixture(scope="module")
def mc_problem(strut_spec):
    tol = load_tolerances(TOL, strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    sens = sensitivity_sweep(sm, tol, GRID)
    tr = ra.mvfo_over_travel(sens)
    idx = [0, 3]
    limits = {n: (tr[n].nominal[idx] - tr[n].band, tr[n].nominal[idx] + tr[n].band) for n in tr}
    guesses = [(sens.sweep.q[i], sens.sweep.lam[i]) for i in idx]
    return sm, tol, [float(GRID[i]) for i in idx], limits, guesses


MC = dict(n_samples=60, chunk=20, seed=3, workers=1)


def _u(sm, tol, n_samples, chunk, seed):
    rv = random_vector(tol, None, DesignMap.build(sm, tol))
    return np.concatenate(
        [
            rv.to_u(rv.sample(n, np.random.default_rng(s)))
            for s, n in chunk_seeds(seed, n_samples, chunk)
        ]
    )


def _fail_when(monkeypatch, sm, tol, bad, *, continuation_helps: bool):
    """Make the solve fail for designs whose first standardized variable is beyond 1.2
    (and, unless ``continuation_helps``, also when started by continuation)."""
    rv = random_vector(tol, None, DesignMap.build(sm, tol))
    real_solve = PositionModel.solve

    def too_far(x):
        return abs(rv.to_u(np.asarray(x)[None, :])[0, 0]) > bad

    def batch_fails(self, xs):
        raise ConvergenceError("batched Newton failed", travel=self.travel, iterations=30)

    def solve(self, x, *, start=None):
        if too_far(x) and (start is None or not continuation_helps):
            raise ConvergenceError("Newton did not converge", travel=self.travel, iterations=30)
        return real_solve(self, x, start=start)

    monkeypatch.setattr(PositionModel, "values_batch", batch_fails)
    monkeypatch.setattr(PositionModel, "solve", solve)


def test_failing_samples_are_counted_and_logged(monkeypatch, mc_problem, caplog):
    sm, tol, pos, limits, guesses = mc_problem
    ref = ra.monte_carlo_at(URDF, TOL, pos, limits, guesses=guesses, **MC)
    u = _u(sm, tol, 60, 20, 3)
    bad = np.abs(u[:, 0]) > 1.2
    assert 3 <= bad.sum() <= 30
    _fail_when(monkeypatch, sm, tol, 1.2, continuation_helps=False)
    with caplog.at_level(logging.WARNING, logger="macpherson"):
        got = ra.monte_carlo_at(URDF, TOL, pos, limits, guesses=guesses, **MC)
    for name in limits:
        for j, e in enumerate(got[name]):
            e_ref = ref[name][j]
            assert e.failed_samples == int(bad.sum()) and e_ref.failed_samples == 0
            assert e.n_samples == 60 and e.reliability < e_ref.reliability
    first = int(np.flatnonzero(bad)[0])
    top = np.argsort(-np.abs(u[first]))[:3]
    big = ", ".join(f"{tol.components[k].name} {u[first, k]:+.2f}" for k in top)
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == bad.sum() * len(pos)  # one line per sample and position
    expect = (
        f"Monte Carlo sample {first} (chunk {first // 20}, SeedSequence entropy 3 spawn_key "
        f"({first // 20},)) does not assemble at travel {pos[0] * 1e3:+.1f} mm"
    )
    line = next(x for x in lines if x.startswith(expect))
    assert line.endswith(
        f"largest standardized variables: {big}; counted as outside the specification"
    )


def _scaled_tolerances(tmp_path, factor: float):
    text = re.sub(
        r"^tolerance = ([0-9.eE+-]+)",
        lambda m: f"tolerance = {float(m.group(1)) * factor:g}",
        TOL.read_text(),
        flags=re.M,
    )
    text = text.replace('suspension = "macpherson.urdf"', f'suspension = "{URDF.as_posix()}"')
    path = tmp_path / "wide.tolerances.toml"
    path.write_text(text)
    return path


@pytest.mark.slow
def test_tolerances_so_wide_that_a_sample_does_not_assemble(tmp_path, strut_spec, caplog):
    """Twenty times the paper's tolerances: sample 106 of seed 0 does not reach +90 mm even by
    continuation. The run finishes, counts it, logs it; local processes give the same."""
    path = _scaled_tolerances(tmp_path, 20.0)
    tol = load_tolerances(path, strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    sens = sensitivity_sweep(sm, tol, GRID)
    tr = ra.mvfo_over_travel(sens)
    idx = [0, 5]
    limits = {n: (tr[n].nominal[idx] - tr[n].band, tr[n].nominal[idx] + tr[n].band) for n in tr}
    kw = dict(guesses=[(sens.sweep.q[i], sens.sweep.lam[i]) for i in idx], n_samples=200, chunk=50)
    pos = [float(GRID[i]) for i in idx]
    with caplog.at_level(logging.WARNING, logger="macpherson"):
        got = ra.monte_carlo_at(URDF, path, pos, limits, workers=1, **kw)
    assert [e.failed_samples for e in got["toe"]] == [0, 1]
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 1
    assert lines[0].startswith(
        "Monte Carlo sample 106 (chunk 2, SeedSequence entropy 0 spawn_key (2,)) does not "
        "assemble at travel +90.0 mm"
    )
    par = ra.monte_carlo_at(URDF, path, pos, limits, workers=2, executor="processes", **kw)
    for name in got:
        for a, b in zip(got[name], par[name], strict=True):
            assert (a.reliability, a.failed_samples) == (b.reliability, b.failed_samples)
    with pytest.raises(AssemblyError, match=r"sample 106 .* not the nominal design"):
        ra.monte_carlo_at(URDF, path, pos, limits, workers=1, strict=True, **kw)


def test_failing_samples_exact_reliability(monkeypatch, mc_problem):
    """The failed samples, and only they, turn from inside to outside: compare with the
    per-sample values of the unpatched model."""
    sm, tol, pos, limits, guesses = mc_problem
    u = _u(sm, tol, 60, 20, 3)
    bad = np.abs(u[:, 0]) > 1.2
    rv = random_vector(tol, None, DesignMap.build(sm, tol))
    x = rv.to_x(u)
    pm = PositionModel(sm, tol, pos[1], q_guess=guesses[1][0], lam_guess=guesses[1][1])
    toe = pm.values_batch(x)["toe"]
    lo, up = limits["toe"][0][1], limits["toe"][1][1]
    inside = (toe > lo) & (toe < up)
    _fail_when(monkeypatch, sm, tol, 1.2, continuation_helps=False)
    got = ra.monte_carlo_at(URDF, TOL, pos, limits, guesses=guesses, **MC)
    assert got["toe"][1].reliability == pytest.approx(np.sum(inside & ~bad) / 60, abs=1e-15)
    assert got["toe"][1].failed_samples == bad.sum()


def test_continuation_rescues_a_sample(monkeypatch, mc_problem):
    """Samples that fail from the nominal predictor but solve by continuation give the same
    estimates as an undisturbed run, with no failed sample."""
    sm, tol, pos, limits, guesses = mc_problem
    ref = ra.monte_carlo_at(URDF, TOL, pos, limits, guesses=guesses, **MC)
    _fail_when(monkeypatch, sm, tol, 1.2, continuation_helps=True)
    got = ra.monte_carlo_at(URDF, TOL, pos, limits, guesses=guesses, **MC)
    for name in limits:
        for a, b in zip(got[name], ref[name], strict=True):
            assert a.failed_samples == 0 and a.reliability == b.reliability
            assert a.details["std"] == pytest.approx(b.details["std"], rel=1e-9)


def test_strict_stops_at_the_sample(monkeypatch, mc_problem):
    sm, tol, pos, limits, guesses = mc_problem
    _fail_when(monkeypatch, sm, tol, 1.2, continuation_helps=False)
    with pytest.raises(AssemblyError, match=r"Monte Carlo sample \d+ .* not the nominal design"):
        ra.monte_carlo_at(URDF, TOL, pos, limits, guesses=guesses, strict=True, **MC)


def test_whole_travel_failures_are_counted(monkeypatch, mc_problem, caplog):
    sm, tol, _, _, _ = mc_problem
    grid = mp.travel_grid("-80:90:85")
    sens = sensitivity_sweep(sm, tol, grid)
    tr = ra.mvfo_over_travel(sens)
    limits = {"toe": (tr["toe"].nominal - 1.0, tr["toe"].nominal + 1.0)}  # always inside
    u = _u(sm, tol, 12, 4, 7)
    bad = np.abs(u[:, 0]) > 1.0
    assert 1 <= bad.sum() <= 10
    rv = random_vector(tol, None, DesignMap.build(sm, tol))
    real_sweep = mcm.sweep

    def sweep(sm_, travel, *, q_start=None, rates=None, **kw):
        x_kin = q_start[DesignMap.build(sm_, tol).kin_idx_q]
        if abs(x_kin[0] / rv.std[0]) > 1.0:
            raise ConvergenceError("Newton did not converge", travel=0.03, iterations=30)
        return real_sweep(sm_, travel, q_start=q_start, rates=rates, **kw)

    monkeypatch.setattr(mcm, "sweep", sweep)
    with caplog.at_level(logging.WARNING, logger="macpherson"):
        got = ra.whole_travel_monte_carlo(
            URDF, TOL, grid, limits, n_samples=12, chunk=4, seed=7, workers=1
        )
    assert got["toe"].failed_samples == bad.sum()
    assert got["toe"].reliability == pytest.approx(1.0 - bad.sum() / 12)
    assert sum("at travel +30.0 mm" in r.getMessage() for r in caplog.records) == bad.sum()


def test_reliability_cli_reports_failed_samples(monkeypatch, mc_problem, tmp_path, capsys):
    sm, tol, *_ = mc_problem
    _fail_when(monkeypatch, sm, tol, 1.2, continuation_helps=False)
    out = tmp_path / "r.json"
    argv = ["reliability", "--method", "mc", "--travel=-80:90:34", "--samples", "40"]
    argv += ["--whole-samples", "4", "--workers", "1", "--no-progress", "--json", str(out)]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    u = _u(sm, tol, 40, 250, 0)
    n_bad = int(np.sum(np.abs(u[:, 0]) > 1.2))
    assert n_bad > 0
    assert d["toe"]["min_mc"]["failed_samples"] == n_bad
    assert d["toe"]["reliability_mc"]["failed_samples"] == [n_bad] * len(
        d["nonlinear_positions_mm"]
    )
    assert d["toe"]["whole_travel_mc"]["failed_samples"] == 0
    assert "samples did not assemble" in capsys.readouterr().out
    assert main(argv + ["--strict"]) == 2
    err = capsys.readouterr().err
    assert "a Monte Carlo sample, not the nominal design" in err
    assert len(err.strip().splitlines()) == 1


class _Stop(SuspensionError):
    """Stops the study at its first Monte Carlo run (a package error: exit 2, one line)."""


def test_study_strict_reaches_every_monte_carlo_run(monkeypatch, capsys):
    """``macpherson study --strict`` hands ``strict`` to its Monte Carlo runs (stopped at the
    first run: the rest of the study is not needed here)."""
    seen = []

    def mc(*args, options=None, **kw):
        seen.append(options.strict)
        raise _Stop

    monkeypatch.setattr(ra, "monte_carlo_at", mc)
    for flag in ([], ["--strict"]):
        assert main(["study", "--travel=-80:90:85", "--quiet", "--no-viewer", *flag]) == 2
    assert seen == [False, True]


def test_report_lists_warnings_and_failed_samples():
    from types import SimpleNamespace

    from macpherson.output.summary import findings as _findings
    from macpherson.output.summary import report_warnings as _warnings

    sw = SimpleNamespace(warnings=("wheel load -1.0 N below zero from travel -200.0 mm",))
    e = ra.PointEstimate("toe", "mc", -0.08, 0.9, (0.8, 0.95), 100, failed_samples=3)
    w = ra.PointEstimate("toe", "mc-whole-travel", float("nan"), 0.9, (0.8, 0.95), 50)
    r = SimpleNamespace(
        sweeps={"compliant": sw, "kinematic": SimpleNamespace(warnings=())},
        initial_mc={"toe": [e]},
        initial_whole={"toe": replace(w, failed_samples=2)},
        optima={"min_cost": SimpleNamespace(mc={"toe": [replace(e, failed_samples=0)]})},
    )
    assert _warnings(r) == [
        "compliant sweep: wheel load -1.0 N below zero from travel -200.0 mm",
        "initial design, toe: 3 of 100 Monte Carlo samples at -80 mm did not assemble "
        "(counted as outside the specification)",
        "initial design, toe: 2 of 50 whole-travel sweeps did not assemble (counted as "
        "outside the specification)",
    ]
    r.initial = {}
    assert _findings(r)[0] == "Warning: " + _warnings(r)[0] + "."
