"""Vehicle axes, sign conventions and the formulas of the wheel-alignment characteristics.

The one place where the formulas and their signs are decided; each characteristic's sign
phrase, unit and standard are in its registry record
(:mod:`macpherson.characteristics.registry`). Everything else calls these functions.

Axes (the paper's data): **x rearward, y outboard for a right wheel, z up**; a left wheel has
``side = -1`` (outboard = -y). Angles in rad, lengths in m inside the code.

============  ===============================================================================
toe           rotation of the wheel about the vertical; **toe-in positive** (the front of the
              wheel turned towards the vehicle centre line).
camber        tilt of the wheel plane from the vertical; **top outward positive**.
caster        side-view inclination of the steer axis; **top rearward positive**.
kpi           kingpin (steer-axis) inclination in front view; **top inboard positive**.
scrub_radius  ground-plane lateral distance from the steer axis' ground point to the contact
              patch centre; **positive when the contact patch is outboard** of the axis point.
trail         mechanical (caster) trail: ground-plane longitudinal distance from the steer
              axis' ground point to the contact patch centre; **positive when the axis point
              is ahead of the contact patch**.
============  ===============================================================================

The contact patch centre is the lowest point of the wheel's mid-plane circle of radius
``tyre_radius`` about the wheel centre; the ground is the horizontal plane through it.

Axle keys (:mod:`macpherson.axle`; both wheels, each with its own side's signs above, so a
mirrored axle has equal left and right toe and camber in parallel travel):

================  ===========================================================================
total_toe         left toe + right toe (toe-in positive each side).
cross_camber      left camber - right camber (``cross_caster`` likewise).
roll angle        ``atan((s_R - s_L) / (t_L + t_R))``, ``s`` the wheel travels, ``t`` the
                  design half tracks: **positive when the body rolls right side down** (the
                  right wheel in bump relative to the body, as in a left-hand turn).
roll moment       ``t_R F_R - t_L F_L`` of the wheel loads at the design pad positions:
                  positive resisting a positive roll.
road-wheel steer  ``side (toe - toe at rack 0)``: **positive to the left** (ISO 8855).
================  ===========================================================================

The formulas work on arrays (a leading axis over positions) and on complex numbers, so
that their derivatives can be taken exactly by the complex-step method
(:mod:`macpherson.characteristics.features`).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "AXES",
    "toe",
    "camber",
    "camber_projected",
    "camber_gradient",
    "toe_gradient",
    "caster",
    "kpi",
    "contact_point",
    "steer_axis_ground_point",
    "scrub_radius",
    "trail",
    "scrub_radius_iso",
    "trail_iso",
    "total_toe",
    "cross",
    "roll_angle",
    "roll_moment",
    "road_wheel_steer",
]

AXES = "x rearward, y outboard (right wheel), z up"


def toe(spin: np.ndarray, side: int) -> np.ndarray:
    """Toe angle [rad] from the outboard spin axis ``spin`` (..., 3)."""
    return np.arctan(-spin[..., 0] / (side * spin[..., 1]))


def camber(spin: np.ndarray, side: int) -> np.ndarray:
    """Camber angle [rad] from the outboard spin axis (top outward positive on both sides)."""
    del side  # the outboard end dips for a top-outward wheel on either side
    return np.arctan(-spin[..., 2] / np.sqrt(spin[..., 0] ** 2 + spin[..., 1] ** 2))


def camber_projected(spin: np.ndarray, side: int) -> np.ndarray:
    """Front-view projected camber [rad]: the angle of the spin axis' projection on the
    vehicle's y-z plane, ``atan(-s_z / (side s_y))`` (top outward positive);
    ``tan(projected) = tan(camber) / cos(toe)``."""
    return np.arctan(-spin[..., 2] / (side * spin[..., 1]))


def toe_gradient(spin: np.ndarray, side: int) -> np.ndarray:
    """d(toe)/d(spin) (..., 3) of spin axes (..., 3) (toe's own formula differentiated)."""
    spin = np.asarray(spin)
    sx, sy = spin[..., 0], spin[..., 1]
    den = sx * sx + sy * sy
    return side * np.stack([-sy, sx, np.zeros_like(sx)], axis=-1) / den[..., None]


def camber_gradient(spin: np.ndarray) -> np.ndarray:
    """d(camber)/d(spin) (..., 3) for unit spin axes (..., 3) (camber's own formula
    differentiated)."""
    spin = np.asarray(spin)
    sx, sy, sz = spin[..., 0], spin[..., 1], spin[..., 2]
    rho2 = sx * sx + sy * sy
    rho = np.sqrt(rho2)
    den = rho2 + sz * sz
    return np.stack([sz * sx / rho, sz * sy / rho, -rho], axis=-1) / den[..., None]


def caster(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Caster angle [rad] of the steer axis from ``lower`` to ``upper`` point (..., 3)."""
    k = upper - lower
    return np.arctan(k[..., 0] / k[..., 2])


def kpi(lower: np.ndarray, upper: np.ndarray, side: int) -> np.ndarray:
    """Kingpin inclination [rad] (top inboard positive)."""
    k = upper - lower
    return np.arctan(-side * k[..., 1] / k[..., 2])


def contact_point(centre: np.ndarray, spin: np.ndarray, radius: float) -> np.ndarray:
    """Contact patch centre [m]: lowest point of the wheel-plane circle."""
    sz = spin[..., 2:3]
    down = sz * spin - np.array([0.0, 0.0, 1.0])
    return centre + radius * down / np.sqrt(1.0 - sz**2)


def steer_axis_ground_point(lower: np.ndarray, upper: np.ndarray, ground_z) -> np.ndarray:
    """Intersection of the steer axis with the horizontal plane ``z = ground_z``."""
    k = upper - lower
    t = (ground_z - lower[..., 2]) / k[..., 2]
    return lower + t[..., None] * k


def scrub_radius(contact: np.ndarray, axis_ground: np.ndarray, side: int) -> np.ndarray:
    """Scrub radius [m] (contact patch outboard of the axis point positive)."""
    return side * (contact[..., 1] - axis_ground[..., 1])


def trail(contact: np.ndarray, axis_ground: np.ndarray) -> np.ndarray:
    """Mechanical trail [m] (axis point ahead of the contact patch positive; x rearward)."""
    return contact[..., 0] - axis_ground[..., 0]


def _ground_axes(spin: np.ndarray, side: int):
    """The steered wheel's ISO 8855 ground axes in vehicle axes: heading (forward along the
    wheel plane's ground line) and lateral (outboard, horizontal), x-y components each."""
    rho = np.sqrt(spin[..., 0] ** 2 + spin[..., 1] ** 2)
    lateral = (spin[..., 0] / rho, spin[..., 1] / rho)
    heading = (-side * spin[..., 1] / rho, side * spin[..., 0] / rho)
    return heading, lateral


def scrub_radius_iso(
    contact: np.ndarray, axis_ground: np.ndarray, spin: np.ndarray, side: int
) -> np.ndarray:
    """Scrub radius [m] resolved in the steered wheel's ISO 8855 axes: the ground-plane offset
    from the axis point to the contact patch along the wheel's lateral (outboard) axis
    (contact patch outboard positive; equals :func:`scrub_radius` at zero toe)."""
    d = contact - axis_ground
    _, lat = _ground_axes(spin, side)
    return d[..., 0] * lat[0] + d[..., 1] * lat[1]


def trail_iso(contact: np.ndarray, axis_ground: np.ndarray, spin: np.ndarray, side: int):
    """Mechanical trail [m] resolved in the steered wheel's ISO 8855 axes: the ground-plane
    offset from the contact patch to the axis point along the wheel's heading (axis point
    ahead positive; equals :func:`trail` at zero toe)."""
    d = axis_ground - contact
    head, _ = _ground_axes(spin, side)
    return d[..., 0] * head[0] + d[..., 1] * head[1]


def total_toe(toe_left, toe_right):
    """Total toe of an axle [rad]: the sum of both wheels' toe (toe-in positive each side)."""
    return toe_left + toe_right


def cross(left, right):
    """Cross value of an axle (cross camber, cross caster): left minus right."""
    return left - right


def roll_angle(s_left, s_right, t_left, t_right):
    """Body roll angle [rad] of wheel travels ``s`` [m] with half tracks ``t`` [m]: positive
    when the body rolls right side down (the right wheel in bump relative to the body)."""
    return np.arctan2(s_right - s_left, t_left + t_right)


def roll_moment(f_left, f_right, t_left, t_right):
    """Roll moment [N m] of the wheel loads ``f`` [N] about the centre line at the half
    tracks ``t`` [m]: positive resisting a positive roll angle."""
    return t_right * f_right - t_left * f_left


def road_wheel_steer(toe, toe0, side: int):
    """Road-wheel steer angle [rad] from the toe and its value at rack 0: positive to the
    left (ISO 8855), for either side."""
    return side * (toe - toe0)
