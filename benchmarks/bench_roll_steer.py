"""Benchmark: roll steer's exact design sensitivities over the roll event of the bundled
axle (all tolerance components of both sides), CPU time per roll angle in both modes, and
FORM of the roll-steer specification on the nonlinear axle at its MVFO minimum
(:class:`~macpherson.axle.roll_model.AxleRollModel`: each iterate's own roll event).

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_roll_steer.py``.
"""

from __future__ import annotations

import time

import numpy as np

from macpherson.analysis.position_reliability import form_at
from macpherson.axle.description import load_axle
from macpherson.axle.reliability import axle_mvfo
from macpherson.axle.roll_model import AxleRollModel
from macpherson.axle.roll_sensitivity import roll_steer_sensitivity
from macpherson.axle.sensitivity import build_axle_sensitivity_model
from macpherson.axle.tolerances import load_axle_tolerances

ROLL = np.radians(np.arange(-3.0, 3.01, 0.5))


def main() -> None:
    spec = load_axle()
    atol = load_axle_tolerances(spec)
    for mode in ("compliant", "kinematic"):
        am = build_axle_sensitivity_model(spec, atol, mode=mode)
        t = time.process_time()
        sens = roll_steer_sensitivity(am, atol, ROLL)
        dt = time.process_time() - t
        print(
            f"{mode:10s} roll steer sensitivities, {ROLL.size} angles x "
            f"{len(atol.components)} components: {dt:6.2f} s CPU, "
            f"{dt / ROLL.size * 1e3:6.1f} ms per angle"
        )
        tr = axle_mvfo(sens)["roll_steer"]
        i = tr.min_index
        nom = float(tr.nominal[i])
        t = time.process_time()
        e = form_at(
            AxleRollModel(am, atol, float(ROLL[i])), "roll_steer", nom - tr.band, nom + tr.band
        )[0]
        dt = time.process_time() - t
        print(
            f"{mode:10s} FORM of roll steer at {np.degrees(ROLL[i]):+.1f} deg: R = "
            f"{e.reliability:.4f} (MVFO {tr.reliability[i]:.4f}), {e.n_samples} limit-state "
            f"calls, {dt:6.2f} s CPU"
        )


if __name__ == "__main__":
    main()
