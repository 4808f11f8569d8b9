"""The bundled strut's bump and rebound stops (``[bump_stops]`` of its hardpoint table): they
change nothing within the analysed -80..+90 mm travel (sweeps in both modes, the exact
sensitivities, the study's Table 4 reliabilities, against the same table built without them),
engage beyond it, and move with the hardpoints they sit on."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest

import macpherson as mp
from macpherson.analysis import reliability as ra
from macpherson.analysis.study import PAPER_COST_CAP_RATIO, StudyOptions, allocation_problem
from macpherson.description import build_urdf, load_hardpoints
from macpherson.description.hardpoint_binding import (
    bind_hardpoint,
    design_placements,
    hardpoint_position,
    move_hardpoint,
)
from macpherson.description.tolerances import load_tolerances, parse_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.solve.equilibrium import wheel_centre_height
from reliability import allocate_min_cost, allocate_target_matching

from ..tables import add_hardpoint_variables

URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"
TABLE = load_hardpoints(URDF_DIR / "macpherson.hardpoints.toml")
TRAVEL = np.arange(-80, 91, 1) * 1e-3  # the study's grid
STOPS = ("jounce_bumper", "rebound_stop")


def _spec(table) -> mp.SuspensionSpec:
    return mp.parse_spec(build_urdf(table), path="macpherson.urdf")


@pytest.fixture(scope="module")
def pair():
    """(with the stops, without them): the bundled file and the same table without stops."""
    assert tuple(TABLE.stops) == STOPS
    bundled = mp.load_spec(URDF_DIR / "macpherson.urdf")
    assert [e.name for e in bundled.elements] == list(STOPS)
    return bundled, _spec(replace(TABLE, stops=MappingProxyType({})))


def _same(a: np.ndarray, b: np.ndarray, what: str) -> None:
    """Equal to 1e-12 of the quantity's scale (bit for bit today)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = max(float(np.abs(b).max(initial=0.0)), 1e-300)
    assert a.shape == b.shape and np.abs(a - b).max(initial=0.0) <= 1e-12 * scale, what


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_sweeps_unchanged_within_the_travel(pair, mode):
    with_stops, without = (mp.sweep(mp.build_model(s, mode=mode), TRAVEL) for s in pair)
    assert set(with_stops.values) == set(without.values)
    for key, val in without.values.items():
        _same(with_stops.values[key], val, key)
    _same(with_stops.q, without.q, "q")
    assert with_stops.warnings == without.warnings


@pytest.fixture(scope="module")
def sensitivities(pair):
    tol = [load_tolerances(URDF_DIR / "macpherson.tolerances.toml", s) for s in pair]
    out = {}
    for mode in ("compliant", "kinematic"):
        out[mode] = tuple(
            sensitivity_sweep(build_sensitivity_model(s, t, mode=mode), t, TRAVEL)
            for s, t in zip(pair, tol, strict=True)
        )
    return out


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_sensitivities_unchanged_within_the_travel(sensitivities, mode):
    a, b = sensitivities[mode]
    assert set(a.gradient) == set(b.gradient) and len(b.gradient) > 5
    for key, g in b.gradient.items():
        _same(a.gradient[key], g, key)
    assert np.abs(b.gradient["toe"]).max() > 0.0  # not a comparison of zeros


def test_table4_reliabilities_unchanged(sensitivities):
    """The study's Table 4 (initial and optimal cost and minimum reliabilities, both
    formulations) from the MVFO allocation problem of each design."""
    opts = StudyOptions(travel=TRAVEL, cost_cap_ratio=PAPER_COST_CAP_RATIO)
    rows = []
    for sens in sensitivities["compliant"]:
        problem = allocation_problem(sens, opts)
        paper = allocate_target_matching(
            problem, target=opts.target, cost_cap_ratio=opts.cost_cap_ratio
        )
        cheap = allocate_min_cost(problem, target=opts.target)
        rows.append(
            (
                [paper.cost_initial, paper.cost_optimal, cheap.cost_optimal],
                paper.min_reliability_initial,
                paper.min_reliability_optimal,
                cheap.min_reliability_optimal,
                paper.T_opt,
                cheap.T_opt,
                [t.min_value for t in ra.mvfo_over_travel(sens).values()],
            )
        )
    for a, b in zip(*rows, strict=True):
        _same(a, b, "table 4")
    assert 0.5 < min(rows[0][1]) < min(rows[0][2]) < 0.997 <= min(rows[0][3]) + 1e-9


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_stops_engage_beyond_the_travel(pair, mode):
    """Swept to -100..+110 mm (no range check refuses it): the same equilibria (to solver
    precision) up to about +93 mm (bump) and -83 mm (rebound), then the stops carry load."""
    grid = np.arange(-100, 111, 1) * 1e-3
    with_stops, without = (mp.sweep(mp.build_model(s, mode=mode), grid) for s in pair)
    extra = with_stops.values["wheel_load"] - without.values["wheel_load"]
    # in contact: more than 0.01 N (the positions of one batch share Newton's iterations, so
    # those beyond contact move the others' results at solver precision: < 1e-3 N, 1e-13 rad)
    touched = np.abs(extra) > 0.01
    bump, rebound = grid[touched & (grid > 0)], grid[touched & (grid < 0)]
    assert 0.091 <= bump.min() <= 0.096 and -0.086 <= rebound.max() <= -0.081
    assert np.all(touched[(grid >= bump.min()) | (grid <= rebound.max())])
    assert np.all(extra[grid >= bump.min()] > 0.0)  # the bump stop pushes the wheel down
    assert np.all(np.diff(extra[grid >= bump.min()]) > 0.0)  # progressive
    assert extra[-1] > 500.0  # about 1.2 kN at +110 mm
    assert np.all(extra[grid <= rebound.max()] < 0.0)  # the rebound stop holds the wheel up
    assert extra[0] < -5000.0  # stiff: about 17 kN at -100 mm
    for key in ("toe", "camber"):
        a, b = with_stops.values[key][~touched], without.values[key][~touched]
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12), key
        # compliant: the stop's load deflects the bushings; kinematic: the geometry is the
        # mechanism's alone
        moved = not np.allclose(with_stops.values[key][touched], without.values[key][touched])
        assert moved == (mode == "compliant"), key


# ---------------------------------------------------------------------------------------
# hardpoints: a stop end that sits on a hardpoint moves with it


def _engaged_spec() -> mp.SuspensionSpec:
    """The bundled table with the bump stop's clearance cut to 60 mm: engaged from about
    +60 mm of wheel travel."""
    stops = dict(TABLE.stops)
    stops["jounce_bumper"] = replace(stops["jounce_bumper"], clearance=0.060)
    return _spec(replace(TABLE, stops=MappingProxyType(stops)))


def _by_hand(spec: mp.SuspensionSpec, name: str, d: np.ndarray) -> mp.SuspensionSpec:
    """``move_hardpoint`` for every entity but the stops, then the stop ends at the hardpoint
    moved by ``d`` (vehicle axes, into each end's link) with their contact lengths kept."""
    p = hardpoint_position(spec, name)
    moved = move_hardpoint(replace(spec, elements=()), name, d)
    world = design_placements(spec)
    out = []
    for e in spec.elements:
        ends = {}
        for side in ("a", "b"):
            link, xyz = getattr(e, f"link_{side}"), np.asarray(getattr(e, f"point_{side}"))
            at = np.linalg.norm(world[link].act(xyz) - p) < 1e-9
            ends[f"point_{side}"] = tuple(xyz + (world[link].rotation.T @ d if at else 0.0))
        out.append(replace(e, **ends))
    return replace(moved, elements=tuple(out))


@pytest.mark.parametrize("name", ["C", "D"])
def test_moving_a_hardpoint_moves_the_stop_ends_on_it(name):
    spec = _engaged_spec()
    targets = dict(bind_hardpoint(spec, name).targets)
    side = "A" if name == "C" else "B"
    assert all(targets[f"bump_stop:{s}:{side}"] == 1.0 for s in STOPS)
    d = np.array([0.002, -0.003, 0.004])
    moved, ref = move_hardpoint(spec, name, d), _by_hand(spec, name, d)
    for e, r, e0 in zip(moved.elements, ref.elements, spec.elements, strict=True):
        assert np.allclose(e.point_a, r.point_a, atol=1e-15)
        assert np.allclose(e.point_b, r.point_b, atol=1e-15)
        assert e.contact_length == e0.contact_length  # the stop itself is unchanged
        assert e.point_a != e0.point_a if name == "C" else e.point_b != e0.point_b


def test_hardpoint_sensitivity_through_an_engaged_stop():
    """Eq. 15 for hardpoint coordinates of the stop's ends (its parameter sites) against
    central differences of re-solved designs with the point and the stop ends moved by
    hand: the stop is engaged, so an end left behind would show."""
    spec = _engaged_spec()
    data = tomllib.loads((URDF_DIR / "macpherson.tolerances.toml").read_text(encoding="utf-8"))
    points = [("D", "z"), ("C", "x")]
    add_hardpoint_variables(data, spec, points)
    tol = parse_tolerances(data, spec)
    travel = np.array([0.07, 0.085])
    sm = build_sensitivity_model(spec, tol)
    sens = sensitivity_sweep(sm, tol, travel)
    z0 = wheel_centre_height(sm, sm.create_data(), sm.q0)
    plain = mp.sweep(mp.build_model(_spec(replace(TABLE, stops=MappingProxyType({})))), travel)
    assert np.all(sens.sweep.values["wheel_load"] > plain.values["wheel_load"] + 200.0)
    h = 1e-5
    for n, c in points:
        col = tol.variables[tol.names.index(f"hp_{n}_{c}")].components[0]
        d = np.zeros(3)
        d["xyz".index(c)] = h
        vals = []
        for s in (1.0, -1.0):
            rm = mp.build_model(_by_hand(spec, n, s * d))
            z = wheel_centre_height(rm, rm.create_data(), rm.q0)
            vals.append(mp.sweep(rm, travel + (z0 - z)).values)
        for key in ("toe", "camber", "wheel_load"):
            fd = (vals[0][key] - vals[1][key]) / (2 * h)
            assert np.allclose(sens.gradient[key][:, col], fd, rtol=1e-5, atol=1e-7), (n, key)


def test_far_beyond_the_travel_the_solid_bumper_is_refused(capsys):
    """Swept to +250 mm the jounce bumper would be 157 mm into a 30 mm curve (the ends 4 mm
    apart): out of the strut's reach, refused in one line (without the stops the same sweep
    runs, with its beyond-reach warnings: tests/solve/test_hardening_physics.py)."""
    from macpherson.cli.main import main

    assert main(["sweep", str(URDF_DIR / "macpherson.urdf"), "--travel=0:250:50"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Newton did not converge" in err and "+250" in err
    assert main(["sweep", str(URDF_DIR / "macpherson.urdf"), "--travel=0:200:50"]) == 0
