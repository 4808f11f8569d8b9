"""OpenTURNS interop: the exported function, distribution and FORM agree with ours."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reliability import (
    GaussianCopula,
    InputError,
    IntervalEvent,
    LimitState,
    LogNormal,
    Normal,
    RandomVector,
    TruncatedNormal,
    Uniform,
    UniformBall,
    form,
    mvfo,
)
from reliability import usecases as uc

ot = pytest.importorskip("openturns")
interop = pytest.importorskip("reliability.openturns_interop")

NAMES = ("R", "S", "T", "W", "V")
RV = RandomVector(
    (
        LogNormal(10.0, 2.0, "R"),
        Uniform(2.0, 6.0, "S"),
        Normal(1.0, 0.5, "T"),
        TruncatedNormal(0.5, 0.2, 0.2, 0.9, "W"),
        TruncatedNormal(0.0, 0.3, low=-0.1, name="V"),
    ),
    copula=GaussianCopula.from_pairs(NAMES, {("R", "S"): 0.5, ("T", "W"): -0.3, ("R", "V"): 0.2}),
)


def _limit_state() -> LimitState:
    def g(x: np.ndarray) -> float:
        return float(x[0] - x[1] * x[2] - 2.0 * x[3] - x[4] ** 2)

    def grad(x: np.ndarray) -> np.ndarray:
        return np.array([1.0, -x[2], -x[1], -2.0, -2.0 * x[4]])

    return LimitState(g, grad, name="g")


def test_distribution_matches_marginals_and_transform() -> None:
    dist = interop.to_openturns_distribution(RV)
    assert list(dist.getDescription()) == list(NAMES)
    x = RV.sample(50, 3)
    for j, var in enumerate(RV.variables):
        ot_cdf = np.array(dist.getMarginal(j).computeCDF(x[:, j : j + 1])).ravel()
        np.testing.assert_allclose(ot_cdf, var.cdf(x[:, j]), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.array(dist.getMean()), RV.mean, rtol=1e-9)
    # OpenTURNS' generalized Nataf transform is our u = L^-1 Phi^-1(F(x))
    transform = dist.getIsoProbabilisticTransformation()
    np.testing.assert_allclose(np.array(transform(x)), RV.to_u(x), atol=1e-7)


def test_function_value_and_exact_gradient() -> None:
    ls = _limit_state()
    fn = interop.to_openturns_function(ls, 5)
    x = RV.mean
    assert fn(x)[0] == pytest.approx(ls(x))
    np.testing.assert_allclose(np.array(fn.gradient(x)).ravel(), ls.gradient(x))
    calls = ls.n_calls
    fn(RV.sample(10, 1))
    assert ls.n_calls == calls + 10


def test_openturns_form_equals_ours() -> None:
    ours = form(_limit_state(), RV, on_failure="raise")
    event = interop.to_openturns_event(_limit_state(), RV)
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(200)
    solver.setMaximumAbsoluteError(1e-12)
    solver.setMaximumResidualError(1e-12)
    solver.setMaximumConstraintError(1e-12)
    solver.setStartingPoint([0.0] * RV.dim)  # the median point, as our FORM's default u0
    try:
        algo = ot.FORM(solver, event)
    except TypeError:  # OpenTURNS < 1.24 wants a physical starting point
        algo = ot.FORM(solver, event, RV.to_x(np.zeros(RV.dim)))
    algo.run()
    theirs = algo.getResult()
    assert theirs.getHasoferReliabilityIndex() == pytest.approx(ours.beta, rel=1e-6)
    np.testing.assert_allclose(
        np.array(theirs.getPhysicalSpaceDesignPoint()), ours.x_star, rtol=1e-5, atol=1e-7
    )
    assert theirs.getEventProbability() == pytest.approx(ours.pf, rel=1e-5)
    assert math.isfinite(ours.beta) and ours.beta > 1.0


def test_interval_events_for_openturns() -> None:
    # an upper-tail event: OpenTURNS' FORM on the exported threshold event equals ours; a
    # two-sided one is a UnionEvent whose OpenTURNS Monte Carlo covers our exact MVFO value
    # (R - S linear and Gaussian)
    ls = _limit_state()
    upper = float(ls(RV.mean)) + 3.0
    ev = IntervalEvent(ls, upper=upper)
    ours = form(ev, RV, on_failure="raise")
    solver = ot.AbdoRackwitz()
    solver.setStartingPoint([0.0] * RV.dim)
    try:
        algo = ot.FORM(solver, interop.to_openturns_event(ev, RV))
    except TypeError:  # OpenTURNS < 1.24 wants a physical starting point
        algo = ot.FORM(solver, interop.to_openturns_event(ev, RV), RV.to_x(np.zeros(RV.dim)))
    algo.run()
    assert algo.getResult().getHasoferReliabilityIndex() == pytest.approx(ours.beta, rel=1e-5)
    rs, rv2, _ = uc.r_minus_s()
    two = IntervalEvent(rs, lower=3.0, upper=8.0)
    union = interop.to_openturns_event(two, rv2)
    assert isinstance(union, ot.UnionEvent)
    ot.RandomGenerator.SetSeed(1)
    mc = ot.ProbabilitySimulationAlgorithm(union, ot.MonteCarloExperiment())
    mc.setMaximumOuterSampling(20000)
    mc.setBlockSize(10)
    mc.setMaximumCoefficientOfVariation(0.02)
    mc.run()
    res = mc.getResult()
    exact = mvfo(two, rv2).pf
    p, half = res.getProbabilityEstimate(), 0.5 * res.getConfidenceLength(0.999)
    assert p - half <= exact <= p + half and half < 0.1 * exact


def test_blocks_are_refused() -> None:
    with pytest.raises(InputError, match=r"random block 'gap\[1\]'... \(UniformBall\) has no"):
        interop.to_openturns_distribution(RandomVector((UniformBall(1.0, 2, name="gap"),)))
    with pytest.raises(InputError, match=r"dim must be an integer >= 1, got dim=0"):
        interop.to_openturns_function(_limit_state(), 0)
