"""The meshcat shapes and placements the viewer's scenes are made of: materials and colours,
a URDF visual's geometry, hardpoint spheres, the spring's coil, unit segments and text
labels, and the transforms that place a unit segment between two points.

Vehicle axes (x rearward, y outboard, z up); meshcat is z-up too. Used by
:mod:`macpherson.viewer.scene` (one corner), :mod:`macpherson.viewer.axle_scene` (the axle)
and :mod:`macpherson.viewer.geometry_ghost`.
"""

from __future__ import annotations

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from macpherson.exceptions import ViewerError

__all__ = [
    "COLOURS",
    "HARDPOINT_RADIUS",
    "Y_TO_Z",
    "lambert",
    "visual_object",
    "hardpoint_sphere",
    "helix",
    "unit_segment",
    "label",
    "facing",
    "segment_transform",
    "translation",
]

#: Radius of a hardpoint's sphere [m].
HARDPOINT_RADIUS = 0.009
_HELIX_TURNS, _HELIX_RADIUS, _HELIX_POINTS_PER_TURN = 7, 0.055, 32
_LABEL_SIZE = 0.13  # [m] side of a label's square plane

#: Colours (0xRRGGBB) of the scene's elements.
COLOURS = {
    "hardpoint": 0xF2B705,
    "bushing": 0xF57C00,
    "ball_joint": 0xC62828,
    "closure": 0x6A1B9A,
    "spring": 0xB71C1C,
    "steer_axis": 0x7B1FA2,
    "spin_axis": 0x00838F,
    "ground": 0xC9C9C2,
}


class _TextTexture(mg.Texture):
    """meshcat's ``_text`` texture (text drawn on a 256 x 256 canvas by the viewer's JS),
    which meshcat-python 0.3.2 does not wrap."""

    def __init__(self, text: str, font_size: int = 110, font_face: str = "sans-serif"):
        super().__init__()
        self.text, self.font_size, self.font_face = text, font_size, font_face

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "_text",
            "text": self.text,
            "font_size": self.font_size,
            "font_face": self.font_face,
        }


class _Plane(mg.Geometry):
    """three.js PlaneGeometry (in its local x-y plane, normal +z)."""

    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
            "widthSegments": 1,
            "heightSegments": 1,
        }


def _rgb(rgba) -> int:
    r, g, b = (min(max(int(round(float(c) * 255)), 0), 255) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def lambert(colour: int, opacity: float = 1.0) -> mg.MeshLambertMaterial:
    """The scene's solid material: ``colour`` 0xRRGGBB, ``opacity`` 0..1."""
    return mg.MeshLambertMaterial(color=colour, opacity=float(opacity))


def _se3_matrix(xyz, rpy) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = pin.rpy.rpyToMatrix(*map(float, rpy))
    m[:3, 3] = np.asarray(xyz, float)
    return m


#: three.js cylinders run along their local y; URDF's along z: turn y onto z.
Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def visual_object(visual, *, opacity: float | None = None):
    """(geometry, material, transform in the link frame) of one URDF visual, as the scene
    draws it (cylinders turned from meshcat's y axis onto URDF's z axis); ``opacity`` (0..1)
    overrides the visual's (a ghost)."""
    t = _se3_matrix(visual.xyz, visual.rpy)
    if visual.kind == "cylinder":
        radius, length = visual.size
        geom = mg.Cylinder(float(length), float(radius))
        t = t @ Y_TO_Z
    elif visual.kind == "sphere":
        geom = mg.Sphere(float(visual.size[0]))
    elif visual.kind == "box":
        geom = mg.Box([float(s) for s in visual.size])
    else:  # pragma: no cover - the parser only produces the three kinds
        raise ViewerError(f"visual kind '{visual.kind}' cannot be drawn")
    alpha = visual.rgba[3] if opacity is None else opacity
    return geom, lambert(_rgb(visual.rgba), alpha), t


def hardpoint_sphere(*, opacity: float = 1.0) -> tuple[mg.Sphere, mg.MeshLambertMaterial]:
    """The sphere and material of a hardpoint (``opacity`` < 1: translucent)."""
    return mg.Sphere(HARDPOINT_RADIUS), lambert(COLOURS["hardpoint"], opacity)


def helix() -> mg.Line:
    """Unit-length coil along local z from 0 to 1 (scaled along z to the seat distance)."""
    n = _HELIX_TURNS * _HELIX_POINTS_PER_TURN + 1
    s = np.linspace(0.0, 1.0, n)
    phi = 2.0 * np.pi * _HELIX_TURNS * s
    pts = np.stack([_HELIX_RADIUS * np.cos(phi), _HELIX_RADIUS * np.sin(phi), s])
    return mg.Line(
        mg.PointsGeometry(pts.astype(np.float32)),
        mg.LineBasicMaterial(color=COLOURS["spring"]),
    )


def unit_segment(colour: int) -> mg.Line:
    """A unit line along local z from 0 to 1 (scaled along z to a segment's length)."""
    pts = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]], dtype=np.float32)
    return mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=colour))


def label(text: str, *, font_size: int = 110) -> mg.Mesh:
    """``text`` on a square plane of side 0.13 m (meshcat's ``_text`` texture: a 256 x 256
    pixel canvas, ``font_size`` in its pixels: about 450 / font_size characters fit)."""
    mat = mg.MeshBasicMaterial(
        map=_TextTexture(text, font_size=font_size),
        transparent=True,
        alphaTest=0.3,
        depthWrite=False,
    )
    return mg.Mesh(_Plane(_LABEL_SIZE, _LABEL_SIZE), mat)


def facing(direction: np.ndarray) -> np.ndarray:
    """Rotation whose z is ``direction`` and whose y is as close to world z as possible."""
    z = direction / np.linalg.norm(direction)
    y = np.array([0.0, 0.0, 1.0]) - z[2] * z
    y /= np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z])


def _rotation_z_to(u: np.ndarray) -> np.ndarray:
    """Smallest rotation taking +z onto the unit vector ``u``."""
    c = float(u[2])
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.array([-u[1], u[0], 0.0])  # z x u
    k = pin.skew(v)
    return np.eye(3) + k + k @ k / (1.0 + c)


def segment_transform(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Transform (4, 4) of a unit segment along local z placed from ``start`` to ``end``
    [m] (local z scaled by the length; local x and y unscaled)."""
    d = end - start
    length = float(np.linalg.norm(d))
    m = np.eye(4)
    if length > 0.0:
        m[:3, :3] = _rotation_z_to(d / length) @ np.diag([1.0, 1.0, length])
    else:
        m[:3, :3] = np.diag([1.0, 1.0, 0.0])
    m[:3, 3] = start
    return m


def translation(p: np.ndarray) -> np.ndarray:
    """The transform (4, 4) translating by ``p`` [m]."""
    m = np.eye(4)
    m[:3, 3] = p
    return m
