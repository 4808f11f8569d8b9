"""The axle's roll event at a perturbed design for FORM: roll steer's exact gradient at a
design 2 sigma out (bushing rates included) against central differences of that design's
full roll event re-solved (design state, half tracks, axle load, heave, bar)."""

from __future__ import annotations

import numpy as np
import pytest

import macpherson.axle.reliability as reliability_module
from macpherson.axle.reliability import axle_reliability_summary
from macpherson.axle.roll_model import AxleRollModel
from macpherson.axle.roll_sensitivity import roll_steer_sensitivity
from macpherson.axle.sensitivity import build_axle_sensitivity_model
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables
from macpherson.exceptions import AssemblyError, EquilibriumConvergenceError

THETA = np.radians(2.0)
VARS = ("tie_rod_length", "ball_B_clearance", "bush_A_radial", "bush_C_radial")


@pytest.fixture(scope="module")
def atol(spec):
    return select_axle_variables(load_axle_tolerances(spec, side_correlation=0.3), only=VARS)


def _design(rm: AxleRollModel, atol) -> np.ndarray:
    """Every component 2 sigma out, alternating signs (both bushing rates of each side)."""
    signs = np.where(np.arange(len(atol.components)) % 2, 1.0, -1.0)
    return rm.map.nominal + 2.0 * atol.sigma() * signs


@pytest.mark.parametrize(("mode", "bar"), [("compliant", True), ("kinematic", True)])
def test_roll_steer_gradient_at_a_perturbed_design(spec, atol, mode, bar):
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    rm = AxleRollModel(am, atol, THETA)
    x = _design(rm, atol)
    vals, grads = rm.values_and_gradients(x)
    assert vals["roll_steer"] == pytest.approx(rm.values(x)["roll_steer"], abs=1e-15)
    g = grads["roll_steer"]
    scale = np.max(np.abs(g))
    rate = rm.map.nominal != 0.0  # the bushing rates [N/m, N m/rad]
    assert rate.sum() == 4
    for k in range(x.size):
        if rate[k] and mode == "kinematic":
            continue  # no bushings: checked exactly zero below
        h = 1e-4 * rm.map.nominal[k] if rate[k] else 1e-5
        e = np.zeros(x.size)
        e[k] = h
        fd = (rm.values(x + e)["roll_steer"] - rm.values(x - e)["roll_steer"]) / (2 * h)
        assert abs(g[k] - fd) <= 2e-8 * scale, (atol.component_names[k], g[k], fd)
        if rate[k] and mode == "compliant":  # tiny per N/m: also against itself
            assert abs(g[k] - fd) <= 2e-6 * abs(g[k]), (atol.component_names[k], g[k], fd)
    if mode == "compliant":
        # the design's bushing rates matter: at nominal rates the gradient is another one
        d = rm.map.apply(am, x)
        nominal_rates = ((d[0][0], None), (d[1][0], None))
        other = roll_steer_sensitivity(am, atol, np.array([THETA]), designs=nominal_rates)
        assert np.max(np.abs(other.gradient["roll_steer"][0][rate] - g[rate])) > 0.05 * np.max(
            np.abs(g[rate])
        )
    else:  # no bushings: the rates do not move anything
        assert np.all(g[rate] == 0.0)


def test_at_nominal_the_gradient_is_the_mvfo_one(spec, atol):
    am = build_axle_sensitivity_model(spec, atol, mode="compliant", bar=True)
    rm = AxleRollModel(am, atol, THETA)
    vals, grads = rm.values_and_gradients(rm.map.nominal)
    sens = roll_steer_sensitivity(am, atol, np.array([THETA]))
    assert vals["roll_steer"] == pytest.approx(sens.values["roll_steer"][0], abs=1e-15)
    g0 = sens.gradient["roll_steer"][0]
    assert np.max(np.abs(grads["roll_steer"] - g0)) <= 1e-12 * np.max(np.abs(g0))


def test_a_design_out_of_reach_raises(spec):
    atol = select_axle_variables(load_axle_tolerances(spec), only=("tie_rod_length",))
    am = build_axle_sensitivity_model(spec, atol, mode="kinematic", bar=False)
    rm = AxleRollModel(am, atol, THETA)
    far = np.array([0.5, 0.0])  # the left tie rod 0.5 m long
    with pytest.raises(AssemblyError, match="Newton did not converge"):
        rm.values(far)
    with pytest.raises(AssemblyError, match="Newton did not converge"):
        rm.values_and_gradients(far)


def test_form_entry_of_a_roll_design_point_out_of_reach(spec, monkeypatch):
    """The summary records the error (value None, not converged) instead of a number."""

    class OutOfReach(AxleRollModel):
        def values(self, x):
            raise EquilibriumConvergenceError("Newton did not converge", travel=0.0)

    monkeypatch.setattr(reliability_module, "AxleRollModel", OutOfReach)
    atol = select_axle_variables(load_axle_tolerances(spec), only=("lower_arm_Fy",))
    out = axle_reliability_summary(
        spec,
        atol,
        np.array([0.0]),
        mode="kinematic",
        bar=False,
        roll=np.array([THETA]),
        method="form",
    )
    e = out["roll_steer"]["min_form"]
    assert e["value"] is None and e["converged"] is False and e["roll_deg"] == pytest.approx(2.0)
    assert "Newton did not converge" in e["error"]
    assert out["total_toe"]["min_form"]["converged"]  # the others unaffected
