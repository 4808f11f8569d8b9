"""The sweep's anchors: solved in one batch from the design's tangent predictor, with the
outward marching as the fallback (a failed batch, or a solution that strays from its
predictor); both give the same equilibria to solver precision."""

from __future__ import annotations

import numpy as np
import pytest

import macpherson as mp
from macpherson.characteristics.registry import names
from macpherson.solve import sweep as sweep_module

GRID = mp.travel_grid("-80:90:1")


@pytest.fixture(scope="module", params=["compliant", "kinematic"])
def strut(request, strut_spec):
    sm = mp.build_model(strut_spec, mode=request.param)
    return sm, mp.sweep(sm, GRID)


#: Built on the travel derivative, which comes from the factorization at each position's last
#: evaluated iterate (within one step of the solution): 1e-7 relative to the derivative at
#: the solution itself with either anchor scheme, so the two agree to that, not to 1e-9.
ON_DERIVATIVE = {"wheel_rate"} | set(names(source="screw"))


def _same(a: mp.SweepResult, b: mp.SweepResult) -> None:
    assert np.max(np.abs(a.q - b.q)) < 1e-12
    for key, val in a.values.items():
        ref = b.values[key]
        if key in ON_DERIVATIVE:
            scale = np.max(np.abs(ref[np.isfinite(ref)]), initial=0.0)
            assert np.allclose(val, ref, rtol=0.0, atol=1e-6 * scale, equal_nan=True), key
        else:
            assert np.allclose(val, ref, rtol=1e-9, atol=1e-12, equal_nan=True), key
    assert a.warnings == b.warnings


def test_anchors_in_one_batch(monkeypatch, strut):
    sm, ref = strut
    calls = []
    real = sweep_module._newton_batch  # every batched Newton of a sweep

    def spy(sm_, sd, travel, idx, *args):
        calls.append(idx.size)
        return real(sm_, sd, travel, idx, *args)

    monkeypatch.setattr(sweep_module, "_newton_batch", spy)
    _same(mp.sweep(sm, GRID), ref)
    assert calls == [6, GRID.size - 6]  # the six anchors at once, then all other positions


@pytest.mark.parametrize("why", ["strays", "fails"])
def test_marching_fallback_gives_the_same_sweep(monkeypatch, strut, why):
    sm, ref = strut
    if why == "strays":  # every solution then counts as strayed from its predictor
        monkeypatch.setattr(sweep_module, "ANCHOR_PREDICTOR_TRUST", 0.0)
    else:
        real = sweep_module._solve_batch

        def fail_first(sm_, sd, travel, idx, starts, *args):
            if not getattr(fail_first, "done", False):
                fail_first.done = True
                raise mp.ConvergenceError("batched Newton failed", travel=float(travel[idx[0]]))
            return real(sm_, sd, travel, idx, starts, *args)

        monkeypatch.setattr(sweep_module, "_solve_batch", fail_first)
    _same(mp.sweep(sm, GRID), ref)
