"""Features of a configuration: the few world quantities every characteristic is read from.

A feature vector (18,) holds the world positions of the wheel centre, the steer-axis points
and the spring seats and the direction of the outboard spin axis (slots :data:`CENTRE`,
:data:`SPIN`, :data:`STEER_LOWER`, :data:`STEER_UPPER`, :data:`SEAT_A`, :data:`SEAT_B`). The
characteristics of source ``"features"`` (:mod:`~macpherson.characteristics.registry`) are
functions of it; their gradients with respect to the features are taken by the complex-step
method (exact to rounding: no subtraction, so no truncation-versus-cancellation trade-off),
and chained with the exact feature Jacobians from Pinocchio to give d(characteristic)/dq.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from macpherson import conventions as cv
from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.model.model import SuspensionData, SuspensionModel

__all__ = [
    "CENTRE",
    "COMPLEX_STEP",
    "N_FEATURES",
    "SEAT_A",
    "SEAT_B",
    "SPIN",
    "STEER_LOWER",
    "STEER_UPPER",
    "FeatureContext",
    "feature_names",
    "feature_context",
    "features",
    "feature_jacobian",
    "feature_jacobian_batch",
    "features_batch",
    "geometric_values",
    "geometric_gradients",
    "shared_intermediate",
]

#: Length of a feature vector and its slots: wheel centre, outboard unit spin axis, steer-axis
#: lower and upper points, spring seats a and b (world coordinates, SI).
N_FEATURES = 18
#: Complex-step size of every complex-step derivative (exact to rounding: no subtraction).
COMPLEX_STEP = 1e-30
CENTRE, SPIN = slice(0, 3), slice(3, 6)
STEER_LOWER, STEER_UPPER = slice(6, 9), slice(9, 12)
SEAT_A, SEAT_B = slice(12, 15), slice(15, 18)


@dataclass(frozen=True)
class FeatureContext:
    """Constants the formulas need: side, tyre radius, design references, spring data, and
    the steer axis' mode (:attr:`~macpherson.model.model.SuspensionModel.steer_mode`: the
    steer-axis characteristics are read off the features only for a ``"fixed"`` axis)."""

    side: int
    tyre_radius: float
    centre0: np.ndarray
    contact0_y: float
    spring_rate: float
    spring_free_length: float
    steer_mode: str | None = "fixed"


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
        sm.steer_mode,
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
    # only the points the features read: wheel centre, steer axis, first spring's seats
    pts = [k.wheel, k.steer_lower, k.steer_upper]
    if k.spring_a.size:
        pts += [k.spring_a[0], k.spring_b[0]]
    s = k.pt_slot[pts]
    p = (rot[:, s] @ k.pt_col[pts])[..., 0] + tr[:, s]  # (B, len(pts), 3)
    x = np.zeros((rot.shape[0], N_FEATURES))
    x[:, 3:6] = rot[:, k.wheel_slot] @ k.spin_local
    x[:, 0:3], x[:, 6:9], x[:, 9:12] = p[:, 0], p[:, 1], p[:, 2]
    if k.spring_a.size:
        x[:, 12:15], x[:, 15:18] = p[:, 3], p[:, 4]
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


def feature_names(ctx: FeatureContext | None = None) -> tuple[str, ...]:
    """The registered characteristics computed from the features (source ``"features"``); with
    ``ctx``, those its model has: the steer-axis ones only for a fixed steer axis (for an
    instantaneous one see :func:`~macpherson.characteristics.steer_axis.instantaneous_values`;
    without steering there are none)."""
    out = names(source="features")
    if ctx is not None and ctx.steer_mode != "fixed":
        out = tuple(n for n in out if CHARACTERISTICS[n].kind != "steer_axis")
    return out


_SCOPE = threading.local()  # the intermediates shared within one geometric_values call


def shared_intermediate(fn: Callable[[np.ndarray, FeatureContext], np.ndarray]):
    """Decorator for a function ``fn(x, ctx)`` of the features that several characteristics
    use (e.g. the contact patch centre): within one :func:`geometric_values` call it is
    evaluated once per features array and the result (read-only) shared; elsewhere it is
    the plain function."""

    @functools.wraps(fn)
    def wrapper(x: np.ndarray, ctx: FeatureContext) -> np.ndarray:
        memo = getattr(_SCOPE, "memo", None)
        if memo is None:
            return fn(x, ctx)
        key = (wrapper, id(x), id(ctx))
        hit = memo.get(key)
        if hit is None or hit[0] is not x or hit[1] is not ctx:
            out = np.asarray(fn(x, ctx))
            out.setflags(write=False)  # shared: no characteristic may change it
            hit = memo[key] = (x, ctx, out)  # x and ctx kept alive: their ids stay theirs
        return hit[2]

    return wrapper


def geometric_values(x: np.ndarray, ctx: FeatureContext) -> dict[str, np.ndarray]:
    """Configuration-only characteristics (:func:`feature_names` of ``ctx``) from features
    ``x`` (..., 18), SI units: each registered characteristic's own ``value(x, ctx)`` (the
    intermediates marked :func:`shared_intermediate` computed once for all of them)."""
    outer = getattr(_SCOPE, "memo", None)
    _SCOPE.memo = {} if outer is None else outer
    try:
        return {name: CHARACTERISTICS[name].value(x, ctx) for name in feature_names(ctx)}
    finally:
        _SCOPE.memo = outer


def geometric_gradients(x: np.ndarray, ctx: FeatureContext) -> dict[str, np.ndarray]:
    """d(characteristic)/d(features), (..., 18) each, by the complex step (exact to
    rounding)."""
    h = COMPLEX_STEP
    x = np.asarray(x, float)
    # every feature's step at once: a leading axis of N_FEATURES perturbed copies
    steps = np.eye(N_FEATURES).reshape((N_FEATURES,) + (1,) * (x.ndim - 1) + (N_FEATURES,))
    vals = geometric_values(x[None] + 1j * h * steps, ctx)
    return {name: np.moveaxis(np.imag(v) / h, 0, -1) for name, v in vals.items()}
