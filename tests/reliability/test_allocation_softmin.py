"""Tolerance allocation: the Kreisselmeier-Steinhauser soft minimum."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reliability import (
    InputError,
    ks_min,
)


@pytest.mark.parametrize("rho", [5.0, 300.0, 1e6])
def test_ks_min_bounds_and_gradient(rho) -> None:
    rng = np.random.default_rng(7)
    values = rng.uniform(0.9, 1.0, size=(4, 6))
    ks, w = ks_min(values, rho)
    m = values.min(axis=1)
    assert np.all(ks <= m + 1e-15)
    assert np.all(ks >= m - math.log(6) / rho - 1e-15)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=1e-14)
    assert np.all(w >= 0.0)
    h = 1e-7 / max(rho, 1.0) ** 0.5
    for j in range(6):
        vp, vm = values.copy(), values.copy()
        vp[:, j] += h
        vm[:, j] -= h
        fd = (ks_min(vp, rho)[0] - ks_min(vm, rho)[0]) / (2 * h)
        np.testing.assert_allclose(w[:, j], fd, atol=1e-6)


def test_ks_min_edge_cases() -> None:
    # Equal values: the lower bound is attained exactly.
    ks, w = ks_min(np.full(4, 0.5), 10.0)
    assert ks == pytest.approx(0.5 - math.log(4) / 10.0, rel=1e-14)
    np.testing.assert_allclose(w, 0.25)
    # No overflow with the log-sum-exp shift (rho R ~ 1e9).
    ks, _ = ks_min(np.array([1e3, 2e3]), 1e6)
    assert ks == 1e3
    ks, w = ks_min(np.array([0.3, 0.1, 0.2]), math.inf)
    assert ks == 0.1
    np.testing.assert_array_equal(w, [0.0, 1.0, 0.0])
    with pytest.raises(InputError, match="rho must be > 0"):
        ks_min([1.0, 2.0], 0.0)
    with pytest.raises(InputError, match="non-empty"):
        ks_min(np.zeros((2, 0)), 1.0)
