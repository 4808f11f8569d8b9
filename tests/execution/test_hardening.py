"""Hardening of the execution layer and the live viewer (issue 12, items 9, 13 and 14).

* Losing every Dask worker mid-run: one line, exit 2, the chunks done of how many.
* Local processes started by ``spawn`` (the Windows and macOS default) give the same
  Monte Carlo, bit for bit, as ``fork`` and as serial.
* The live viewer does not outlive its command (SIGTERM, SIGHUP, a killed parent) and answers
  only requests addressed to its own loopback name and port (DNS rebinding).

Scenarios that start a Dask cluster run in a subprocess (this process forks local workers).
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import monte_carlo as mcm
from macpherson.analysis import reliability as ra
from macpherson.exceptions import ExecutionError
from macpherson.execution import parallel as par

from ..conftest import URDF_DIR
from ..procs import child_pids

REPO = Path(__file__).resolve().parents[2]
URDF = URDF_DIR / "macpherson.urdf"
TOL = URDF_DIR / "macpherson.tolerances.toml"
#: Filled in by this (parent) process only: a forked worker inherits it, a spawned one does not.
_PARENT_MARK: list[int] = []


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "MACPHERSON_START_METHOD"}
    return {**env, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(REPO), **extra}


# ---------------------------------------------------------------------------------------
# Item 9: every Dask worker lost

LOSE_EVERY_WORKER = textwrap.dedent(
    """
    import pathlib, sys, threading, time

    from macpherson.cli import main as cli
    from macpherson.execution import parallel
    from macpherson.analysis import monte_carlo as mcm

    parallel.NO_WORKER_TIMEOUT = 1.0
    marker = pathlib.Path(sys.argv[1])
    real = mcm._mc_chunk


    def chunk(ctx, seed, n, *rest):
        if seed.spawn_key[0] >= 1:  # running on a worker when every worker goes
            marker.touch()
            time.sleep(3)
        return real(ctx, seed, n, *rest)


    def close_every_worker(cluster):
        while not marker.exists():
            time.sleep(0.02)
        cluster.scale(0)


    if __name__ == "__main__":
        mcm._mc_chunk = chunk
        cluster, client = parallel.local_cluster(1)
        client.close()
        threading.Thread(target=close_every_worker, args=(cluster,), daemon=True).start()
        argv = ["reliability", "--method", "mc", "--travel=-80:90:40", "--samples", "1000"]
        argv += ["--whole-samples", "20", "--no-progress"]
        code = cli.main(argv + ["--scheduler", cluster.scheduler_address])
        cluster.close()
        sys.exit(code)
    """
)


@pytest.mark.slow
@pytest.mark.dask
def test_losing_every_dask_worker_is_one_line_and_exit_2(tmp_path):
    pytest.importorskip("distributed")
    script = tmp_path / "lose_every_worker.py"
    script.write_text(LOSE_EVERY_WORKER)
    proc = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "running")],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
        cwd=tmp_path,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    m = re.fullmatch(
        r"macpherson reliability: error: every Dask worker was lost \(none for \d+ s, "
        r"NO_WORKER_TIMEOUT = 1 s\); (\d) of 4 chunks done, (\d) not completed",
        lines[0],
    )
    assert m, lines[0]
    done, left = map(int, m.groups())
    assert done + left == 4 and left >= 1


@pytest.mark.dask
def test_dask_run_without_any_worker_fails_in_one_line(monkeypatch):
    """A scheduler with no worker at all: the same error after NO_WORKER_TIMEOUT."""

    class Lonely:  # a scheduler that answers but has no worker
        def nthreads(self):
            return {}

        def scheduler_info(self):
            return {"workers": {}}

        def submit(self, *a, **k):  # pragma: no cover - never reached
            raise AssertionError("nothing may be submitted without a worker")

    pytest.importorskip("distributed")
    monkeypatch.setattr(par, "NO_WORKER_TIMEOUT", 0.2)
    with pytest.raises(
        ExecutionError, match=r"every Dask worker was lost .*; 0 of 3 chunks done, 3 not comp"
    ):
        par.run_chunks(_square, [(1,), (2,), (3,)], initializer=_nothing, executor=Lonely())


# ---------------------------------------------------------------------------------------
# Item 14: spawn


def _nothing() -> None:
    return None


def _square(_ctx, i: int) -> int:
    return i * i


def _mark(_ctx, i: int) -> tuple[int, list[int]]:
    return os.getpid(), list(_PARENT_MARK)


@pytest.fixture(scope="module")
def mc_problem(strut_spec):
    """Two positions, toe and camber bands of 0.05 deg about the nominal curve."""
    travel = np.array([-0.04, 0.05])
    nominal = mp.sweep(mp.build_model(strut_spec), travel)
    band = np.deg2rad(0.05)
    limits = {n: (nominal.values[n] - band, nominal.values[n] + band) for n in ("toe", "camber")}
    return [float(t) for t in travel], limits


def _monte_carlo(problem, **kw) -> dict:
    positions, limits = problem
    return ra.monte_carlo_at(URDF, TOL, positions, limits, n_samples=60, chunk=20, seed=7, **kw)


def _estimates(result: dict) -> list:
    return [
        (e.name, e.travel, e.reliability, e.ci, e.n_samples, e.details)
        for name in sorted(result)
        for e in result[name]
    ]


@pytest.mark.slow
def test_spawned_workers_really_are_spawned():
    _PARENT_MARK[:] = [os.getpid()]
    kw = dict(initializer=_nothing, workers=1, executor="processes")
    try:
        forked = par.run_chunks(_mark, [(0,), (1,)], start_method="fork", **kw)
        spawned = par.run_chunks(_mark, [(0,), (1,)], start_method="spawn", **kw)
    finally:
        _PARENT_MARK.clear()
    assert forked.start_method == "fork" and spawned.start_method == "spawn"
    assert [m for _, m in forked] == [[os.getpid()]] * 2  # inherited memory
    assert [m for _, m in spawned] == [[], []]  # a fresh interpreter
    assert all(pid != os.getpid() for pid, _ in spawned)


@pytest.mark.slow
def test_spawn_monte_carlo_bit_identical_to_fork_and_serial(mc_problem, monkeypatch):
    runs: list[par.ChunkResults] = []

    def spy(*args, **kw):
        runs.append(par.run_chunks(*args, **kw))
        return runs[-1]

    monkeypatch.setattr(mcm, "run_chunks", spy)
    serial = _estimates(_monte_carlo(mc_problem, workers=1))
    monkeypatch.setenv(par.START_METHOD_ENV, "fork")
    forked = _estimates(_monte_carlo(mc_problem, workers=2, executor="processes"))
    monkeypatch.setenv(par.START_METHOD_ENV, "spawn")
    spawned = _estimates(_monte_carlo(mc_problem, workers=2, executor="processes"))
    assert [(r.executor, r.start_method) for r in runs] == [
        ("serial", None),
        ("processes", "fork"),
        ("processes", "spawn"),
    ]
    assert spawned == forked == serial
    assert 0.0 < min(e[2] for e in serial) < 1.0  # a band that some samples leave


def test_start_method_choices(monkeypatch):
    monkeypatch.delenv(par.START_METHOD_ENV, raising=False)
    expected = "fork" if sys.platform.startswith("linux") else None
    assert par.pick_start_method() == (expected or par.pick_start_method())
    monkeypatch.setenv(par.START_METHOD_ENV, " spawn ")
    assert par.pick_start_method() == "spawn"
    assert par.pick_start_method("fork") == "fork"  # the argument wins
    monkeypatch.setenv(par.START_METHOD_ENV, "thread")
    with pytest.raises(
        ExecutionError, match=r"MACPHERSON_START_METHOD = 'thread' is not a start method of .*spawn"
    ):
        par.run_chunks(_square, [(1,), (2,)], initializer=_nothing, workers=2)
    with pytest.raises(ExecutionError, match=r"start_method = 'vfork' is not a start method"):
        par.pick_start_method("vfork")
    # serial runs do not start processes: no start method, whatever the environment
    res = par.run_chunks(_square, [(1,), (2,)], initializer=_nothing, workers=1)
    assert list(res) == [1, 4] and res.start_method is None


# ---------------------------------------------------------------------------------------
# Item 13: the live viewer's server does not outlive its command, and answers loopback only


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _refused(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(2)
        return s.connect_ex(("127.0.0.1", port)) != 0


def _alive(pid: int) -> bool:
    """Running (a zombie is not: it only waits for a parent to read its status)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


def _start_view(port: int) -> subprocess.Popen:
    """``macpherson view --no-browser --port PORT`` (:func:`_serving` waits for it)."""
    return subprocess.Popen(
        [sys.executable, "-m", "macpherson", "view", "--no-browser"]
        + ["--port", str(port), "--kinematic", "--travel=-80:90:40"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )


def _serving(proc: subprocess.Popen, port: int) -> int:
    """Wait until ``proc`` serves on ``port``; its server's process id."""
    line = ""
    while "serving" not in line:
        line = proc.stdout.readline()
        if not line:
            proc.kill()
            raise AssertionError(f"the viewer did not start: {proc.communicate()[1]}")
    assert f"http://127.0.0.1:{port}/static/" in line
    servers = child_pids(proc.pid)
    assert len(servers) == 1 and not _refused(port)
    return servers[0]


@pytest.mark.slow
def test_view_never_outlives_its_command():
    """SIGTERM (``timeout``), SIGHUP (terminal closed): the command ends its server and
    exits 0; SIGKILL (no handler runs): the server notices its parent is gone and exits.
    The three commands run side by side."""
    cases = {"SIGTERM": _free_port(), "SIGHUP": _free_port(), "SIGKILL": _free_port()}
    procs = {name: _start_view(port) for name, port in cases.items()}
    servers: dict[str, int] = {}
    try:
        for name, port in cases.items():
            servers[name] = _serving(procs[name], port)
        for name, proc in procs.items():
            proc.send_signal(getattr(signal, name))
        results = {name: proc.communicate(timeout=20) for name, proc in procs.items()}
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        leaked = [pid for pid in servers.values() if _alive(pid)]
    try:
        _check_views(cases, procs, servers, results)
    finally:  # a server left behind (the defect tested) is ended here, not by the next run
        for pid in leaked:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def _check_views(cases, procs, servers, results) -> None:
    for name in ("SIGTERM", "SIGHUP"):
        out, err = results[name]
        assert procs[name].returncode == 0, (name, err)
        assert f"macpherson view: stopped ({name})" in out, (name, out)
        assert "Traceback" not in err, (name, err)
        assert _refused(cases[name]), name
        assert not os.path.exists(f"/proc/{servers[name]}"), name  # ended and reaped
    assert procs["SIGKILL"].returncode == -signal.SIGKILL
    deadline = time.monotonic() + 10
    while _alive(servers["SIGKILL"]) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(servers["SIGKILL"])  # a zombie at most, if init does not reap it
    assert _refused(cases["SIGKILL"])


@pytest.fixture(scope="module")
def live(strut_spec):
    from macpherson import viewer as v

    sm = mp.build_model(strut_spec, mode="kinematic")
    with v.LiveViewer(sm, mp.sweep(sm, mp.travel_grid("-80:90:40"))) as viewer:
        yield viewer, int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", viewer.url)[1])


def _status(port: int, path: str, headers: dict[str, str]) -> int:
    """Status code of a raw ``GET path`` with exactly these headers."""
    lines = [f"GET {path} HTTP/1.1", *(f"{k}: {v}" for k, v in headers.items()), "", ""]
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall("\r\n".join(lines).encode())
        status = s.makefile("rb").readline().decode()
    return int(status.split()[1])


WEBSOCKET = {
    "Connection": "Upgrade",
    "Upgrade": "websocket",
    "Sec-WebSocket-Version": "13",
    "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
}


@pytest.mark.slow
def test_live_server_answers_only_requests_for_its_loopback_name_and_port(live):
    _, port = live
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}", f"LOCALHOST:{port}"):
        assert _status(port, "/static/", {"Host": host}) == 200, host
    ok = f"127.0.0.1:{port}"
    assert _status(port, "/", {"Host": ok, **WEBSOCKET}) == 101
    assert _status(port, "/", {"Host": ok, "Origin": f"http://{ok}", **WEBSOCKET}) == 101
    other_name = {"Host": ok, "Origin": f"http://localhost:{port}"}
    assert _status(port, "/", {**other_name, **WEBSOCKET}) == 101
    refused = [
        {"Host": "evil.example"},
        {"Host": f"evil.example:{port}"},  # DNS rebinding: evil.example now resolves to us
        {"Host": f"127.0.0.1:{port + 1}"},
        {"Host": "127.0.0.1"},
        {"Host": ok, "Origin": "http://evil.example"},
        {"Host": ok, "Origin": f"http://evil.example:{port}"},
        {"Host": ok, "Origin": f"https://{ok}"},
        {"Host": ok, "Origin": "null"},
    ]
    for headers in refused:
        assert _status(port, "/static/", headers) == 403, headers
        assert _status(port, "/", {**headers, **WEBSOCKET}) == 403, headers
    assert _status(port, "/", WEBSOCKET) in (400, 403)  # no Host at all
