"""Bushing wrench and stiffness against finite differences of the bushing energy."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from macpherson.forces import bushing_wrench, force_action, skew, vee_skew

from .fd import rel_err


def _energy(o_m_a, o_m_c, kt, kr):
    m = o_m_a.actInv(o_m_c)
    th = vee_skew(m.rotation)
    return 0.5 * (m.translation @ (kt * m.translation) + th @ (kr * th))


def test_skew():
    a, b = np.array([1.0, 2, 3]), np.array([-2.0, 0.5, 4])
    assert np.allclose(skew(a) @ b, np.cross(a, b))


def test_bushing_wrench_is_energy_gradient(rng):
    kt, kr = np.array([3e6, 2e6, 3e5]), np.array([1700.0, 1500.0, 170.0])
    for _ in range(5):
        o_m_a = pin.SE3.Random()
        o_m_c = o_m_a * pin.exp6(pin.Motion(0.05 * rng.standard_normal(6)))
        w, k_rel, k_a, a_m_c = bushing_wrench(o_m_a, o_m_c, kt, kr)
        h = 1e-7
        grad = np.zeros(6)
        for i in range(6):
            e = np.zeros(6)
            e[i] = h
            ep = _energy(o_m_a, o_m_c * pin.exp6(pin.Motion(e)), kt, kr)
            em = _energy(o_m_a, o_m_c * pin.exp6(pin.Motion(-e)), kt, kr)
            grad[i] = (ep - em) / (2 * h)
        assert rel_err(w, grad) < 1e-6
        # stiffness: derivative of w (in C) and of the wrench on A (in A)
        dk, dka = np.zeros((6, 6)), np.zeros((6, 6))
        for i in range(6):
            e = np.zeros(6)
            e[i] = h
            wp, _, _, mp_ = bushing_wrench(o_m_a, o_m_c * pin.exp6(pin.Motion(e)), kt, kr)
            wm, _, _, mm_ = bushing_wrench(o_m_a, o_m_c * pin.exp6(pin.Motion(-e)), kt, kr)
            dk[:, i] = (wp - wm) / (2 * h)
            dka[:, i] = (force_action(mp_) @ wp - force_action(mm_) @ wm) / (2 * h)
        assert rel_err(k_rel, dk) < 1e-6
        assert rel_err(k_a, dka) < 1e-6


def test_bushing_unstressed_and_small_angle():
    o_m_a = pin.SE3.Random()
    w, k_rel, _, _ = bushing_wrench(o_m_a, o_m_a, np.ones(3), np.ones(3))
    assert np.all(np.isfinite(k_rel)) and np.allclose(w, 0.0)
    assert np.allclose(k_rel, np.eye(6))  # rotation measure has unit slope at zero
    # theta equals the rotation vector to third order
    v = np.array([0.02, -0.03, 0.05])
    err = np.linalg.norm(vee_skew(pin.exp3(v)) - v)
    assert err <= 1.01 * np.linalg.norm(v) ** 3 / 6  # sin(a) = a - a^3/6 + ...
