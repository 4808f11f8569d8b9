"""Benchmark: the axle events of the bundled strut axle (both corners, the bar coupled
exactly), CPU time per event and per position, in both modes.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_axle.py``.
"""

from __future__ import annotations

import time

import numpy as np

from macpherson.axle.description import load_axle
from macpherson.axle.events import axle_event
from macpherson.axle.model import build_axle

EVENTS = (
    ("parallel", np.linspace(-0.08, 0.09, 18)),
    ("opposite", np.linspace(-0.06, 0.06, 13)),
    ("single", np.linspace(-0.06, 0.06, 13)),
    ("roll", np.radians(np.arange(-3.0, 3.01, 0.5))),
    ("steer", np.linspace(-0.04, 0.04, 17)),
)


def main() -> None:
    ax = load_axle()
    for mode in ("compliant", "kinematic"):
        am = build_axle(ax, mode=mode)
        for event, values in EVENTS:
            t = time.process_time()
            axle_event(am, event, values)
            dt = time.process_time() - t
            print(
                f"{mode:10s} {event:9s} {values.size:3d} positions: {dt:6.2f} s CPU, "
                f"{dt / values.size * 1e3:6.1f} ms per position"
            )


if __name__ == "__main__":
    main()
