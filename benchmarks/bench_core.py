"""Benchmark: the three speed figures of issue 13, each beside a baseline measured in the same
run (interleaved, medians of ``--repeat`` runs; the machine is shared, compare the ratios).

1. The 171-position compliant sweep of the bundled strut (-80..+90 mm, 1 mm), against the
   **one-by-one prototype**: one position at a time from 0 outwards, a tangent predictor from
   the previous position, one fresh exact tangent and LU factorization per position and chord
   steps with it, accepted on step size (the scheme of the performance notes, on the same
   single-configuration assembly: ``benchmarks/bench_sweep.py``'s ``prototype_sweep``).
   Target: <= 20 ms and <= 0.7x the prototype.
2. The same sweep with the exact sensitivities of every characteristic to all 21 design
   variables (29 components; ``sensitivity_sweep``), against the same prototype.
   Target: <= 40 ms.
3. Nonlinear Monte Carlo on one core, start-up excluded: the Monte Carlo chunks of
   ``macpherson reliability --method mc`` (2000 samples in chunks of 250 at the command's two
   worst positions, -80 and +90 mm) on a context built beforehand, against the one-by-one
   path (``PositionModel.values``: one sample at a time, first-order predictor, one exact
   tangent and chord steps). Target: >= 10,000 equilibrium solves per second.

Run: ``OPENBLAS_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_core.py``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import macpherson as mp
from macpherson.analysis import reliability as ra
from macpherson.analysis.monte_carlo import monte_carlo_chunk
from macpherson.analysis.sample_solve import model_context
from macpherson.description.tolerances import load_tolerances
from macpherson.execution.chunks import chunk_seeds
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sweep import prototype_sweep  # noqa: E402  (the one-by-one baseline)


def _once(fn) -> tuple[float, float]:
    t, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t, time.process_time() - c


#: CPU-time medians of the last :func:`interleaved` call (less sensitive than wall time to
#: other processes on a shared machine).
CPU: list[float] = []


def interleaved(fns, repeat: int) -> list[float]:
    """Median wall time of each function, the runs interleaved (shared noise); the CPU-time
    medians go to :data:`CPU`."""
    runs: list[list[tuple[float, float]]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            runs[k].append(_once(fn))
    CPU[:] = [statistics.median(c for _, c in r) for r in runs]
    return [statistics.median(w for w, _ in r) for r in runs]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--samples", type=int, default=2000)
    args = ap.parse_args()
    if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("warning: OPENBLAS_NUM_THREADS is not 1 (threads fight over tiny matrices)")
    urdf, tolf = mp.bundled("macpherson.urdf"), mp.bundled("macpherson.tolerances.toml")
    spec = mp.load_spec(urdf)
    tol = load_tolerances(tolf, spec)
    travel = mp.travel_grid("-80:90:1")
    sm = mp.build_model(spec)
    smt = build_sensitivity_model(spec, tol)

    # warm-up and agreement of the three paths
    res = mp.sweep(sm, travel)
    load = prototype_sweep(sm, travel)
    assert np.allclose(load, res.values["wheel_load"], rtol=1e-7, atol=1e-6)
    sens = sensitivity_sweep(smt, tol, travel)

    t_sweep, t_proto, t_sens = interleaved(
        [
            lambda: mp.sweep(sm, travel),
            lambda: prototype_sweep(sm, travel),
            lambda: sensitivity_sweep(smt, tol, travel),
        ],
        args.repeat,
    )
    c_sweep, c_proto, c_sens = CPU
    print(f"{travel.size} positions, compliant strut, medians of {args.repeat} interleaved runs")
    print(
        f"  1. sweep                          {t_sweep * 1e3:7.1f} ms   "
        f"one-by-one prototype {t_proto * 1e3:7.1f} ms   ratio {t_sweep / t_proto:4.2f} "
        "(target <= 20 ms, <= 0.70)"
    )
    print(
        f"  2. sweep + 21 sensitivities       {t_sens * 1e3:7.1f} ms   "
        f"ratio to the prototype {t_sens / t_proto:4.2f}, to the sweep {t_sens / t_sweep:4.2f} "
        "(target <= 40 ms)"
    )
    print(
        f"     CPU time: sweep {c_sweep * 1e3:.1f} ms, prototype {c_proto * 1e3:.1f} ms (ratio "
        f"{c_sweep / c_proto:4.2f}), sweep + sensitivities {c_sens * 1e3:.1f} ms"
    )

    # Monte Carlo at the command's positions, its chunks on a context built beforehand
    tr = ra.mvfo_over_travel(sens)
    pos = sorted({t.min_travel for t in tr.values()})
    idx = [int(np.argmin(np.abs(travel - p))) for p in pos]
    pos = [float(travel[i]) for i in idx]
    guesses = tuple((sens.sweep.q[i], sens.sweep.lam[i]) for i in idx)
    names = tuple(tr)
    chunk = 250
    ctx = model_context(spec, tol, "compliant", tuple(pos), guesses, chunk)
    seeds = chunk_seeds(0, args.samples, chunk)
    n_solves = args.samples * len(pos)
    pms = ctx["pms"]
    x1 = tol.random_vector(None, nominal=pms[0].map.nominal).sample(100, np.random.default_rng(1))

    def batched():
        for s, n in seeds:
            monte_carlo_chunk(ctx, s, n, names, None)

    def one_by_one():
        for pm in pms:
            for row in x1:
                pm.values(row)

    batched()
    t_mc, t_one = interleaved([batched, one_by_one], max(3, args.repeat // 3))
    rate, rate_one = n_solves / t_mc, x1.shape[0] * len(pms) / t_one
    rate_cpu = n_solves / CPU[0]
    print(
        f"  3. Monte Carlo ({args.samples} samples x {len(pos)} positions, one core, start-up "
        f"excluded) {rate:7.0f} solves/s   one by one {rate_one:6.0f} solves/s   ratio "
        f"{rate / rate_one:4.1f}x   per solve / prototype per position "
        f"{(1.0 / rate) / (t_proto / travel.size):4.2f} (target >= 10,000/s)"
    )
    print(f"     CPU time: {rate_cpu:7.0f} solves/s")


if __name__ == "__main__":
    main()
