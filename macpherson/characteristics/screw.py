"""Instant-screw geometry: the wheel's instantaneous motion under travel (its knuckle twist per
unit travel, from the exact travel derivative of the equilibrium) read as instant centres,
roll centre, swing arms, bump steer, camber gain and roll camber, and with vehicle data as
anti-dive/lift/squat and ride rate; registered in
:data:`~macpherson.characteristics.registry.CHARACTERISTICS` (source ``"screw"``).

The front-view instant centre lies in the vertical plane x = wheel-centre x, the side-view one
in the plane y = wheel-centre y; roll centre height is above the ground (contact patch), for
a symmetric axle about ``vehicle.centreline_y``; swing-arm lengths are horizontal, from the
contact patch (front view: IC inboard positive; side view: IC behind positive); roll camber is
d(camber to the ground)/d(body roll), +1 when the wheel leans with the body (this wheel in
bump by half the track times the roll angle). Undefined values (an instant centre at
infinity) are NaN.

The formulas work on complex inputs: their design sensitivities are the complex step through
the travel derivative
(:func:`~macpherson.sensitivity.direct.travel_derivative_sensitivities`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from macpherson import conventions as cv
from macpherson.characteristics.features import CENTRE, SPIN, features
from macpherson.characteristics.registry import CHARACTERISTICS, define, names
from macpherson.description.vehicle import Vehicle
from macpherson.model.model import SuspensionModel
from macpherson.solve.equilibrium import evaluate, factorize, kkt_solve, wheel_centre_height

__all__ = [
    "ScrewState",
    "knuckle_twist",
    "screw_arrays",
    "screw_geometry",
    "screw_keys",
    "screw_state",
    "vehicle_keys",
]

_DEG = 180.0 / np.pi
SCREW_GRADIENT = "complex step through the travel derivative (exact)"


def screw_keys() -> tuple[str, ...]:
    """The registered instant-screw characteristics without vehicle data."""
    return names(source="screw", vehicle=False)


def vehicle_keys() -> tuple[str, ...]:
    """The registered instant-screw characteristics needing vehicle data."""
    return names(source="screw", vehicle=True)


def _abs(z: np.ndarray) -> np.ndarray:
    """|z| that keeps the complex step's derivative (sign of the real part)."""
    return np.where(np.real(z) >= 0, z, -z)


def knuckle_twist(sm: SuspensionModel, jw: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """World spatial twist (..., 6) of the wheel's body per unit travel (``jw`` (..., 6, nv):
    WORLD Jacobian at the solution, ``dv`` (..., nv): exact travel derivative of the
    coordinates); one configuration or a batch."""
    return ((jw * sm.kernel.wheel_mask) @ dv[..., None])[..., 0]


@dataclass(frozen=True)
class ScrewState:
    """What the instant-screw characteristics are read from, at n positions (SI; arrays may be
    complex for the complex step).

    Attributes:
        side: +1 right wheel, -1 left.
        contact: Contact patch centres (n, 3).
        fv_ic: Front-view instant centre (y, z) (n, 2); sv_ic: side-view one (x, z) (n, 2).
        tan_patch, tan_centre: Side-view slopes of the lines from the contact patch and from
            the wheel centre to the side-view instant centre (anti-geometry).
        dtoe, dcamber: d(toe)/d(travel), d(camber)/d(travel) [rad/m].
        rate: Wheel rate (n,) [N/m].
        vehicle: Vehicle data (``None``: the vehicle characteristics are not evaluated).
        centreline_y: Vehicle centre line [m] (the default vehicle's without vehicle data).
    """

    side: int
    contact: np.ndarray
    fv_ic: np.ndarray
    sv_ic: np.ndarray
    tan_patch: np.ndarray
    tan_centre: np.ndarray
    dtoe: np.ndarray
    dcamber: np.ndarray
    rate: np.ndarray
    vehicle: Vehicle | None
    centreline_y: float


def screw_state(
    sm: SuspensionModel, x: np.ndarray, twist: np.ndarray, rate, vehicle: Vehicle | None
) -> ScrewState:
    """The instant-screw state at n positions from the features ``x`` (n, 18), the knuckle
    twists per unit travel (n, 6) and the wheel rates (n,)."""
    veh = Vehicle() if vehicle is None else vehicle
    x, twist = np.atleast_2d(x), np.atleast_2d(twist)
    v0, w = twist[:, :3], twist[:, 3:]
    e, spin = x[:, CENTRE], x[:, SPIN]
    p = cv.contact_point(e, spin, sm.tyre_radius)
    with np.errstate(divide="ignore", invalid="ignore"):
        wx = np.where(np.abs(w[:, 0]) > 1e-12, w[:, 0], np.nan)
        fz = (v0[:, 1] + w[:, 2] * e[:, 0]) / wx  # front view: plane x = e_x
        fy = (w[:, 1] * e[:, 0] - v0[:, 2]) / wx
        wy = np.where(np.abs(w[:, 1]) > 1e-12, w[:, 1], np.nan)
        sz = (w[:, 2] * e[:, 1] - v0[:, 0]) / wy  # side view: plane y = e_y
        sx = (v0[:, 2] + w[:, 0] * e[:, 1]) / wy
        tan_p = (sz - p[:, 2]) / (sx - p[:, 0])
        tan_e = (sz - e[:, 2]) / (sx - e[:, 0])
    dspin = np.cross(w, spin)  # d(spin)/d(travel) = omega x spin
    dcamber = np.sum(cv.camber_gradient(spin) * dspin, axis=-1)  # all positions at once
    dtoe = np.sum(cv.toe_gradient(spin, sm.side) * dspin, axis=-1)
    return ScrewState(
        sm.side,
        p,
        np.stack([fy, fz], axis=-1),
        np.stack([sx, sz], axis=-1),
        tan_p,
        tan_e,
        dtoe,
        dcamber,
        np.asarray(rate),
        vehicle,
        veh.centreline_y,
    )


def screw_arrays(
    sm: SuspensionModel, x: np.ndarray, twist: np.ndarray, rate, vehicle: Vehicle | None
) -> dict[str, np.ndarray]:
    """Instant-screw characteristics at n positions (:func:`screw_keys`, plus
    :func:`vehicle_keys` with a vehicle) from the features ``x`` (n, 18) and the knuckle
    twists per unit travel (n, 6); see the module docstring for the definitions."""
    st = screw_state(sm, x, twist, rate, vehicle)
    chosen = screw_keys() + (vehicle_keys() if vehicle is not None else ())
    with np.errstate(divide="ignore", invalid="ignore"):
        return {k: CHARACTERISTICS[k].value(st) for k in chosen}


def screw_geometry(
    sm: SuspensionModel, sweep_result, *, vehicle: Vehicle | None = None
) -> dict[str, np.ndarray]:
    """The instant-screw characteristics (:func:`screw_arrays`) at every position of a sweep,
    recomputed from its equilibria (the travel derivative at each), SI."""
    sd = sm.create_data()
    z0 = wheel_centre_height(sm, sd, sm.q0)
    n = sweep_result.travel.size
    xs, tw, rate = np.zeros((n, 18)), np.zeros((n, 6)), np.zeros(n)
    e = np.zeros(sm.n_active + sm.n_constraints)
    e[-1] = 1.0  # d(Phi_drive)/d(travel) = -1  ->  KKT d = -(-e)
    for i in range(n):
        q, lam = sweep_result.q[i], sweep_result.lam[i]
        ev = evaluate(sm, sd, q, lam, z0 + sweep_result.travel[i])
        factorize(sm, sd, ev, travel=float(sweep_result.travel[i]))
        d = kkt_solve(sd, e)
        dv = np.zeros(sm.nv)
        dv[sm.active] = d[: sm.n_active]
        tw[i] = knuckle_twist(sm, np.reshape(sd.data.J, (6, sm.nv)), dv)
        xs[i] = features(sm, sd, q)
        rate[i] = -d[-1]
    return screw_arrays(sm, xs, tw, rate, vehicle)


# --- the registered instant-screw characteristics -------------------------------------------


def _anti(st: ScrewState, which: str) -> np.ndarray:
    """Anti-geometry [%] of the vehicle's axle (NaN where it does not apply)."""
    veh = st.vehicle
    ratio = veh.wheelbase / veh.cg_height
    tan_b = st.tan_patch if veh.outboard_brakes else st.tan_centre
    nan = np.full(st.rate.shape, np.nan)
    if veh.axle == "front":
        return {
            "dive": tan_b * ratio * veh.brake_front * 100.0,
            "lift": st.tan_centre * ratio * veh.drive_front * 100.0,
            "squat": nan,
        }[which]
    return {
        "dive": nan,
        "lift": -tan_b * ratio * (1.0 - veh.brake_front) * 100.0,
        "squat": -st.tan_centre * ratio * (1.0 - veh.drive_front) * 100.0,
    }[which]


def _ride_rate(st: ScrewState) -> np.ndarray:
    kt = st.vehicle.tyre_rate
    return st.rate * kt / (st.rate + kt)


def _roll_centre(st: ScrewState) -> np.ndarray:
    p, fy, fz = st.contact, st.fv_ic[:, 0], st.fv_ic[:, 1]
    return (fz - p[:, 2]) * (st.centreline_y - p[:, 1]) / (fy - p[:, 1])


_screw = functools.partial(define, source="screw", gradient=SCREW_GRADIENT)

_screw(
    "bump_steer",
    "deg/m",
    _DEG,
    "d(toe)/d(travel), toe-in in bump positive",
    "screw",
    "d(toe)/d(spin) . (omega x spin), omega the knuckle's angular velocity per unit travel",
    lambda st: st.dtoe,
    140,
    views="summary",
)
_screw(
    "camber_gain",
    "deg/m",
    _DEG,
    "d(camber)/d(travel)",
    "screw",
    "d(camber)/d(spin) . (omega x spin)",
    lambda st: st.dcamber,
    150,
    views="summary",
)
_screw(
    "roll_centre_height",
    "mm",
    1e3,
    "above the ground, symmetric axle",
    "screw",
    "line contact patch - front-view IC at the vehicle centre line, above the contact patch",
    _roll_centre,
    160,
    views="table summary",
)
_screw(
    "fv_ic_y",
    "mm",
    1e3,
    "front-view instant centre, vehicle y",
    "screw",
    "knuckle screw axis meets the plane x = wheel-centre x",
    lambda st: st.fv_ic[:, 0],
    170,
)
_screw(
    "fv_ic_z",
    "mm",
    1e3,
    "front-view instant centre, vehicle z",
    "screw",
    "as fv_ic_y",
    lambda st: st.fv_ic[:, 1],
    180,
)
_screw(
    "sv_ic_x",
    "mm",
    1e3,
    "side-view instant centre, vehicle x",
    "screw",
    "knuckle screw axis meets the plane y = wheel-centre y",
    lambda st: st.sv_ic[:, 0],
    190,
)
_screw(
    "sv_ic_z",
    "mm",
    1e3,
    "side-view instant centre, vehicle z",
    "screw",
    "as sv_ic_x",
    lambda st: st.sv_ic[:, 1],
    200,
)
_screw(
    "fvsa_length",
    "mm",
    1e3,
    "front-view swing arm, IC inboard of the patch positive",
    "screw",
    "side (contact-patch y - front-view IC y)",
    lambda st: st.side * (st.contact[:, 1] - st.fv_ic[:, 0]),
    210,
    views="summary",
)
_screw(
    "svsa_length",
    "mm",
    1e3,
    "side-view swing arm, IC behind the patch positive",
    "screw",
    "side-view IC x - contact-patch x",
    lambda st: st.sv_ic[:, 0] - st.contact[:, 0],
    220,
    views="summary",
)


def _signed_distance(horizontal: np.ndarray, other: np.ndarray) -> np.ndarray:
    """sqrt(h^2 + v^2) with the sign of ``horizontal`` (complex-step safe)."""
    return np.sign(np.real(horizontal)) * np.sqrt(horizontal * horizontal + other * other)


_screw(
    "fvsa_length_inclined",
    "mm",
    1e3,
    "front-view swing arm as the distance from the patch to the IC, IC inboard positive",
    "screw",
    "sign(fvsa_length) sqrt((patch y - IC y)^2 + (patch z - IC z)^2), in the front view",
    lambda st: _signed_distance(
        st.side * (st.contact[:, 1] - st.fv_ic[:, 0]), st.fv_ic[:, 1] - st.contact[:, 2]
    ),
    211,
)
_screw(
    "svsa_length_inclined",
    "mm",
    1e3,
    "side-view swing arm as the distance from the patch to the IC, IC behind positive",
    "screw",
    "sign(svsa_length) sqrt((IC x - patch x)^2 + (IC z - patch z)^2), in the side view",
    lambda st: _signed_distance(
        st.sv_ic[:, 0] - st.contact[:, 0], st.sv_ic[:, 1] - st.contact[:, 2]
    ),
    221,
)
_screw(
    "roll_camber",
    "deg/deg",
    1.0,
    "+1: the wheel leans with the body",
    "screw",
    "camber gain x |contact-patch y - centre line| + 1",
    lambda st: st.dcamber * _abs(st.contact[:, 1] - st.centreline_y) + 1.0,
    230,
    views="table summary",
)
_screw(
    "anti_dive",
    "%",
    1.0,
    "front axle, braking",
    "vehicle",
    "tan(side-view angle, patch or centre to IC) x wheelbase / CG height x brake share",
    lambda st: _anti(st, "dive"),
    240,
    needs_vehicle=True,
    views="summary",
)
_screw(
    "anti_lift",
    "%",
    1.0,
    "front: traction; rear: braking",
    "vehicle",
    "as anti_dive with the drive share (front) or rear brake share (rear)",
    lambda st: _anti(st, "lift"),
    250,
    needs_vehicle=True,
    views="summary",
)
_screw(
    "anti_squat",
    "%",
    1.0,
    "rear axle, traction",
    "vehicle",
    "as anti_dive with the rear drive share, centre to IC",
    lambda st: _anti(st, "squat"),
    260,
    needs_vehicle=True,
    views="summary",
)
_screw(
    "ride_rate",
    "N/mm",
    1e-3,
    "wheel rate in series with the tyre",
    "vehicle",
    "k_w k_t / (k_w + k_t)",
    _ride_rate,
    270,
    needs_vehicle=True,
    views="summary",
)
