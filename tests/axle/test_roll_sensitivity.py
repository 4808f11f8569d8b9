"""Exact roll-steer sensitivities against central differences of the full roll event
(a tolerance variable perturbed on one side; the design state, the half tracks, the heave
keeping the axle load and the bar torque all re-solved)."""

from __future__ import annotations

import numpy as np
import pytest

from macpherson.axle.events import axle_event, axle_values, event_states
from macpherson.axle.roll_sensitivity import roll_steer_sensitivity
from macpherson.axle.sensitivity import build_axle_sensitivity_model
from macpherson.axle.solve import AxleSolver
from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables
from macpherson.exceptions import ModelError
from macpherson.sensitivity.perturbed import DesignMap

THETA = np.radians(2.0)
VARS = ("tie_rod_length", "lower_arm_Fy", "ball_B_clearance", "bush_A_radial")


@pytest.fixture(scope="module")
def atol(spec):
    return select_axle_variables(load_axle_tolerances(spec), only=VARS)


def _roll_steer(am, maps, side, k, step):
    """The roll event's roll steer at THETA with component ``k`` of one side moved by
    ``step`` [SI]."""
    designs = []
    for i, (sm, mp) in enumerate(zip(am.corners, maps, strict=True)):
        x = mp.nominal.copy()
        if i == side:
            x[k] += step
        designs.append(mp.apply(sm.q0, x))
    _, half, states = event_states(AxleSolver(am, designs=designs), "roll", np.array([THETA]))
    return axle_values(am, states[0], half)[0]["roll_steer_deg_per_deg"]


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
@pytest.mark.parametrize("bar", [True, False])
def test_roll_steer_sensitivity_against_central_differences(spec, atol, mode, bar):
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    sens = roll_steer_sensitivity(am, atol, np.array([THETA]))
    # the value is the roll event's
    ev = axle_event(am, "roll", np.array([THETA]))
    assert sens.values["roll_steer"][0] == pytest.approx(
        ev.axle["roll_steer_deg_per_deg"][0], abs=1e-14
    )
    g = sens.gradient["roll_steer"][0]
    scale = np.max(np.abs(g))
    maps = [
        DesignMap.build(sm, t) for sm, t in zip(am.corners, (atol.left, atol.right), strict=True)
    ]
    names = atol.right.component_names
    checked = ("tie_rod_length", "lower_arm_Fy", "bush_A_radial")
    if (mode, bar) != ("compliant", True):
        checked = checked[:2]
    for side in (0, 1):
        for cname in checked:
            k = names.index(cname)
            kin = atol.right.variables[atol.right.components[k].variable].kinematic
            h = 1e-5 if kin else 1e-3 * maps[side].nominal[k]
            fd = (_roll_steer(am, maps, side, k, h) - _roll_steer(am, maps, side, k, -h)) / (2 * h)
            exact = g[k + side * atol.n_left]
            assert abs(exact - fd) <= 1e-6 * scale, (mode, bar, side, cname, exact, fd)


def test_roll_steer_errors(spec, atol):
    am = build_axle_sensitivity_model(spec, atol, mode="kinematic", bar=False)
    with pytest.raises(ModelError, match="the roll angles must be finite numbers"):
        roll_steer_sensitivity(am, atol, np.array([]))
