"""Kinematic mode: joint invariants hold; results do not depend on bushing rates; compliant
results approach kinematic ones as bushings stiffen."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp


def _points(sm, q, names):
    """World positions of hardpoints (by their URDF link) at q."""
    data = sm.model.createData()
    pin.forwardKinematics(sm.model, data, q)
    hp = {h.name: h for h in sm.spec.hardpoints}
    out = {}
    for n in names:
        a = sm.attachment(hp[n].link, hp[n].xyz)
        out[n] = data.oMi[a.joint].act(a.point)
    return out, data


def test_strut_invariants(strut_spec, strut_sweeps):
    sm = mp.build_model(strut_spec, mode="kinematic")
    res = strut_sweeps["kinematic"]
    fixed, _ = _points(sm, sm.q0, ["A", "G", "C", "T"])  # chassis and the locked rack
    a, g, c, t = (fixed[k] for k in "AGCT")
    p0, _ = _points(sm, sm.q0, ["B", "H"])
    axis = (g - a) / np.linalg.norm(g - a)
    r0 = np.linalg.norm(np.cross(p0["B"] - a, axis))
    s0 = (p0["B"] - a) @ axis
    tie0 = np.linalg.norm(p0["H"] - t)
    for q in res.q:
        p, data = _points(sm, q, ["B", "H", "D"])
        # tie-rod length
        assert np.linalg.norm(p["H"] - t) == pytest.approx(tie0, abs=1e-9)
        # B on the A-G hinge circle
        assert np.linalg.norm(np.cross(p["B"] - a, axis)) == pytest.approx(r0, abs=1e-9)
        assert (p["B"] - a) @ axis == pytest.approx(s0, abs=1e-9)
        # C on the strut line (through D along the strut tube axis)
        j = sm.link_frames["strut_slider"][0]
        u = data.oMi[j].rotation @ np.asarray(sm.spec.joint("D_slide").axis)
        assert np.linalg.norm(np.cross(c - p["D"], u)) < 1e-9


def _scaled(spec, factor, torque=True):
    b = tuple(
        dataclasses.replace(
            x,
            force_stiffness=tuple(factor * np.array(x.force_stiffness)),
            torque_stiffness=tuple((factor if torque else 1.0) * np.array(x.torque_stiffness)),
        )
        for x in spec.bushings
    )
    return dataclasses.replace(spec, bushings=b)


def test_kinematic_independent_of_bushing_rates(spec):
    grid = mp.travel_grid("-80:90:34")
    r1 = mp.sweep(mp.build_model(spec, mode="kinematic"), grid)
    r2 = mp.sweep(mp.build_model(_scaled(spec, 0.1), mode="kinematic"), grid)
    for name in ("toe", "camber", "caster", "kpi", "wheel_load"):
        assert np.allclose(r1.values[name], r2.values[name], rtol=0, atol=1e-12)


def test_compliant_approaches_kinematic(spec):
    """Stiffening the bushings' *translational* rates turns each bushing into a ball joint at
    its centre, which is what the kinematic joints are (two balls on the A-G axis make the
    revolute); the rotational rates then only add forces to a determinate mechanism, whose
    effect on the geometry vanishes like 1/k. (Scaling the rotational rates too would clamp the
    top mount's rotation, which the kinematic spherical leaves free.)"""
    grid = mp.travel_grid("-80:90:34")
    kin = mp.sweep(mp.build_model(spec, mode="kinematic"), grid)
    errs = []
    for factor in (1.0, 10.0, 100.0, 1000.0):
        comp = mp.sweep(mp.build_model(_scaled(spec, factor, torque=False), mode="compliant"), grid)
        errs.append(
            max(np.max(np.abs(comp.values[n] - kin.values[n])) for n in ("toe", "camber", "caster"))
        )
    assert all(e2 < 0.2 * e1 for e1, e2 in zip(errs, errs[1:], strict=False))
    assert errs[-1] < 1e-5  # rad
