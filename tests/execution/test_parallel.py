"""The execution layer: the same estimate for a seed whatever the executor (serial, local
processes, a Dask LocalCluster), a killed worker costs only its chunks, interrupted runs
report the completed chunks, the model is built once per worker, the batch command, errors.

Tests that fork local processes come before those that start the Dask cluster (a process
with the cluster's threads is not forked while it runs them).
"""

from __future__ import annotations

import csv
import functools
import os
import shutil
import signal
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import batch
from macpherson.analysis import monte_carlo as mcm
from macpherson.analysis import reliability as ra
from macpherson.cli.main import main
from macpherson.description.tolerances import load_tolerances, read_tolerance_data
from macpherson.exceptions import ExecutionError, ModelError
from macpherson.execution import parallel as par
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep

from ..conftest import URDF_DIR

URDF = URDF_DIR / "macpherson.urdf"
TOL = URDF_DIR / "macpherson.tolerances.toml"
GRID = mp.travel_grid("-80:90:34")
MC = dict(n_samples=96, chunk=24, seed=5)  # 4 chunks
_REAL_MC_CHUNK = mcm._mc_chunk


@pytest.fixture(scope="module")
def problem(strut_spec):
    """Positions (the toe and camber MVFO minima and the design) and absolute limits."""
    tol = load_tolerances(TOL, strut_spec)
    sens = sensitivity_sweep(build_sensitivity_model(strut_spec, tol), tol, GRID)
    tr = ra.mvfo_over_travel(sens)
    idx = [0, 2]
    limits = {
        n: (tr[n].nominal[idx] - tr[n].band, tr[n].nominal[idx] + tr[n].band)
        for n in ("toe", "camber")
    }
    guesses = [(sens.sweep.q[i], sens.sweep.lam[i]) for i in idx]
    return [float(GRID[i]) for i in idx], limits, guesses, tr


def _mc(problem, **kw):
    pos, limits, guesses, _ = problem
    return ra.monte_carlo_at(URDF, TOL, pos, limits, guesses=guesses, **{**MC, **kw})


def _same(a: dict, b: dict) -> None:
    """Bit-identical Monte Carlo estimates."""
    assert a.keys() == b.keys()
    for name in a:
        for x, y in zip(a[name], b[name], strict=True):
            assert (x.reliability, x.ci, x.n_samples, x.details) == (
                y.reliability,
                y.ci,
                y.n_samples,
                y.details,
            )


# ---------------------------------------------------------------------------------------
# Chunk functions run by the workers (module level: picklable by reference)


def _ctx_init(tag: str) -> dict:
    return {"pid": os.getpid(), "id": uuid.uuid4().hex, "tag": tag}


def _ctx_chunk(ctx: dict, i: int) -> tuple:
    time.sleep(0.005)
    return i, ctx["pid"], ctx["id"], ctx["tag"]


def _empty_init() -> None:
    return None


def _square(_ctx, i: int) -> int:
    return i * i


def _killer(ctx, seed, n, names, tolerances, *, marker: str, kill: int):
    """``monte_carlo._mc_chunk``, but the first attempt of chunk ``kill`` kills its own worker."""
    if seed.spawn_key == (kill,):
        if not os.path.exists(marker):
            Path(marker).write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        Path(marker + ".rerun").write_text(str(os.getpid()))
    return _REAL_MC_CHUNK(ctx, seed, n, names, tolerances)


def _suicide(_ctx, i: int) -> int:
    os.kill(os.getpid(), signal.SIGKILL)
    return i


def _interrupting(_ctx, i: int, at: int, pid: int) -> int:
    """Chunk ``at`` sends Ctrl-C to the process that runs the pool."""
    if i == at:
        os.kill(pid, signal.SIGINT)
    time.sleep(0.05)
    return i * i


# ---------------------------------------------------------------------------------------
# Local executors


def test_serial_and_processes_identical(problem):
    """Same seed, same estimate: serial, 2 local processes, 1-chunk-per-worker layouts."""
    a = _mc(problem, workers=1)
    b = _mc(problem, workers=2)
    c = _mc(problem, executor="processes", workers=3)
    _same(a, b)
    _same(a, c)
    assert a["toe"][0].n_samples == MC["n_samples"]
    d = _mc(problem, workers=2, seed=6)
    assert d["toe"][0].details != a["toe"][0].details


def test_run_chunks_order_and_account():
    res = par.run_chunks(
        _square, [(i,) for i in range(7)], initializer=_empty_init, workers=2, executor="processes"
    )
    assert res == [i * i for i in range(7)] and isinstance(res, list)
    assert res.complete and not res.interrupted and res.indices == tuple(range(7))
    assert res.executor == "processes" and res.workers == 2
    assert par.run_chunks(_square, [], initializer=_empty_init) == []


def test_context_built_once_per_local_worker():
    res = par.run_chunks(
        _ctx_chunk,
        [(i,) for i in range(40)],
        initializer=_ctx_init,
        initargs=("local",),
        workers=2,
        executor="processes",
    )
    assert [r[0] for r in res] == list(range(40))
    ids = {}
    for _, pid, cid, tag in res:
        ids.setdefault(pid, set()).add(cid)
        assert tag == "local"
    assert all(len(v) == 1 for v in ids.values())  # one context per worker process


def test_killed_local_worker_costs_only_its_chunks(problem, tmp_path, monkeypatch):
    """Chunk 2 kills its worker process on its first attempt: the pool is rebuilt, the
    unfinished chunks resubmitted; the sample count and the estimate are exact."""
    ref = _mc(problem, workers=1)
    marker = str(tmp_path / "killed")
    monkeypatch.setattr(mcm, "_mc_chunk", functools.partial(_killer, marker=marker, kill=2))
    got = _mc(problem, workers=2, executor="processes")
    assert os.path.exists(marker) and os.path.exists(marker + ".rerun")
    _same(ref, got)
    assert got["camber"][1].n_samples == MC["n_samples"]


def test_local_worker_deaths_beyond_retries_fail_cleanly():
    t = time.perf_counter()
    with pytest.raises(ExecutionError, match=r"died 2 times \(max_retries = 1\); 3 of 3"):
        par.run_chunks(
            _suicide,
            [(i,) for i in range(3)],
            initializer=_empty_init,
            workers=2,
            executor="processes",
            max_retries=1,
        )
    assert time.perf_counter() - t < 20  # no hang


def test_interrupted_serial_monte_carlo_reports_completed_chunks(problem, monkeypatch):
    ref = _mc(problem, workers=1, n_samples=48)  # the first two chunks of the full run

    def stop_at_third(ctx, seed, n, names, tolerances):
        if seed.spawn_key == (2,):
            raise KeyboardInterrupt
        return _REAL_MC_CHUNK(ctx, seed, n, names, tolerances)

    monkeypatch.setattr(mcm, "_mc_chunk", stop_at_third)
    with pytest.raises(KeyboardInterrupt):
        _mc(problem, workers=1)
    part = _mc(problem, workers=1, on_interrupt="partial")
    for name in ref:
        for p, r in zip(part[name], ref[name], strict=True):
            assert p.n_samples == 48 and p.details["partial"] is True
            assert p.details["chunks"] == (2, 4)
            assert (p.reliability, p.ci) == (r.reliability, r.ci)
            assert p.ci[0] <= p.reliability <= p.ci[1]


_LARGE_RESULTS = """
import os, signal, sys
import numpy as np
from macpherson.execution import parallel as par

def init():
    return None

def chunk(_ctx, i, pid):
    if i == 6:
        os.kill(pid, signal.SIGINT)
    return np.full(4_000_000, float(i))  # 32 MB: sent in many pipe writes

try:
    par.run_chunks(chunk, [(i, os.getpid()) for i in range(400)], initializer=init,
                   workers=2, executor="processes", start_method="fork")
except KeyboardInterrupt:
    print("interrupted", file=sys.stderr)
    sys.exit(130)
"""


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork start method")
def test_interrupt_while_workers_send_large_results_exits():
    """Workers killed in the middle of sending a result leave part of a message in the result
    pipe: the process still exits (it used to hang in the interpreter's exit, joining the
    pool's manager thread that waited for the rest of the message)."""
    import subprocess
    import sys

    for _ in range(3):
        p = subprocess.run(
            [sys.executable, "-c", _LARGE_RESULTS], capture_output=True, text=True, timeout=120
        )
        assert p.returncode == 130, p.stderr
        assert p.stderr.strip().splitlines()[-1] == "interrupted", p.stderr


def test_interrupted_local_processes_return_completed_chunks_in_order():
    chunks = [(i, 5, os.getpid()) for i in range(12)]
    res = par.run_chunks(
        _interrupting,
        chunks,
        initializer=_empty_init,
        workers=2,
        executor="processes",
        on_interrupt="partial",
    )
    assert res.interrupted and not res.complete and 0 < len(res) < 12
    assert list(res.indices) == sorted(res.indices)
    assert list(res) == [i * i for i in res.indices]


def test_error_paths(problem, monkeypatch):
    with pytest.raises(ExecutionError, match="workers = 0 must be at least 1"):
        par.run_chunks(_square, [(1,)], initializer=_empty_init, workers=0)
    with pytest.raises(ExecutionError, match="workers = 0 must be at least 1"):
        _mc(problem, workers=0)
    with pytest.raises(ExecutionError, match="executor = 'gpu' is not one of"):
        par.run_chunks(_square, [(1,)], initializer=_empty_init, executor="gpu")
    with pytest.raises(ExecutionError, match="on_interrupt = 'ignore'"):
        par.run_chunks(_square, [(1,)], initializer=_empty_init, on_interrupt="ignore")
    with pytest.raises(ExecutionError, match="'localhost:8786' is not tcp://HOST:PORT"):
        _mc(problem, scheduler="localhost:8786")
    with pytest.raises(ExecutionError, match="needs executor 'dask'"):
        par.run_chunks(
            _square, [(1,)], initializer=_empty_init, executor="serial", scheduler="tcp://a:1"
        )
    monkeypatch.setattr(par, "CONNECT_TIMEOUT", 1.0)
    with pytest.raises(
        ExecutionError, match=r"cannot reach a Dask scheduler at tcp://127\.0\.0\.1:9"
    ):
        _mc(problem, scheduler="tcp://127.0.0.1:9")


def test_cli_reliability_bad_scheduler(monkeypatch, capsys):
    monkeypatch.setattr(par, "CONNECT_TIMEOUT", 1.0)
    argv = ["reliability", "--travel=-80:90:85", "--method", "mc", "--samples", "20"]
    assert main(argv + ["--scheduler", "tcp://127.0.0.1:9", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "reliability: error: cannot reach a Dask scheduler at tcp://127.0.0.1:9" in err


# ---------------------------------------------------------------------------------------
# Batch


def _write_table(path: Path) -> Path:
    path.write_text("variant,joint:B.x,H:A.z\nstrut,,\n# a comment row\nb_forward,-33.6,181.5\n")
    return path


def test_batch_cli_two_variants(tmp_path, capsys, problem):
    out = tmp_path / "summary.csv"
    argv = ["batch", str(_write_table(tmp_path / "v.csv")), "--travel=-80:90:34"]
    assert main(argv + ["--out", str(out), "--optimize", "--workers", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "b_forward" in printed and f"wrote {out}" in printed
    rows = list(csv.DictReader(out.open()))
    assert [r["variant"] for r in rows] == ["strut", "b_forward"]
    tr = problem[3]
    for name in ("toe", "camber", "caster"):
        assert float(rows[0][f"{name}_R_min_mvfo"]) == pytest.approx(tr[name].min_value, abs=1e-9)
        assert float(rows[0][f"{name}_at_mm"]) == pytest.approx(tr[name].min_travel * 1e3)
    assert float(rows[0]["toe_deg"]) != pytest.approx(float(rows[1]["toe_deg"]), abs=1e-3)
    assert float(rows[1]["caster_deg"]) < float(rows[0]["caster_deg"])  # B moved forward
    assert rows[0]["min_cost_success"] == "true" and float(rows[0]["cost_min_cost"]) > 0
    assert all(r["error"] == "" for r in rows)


def test_batch_overrides_follow_into_tolerance_nominals(strut_spec):
    data = read_tolerance_data(TOL)
    spec, new = batch.apply_overrides(strut_spec, data, {"joint:B.x": -30.0, "H:B.y": 350.0})
    assert spec.joint("B").xyz[0] == pytest.approx(-0.030)
    assert spec.closures[0].p_bq[1] == pytest.approx(0.350)
    nominal = {v["name"]: v["nominal"] for v in new["variable"]}
    assert nominal["lower_arm_Fx"] == pytest.approx(-30.0)
    assert nominal["tie_rod_length"] == pytest.approx(np.linalg.norm([-34.0, 350.0, -7.5]))
    assert {v["name"]: v["nominal"] for v in data["variable"]}["lower_arm_Fx"] == -38.6
    h, _ = batch.apply_overrides(strut_spec, data, {"H:A.z": 180.0})  # link frame: knuckle
    assert h.closures[0].p_ap[2] == pytest.approx(0.180)
    assert [x for x in h.hardpoints if x.name == "H"][0].xyz[2] == pytest.approx(0.180)
    with pytest.raises(ModelError, match="'Q' is not a hardpoint"):
        batch.apply_overrides(strut_spec, data, {"Q.x": 1.0})
    with pytest.raises(ModelError, match="column 'B.w' is not"):
        batch.apply_overrides(strut_spec, data, {"B.w": 1.0})


def test_batch_folder_nonlinear_matches_monte_carlo_at(tmp_path):
    """A folder variant's nonlinear check is monte_carlo_at's estimate for the same seed."""
    shutil.copy(URDF, tmp_path / "strut.urdf")
    shutil.copy(TOL, tmp_path / "strut.tolerances.toml")
    opts = batch.BatchOptions(
        travel=GRID, nonlinear=True, mc_samples=40, chunk=20, seed=3, workers=2
    )
    res = batch.run_batch(tmp_path, opts)
    (v,) = res.variants
    assert v.error is None and v.source == str(tmp_path / "strut.urdf")
    tol = load_tolerances(TOL, mp.load_spec(URDF))
    sens = sensitivity_sweep(build_sensitivity_model(mp.load_spec(URDF), tol), tol, GRID)
    tr = ra.mvfo_over_travel(sens)
    idx = sorted({t.min_index for t in tr.values()})
    limits = {n: (t.nominal[idx] - t.band, t.nominal[idx] + t.band) for n, t in tr.items()}
    ref = ra.monte_carlo_at(
        URDF,
        TOL,
        [float(GRID[i]) for i in idx],
        limits,
        n_samples=40,
        chunk=20,
        seed=3,
        workers=1,
        guesses=[(sens.sweep.q[i], sens.sweep.lam[i]) for i in idx],
    )
    for name, e in v.mc.items():
        r = ref[name][idx.index(tr[name].min_index)]
        assert (e.reliability, e.ci, e.n_samples) == (r.reliability, r.ci, 40)
        assert e.travel == r.travel == tr[name].min_travel
    head, rows = res.table()
    assert "toe_R_mc_ci_low" in head and rows[0][head.index("mc_samples")] == 40


def test_batch_bad_inputs(tmp_path, capsys):
    with pytest.raises(ModelError, match="no \\*.urdf files"):
        batch.load_variants(tmp_path)
    bad = tmp_path / "bad.csv"
    bad.write_text("variant,B.x\nv1,abc\n")
    assert main(["batch", str(bad), "--no-progress", "--out", str(tmp_path / "o.csv")]) == 2
    assert "row 2, column 'B.x': 'abc' is not a number" in capsys.readouterr().err
    bad.write_text("variant,B.x\nv1,1\nv1,2\n")
    with pytest.raises(ModelError, match="duplicate variant name 'v1'"):
        batch.load_variants(bad)


# ---------------------------------------------------------------------------------------
# Dask (after every test that forks)


@pytest.fixture(scope="module")
def dask_client():
    import distributed

    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    )
    client = distributed.Client(cluster, set_as_default=False)
    yield client
    client.close()
    cluster.close()


@pytest.mark.slow
@pytest.mark.dask
def test_dask_identical_to_serial(problem, dask_client):
    _same(_mc(problem, workers=1), _mc(problem, executor=dask_client))
    grid = GRID[::2]
    wl = {
        n: (np.interp(grid, GRID, t.nominal) - t.band, np.interp(grid, GRID, t.nominal) + t.band)
        for n, t in problem[3].items()
    }
    kw = dict(n_samples=6, chunk=2, seed=2)
    a = ra.whole_travel_monte_carlo(URDF, TOL, grid, wl, workers=1, **kw)
    b = ra.whole_travel_monte_carlo(URDF, TOL, grid, wl, executor=dask_client, **kw)
    assert {n: (e.reliability, e.ci) for n, e in a.items()} == {
        n: (e.reliability, e.ci) for n, e in b.items()
    }


@pytest.mark.dask
def test_context_built_once_per_dask_worker(dask_client):
    res = par.run_chunks(
        _ctx_chunk,
        [(i,) for i in range(30)],
        initializer=_ctx_init,
        initargs=("dask",),
        executor=dask_client,
    )
    assert [r[0] for r in res] == list(range(30)) and res.executor == "dask"
    ids = {}
    for _, pid, cid, _ in res:
        ids.setdefault(pid, set()).add(cid)
    assert len(ids) <= 2 and all(len(v) == 1 for v in ids.values())
    again = par.run_chunks(
        _ctx_chunk, [(0,), (1,)], initializer=_ctx_init, initargs=("dask",), executor=dask_client
    )
    assert {r[2] for r in again} <= {c for v in ids.values() for c in v}  # cached, not rebuilt


@pytest.mark.dask
def test_killed_dask_worker_costs_only_its_chunks(problem, tmp_path, monkeypatch, dask_client):
    ref = _mc(problem, workers=1)
    marker = str(tmp_path / "killed")
    monkeypatch.setattr(mcm, "_mc_chunk", functools.partial(_killer, marker=marker, kill=1))
    got = _mc(problem, executor=dask_client)
    assert os.path.exists(marker) and os.path.exists(marker + ".rerun")
    assert Path(marker).read_text() != Path(marker + ".rerun").read_text()  # another process
    _same(ref, got)


@pytest.mark.slow
@pytest.mark.dask
def test_dask_local_cluster_for_the_run(problem):
    """``executor="dask"`` without a scheduler starts (and closes) a 2-worker LocalCluster."""
    _same(
        _mc(problem, workers=1, n_samples=24),
        _mc(problem, executor="dask", workers=2, n_samples=24),
    )
