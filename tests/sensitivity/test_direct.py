"""Design sensitivities (eq. 15) against central finite differences of the full nonlinear
re-solve, for every component of every design variable, in both modes; tolerance-file
errors; the variables' geometric meaning."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp
from macpherson.description.tolerances import load_tolerances, parse_tolerances
from macpherson.sensitivity.direct import (
    SENSITIVITY_CHARACTERISTICS,
    build_sensitivity_model,
    sensitivity_sweep,
)
from macpherson.solve.newton import NewtonOptions

from ..conftest import URDF_DIR

TRAVEL = np.array([-0.08, -0.0337, 0.0, 0.0512, 0.09])
NEWTON = {"options": NewtonOptions(tol_force=1e-10, tol_position=1e-14)}


def _tolerance_file(spec):
    return URDF_DIR / (spec.path.rsplit("/", 1)[-1].removesuffix(".urdf") + ".tolerances.toml")


@pytest.fixture(scope="module", params=["compliant", "kinematic"])
def sens(request, spec):
    tol = load_tolerances(_tolerance_file(spec), spec)
    sm = build_sensitivity_model(spec, tol, mode=request.param)
    return sm, tol, sensitivity_sweep(sm, tol, TRAVEL, **NEWTON)


def _perturbed_sweep(sm, tol, k, h, travel=TRAVEL):
    c = tol.components[k]
    q = sm.q0.copy()
    rates = None
    if c.site is not None:
        q[sm.model.joints[sm.model.getJointId("param:" + c.site.name)].idx_q] += h
    else:
        kt = np.array([b.kt for b in sm.bushings])
        kr = np.array([b.kr for b in sm.bushings])
        if not sm.bushings:
            return None
        i = [b.name for b in sm.bushings].index(c.bushing)
        for ax in c.axes:
            (kt if c.translational else kr)[i, ax] += h
        rates = (kt, kr)
    return mp.sweep(sm, travel, q_start=q, rates=rates, **NEWTON)


def test_sensitivities_vs_finite_differences(sens):
    sm, tol, res = sens
    worst = 0.0
    for k, c in enumerate(tol.components):
        if c.site is not None:
            h = 1e-5
        else:
            b = [x for x in sm.spec.bushings if x.name == c.bushing][0]
            h = 1e-4 * (b.force_stiffness if c.translational else b.torque_stiffness)[c.axes[0]]
        rp, rm = _perturbed_sweep(sm, tol, k, h), _perturbed_sweep(sm, tol, k, -h)
        for name in SENSITIVITY_CHARACTERISTICS:
            an = res.gradient[name][:, k]
            if rp is None:  # kinematic mode: bushing rates do not exist
                assert np.all(an == 0.0)
                continue
            fd = (rp.values[name] - rm.values[name]) / (2 * h)
            scale = np.max(np.abs(res.gradient[name]))  # largest sensitivity of this output
            # "not negligible": above 1e-3 of the largest sensitivity of this characteristic
            # (relative agreement 1e-5); below, where a sensitivity crosses zero near a test
            # position, the central difference's own error dominates: agreement to 1e-8 of
            # the largest sensitivity, absolute.
            for i in range(TRAVEL.size):
                if abs(fd[i]) > 1e-3 * scale:
                    err = abs(an[i] - fd[i]) / abs(fd[i])
                    worst = max(worst, err)
                    assert err < 1e-5, (c.name, name, TRAVEL[i], an[i], fd[i])
                else:
                    assert abs(an[i] - fd[i]) < 1e-8 * scale, (c.name, name, an[i], fd[i])
    print(f"worst relative FD disagreement: {worst:.2e}")


def test_kinematic_mode_ignores_bushing_rates(spec):
    tol = load_tolerances(_tolerance_file(spec), spec)
    sm = build_sensitivity_model(spec, tol, mode="kinematic")
    res = sensitivity_sweep(sm, tol, TRAVEL)
    stiff = [k for k, c in enumerate(tol.components) if c.site is None]
    for name in ("toe", "camber", "caster"):
        assert np.all(res.gradient[name][:, stiff] == 0.0)


def test_tie_rod_length_variable_is_the_length(strut_spec):
    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol, mode="kinematic")
    data = sm.model.createData()
    q = sm.q0.copy()
    q[sm.model.joints[sm.model.getJointId("param:tie_rod_length")].idx_q] = 0.0013
    pin.forwardKinematics(sm.model, data, q)
    (h,) = [c for c in sm.closures if c.name == "H"]
    t_joint = sm.model.getJointId("T_1")
    length = np.linalg.norm(data.oMi[h.b.joint].act(h.b.point) - data.oMi[t_joint].translation)
    assert length == pytest.approx(0.3467525 + 0.0013, abs=1e-7)


def test_lower_arm_vector_moves_b_in_arm_frame(strut_spec):
    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = build_sensitivity_model(strut_spec, tol)
    data = sm.model.createData()
    q = sm.q0.copy()
    q[sm.model.joints[sm.model.getJointId("param:lower_arm_Fy")].idx_q] = 0.002
    pin.forwardKinematics(sm.model, data, q)
    b = data.oMi[sm.model.getJointId("B")].translation
    assert np.allclose(b - np.array([1.014, 0.351, -0.005]), [-0.0386, 0.3443, -0.021], atol=1e-9)


def test_contributions_and_units(sens):
    sm, tol, res = sens
    g = res.gradient_file_units("toe")
    k = tol.names.index("tie_rod_length")
    assert np.allclose(g[:, k], res.gradient["toe"][:, k] * 1e-3 * 180 / np.pi)
    contrib = res.contributions("toe")
    assert contrib.shape == (TRAVEL.size, len(tol.variables))
    sig = tol.sigma()
    assert np.allclose(contrib.sum(axis=1), np.sum((res.gradient["toe"] * sig) ** 2, axis=1))


BASE = {
    "variable": [
        {
            "name": "L",
            "kind": "length",
            "element": "H:B",
            "unit": "mm",
            "nominal": 346.75,
            "tolerance": 0.5,
        }
    ],
    "limits": {"toe": {"band": 0.2, "unit": "deg"}},
}


def _bad(strut_spec, change: dict, match: str, var: dict | None = None):
    data = {**BASE, **change}
    if var is not None:
        data["variable"] = [{**BASE["variable"][0], **var}]
    with pytest.raises(mp.ToleranceFileError, match=match):
        parse_tolerances(data, strut_spec, path="t.toml")


@pytest.mark.parametrize(
    ("var", "match"),
    [
        ({"tolerance": -0.5}, r"t\.toml, variable 'L': tolerance = -0\.5 mm must be positive"),
        ({"tolerance": 0}, r"variable 'L': tolerance = 0 mm must be positive"),
        ({"tolerance": float("nan")}, r"variable 'L': tolerance = nan is not a finite number"),
        ({"element": "Q:B"}, r"variable 'L': element = 'Q:B' is not '<ball_constraint>:A'"),
        ({"kind": "twist"}, r"variable 'L': kind = 'twist' is unknown"),
        ({"unit": "in"}, r"variable 'L': unit = 'in' but kind 'length' is given in 'mm'"),
        ({"nominal": 350.0}, r"nominal = 350\.0 mm but the suspension file has 346\.75"),
        (
            {"kind": "bushing_axial", "element": "Z", "unit": "N/mm"},
            r"element = 'Z' is not a bushing",
        ),
        (
            {"kind": "position", "element": "B", "component": "w"},
            r"component = 'w' must be 'x', 'y' or 'z'",
        ),
    ],
)
def test_tolerance_file_errors(strut_spec, var, match):
    _bad(strut_spec, {}, match, var)


def test_tolerance_file_missing_field(strut_spec):
    data = {
        "variable": [
            {"name": "L", "kind": "length", "element": "H:B", "unit": "mm", "nominal": 346.75}
        ]
    }
    with pytest.raises(mp.ToleranceFileError, match=r"variable 'L': missing field 'tolerance'"):
        parse_tolerances(data, strut_spec, path="t.toml")


def test_tolerance_file_bad_limit(strut_spec):
    _bad(strut_spec, {"limits": {"toe_in": {"band": 0.2}}}, r"unknown characteristic 'toe_in'")
    _bad(strut_spec, {"limits": {"toe": {"band": -1}}}, r"toe: band = -1 must be positive")


def test_tolerance_file_unreadable(tmp_path, strut_spec):
    bad = tmp_path / "x.toml"
    bad.write_text("variable = [")
    with pytest.raises(mp.ToleranceFileError, match=r"x\.toml: not valid TOML"):
        load_tolerances(bad, strut_spec)
    with pytest.raises(mp.ToleranceFileError, match=r"nope\.toml: cannot read file"):
        load_tolerances(tmp_path / "nope.toml", strut_spec)


def test_model_must_match_tolerances(strut_spec):
    from macpherson.sensitivity.direct import equilibrium_sensitivities

    tol = load_tolerances(URDF_DIR / "macpherson.tolerances.toml", strut_spec)
    sm = mp.build_model(strut_spec)
    sd = sm.create_data()
    eq = mp.solve_equilibrium(sm, sd, 0.0)
    with pytest.raises(mp.ModelError, match="not built with this tolerance file"):
        equilibrium_sensitivities(sm, sd, eq, tol)


def test_batched_sensitivities_equal_per_position(spec):
    """From 12 positions on, eq. 15 is solved for all positions at once; it equals the
    per-position solution (itself tested against finite differences above)."""
    import sys

    smod = sys.modules["macpherson.sensitivity.direct"]
    tol = load_tolerances(_tolerance_file(spec), spec)
    for mode in ("compliant", "kinematic"):
        sm = build_sensitivity_model(spec, tol, mode=mode)
        grid = mp.travel_grid("-80:90:10")
        batched = sensitivity_sweep(sm, tol, grid)
        old = smod.BATCH_SENSITIVITIES
        smod.BATCH_SENSITIVITIES = 10**9
        try:
            single = sensitivity_sweep(sm, tol, grid)
        finally:
            smod.BATCH_SENSITIVITIES = old
        for name in SENSITIVITY_CHARACTERISTICS:
            scale = max(np.max(np.abs(single.gradient[name])), 1e-300)
            assert np.max(np.abs(batched.gradient[name] - single.gradient[name])) < 1e-8 * scale


DERIVED_TRAVEL = np.array([-0.05, 0.0, 0.04])


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_travel_derivative_sensitivities_vs_fd(spec, mode):
    """Wheel rate and the instant-screw geometry (roll centre, swing arms, bump steer, camber
    gain, roll camber) carry exact design sensitivities: the complex step through the batched
    assembly along the solution's own design derivative, against central differences of
    re-solved perturbed designs."""
    import sys

    from macpherson.characteristics.features import feature_context
    from macpherson.sensitivity.direct import DERIVED, travel_derivative_sensitivities

    tol = load_tolerances(_tolerance_file(spec), spec)
    sm = build_sensitivity_model(spec, tol, mode=mode)
    smod = sys.modules["macpherson.solve.sweep"]
    old = smod.BATCH_MIN
    smod.BATCH_MIN = 10**9  # tiny grids: one by one either way
    try:
        res = mp.sweep(sm, DERIVED_TRAVEL, **NEWTON)
        sd = sm.create_data()
        g = travel_derivative_sensitivities(sm, sd, res.q, res.lam, tol, feature_context(sm, sd))
        picked = [tol.variables[tol.names.index(n)].components[0] for n in tol.names[:4]]
        picked += [c for c, comp in enumerate(tol.components) if comp.site is None][:2]
        worst = 0.0
        for k in picked:
            c = tol.components[k]
            if c.site is None and not sm.bushings:
                continue
            v = tol.variables[c.variable]
            h = 1e-6 if c.site is not None else 1e-5 * v.nominal * v.factor
            rp = _perturbed_sweep(sm, tol, k, h, DERIVED_TRAVEL)
            rm = _perturbed_sweep(sm, tol, k, -h, DERIVED_TRAVEL)
            for name in DERIVED:
                fd = (rp.values[name] - rm.values[name]) / (2 * h)
                an = g[name][:, k]
                scale = max(np.max(np.abs(g[name])), 1e-300)
                for i in range(DERIVED_TRAVEL.size):
                    if abs(fd[i]) > 1e-3 * scale:
                        err = abs(an[i] - fd[i]) / abs(fd[i])
                        worst = max(worst, err)
                        assert err < 1e-4, (c.name, name, DERIVED_TRAVEL[i], an[i], fd[i])
                    else:
                        assert abs(an[i] - fd[i]) < 1e-6 * scale, (c.name, name, an[i], fd[i])
    finally:
        smod.BATCH_MIN = old
    print(f"worst relative FD disagreement (travel-derivative quantities): {worst:.2e}")


def test_limit_on_roll_centre_height(strut_spec):
    """A derived quantity can carry a limit: MVFO reliability of the roll-centre height."""
    import tomllib

    from macpherson.analysis import reliability as ra

    data = tomllib.loads((URDF_DIR / "macpherson.tolerances.toml").read_text())
    data["limits"] = {"roll_centre_height": {"band": 1.0, "unit": "mm"}}  # sigma 0.15-0.5 mm
    tol = parse_tolerances(data, strut_spec, path="rc.toml")
    assert ra.needs_travel_derivatives(tol)
    sm = build_sensitivity_model(strut_spec, tol)
    res = sensitivity_sweep(sm, tol, mp.travel_grid("-80:90:34"), travel_derivatives=True)
    tr = ra.mvfo_over_travel(res)["roll_centre_height"]
    assert 0.0 < tr.min_value < 1.0 and np.all(tr.std > 0)
    with pytest.raises(mp.ModelError, match="travel_derivatives=True"):
        ra.mvfo_over_travel(sensitivity_sweep(sm, tol, mp.travel_grid("-80:90:85")))
