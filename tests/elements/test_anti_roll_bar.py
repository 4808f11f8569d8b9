"""The anti-roll bar's drop link: the closed-form arm angle against an independent
construction, its gradient and Hessian and the corner's whole tangent against central finite
differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from macpherson.axle.description import load_axle
from macpherson.axle.model import build_axle
from macpherson.elements.anti_roll_bar import arm_angle, arm_angle_derivatives
from macpherson.solve.equilibrium import evaluate, solve_equilibrium, wheel_centre_height
from tests.fd import rel_err

C = np.array([1.2, 0.55, 0.12])
E1 = np.array([-1.0, 0.0, 0.0])
E2 = np.cross([0.0, 1.0, 0.0], E1)
R, L = 0.21, 0.17


def _arm_end(phi: float) -> np.ndarray:
    return C + R * (np.cos(phi) * E1 + np.sin(phi) * E2)


@pytest.mark.parametrize("phi", [-0.4, -0.05, 0.0, 0.1, 0.5])
def test_arm_angle_inverts_the_construction(phi):
    # a link of length L hanging from the arm end at phi, tilted: its lower end gives phi back
    u = np.array([0.1, -0.05, -1.0])
    p = _arm_end(phi) + L * u / np.linalg.norm(u)
    branch = 1.0 if abs(arm_angle(p, C, E1, E2, R, L, 1.0) - phi) < 1e-9 else -1.0
    assert arm_angle(p, C, E1, E2, R, L, branch) == pytest.approx(phi, abs=1e-12)


def test_gradient_and_hessian_against_central_differences():
    p0 = _arm_end(0.0) + np.array([0.01, -0.01, -L])
    p0 = _arm_end(0.0) + L * (p0 - _arm_end(0.0)) / np.linalg.norm(p0 - _arm_end(0.0))
    p = p0 + np.array([0.004, 0.003, 0.01])  # off the design point
    branch = -1.0 if abs(arm_angle(p0, C, E1, E2, R, L, -1.0)) < 1e-9 else 1.0
    phi, g, h = arm_angle_derivatives(p, C, E1, E2, R, L, branch)
    assert phi == pytest.approx(arm_angle(p, C, E1, E2, R, L, branch))
    eps = 1e-6
    g_fd = np.zeros(3)
    h_fd = np.zeros((3, 3))
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        g_fd[i] = (
            arm_angle(p + d, C, E1, E2, R, L, branch) - arm_angle(p - d, C, E1, E2, R, L, branch)
        ) / (2 * eps)
        h_fd[:, i] = (
            arm_angle_derivatives(p + d, C, E1, E2, R, L, branch)[1]
            - arm_angle_derivatives(p - d, C, E1, E2, R, L, branch)[1]
        ) / (2 * eps)
    assert rel_err(g, g_fd) < 1e-8
    assert rel_err(h, h_fd) < 1e-6
    assert np.allclose(h, h.T, atol=1e-9 * np.abs(h).max())
    # the gradient is along the link (a two-force member)
    a = _arm_end(phi)
    assert abs(np.linalg.norm(np.cross(g, a - p))) < 1e-10 * np.linalg.norm(g) * L


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_corner_tangent_with_bar_torque_against_central_differences(mode):
    am = build_axle(load_axle(), mode=mode)
    sm = am.right
    sd = sm.create_data()
    z0 = wheel_centre_height(sm, sd, sm.q0)
    ov = {"arb_link": np.array([150.0])}  # N m on the arm
    eq = solve_equilibrium(sm, sd, 0.03, z_design=z0, overrides=ov)
    ev = evaluate(sm, sd, eq.q, eq.lam, z0 + 0.03, overrides=ov)
    a = sm.active
    h = 1e-7
    cols = []
    for i in a:
        e = np.zeros(sm.nv)
        e[i] = h
        rp = evaluate(
            sm, sd, pin.integrate(sm.model, eq.q, e), eq.lam, 0.0, tangent=False, overrides=ov
        )
        rm = evaluate(
            sm, sd, pin.integrate(sm.model, eq.q, -e), eq.lam, 0.0, tangent=False, overrides=ov
        )
        cols.append((rp.residual - rm.residual)[a] / (2 * h))
    k_fd = np.stack(cols, axis=1)
    assert rel_err(ev.tangent[np.ix_(a, a)], k_fd) < 1e-6
    # the bar's share of the tangent is not negligible at this torque (the test can fail)
    ev0 = evaluate(sm, sd, eq.q, eq.lam, 0.0)
    assert np.abs(ev.tangent - ev0.tangent).max() > 1e-3 * 150.0


def test_no_torque_is_the_corner_without_the_bar():
    ax = load_axle()
    with_bar, without = (
        build_axle(ax, mode="compliant").right,
        build_axle(ax, bar=False, mode="compliant").right,
    )
    sd1, sd2 = with_bar.create_data(), without.create_data()
    e1 = solve_equilibrium(with_bar, sd1, 0.02)
    e2 = solve_equilibrium(without, sd2, 0.02)
    assert e1.wheel_load == pytest.approx(e2.wheel_load, rel=1e-12)
