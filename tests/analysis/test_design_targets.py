"""Steer-range targets of the geometry design (``over_rack_mm``): values against the steering
event of the rebuilt geometry, exact gradients against central differences of the full
computation, the file's refusals."""

from __future__ import annotations

import numpy as np
import pytest

from macpherson.analysis.design import DesignSetup
from macpherson.description.design_problem import parse_design_problem
from macpherson.events.steering import steering_sweep
from macpherson.exceptions import FormatError, ModelError
from macpherson.model.model import build_model
from tests.analysis.design_cases import central_objective, rebuilt

_DEG = 180.0 / np.pi


def rack_problem(*targets) -> dict:
    return {
        "suspension": "macpherson",
        "travel": {"from_mm": -20.0, "to_mm": 20.0, "step_mm": 20.0},
        "variable": [
            {"hardpoint": "T", "components": ["y", "z"], "min_mm": -15.0, "max_mm": 15.0},
            {"hardpoint": "H", "components": ["x"], "min_mm": -15.0, "max_mm": 15.0},
        ],
        "target": list(targets)
        or [
            {
                "characteristic": "steer",
                "curve": [[-30.0, 6.0], [30.0, -6.0]],
                "over_rack_mm": [-30.0, 30.0],
                "rack_step_mm": 15.0,
            },
            {
                "characteristic": "camber",
                "change": True,
                "value": 0.0,
                "over_rack_mm": [-30.0, 30.0],
                "rack_step_mm": 15.0,
                "travel_mm": 20.0,
            },
        ],
        "reliability": {"target": 0.997, "characteristics": ["toe"]},
    }


@pytest.fixture(scope="module")
def rack_setup() -> DesignSetup:
    return DesignSetup(parse_design_problem(rack_problem(), path="rack.toml"))


def test_rack_curves_are_the_steering_event_of_the_rebuilt_geometry(rack_setup):
    s = rack_setup
    h = np.array([4.0, -3.0, 2.0])
    p = s.point(np.concatenate([h, np.zeros(0)]))
    spec, _ = rebuilt("macpherson", {"T.y+=": 4.0, "T.z+=": -3.0, "H.x+=": 2.0})
    sm = build_model(spec)
    t0, t1 = s.problem.targets
    st = steering_sweep(sm, t0.rack_mm * 1e-3)
    idx = np.searchsorted(t0.rack_mm, t0.travel_mm)
    np.testing.assert_allclose(p.rack_curves["steer #1"], st.steer[idx] * _DEG, atol=1e-9)
    st = steering_sweep(sm, t1.rack_mm * 1e-3, travel=0.02)
    cam = st.values["camber"] * _DEG
    zero = int(np.argmin(np.abs(t1.rack_mm)))
    np.testing.assert_allclose(p.rack_curves["camber #2"], cam[idx] - cam[zero], atol=1e-9)
    assert np.ptp(p.rack_curves["camber #2"]) > 0.1  # camber changes with steer: not empty


def test_rack_target_gradient_matches_central_differences(rack_setup):
    """The objective's gradient (exact steering sensitivities at every steered equilibrium,
    design variables as position components) against central differences of rebuilt,
    re-steered geometries."""
    s = rack_setup
    z = np.array([4.0, -3.0, 2.0])
    f, grad, _ = s.objective(z)
    for j in range(z.size):
        fd = central_objective(s, z, j, h=0.02)
        assert grad[j] == pytest.approx(fd, rel=1e-5, abs=1e-9 * f), j
    assert np.min(np.abs(grad)) > 1e-4 * np.max(np.abs(grad))  # every variable acts


def test_rack_target_refusals():
    bad = {"characteristic": "bump_steer", "value": 0.0, "over_rack_mm": [-10.0, 10.0]}
    with pytest.raises(
        FormatError, match=r"characteristic = 'bump_steer' .*over rack travel \(valid: steer"
    ):
        parse_design_problem(rack_problem(bad), path="r.toml")
    both = {"characteristic": "steer", "value": 0.0, "over_rack_mm": [-10.0, 10.0], "at_mm": 0}
    with pytest.raises(FormatError, match=r"at_mm with over_rack_mm: give one axis"):
        parse_design_problem(rack_problem(both), path="r.toml")
    step = {
        "characteristic": "steer",
        "value": 0.0,
        "over_rack_mm": [-10.0, 10.0],
        "rack_step_mm": 3.0,
    }
    with pytest.raises(FormatError, match=r"rack_step_mm = 3.0 must divide the rack range"):
        parse_design_problem(rack_problem(step), path="r.toml")
    wheel = {"characteristic": "toe", "value": 0.0, "over_mm": [-10.0, 10.0], "rack_step_mm": 5.0}
    with pytest.raises(FormatError, match=r"rack_step_mm belongs to a steer-range target"):
        parse_design_problem(rack_problem(wheel), path="r.toml")
    ack = {"characteristic": "ackermann_error", "value": 0.0, "over_rack_mm": [-20.0, 20.0]}
    with pytest.raises(ModelError, match=r"target #1: ackermann_error is undefined at rack"):
        DesignSetup(parse_design_problem(rack_problem(ack), path="r.toml"))


def test_rack_target_design_and_report(tmp_path):
    """A short optimization of the steer-range targets lowers the objective; the report
    plots them and the JSON carries their curves at the rack positions."""
    import json

    from macpherson.analysis.design import DesignOptions, run_design
    from macpherson.output.design_report import write_design_report

    p = parse_design_problem(rack_problem(), path="rack.toml")
    r = run_design(p, options=DesignOptions(max_iter=4))
    assert r.optimal.objective < r.initial.objective
    files = {f.name for f in write_design_report(r, tmp_path)}
    assert {"fig_curves.png", "viewer.html"} <= files
    out = json.loads((tmp_path / "design.json").read_text())
    assert len(out["optimal"]["rack_curves"]["steer #1"]) == 5
