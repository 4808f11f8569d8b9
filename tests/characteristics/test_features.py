"""Sign conventions on hand-made cases; characteristic gradients vs finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from macpherson import conventions as cv
from macpherson.characteristics.features import (
    feature_context,
    feature_jacobian,
    feature_names,
    features,
    geometric_gradients,
    geometric_values,
)

from ..fd import rel_err, tangent_fd


@pytest.mark.parametrize("side", [1, -1])
def test_toe_camber_signs(side):
    t, c = np.radians(0.5), np.radians(-1.2)
    # toe-in: the outboard end of the spin axis turns forward (-x); camber top-out: it dips.
    spin = np.array([-np.sin(t) * np.cos(c), side * np.cos(t) * np.cos(c), -np.sin(c)])
    assert cv.toe(spin, side) == pytest.approx(t)
    assert cv.camber(spin, side) == pytest.approx(c)


@pytest.mark.parametrize("side", [1, -1])
def test_caster_kpi_scrub_trail_signs(side):
    lower = np.array([0.0, side * 0.70, 0.0])
    # axis leaning rearward (+x) and inboard going up
    upper = lower + np.array([0.03, -side * 0.12, 0.6])
    assert cv.caster(lower, upper) == pytest.approx(np.arctan(0.03 / 0.6))
    assert cv.kpi(lower, upper, side) == pytest.approx(np.arctan(0.12 / 0.6))
    ground = cv.steer_axis_ground_point(lower, upper, -0.2)
    assert ground[2] == pytest.approx(-0.2)
    contact = np.array([0.0, side * 0.72, -0.2])
    # axis meets the ground outboard (+side) and ahead (-x) of the lower point
    assert cv.scrub_radius(contact, ground, side) == pytest.approx(0.02 - 0.2 * 0.12 / 0.6)
    assert cv.trail(contact, ground) == pytest.approx(0.2 * 0.03 / 0.6)


def test_contact_point_below_centre():
    spin = np.array([0.0, 1.0, 0.0])
    assert np.allclose(cv.contact_point(np.zeros(3), spin, 0.3), [0, 0, -0.3])


def test_gradients_vs_fd(model, rng):
    sd = model.create_data()
    ctx = feature_context(model, sd)
    q = pin.integrate(model.model, model.q0, 0.05 * rng.standard_normal(model.nv))
    pin.computeJointJacobians(model.model, sd.data, q)
    x = features(model, sd)
    jx = feature_jacobian(model, sd)
    jx_fd = tangent_fd(model.model, q, lambda z: features(model, sd, z))
    assert rel_err(jx, jx_fd) < 1e-7
    g = geometric_gradients(x, ctx)
    h = 1e-7
    for name in feature_names():
        fd = np.array(
            [
                (geometric_values(x + h * e, ctx)[name] - geometric_values(x - h * e, ctx)[name])
                / (2 * h)
                for e in np.eye(x.size)
            ]
        )
        assert rel_err(g[name], fd) < 1e-6, name
