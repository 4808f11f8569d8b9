"""Bushing rotational deflection measures (skew part, rotation vector, roll-pitch-yaw): the
measure against Pinocchio's, its Jacobian and torque-map derivative against central
differences, the bushing's force and tangent as energy derivatives for each measure, the rate
derivatives, and the per-bushing URDF attribute."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp
from macpherson.elements.bushing import rate_derivatives
from macpherson.elements.bushing_rotation import MEASURES, SMALL_ANGLE, rotation_measure
from macpherson.exceptions import FormatError
from macpherson.model.forces import vee_skew
from macpherson.solve.assembly import assemble, gather
from macpherson.solve.equilibrium import evaluate

from ..conftest import URDF_DIR
from ..fd import rel_err, tangent_fd


def _reference(measure: str, r: np.ndarray) -> np.ndarray:
    if measure == "skew":
        return vee_skew(r)
    if measure == "vector":
        return pin.log3(r)
    return pin.rpy.matrixToRpy(r)


def _rotations(rng):
    """Rotations from 0 through the small-angle switch to 40 deg."""
    out = [np.eye(3)]
    for angle in (
        1e-9,
        1e-5,
        0.5 * SMALL_ANGLE,
        0.999 * SMALL_ANGLE,
        1.001 * SMALL_ANGLE,
        0.26,
        0.7,
    ):
        axis = rng.standard_normal(3)
        out.append(pin.exp3(angle * axis / np.linalg.norm(axis)))
    return out


@pytest.mark.parametrize("measure", MEASURES)
def test_measure_jacobian_and_torque_derivative_vs_fd(rng, measure):
    h = 1e-6
    for r in _rotations(rng):
        theta, g, torque, hessian = rotation_measure(measure, r[None])
        assert np.allclose(theta[0], _reference(measure, r), rtol=1e-12, atol=1e-15)
        y = rng.standard_normal(3)
        g_fd = np.zeros((3, 3))
        h_fd = np.zeros((3, 3))
        for i in range(3):
            e = np.zeros(3)
            e[i] = h
            rp, rm = r @ pin.exp3(e), r @ pin.exp3(-e)
            g_fd[:, i] = (
                rotation_measure(measure, rp[None])[0][0]
                - rotation_measure(measure, rm[None])[0][0]
            ) / (2 * h)
            h_fd[:, i] = (
                rotation_measure(measure, rp[None])[2](y[None])[0]
                - rotation_measure(measure, rm[None])[2](y[None])[0]
            ) / (2 * h)
        assert rel_err(g[0], g_fd) < 1e-8
        assert np.allclose(torque(y[None])[0], g[0].T @ y, rtol=1e-13, atol=1e-15)
        assert np.max(np.abs(hessian(y[None])[0] - h_fd)) < 1e-8 * max(1.0, np.abs(h_fd).max())
        # analytic (complex step): theta(R + i h R [w]) has imaginary part h G w
        w = rng.standard_normal(3)
        rc = r + 1j * 1e-30 * r @ pin.skew(w)
        th_c = rotation_measure(measure, rc[None])[0][0]
        assert np.allclose(th_c.real, theta[0], rtol=1e-13, atol=1e-15)
        assert np.allclose(th_c.imag / 1e-30, g[0] @ w, rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def strut_spec_all():
    return mp.load_spec(URDF_DIR / "macpherson.urdf")


def _with_measure(spec, measure):
    return replace(spec, bushings=tuple(replace(b, rotation=measure) for b in spec.bushings))


def _energy(sm, sd, i, kt, kr, measure):
    b = sm.bushings[i]

    def energy(q):
        pin.forwardKinematics(sm.model, sd.data, q)
        o = sd.data.oMi
        m = (o[b.a.joint] * b.a.placement).actInv(o[b.c.joint] * b.c.placement)
        th = _reference(measure, m.rotation)
        return float(0.5 * (m.translation @ (kt * m.translation) + th @ (kr * th)))

    return energy


@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize("spread", [0.0, 0.05, 0.25])
def test_bushing_force_and_tangent_are_energy_derivatives(strut_spec_all, rng, measure, spread):
    """Each bushing's generalized force is minus the gradient of its energy with this measure
    and its tangent the Hessian (central differences), undeflected, deflected a few degrees
    and about 15 degrees (spread 0.25)."""
    sm = mp.build_model(_with_measure(strut_spec_all, measure))
    sd = sm.create_data()
    nb = len(sm.bushings)
    zero = (np.zeros((nb, 3)), np.zeros((nb, 3)))
    lam = np.zeros(sm.n_constraints)
    for i in range(nb):
        kt = np.array([3e6, 2e6, 3e5]) * (1 + 0.2 * rng.random(3))
        kr = np.array([1700.0, 1500.0, 170.0]) * (1 + 0.2 * rng.random(3))
        q = pin.integrate(sm.model, sm.q0, spread * rng.standard_normal(sm.nv))
        rates = (zero[0].copy(), zero[1].copy())
        rates[0][i], rates[1][i] = kt, kr

        def q_bushing(x, rates=rates):
            e1 = evaluate(sm, sd, x, lam, 0.0, tangent=False, rates=rates)
            e0 = evaluate(sm, sd, x, lam, 0.0, tangent=False, rates=zero)
            return e1.q_forces - e0.q_forces

        grad = tangent_fd(sm.model, q, _energy(sm, sd, i, kt, kr, measure))
        qb = q_bushing(q)
        if spread == 0.0:
            assert np.allclose(qb, 0.0, atol=1e-9)
        else:
            assert rel_err(qb, -grad) < 1e-6
        k_b = (
            evaluate(sm, sd, q, lam, 0.0, rates=rates).tangent
            - evaluate(sm, sd, q, lam, 0.0, rates=zero).tangent
        )
        hess = tangent_fd(sm.model, q, lambda x, g=q_bushing: -g(x), h=1e-6)
        assert np.all(np.isfinite(k_b))
        assert rel_err(k_b, hess) < 1e-6


@pytest.mark.parametrize("measure", MEASURES)
def test_rate_derivatives_vs_fd(strut_spec_all, rng, measure):
    """dR/dk of every rate against central differences of the residual in the rates."""
    sm = mp.build_model(_with_measure(strut_spec_all, measure))
    sd = sm.create_data()
    q = pin.integrate(sm.model, sm.q0, 0.1 * rng.standard_normal(sm.nv))[None]
    lam = rng.standard_normal((1, sm.n_constraints))
    k = sm.kernel
    jw, rot, tr = gather(k, sm.model, sd.data, q)
    z = np.zeros(1)
    per_rate = rate_derivatives(assemble(k, jw, rot, tr, lam, z, tangent=False).aux)[0]
    for i in range(len(sm.bushings)):
        for r in range(6):
            kt, kr = k.b_kt.copy(), k.b_kr.copy()
            h = 1e-3 * (kt if r < 3 else kr)[i, r % 3]

            def res(step, i=i, r=r, kt=kt, kr=kr, h=h):
                a, b = kt.copy(), kr.copy()
                (a if r < 3 else b)[i, r % 3] += step * h
                return assemble(k, jw, rot, tr, lam, z, tangent=False, rates=(a, b)).residual[0]

            fd = (res(1.0) - res(-1.0)) / (2 * h)
            assert np.allclose(per_rate[i, r], fd, rtol=1e-7, atol=1e-9 * np.abs(fd).max())


def test_mixed_measures_in_one_model(strut_spec_all, rng):
    """One bushing per measure: each bushing's wrench is the one of a model where every
    bushing uses that bushing's measure; the tangent against central differences."""
    names = [b.name for b in strut_spec_all.bushings]
    mixed = replace(
        strut_spec_all,
        bushings=tuple(
            replace(b, rotation=MEASURES[i % 3]) for i, b in enumerate(strut_spec_all.bushings)
        ),
    )
    sm = mp.build_model(mixed)
    sd = sm.create_data()
    q = pin.integrate(sm.model, sm.q0, 0.1 * rng.standard_normal(sm.nv))
    lam = np.zeros(sm.n_constraints)
    ev = evaluate(sm, sd, q, lam, 0.0)
    k_fd = tangent_fd(sm.model, q, lambda x: evaluate(sm, sd, x, lam, 0.0, tangent=False).residual)
    assert rel_err(ev.tangent, k_fd) < 1e-7
    nb = len(names)
    no_bushing = (np.zeros((nb, 3)), np.zeros((nb, 3)))
    springs = evaluate(sm, sd, q, lam, 0.0, tangent=False, rates=no_bushing).q_forces
    total = springs.copy()
    for i in range(nb):
        one = mp.build_model(_with_measure(strut_spec_all, MEASURES[i % 3]))
        rates = (np.zeros((nb, 3)), np.zeros((nb, 3)))
        rates[0][i], rates[1][i] = one.bushings[i].kt, one.bushings[i].kr
        total += (
            evaluate(one, one.create_data(), q, lam, 0.0, tangent=False, rates=rates).q_forces
            - springs
        )
    assert np.allclose(ev.q_forces, total, rtol=1e-12, atol=1e-9)


def test_rotation_attribute_in_the_urdf():
    text = (URDF_DIR / "macpherson.urdf").read_text()
    spec = mp.parse_spec(
        text.replace(
            '<sus:linear_bushing name="A">', '<sus:linear_bushing name="A" rotation="rpy">'
        )
    )
    assert {b.name: b.rotation for b in spec.bushings} == {"A": "rpy", "G": "skew", "C": "skew"}
    sm = mp.build_model(spec)
    assert [b.rotation for b in sm.bushings] == ["rpy", "skew", "skew"]
    bad = text.replace(
        '<sus:linear_bushing name="A">', '<sus:linear_bushing name="A" rotation="vectr">'
    )
    with pytest.raises(
        FormatError,
        match=r"rotation = 'vectr' \(did you mean 'vector'\?\) \(valid: skew, vector, rpy\)",
    ):
        mp.parse_spec(bad, path="b.urdf")


def test_measures_at_the_lower_arm_deflection(strut_spec_all):
    """The bundled strut's lower-arm bushes turn 13.4 deg at -80 mm and 15.1 deg at +90 mm:
    the skew measure is 0.92 % and 1.15 % smaller than the rotation vector there; the curves
    move by a fraction of a percent (docs/modelling-choices.md)."""
    grid = mp.travel_grid("-80:90:10")
    runs = {m: mp.sweep(mp.build_model(_with_measure(strut_spec_all, m)), grid) for m in MEASURES}
    sm = mp.build_model(strut_spec_all)
    sd = sm.create_data()
    (a,) = [b for b in sm.bushings if b.name == "A"]
    for travel, angle, short in ((-0.08, 13.44, 0.00915), (0.09, 15.08, 0.01151)):
        q = runs["skew"].q[np.argmin(np.abs(grid - travel))]
        pin.forwardKinematics(sm.model, sd.data, q)
        o = sd.data.oMi
        r = (o[a.a.joint] * a.a.placement).actInv(o[a.c.joint] * a.c.placement).rotation
        vec, skw = np.linalg.norm(pin.log3(r)), np.linalg.norm(vee_skew(r))
        assert np.degrees(vec) == pytest.approx(angle, abs=0.01)
        assert 1.0 - skw / vec == pytest.approx(short, abs=2e-5)
    load = runs["skew"].values["wheel_load"]
    for m in ("vector", "rpy"):
        diff = np.abs(runs[m].values["wheel_load"] - load)
        assert 1.0 < diff.max() < 0.002 * load.max()  # a few N, below 0.2 %
        toe = np.degrees(np.abs(runs[m].values["toe"] - runs["skew"].values["toe"]))
        assert toe.max() < 5e-4
