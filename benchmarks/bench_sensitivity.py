"""Benchmark: 171-position compliant sweep with the sensitivities of every characteristic to
all 21 design variables (29 random components) of the strut's tolerance file.

Analytic (direct differentiation, eq. 15, one multi-right-hand-side solve per position) against
central finite differences of whole perturbed sweeps (2 x 29 extra sweeps), measured in the
same run; prints both times, the ratio and the largest FD disagreement.
Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_sensitivity.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import macpherson as mp
from macpherson.description.tolerances import load_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep


def fd_sensitivities(sm, tol, travel, h_len=1e-6, h_rel=1e-5) -> dict[str, np.ndarray]:
    out = {n: np.zeros((travel.size, len(tol.components))) for n in ("toe", "camber", "caster")}
    kt0 = np.array([b.kt for b in sm.bushings])
    kr0 = np.array([b.kr for b in sm.bushings])
    names = [b.name for b in sm.bushings]
    for k, c in enumerate(tol.components):
        runs = []
        for sign in (1.0, -1.0):
            q = sm.q0.copy()
            rates = None
            if c.site is not None:
                h = h_len
                q[sm.model.joints[sm.model.getJointId("param:" + c.site.name)].idx_q] = sign * h
            else:
                i = names.index(c.bushing)
                kt, kr = kt0.copy(), kr0.copy()
                arr = kt if c.translational else kr
                h = h_rel * arr[i, c.axes[0]]
                for ax in c.axes:
                    arr[i, ax] += sign * h
                rates = (kt, kr)
            runs.append(mp.sweep(sm, travel, q_start=q, rates=rates))
        for n in out:
            out[n][:, k] = (runs[0].values[n] - runs[1].values[n]) / (2 * h)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    tol = load_tolerances(mp.bundled("macpherson.tolerances.toml"), spec)
    sm = build_sensitivity_model(spec, tol)
    travel = mp.travel_grid("-80:90:1")
    sensitivity_sweep(sm, tol, travel)  # warm-up
    runs: tuple[list[float], list[float]] = ([], [])
    for _ in range(args.repeat):  # interleaved: the machine may be shared
        t = time.perf_counter()
        res = sensitivity_sweep(sm, tol, travel)
        runs[0].append(time.perf_counter() - t)
        t = time.perf_counter()
        mp.sweep(sm, travel)
        runs[1].append(time.perf_counter() - t)
    t_an, t_sweep = statistics.median(runs[0]), statistics.median(runs[1])
    t = time.perf_counter()
    fd = fd_sensitivities(sm, tol, travel)
    t_fd = time.perf_counter() - t
    worst = 0.0
    for n, g in fd.items():
        a = res.gradient[n]
        scale = np.max(np.abs(a))
        mask = np.abs(g) > 1e-6 * scale
        worst = max(worst, float(np.max(np.abs(a[mask] - g[mask]) / np.abs(g[mask]))))
    print(
        f"{travel.size} positions, {len(tol.variables)} variables "
        f"({len(tol.components)} components)"
    )
    print(f"  plain sweep (same model)           {t_sweep * 1e3:8.1f} ms")
    ratio = t_an / t_sweep
    print(f"  analytic sweep + sensitivities     {t_an * 1e3:8.1f} ms  ({ratio:.2f}x the sweep)")
    print(f"  central FD ({2 * len(tol.components)} extra sweeps)       {t_fd * 1e3:8.1f} ms")
    print(f"  ratio FD / analytic                {t_fd / t_an:8.1f}x")
    print(f"  largest relative FD disagreement (toe, camber, caster): {worst:.2e}")


if __name__ == "__main__":
    main()
