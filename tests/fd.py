"""Central finite differences on the configuration manifold (tests only)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def tangent_fd(model: pin.Model, q: np.ndarray, fun, h: float = 1e-6) -> np.ndarray:
    """d fun / dv by central differences along each tangent direction (integrate)."""
    cols = []
    for i in range(model.nv):
        e = np.zeros(model.nv)
        e[i] = h
        fp = np.asarray(fun(pin.integrate(model, q, e)), float)
        fm = np.asarray(fun(pin.integrate(model, q, -e)), float)
        cols.append((fp - fm) / (2 * h))
    return np.stack(cols, axis=-1)


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b|."""
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
