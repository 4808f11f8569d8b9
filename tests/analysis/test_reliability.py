"""Suspension reliability: MVFO against nonlinear Monte Carlo and FORM, reproducibility
whatever the number of workers, whole-travel estimates, the CLI and its JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import reliability as ra
from macpherson.cli.main import main
from macpherson.description.tolerances import load_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel

from ..conftest import URDF_DIR

URDF = URDF_DIR / "macpherson.urdf"
TOL = URDF_DIR / "macpherson.tolerances.toml"
GRID = mp.travel_grid("-80:90:34")


@pytest.fixture(scope="module")
def setup(strut_spec):
    tol = load_tolerances(TOL, strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    sens = sensitivity_sweep(sm, tol, GRID)
    return sm, tol, sens, ra.mvfo_over_travel(sens)


def test_mvfo_matches_eq29(setup):
    """R = Phi(beta_up) + Phi(beta_low) - 1 with beta = band / sigma (eq. 26-31)."""
    from scipy.stats import norm

    _, tol, sens, tr = setup
    for name, t in tr.items():
        sd = sens.std(name)
        assert np.allclose(t.std, sd)
        band = tol.limit(name).band
        assert np.allclose(t.reliability, 2 * norm.cdf(band / sd) - 1, rtol=1e-12)
        assert t.importance.sum(axis=1) == pytest.approx(np.ones(GRID.size))


def test_mvfo_vs_nonlinear_monte_carlo_and_form(setup):
    """At the toe minimum: MVFO and FORM inside the 99.9 % CI of Monte Carlo on the full
    model (every sample re-solves the equilibrium)."""
    sm, tol, sens, tr = setup
    t = tr["toe"]
    i = t.min_index
    lim = {"toe": (t.nominal[[i]] - t.band, t.nominal[[i]] + t.band)}
    mc = ra.monte_carlo_at(
        URDF, TOL, [GRID[i]], lim, n_samples=1500, seed=3, workers=1, confidence=0.999
    )["toe"][0]
    assert mc.ci[0] <= t.min_value <= mc.ci[1]
    pm = PositionModel(sm, tol, GRID[i], q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i])
    form = ra.form_at(pm, "toe", *(v[0] for v in lim["toe"]))[0]
    assert form.converged
    assert mc.ci[0] <= form.reliability <= mc.ci[1]
    # the limit state is nearly linear: FORM close to MVFO
    assert form.reliability == pytest.approx(t.min_value, abs=5e-3)


def test_monte_carlo_reproducible_across_workers(setup):
    _, _, _, tr = setup
    t = tr["camber"]
    lim = {"camber": (t.nominal[[0]] - t.band, t.nominal[[0]] + t.band)}
    kw = dict(n_samples=120, seed=11, chunk=40)
    a = ra.monte_carlo_at(URDF, TOL, [GRID[0]], lim, workers=1, **kw)["camber"][0]
    b = ra.monte_carlo_at(URDF, TOL, [GRID[0]], lim, workers=2, **kw)["camber"][0]
    c = ra.monte_carlo_at(URDF, TOL, [GRID[0]], lim, workers=2, **{**kw, "seed": 12})
    assert a.reliability == b.reliability and a.details == b.details
    assert c["camber"][0].details != a.details


def test_whole_travel_below_pointwise_minimum(setup):
    _, _, sens, tr = setup
    lin = ra.whole_travel_linear(sens, tr, n_samples=50_000, seed=1)
    for name, e in lin.items():
        assert (
            e.reliability
            <= tr[name].min_value
            + 3 * np.sqrt(tr[name].min_value * (1 - tr[name].min_value) / e.n_samples)
            + 1e-12
        )


def test_relative_needs_design_sensitivity(setup):
    _, _, sens, _ = setup
    with pytest.raises(mp.ModelError, match="relative=True needs design_sensitivity"):
        ra.mvfo_over_travel(sens, relative=True)


def test_cli_reliability_json(tmp_path, capsys):
    js = tmp_path / "r.json"
    assert main(["reliability", "--travel=-80:90:34", "--method", "mvfo", "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "paper: 0.963 at -80 mm" in out
    d = json.loads(js.read_text())
    assert len(d["toe"]["reliability_mvfo"]) == GRID.size
    assert set(d["toe"]["min_mvfo"]) == {"value", "ppm", "cpk", "travel_mm"}
    assert "whole_travel_linear" in d["camber"]


def test_cli_reliability_mc(tmp_path, capsys):
    js = tmp_path / "r.json"
    assert (
        main(
            [
                "reliability",
                "--travel=-80:90:85",
                "--method",
                "mc",
                "--samples",
                "60",
                "--whole-samples",
                "4",
                "--workers",
                "1",
                "--no-progress",
                "--json",
                str(js),
            ]
        )
        == 0
    )
    d = json.loads(js.read_text())
    assert "reliability_mc" in d["toe"] and "ci" in d["toe"]["min_mc"]
    assert d["toe"]["whole_travel_mc"]["samples"] == 4


def test_cli_reliability_bad_args(capsys):
    with pytest.raises(SystemExit):
        main(["reliability", "--samples", "0"])
    assert "must be a positive integer" in capsys.readouterr().err


def test_envelope_designs_move_by_three_sigma(setup):
    """The +-3 sigma envelope designs (MVFO most probable points) shift the characteristic by
    +-3 first-order sigma at its worst position, on the full nonlinear model."""
    from macpherson.sensitivity.perturbed import design_sweep, envelope_designs

    sm, tol, sens, tr = setup
    env = envelope_designs(sens, ("toe",))
    i = int(np.argmax(sens.std("toe")))
    sd = sens.std("toe")[i]
    for label, sign in (("toe +3 sigma", 1.0), ("toe -3 sigma", -1.0)):
        res = design_sweep(sm, tol, GRID, env[label])
        shift = res.values["toe"][i] - sens.sweep.values["toe"][i]
        assert shift == pytest.approx(sign * 3 * sd, rel=0.02)
        # the design sits at 3 sigma in standard space: |u| = 3
        u = env[label] / tol.sigma()
        assert np.linalg.norm(u) == pytest.approx(3.0, rel=1e-12)


def test_batched_monte_carlo_solves_equal_single(setup):
    """The Monte Carlo chunks solve all their samples in one batched Newton: the same values
    as one-by-one solves, to solver precision."""
    from macpherson.sensitivity.perturbed import random_vector

    sm, tol, sens, tr = setup
    pm = PositionModel(sm, tol, GRID[0], q_guess=sens.sweep.q[0], lam_guess=sens.sweep.lam[0])
    x = random_vector(tol, None, pm.map).sample(40, np.random.default_rng(5))
    batch = pm.values_batch(x)
    for i in range(0, 40, 7):
        one = pm.values(x[i])
        for name in ("toe", "camber", "caster"):
            assert batch[name][i] == pytest.approx(one[name], abs=1e-11)
        assert batch["wheel_load"][i] == pytest.approx(one["wheel_load"], rel=1e-9)
