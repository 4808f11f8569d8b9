"""Before/after in one run: the sweep, the one-by-one prototype and the sweep with all 21
sensitivities of two source trees, timed in alternating subprocesses (the same load for
both; medians of the rounds, wall and CPU time).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_compare.py BEFORE_TREE [AFTER_TREE] \\
        --rounds 6 --repeat 9

A tree is a checkout's root (``git archive <commit> | tar -x -C DIR``); AFTER_TREE defaults to
this one. Each subprocess puts its tree first on ``PYTHONPATH`` and times, interleaved,
``--repeat`` calls of each figure after a warm-up.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

_CHILD = r"""
import json, statistics, sys, time
sys.path.insert(0, sys.argv[1] + "/benchmarks")
import macpherson as mp
from macpherson.description.tolerances import load_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from bench_sweep import prototype_sweep
assert mp.__file__.startswith(sys.argv[1]), mp.__file__
spec = mp.load_spec(mp.bundled("macpherson.urdf"))
tol = load_tolerances(mp.bundled("macpherson.tolerances.toml"), spec)
travel = mp.travel_grid("-80:90:1")
sm, smt = mp.build_model(spec), build_sensitivity_model(spec, tol)
fns = {"sweep": lambda: mp.sweep(sm, travel), "prototype": lambda: prototype_sweep(sm, travel),
       "sens": lambda: sensitivity_sweep(smt, tol, travel)}
for f in fns.values():
    f()
wall = {k: [] for k in fns}
cpu = {k: [] for k in fns}
for _ in range(int(sys.argv[2])):
    for k, f in fns.items():
        t, c = time.perf_counter(), time.process_time()
        f()
        wall[k].append(time.perf_counter() - t)
        cpu[k].append(time.process_time() - c)
print(json.dumps({k: [statistics.median(wall[k]), statistics.median(cpu[k])] for k in fns}))
"""


def _run(tree: Path, repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tree), str(repeat)],
        env=env,
        cwd=tree,  # ``-c`` puts the working directory first on the path
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path, nargs="?", default=Path(__file__).resolve().parents[1])
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args()
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    res: dict[str, list[dict]] = {k: [] for k in trees}
    for _ in range(args.rounds):
        for k, tree in trees.items():
            res[k].append(_run(tree, args.repeat))
    med = {
        k: {f: [statistics.median(r[f][i] for r in runs) for i in (0, 1)] for f in runs[0]}
        for k, runs in res.items()
    }
    print(f"medians of {args.rounds} alternating rounds x {args.repeat} interleaved calls [ms]")
    print(f"{'':10s}{'sweep':>16s}{'prototype':>16s}{'sweep+21 sens':>16s}{'sweep/proto':>13s}")
    for k, m in med.items():
        cells = "".join(f"{m[f][0] * 1e3:8.1f} ({m[f][1] * 1e3:5.1f})" for f in m)
        print(f"{k:10s}{cells}{m['sweep'][0] / m['prototype'][0]:13.2f}   wall (CPU)")
    b, a = med["before"], med["after"]
    for f in ("sweep", "sens"):
        print(
            f"after / before, {f}: wall {a[f][0] / b[f][0]:.3f}, CPU {a[f][1] / b[f][1]:.3f}; "
            f"per prototype {(a[f][0] / a['prototype'][0]) / (b[f][0] / b['prototype'][0]):.3f}"
        )


if __name__ == "__main__":
    main()
