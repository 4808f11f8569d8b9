"""Benchmark: the same sweep and assemblies in two checkouts of the package, alternated in
one process (a before/after ratio measured in the same run).

Each round imports one checkout's ``macpherson`` (the modules of the other are dropped from
``sys.modules`` first), times the 171-position compliant and kinematic sweeps of the bundled
strut and one exact assembly (alone and in a batch of 171), then the other checkout, in
alternating order. Times are CPU time of this process (``time.process_time``: on a shared
machine the wall clock mostly measures the other processes); the ratios are medians over
the rounds.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_checkouts.py BEFORE_DIR AFTER_DIR``
(e.g. a ``git archive`` of the base commit unpacked in /tmp, and this checkout).
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from functools import partial

import numpy as np


def _load(root: str, roots: list[str]):
    for m in [m for m in sys.modules if m == "macpherson" or m.startswith("macpherson.")]:
        del sys.modules[m]
    sys.path[:] = [root] + [p for p in sys.path if p not in roots]
    mp = importlib.import_module("macpherson")
    if not mp.__file__.startswith(root):
        raise SystemExit(f"{root}: imported {mp.__file__} instead")
    return mp, importlib.import_module("macpherson.solve.assembly")


def _best(fn, n: int) -> float:
    out = []
    for _ in range(n):
        t = time.process_time()
        fn()
        out.append(time.process_time() - t)
    return min(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--rounds", type=int, default=12)
    args = ap.parse_args()
    roots = [args.before, args.after]
    setups = {}
    for root in roots:
        mp, asm = _load(root, roots)
        spec = mp.load_spec(mp.bundled("macpherson.urdf"))
        travel = mp.travel_grid("-80:90:1")
        cases = {}
        for mode in ("compliant", "kinematic"):
            sm = mp.build_model(spec, mode=mode)
            mp.sweep(sm, travel)
            sd = sm.create_data()
            eq = mp.solve_equilibrium(sm, sd, 0.03)
            jw, rot, tr = asm.gather(sm.kernel, sm.model, sd.data, np.repeat(eq.q[None], 171, 0))
            cases[mode] = (sm, travel, jw, rot, tr, np.repeat(eq.lam[None], 171, 0), eq.lam)
        setups[root] = cases
    times: dict[str, dict[str, list[float]]] = {r: {} for r in roots}
    for k in range(args.rounds):
        for root in roots if k % 2 == 0 else roots[::-1]:
            mp, asm = _load(root, roots)
            for mode, (sm, travel, jw, rot, tr, lam, lam1) in setups[root].items():
                kern, z = sm.kernel, np.zeros(171)
                t = times[root]
                one = partial(asm.assemble, kern, jw[0], rot[0], tr[0], lam1, 0.0)
                batch = partial(asm.assemble, kern, jw, rot, tr, lam, z)
                t.setdefault(f"{mode} sweep", []).append(_best(partial(mp.sweep, sm, travel), 3))
                t.setdefault(f"{mode} assembly alone", []).append(_best(one, 50))
                t.setdefault(f"{mode} assembly x171", []).append(_best(batch, 5))
    before, after = times[roots[0]], times[roots[1]]
    for key in before:
        b, a = statistics.median(before[key]), statistics.median(after[key])
        ratio = statistics.median(y / x for x, y in zip(before[key], after[key], strict=True))
        print(
            f"{key:28s} before {b * 1e3:8.3f} ms   after {a * 1e3:8.3f} ms   "
            f"after/before {ratio:.3f}"
        )


if __name__ == "__main__":
    main()
