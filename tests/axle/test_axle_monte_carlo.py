"""Monte Carlo on the full nonlinear axle: against MVFO, independent of the workers."""

from __future__ import annotations

import numpy as np
import pytest

from macpherson.axle.description import load_axle
from macpherson.axle.monte_carlo import axle_monte_carlo_at
from macpherson.axle.reliability import axle_travel_reliability
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables
from macpherson.exceptions import ModelError

VARS = ("tie_rod_length", "cyl_D_conical_clearance")


@pytest.fixture(scope="module")
def case():
    spec = load_axle()
    atol = select_axle_variables(load_axle_tolerances(spec, side_correlation=0.5), only=VARS)
    _, tr = axle_travel_reliability(
        spec, atol, np.array([0.0]), mode="kinematic", bar=False, roll=np.array([0.0])
    )
    limits = {n: (t.travel, t.nominal - t.band, t.nominal + t.band) for n, t in tr.items()}
    return spec, atol, tr, limits


@pytest.mark.slow
def test_monte_carlo_agrees_with_mvfo_for_small_tolerances(case):
    """Tolerance-sized deviations are nearly linear: the nonlinear sampled mean and std of
    each axle characteristic are MVFO's nominal and first-order std, and the sampled
    reliability's interval holds MVFO's (the side correlation included)."""
    spec, atol, tr, limits = case
    mc = axle_monte_carlo_at(
        spec, atol, limits, mode="kinematic", bar=False, n_samples=150, chunk=50, workers=1
    )
    for name in ("total_toe", "cross_camber", "roll_steer"):
        e, t = mc[name][0], tr[name]
        assert e.failed_samples == 0
        assert e.details["std"] == pytest.approx(t.std[0], rel=0.2)
        assert abs(e.details["mean"] - t.nominal[0]) < 0.3 * t.std[0]
        lo, hi = e.ci
        assert lo - 0.02 <= t.reliability[0] <= hi + 0.02


def test_monte_carlo_does_not_depend_on_the_workers(case):
    spec, atol, _, limits = case
    lim = {"total_toe": limits["total_toe"]}
    runs = [
        axle_monte_carlo_at(
            spec, atol, lim, mode="kinematic", bar=False, n_samples=12, chunk=6, seed=7, **kw
        )["total_toe"][0]
        for kw in ({"workers": 1}, {"workers": 2, "executor": "processes"})
    ]
    assert runs[0].reliability == runs[1].reliability
    assert runs[0].details["mean"] == runs[1].details["mean"]
    assert runs[0].n_samples == 12


def test_monte_carlo_errors(case):
    spec, atol, _, limits = case
    with pytest.raises(ModelError, match="no axle characteristic 'toe'"):
        axle_monte_carlo_at(spec, atol, {"toe": limits["total_toe"]}, n_samples=2)
