"""Wheel attitude and position, spring, wheel load and rate: the characteristics read off the
wheel's features (and the equilibrium itself), registered in
:data:`~macpherson.characteristics.registry.CHARACTERISTICS`.

Formulas and signs are those of :mod:`macpherson.conventions` (docs/conventions.md).
"""

from __future__ import annotations

import functools

import numpy as np

from macpherson import conventions as cv
from macpherson.characteristics.features import (
    CENTRE,
    SEAT_A,
    SEAT_B,
    SPIN,
    FeatureContext,
    shared_intermediate,
)
from macpherson.characteristics.registry import define

__all__ = ["FEATURE_GRADIENT", "contact", "spring_length"]

_DEG = 180.0 / np.pi
#: How the design gradient of a feature characteristic is obtained.
FEATURE_GRADIENT = "complex step on the features, chained with eq. 15 (exact)"


@shared_intermediate
def contact(x: np.ndarray, ctx: FeatureContext) -> np.ndarray:
    """Contact patch centre (..., 3) [m] of features ``x``."""
    return cv.contact_point(x[..., CENTRE], x[..., SPIN], ctx.tyre_radius)


def spring_length(x: np.ndarray, ctx: FeatureContext) -> np.ndarray:
    """Seat-to-seat distance of the first spring [m]."""
    del ctx
    d = x[..., SEAT_B] - x[..., SEAT_A]
    return np.sqrt(np.sum(d * d, axis=-1))


#: Registers a characteristic of the features (``define`` with its source and gradient).
_feature = functools.partial(define, source="features", gradient=FEATURE_GRADIENT)

_feature(
    "toe",
    "deg",
    _DEG,
    "toe-in positive",
    "wheel",
    "atan(-s_x / (side s_y)), s the outboard unit spin axis",
    lambda x, ctx: cv.toe(x[..., SPIN], ctx.side),
    10,
    standard="ISO 8855 toe angle (toe-in positive)",
    views="table steer report summary viewer",
)
_feature(
    "camber",
    "deg",
    _DEG,
    "top outward positive",
    "wheel",
    "true inclination of the wheel plane: asin(-s_z) = atan(-s_z / sqrt(s_x^2 + s_y^2))",
    lambda x, ctx: cv.camber(x[..., SPIN], ctx.side),
    20,
    standard="ISO 8855 camber angle (inclination of the wheel plane to the vertical): the default",
    views="table steer report summary viewer",
)
_feature(
    "camber_projected",
    "deg",
    _DEG,
    "top outward positive",
    "wheel",
    "front-view projection: atan(-s_z / (side s_y)); tan = tan(camber) / cos(toe)",
    lambda x, ctx: cv.camber_projected(x[..., SPIN], ctx.side),
    25,
    standard="front-view projection (vehicle y-z plane), as tools that report camber in front view",
)
_feature(
    "wheel_centre_dx",
    "mm",
    1e3,
    "rearward positive",
    "wheel",
    "wheel-centre x minus its design value",
    lambda x, ctx: x[..., 0] - ctx.centre0[0],
    70,
    views="table",
)
_feature(
    "wheel_centre_dy",
    "mm",
    1e3,
    "outboard positive (right wheel: +y)",
    "wheel",
    "side (wheel-centre y minus its design value)",
    lambda x, ctx: ctx.side * (x[..., 1] - ctx.centre0[1]),
    80,
    views="table",
)
_feature(
    "half_track_change",
    "mm",
    1e3,
    "contact patch moving outboard positive",
    "wheel",
    "side (contact-patch y minus its design value)",
    lambda x, ctx: ctx.side * (contact(x, ctx)[..., 1] - ctx.contact0_y),
    90,
)
_feature(
    "spring_length",
    "mm",
    1e3,
    "seat-to-seat distance",
    "spring",
    "|seat b - seat a| of the first spring",
    spring_length,
    100,
    views="viewer",
)
_feature(
    "spring_force",
    "N",
    1.0,
    "compression positive",
    "spring",
    "k (L0 - L) of the first spring",
    lambda x, ctx: ctx.spring_rate * (ctx.spring_free_length - spring_length(x, ctx)),
    110,
    views="table",
)
_load = functools.partial(define, source="equilibrium", value=None)
_load(
    "wheel_load",
    "N",
    1.0,
    "ground pushing the wheel up positive",
    "load",
    "minus the driving constraint's multiplier",
    order=120,
    gradient="eq. 15: minus the multiplier's design derivative (exact)",
    views="table report summary viewer",
)
_load(
    "wheel_rate",
    "N/mm",
    1e-3,
    "d(wheel load)/d(travel)",
    "load",
    "minus the multiplier's travel derivative (KKT t = e)",
    order=130,
    gradient="complex step through the travel derivative (exact)",
    views="table summary",
)
