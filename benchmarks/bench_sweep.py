"""Benchmark: the 171-position compliant sweep (-80..+90 mm, 1 mm) of the bundled strut.

Prints the time per sweep and per position for the production solver (analytic tangent,
tangent predictor, chord steps) and, measured in the same run, for a Newton solver whose
tangent is taken by central finite differences of the residual (the baseline), and the ratio.
Then the exact assembly (residual, Jacobian, tangent) at one configuration by the
single-configuration kernel against the batched one called with a batch of one (why both
exist). Medians of repeated runs. Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_sweep.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

import macpherson as mp
from macpherson.equilibrium import evaluate, wheel_centre_height
from macpherson.kinetics import assemble, gather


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


def timed(fn, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def assembly_timings(sm: mp.SuspensionModel, n: int = 2000) -> tuple[float, float]:
    """Seconds per exact assembly at one equilibrium: ``Kernel.evaluate`` and
    ``evaluate_batch`` with B = 1 (same kinematics, computed once)."""
    sd = sm.create_data()
    eq = mp.solve_equilibrium(sm, sd, 0.03)
    kern, z = sm.kernel, np.array([0.0])
    jw, rot, tr = gather(kern, sm.model, sd.data, eq.q[None])
    lam = eq.lam[None]
    t_single = timed(lambda: [evaluate(sm, sd, eq.q, eq.lam, 0.0) for _ in range(n)], 5)
    t_batch = timed(lambda: [assemble(kern, jw, rot, tr, lam, z) for _ in range(n)], 5)
    return t_single / n, t_batch / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=11)
    args = ap.parse_args()
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    travel = mp.travel_grid("-80:90:1")
    for mode in ("compliant", "kinematic"):
        sm = mp.build_model(spec, mode=mode)
        mp.sweep(sm, travel)  # warm-up
        t_fast = timed(lambda sm=sm: mp.sweep(sm, travel), args.repeat)
        t_fd = timed(lambda sm=sm: fd_newton_sweep(sm, travel), max(3, args.repeat // 4))
        res = mp.sweep(sm, travel)
        print(
            f"{mode:>9}: {travel.size} positions  analytic {t_fast * 1e3:7.1f} ms "
            f"({t_fast / travel.size * 1e6:6.1f} us/position, "
            f"{res.iterations.sum() / travel.size:.2f} iterations/position)   "
            f"FD-tangent Newton {t_fd * 1e3:7.1f} ms   ratio {t_fd / t_fast:5.1f}x"
        )
        t_one, t_b1 = assembly_timings(sm)
        print(
            f"{'':>9}  assembly: Kernel.evaluate {t_one * 1e6:6.1f} us   "
            f"evaluate_batch(B=1) {t_b1 * 1e6:6.1f} us   ratio {t_b1 / t_one:4.2f}x"
        )


if __name__ == "__main__":
    main()
