"""The suspension's Monte Carlo sampling (issues 16 and 13): one SamplingOptions object, Latin
hypercube and scrambled Sobol' designs with replicated (honest) intervals, results independent
of the workers."""

from __future__ import annotations

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import reliability as ra
from macpherson.analysis.sampling import DESIGNS, SamplingOptions, SamplingPlan, sampling_options
from macpherson.description.tolerances import load_tolerances
from macpherson.exceptions import ModelError

from ..conftest import URDF_DIR

URDF = URDF_DIR / "macpherson.urdf"
TOL = URDF_DIR / "macpherson.tolerances.toml"


@pytest.fixture(scope="module")
def toe_case(strut_spec):
    """The toe band at its worst MVFO position (R about 0.78: many samples outside) and a
    reference from 20,000 plain Monte Carlo samples."""
    tol = load_tolerances(TOL, strut_spec)
    tr = ra.travel_reliability(strut_spec, tol, mp.travel_grid("-80:90:10"))
    w = tr["toe"].min_travel
    lim = ra.band_limits({"toe": tr["toe"]}, [w])
    ref = ra.monte_carlo_at(strut_spec, tol, [w], lim, n_samples=20000, seed=123, workers=1)
    return strut_spec, tol, w, lim, ref["toe"][0]


def _run(case, **kw):
    spec, tol, w, lim, _ = case
    return ra.monte_carlo_at(spec, tol, [w], lim, workers=1, **kw)["toe"][0]


@pytest.mark.parametrize("design", ["lhs", "sobol"])
def test_design_interval_covers_the_reference(toe_case, design):
    """The replicated interval of an LHS / Sobol' run contains the reliability of 20,000
    plain samples for every one of 4 seeds (each run: 16 replicates of 64 samples), and the
    interval is the Student one over the replicates, not the binomial one."""
    ref = toe_case[-1]
    for seed in range(4):
        e = _run(toe_case, n_samples=1024, seed=seed, design=design)
        assert e.n_samples == 1024 and e.details["replicates"] == 16
        assert e.details["ci_method"] == "student-t over replicates"
        assert e.ci[0] < ref.reliability < e.ci[1], (seed, e.ci, ref.reliability)
        lo, hi = e.details["mean_ci"]
        rlo, rhi = ref.details["mean_ci"]
        assert lo < rhi and rlo < hi, (seed, (lo, hi), (rlo, rhi))  # means agree


def test_designs_are_narrower_than_plain_mc_on_a_smooth_output(toe_case):
    """The mean of toe (smooth in the tolerances) at the same cost, 1024 solves: LHS and
    Sobol' intervals at least 5 times narrower than plain Monte Carlo's (measured: 10-20x)."""
    plain = np.diff(_run(toe_case, n_samples=1024, seed=0).details["mean_ci"])[0]
    for design in ("lhs", "sobol"):
        for seed in range(2):
            e = _run(toe_case, n_samples=1024, seed=seed, design=design)
            width = np.diff(e.details["mean_ci"])[0]
            assert width < plain / 5, (design, seed, width, plain)


def test_random_design_is_the_binomial_interval_and_unchanged(toe_case):
    """design='random' is the former independent sampling: the same chunk seeds, the
    Clopper-Pearson interval and no replicate details."""
    spec, tol, w, lim, _ = toe_case
    a = _run(toe_case, n_samples=300, seed=4, chunk=100)
    b = _run(toe_case, options=SamplingOptions(n_samples=300, seed=4, chunk=100))
    assert a == b and "ci_method" not in a.details
    k = round(a.reliability * 300)
    assert a.ci == ra.binomial_reliability_interval(k, 300, 0.95)


def test_few_failures_widen_to_clopper_pearson(toe_case):
    """A band so wide that almost no sample falls outside: the replicates' spread is zero,
    and the interval is widened to the exact one of the pooled counts (and says so)."""
    spec, tol, w, lim, _ = toe_case
    lo, up = lim["toe"]
    wide = {"toe": (lo - 0.05, up + 0.05)}
    e = ra.monte_carlo_at(spec, tol, [w], wide, n_samples=256, design="lhs", workers=1)["toe"][0]
    assert e.reliability == 1.0
    assert "widened to clopper-pearson" in e.details["ci_method"]
    assert e.ci == ra.binomial_reliability_interval(256, 256, 0.95)


@pytest.mark.parametrize("design", ["lhs", "sobol"])
def test_design_independent_of_workers(toe_case, design):
    """Two local processes give the same estimate as one, bit for bit (same chunk size)."""
    spec, tol, w, lim, _ = toe_case
    kw = dict(n_samples=128, seed=2, design=design, replicates=4, chunk=16)
    one = ra.monte_carlo_at(spec, tol, [w], lim, workers=1, **kw)
    two = ra.monte_carlo_at(spec, tol, [w], lim, workers=2, executor="processes", **kw)
    assert one == two


def test_whole_travel_with_a_design(strut_spec):
    tol = load_tolerances(TOL, strut_spec)
    grid = mp.travel_grid("-80:90:85")
    tr = ra.travel_reliability(strut_spec, tol, grid)
    wl = ra.band_limits({"toe": tr["toe"]}, grid)
    e = ra.whole_travel_monte_carlo(
        strut_spec, tol, grid, wl, n_samples=64, design="sobol", replicates=4, workers=1
    )["toe"]
    assert e.n_samples == 64 and e.details["design"] == "sobol"
    assert e.ci[0] <= e.reliability <= e.ci[1]


def test_sobol_uses_a_power_of_two_per_replicate():
    plan = SamplingPlan.build(
        SamplingOptions(n_samples=2000, design="sobol", replicates=16).resolved(
            n_samples=0, chunk=50
        )
    )
    assert plan.per_replicate == 64 and plan.n_samples == 1024
    assert [n for _, n in plan.chunks[:3]] == [50, 14, 50]


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"n_samples": 0}, r"n_samples = 0: must be a whole number >= 1"),
        ({"seed": -1}, r"seed = -1: must be a whole number >= 0"),
        ({"design": "halton"}, r"design = 'halton': must be one of random, lhs, sobol"),
        ({"replicates": 1}, r"replicates = 1: must be a whole number >= 2"),
        ({"chunk": 2.5}, r"chunk = 2.5: must be a whole number >= 1"),
        ({"confidence": 1.0}, r"confidence = 1.0: must be a number in \(0, 1\)"),
        ({"strict": "yes"}, r"strict = 'yes': must be True or False"),
        (
            {"n_samples": 8, "design": "sobol"},
            r"n_samples = 8 with design 'sobol': needs at least one sample per replicate",
        ),
    ],
)
def test_sampling_options_errors(kw, match):
    with pytest.raises(ModelError, match=match):
        SamplingOptions(**kw)


def test_unknown_sampling_keyword_is_one_line(toe_case):
    with pytest.raises(ModelError, match=r"unknown sampling option 'samples' \(valid: n_samples"):
        _run(toe_case, samples=10)
    with pytest.raises(ModelError, match="must be a SamplingOptions"):
        sampling_options({"n_samples": 3})
    with pytest.raises(TypeError):
        SamplingOptions(100)  # keyword-only


def test_an_interrupted_design_run_keeps_its_complete_replicates():
    """Chunks 0-2 are replicate 0, 3-5 replicate 1, 6-8 replicate 2: with chunk 4 lost, the
    rows of replicate 1 do not count (a partial replicate would bias its estimate); with
    fewer than two complete replicates there is nothing honest to report."""
    opts = SamplingOptions(n_samples=30, design="lhs", replicates=3, chunk=4)
    plan = SamplingPlan.build(opts.resolved(n_samples=0, chunk=0))
    assert [n for _, n in plan.chunks] == [4, 4, 2] * 3
    done = [0, 1, 2, 3, 5, 6, 7, 8]
    keep = plan.rows_kept(done)
    rep = plan.replicate_of_rows(done)
    assert keep.size == 26 and not keep[rep == 1].any() and keep[rep != 1].all()
    inside = np.ones(int(keep.sum()), bool)
    inside[:3] = False
    r, ci, how = plan.estimate(inside, rep[keep])
    assert how["replicates"] == 2 and r == pytest.approx((0.7 + 1.0) / 2)
    with pytest.raises(KeyboardInterrupt):
        plan.estimate(np.ones(10, bool), np.zeros(10, int))


def test_shared_options_are_the_generic_ones():
    """The options this class shares with :class:`reliability.SamplingOptions` have its
    defaults and its rules (one definition: a value valid for one is valid for the other)."""
    import dataclasses

    import reliability as rel
    from reliability.sampling_options import OPTION_RULES

    generic = {f.name: f.default for f in dataclasses.fields(rel.SamplingOptions)}
    ours = {f.name: f.default for f in dataclasses.fields(SamplingOptions)}
    for name in ("replicates", "confidence", "progress"):
        assert ours[name] == generic[name], name
    assert ours["design"] == "random" and generic["design"] == "mc"
    assert [d for d in DESIGNS if d != "random"] == [d for d in rel.DESIGNS if d != "mc"]
    values = [-1, 0, 1, 2, 3, 0.5, 1.0, 2.5, True, False, None, "2", float("nan")]
    for name, generic_name in (
        ("seed", "seed"),
        ("replicates", "replicates"),
        ("confidence", "confidence"),
        ("progress", "progress"),
        ("strict", "progress"),
        ("n_samples", "max_samples"),
        ("chunk", "batch_size"),
    ):
        for v in values:
            if v is None and name in ("n_samples", "chunk"):
                continue  # here: the function's default
            try:
                SamplingOptions(**{name: v})
                ok = True
            except ModelError:
                ok = False
            assert ok == OPTION_RULES[generic_name].accepts(v), (name, v)
            if name in ("replicates", "confidence", "progress"):
                try:
                    rel.SamplingOptions(**{name: v})
                    assert ok, (name, v)
                except rel.InputError:
                    assert not ok, (name, v)
