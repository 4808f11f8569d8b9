"""K&C test events beyond parallel travel: steering, static loads, compliance matrix, and the
instant-screw geometry (instant centres, roll centre, swing arms, anti-geometry).

As on a K&C rig, the body is fixed and the wheel-centre height is held by the driving
constraint during steering and load events. Loads act at the contact patch (a point fixed in
the wheel at its design position) or at the wheel centre. ISO 8855 signs at this interface:
x forward, y left, z up (our vehicle axes are x rearward, y right); a positive lateral force
pushes the wheel to the left, a positive longitudinal force forward (traction, at the wheel
centre; a negative one is braking, at the contact patch), a positive aligning torque turns
the wheel to the left; steer angle is positive to the left.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from macpherson import conventions as cv
from macpherson.characteristics.features import (
    feature_context,
    feature_jacobian,
    features,
    geometric_gradients,
    geometric_values,
)
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.solve.equilibrium import (
    Equilibrium,
    evaluate,
    factorize,
    kkt_solve,
    solve_equilibrium,
    wheel_centre_height,
)
from macpherson.solve.newton import NewtonOptions, kkt_matrix
from reliability.results import freeze_fields

__all__ = [
    "LOAD_KINDS",
    "Vehicle",
    "load_vehicle",
    "LoadSweep",
    "load_sweep",
    "SteeringSweep",
    "steering_sweep",
    "compliance_matrix",
    "steering_sensitivities",
    "kc_summary",
    "compliance_sensitivities",
    "steering_ratio_sensitivities",
    "load_sensitivities",
    "SCREW_KEYS",
    "VEHICLE_KEYS",
    "knuckle_twist",
    "screw_arrays",
    "screw_geometry",
]

_ISO_X = np.array([-1.0, 0.0, 0.0])  # ISO forward in our axes
_ISO_Y = np.array([0.0, -1.0, 0.0])  # ISO left
_ISO_Z = np.array([0.0, 0.0, 1.0])
#: kind -> (loads row: 0 contact patch, 1 wheel centre; force or couple; ISO direction)
LOAD_KINDS = {
    "lateral": ("force", _ISO_Y),
    "longitudinal": ("force", _ISO_X),
    "aligning": ("couple", _ISO_Z),
    "vertical": ("force", _ISO_Z),
}


@dataclass(frozen=True)
class Vehicle:
    """Vehicle parameters for anti-geometry, Ackermann and ride rate (SI).

    Attributes:
        wheelbase, cg_height: [m].
        brake_front: Share of the braking force on the front axle (0..1).
        drive_front: Share of the drive force on the front axle (0..1).
        axle: ``"front"`` or ``"rear"``: which axle this suspension is.
        tyre_rate: Vertical tyre rate [N/m].
        centreline_y: Lateral position of the vehicle centre line [m] (roll centre, track).
        outboard_brakes: Brake torque reacted by the knuckle (at the contact patch) or, if
            false, by the body (at the wheel centre).
    """

    wheelbase: float = 2.7
    cg_height: float = 0.55
    brake_front: float = 0.7
    drive_front: float = 1.0
    axle: str = "front"
    tyre_rate: float = 250e3
    centreline_y: float = 0.0
    outboard_brakes: bool = True
    path: str = "<defaults>"


def load_vehicle(path: str | Path | None) -> Vehicle:
    """Read a vehicle parameter file (TOML, engineering units: ``wheelbase_mm``,
    ``cg_height_mm``, ``brake_front``, ``drive_front``, ``axle``, ``tyre_rate_N_per_mm``,
    ``centreline_y_mm``, ``outboard_brakes``); ``None`` gives the defaults.

    Raises:
        ModelError: one line naming the file: unreadable, not UTF-8, not TOML, an unknown
            (misspelled) key, or a value of the wrong type or outside its range.
    """
    from macpherson.description.tolerances import (
        nearest,
        not_utf8_message,
        read_toml_text,
        refuse_unknown_keys,
    )

    if path is None:
        return Vehicle()
    p = Path(path)
    try:
        d = tomllib.loads(read_toml_text(p))
    except UnicodeDecodeError as exc:
        raise ModelError(f"{p}: {not_utf8_message(exc)}") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ModelError(f"{p}: cannot read the vehicle file ({exc})") from None
    numbers = (  # key, attribute, factor to SI, valid range in file units
        ("wheelbase_mm", "wheelbase", 1e-3, "> 0", lambda x: x > 0),
        ("cg_height_mm", "cg_height", 1e-3, "> 0", lambda x: x > 0),
        ("tyre_rate_N_per_mm", "tyre_rate", 1e3, "> 0", lambda x: x > 0),
        ("centreline_y_mm", "centreline_y", 1e-3, "any finite number", lambda x: True),
        ("brake_front", "brake_front", 1.0, "between 0 and 1", lambda x: 0 <= x <= 1),
        ("drive_front", "drive_front", 1.0, "between 0 and 1", lambda x: 0 <= x <= 1),
    )
    valid = [k[0] for k in numbers] + ["axle", "outboard_brakes"]

    def fail(msg: str) -> ModelError:
        return ModelError(f"{p}: {msg}")

    refuse_unknown_keys(d, valid, "the vehicle file", fail)
    vals = {}
    for key, attr, f, rng, ok in numbers:
        if key in d:
            x = d[key]
            number = isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            if not number:
                raise fail(f"{key} = {x!r} is not a number (valid: {rng})")
            if not ok(x):
                if rng.startswith(">"):
                    raise fail(f"{key} = {x!r} must be positive (valid: {rng})")
                raise fail(f"{key} = {x!r} must be {rng}")
            vals[attr] = float(x) * f
    if "axle" in d:
        if d["axle"] not in ("front", "rear"):
            hint = nearest(d["axle"], ("front", "rear")) if isinstance(d["axle"], str) else ""
            raise fail(f"axle = {d['axle']!r}{hint} must be 'front' or 'rear'")
        vals["axle"] = d["axle"]
    if "outboard_brakes" in d:
        if not isinstance(d["outboard_brakes"], bool):
            raise fail(f"outboard_brakes = {d['outboard_brakes']!r} must be true or false")
        vals["outboard_brakes"] = d["outboard_brakes"]
    from dataclasses import replace

    return replace(Vehicle(), path=str(p), **vals)


# ---------------------------------------------------------------------------------------


def _reference(
    sm: SuspensionModel, sd: SuspensionData, travel: float, q=None, rates=None, options=None
) -> tuple[Equilibrium, float]:
    z0 = wheel_centre_height(sm, sd, sm.q0)
    eq = solve_equilibrium(sm, sd, travel, q=q, z_design=z0, rates=rates, options=options)
    return eq, z0


def _load_array(kind: str, value: float) -> np.ndarray:
    what, direction = LOAD_KINDS[kind]
    loads = np.zeros((2, 6))
    if what == "couple":
        loads[0, 3:] = value * direction
    elif kind == "longitudinal" and value > 0:
        loads[1, :3] = value * direction  # traction at the wheel centre
    else:
        loads[0, :3] = value * direction  # at the contact patch
    return loads


@dataclass(frozen=True)
class LoadSweep:
    """A static load event at one travel position.

    Attributes:
        kind: ``lateral``, ``longitudinal``, ``aligning`` or ``vertical``.
        load: Load levels [N or N m] (ISO signs).
        travel: Wheel travel [m].
        values: Characteristic name -> (n,) SI (toe, camber, ..., wheel load).
        centre: Wheel-centre position (n, 3) [m]; rotation: knuckle rotation vector (n, 3)
            [rad] relative to the unloaded state, both in vehicle axes.
        slopes: Least-squares slopes over the load range: ``toe``, ``camber`` [rad per N or
            per N m], ``centre_x``, ``centre_y``, ``centre_z`` [m per N or per N m].
        equilibria: The solved equilibria (for sensitivities).
    """

    kind: str
    load: np.ndarray
    travel: float
    values: dict[str, np.ndarray]
    centre: np.ndarray
    rotation: np.ndarray
    slopes: dict[str, float]
    equilibria: tuple[Equilibrium, ...] = field(repr=False, default=())

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    xm = x - x.mean()
    den = float(xm @ xm)
    return float(xm @ (y - y.mean()) / den) if den > 0 else float("nan")


def load_sweep(
    sm: SuspensionModel,
    kind: str,
    loads: np.ndarray,
    *,
    travel: float = 0.0,
    q_start: np.ndarray | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    options: NewtonOptions | None = None,
) -> LoadSweep:
    """Sweep a wheel load at fixed wheel-centre height (the K&C rig's load events).

    Args:
        sm: Model.
        kind: One of :data:`LOAD_KINDS`.
        loads: Load levels [N, or N m for ``aligning``], ISO signs.
        travel: Wheel travel at which the wheel-centre height is held [m].
        q_start, rates: A perturbed design (as for :func:`~macpherson.solve.sweep.sweep`).
        options: Newton's rules (:class:`~macpherson.solve.newton.NewtonOptions`).
    """
    if kind not in LOAD_KINDS:
        raise ModelError(f"load kind '{kind}' is not one of {tuple(LOAD_KINDS)}")
    loads = np.asarray(loads, float)
    if loads.ndim != 1 or loads.size < 2 or not np.all(np.isfinite(loads)):
        raise ModelError(f"loads must be at least two finite levels, got {loads!r}")
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    eq0, z0 = _reference(sm, sd, travel, q=q_start, rates=rates, options=options)
    opt = replace(NewtonOptions() if options is None else options, check_singular=False)
    pin.forwardKinematics(sm.model, sd.data, eq0.q)
    r0 = sd.data.oMi[sm.wheel_centre.joint].rotation.copy()
    order = np.argsort(np.abs(loads))
    eqs: list[Equilibrium | None] = [None] * loads.size
    xs = np.zeros((loads.size, 18))
    rot = np.zeros((loads.size, 3))
    wl = np.zeros(loads.size)
    prev_pos, prev_neg = eq0, eq0
    for i in order:
        start = prev_pos if loads[i] >= 0 else prev_neg
        eq = solve_equilibrium(
            sm,
            sd,
            travel,
            q=start.q,
            lam=start.lam,
            z_design=z0,
            loads=_load_array(kind, loads[i]),
            rates=rates,
            options=opt,
        )
        eqs[i] = eq
        if loads[i] >= 0:
            prev_pos = eq
        else:
            prev_neg = eq
        xs[i] = features(sm, sd, eq.q)
        rot[i] = pin.log3(sd.data.oMi[sm.wheel_centre.joint].rotation @ r0.T)
        wl[i] = eq.wheel_load
    values = geometric_values(xs, ctx)
    values["wheel_load"] = wl
    centre = xs[:, 0:3]
    slopes = {
        "toe": _slope(loads, values["toe"]),
        "camber": _slope(loads, values["camber"]),
        "centre_x": _slope(loads, centre[:, 0]),
        "centre_y": _slope(loads, centre[:, 1]),
        "centre_z": _slope(loads, centre[:, 2]),
    }
    return LoadSweep(kind, loads, float(travel), values, centre, rot, slopes, tuple(eqs))


@dataclass(frozen=True)
class SteeringSweep:
    """Steering event: rack travel at a fixed wheel travel.

    Attributes:
        rack: Rack positions [m] (positive along the rack joint's axis).
        steer: Road-wheel steer angle [rad], positive to the left (ISO).
        values: Characteristics (toe, camber, caster, kpi, scrub_radius, trail, ...) SI.
        ratio: Steering ratio d(rack)/d(steer) at rack 0 [m/rad], exact (eq. 15 on the rack).
        inner, ideal_inner, ackermann_error: Mirrored inner-wheel steer angle, the ideal
            Ackermann inner angle for the outer angle ``steer`` and their difference [rad]
            (NaN where the wheel is not the outer one or no symmetric rack position exists).
        ackermann_percent: (inner - outer) / (ideal inner - outer) x 100.
    """

    rack: np.ndarray
    travel: float
    steer: np.ndarray
    values: dict[str, np.ndarray]
    ratio: float
    inner: np.ndarray
    ideal_inner: np.ndarray
    ackermann_error: np.ndarray
    ackermann_percent: np.ndarray
    track: float
    wheelbase: float
    equilibria: tuple[Equilibrium, ...] = field(repr=False, default=())

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


def _rack_index(sm: SuspensionModel) -> tuple[int, int]:
    name = sm.spec.rack
    if name is None:
        raise ModelError(f"{sm.spec.path}: no <sus:rack>: the steering is not modelled")
    jm = sm.model.joints[sm.model.getJointId(name)]
    return jm.idx_q, jm.idx_v


def _column_derivative(
    sm: SuspensionModel, sd: SuspensionData, eq: Equilibrium, col: int, loads=None, rates=None
) -> tuple[np.ndarray, np.ndarray]:
    """Derivative of the solution with respect to a held coordinate ``col`` (tangent index),
    and the exact features' derivative (eq. 15 with that coordinate as the variable)."""
    ev = evaluate(sm, sd, eq.q, eq.lam, 0.0, loads=loads, rates=rates)
    factorize(sm, sd, ev, travel=eq.travel)
    a = sm.active
    rhs = np.concatenate([ev.tangent[a, col], ev.phi_q[:, col]])
    d = -kkt_solve(sd, rhs)
    jx = feature_jacobian(sm, sd)
    return d, jx[:, a] @ d[: a.size] + jx[:, col]


def steering_sweep(
    sm: SuspensionModel,
    rack: np.ndarray,
    *,
    travel: float = 0.0,
    vehicle: Vehicle | None = None,
    q_start: np.ndarray | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    options: NewtonOptions | None = None,
) -> SteeringSweep:
    """Steer through rack positions at a fixed wheel travel (wheel-centre height held);
    ``q_start``/``rates``: a perturbed design, ``options``: Newton's rules."""
    iq, iv = _rack_index(sm)
    rack = np.asarray(rack, float)
    if rack.ndim != 1 or rack.size == 0 or not np.all(np.isfinite(rack)):
        raise ModelError(f"rack positions must be finite, got {rack!r}")
    vehicle = Vehicle() if vehicle is None else vehicle
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    eq0, z0 = _reference(sm, sd, travel, q=q_start, rates=rates, options=options)
    opt = replace(NewtonOptions() if options is None else options, check_singular=False)
    x0 = features(sm, sd, eq0.q)
    d0, dx0 = _column_derivative(sm, sd, eq0, iv, rates=rates)
    na = sm.n_active
    eqs: list[Equilibrium | None] = [None] * rack.size
    xs = np.zeros((rack.size, 18))
    up = [int(i) for i in np.argsort(rack) if rack[i] >= 0]
    down = [int(i) for i in np.argsort(rack)[::-1] if rack[i] < 0]
    for branch in (up, down):
        eq, d, r_prev = eq0, d0, 0.0
        for i in branch:
            dv = np.zeros(sm.nv)
            dv[sm.active] = d[:na] * (rack[i] - r_prev)
            q = pin.integrate(sm.model, eq.q, dv)
            q[iq] = rack[i]
            eq = solve_equilibrium(
                sm,
                sd,
                travel,
                q=q,
                lam=eq.lam + d[na:] * (rack[i] - r_prev),
                z_design=z0,
                rates=rates,
                options=opt,
            )
            d, _ = _column_derivative(sm, sd, eq, iv, rates=rates)
            eqs[i] = eq
            xs[i] = features(sm, sd, eq.q)
            r_prev = rack[i]
    values = geometric_values(xs, ctx)
    toe0 = float(geometric_values(x0, ctx)["toe"])
    steer = sm.side * (values["toe"] - toe0)
    dsteer = sm.side * float(geometric_gradients(x0, ctx)["toe"] @ dx0)
    ratio = 1.0 / dsteer if dsteer != 0 else float("inf")
    contact = cv.contact_point(x0[0:3], x0[3:6], sm.tyre_radius)
    track = 2.0 * abs(float(contact[1]) - vehicle.centreline_y)
    inner = np.full(rack.size, np.nan)
    ideal = np.full(rack.size, np.nan)
    for i, r in enumerate(rack):
        j = np.flatnonzero(np.isclose(rack, -r, atol=1e-12))
        if steer[i] > 1e-9 and j.size:  # this (right-side) wheel is the outer one
            inner[i] = -steer[j[0]]
            ideal[i] = math.atan(
                vehicle.wheelbase / (vehicle.wheelbase / math.tan(steer[i]) - track)
            )
    err = inner - ideal
    with np.errstate(invalid="ignore", divide="ignore"):
        pct = (inner - steer) / (ideal - steer) * 100.0
    return SteeringSweep(
        rack,
        float(travel),
        steer,
        values,
        ratio,
        inner,
        ideal,
        err,
        pct,
        track,
        vehicle.wheelbase,
        tuple(eqs),
    )


def compliance_matrix(
    sm: SuspensionModel,
    *,
    travel: float = 0.0,
    hold_height: bool = False,
    data: SuspensionData | None = None,
    q_start: np.ndarray | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Wheel-centre compliance (6 x 6): ``[dx, dy, dz, rx, ry, rz]`` per unit
    ``[Fx, Fy, Fz, Mx, My, Mz]`` at the wheel centre, vehicle axes, SI (m/N, rad/N, m/(N m),
    rad/(N m)), from the exact equilibrium tangent (no finite differences). The body is fixed;
    with ``hold_height`` the wheel-centre height is held (vertical row and column zero),
    otherwise the wheel moves against the spring (vertical compliance = 1 / wheel rate).
    ``q_start``/``rates``: a perturbed design (as for :func:`~macpherson.solve.sweep.sweep`)."""
    sd = sm.create_data() if data is None else data
    eq, _ = _reference(sm, sd, travel, q=q_start, rates=rates)
    ev = evaluate(sm, sd, eq.q, eq.lam, 0.0, rates=rates)
    kkt = kkt_matrix(sm, ev.tangent[None], ev.phi_q[None])[0]
    if not hold_height:
        kkt = kkt[:-1, :-1]
    a = sm.active
    jw = np.reshape(sd.data.J, (6, sm.nv))
    mask = sm.kernel.wheel_mask
    centre = sd.data.oMi[sm.wheel_centre.joint].act(sm.wheel_centre.point)
    jv = (jw[:3] - np.cross(centre, jw[3:].T).T) * mask[None, :]  # wheel-centre velocity
    jr = jw[3:] * mask[None, :]  # angular velocity
    g = np.vstack([jv, jr])  # (6, nv): generalized force of a unit wrench is g^T e
    rhs = np.zeros((kkt.shape[0], 6))
    rhs[: a.size] = g[:, a].T
    sol = np.linalg.solve(kkt, rhs)
    return g[:, a] @ sol[: a.size]


SCREW_KEYS = (
    "bump_steer",
    "camber_gain",
    "fv_ic_y",
    "fv_ic_z",
    "sv_ic_x",
    "sv_ic_z",
    "roll_centre_height",
    "fvsa_length",
    "svsa_length",
    "roll_camber",
)
VEHICLE_KEYS = ("anti_dive", "anti_lift", "anti_squat", "ride_rate")


def _abs(z: np.ndarray) -> np.ndarray:
    """|z| that keeps the complex step's derivative (sign of the real part)."""
    return np.where(np.real(z) >= 0, z, -z)


def knuckle_twist(sm: SuspensionModel, jw: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """World spatial twist (6,) of the wheel's body per unit travel (``jw``: WORLD Jacobian at
    the solution, ``dv``: exact travel derivative of the coordinates)."""
    return (jw * sm.kernel.wheel_mask[None, :]) @ dv


def screw_arrays(
    sm: SuspensionModel, x: np.ndarray, twist: np.ndarray, rate: np.ndarray, vehicle: Vehicle | None
) -> dict[str, np.ndarray]:
    """Instant-screw geometry at n positions from the features ``x`` (n, 18) and the knuckle
    twists per unit travel (n, 6) (see :func:`screw_geometry` for the definitions). Keys
    :data:`SCREW_KEYS`, plus :data:`VEHICLE_KEYS` with a vehicle; NaN where undefined (an
    instant centre at infinity)."""
    veh = Vehicle() if vehicle is None else vehicle
    x, twist = np.atleast_2d(x), np.atleast_2d(twist)
    v0, w = twist[:, :3], twist[:, 3:]
    e, spin = x[:, 0:3], x[:, 3:6]
    p = cv.contact_point(e, spin, sm.tyre_radius)
    with np.errstate(divide="ignore", invalid="ignore"):
        wx = np.where(np.abs(w[:, 0]) > 1e-12, w[:, 0], np.nan)
        fz = (v0[:, 1] + w[:, 2] * e[:, 0]) / wx  # front view: plane x = e_x
        fy = (w[:, 1] * e[:, 0] - v0[:, 2]) / wx
        rc = (fz - p[:, 2]) * (veh.centreline_y - p[:, 1]) / (fy - p[:, 1])
        wy = np.where(np.abs(w[:, 1]) > 1e-12, w[:, 1], np.nan)
        sz = (w[:, 2] * e[:, 1] - v0[:, 0]) / wy  # side view: plane y = e_y
        sx = (v0[:, 2] + w[:, 0] * e[:, 1]) / wy
        tan_p = (sz - p[:, 2]) / (sx - p[:, 0])
        tan_e = (sz - e[:, 2]) / (sx - e[:, 0])
    dspin = np.cross(w, spin)  # d(spin)/d(travel) = omega x spin
    dcamber = np.sum(cv.camber_gradient(spin) * dspin, axis=-1)  # all positions at once
    dtoe = np.sum(cv.toe_gradient(spin, sm.side) * dspin, axis=-1)
    out = {
        "bump_steer": dtoe,
        "camber_gain": dcamber,
        "fv_ic_y": fy,
        "fv_ic_z": fz,
        "sv_ic_x": sx,
        "sv_ic_z": sz,
        "roll_centre_height": rc,
        "fvsa_length": sm.side * (p[:, 1] - fy),
        "svsa_length": sx - p[:, 0],
        "roll_camber": dcamber * _abs(p[:, 1] - veh.centreline_y) + 1.0,
    }
    if vehicle is not None:
        ratio = veh.wheelbase / veh.cg_height
        tan_b = tan_p if veh.outboard_brakes else tan_e
        nan = np.full(len(x), np.nan)
        if veh.axle == "front":
            out["anti_dive"] = tan_b * ratio * veh.brake_front * 100.0
            out["anti_lift"] = tan_e * ratio * veh.drive_front * 100.0
            out["anti_squat"] = nan
        else:
            out["anti_dive"] = nan
            out["anti_lift"] = -tan_b * ratio * (1.0 - veh.brake_front) * 100.0
            out["anti_squat"] = -tan_e * ratio * (1.0 - veh.drive_front) * 100.0
        rate = np.asarray(rate, float)
        out["ride_rate"] = rate * veh.tyre_rate / (rate + veh.tyre_rate)
    return out


def screw_geometry(
    sm: SuspensionModel, sweep_result, *, vehicle: Vehicle | None = None
) -> dict[str, np.ndarray]:
    """Instant centres and the geometry derived from them at every position of a sweep
    (keys :data:`SCREW_KEYS`, plus :data:`VEHICLE_KEYS` with a vehicle), SI. The front-view
    instant centre lies in the vertical plane x = wheel-centre x, the side-view one in the
    plane y = wheel-centre y; roll centre height is above the ground (contact patch), for a
    symmetric axle about ``vehicle.centreline_y``; swing-arm lengths are horizontal, from the
    contact patch (front view: IC inboard positive; side view: IC behind positive);
    roll camber is d(camber to the ground)/d(body roll), +1 when the wheel leans with the body
    (this wheel in bump by half the track times the roll angle)."""
    from macpherson.solve.sweep import _derivative

    sd = sm.create_data()
    z0 = wheel_centre_height(sm, sd, sm.q0)
    n = sweep_result.travel.size
    xs, tw, rate = np.zeros((n, 18)), np.zeros((n, 6)), np.zeros(n)
    for i in range(n):
        q, lam = sweep_result.q[i], sweep_result.lam[i]
        ev = evaluate(sm, sd, q, lam, z0 + sweep_result.travel[i])
        factorize(sm, sd, ev, travel=float(sweep_result.travel[i]))
        d = _derivative(sm, sd)
        dv = np.zeros(sm.nv)
        dv[sm.active] = d[: sm.n_active]
        tw[i] = knuckle_twist(sm, np.reshape(sd.data.J, (6, sm.nv)), dv)
        xs[i] = features(sm, sd, q)
        rate[i] = -d[-1]
    return screw_arrays(sm, xs, tw, rate, vehicle)


def steering_sensitivities(sm: SuspensionModel, tol, st: SteeringSweep) -> dict[str, np.ndarray]:
    """Exact design sensitivities (n_rack, n_components) of the steering sweep's
    characteristics (eq. 15 at every steered equilibrium; ``steer`` relative to rack 0).

    ``sm`` must be built with the tolerance file's parameter sites
    (:func:`~macpherson.sensitivity.direct.build_sensitivity_model`)."""
    from macpherson.sensitivity.direct import equilibrium_sensitivities

    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    rows = [equilibrium_sensitivities(sm, sd, eq, tol, ctx) for eq in st.equilibria]
    out = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    i0 = int(np.argmin(np.abs(st.rack)))
    if st.rack[i0] != 0.0:
        eq0, _ = _reference(sm, sd, st.travel)
        g0 = equilibrium_sensitivities(sm, sd, eq0, tol, ctx)["toe"]
    else:
        g0 = out["toe"][i0]
    out["steer"] = sm.side * (out["toe"] - g0[None, :])
    # Ackermann error of the mirrored inner wheel: inner = -steer(-rack), ideal from the outer
    # angle, the wheelbase and the track (contact patches at rack 0, their own sensitivity)
    ncomp = g0.size
    err = np.full((st.rack.size, ncomp), np.nan)
    tr_ = st.track
    if np.any(np.isfinite(st.ackermann_error)):
        from macpherson.sensitivity.direct import _feature_sensitivities

        eq0, _ = _reference(sm, sd, st.travel)
        x0, dx0, _ = _feature_sensitivities(sm, sd, eq0, tol)
        h = 1e-30
        dtrack = np.array(
            [
                np.imag(
                    2.0
                    * cv.contact_point(
                        x0[0:3] + 1j * h * dx0[0:3, c],
                        x0[3:6] + 1j * h * dx0[3:6, c],
                        sm.tyre_radius,
                    )[1]
                )
                / h
                for c in range(ncomp)
            ]
        ) * np.sign(st.track)
        big_l = st.wheelbase
        for i, r in enumerate(st.rack):
            j = np.flatnonzero(np.isclose(st.rack, -r, atol=1e-12))
            if not np.isfinite(st.ackermann_error[i]) or not j.size:
                continue
            d_o = st.steer[i]
            den = big_l / math.tan(d_o) - tr_
            # ideal = atan(L / den): d ideal = -(L / (den^2 + L^2)) d den
            dden_do = -big_l / math.sin(d_o) ** 2
            fac = -big_l / (den**2 + big_l**2)
            d_ideal = fac * (dden_do * out["steer"][i] - dtrack)
            err[i] = -out["steer"][j[0]] - d_ideal
    out["ackermann_error"] = err
    return out


def load_sensitivities(
    sm: SuspensionModel, tol, ls: LoadSweep
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Exact design sensitivities of a load sweep: per load level (n, n_components) for every
    characteristic (eq. 15 at each loaded equilibrium, the load in the tangent), and of the
    least-squares slopes (``toe``, ``camber``: the compliance steer and camber; ``centre_x``,
    ``centre_y``, ``centre_z``), which are linear in the levels' values."""
    from macpherson.sensitivity.direct import _feature_sensitivities

    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    per: dict[str, list] = {}
    dcentre = []
    for level, eq in zip(ls.load, ls.equilibria, strict=True):
        x, dx, dload = _feature_sensitivities(sm, sd, eq, tol, None, _load_array(ls.kind, level))
        g = geometric_gradients(x, ctx)
        for k, v in g.items():
            per.setdefault(k, []).append(v @ dx)
        per.setdefault("wheel_load", []).append(dload)
        dcentre.append(dx[0:3])
    levels = {k: np.array(v) for k, v in per.items()}
    w = ls.load - ls.load.mean()
    w = w / float(w @ w)
    dc = np.array(dcentre)  # (n, 3, n_components)
    slopes = {
        "toe": w @ levels["toe"],
        "camber": w @ levels["camber"],
        "centre_x": w @ dc[:, 0],
        "centre_y": w @ dc[:, 1],
        "centre_z": w @ dc[:, 2],
    }
    return levels, slopes


def kc_summary(
    sm: SuspensionModel, sweep_result, *, vehicle: Vehicle | None = None
) -> list[tuple[str, float, str, str]]:
    """The K&C summary at the design position, in the style of an Adams/Car suspension
    report: rows of (characteristic, value, unit, sign convention), engineering units."""
    from macpherson.characteristics.features import CHARACTERISTICS

    veh = Vehicle() if vehicle is None else vehicle
    d = sweep_result.design
    rows: list[tuple[str, float, str, str]] = []
    for name in (
        "toe",
        "camber",
        "caster",
        "kpi",
        "scrub_radius",
        "trail",
        "wheel_load",
        "wheel_rate",
        "ride_rate",
        "bump_steer",
        "camber_gain",
        "roll_centre_height",
        "fvsa_length",
        "svsa_length",
        "roll_camber",
        "anti_dive",
        "anti_lift",
        "anti_squat",
    ):
        if name in d and np.isfinite(d[name]):
            ch = CHARACTERISTICS[name]
            rows.append((name, float(d[name] * ch.factor), ch.unit, ch.sign))
    deg = 180.0 / math.pi
    lat = load_sweep(sm, "lateral", np.linspace(-1000.0, 1000.0, 5))
    rows.append(
        (
            "lateral force compliance steer",
            lat.slopes["toe"] * deg * 1e3,
            "deg/kN",
            "toe-in per kN of lateral force to the left (ISO +y)",
        )
    )
    rows.append(
        (
            "lateral force compliance camber",
            lat.slopes["camber"] * deg * 1e3,
            "deg/kN",
            "top-out per kN to the left",
        )
    )
    rows.append(
        (
            "lateral force wheel-centre deflection",
            -lat.slopes["centre_y"] * 1e6,
            "mm/kN",
            "to the left per kN to the left",
        )
    )
    al = load_sweep(sm, "aligning", np.linspace(-100.0, 100.0, 5))
    rows.append(
        (
            "aligning torque compliance steer",
            al.slopes["toe"] * deg * 1e3,
            "deg/kNm",
            "toe-in per kN m of aligning torque turning the wheel left",
        )
    )
    br = load_sweep(sm, "longitudinal", np.linspace(-2000.0, 0.0, 5))
    rows.append(
        (
            "braking force compliance steer",
            -br.slopes["toe"] * deg * 1e3,
            "deg/kN",
            "toe-in per kN of braking force at the contact patch",
        )
    )
    rows.append(
        (
            "braking force wheel-centre recession",
            br.slopes["centre_x"] * -1e6,
            "mm/kN",
            "rearward per kN of braking force",
        )
    )
    if sm.spec.rack is not None:
        st = steering_sweep(sm, np.array([-0.02, 0.0, 0.02]), vehicle=veh)
        rows.append(
            (
                "steering ratio",
                st.ratio * 1e3 / deg,
                "mm/deg",
                "rack travel per degree of road-wheel steer (at the design position)",
            )
        )
        ok = np.isfinite(st.ackermann_percent)
        if np.any(ok):
            i = int(np.flatnonzero(ok)[-1])
            rows.append(
                (
                    f"Ackermann at {st.steer[i] * deg:.1f} deg outer",
                    float(st.ackermann_percent[i]),
                    "%",
                    f"of ideal, wheelbase {veh.wheelbase * 1e3:.0f} mm",
                )
            )
    c = compliance_matrix(sm)
    for i, (label, f, unit) in enumerate(
        (
            ("x", 1e6, "mm/kN"),
            ("y", 1e6, "mm/kN"),
            ("z", 1e6, "mm/kN"),
            ("rx", deg * 1e3, "deg/kNm"),
            ("ry", deg * 1e3, "deg/kNm"),
            ("rz", deg * 1e3, "deg/kNm"),
        )
    ):
        rows.append(
            (
                f"wheel-centre compliance {label}{label}",
                float(c[i, i] * f),
                unit,
                "vehicle axes, body fixed, against the spring",
            )
        )
    return rows


def _design_batch(sm: SuspensionModel, tol, travel: float):
    """The nominal equilibrium at ``travel`` as a batch of one, with its assembly and the
    solution's design derivatives (eq. 15), for the complex-step sensitivities below."""
    from macpherson.sensitivity.direct import _check_sites, design_assembly

    _check_sites(sm, tol)
    sd = sm.create_data()
    eq, _ = _reference(sm, sd, travel)
    lam = eq.lam[None]
    jw, rot, tr, _, aux, sol, _ = design_assembly(sm, sd, eq.q[None], lam, tol)
    return sd, eq, jw, rot, tr, lam, aux, sol


def compliance_sensitivities(
    sm: SuspensionModel, tol, *, travel: float = 0.0, hold_height: bool = False
) -> np.ndarray:
    """Exact design sensitivities of the compliance matrix, (n_components, 6, 6) SI per SI:
    the complex step through the batched assembly (Jacobians, placements, multipliers and
    rates moved along the solution's own design derivative, eq. 15), the reduced Newton
    matrix and the wheel-centre Jacobian, then the complex solve ``G K^-1 G^T``."""
    from macpherson.sensitivity.direct import _H, design_inputs
    from macpherson.solve.assembly import assemble

    kern = sm.kernel
    a = sm.active
    na = a.size
    _, _, jw, rot, tr, lam, _, sol = _design_batch(sm, tol, travel)

    def compliance(jw_, rot_, tr_, kkt_):
        kkt_ = kkt_ if hold_height else kkt_[:-1, :-1]
        centre = rot_[kern.wheel_slot] @ kern.pt_local[kern.wheel] + tr_[kern.wheel_slot]
        mask = kern.wheel_mask[None, :]
        jv = (jw_[:3] - np.cross(centre, jw_[3:].T).T) * mask
        g = np.vstack([jv, jw_[3:] * mask])[:, a]
        rhs = np.zeros((kkt_.shape[0], 6), dtype=g.dtype)
        rhs[:na] = g.T
        return g @ np.linalg.solve(kkt_, rhs)[:na]

    out = np.zeros((len(tol.components), 6, 6))
    for c in range(len(tol.components)):
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, c)
        asm = assemble(kern, jwc, rotc, trc, lamc, np.zeros(1), rates=rates)
        kkt_c = kkt_matrix(sm, asm.tangent, asm.phi_q)[0]
        out[c] = np.imag(compliance(jwc[0], rotc[0], trc[0], kkt_c)) / _H
    return out


def steering_ratio_sensitivities(sm: SuspensionModel, tol, *, travel: float = 0.0) -> np.ndarray:
    """Exact design sensitivities (n_components,) of the steering ratio d(rack)/d(steer) at
    rack 0 [m/rad per SI]: the rack derivative of the solution and of the features, and the
    toe gradient, all carried through the complex step along the solution's design derivative
    (as :func:`compliance_sensitivities`)."""
    from macpherson.characteristics.features import feature_jacobian_batch
    from macpherson.sensitivity.direct import _H, _feature_derivatives, design_inputs
    from macpherson.solve.assembly import assemble

    _, col = _rack_index(sm)
    kern = sm.kernel
    a = sm.active
    na = a.size
    sd, eq, jw, rot, tr, lam, aux, sol = _design_batch(sm, tol, travel)
    x = features(sm, sd, eq.q)
    dx = _feature_derivatives(sm, jw, rot, aux, sol, tol)[0]

    def rack_rate(kk, pq, aux_, jw_, rot_, xx):
        rhs = np.concatenate([kk[0][a, col], pq[0][:, col]])
        t = -np.linalg.solve(kkt_matrix(sm, kk, pq)[0], rhs)
        jx = feature_jacobian_batch(kern, jw_, rot_, aux_["point_jacobians"])[0]
        dxr = jx[:, a] @ t[:na] + jx[:, col]
        return sm.side * (cv.toe_gradient(xx[3:6], sm.side) @ dxr[3:6])

    out = np.zeros(len(tol.components))
    for c in range(len(tol.components)):
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, c)
        asm = assemble(kern, jwc, rotc, trc, lamc, np.zeros(1), rates=rates)
        dsteer = rack_rate(asm.tangent, asm.phi_q, asm.aux, jwc, rotc, x + 1j * _H * dx[:, c])
        out[c] = np.imag(1.0 / dsteer) / _H
    return out
