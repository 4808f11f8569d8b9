"""MVFO of the axle specifications against the first-order formula written out."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from macpherson.axle.description import load_axle
from macpherson.axle.reliability import axle_travel_reliability, axle_whole_travel_linear
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables

TRAVEL = np.array([-0.04, 0.0, 0.04])
ROLL = np.radians([0.0, 2.0])
VARS = ("tie_rod_length", "lower_arm_Fy", "ball_B_clearance", "cyl_D_conical_clearance")


def _atol(spec, **kw):
    return select_axle_variables(load_axle_tolerances(spec, **kw), only=VARS)


@pytest.mark.parametrize("rho", [0.0, 0.6])
def test_axle_mvfo_is_the_first_order_formula_with_the_side_correlation(rho):
    spec = load_axle()
    atol = _atol(spec, side_correlation=rho)
    sweeps, tr = axle_travel_reliability(spec, atol, TRAVEL, mode="kinematic", bar=False, roll=ROLL)
    assert set(tr) == {"total_toe", "cross_camber", "cross_caster", "roll_steer"}
    assert np.array_equal(tr["roll_steer"].travel, ROLL)  # the roll event's abscissa
    grads = {**sweeps[0].gradient, **sweeps[1].gradient}
    sig = atol.sigma()  # the bundled file: normal variables, sigma = T / 3
    nl = atol.n_left
    sign = dict(atol.mirror) if rho else {}
    names = atol.right.component_names
    for name, t in tr.items():
        g = grads[name]
        var = (g**2 * sig**2).sum(axis=1)
        for k, c in enumerate(names):
            var += 2.0 * rho * sign.get(c, 0.0) * g[:, k] * g[:, nl + k] * sig[k] * sig[nl + k]
        std = np.sqrt(var)
        band = atol.axle_limit(name).band
        assert np.allclose(t.std, std, rtol=1e-12)
        assert np.allclose(t.reliability, 2.0 * norm.cdf(band / std) - 1.0, rtol=1e-10)
        assert np.allclose(t.importance.sum(axis=1), 1.0)
    # a positive (mirrored) correlation adds the two sides' toe-in, cancels in cross camber
    if rho:
        ind = axle_travel_reliability(
            spec, _atol(spec), TRAVEL, mode="kinematic", bar=False, roll=ROLL
        )[1]
        assert tr["total_toe"].std[0] > ind["total_toe"].std[0]
        assert tr["cross_camber"].std[0] < ind["cross_camber"].std[0]


def test_whole_travel_linear_is_below_the_pointwise_minimum():
    spec = load_axle()
    atol = _atol(spec)
    sweeps, tr = axle_travel_reliability(spec, atol, TRAVEL, mode="kinematic", bar=False, roll=ROLL)
    sens = sweeps[0]
    tr = {n: t for n, t in tr.items() if n in sens.gradient}
    whole = axle_whole_travel_linear(sens, tr, n_samples=40_000, seed=1)
    for name, e in whole.items():
        lo, hi = e.ci
        assert lo <= tr[name].min_value + 0.01  # all positions at once: at most the minimum
        assert 0.0 <= e.reliability <= 1.0
