"""Bushing wrench and stiffness of the (single, batched) assembly against finite differences
of the bushing energy, one bushing at a time."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp
from macpherson.solve.equilibrium import evaluate
from tests.elements.bushing_reference import bushing_energy, skew, vee_skew

from ..fd import rel_err, tangent_fd


def test_skew():
    a, b = np.array([1.0, 2, 3]), np.array([-2.0, 0.5, 4])
    assert np.allclose(skew(a) @ b, np.cross(a, b))


@pytest.fixture(scope="module")
def strut(strut_spec):
    return mp.build_model(strut_spec)


def _one_bushing(sm, i, kt, kr):
    """Rates with only bushing ``i`` elastic (the others and the difference isolate it)."""
    kts, krs = np.zeros((len(sm.bushings), 3)), np.zeros((len(sm.bushings), 3))
    kts[i], krs[i] = kt, kr
    return kts, krs


def _energy(sm, sd, i, kt, kr):
    b = sm.bushings[i]

    def energy(q):
        pin.forwardKinematics(sm.model, sd.data, q)
        omi = sd.data.oMi
        return bushing_energy(
            omi[b.a.joint] * b.a.placement, omi[b.c.joint] * b.c.placement, kt, kr
        )

    return energy


@pytest.mark.parametrize("spread", [0.05, 0.0])
def test_bushing_wrench_and_stiffness_are_energy_derivatives(strut, rng, spread):
    """Each bushing's generalized force is minus the gradient of its energy and its tangent
    the energy's Hessian (central differences), also undeflected (design, theta = 0)."""
    sm = strut
    sd = sm.create_data()
    zero = (np.zeros((len(sm.bushings), 3)), np.zeros((len(sm.bushings), 3)))
    lam = np.zeros(sm.n_constraints)
    for i in range(len(sm.bushings)):
        kt = np.array([3e6, 2e6, 3e5]) * (1 + 0.2 * rng.random(3))
        kr = np.array([1700.0, 1500.0, 170.0]) * (1 + 0.2 * rng.random(3))
        q = pin.integrate(sm.model, sm.q0, spread * rng.standard_normal(sm.nv))
        rates = _one_bushing(sm, i, kt, kr)

        def q_bushing(x, rates=rates):
            e1 = evaluate(sm, sd, x, lam, 0.0, tangent=False, rates=rates)
            e0 = evaluate(sm, sd, x, lam, 0.0, tangent=False, rates=zero)
            return e1.q_forces - e0.q_forces

        energy = _energy(sm, sd, i, kt, kr)
        grad = tangent_fd(sm.model, q, energy)
        qb = q_bushing(q)
        if spread == 0.0:
            assert np.allclose(qb, 0.0, atol=1e-9)  # undeflected
        else:
            assert rel_err(qb, -grad) < 1e-6
        e1 = evaluate(sm, sd, q, lam, 0.0, rates=rates)
        e0 = evaluate(sm, sd, q, lam, 0.0, rates=zero)
        k_b = e1.tangent - e0.tangent  # dR/dq = -dQ/dq of this bushing
        hess = tangent_fd(sm.model, q, lambda x, g=q_bushing: -g(x), h=1e-6)
        assert np.all(np.isfinite(k_b))
        assert rel_err(k_b, hess) < 1e-6


def test_rotation_measure_small_angle():
    """theta equals the rotation vector to third order (unit slope at zero)."""
    v = np.array([0.02, -0.03, 0.05])
    err = np.linalg.norm(vee_skew(pin.exp3(v)) - v)
    assert err <= 1.01 * np.linalg.norm(v) ** 3 / 6  # sin(a) = a - a^3/6 + ...
