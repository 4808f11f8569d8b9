"""Kinematic and compliance characteristics of the wheel at each position.

Each characteristic is a function of a few *features* of the configuration, the world
positions of the wheel centre, the steer-axis points and the spring seats and the direction of
the spin axis, evaluated by the formulas of :mod:`macpherson.conventions`. Their gradients with
respect to the features are taken by the complex-step method (exact to rounding: there is no
subtraction, so no truncation-versus-cancellation trade-off), and chained with the exact
feature Jacobians from Pinocchio to give d(characteristic)/dq.

Units inside are SI; :data:`CHARACTERISTICS` gives the engineering unit and factor used at the
interfaces (deg, mm, N, N/mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from macpherson import conventions as cv
from macpherson.model.model import SuspensionData, SuspensionModel

__all__ = [
    "CHARACTERISTICS",
    "GEOMETRIC",
    "Characteristic",
    "FeatureContext",
    "feature_context",
    "features",
    "feature_jacobian",
    "feature_jacobian_batch",
    "features_batch",
    "geometric_values",
    "geometric_gradients",
]

_DEG = 180.0 / np.pi


@dataclass(frozen=True)
class Characteristic:
    """Name, engineering unit, factor from SI to that unit, and sign convention."""

    name: str
    unit: str
    factor: float
    sign: str

    @property
    def key(self) -> str:
        """Column/JSON name with its unit, e.g. ``toe_deg``, ``wheel_rate_N_per_mm``."""
        unit = self.unit.replace(" ", "_").replace("/", "_per_").replace("%", "percent")
        return f"{self.name}_{unit}"


def _c(name: str, unit: str, factor: float, sign: str = "") -> Characteristic:
    return Characteristic(name, unit, factor, sign or cv.SIGNS.get(name, ""))


#: Every characteristic reported by a sweep, in report order.
CHARACTERISTICS: dict[str, Characteristic] = {
    c.name: c
    for c in (
        _c("toe", "deg", _DEG),
        _c("camber", "deg", _DEG),
        _c("caster", "deg", _DEG),
        _c("kpi", "deg", _DEG),
        _c("scrub_radius", "mm", 1e3),
        _c("trail", "mm", 1e3),
        _c("wheel_centre_dx", "mm", 1e3),
        _c("wheel_centre_dy", "mm", 1e3),
        _c("half_track_change", "mm", 1e3),
        _c("spring_length", "mm", 1e3, "seat-to-seat distance"),
        _c("spring_force", "N", 1.0),
        _c("wheel_load", "N", 1.0),
        _c("wheel_rate", "N/mm", 1e-3, "d(wheel load)/d(travel)"),
        _c("bump_steer", "deg/m", _DEG, "d(toe)/d(travel), toe-in in bump positive"),
        _c("camber_gain", "deg/m", _DEG, "d(camber)/d(travel)"),
        _c("roll_centre_height", "mm", 1e3, "above the ground, symmetric axle"),
        _c("fv_ic_y", "mm", 1e3, "front-view instant centre, vehicle y"),
        _c("fv_ic_z", "mm", 1e3, "front-view instant centre, vehicle z"),
        _c("sv_ic_x", "mm", 1e3, "side-view instant centre, vehicle x"),
        _c("sv_ic_z", "mm", 1e3, "side-view instant centre, vehicle z"),
        _c("fvsa_length", "mm", 1e3, "front-view swing arm, IC inboard of the patch positive"),
        _c("svsa_length", "mm", 1e3, "side-view swing arm, IC behind the patch positive"),
        _c("roll_camber", "deg/deg", 1.0, "+1: the wheel leans with the body"),
        _c("anti_dive", "%", 1.0, "front axle, braking"),
        _c("anti_lift", "%", 1.0, "front: traction; rear: braking"),
        _c("anti_squat", "%", 1.0, "rear axle, traction"),
        _c("ride_rate", "N/mm", 1e-3, "wheel rate in series with the tyre"),
    )
}
#: Characteristics that are functions of the configuration only (differentiable by
#: :func:`geometric_gradients`).
GEOMETRIC = (
    "toe",
    "camber",
    "caster",
    "kpi",
    "scrub_radius",
    "trail",
    "wheel_centre_dx",
    "wheel_centre_dy",
    "half_track_change",
    "spring_length",
    "spring_force",
)

# Feature layout: centre(0:3) spin(3:6) steer_lower(6:9) steer_upper(9:12) seat_a(12:15)
# seat_b(15:18).
N_FEATURES = 18


@dataclass(frozen=True)
class FeatureContext:
    """Constants the formulas need: side, tyre radius, design references, spring data."""

    side: int
    tyre_radius: float
    centre0: np.ndarray
    contact0_y: float
    spring_rate: float
    spring_free_length: float


def _raw_features(sm: SuspensionModel, sd: SuspensionData) -> np.ndarray:
    omi = sd.data.oMi
    x = np.zeros(N_FEATURES)
    w = sm.wheel_centre
    x[0:3] = omi[w.joint].act(w.point)
    x[3:6] = omi[w.joint].rotation @ sm.spin_axis
    x[6:9] = omi[sm.steer_lower.joint].act(sm.steer_lower.point)
    x[9:12] = omi[sm.steer_upper.joint].act(sm.steer_upper.point)
    if sm.springs:
        s = sm.springs[0]
        x[12:15] = omi[s.a.joint].act(s.a.point)
        x[15:18] = omi[s.b.joint].act(s.b.point)
    return x


def feature_context(sm: SuspensionModel, sd: SuspensionData) -> FeatureContext:
    """References at the design configuration ``sm.q0``."""
    pin.forwardKinematics(sm.model, sd.data, sm.q0)
    x0 = _raw_features(sm, sd)
    ctx = FeatureContext(
        sm.side,
        sm.tyre_radius,
        x0[0:3].copy(),
        0.0,
        sm.springs[0].stiffness if sm.springs else 0.0,
        sm.springs[0].free_length if sm.springs else 0.0,
    )
    p0 = cv.contact_point(x0[0:3], x0[3:6], sm.tyre_radius)
    return FeatureContext(
        ctx.side,
        ctx.tyre_radius,
        ctx.centre0,
        float(p0[1]),
        ctx.spring_rate,
        ctx.spring_free_length,
    )


def features(sm: SuspensionModel, sd: SuspensionData, q: np.ndarray | None = None) -> np.ndarray:
    """Feature vector (18,) at ``q`` (or at the kinematics already in ``sd`` if ``None``)."""
    if q is not None:
        pin.forwardKinematics(sm.model, sd.data, q)
    return _raw_features(sm, sd)


def features_batch(kernel, rot: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """Feature vectors (B, 18) from the used-joint placements of B configurations
    (:func:`~macpherson.solve.assembly.placements`)."""
    k = kernel
    s = k.pt_slot
    p = (rot[:, s] @ k.pt_col)[..., 0] + tr[:, s]  # (B, Np, 3)
    x = np.zeros((rot.shape[0], N_FEATURES))
    x[:, 0:3] = p[:, k.wheel]
    x[:, 3:6] = rot[:, k.wheel_slot] @ k.spin_local
    x[:, 6:9] = p[:, k.steer_lower]
    x[:, 9:12] = p[:, k.steer_upper]
    if k.spring_a.size:
        x[:, 12:15] = p[:, k.spring_a[0]]
        x[:, 15:18] = p[:, k.spring_b[0]]
    return x


def feature_jacobian_batch(
    kernel, jw: np.ndarray, rot: np.ndarray, point_jacobians: np.ndarray
) -> np.ndarray:
    """d(features)/dv (B, 18, nv) of B configurations from their kinematic inputs
    (:func:`~macpherson.solve.assembly.gather`: WORLD Jacobians (B, 6, nv), used-joint rotations)
    and the assembly's point Jacobians (B, Np, 3, nv) (real or complex)."""
    jp = point_jacobians
    n, nv = jw.shape[0], jw.shape[2]
    k = kernel
    jx = np.zeros((n, N_FEATURES, nv), dtype=jp.dtype)
    jx[:, 0:3] = jp[:, k.wheel]
    spin = rot[:, k.wheel_slot] @ k.spin_local
    sk = np.zeros((n, 3, 3), dtype=spin.dtype)
    sk[:, 0, 1], sk[:, 0, 2], sk[:, 1, 2] = -spin[:, 2], spin[:, 1], -spin[:, 0]
    sk[:, 1, 0], sk[:, 2, 0], sk[:, 2, 1] = spin[:, 2], -spin[:, 1], spin[:, 0]
    jx[:, 3:6] = -sk @ (jw[:, 3:] * k.wheel_mask[None, None, :])
    jx[:, 6:9] = jp[:, k.steer_lower]
    jx[:, 9:12] = jp[:, k.steer_upper]
    if k.spring_a.size:
        jx[:, 12:15] = jp[:, k.spring_a[0]]
        jx[:, 15:18] = jp[:, k.spring_b[0]]
    return jx


def feature_jacobian(sm: SuspensionModel, sd: SuspensionData) -> np.ndarray:
    """d(features)/dv (18 x nv) at the configuration whose kinematics are in ``sd`` (after
    ``computeJointJacobians``): :func:`feature_jacobian_batch` with a batch of one."""
    from macpherson.solve.assembly import point_jacobians

    k = sm.kernel
    jw = np.reshape(sd.data.J, (1, 6, sm.nv))
    omi = sd.data.oMi
    hom = np.array([omi[j].homogeneous for j in k.used])[None]
    rot, tr = hom[..., :3, :3], hom[..., :3, 3]
    return feature_jacobian_batch(k, jw, rot, point_jacobians(k, jw, rot, tr))[0]


def geometric_values(x: np.ndarray, ctx: FeatureContext) -> dict[str, np.ndarray]:
    """Configuration-only characteristics from features ``x`` (..., 18), SI units."""
    centre, spin = x[..., 0:3], x[..., 3:6]
    lower, upper = x[..., 6:9], x[..., 9:12]
    contact = cv.contact_point(centre, spin, ctx.tyre_radius)
    ground = cv.steer_axis_ground_point(lower, upper, contact[..., 2])
    d = x[..., 15:18] - x[..., 12:15]
    length = np.sqrt(np.sum(d * d, axis=-1))
    return {
        "toe": cv.toe(spin, ctx.side),
        "camber": cv.camber(spin, ctx.side),
        "caster": cv.caster(lower, upper),
        "kpi": cv.kpi(lower, upper, ctx.side),
        "scrub_radius": cv.scrub_radius(contact, ground, ctx.side),
        "trail": cv.trail(contact, ground),
        "wheel_centre_dx": centre[..., 0] - ctx.centre0[0],
        "wheel_centre_dy": ctx.side * (centre[..., 1] - ctx.centre0[1]),
        "half_track_change": ctx.side * (contact[..., 1] - ctx.contact0_y),
        "spring_length": length,
        "spring_force": ctx.spring_rate * (ctx.spring_free_length - length),
    }


def geometric_gradients(x: np.ndarray, ctx: FeatureContext) -> dict[str, np.ndarray]:
    """d(characteristic)/d(features), (..., 18) each, by the complex step (exact to
    rounding)."""
    h = 1e-30
    x = np.asarray(x, float)
    out = {name: np.zeros(x.shape) for name in GEOMETRIC}
    for k in range(N_FEATURES):
        xc = x.astype(complex)
        xc[..., k] += 1j * h
        vals = geometric_values(xc, ctx)
        for name in GEOMETRIC:
            out[name][..., k] = np.imag(vals[name]) / h
    return out
