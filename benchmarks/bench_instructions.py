"""Instruction counts of the three speed figures of issue 13 (deterministic, independent of
the load of a shared machine): run under callgrind with instrumentation off at start; the
script switches it on around ``N`` calls only (``callgrind_control -i on/off``, after a
warm-up), so the count excludes start-up and model building.

    OPENBLAS_NUM_THREADS=1 valgrind --tool=callgrind --instr-atstart=no \\
        --callgrind-out-file=cg.out python benchmarks/bench_instructions.py sweep 2
    callgrind_annotate cg.out | grep "PROGRAM TOTALS"     # divide by N

``WHAT``: ``sweep`` (171-position compliant sweep of the bundled strut), ``sens`` (the same
with the exact sensitivities to all 21 variables), ``mc`` (the Monte Carlo chunks of
``macpherson reliability --method mc``: 500 samples at its two worst positions, i.e. 1000
solves). To compare two trees, run the script of each (``PYTHONPATH=<tree>`` for the one not
installed). Instruction counts do not see memory traffic: confirm a change with same-run
timings (``bench_core.py``) where the machine allows.
"""

from __future__ import annotations

import argparse
import os
import subprocess

import numpy as np

import macpherson as mp
from macpherson.description.tolerances import load_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep


def _workload(what: str):
    urdf, tolf = mp.bundled("macpherson.urdf"), mp.bundled("macpherson.tolerances.toml")
    spec = mp.load_spec(urdf)
    tol = load_tolerances(tolf, spec)
    travel = mp.travel_grid("-80:90:1")
    if what == "sweep":
        sm = mp.build_model(spec)
        return lambda: mp.sweep(sm, travel)
    smt = build_sensitivity_model(spec, tol)
    if what == "sens":
        return lambda: sensitivity_sweep(smt, tol, travel)
    from macpherson.analysis import reliability as ra
    from macpherson.analysis.monte_carlo import monte_carlo_chunk
    from macpherson.analysis.sample_solve import model_context
    from macpherson.execution.chunks import chunk_seeds

    sens = sensitivity_sweep(smt, tol, travel)
    tr = ra.mvfo_over_travel(sens)
    idx = [int(np.argmin(np.abs(travel - p))) for p in sorted({t.min_travel for t in tr.values()})]
    pos = tuple(float(travel[i]) for i in idx)
    guesses = tuple((sens.sweep.q[i], sens.sweep.lam[i]) for i in idx)
    ctx = model_context(spec, tol, "compliant", pos, guesses, 250)
    seeds = chunk_seeds(0, 500, 250)
    names = tuple(tr)

    def mc() -> None:
        for s, k in seeds:
            monte_carlo_chunk(ctx, s, k, names, None)

    return mc


def _instrumentation(state: str) -> None:
    subprocess.run(
        ["callgrind_control", "-i", state, str(os.getpid())],
        stdout=subprocess.DEVNULL,
        check=False,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("what", choices=("sweep", "sens", "mc"))
    ap.add_argument("n", type=int, nargs="?", default=2, help="calls counted")
    args = ap.parse_args()
    fn = _workload(args.what)
    fn()
    fn()  # warm-up: caches, lazily built kernels
    _instrumentation("on")
    for _ in range(args.n):
        fn()
    _instrumentation("off")


if __name__ == "__main__":
    main()
