"""Exact axle sensitivities against central finite differences of the full nonlinear axle
solve (a tolerance variable perturbed on one side, both corners and the bar re-solved)."""

from __future__ import annotations

import numpy as np
import pytest

from macpherson.axle.sensitivity import (
    axle_gradients,
    axle_sensitivity_sweep,
    build_axle_sensitivity_model,
)
from macpherson.axle.solve import AxleSolver
from macpherson.axle.tolerances import load_axle_tolerances
from macpherson.exceptions import ModelError
from macpherson.sensitivity.perturbed import DesignMap

TRAVEL = 0.03
NAMES = (
    "left.toe",
    "right.toe",
    "left.camber",
    "right.camber",
    "left.caster",
    "right.caster",
    "total_toe",
    "cross_camber",
    "cross_caster",
    "left.wheel_load",
    "right.wheel_load",
    "bar_torque",
)
#: Components checked: kinematic (a length, a lateral position, a clearance) and stiffness.
CHECKED = ("tie_rod_length", "lower_arm_Fy", "ball_B_clearance[z]", "bush_A_radial")


@pytest.fixture(scope="module")
def atol(spec):
    return load_axle_tolerances(spec)


def _fd_columns(am, atol, sides=(0, 1)):
    """Central differences of every characteristic for the CHECKED components."""
    maps = [
        DesignMap.build(sm, t) for sm, t in zip(am.corners, (atol.left, atol.right), strict=True)
    ]
    names = atol.right.component_names
    out = {}
    for side in sides:
        for cname in CHECKED:
            k = names.index(cname)
            kin = atol.right.variables[atol.right.components[k].variable].kinematic
            h = 1e-6 if kin else 1e-4 * maps[side].nominal[k]
            vals = []
            for sgn in (1.0, -1.0):
                designs = []
                for i, (sm, mp) in enumerate(zip(am.corners, maps, strict=True)):
                    x = mp.nominal.copy()
                    if i == side:
                        x[k] += sgn * h
                    designs.append(mp.apply(sm.q0, x))
                st = AxleSolver(am, designs=designs).solve(TRAVEL, TRAVEL)
                vals.append(axle_gradients(am, st, atol)[0])
            col = k + side * atol.n_left
            out[col] = {n: (vals[0][n] - vals[1][n]) / (2 * h) for n in NAMES}
    return out


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
@pytest.mark.parametrize("bar", [True, False])
def test_axle_sensitivities_against_central_differences(spec, atol, mode, bar):
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    sens = axle_sensitivity_sweep(am, atol, np.array([TRAVEL]))
    nl = atol.n_left
    for col, fd in _fd_columns(am, atol).items():
        for n in NAMES:
            exact = sens.gradient[n][0, col]
            scale = max(np.max(np.abs(sens.gradient[n][0])), 1e-9)  # bar_torque: 0 without bar
            assert abs(exact - fd[n]) <= 1e-6 * scale, (mode, bar, n, col, exact, fd[n])
    # the other side's variables: zero without the bar's compliant coupling
    for side, other in (("left", slice(nl, None)), ("right", slice(0, nl))):
        for n in ("toe", "camber", "caster"):
            g = sens.gradient[f"{side}.{n}"][0]
            cross = np.max(np.abs(g[other]))
            if bar and mode == "compliant":
                assert cross > 1e-6 * np.max(np.abs(g))  # the bar couples the sides
            else:
                assert cross <= 1e-12 * np.max(np.abs(g))


def test_the_bar_couples_the_sides_exactly(spec, atol):
    """With the bar (compliant) a left tolerance moves the right wheel: the coupled term
    against central differences, component by component."""
    am = build_axle_sensitivity_model(spec, atol, mode="compliant", bar=True)
    sens = axle_sensitivity_sweep(am, atol, np.array([TRAVEL]))
    for col, fd in _fd_columns(am, atol, sides=(0,)).items():
        for n in ("right.toe", "right.camber"):
            exact = sens.gradient[n][0, col]
            assert exact != 0.0
            assert exact == pytest.approx(fd[n], rel=1e-4, abs=1e-9 * abs(fd[n]) + 1e-14)


def test_axle_values_are_the_events_and_total_cross_definitions(spec, atol):
    from macpherson.axle.events import axle_event

    am = build_axle_sensitivity_model(spec, atol, mode="compliant")
    travel = np.array([-0.02, 0.0, 0.02])
    sens = axle_sensitivity_sweep(am, atol, travel)
    ev = axle_event(am, "parallel", travel)
    assert np.allclose(np.degrees(sens.values["total_toe"]), ev.axle["total_toe_deg"], atol=1e-12)
    assert np.allclose(
        np.degrees(sens.values["cross_camber"]), ev.axle["cross_camber_deg"], atol=1e-12
    )
    assert np.allclose(sens.values["right.toe"], ev.right["toe"], atol=1e-14)
    g = sens.gradient
    assert np.allclose(g["total_toe"], g["left.toe"] + g["right.toe"])
    assert np.allclose(g["cross_caster"], g["left.caster"] - g["right.caster"])
    assert not sens.gradient["total_toe"].flags.writeable


def test_sweep_errors(spec, atol):
    am = build_axle_sensitivity_model(spec, atol, mode="kinematic", bar=False)
    with pytest.raises(ModelError, match="event 'roll': the axle sensitivities run over"):
        axle_sensitivity_sweep(am, atol, np.array([0.0]), event="roll")
    with pytest.raises(ModelError, match="the travel must be finite numbers"):
        axle_sensitivity_sweep(am, atol, np.array([np.nan]))
    from macpherson.axle.model import build_axle

    plain = build_axle(spec, mode="kinematic", bar=False)  # no parameter sites
    with pytest.raises(ModelError, match="not built with this tolerance file's parameter sites"):
        axle_sensitivity_sweep(plain, atol, np.array([0.0]))
