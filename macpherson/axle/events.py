"""The axle's K&C events (body fixed), as Adams/Car's standard suspension analyses:

* ``parallel`` (parallel wheel travel): both wheel centres at travel ``s``;
* ``opposite`` (opposite wheel travel): left ``+s``, right ``-s``;
* ``single`` (single wheel travel): one wheel at ``s``, the other at design;
* ``roll`` (roll & vertical force): a body roll angle ``theta`` at constant total axle
  load: ``s_L = h - t_L tan(theta)``, ``s_R = h + t_R tan(theta)`` (``t_i`` the design half
  tracks, contact patch to the centre line), the common heave ``h`` found by Newton so that
  ``F_L + F_R`` keeps its design value (exact derivative from the coupled tangent).

Positive roll: the body rolls to the right (right side down; the right wheel in bump
relative to the body), as in a left-hand turn. At every position the axle keys are computed
(:func:`axle_values`): the roll moment of the wheel loads about the centre line at the design
pad positions, ``M = t_R F_R - t_L F_L`` (resisting a positive roll), and the roll-path
derivatives at that position (roll stiffness ``dM/dtheta`` with the heave adjusted to keep the
axle load, roll steer, roll camber), exact from the coupled tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from macpherson import conventions as cv
from macpherson.axle.model import AxleModel
from macpherson.axle.solve import AxleSolver, AxleState, coupled_jacobian
from macpherson.characteristics.features import (
    feature_context,
    features,
    geometric_gradients,
)
from macpherson.characteristics.registry import CHARACTERISTICS
from macpherson.elements.anti_roll_bar import arm_angle_derivatives
from macpherson.events.loads import LOAD_KINDS, load_array
from macpherson.exceptions import ConvergenceError, ModelError
from macpherson.solve.physical_checks import check_sweep
from macpherson.solve.sweep import json_number, position_values
from reliability.results import freeze_fields

__all__ = [
    "AXLE_KEYS",
    "AXLE_SIGNS",
    "EVENTS",
    "STEER_KEYS",
    "AxleEvent",
    "ackermann",
    "axle_event",
    "axle_values",
    "design_half_tracks",
    "event_states",
    "roll_centre",
]

#: The events and their abscissa key.
EVENTS = {
    "parallel": "travel_mm",
    "opposite": "travel_mm",
    "single": "travel_mm",
    "roll": "roll_deg",
    "steer": "rack_travel_mm",
    "load": "load_N",
}
#: Factor from SI to each abscissa key's unit.
_ABSCISSA = {
    "travel_mm": 1e3,
    "rack_travel_mm": 1e3,
    "roll_deg": 180.0 / math.pi,
    "load_N": 1.0,
    "load_Nm": 1.0,
}
#: Keys of the steer event only (units in the names).
STEER_KEYS = (
    "steer_left_deg",
    "steer_right_deg",
    "ackermann_ideal_inner_deg",
    "ackermann_error_deg",
    "ackermann_percent",
)
_DEG = 180.0 / math.pi
#: Axle keys: name -> factor from SI to the unit in the name.
AXLE_KEYS = {
    "roll_deg": _DEG,
    "heave_mm": 1e3,
    "total_wheel_load_N": 1.0,
    "roll_moment_Nm": 1.0,
    "roll_stiffness_Nm_per_deg": 1.0 / _DEG,
    "roll_stiffness_springs_Nm_per_deg": 1.0 / _DEG,
    "roll_stiffness_bar_Nm_per_deg": 1.0 / _DEG,
    "roll_stiffness_bushings_Nm_per_deg": 1.0 / _DEG,
    "roll_steer_deg_per_deg": 1.0,
    "roll_camber_deg_per_deg": 1.0,
    "roll_centre_height_mm": 1e3,
    "roll_centre_lateral_mm": 1e3,
    "track_change_mm": 1e3,
    "total_toe_deg": _DEG,
    "cross_camber_deg": _DEG,
    "cross_caster_deg": _DEG,
    "bar_torque_Nm": 1.0,
    "bar_twist_deg": _DEG,
    "bar_angle_left_deg": _DEG,
    "bar_angle_right_deg": _DEG,
    "bar_link_force_left_N": 1.0,
    "bar_link_force_right_N": 1.0,
    "bar_motion_ratio_left_deg_per_mm": _DEG * 1e-3,
    "bar_motion_ratio_right_deg_per_mm": _DEG * 1e-3,
}
#: Axle keys' sign or definition, for labels (``total_``/``cross_`` keys and the keys of a
#: registered characteristic, ``roll_camber``, ``roll_centre_height``, take the
#: characteristic's; docs/kc-events.md has the full definitions).
AXLE_SIGNS = {
    "roll_deg": "body roll, right side down positive",
    "heave_mm": "common heave, bump positive",
    "total_wheel_load_N": "left + right",
    "roll_moment_Nm": "wheel loads about the centre line, resisting a positive roll positive",
    "roll_stiffness_Nm_per_deg": "d(roll moment)/d(roll) at constant axle load",
    "roll_stiffness_springs_Nm_per_deg": "the springs' share",
    "roll_stiffness_bar_Nm_per_deg": "the bar's share",
    "roll_stiffness_bushings_Nm_per_deg": "the rest: bushings, stops, geometric terms",
    "roll_steer_deg_per_deg": "d(mean steer)/d(roll), steer to the left positive",
    "roll_centre_lateral_mm": "from the centre line, to the right positive",
    "track_change_mm": "sum of the half-track changes, outboard positive",
    "bar_torque_Nm": "k_t (phi_L - phi_R)",
    "bar_twist_deg": "phi_L - phi_R",
    "bar_angle_left_deg": "left arm from design, own side's mirrored frame",
    "bar_angle_right_deg": "right arm from design, own side's mirrored frame",
    "bar_link_force_left_N": "drop link, tension positive",
    "bar_link_force_right_N": "drop link, tension positive",
    "bar_motion_ratio_left_deg_per_mm": "d(phi_L)/d(s_L)",
    "bar_motion_ratio_right_deg_per_mm": "d(phi_R)/d(s_R)",
}
#: Newton on the common heave of the roll event: tolerance on the axle load (relative).
TOL_LOAD = 1e-10
MAX_HEAVE_ITER = 30


@dataclass(frozen=True)
class AxleEvent:
    """An axle event's result (SI inside; :meth:`to_dict` in engineering units).

    Attributes:
        event: One of :data:`EVENTS`.
        mode: ``compliant`` or ``kinematic``.
        abscissa: The abscissa key (``travel_mm``, ``roll_deg``, ``rack_travel_mm``,
            ``load_N`` or ``load_Nm``).
        x: The abscissa (SI: m, rad, N or N m).
        travel: Wheel travels (n, 2) [m], columns left, right.
        left, right: Characteristic name -> (n,) SI, as a sweep's ``values``.
        axle: Axle key -> (n,) in the key's unit (:data:`AXLE_KEYS`).
        warnings: What the event found questionable (one line each).
        q_left, q_right: Each corner's solved configurations (n, nq of its own model), row
            ``i`` at position ``i`` (what the viewer draws, :mod:`macpherson.viewer.axle_scene`).
        load: The load event's load kind (:data:`~macpherson.events.loads.LOAD_KINDS`),
            else None.
    """

    event: str
    mode: str
    abscissa: str
    x: np.ndarray
    travel: np.ndarray
    left: dict
    right: dict
    axle: dict
    warnings: tuple[str, ...] = ()
    q_left: np.ndarray | None = None
    q_right: np.ndarray | None = None
    load: str | None = None

    def __post_init__(self) -> None:
        freeze_fields(self)

    def to_dict(self) -> dict:
        """The JSON layout (docs/kc-events.md)."""
        factor = _ABSCISSA[self.abscissa]
        out: dict = {
            "kind": "axle",
            "event": self.event,
            "mode": self.mode,
            "abscissa": self.abscissa,
        }
        if self.load is not None:
            out["load"] = self.load
        if self.event in ("steer", "load"):  # both wheels held at one travel
            out["held_travel_mm"] = json_number(float(self.travel[0, 0]) * 1e3)
        out[self.abscissa] = [json_number(v * factor) for v in self.x]
        for side, vals in (("left", self.left), ("right", self.right)):
            out[side] = {
                ch.key: [json_number(v * ch.factor) for v in vals[name]]
                for name, ch in CHARACTERISTICS.items()
                if name in vals
            }
        for k, v in self.axle.items():
            if k != self.abscissa:
                out[k] = [json_number(float(x)) for x in v]
        out["warnings"] = list(self.warnings)
        return out

    def csv_table(self) -> tuple[list[str], list[list[float]]]:
        """Header and rows: the abscissa, ``left_``/``right_`` characteristic columns, the
        axle keys (engineering units; NaN where undefined)."""
        d = self.to_dict()
        cols = [(self.abscissa, d[self.abscissa])]
        for side in ("left", "right"):
            cols += [(f"{side}_{k}", v) for k, v in d[side].items()]
        cols += [(k, d[k]) for k in self.axle if k != self.abscissa]
        rows = [
            [float("nan") if c[1][i] is None else float(c[1][i]) for c in cols]
            for i in range(self.x.size)
        ]
        return [c[0] for c in cols], rows


def roll_centre(
    patch_l: np.ndarray, ic_l: np.ndarray, patch_r: np.ndarray, ic_r: np.ndarray
) -> tuple[float, float]:
    """Intersection ``(y, z)`` [m] of the front-view lines contact patch -> instant centre
    of both sides (each ``(y, z)``); NaN when the lines are parallel or undefined."""
    d_l, d_r = ic_l - patch_l, ic_r - patch_r
    mat = np.array([[d_l[0], -d_r[0]], [d_l[1], -d_r[1]]])
    det = float(np.linalg.det(mat)) if np.all(np.isfinite(mat)) else 0.0
    if abs(det) < 1e-12 * max(1.0, float(np.abs(mat).max()) ** 2):
        return float("nan"), float("nan")
    t = np.linalg.solve(mat, patch_r - patch_l)
    p = patch_l + t[0] * d_l
    return float(p[0]), float(p[1])


def design_half_tracks(am: AxleModel, st0: AxleState) -> tuple[float, float]:
    """The design half tracks ``(t_L, t_R)`` [m]: each contact patch's distance to the
    vehicle centre line at the design state ``st0``."""
    yc = am.spec.vehicle.centreline_y
    out = []
    for sm, cs in zip(am.corners, st0.corners, strict=True):
        x = features(sm, sm.create_data(), cs.eq.q)
        out.append(abs(float(cv.contact_point(x[0:3], x[3:6], sm.tyre_radius)[1]) - yc))
    return out[0], out[1]


def _link_force(am: AxleModel, i: int, cs) -> float:
    """Drop-link tension [N] of side ``i`` (0 left, 1 right) at a corner state."""
    if not am.has_bar:
        return 0.0
    sm = am.corners[i]
    link = sm.elements["arb_link"][0]
    sd = sm.create_data()
    pin.forwardKinematics(sm.model, sd.data, cs.eq.q)
    p = sd.data.oMi[link.p.joint].act(link.p.point)
    a = link.centre + link.radius * (math.cos(cs.phi) * link.e1 + math.sin(cs.phi) * link.e2)
    _, g, _ = arm_angle_derivatives(
        p, link.centre, link.e1, link.e2, link.radius, link.length, link.branch
    )
    u = (a - p) / np.linalg.norm(a - p)
    return float(-cs.tau * (g @ u))


def axle_values(
    am: AxleModel, st: AxleState, half: tuple[float, float]
) -> tuple[dict[str, float], tuple[dict, dict]]:
    """The axle keys (in their units, :data:`AXLE_KEYS`) and both corners' characteristics
    (SI) at a state.

    Args:
        am: The axle model; st: its state.
        half: Design half tracks ``(t_L, t_R)`` [m] (:func:`design_half_tracks`).
    """
    k = am.bar_rate
    t_l, t_r = half
    yc = am.spec.vehicle.centreline_y
    vals, xs, grads = [], [], []
    for sm, cs in zip(am.corners, st.corners, strict=True):
        sd = sm.create_data()
        ov = {"arb_link": np.array([cs.tau])} if "arb_link" in sm.elements else None
        v, x, _ = position_values(
            sm,
            sd,
            cs.eq.q[None],
            cs.eq.lam[None],
            cs.d_travel[None],
            cs.jw[None],
            vehicle=am.spec.vehicle,
            loads=st.loads,
            overrides=ov,
        )
        vals.append({n: float(a[0]) for n, a in v.items()})
        xs.append(x[0])
        grads.append(geometric_gradients(x[0], feature_context(sm, sd)))
    lv, rv = vals
    s_l, s_r = st.travel
    theta = float(cv.roll_angle(s_l, s_r, t_l, t_r))
    sec2 = 1.0 / math.cos(theta) ** 2
    dtau, jac = coupled_jacobian(st, k)
    col = jac.sum(axis=0)
    dh = sec2 * (col[0] * t_l - col[1] * t_r) / (col[0] + col[1])
    ds = np.array([dh - t_l * sec2, dh + t_r * sec2])  # d(s_L, s_R)/d theta on the roll path
    d_tau = float(dtau @ ds)
    d_f = jac @ ds
    stiff = cv.roll_moment(d_f[0], d_f[1], t_l, t_r)  # d(roll moment)/d(theta)
    lf, rt = st.left, st.right
    bar_share = t_r * (-rt.b * d_tau) - t_l * (lf.b * d_tau)
    spring_df = [0.0, 0.0]  # the springs' k_s (dL/ds)^2 part of each wheel's load change
    for i, (sm, cs) in enumerate(zip(am.corners, st.corners, strict=True)):
        if sm.springs and "spring_length" in grads[i]:
            mr = float(grads[i]["spring_length"] @ cs.dx_travel)
            spring_df[i] = sm.springs[0].stiffness * mr**2 * ds[i]
    springs = cv.roll_moment(spring_df[0], spring_df[1], t_l, t_r)
    corner_share = stiff - bar_share

    def rate_of(name: str) -> tuple[float, float]:  # d(left), d(right) along the roll path
        out = []
        for i, (cs, sgn) in enumerate(zip(st.corners, (1.0, -1.0), strict=True)):
            g = grads[i][name]
            out.append(float(g @ (cs.dx_travel * ds[i] + cs.dx_tau * sgn * d_tau)))
        return out[0], out[1]

    dtoe = rate_of("toe")
    dcam = rate_of("camber")
    patches = [
        cv.contact_point(x[0:3], x[3:6], sm.tyre_radius)
        for x, sm in zip(xs, am.corners, strict=True)
    ]
    rc_y, rc_z = roll_centre(
        patches[0][1:],
        np.array([lv["fv_ic_y"], lv["fv_ic_z"]]),
        patches[1][1:],
        np.array([rv["fv_ic_y"], rv["fv_ic_z"]]),
    )
    pl, pr = patches
    ground = pl[2] + (rc_y - pl[1]) * (pr[2] - pl[2]) / (pr[1] - pl[1])
    ax = {
        "roll_deg": theta,
        "heave_mm": (s_l * t_r + s_r * t_l) / (t_l + t_r),
        "total_wheel_load_N": lf.load + rt.load,
        "roll_moment_Nm": cv.roll_moment(lf.load, rt.load, t_l, t_r),
        "roll_stiffness_Nm_per_deg": stiff,
        "roll_stiffness_springs_Nm_per_deg": springs,
        "roll_stiffness_bar_Nm_per_deg": bar_share,
        "roll_stiffness_bushings_Nm_per_deg": corner_share - springs,
        "roll_steer_deg_per_deg": 0.5 * (dtoe[1] - dtoe[0]),
        "roll_camber_deg_per_deg": 0.5 * (dcam[1] - dcam[0]) + 1.0,
        "roll_centre_height_mm": rc_z - ground,
        "roll_centre_lateral_mm": rc_y - yc,
        "track_change_mm": lv["half_track_change"] + rv["half_track_change"],
        "total_toe_deg": cv.total_toe(lv["toe"], rv["toe"]),
        "cross_camber_deg": cv.cross(lv["camber"], rv["camber"]),
        "cross_caster_deg": cv.cross(lv.get("caster", math.nan), rv.get("caster", math.nan)),
        "bar_torque_Nm": st.tau,
        "bar_twist_deg": lf.phi - rt.phi,
        "bar_angle_left_deg": lf.phi,
        "bar_angle_right_deg": rt.phi,
        "bar_link_force_left_N": _link_force(am, 0, lf),
        "bar_link_force_right_N": _link_force(am, 1, rt),
        "bar_motion_ratio_left_deg_per_mm": lf.c,
        "bar_motion_ratio_right_deg_per_mm": rt.c,
    }
    return {k_: v * AXLE_KEYS[k_] for k_, v in ax.items()}, (lv, rv)


def _travels(event: str, v: float, side: str) -> tuple[float, float]:
    if event == "parallel":
        return v, v
    if event == "opposite":
        return v, -v
    return (v, 0.0) if side == "left" else (0.0, v)


def _roll_state(
    solver: AxleSolver, theta: float, h: float, half, load0: float
) -> tuple[AxleState, float]:
    """Newton on the common heave ``h`` [m] at roll angle ``theta`` [rad]: the axle load
    ``F_L + F_R`` at its design value ``load0`` (exact derivative, the coupled tangent)."""
    t_l, t_r = half
    tn = math.tan(theta)
    g = float("inf")
    for _ in range(MAX_HEAVE_ITER):
        st = solver.solve(h - t_l * tn, h + t_r * tn)
        g = st.left.load + st.right.load - load0
        if abs(g) <= TOL_LOAD * max(1.0, abs(load0)):
            return st, h
        _, jac = coupled_jacobian(st, solver.am.bar_rate)
        h -= g / float(jac.sum())
    raise ConvergenceError(
        f"roll {math.degrees(theta):g} deg: no heave keeps the axle load "
        f"(|load error| = {abs(g):.3g} N)",
        travel=h,
        iterations=MAX_HEAVE_ITER,
    )


def axle_event(
    am: AxleModel,
    event: str,
    values: np.ndarray,
    *,
    side: str = "left",
    travel: float = 0.0,
    load: str = "lateral",
    options=None,
) -> AxleEvent:
    """Run an axle event (see the module docstring).

    Args:
        am: The axle model.
        event: One of :data:`EVENTS`.
        values: The abscissa, SI: wheel travel [m] (``parallel``: both; ``opposite``: the
            left wheel's, the right one at minus it; ``single``: the moving wheel's) or the
            roll angle [rad] (``roll``) or the rack travel [m] (``steer``: along the right
            corner's rack axis, +y for the bundled axles: to the right).
        side: ``single``: the moving wheel (``left`` or ``right``).
            ``load``: the load on each wheel [N or N m], ISO signs
            (:mod:`macpherson.events.loads`), the same on both.
        travel: ``steer``, ``load``: both wheels' travel, held [m].
        load: ``load``: one of :data:`~macpherson.events.loads.LOAD_KINDS`.
        options: Newton's rules for the corners (:class:`~macpherson.solve.newton.NewtonOptions`).

    Raises:
        ModelError: an unknown event or side, no finite values.
        AssemblyError: a position out of reach (names it).
    """
    if event not in EVENTS:
        raise ModelError(f"event '{event}' is not one of {', '.join(EVENTS)}")
    if event == "load" and load not in LOAD_KINDS:
        raise ModelError(f"load kind '{load}' is not one of {', '.join(LOAD_KINDS)}")
    if side not in ("left", "right"):
        raise ModelError(f"side '{side}' must be 'left' or 'right'")
    values = np.asarray(values, float)
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise ModelError(f"the event's positions must be finite numbers, got {values!r}")
    solver = AxleSolver(am, options=options)
    st0, half, states = event_states(solver, event, values, side=side, travel=travel, load=load)
    rows = [axle_values(am, st, half) for st in states]
    keys = list(AXLE_KEYS)
    axle = {k: np.array([r[0][k] for r in rows]) for k in keys}
    left = {n: np.array([r[1][0][n] for r in rows]) for n in rows[0][1][0]}
    right = {n: np.array([r[1][1][n] for r in rows]) for n in rows[0][1][1]}
    if event == "steer":
        ref = solver.solve(travel, travel, restart=True) if travel != 0.0 else st0
        ref_l, ref_r = axle_values(am, ref, half)[1]
        steer_l = cv.road_wheel_steer(left["toe"], ref_l["toe"], am.left.side)
        steer_r = cv.road_wheel_steer(right["toe"], ref_r["toe"], am.right.side)
        ideal, err, pct = ackermann(steer_l, steer_r, sum(half), am.spec.vehicle.wheelbase)
        axle.update(
            {
                "steer_left_deg": steer_l * _DEG,
                "steer_right_deg": steer_r * _DEG,
                "ackermann_ideal_inner_deg": ideal * _DEG,
                "ackermann_error_deg": err * _DEG,
                "ackermann_percent": pct,
            }
        )
    tr = np.array([st.travel for st in states])
    key = "load_Nm" if event == "load" and load == "aligning" else EVENTS[event]
    warnings = []
    for i, (name, sm, vals) in enumerate((("left", am.left, left), ("right", am.right, right))):
        c0 = st0.corners[i]
        found = check_sweep(
            sm,
            tr[:, i],
            np.array([st.corners[i].eq.q for st in states]),
            np.array([st.corners[i].eq.lam for st in states]),
            vals["wheel_rate"],
            design_q=c0.eq.q,
            design_lam=c0.eq.lam,
            design_rate=c0.a,
        )
        warnings += [f"{name} wheel: {w}" for w in found]
    q_l, q_r = (np.array([st.corners[i].eq.q for st in states]) for i in (0, 1))
    return AxleEvent(
        event,
        am.mode,
        key,
        values,
        tr,
        left,
        right,
        axle,
        tuple(warnings),
        q_l,
        q_r,
        load=load if event == "load" else None,
    )


def event_states(
    solver: AxleSolver,
    event: str,
    values: np.ndarray,
    *,
    side: str = "left",
    travel: float = 0.0,
    load: str = "lateral",
    design: AxleState | None = None,
) -> tuple[AxleState, tuple[float, float], list[AxleState]]:
    """The axle's states over an event (arguments as :func:`axle_event`, checked there),
    continued outwards from the design position on each side of zero.

    Args:
        design: The design state (both wheels at travel 0) of the solver's design, if
            already solved (e.g. by continuation from the nominal design); default: solved
            from the design configuration.

    Returns:
        The design state, the design half tracks ``(t_L, t_R)`` [m] and the states at
        ``values``.
    """
    st0 = solver.solve(0.0, 0.0, restart=True) if design is None else design
    half = design_half_tracks(solver.am, st0)
    load0 = st0.left.load + st0.right.load
    states: list[AxleState | None] = [None] * values.size
    order = np.argsort(values)
    for branch in (order[values[order] >= 0], order[values[order] < 0][::-1]):
        solver.last, h = st0, 0.0
        for i in branch:
            if event == "roll":
                states[i], h = _roll_state(solver, float(values[i]), h, half, load0)
            elif event == "steer":
                states[i] = solver.solve(travel, travel, rack=float(values[i]))
            elif event == "load":
                states[i] = solver.solve(travel, travel, loads=load_array(load, float(values[i])))
            else:
                states[i] = solver.solve(*_travels(event, float(values[i]), side))
    return st0, half, states


def ackermann(
    steer_left: np.ndarray, steer_right: np.ndarray, track: float, wheelbase: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """True Ackermann from both wheels' steer angles [rad] (positive to the left): the
    ideal inner angle for the outer wheel's angle (``cot(outer) - cot(inner) = track /
    wheelbase``), the inner wheel's error from it and the Ackermann percentage
    ``(inner - outer) / (ideal - outer) x 100``, all as magnitudes of the turn (the inner
    wheel is the left one in a left turn); NaN without steer.

    Args:
        steer_left, steer_right: Road-wheel steer angles (n,) [rad].
        track: Contact-patch track [m]; wheelbase: [m].
    """
    left_turn = steer_left + steer_right > 0.0
    inner = np.where(left_turn, steer_left, -steer_right)
    outer = np.where(left_turn, steer_right, -steer_left)
    with np.errstate(divide="ignore", invalid="ignore"):
        ideal = np.arctan(wheelbase / (wheelbase / np.tan(outer) - track))
        ideal = np.where(outer > 1e-9, ideal, np.nan)
        pct = (inner - outer) / (ideal - outer) * 100.0
    return ideal, inner - ideal, pct
