"""Central finite differences (tests only): of any function of a vector, and on the
configuration manifold."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def central_columns(fun, x: np.ndarray, h) -> np.ndarray:
    """d fun / dx by central differences, one column per coordinate of ``x`` (stacked on the
    last axis: ``(*fun(x).shape, x.size)``), step ``h`` (a number, or one per coordinate)."""
    x = np.asarray(x, float)
    steps = np.broadcast_to(np.asarray(h, float), x.shape)
    cols = []
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = steps[j]
        fp = np.asarray(fun(x + e), float)
        cols.append((fp - np.asarray(fun(x - e), float)) / (2 * steps[j]))
    return np.stack(cols, axis=-1)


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
