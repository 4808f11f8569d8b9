"""Steer-axis geometry: caster, kingpin inclination, scrub radius and trail of the steer axis
(its two points in the features), registered in
:data:`~macpherson.characteristics.registry.CHARACTERISTICS`.

Formulas and signs are those of :mod:`macpherson.conventions` (docs/conventions.md).
"""

from __future__ import annotations

import numpy as np

from macpherson import conventions as cv
from macpherson.characteristics.features import STEER_LOWER, STEER_UPPER, FeatureContext
from macpherson.characteristics.registry import Characteristic, register
from macpherson.characteristics.wheel import FEATURE_GRADIENT, contact

__all__ = ["axis_ground_point"]

_DEG = 180.0 / np.pi


def axis_ground_point(x: np.ndarray, ctx: FeatureContext) -> np.ndarray:
    """Where the steer axis meets the ground plane (through the contact patch centre) [m]."""
    return cv.steer_axis_ground_point(
        x[..., STEER_LOWER], x[..., STEER_UPPER], contact(x, ctx)[..., 2]
    )


def _axis(name, unit, factor, sign, formula, value, order, standard="", views=""):
    register(
        Characteristic(
            name,
            unit,
            factor,
            sign,
            "steer_axis",
            "features",
            formula,
            FEATURE_GRADIENT,
            value,
            order,
            standard=standard,
            views=frozenset(views.split()),
        )
    )


_axis(
    "caster",
    "deg",
    _DEG,
    "top rearward positive",
    "atan(k_x / k_z), k the steer axis from its lower to its upper point",
    lambda x, ctx: cv.caster(x[..., STEER_LOWER], x[..., STEER_UPPER]),
    30,
    "ISO 8855 caster angle (side-view projection)",
    views="table steer report summary",
)
_axis(
    "kpi",
    "deg",
    _DEG,
    "top inboard positive",
    "atan(-side k_y / k_z)",
    lambda x, ctx: cv.kpi(x[..., STEER_LOWER], x[..., STEER_UPPER], ctx.side),
    40,
    "ISO 8855 kingpin inclination (front-view projection)",
    views="table steer report summary",
)
_axis(
    "scrub_radius",
    "mm",
    1e3,
    "contact patch outboard of the steer axis' ground point positive",
    "side (contact-patch y - axis ground-point y), vehicle axes",
    lambda x, ctx: cv.scrub_radius(contact(x, ctx), axis_ground_point(x, ctx), ctx.side),
    50,
    "SAE J670 / Milliken: vehicle y (kingpin offset at the ground)",
    views="table steer summary",
)
_axis(
    "trail",
    "mm",
    1e3,
    "steer axis' ground point ahead of the contact patch positive",
    "contact-patch x - axis ground-point x, vehicle axes",
    lambda x, ctx: cv.trail(contact(x, ctx), axis_ground_point(x, ctx)),
    60,
    "SAE J670 / Milliken: vehicle x (mechanical trail at the ground)",
    views="table steer summary",
)
