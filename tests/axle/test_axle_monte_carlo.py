"""Monte Carlo on the full nonlinear axle: against MVFO, independent of the workers, and
the retry by continuation of samples that fail their first solve."""

from __future__ import annotations

import numpy as np
import pytest

from macpherson.axle.description import load_axle
from macpherson.axle.events import event_states
from macpherson.axle.monte_carlo import (
    axle_context,
    axle_mc_chunk,
    axle_monte_carlo_at,
    axle_state_values,
)
from macpherson.axle.reliability import axle_travel_reliability
from macpherson.axle.solve import AxleSolver
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables
from macpherson.exceptions import AssemblyError, ConvergenceError, ModelError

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


#: Tolerances 30 times the file's: some samples' Newton from the nominal state diverges.
WIDE = 30.0


@pytest.fixture(scope="module")
def wide():
    spec = load_axle()
    atol = load_axle_tolerances(spec)
    t = WIDE * np.array([v.tolerance for v in atol.variables])
    ctx = axle_context(spec, atol, "compliant", True, (-0.08,), (0.0,))
    return spec, atol, t, ctx


def _sample_designs(ctx, x):
    am, maps, nl = ctx["am"], ctx["maps"], ctx["atol"].n_left
    return maps[0].apply(am.left.q0, x[:nl]), maps[1].apply(am.right.q0, x[nl:])


def test_a_sample_that_fails_its_first_solve_is_retried_by_continuation(wide):
    """With wide tolerances a sample whose solve from the nominal state at -80 mm really
    fails is solved by continuation from the nominal design; its value is the one an
    independent path reaches (continuation in travel from its own design at 0 mm)."""
    _, _, t, ctx = wide
    am = ctx["am"]
    x, vals, failed, retried = axle_mc_chunk(
        ctx, np.random.SeedSequence(2), 6, ("total_toe", "roll_steer"), t
    )
    assert retried[:, 0].tolist() == [False, False, False, True, False, False]
    assert not failed.any() and np.isfinite(vals[:, 0, 0]).all()
    solver = AxleSolver(am, designs=_sample_designs(ctx, x[3]))
    solver.last = ctx["nominal"][0]
    with pytest.raises((AssemblyError, ConvergenceError)):  # the first attempt fails
        solver.solve(-0.08, -0.08)
    path = np.linspace(0.0, -0.08, 17)
    _, _, states = event_states(
        AxleSolver(am, designs=_sample_designs(ctx, x[3])), "parallel", path
    )
    want = axle_state_values(am, states[-1], ctx["features"])["total_toe"]
    assert vals[3, 0, 0] == pytest.approx(want, abs=1e-10)


def test_roll_event_retried_and_still_failing(wide):
    """The roll event's retry: sample 4's design state is reached by continuation (its roll
    steer finite), sample 5 fails even so (NaN, counted as failed); the other samples are
    not retried."""
    _, _, t, ctx = wide
    _, vals, failed, retried = axle_mc_chunk(
        ctx, np.random.SeedSequence(0), 6, ("total_toe", "roll_steer"), t
    )
    assert retried[:, 1].tolist() == [False] * 4 + [True, True]
    assert failed[:, 1].tolist() == [False] * 5 + [True]
    assert np.isfinite(vals[4, 1, 1]) and np.isnan(vals[5, 1, 1])


def test_retries_are_counted_and_do_not_depend_on_the_workers(wide):
    spec, atol, t, _ = wide
    lim = {"total_toe": ([-0.08], np.array([-0.02]), np.array([0.02]))}
    runs = [
        axle_monte_carlo_at(spec, atol, lim, n_samples=6, chunk=3, seed=3, tolerances=t, **kw)[
            "total_toe"
        ][0]
        for kw in ({"workers": 1}, {"workers": 2, "executor": "processes"})
    ]
    for e in runs:
        assert (e.retried_samples, e.failed_samples, e.n_samples) == (3, 1, 6)
        assert e.sampled_dict()["retried_samples"] == 3
    assert runs[0].reliability == runs[1].reliability
    assert runs[0].details["mean"] == runs[1].details["mean"]
