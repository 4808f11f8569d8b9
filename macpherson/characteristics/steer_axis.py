"""Steer-axis geometry: caster, kingpin inclination, scrub radius and trail, registered in
:data:`~macpherson.characteristics.registry.CHARACTERISTICS`.

The steer axis is either **fixed** (``sus:steer_axis`` with two points on bodies, e.g. the
strut's lower ball joint and top mount: the axis is read off the features) or
**instantaneous** (no ``sus:steer_axis``, or ``mode="instantaneous"``, with a rack): the
upright's instantaneous screw axis relative to the body under rack motion at the held wheel
travel, from the exact derivative of the equilibrium with respect to the rack coordinate
(:func:`rack_twist`). The same formulas then read the axis through the feature slots of the
steer-axis points (:func:`instantaneous_features`). Without a rack and a fixed axis there are
no steer-axis characteristics (absent from the results).

Formulas and signs are those of :mod:`macpherson.conventions` (docs/conventions.md).
"""

from __future__ import annotations

import functools

import numpy as np

from macpherson import conventions as cv
from macpherson.characteristics.features import (
    CENTRE,
    SPIN,
    STEER_LOWER,
    STEER_UPPER,
    FeatureContext,
    shared_intermediate,
)
from macpherson.characteristics.registry import CHARACTERISTICS, define, names
from macpherson.characteristics.wheel import FEATURE_GRADIENT, contact
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.solve.assembly import assemble, gather
from macpherson.solve.newton import kkt_matrix

__all__ = [
    "axis_ground_point",
    "axis_values",
    "instantaneous_axis",
    "instantaneous_features",
    "instantaneous_values",
    "rack_column",
    "rack_twist",
    "steer_axis_names",
]

_DEG = 180.0 / np.pi


@shared_intermediate
def axis_ground_point(x: np.ndarray, ctx: FeatureContext) -> np.ndarray:
    """Where the steer axis meets the ground plane (through the contact patch centre) [m]."""
    return cv.steer_axis_ground_point(
        x[..., STEER_LOWER], x[..., STEER_UPPER], contact(x, ctx)[..., 2]
    )


def steer_axis_names() -> tuple[str, ...]:
    """The registered steer-axis characteristics."""
    return names(kind="steer_axis")


def rack_column(sm: SuspensionModel) -> int:
    """Tangent index of the rack coordinate.

    Raises:
        ModelError: the model has no rack (``sus:rack``).
    """
    if sm.spec.rack is None:
        raise ModelError(f"{sm.spec.path}: no <sus:rack>: the steering is not modelled")
    return int(sm.model.joints[sm.model.getJointId(sm.spec.rack)].idx_v)


def rack_twist(
    sm: SuspensionModel,
    jw: np.ndarray,
    rot: np.ndarray,
    tr: np.ndarray,
    lam: np.ndarray,
    *,
    rates=None,
    loads=None,
    overrides=None,
) -> np.ndarray:
    """World twist (B, 6) ``[v at the world origin, omega]`` of the wheel's body per unit rack
    travel at B equilibria, the wheel-centre height held: the rack column of the equilibrium
    equations differentiated, ``KKT t = -[R_r; Phi_r]``, from the batched exact assembly at
    the kinematic inputs ``jw, rot, tr`` (:func:`~macpherson.solve.assembly.gather`) and
    multipliers ``lam`` (B, m). Real or complex inputs (the complex step of the design
    sensitivities goes through it)."""
    col = rack_column(sm)
    a = sm.active
    na = a.size
    n = jw.shape[0]
    asm = assemble(
        sm.kernel, jw, rot, tr, lam, np.zeros(n), rates=rates, loads=loads, overrides=overrides
    )
    kkt = kkt_matrix(sm, asm.tangent, asm.phi_q)
    rhs = np.concatenate([asm.tangent[:, a, col], asm.phi_q[:, :, col]], axis=1)
    t = -np.linalg.solve(kkt, rhs[:, :, None])[:, :, 0]
    dv = np.zeros((n, sm.nv), dtype=t.dtype)
    dv[:, a] = t[:, :na]
    dv[:, col] = 1.0
    return ((jw * sm.kernel.wheel_mask) @ dv[:, :, None])[:, :, 0]


def instantaneous_axis(twist: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two points (lower, upper) (..., 3) of the screw axis of ``twist`` (..., 6): the foot
    nearest ``centre`` and one unit further along the axis, oriented upward (complex-step
    safe: no absolute values or conjugates)."""
    v0, w = twist[..., :3], twist[..., 3:]
    ww = np.sum(w * w, axis=-1)[..., None]
    p0 = np.cross(w, v0) / ww  # the axis' foot nearest the world origin
    u = w / np.sqrt(ww)
    u = np.where(np.real(u[..., 2:3]) < 0, -u, u)
    lower = p0 + np.sum((centre - p0) * u, axis=-1)[..., None] * u
    return lower, lower + u


def instantaneous_features(x: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Features ``x`` (..., 18) with the steer-axis slots holding the instantaneous axis of the
    rack twist (..., 6)."""
    lower, upper = instantaneous_axis(twist, x[..., CENTRE])
    out = np.array(x, dtype=np.result_type(x, twist))
    out[..., STEER_LOWER] = lower
    out[..., STEER_UPPER] = upper
    return out


def axis_values(x: np.ndarray, ctx: FeatureContext) -> dict[str, np.ndarray]:
    """The steer-axis characteristics of features ``x`` whose steer-axis slots hold the axis."""
    return {n: CHARACTERISTICS[n].value(x, ctx) for n in steer_axis_names()}


def instantaneous_values(
    sm: SuspensionModel,
    sd: SuspensionData,
    q: np.ndarray,
    lam: np.ndarray,
    x: np.ndarray,
    ctx: FeatureContext,
    *,
    rates=None,
    loads=None,
    overrides=None,
) -> dict[str, np.ndarray]:
    """The steer-axis characteristics (n,) of n equilibria ``(q, lam)`` (n, nq), (n, m) with
    features ``x`` (n, 18) from the instantaneous steer axis (:func:`rack_twist`; bushing
    ``rates``, wheel ``loads`` and element ``overrides`` of the equilibria as for
    :func:`~macpherson.solve.assembly.assemble`), SI; one equilibrium (``x`` of shape (18,))
    gives 0-d values."""
    jw, rot, tr = gather(sm.kernel, sm.model, sd.data, np.atleast_2d(q))
    tw = rack_twist(
        sm, jw, rot, tr, np.atleast_2d(lam), rates=rates, loads=loads, overrides=overrides
    )
    out = axis_values(instantaneous_features(np.atleast_2d(x), tw), ctx)
    return {k: v[0] for k, v in out.items()} if np.ndim(x) == 1 else out


_axis = functools.partial(define, source="features", gradient=FEATURE_GRADIENT)

_axis(
    "caster",
    "deg",
    _DEG,
    "top rearward positive",
    "steer_axis",
    "atan(k_x / k_z), k the steer axis from its lower to its upper point",
    lambda x, ctx: cv.caster(x[..., STEER_LOWER], x[..., STEER_UPPER]),
    30,
    standard="ISO 8855 caster angle (projection on the vehicle x-z plane)",
    views="table steer report summary viewer",
)
_axis(
    "kpi",
    "deg",
    _DEG,
    "top inboard positive",
    "steer_axis",
    "atan(-side k_y / k_z)",
    lambda x, ctx: cv.kpi(x[..., STEER_LOWER], x[..., STEER_UPPER], ctx.side),
    40,
    standard="ISO 8855 kingpin inclination (projection on the vehicle y-z plane)",
    views="table steer report summary viewer",
)
_axis(
    "scrub_radius",
    "mm",
    1e3,
    "contact patch outboard of the steer axis' ground point positive",
    "steer_axis",
    "side (contact-patch y - axis ground-point y), vehicle axes",
    lambda x, ctx: cv.scrub_radius(contact(x, ctx), axis_ground_point(x, ctx), ctx.side),
    50,
    standard="vehicle axes, front view (as Milliken & Milliken; equals scrub_iso at zero steer)",
    views="table steer summary",
)
_axis(
    "scrub_iso",
    "mm",
    1e3,
    "contact patch outboard of the steer axis' ground point positive",
    "steer_axis",
    "(contact patch - axis ground point) . wheel lateral axis (ISO 8855 steered-wheel axes)",
    lambda x, ctx: cv.scrub_radius_iso(
        contact(x, ctx), axis_ground_point(x, ctx), x[..., SPIN], ctx.side
    ),
    55,
    standard="ISO 8855 wheel axis system (X_W along the steered wheel's heading on the ground)",
)
_axis(
    "trail_iso",
    "mm",
    1e3,
    "steer axis' ground point ahead of the contact patch positive",
    "steer_axis",
    "(axis ground point - contact patch) . wheel heading (ISO 8855 steered-wheel axes)",
    lambda x, ctx: cv.trail_iso(contact(x, ctx), axis_ground_point(x, ctx), x[..., SPIN], ctx.side),
    65,
    standard="ISO 8855 wheel axis system (X_W along the steered wheel's heading on the ground)",
)
_axis(
    "trail",
    "mm",
    1e3,
    "steer axis' ground point ahead of the contact patch positive",
    "steer_axis",
    "contact-patch x - axis ground-point x, vehicle axes",
    lambda x, ctx: cv.trail(contact(x, ctx), axis_ground_point(x, ctx)),
    60,
    standard="vehicle axes, side view (as Milliken & Milliken; equals trail_iso at zero steer)",
    views="table steer summary",
)
