"""Tolerance statistics on the suspension (issue 16): distributions, sigma rules, Cpk and
correlations from the tolerance file, carried through MVFO, Monte Carlo and FORM; quality
outputs (ppm, Cp/Cpk, samples); Sobol indices against the MVFO shares."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import macpherson as mp
import reliability as rel
from macpherson.analysis import quality
from macpherson.analysis import reliability as ra
from macpherson.description.tolerances import Limit, limits, parse_tolerances
from macpherson.exceptions import ModelError, ToleranceFileError
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel

from ..conftest import URDF_DIR

URDF = URDF_DIR / "macpherson.urdf"
TOL = URDF_DIR / "macpherson.tolerances.toml"
TEXT = TOL.read_text()
GRID = mp.travel_grid("-80:90:18")
TIE = "nominal = 346.75\ntolerance = 0.5\n"
FY = "nominal = 342.3\ntolerance = 0.5\n"


def _parse(spec, text: str):
    import tomllib

    return parse_tolerances(tomllib.loads(text), spec, path="t.toml")


def _with(text: str = TEXT, *, tie: str = "", fy: str = "", extra: str = "") -> str:
    return text.replace(TIE, TIE + tie).replace(FY, FY + fy) + extra


@pytest.fixture(scope="module")
def base(strut_spec):
    tol = _parse(strut_spec, TEXT)
    sm = build_sensitivity_model(strut_spec, tol)
    sens = sensitivity_sweep(sm, tol, GRID)
    return tol, sm, sens, ra.mvfo_over_travel(sens)


def _group(name: str, members: str, rho: float, key: str = "rho") -> str:
    return f'\n[[correlation.group]]\nname = "{name}"\nvariables = [{members}]\n{key} = {rho}\n'


def _pair(members: str, rho: float) -> str:
    return f"\n[[correlation.pair]]\nvariables = [{members}]\nrho = {rho}\n"


TF = '"tie_rod_length", "lower_arm_Fy"'


def _parse_correlated(tol):
    """The bundled file with a "same fixture" group (rho 0.5) on the lower arm vector."""
    import tomllib

    from macpherson.description.urdf_format import load_spec

    text = _with(extra=_group("same fixture", '"lower_arm_Fx", "lower_arm_Fy"', 0.5))
    return parse_tolerances(tomllib.loads(text), load_spec(URDF), path="t.toml")


def _mvfo(sens, tol):
    from dataclasses import replace

    return ra.mvfo_over_travel(replace(sens, tolerances=tol))


def _index(tol, name: str) -> int:
    return tol.variable(name).components[0]


# --- the file ---------------------------------------------------------------------------


def test_default_file_is_the_papers_reading(base):
    """Independent normals, sigma = T/3, identity copula: offsets about 0, rates about the
    URDF's values (and perturbed.random_vector is the same vector)."""
    from macpherson.sensitivity.perturbed import DesignMap, random_vector

    tol, sm, _, _ = base
    dm = DesignMap.build(sm, tol)
    expected = rel.RandomVector(
        tuple(
            rel.Normal(
                float(dm.nominal[k]),
                tol.variables[c.variable].tolerance * tol.variables[c.variable].factor / 3,
                name=c.name,
            )
            for k, c in enumerate(tol.components)
        )
    )
    assert tol.is_independent
    assert tol.random_vector(nominal=dm.nominal) == expected
    assert random_vector(tol, None, dm) == expected
    assert np.all(dm.nominal[[c.site is not None for c in tol.components]] == 0.0)


def test_correlated_pair_first_order_variance_closed_form(strut_spec, base):
    """sigma^2 = sum (a_i s_i)^2 + 2 rho a_1 s_1 a_2 s_2 for one correlated pair, and the
    variance shares still add up to one."""
    tol0, _, sens, tr0 = base
    rho = -0.7
    text = _with(
        extra=(
            "\n[correlation]\n[[correlation.pair]]\n"
            f'variables = ["tie_rod_length", "lower_arm_Fy"]\nrho = {rho}\n'
        )
    )
    tol = _parse(strut_spec, text)
    assert not tol.is_independent
    tr = _mvfo(sens, tol)
    s = tol0.sigma()
    i, j = _index(tol, "tie_rod_length"), _index(tol, "lower_arm_Fy")
    g = sens.gradient["toe"]
    var = tr0["toe"].std ** 2 + 2 * rho * g[:, i] * s[i] * g[:, j] * s[j]
    assert tr["toe"].std == pytest.approx(np.sqrt(var), rel=1e-12)
    assert tr["toe"].importance.sum(axis=1) == pytest.approx(np.ones(GRID.size))
    assert not np.allclose(tr["toe"].std, tr0["toe"].std, rtol=0.05)


def test_group_of_identical_gradients_doubles_std():
    """Two variables of the same gradient and sigma: a group rho gives
    sigma^2 = 2 s^2 (1 + rho) (-> 4 s^2, twice the std of one, as rho -> 1)."""
    grad = np.array([[1.0, 1.0]])
    for rho in (0.0, 0.5, 0.999):
        cop = rel.GaussianCopula.from_groups(["a", "b"], {"g": (["a", "b"], rho)})
        r = rel.mvfo_from_gradient(
            np.zeros(1), grad, np.ones(2), lower=-1.0, upper=1.0, correlation=cop.correlation
        )
        assert r.std[0] == pytest.approx(math.sqrt(2 * (1 + rho)), rel=1e-12)


def test_group_builds_the_component_copula(strut_spec):
    text = _with(
        extra=(
            '\n[[correlation.group]]\nname = "same fixture"\n'
            'variables = ["lower_arm_Fx", "lower_arm_Fy", "lower_arm_Fz"]\nrho = 0.6\n'
            '[[correlation.group]]\nname = "same batch"\n'
            'variables = ["bush_A_radial", "bush_C_radial"]\nrho = 0.3\n'
        )
    )
    tol = _parse(strut_spec, text)
    r = tol.correlation_matrix()
    fx, fy, fz = (_index(tol, f"lower_arm_F{a}") for a in "xyz")
    assert r[fx, fy] == r[fy, fz] == r[fx, fz] == 0.6
    assert r[_index(tol, "bush_A_radial"), _index(tol, "bush_C_radial")] == 0.3
    assert np.count_nonzero(r - np.eye(r.shape[0])) == 8
    rv = tol.random_vector()
    x = rv.sample(40_000, 5)
    assert np.corrcoef(x[:, fx], x[:, fz])[0, 1] == pytest.approx(0.6, abs=0.02)


def test_sigma_rule_uniform_and_cpk(strut_spec):
    """sigma_rule = "uniform": sigma = T/sqrt(3) and the uniform spans +-T; cpk = 1.33:
    T = 3 Cpk sigma; a numeric per-variable rule overrides the file's."""
    tol = _parse(
        strut_spec,
        _with(tie='distribution = "uniform"\nsigma_rule = "uniform"\n', fy="cpk = 1.33\n"),
    )
    i, j = _index(tol, "tie_rod_length"), _index(tol, "lower_arm_Fy")
    s = tol.sigma()
    assert s[i] == pytest.approx(0.5e-3 / math.sqrt(3), rel=1e-15)
    assert s[j] == pytest.approx(0.5e-3 / (3 * 1.33), rel=1e-15)
    u = tol.random_vector().variables[i]
    assert isinstance(u, rel.Uniform)
    assert (u.low, u.high) == pytest.approx((-0.5e-3, 0.5e-3), rel=1e-12)
    tol6 = _parse(strut_spec, _with(tie="sigma_rule = 6\n"))
    assert tol6.sigma()[i] == pytest.approx(0.5e-3 / 6, rel=1e-15)
    top = _parse(strut_spec, TEXT.replace("sigma_rule = 3.0", 'sigma_rule = "3sigma"\ncpk = 1.33'))
    assert top.sigma()[j] == pytest.approx(0.5e-3 / (3 * 1.33), rel=1e-15)


def test_truncated_normal_moments_in_mvfo(strut_spec, base):
    """A truncated (sorted-batch) tie rod: default bounds +-T, closed-form std below sigma;
    explicit asymmetric bounds shift the first-order mean by a . (E[x] - x0)."""
    from scipy.stats import truncnorm

    tol0, _, sens, tr0 = base
    tol = _parse(strut_spec, _with(tie='distribution = "truncated_normal"\n'))
    i = _index(tol, "tie_rod_length")
    v = tol.random_vector().variables[i]
    assert isinstance(v, rel.TruncatedNormal)
    s = 0.5e-3 / 3
    assert (v.low, v.high) == pytest.approx((-0.5e-3, 0.5e-3))
    ref = truncnorm(-3, 3, loc=0, scale=s)
    assert v.std == pytest.approx(ref.std(), rel=1e-10)
    tr = _mvfo(sens, tol)
    g = sens.gradient["toe"][:, i]
    var = tr0["toe"].std ** 2 - (g * s) ** 2 + (g * ref.std()) ** 2
    assert tr["toe"].std == pytest.approx(np.sqrt(var), rel=1e-10)
    # asymmetric: [nominal - 0.1, nominal + 0.5] mm
    tol = _parse(
        strut_spec, _with(tie='distribution = "truncated_normal"\nlow = 346.65\nhigh = 347.25\n')
    )
    ref = truncnorm(-0.1e-3 / s, 0.5e-3 / s, loc=0, scale=s)
    tr = _mvfo(sens, tol)
    shift = g * ref.mean()
    beta_up = (tr["toe"].band - shift) / tr["toe"].std
    assert tr["toe"].beta_upper == pytest.approx(beta_up, rel=1e-9)


def test_clearance_vector_distributions(strut_spec, base):
    """uniform_ball: radius T, per-axis variance T^2/5; rayleigh: scale T/3 (3-D Rayleigh
    magnitude, per-axis variance 2 sigma^2 / 3), both through the first-order variance."""
    tol0, _, sens, tr0 = base
    old = 'kind = "ball_clearance"\nelement = "B"'
    assert old in TEXT
    for dist, var_axis in (("uniform_ball", 0.025**2 / 5), ("rayleigh", 2 * (0.025 / 3) ** 2 / 3)):
        text = TEXT.replace(old, old + f'\ndistribution = "{dist}"')
        tol = _parse(strut_spec, text)
        v = tol.variable("ball_B_clearance")
        assert tol.variables[0].distribution == "normal" and v.distribution == dist
        t_mm = v.tolerance
        var_axis = var_axis * (t_mm / 0.025) ** 2 * 1e-6
        tr = _mvfo(sens, tol)
        g = sens.gradient["caster"][:, list(v.components)]
        s0 = tol0.sigma()[list(v.components)]
        var = tr0["caster"].std ** 2 - (g**2 * s0**2).sum(axis=1) + (g**2).sum(axis=1) * var_axis
        assert tr["caster"].std == pytest.approx(np.sqrt(var), rel=1e-9)


@pytest.mark.parametrize(
    "tie, extra, match",
    [
        ('distribution = "trunc_normal"\n', "", r"did you mean 'truncated_normal'"),
        ('distribution = "uniform_ball"\n', "", r"uniform_ball and rayleigh are for clearance"),
        ('distribution = "lognormal"\n', "", r"'lognormal' is for stiffness"),
        ("low = 346.0\n", "", r"truncation bounds are for distribution = 'truncated_normal'"),
        ('distribution = "truncated_normal"\nlow = 347.0\n', "", r"must hold the nominal"),
        ('sigma_rule = "three"\n', "", r"sigma_rule = 'three' is not a sigma rule"),
        ("cpk = 0\n", "", r"cpk = 0 must be a positive number"),
        ('sigma_rule = "uniform"\ncpk = 1.33\n', "", r"cpk applies to a sigma rule"),
        (
            "sigmarule = 3\n",
            "",
            r"unknown key 'sigmarule' in \[\[variable\]\] \(did you mean 'sigma_rule'",
        ),
        (
            "",
            "\n[correlation]\ngroups = []\n",
            r"unknown key 'groups' in \[correlation\] \(did you mean 'group'",
        ),
        (
            "",
            _group("f", '"tie_rod_length", "lower_arm_Fyy"', 0.5),
            r"no variable 'lower_arm_Fyy' \(did you mean 'lower_arm_Fy'",
        ),
        ("", _group("f", TF, 1.0), r"rho = 1.0 must be a number in \[0, 1\)"),
        (
            "",
            _group("f", TF, 0.5, key="rh"),
            r"unknown key 'rh' in \[\[correlation.group\]\] \(did you mean 'rho'",
        ),
        (
            "",
            _pair('"tie_rod_length", "ball_B_clearance"', 0.5),
            r"'ball_B_clearance' \(ball_clearance\) has 3 components",
        ),
        ("", _pair('"tie_rod_length"', 0.5), r"must name exactly 2 variables"),
        ("", _pair(TF, 0.5) + _pair(TF[::-1][::-1], 0.4), r"given twice"),
        (
            "",
            _group("a", TF, 0.6) + _group("b", TF, 0.6),
            r"\[correlation\]: .*must be in \(-1, 1\), got 1.2 \(lower a rho",
        ),
        (
            "",
            _pair(TF, -0.9)
            + _pair('"tie_rod_length", "lower_arm_Fx"', -0.9)
            + _pair('"lower_arm_Fx", "lower_arm_Fy"', -0.9),
            r"\[correlation\]: .*positive definite.*\(lower a rho",
        ),
    ],
)
def test_bad_statistics_keys(strut_spec, tie, extra, match):
    with pytest.raises(ToleranceFileError, match=r"t\.toml.*" + match):
        _parse(strut_spec, _with(tie=tie, extra=extra))


# --- nonlinear methods with the correlation -----------------------------------------------


def test_correlated_mvfo_against_nonlinear_monte_carlo(strut_spec, base):
    """A strong correlation (group rho 0.8 of tie rod and lower arm y, whose toe gradients
    have opposite signs: it lowers the toe variance); the in-memory spec sampled by Monte
    Carlo on the full model: its std agrees with the correlated MVFO, not the independent."""
    tol0, sm, sens, tr0 = base
    text = _with(
        extra=(
            '\n[[correlation.group]]\nname = "same fixture"\n'
            'variables = ["tie_rod_length", "lower_arm_Fy"]\nrho = 0.8\n'
        )
    )
    tol = _parse(strut_spec, text)
    tr = _mvfo(sens, tol)
    i = tr0["toe"].min_index
    t = tr["toe"]
    lim = {"toe": (t.nominal[[i]] - t.band, t.nominal[[i]] + t.band)}
    mc = ra.monte_carlo_at(
        strut_spec, tol, [GRID[i]], lim, n_samples=1200, seed=4, workers=1, confidence=0.999
    )
    e = mc["toe"][0]
    assert e.details["std"] == pytest.approx(t.std[i], rel=0.06)
    assert abs(e.details["std"] / tr0["toe"].std[i] - 1) > 0.12
    assert e.ci[0] <= t.reliability[i] <= e.ci[1]
    assert not e.ci[0] <= tr0["toe"].reliability[i] <= e.ci[1]
    mvfo_r = t.reliability[i]
    # FORM on the nonlinear model with the copula (Nataf): close to the correlated MVFO
    pm = PositionModel(sm, tol, GRID[i], q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i])
    f = ra.form_at(pm, "toe", lim["toe"][0][0], lim["toe"][1][0])[0]
    assert f.converged and f.reliability == pytest.approx(mvfo_r, abs=5e-3)


# --- quality outputs ------------------------------------------------------------------------


def test_first_order_ppm_cp_cpk(base):
    tol, _, _, tr = base
    t = tr["toe"]
    i = t.min_index
    cap = rel.capability_from_moments(0.0, t.std[i], -t.band, t.band)
    assert t.ppm[i] == pytest.approx(cap.ppm_normal, rel=1e-12)
    assert t.ppm[i] == pytest.approx(1e6 * (1 - t.reliability[i]), rel=1e-9)
    assert t.cp[i] == pytest.approx(cap.cp) and t.cpk[i] == pytest.approx(cap.cpk)
    assert int(np.argmax(t.ppm)) == i


def test_monte_carlo_samples_quality_and_export(strut_spec, base, tmp_path):
    tol, _, _, tr = base
    t = tr["toe"]
    pos = [GRID[0], GRID[9]]
    lim = {"toe": (t.nominal[[0, 9]] - t.band, t.nominal[[0, 9]] + t.band)}
    est, smp = ra.monte_carlo_at(
        strut_spec, tol, pos, lim, n_samples=300, seed=2, workers=1, return_samples=True
    )
    assert smp.inputs.shape == (300, len(tol.components)) and smp.outputs.shape == (300, 2, 1)
    # in-memory objects = the files; the samples are the ones that were scored
    again = ra.monte_carlo_at(URDF, TOL, pos, lim, n_samples=300, seed=2, workers=1)
    assert [e.details for e in again["toe"]] == [e.details for e in est["toe"]]
    assert again["toe"][1].reliability == est["toe"][1].reliability
    y = smp.values("toe", 0)
    inside = np.mean((y > lim["toe"][0][0]) & (y < lim["toe"][1][0]))
    assert inside == est["toe"][0].reliability
    q = quality.sampled_capability(smp)["toe"]
    assert q[0].ppm == pytest.approx(est["toe"][0].ppm, rel=1e-12)
    assert q[0].ppm_low <= q[0].ppm <= q[0].ppm_high
    assert q[0].cpk == pytest.approx(t.cpk[0], rel=0.15)  # sampled vs first order
    assert quality.worst_position(q).travel == pos[0]
    with pytest.raises(ValueError, match="read-only"):
        smp.inputs[0, 0] = 1.0
    out = quality.write_samples(tmp_path / "s.csv", smp)
    rows = list(csv.reader(out.open()))
    assert rows[0][:2] == ["sample", "tie_rod_length [mm]"] and rows[0][-1] == "toe@+82.0mm [deg]"
    assert len(rows) == 301
    assert float(rows[1][1]) == pytest.approx(smp.inputs[0, 0] * 1e3, rel=1e-9)
    assert float(rows[1][-1]) == pytest.approx(np.degrees(smp.outputs[0, 1, 0]), rel=1e-9)
    try:
        import pyarrow.parquet as pq
    except ImportError:
        with pytest.raises(ModelError, match=r"s\.parquet: Parquet needs pyarrow"):
            quality.write_samples(tmp_path / "s.parquet", smp)
        assert not (tmp_path / "s.parquet").exists()
    else:
        quality.write_samples(tmp_path / "s.parquet", smp)
        assert pq.read_table(tmp_path / "s.parquet").num_rows == 300


def test_limit_file_units():
    lim = Limit.from_file_units("toe", 0.2)
    assert lim.band == pytest.approx(math.radians(0.2)) and lim.unit == "deg"
    assert repr(lim) == "Limit('toe', band=+-0.2 deg)"
    assert limits(toe=0.2, camber=0.1)[1].band_file == pytest.approx(0.1)
    with pytest.raises(ToleranceFileError, match=r"no characteristic 'tow' \(did you mean 'toe'"):
        limits(tow=0.2)
    with pytest.raises(ToleranceFileError, match=r"toe: band = -1 must be positive"):
        limits(toe=-1)


# --- Sobol indices on the nonlinear model ----------------------------------------------------


def test_sobol_first_order_matches_mvfo_shares(base):
    """Nearly linear strut at the toe worst position: first-order and total Sobol indices
    (per variable, scrambled Sobol' base samples, 24k equilibrium solves) equal the MVFO
    variance shares within 0.05 where the share exceeds 0.05, and sum to about one."""
    from macpherson.analysis.global_sensitivity import sobol_at

    tol, sm, sens, tr = base
    i = tr["toe"].min_index
    pm = PositionModel(sm, tol, GRID[i], q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i])
    res = sobol_at(pm, ("toe", "camber", "caster"), n=1024, seed=1, design="sobol")
    for name, s in res.items():
        share = tr[name].importance[i]
        first = np.array([s.first[v.name] for v in tol.variables])
        total = np.array([s.total[v.name] for v in tol.variables])
        big = share > 0.05
        assert big.any()
        assert np.max(np.abs(first - share)[big]) < 0.05, name
        assert np.max(np.abs(total - share)[big]) < 0.05, name
        assert first.sum() == pytest.approx(1.0, abs=0.06)
        assert s.n_evaluations == (len(tol.variables) + 2) * 1024
        lo, hi = s.first_ci[tol.variables[int(np.argmax(share))].name]
        assert lo < hi


def test_sobol_independent_of_chunking_and_seeded(base):
    from macpherson.analysis.global_sensitivity import sobol_at

    tol, sm, _, _ = base
    pm = PositionModel(sm, tol, GRID[3])
    a = sobol_at(pm, ("toe",), n=40, seed=7, batch_size=13, n_bootstrap=20)["toe"]
    b = sobol_at(pm, ("toe",), n=40, seed=7, batch_size=200, n_bootstrap=20)["toe"]
    c = sobol_at(pm, ("toe",), n=40, seed=8, n_bootstrap=20)["toe"]
    # the same samples whatever the chunk size; the batched Newton's arithmetic differs in
    # the last bits between batch sizes (a different matrix-product blocking), not more
    for k in a.first:
        assert a.first[k] == pytest.approx(b.first[k], rel=1e-9, abs=1e-15)
        assert np.allclose(a.total_ci[k], b.total_ci[k], rtol=1e-9, atol=1e-15)
    again = sobol_at(pm, ("toe",), n=40, seed=7, batch_size=13, n_bootstrap=20)["toe"]
    assert again.first == a.first and again.total_ci == a.total_ci  # bit-identical rerun
    assert c.first != a.first
    comp = sobol_at(pm, ("toe",), n=8, seed=7, per="component", n_bootstrap=0)["toe"]
    assert len(comp.first) == len(tol.components)
    with pytest.raises(ModelError, match=r"per = 'axis' must be 'variable' or 'component'"):
        sobol_at(pm, ("toe",), n=8, per="axis")
    with pytest.raises(ModelError, match=r"no characteristic 'tow' at a position"):
        sobol_at(pm, ("tow",), n=8)


# --- OpenTURNS ---------------------------------------------------------------------------------


def test_openturns_form_on_the_exported_limit_state_equals_ours(base):
    """Toe upper tail at its worst position, correlated file: OpenTURNS FORM (Abdo-Rackwitz)
    on the exported function (exact gradient) and distribution gives our beta and design
    point."""
    ot = pytest.importorskip("openturns")
    tol0, sm, sens, tr = base
    tol = _parse_correlated(tol0)
    i = tr["toe"].min_index
    pm = PositionModel(sm, tol, GRID[i], q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i])
    bound = tr["toe"].nominal[i] + tr["toe"].band
    fn = ra.openturns_function_at(pm, "toe", bound)
    x = pm.x0 + 1e-4 * np.arange(len(tol.components)) / len(tol.components)
    _, grads = pm.values_and_gradients(x)
    np.testing.assert_allclose(np.array(fn.gradient(x)).ravel(), -grads["toe"], rtol=1e-12)
    rv = tol.random_vector(nominal=pm.map.nominal)
    ours = rel.form(ra.limit_state_at(pm, "toe", bound), rv, on_failure="raise", tol=1e-6)
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(100)
    for setter in ("AbsoluteError", "ResidualError", "ConstraintError"):
        getattr(solver, f"setMaximum{setter}")(1e-8)
    # OpenTURNS 1.27 reads the solver's starting point in physical space: the nominal
    # design (u = 0); at x = 0 the bushing rates would be zero
    solver.setStartingPoint(rv.to_x(np.zeros(rv.dim)).tolist())
    algo = ot.FORM(solver, ra.openturns_event_at(pm, "toe", bound))
    algo.run()
    theirs = algo.getResult()
    assert theirs.getHasoferReliabilityIndex() == pytest.approx(ours.beta, rel=1e-5)
    np.testing.assert_allclose(
        np.array(theirs.getStandardSpaceDesignPoint()), ours.u_star, rtol=0, atol=1e-4
    )


def test_importance_sampling_with_the_copula(strut_spec, base):
    """Importance sampling around the FORM design points in the correlated file's standard
    space: its interval holds the correlated MVFO reliability (nearly linear model), not the
    independent one."""
    tol0, sm, sens, tr0 = base
    tol = _parse(strut_spec, _with(extra=_group("same fixture", TF, 0.8)))
    t = _mvfo(sens, tol)["toe"]
    i = t.min_index
    pm = PositionModel(sm, tol, GRID[i], q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i])
    e = ra.importance_sampling_at(
        pm, "toe", t.nominal[i] - t.band, t.nominal[i] + t.band, n_samples=400, seed=3
    )
    assert e.method == "is" and e.n_samples > 0
    assert e.ci[0] - 0.01 <= t.reliability[i] <= e.ci[1] + 0.01
    assert abs(e.reliability - tr0["toe"].reliability[i]) > 0.03


def test_whole_travel_with_the_copula_and_in_memory_objects(strut_spec, base):
    """The whole-travel estimates sample the file's random vector: the first-order one from
    the copula (below the pointwise minimum, and different from the independent one), the
    nonlinear one from in-memory objects."""
    tol0, _, sens, tr0 = base
    tol = _parse(strut_spec, _with(extra=_group("same fixture", TF, 0.8)))
    tr = _mvfo(sens, tol)
    from dataclasses import replace

    lin = ra.whole_travel_linear(replace(sens, tolerances=tol), tr, n_samples=40_000, seed=1)
    lin0 = ra.whole_travel_linear(sens, tr0, n_samples=40_000, seed=1)
    e, e0 = lin["toe"], lin0["toe"]
    assert e.reliability <= tr["toe"].min_value + 0.01
    assert e.ci[0] > e0.ci[1]  # the correlation lowers the toe variance here
    grid = GRID[::6]
    nom = np.interp(grid, GRID, tr["toe"].nominal)
    lim = {"toe": (nom - tr["toe"].band, nom + tr["toe"].band)}
    kw = dict(n_samples=20, chunk=10, workers=1, seed=3)
    a = ra.whole_travel_monte_carlo(strut_spec, tol, grid, lim, **kw)["toe"]
    assert a.n_samples == 20 and 0.0 <= a.reliability <= 1.0
    # in-memory objects and files: the same run
    b = ra.whole_travel_monte_carlo(strut_spec, tol0, grid, lim, **kw)["toe"]
    c = ra.whole_travel_monte_carlo(URDF, TOL, grid, lim, **kw)["toe"]
    assert b.reliability == c.reliability and b.ci == c.ci
