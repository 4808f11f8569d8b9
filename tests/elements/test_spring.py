"""The coil spring alone: its generalized force is minus the gradient of its energy and its
tangent (axial plus geometric stiffness) the energy's Hessian, by central differences."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp
from macpherson.solve.equilibrium import evaluate

from ..fd import rel_err, tangent_fd


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_spring_force_and_tangent_are_energy_derivatives(strut_spec, rng, mode):
    (s,) = strut_spec.springs
    with_spring = mp.build_model(strut_spec, mode=mode)
    without = mp.build_model(replace(strut_spec, springs=(replace(s, stiffness=0.0),)), mode=mode)
    sd1, sd0 = with_spring.create_data(), without.create_data()
    lam = np.zeros(with_spring.n_constraints)
    (sp,) = with_spring.springs

    def energy(q):
        pin.forwardKinematics(with_spring.model, sd1.data, q)
        o = sd1.data.oMi
        d = o[sp.b.joint].act(sp.b.point) - o[sp.a.joint].act(sp.a.point)
        return 0.5 * sp.stiffness * (np.linalg.norm(d) - sp.free_length) ** 2

    def q_spring(x):
        return (
            evaluate(with_spring, sd1, x, lam, 0.0, tangent=False).q_forces
            - evaluate(without, sd0, x, lam, 0.0, tangent=False).q_forces
        )

    for spread in (0.0, 0.05):
        q = pin.integrate(
            with_spring.model, with_spring.q0, spread * rng.standard_normal(with_spring.nv)
        )
        assert rel_err(q_spring(q), -tangent_fd(with_spring.model, q, energy)) < 1e-7
        k = (
            evaluate(with_spring, sd1, q, lam, 0.0).tangent
            - evaluate(without, sd0, q, lam, 0.0).tangent
        )
        assert rel_err(k, tangent_fd(with_spring.model, q, lambda x: -q_spring(x))) < 1e-7
