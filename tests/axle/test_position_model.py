"""The axle at one position for FORM: exact gradients at perturbed designs, FORM."""

from __future__ import annotations

import numpy as np
import pytest

from macpherson.analysis.position_reliability import form_at
from macpherson.axle.description import load_axle
from macpherson.axle.position_model import AxlePositionModel
from macpherson.axle.reliability import axle_travel_reliability
from macpherson.axle.sensitivity import build_axle_sensitivity_model
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables

VARS = ("tie_rod_length", "cyl_D_conical_clearance", "bush_C_radial")


@pytest.fixture(scope="module")
def case():
    spec = load_axle()
    atol = select_axle_variables(load_axle_tolerances(spec, side_correlation=0.3), only=VARS)
    am = build_axle_sensitivity_model(spec, atol, mode="compliant", bar=True)
    return spec, atol, AxlePositionModel(am, atol, -0.03)


def test_gradients_at_a_perturbed_design_against_central_differences(case):
    _, atol, pm = case
    rng = np.random.default_rng(0)
    x = pm.map.nominal + 2.0 * atol.sigma() * rng.standard_normal(len(atol.components))
    vals, grads = pm.values_and_gradients(x)
    assert vals == pytest.approx(pm.values(x), abs=1e-15)
    for k in range(x.size):
        h = 1e-6 if pm.map.nominal[k] == 0 else 1e-4 * pm.map.nominal[k]
        e = np.zeros(x.size)
        e[k] = h
        vp, vm = pm.values(x + e), pm.values(x - e)
        for name in ("total_toe", "cross_camber"):
            fd = (vp[name] - vm[name]) / (2 * h)
            scale = np.max(np.abs(grads[name]))
            assert abs(grads[name][k] - fd) <= 1e-6 * scale, (name, k)


def test_form_on_the_nonlinear_axle_is_mvfo_for_small_tolerances(case):
    spec, atol, pm = case
    _, tr = axle_travel_reliability(
        spec, atol, np.array([-0.03]), mode="compliant", bar=True, roll=np.array([0.0])
    )
    for name in ("total_toe", "cross_camber"):
        t = tr[name]
        e = form_at(pm, name, t.nominal[0] - t.band, t.nominal[0] + t.band)[0]
        assert e.converged
        assert e.reliability == pytest.approx(t.reliability[0], abs=1e-3)
        assert e.importance.sum() == pytest.approx(1.0)
