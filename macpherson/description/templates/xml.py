"""Text helpers shared by the templates: number formatting, bushing-frame angles, visuals.

Every link frame a template writes is parallel to the vehicle axes at design, and a link's
origin is its joint's point, so a vehicle point ``p`` on a link with origin ``o`` is written
``p - o``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "COLOURS",
    "INERTIAL",
    "TINY",
    "BIG",
    "fmt",
    "num",
    "unit",
    "frame_z_to_rpy",
    "cylinder",
    "bar",
    "sphere",
    "universal_axes",
]

#: Visual colours (rgba).
COLOURS = {
    "grey": "0.6 0.6 0.6 1",
    "blue": "0.2 0.4 0.8 1",
    "cyan": "0.2 0.6 0.7 1",
    "red": "0.8 0.2 0.2 1",
    "green": "0.2 0.7 0.3 1",
    "dark": "0.15 0.15 0.15 1",
    "tyre": "0.1 0.1 0.1 0.6",
}
#: Inertia of a real link, and of a massless helper link (the analysis is quasi-static).
INERTIAL = (
    '    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0"'
    ' izz="0.01"/></inertial>\n'
)
TINY = (
    '    <inertial><mass value="0.001"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0"'
    ' izz="1e-6"/></inertial>\n'
)
#: Effort limit written on bounded joints (never reached: nothing is actuated).
BIG = 1e3


def fmt(v) -> str:
    """A vector as URDF text: 10 significant digits, exact zeros as ``0``."""
    return " ".join(f"{x:.10g}" if abs(x) > 1e-12 else "0" for x in np.asarray(v, float))


def num(x: float) -> str:
    """A scalar as URDF text (10 significant digits)."""
    return f"{x:.10g}"


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` normalized."""
    return v / np.linalg.norm(v)


def frame_z_to_rpy(z: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw [rad] of a frame whose z axis is ``z`` and whose x axis is as close to
    the vehicle x axis as the constraint allows (bushing frames: z = bushing axis)."""
    z = z / np.linalg.norm(z)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    pitch = np.arcsin(-R[2, 0])
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def universal_axes(inner: np.ndarray, outer: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axes of a universal joint at ``inner`` on a rod to ``outer``: the first vertical-ish
    (perpendicular to the rod), the second perpendicular to both, so the rod cannot spin
    about its own axis."""
    rod = unit(outer - inner)
    u1 = unit(np.array([0.0, 0.0, 1.0]) - rod[2] * rod)
    return u1, unit(np.cross(rod, u1))


def cylinder(radius: float, length: float, rgba: str, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    """A ``<visual>`` cylinder [m] at ``xyz``/``rpy`` of its link."""
    return (
        f'    <visual><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>'
        f'<geometry><cylinder radius="{radius:g}" length="{length:.6g}"/></geometry>'
        f'<material name="m"><color rgba="{rgba}"/></material></visual>\n'
    )


def bar(a: np.ndarray, b: np.ndarray, origin: np.ndarray, radius: float, rgba: str) -> str:
    """A cylinder from vehicle point ``a`` to ``b`` on a link whose origin is ``origin``."""
    mid = (a + b) / 2 - origin
    return cylinder(radius, float(np.linalg.norm(b - a)), rgba, mid, frame_z_to_rpy(b - a))


def sphere(radius: float, rgba: str, xyz) -> str:
    """A ``<visual>`` sphere [m] at ``xyz`` of its link."""
    return (
        f'    <visual><origin xyz="{fmt(xyz)}"/><geometry><sphere radius="{radius:g}"/>'
        f'</geometry><material name="m"><color rgba="{rgba}"/></material></visual>\n'
    )
