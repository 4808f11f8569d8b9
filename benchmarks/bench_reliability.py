"""Benchmark: reliability of toe at the strut's worst position, ours against OpenTURNS.

* Our nonlinear Monte Carlo throughput (equilibrium solves per second: one position model,
  serial; and `monte_carlo_at` over 2 local processes).
* Peer comparison on the same limit state (the full nonlinear model, exact gradient): our MVFO,
  FORM and Monte Carlo beside OpenTURNS' TaylorExpansionMoments, FORM (Abdo-Rackwitz) and
  Monte Carlo on an `ot.PythonFunction` wrapping our model with our gradient. Prints the
  agreement (beta, relative) and the time ratio. OpenTURNS is a benchmark dependency only:
  ``pip install openturns``.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_reliability.py``.
"""

from __future__ import annotations

import time

import numpy as np

import macpherson as mp
import reliability as rel
from macpherson.analysis import reliability as ra
from macpherson.description.tolerances import load_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel, random_vector


def main() -> None:
    urdf, tolf = mp.bundled("macpherson.urdf"), mp.bundled("macpherson.tolerances.toml")
    spec = mp.load_spec(urdf)
    tol = load_tolerances(tolf, spec)
    sm = build_sensitivity_model(spec, tol)
    grid = mp.travel_grid("-80:90:1")
    sens = sensitivity_sweep(sm, tol, grid)
    tr = ra.mvfo_over_travel(sens)["toe"]
    i = tr.min_index
    pm = PositionModel(
        sm, tol, float(grid[i]), q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i]
    )
    rv = random_vector(tol, None, pm.map)
    upper = float(tr.nominal[i] + tr.band)
    print(
        f"toe at {grid[i] * 1e3:+.0f} mm, upper tail g = {upper:.6f} - toe(x), "
        f"{len(tol.components)} random components"
    )

    # --- throughput -----------------------------------------------------------------
    x = rv.sample(3000, np.random.default_rng(0))
    t = time.perf_counter()
    for row in x[:1000]:
        pm.values(row)
    one_by_one = 1000 / (time.perf_counter() - t)
    t = time.perf_counter()
    pm.values_batch(x)
    serial = x.shape[0] / (time.perf_counter() - t)
    lim = {"toe": (tr.nominal[[i]] - tr.band, tr.nominal[[i]] + tr.band)}
    n = 6000
    t = time.perf_counter()
    ra.monte_carlo_at(
        urdf,
        tolf,
        [grid[i]],
        lim,
        n_samples=n,
        seed=0,
        workers=2,
        guesses=[(sens.sweep.q[i], sens.sweep.lam[i])],
    )
    two = n / (time.perf_counter() - t)
    print(
        f"nonlinear Monte Carlo: {one_by_one:7.0f} solves/s one by one, {serial:7.0f} "
        f"batched (one core), {two:7.0f} with 2 processes (monte_carlo_at, start-up included)"
    )

    # --- ours -------------------------------------------------------------------------
    def g(xx):
        return upper - pm.values(xx)["toe"]

    def dg(xx):
        return -pm.values_and_gradients(xx)[1]["toe"]

    ls = rel.LimitState(g, dg, name="toe upper")
    t = time.perf_counter()
    ours_mvfo = rel.mvfo(ls, rv)
    t_mvfo = time.perf_counter() - t
    t = time.perf_counter()
    ours_form = rel.form(ls, rv, tol=1e-6)
    t_form = time.perf_counter() - t

    try:
        import openturns as ot
    except ImportError:
        print("openturns is not installed: pip install openturns for the peer comparison")
        return
    ot.Log.Show(ot.Log.NONE)
    dim = len(tol.components)

    class Toe(ot.OpenTURNSPythonFunction):
        def __init__(self):
            super().__init__(dim, 1)

        def _exec(self, xx):
            return [g(np.array(xx))]

        def _gradient(self, xx):
            return [[v] for v in dg(np.array(xx))]

    fun = ot.Function(Toe())
    marg = [ot.Normal(float(v.mean), float(v.std)) for v in rv.variables]
    dist = (
        ot.JointDistribution(marg)
        if hasattr(ot, "JointDistribution")
        else ot.ComposedDistribution(marg)
    )
    xvec = ot.RandomVector(dist)
    y = ot.CompositeRandomVector(fun, xvec)
    t = time.perf_counter()
    taylor = ot.TaylorExpansionMoments(y)
    mu, var = taylor.getMeanFirstOrder()[0], taylor.getCovariance()[0, 0]
    t_ot_mvfo = time.perf_counter() - t
    beta_ot_mvfo = mu / np.sqrt(var)
    event = ot.ThresholdEvent(y, ot.Less(), 0.0)
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(100)
    solver.setMaximumAbsoluteError(1e-8)
    solver.setMaximumConstraintError(1e-8)
    algo = ot.FORM(solver, event, dist.getMean())
    t = time.perf_counter()
    algo.run()
    t_ot_form = time.perf_counter() - t
    beta_ot_form = algo.getResult().getHasoferReliabilityIndex()
    print(
        f"MVFO beta:  ours {ours_mvfo.beta:.8f}  OpenTURNS {beta_ot_mvfo:.8f}  "
        f"rel. diff {abs(ours_mvfo.beta / beta_ot_mvfo - 1):.1e}  "
        f"time ratio OT/ours {t_ot_mvfo / t_mvfo:.1f}"
    )
    print(
        f"FORM beta:  ours {ours_form.beta:.8f}  OpenTURNS {beta_ot_form:.8f}  "
        f"rel. diff {abs(ours_form.beta / beta_ot_form - 1):.1e}  "
        f"time ratio OT/ours {t_ot_form / t_form:.1f}"
    )
    n_mc = 2000
    t = time.perf_counter()
    exp = ot.ProbabilitySimulationAlgorithm(event, ot.MonteCarloExperiment())
    exp.setMaximumOuterSampling(n_mc)
    exp.setBlockSize(1)
    exp.setMaximumCoefficientOfVariation(0.0)
    ot.RandomGenerator.SetSeed(0)
    exp.run()
    t_ot_mc = time.perf_counter() - t
    pf_ot = exp.getResult().getProbabilityEstimate()
    t = time.perf_counter()
    ours_mc = rel.monte_carlo(
        ls, rv, rng=np.random.default_rng(0), max_samples=n_mc, batch_size=n_mc, target_cov=1e-9
    )
    t_mc = time.perf_counter() - t
    print(
        f"MC pf ({n_mc} samples): ours {ours_mc.pf:.4f} [{ours_mc.ci_low:.4f}, "
        f"{ours_mc.ci_high:.4f}]  OpenTURNS {pf_ot:.4f}  (FORM pf {ours_form.pf:.4f})  "
        f"time ratio OT/ours {t_ot_mc / t_mc:.2f}"
    )


if __name__ == "__main__":
    main()
