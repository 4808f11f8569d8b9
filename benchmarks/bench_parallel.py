"""Benchmark: the execution layer on this machine, measured in one run.

Nonlinear Monte Carlo (every sample re-solves the equilibrium) of the bundled strut at three
positions, with the same seed, run serially, on local processes and on a Dask ``LocalCluster``
(``--workers`` of each, default 2): equilibrium solves per second, the speed-up over serial and
the scaling efficiency (speed-up / workers). The estimates are checked bit-identical. Then the
overhead per task: the time per *empty* chunk on each executor (difference of a run of
``--tasks`` empty chunks and a run of one, so pool/cluster start-up is not counted), and the
start-up itself. Run: ``python benchmarks/bench_parallel.py`` (needs ``dask`` and
``distributed``).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # each worker is one core

import numpy as np  # noqa: E402

import macpherson as mp  # noqa: E402
from macpherson.analysis import reliability as ra  # noqa: E402
from macpherson.description.tolerances import load_tolerances  # noqa: E402
from macpherson.execution import parallel as par  # noqa: E402
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep  # noqa: E402

URDF = mp.bundled("macpherson.urdf")
TOL = URDF.with_name("macpherson.tolerances.toml")


def _nothing(_ctx, i: int) -> int:
    return i


def _no_context() -> None:
    return None


def problem(positions_mm=(-80.0, 0.0, 90.0)):
    spec = mp.load_spec(URDF)
    tol = load_tolerances(TOL, spec)
    travel = np.asarray(positions_mm) * 1e-3
    sens = sensitivity_sweep(build_sensitivity_model(spec, tol), tol, travel)
    tr = ra.mvfo_over_travel(sens)
    limits = {n: (t.nominal - t.band, t.nominal + t.band) for n, t in tr.items()}
    guesses = [(sens.sweep.q[i], sens.sweep.lam[i]) for i in range(travel.size)]
    return list(travel), limits, guesses


def timed(fn, repeat: int = 1):
    """Best wall time of ``repeat`` calls (the machine may be shared) and the last result."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def per_task(n_tasks: int, repeat: int, **where) -> float:
    """Seconds per empty chunk: (run of n_tasks - run of 1) / (n_tasks - 1)."""
    kw = dict(initializer=_no_context, **where)
    t1, _ = timed(lambda: par.run_chunks(_nothing, [(0,)], **kw), repeat)
    tn, res = timed(lambda: par.run_chunks(_nothing, [(i,) for i in range(n_tasks)], **kw), repeat)
    assert list(res) == list(range(n_tasks))
    return max(tn - t1, 0.0) / (n_tasks - 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000, help="Monte Carlo samples (2000)")
    ap.add_argument("--chunk", type=int, default=250, help="samples per task (250)")
    ap.add_argument("--workers", type=int, default=2, help="processes / Dask workers (2)")
    ap.add_argument("--tasks", type=int, default=200, help="empty chunks for the overhead (200)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs of each (3)")
    args = ap.parse_args()

    pos, limits, guesses = problem()
    solves = args.samples * len(pos)
    kw = dict(n_samples=args.samples, chunk=args.chunk, seed=1, guesses=guesses)

    def mc(**where):
        return ra.monte_carlo_at(URDF, TOL, pos, limits, **kw, **where)

    rows = []
    r = args.repeat
    t_ser, ref = timed(lambda: mc(workers=1), r)
    rows.append(("serial", 1, t_ser))
    t_proc, got = timed(lambda: mc(workers=args.workers, executor="processes"), r)
    assert got == ref, "local processes changed the estimate"
    rows.append((f"{args.workers} local processes", args.workers, t_proc))

    t_start, (cluster, client) = timed(lambda: par.local_cluster(args.workers))
    try:
        t_cold, got = timed(lambda: mc(executor=client))  # workers import, build the model
        assert got == ref, "Dask changed the estimate"
        t_warm, got = timed(lambda: mc(executor=client), r)  # model cached on the workers
        assert got == ref
        rows.append((f"{args.workers}-worker LocalCluster, first run", args.workers, t_cold))
        rows.append((f"{args.workers}-worker LocalCluster, next runs", args.workers, t_warm))
        oh_dask = per_task(args.tasks, r, executor=client)
    finally:
        client.close()
        cluster.close()
    oh_proc = per_task(args.tasks, r, executor="processes", workers=args.workers)
    oh_ser = per_task(args.tasks, r, executor="serial")
    t_proc_start, _ = timed(
        lambda: par.run_chunks(
            _nothing,
            [(0,), (1,)],
            initializer=_no_context,
            executor="processes",
            workers=args.workers,
        ),
        r,
    )

    print(
        f"# nonlinear Monte Carlo, bundled strut, {args.samples} samples x {len(pos)} "
        f"positions = {solves} equilibrium solves, {args.chunk} samples per task "
        f"({-(-args.samples // args.chunk)} tasks); {par.default_workers()} local cores; "
        f"best of {r}"
    )
    print(f"{'executor':<36} {'time [s]':>9} {'solves/s':>9} {'speed-up':>9} {'efficiency':>10}")
    for name, w, t in rows:
        sp = t_ser / t
        print(f"{name:<36} {t:>9.2f} {solves / t:>9.0f} {sp:>9.2f} {sp / w:>10.0%}")
    print("# every executor gave the bit-identical estimate")
    print(f"# overhead per task (empty chunks, {args.tasks} tasks):")
    print(f"  serial                 {oh_ser * 1e6:>9.1f} us")
    print(f"  local processes        {oh_proc * 1e6:>9.1f} us")
    print(f"  Dask LocalCluster      {oh_dask * 1e6:>9.1f} us")
    per_solve = t_ser / solves
    print(
        f"# one task of {args.chunk} samples = {args.chunk * len(pos)} solves = "
        f"{args.chunk * len(pos) * per_solve * 1e3:.0f} ms serial: Dask's overhead is "
        f"{oh_dask / (args.chunk * len(pos) * per_solve):.2%} of it"
    )
    print(
        f"# start-up: LocalCluster {t_start:.2f} s; local process pool (2 empty chunks) "
        f"{t_proc_start:.2f} s"
    )


if __name__ == "__main__":
    main()
