"""Benchmark: the 171-position compliant sweep (-80..+90 mm, 1 mm) of the bundled strut.

Measured in the same run, interleaved (the machine is shared: medians of many runs, ratios):

* the production sweep (``macpherson.solve.sweep``: anchors and all other positions in batched
  Newton iterations of the one assembly);
* the **one-by-one prototype** baseline: one position at a time from 0 outwards, tangent
  predictor from the previous position, one fresh factorization per position and chord steps
  with it, accepted on step size (the fastest one-by-one scheme of
  /work/shared/design/performance-notes.md, built on the same single-configuration
  assembly);
* a Newton whose tangent is taken by central finite differences of the residual (the
  original baseline; few runs, it is slow).

Then the exact assembly per configuration: one configuration alone (``equilibrium.evaluate``:
the assembly without a batch axis) and inside a batch of 171.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_sweep.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

import macpherson as mp
from macpherson.characteristics.features import features
from macpherson.solve.assembly import assemble, gather
from macpherson.solve.equilibrium import evaluate, kkt_solve, wheel_centre_height
from macpherson.solve.newton import kkt_matrix


def prototype_sweep(sm: mp.SuspensionModel, travel: np.ndarray) -> np.ndarray:
    """Baseline: one-by-one predictor + chord prototype. Returns the wheel loads."""
    sd = sm.create_data()
    z0 = wheel_centre_height(sm, sd, sm.q0)
    na, m = sm.n_active, sm.n_constraints
    e = np.zeros(na + m)
    e[-1] = 1.0
    eq0 = mp.solve_equilibrium(sm, sd, 0.0, z_design=z0)
    d0 = kkt_solve(sd, e)
    out = np.zeros(travel.size)
    order = np.argsort(travel)
    for branch in (order[travel[order] >= 0.0], order[travel[order] < 0.0][::-1]):
        q, lam, d, s_prev = eq0.q, eq0.lam, d0, 0.0
        for i in branch:
            s = float(travel[i])
            dv = np.zeros(sm.nv)
            dv[sm.active] = d[:na] * (s - s_prev)
            q = pin.integrate(sm.model, q, dv)
            lam = lam + d[na:] * (s - s_prev)
            ev = evaluate(sm, sd, q, lam, z0 + s)
            lu, piv, _ = lapack.dgetrf(kkt_matrix(sm, ev.tangent[None], ev.phi_q[None])[0])
            prev = np.inf
            for _ in range(30):
                r = np.concatenate([ev.residual[sm.active], ev.phi])
                if np.max(np.abs(r[:na])) <= 1e-7 and np.max(np.abs(ev.phi)) <= 1e-11:
                    break
                step = -lapack.dgetrs(lu, piv, r)[0]
                size = float(np.max(np.abs(step[:na])))
                dv = np.zeros(sm.nv)
                dv[sm.active] = step[:na]
                q = pin.integrate(sm.model, q, dv)
                lam = lam + step[na:]
                if size * size <= 1e-12 * prev:
                    break
                prev = size
                ev = evaluate(sm, sd, q, lam, z0 + s, tangent=False)
            d = lapack.dgetrs(lu, piv, e)[0]
            features(sm, sd, q)
            out[i] = -lam[-1]
            s_prev = s
    return out


def fd_newton_sweep(sm: mp.SuspensionModel, travel: np.ndarray, h: float = 1e-7) -> None:
    """Baseline: Newton with a finite-difference tangent, warm-started from the previous
    position (no predictor)."""
    sd = sm.create_data()
    z0 = wheel_centre_height(sm, sd, sm.q0)
    na, m = sm.n_active, sm.n_constraints
    q, lam = sm.q0.copy(), np.zeros(m)
    order = np.argsort(np.abs(travel))
    for i in order:
        target = z0 + travel[i]
        for _ in range(30):
            ev = evaluate(sm, sd, q, lam, target, tangent=False)
            r = np.concatenate([ev.residual[sm.active], ev.phi])
            if np.max(np.abs(r[:na])) < 1e-7 and np.max(np.abs(ev.phi)) < 1e-11:
                break
            kkt = np.zeros((na + m, na + m))
            for c, k in enumerate(sm.active):
                e = np.zeros(sm.nv)
                e[k] = h
                rp = evaluate(sm, sd, pin.integrate(sm.model, q, e), lam, target, tangent=False)
                rm = evaluate(sm, sd, pin.integrate(sm.model, q, -e), lam, target, tangent=False)
                kkt[:na, c] = (rp.residual[sm.active] - rm.residual[sm.active]) / (2 * h)
            kkt[:na, na:] = ev.phi_q[:, sm.active].T
            kkt[na:, :na] = ev.phi_q[:, sm.active]
            step = -np.linalg.solve(kkt, r)
            dv = np.zeros(sm.nv)
            dv[sm.active] = step[:na]
            q = pin.integrate(sm.model, q, dv)
            lam = lam + step[na:]
        else:
            raise RuntimeError("FD Newton did not converge")


def _once(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def interleaved(fns, repeat: int) -> list[float]:
    """Median wall time of each function, the runs interleaved (shared noise)."""
    runs: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            runs[k].append(_once(fn))
    return [statistics.median(r) for r in runs]


def assembly_timings(sm: mp.SuspensionModel, n: int = 400) -> tuple[float, float]:
    """Seconds per exact assembly (residual, Jacobian, tangent) at one equilibrium: one
    configuration alone (no batch axis) and per configuration inside a batch of 171."""
    sd = sm.create_data()
    eq = mp.solve_equilibrium(sm, sd, 0.03)
    kern = sm.kernel
    jw, rot, tr = gather(kern, sm.model, sd.data, np.repeat(eq.q[None], 171, axis=0))
    lam, z = np.repeat(eq.lam[None], 171, axis=0), np.zeros(171)
    t1, tb = interleaved(
        [
            lambda: [assemble(kern, jw[0], rot[0], tr[0], eq.lam, 0.0) for _ in range(n)],
            lambda: [assemble(kern, jw, rot, tr, lam, z) for _ in range(n // 50)],
        ],
        7,
    )
    return t1 / n, tb / (n // 50) / 171


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args()
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    travel = mp.travel_grid("-80:90:1")
    for mode in ("compliant", "kinematic"):
        sm = mp.build_model(spec, mode=mode)
        res = mp.sweep(sm, travel)  # warm-up
        load = prototype_sweep(sm, travel)
        assert np.allclose(load, res.values["wheel_load"], rtol=1e-7, atol=1e-6)
        t_fast, t_proto = interleaved(
            [lambda sm=sm: mp.sweep(sm, travel), lambda sm=sm: prototype_sweep(sm, travel)],
            args.repeat,
        )
        t_fd = statistics.median(_once(lambda sm=sm: fd_newton_sweep(sm, travel)) for _ in range(3))
        print(
            f"{mode:>9}: {travel.size} positions  sweep {t_fast * 1e3:7.1f} ms "
            f"({t_fast / travel.size * 1e6:6.1f} us/position, "
            f"{res.iterations.sum() / travel.size:.2f} iterations/position)   "
            f"one-by-one prototype {t_proto * 1e3:7.1f} ms   ratio sweep/prototype "
            f"{t_fast / t_proto:4.2f}   FD-tangent Newton {t_fd * 1e3:7.1f} ms "
            f"({t_fd / t_fast:5.1f}x the sweep)"
        )
        t_one, t_b = assembly_timings(sm)
        print(
            f"{'':>9}  exact assembly per configuration: alone {t_one * 1e6:6.1f} us   "
            f"in a batch of 171 {t_b * 1e6:6.1f} us"
        )


if __name__ == "__main__":
    main()
