"""Browser viewer: a meshcat scene of a suspension, animated over a wheel-travel sweep.

The scene is built from the description itself (the links' URDF visuals, the hardpoints, the
bushings, the ball joints and closures, the spring, the steer and spin axes and the ground) and
driven by the configurations of a :class:`~macpherson.solve.sweep.SweepResult`: one animation frame
per travel position, frame ``i`` showing position ``i``. Three ways to look at it:

* :func:`export_html` writes one self-contained HTML file (meshcat's JavaScript bundle and every
  drawing command inside it; no network) that replays the sweep offline;
* :func:`serve` runs meshcat's server on 127.0.0.1 until Ctrl-C (:class:`LiveViewer` is the
  same thing as a context manager, for scripts and tests);
* :func:`build_scene`, :func:`display` and :func:`animate_sweep` drive any
  ``meshcat.Visualizer`` yourself, in the style of Pinocchio's visualizers.

Every node lives under ``suspension/`` of the visualizer it is drawn into (meshcat's default
root is ``/meshcat``), see :func:`node_paths`::

    suspension/links/<link>            link frame        (children <i>: its visuals)
    suspension/hardpoints/<name>       hardpoint         (translation only; child label)
    suspension/bushings/<name>         bushing frame A   (sleeve along its z axis)
    suspension/ball_joints/<name>      spherical tree joint (translation only)
    suspension/closures/<name>         ball closure, point on body A (translation only)
    suspension/springs/<name>          seat A, z towards seat B, z scaled by the seat distance
    suspension/steer_axis              lower point extended to the ground, z scaled by length
    suspension/spin_axis               wheel centre - 0.15 m along the spin axis, length 0.4 m
    suspension/ground                  contact patch (translation only)
    suspension/ghosts/<name>           tolerance-envelope wheel (wheel link frame)

Vehicle axes: x rearward, y outboard, z up; meshcat is z-up too, so no change of axes.
"""

from __future__ import annotations

import base64
import contextlib
import html
import io
import json
import math
import os
import re
import select
import signal
import subprocess
import sys
import threading
import time
import webbrowser
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
import zmq
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk

from macpherson import conventions as cv
from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.exceptions import OutputPathError, ViewerError
from macpherson.model.model import Attachment, SuspensionModel
from macpherson.output.io import write_text_atomic
from macpherson.solve.sweep import SweepResult

__all__ = [
    "ROOT",
    "LOOPBACK",
    "GhostInput",
    "SceneRecorder",
    "LiveViewer",
    "node_paths",
    "build_scene",
    "frame_transforms",
    "sweep_transforms",
    "ghost_transforms",
    "display",
    "animate_sweep",
    "show_sweep",
    "static_html",
    "export_html",
    "serve",
]

#: Root of every node drawn, relative to the visualizer's own path.
ROOT = "suspension"
#: The only address the live server listens on.
LOOPBACK = "127.0.0.1"
#: Host names the live server answers to (with its own port), in ``Host`` and ``Origin``.
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
#: Signals that stop :func:`serve` as Ctrl-C does (the server ended, then return).
STOP_SIGNALS = ("SIGTERM", "SIGHUP")
#: Seconds between two looks of the server subprocess at its parent.
_WATCHDOG_PERIOD = 0.25

#: A ghost (tolerance-envelope) configuration set: a sweep or an (n, nq) array of
#: configurations of the nominal model, or either of them paired with the model they belong to
#: (needed when that model differs in structure, e.g. has parameter joints).
GhostInput = SweepResult | np.ndarray | tuple[SuspensionModel, SweepResult | np.ndarray]

_STEER_EXT_UP = 0.10  # [m] steer axis drawn past the upper point
_SPIN_BEFORE, _SPIN_LENGTH = 0.15, 0.40  # [m] spin axis: from 0.15 m inboard, 0.4 m long
_HARDPOINT_RADIUS = 0.009
_BUSHING_RADIUS, _BUSHING_LENGTH = 0.026, 0.055
_JOINT_RADIUS = 0.02
_GROUND_SIZE, _GROUND_THICKNESS = 1.2, 0.004
_HELIX_TURNS, _HELIX_RADIUS, _HELIX_POINTS_PER_TURN = 7, 0.055, 32
_LABEL_SIZE = 0.13  # [m] side of a label's square plane
_VIEW_OFFSET = np.array([-0.95, -0.6, 0.38])  # camera from the scene centre: front, inboard, up
_BACKGROUND = [0.95, 0.95, 0.96]  # uniform, light: blank frames are easy to recognise

_COLOURS = {
    "hardpoint": 0xF2B705,
    "bushing": 0xF57C00,
    "ball_joint": 0xC62828,
    "closure": 0x6A1B9A,
    "spring": 0xB71C1C,
    "steer_axis": 0x7B1FA2,
    "spin_axis": 0x00838F,
    "ground": 0xC9C9C2,
}
_GHOST_COLOURS = (0xE53935, 0x1E88E5, 0x43A047, 0xFB8C00, 0x8E24AA, 0x00897B)
#: Characteristics shown in the static HTML's overlay, in that order.
_OVERLAY = names(view="viewer")  # the registry's viewer overlay


# ----------------------------------------------------------------------------- geometry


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


def _lambert(colour: int, opacity: float = 1.0) -> mg.MeshLambertMaterial:
    return mg.MeshLambertMaterial(color=colour, opacity=float(opacity))


def _se3_matrix(xyz, rpy) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = pin.rpy.rpyToMatrix(*map(float, rpy))
    m[:3, 3] = np.asarray(xyz, float)
    return m


#: three.js cylinders run along their local y; URDF's along z: turn y onto z.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def _visual_object(visual):
    """(geometry, material, transform in the link frame) of one URDF visual."""
    t = _se3_matrix(visual.xyz, visual.rpy)
    if visual.kind == "cylinder":
        radius, length = visual.size
        geom = mg.Cylinder(float(length), float(radius))
        t = t @ _Y_TO_Z
    elif visual.kind == "sphere":
        geom = mg.Sphere(float(visual.size[0]))
    elif visual.kind == "box":
        geom = mg.Box([float(s) for s in visual.size])
    else:  # pragma: no cover - the parser only produces the three kinds
        raise ViewerError(f"visual kind '{visual.kind}' cannot be drawn")
    return geom, _lambert(_rgb(visual.rgba), visual.rgba[3]), t


def _helix() -> mg.Line:
    """Unit-length coil along local z from 0 to 1 (scaled along z to the seat distance)."""
    n = _HELIX_TURNS * _HELIX_POINTS_PER_TURN + 1
    s = np.linspace(0.0, 1.0, n)
    phi = 2.0 * np.pi * _HELIX_TURNS * s
    pts = np.stack([_HELIX_RADIUS * np.cos(phi), _HELIX_RADIUS * np.sin(phi), s])
    return mg.Line(
        mg.PointsGeometry(pts.astype(np.float32)),
        mg.LineBasicMaterial(color=_COLOURS["spring"]),
    )


def _unit_segment(colour: int) -> mg.Line:
    pts = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]], dtype=np.float32)
    return mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=colour))


def _label(text: str) -> mg.Mesh:
    mat = mg.MeshBasicMaterial(
        map=_TextTexture(text), transparent=True, alphaTest=0.3, depthWrite=False
    )
    return mg.Mesh(_Plane(_LABEL_SIZE, _LABEL_SIZE), mat)


def _facing(direction: np.ndarray) -> np.ndarray:
    """Rotation whose z is ``direction`` and whose y is as close to world z as possible."""
    z = direction / np.linalg.norm(direction)
    y = np.array([0.0, 0.0, 1.0]) - z[2] * z
    y /= np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z])


def _safe(name: str) -> str:
    """A meshcat path element ('/' separates elements)."""
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", str(name)) or "_"


# ----------------------------------------------------------------------------- nodes


def _node(*parts: str) -> str:
    return "/".join((ROOT, *parts))


@dataclass(frozen=True)
class _Elements:
    """What is drawn and where it is attached, in the order of :func:`node_paths`."""

    links: tuple[tuple[str, Attachment], ...]
    hardpoints: tuple[tuple[str, Attachment], ...]
    bushings: tuple[tuple[str, Attachment], ...]
    ball_joints: tuple[tuple[str, Attachment], ...]
    closures: tuple[tuple[str, Attachment], ...]
    springs: tuple[tuple[str, Attachment, Attachment], ...]


def _elements(model: SuspensionModel) -> _Elements:
    spec = model.spec
    links = tuple((lk.name, model.attachment(lk.name)) for lk in spec.links)
    hps = tuple((h.name, model.attachment(h.link, h.xyz)) for h in spec.hardpoints)
    bushings = []
    for b in spec.bushings:
        fa = spec.frame(b.frame_a)
        bushings.append((b.name, model.attachment(fa.link, fa.xyz, fa.rpy)))
    balls = tuple(
        (j.name, model.attachment(j.parent, j.xyz, j.rpy))
        for j in spec.joints
        if j.type == "spherical"
    )
    closures = tuple((c.name, c.a) for c in model.closures)
    springs = tuple((s.name, s.a, s.b) for s in model.springs)
    return _Elements(links, hps, tuple(bushings), balls, closures, springs)


def node_paths(model: SuspensionModel, ghosts=()) -> list[str]:
    """Paths of the nodes whose transforms :func:`frame_transforms` gives (relative to the
    visualizer, e.g. ``"suspension/links/knuckle"``), in drawing order.

    Args:
        model: The suspension.
        ghosts: Names of ghost wheels (their nodes are added at the end).
    """
    e = _elements(model)
    out = [_node("links", _safe(n)) for n, _ in e.links]
    out += [_node("hardpoints", _safe(n)) for n, _ in e.hardpoints]
    out += [_node("bushings", _safe(n)) for n, _ in e.bushings]
    out += [_node("ball_joints", _safe(n)) for n, _ in e.ball_joints]
    out += [_node("closures", _safe(n)) for n, _ in e.closures]
    out += [_node("springs", _safe(n)) for n, _, _ in e.springs]
    out += [_node("steer_axis"), _node("spin_axis"), _node("ground")]
    out += [_node("ghosts", _safe(g)) for g in ghosts]
    return out


# ----------------------------------------------------------------------------- transforms


def _rotation_z_to(u: np.ndarray) -> np.ndarray:
    """Smallest rotation taking +z onto the unit vector ``u``."""
    c = float(u[2])
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.array([-u[1], u[0], 0.0])  # z x u
    k = pin.skew(v)
    return np.eye(3) + k + k @ k / (1.0 + c)


def _segment(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Transform of a unit segment along local z placed from ``start`` to ``end`` (local z
    scaled by the length)."""
    d = end - start
    length = float(np.linalg.norm(d))
    m = np.eye(4)
    if length > 0.0:
        m[:3, :3] = _rotation_z_to(d / length) @ np.diag([1.0, 1.0, length])
    else:
        m[:3, :3] = np.diag([1.0, 1.0, 0.0])
    m[:3, 3] = start
    return m


def _translation(p: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


def _pin_data(model: SuspensionModel, data):
    data = getattr(data, "data", data)  # a SuspensionData holds its pin.Data
    return model.model.createData() if data is None else data


def frame_transforms(model: SuspensionModel, data, q: np.ndarray) -> dict[str, np.ndarray]:
    """World transform (4 x 4) of every node of :func:`node_paths` at configuration ``q``.

    Runs ``pin.forwardKinematics``; a link node is ``data.oMi[joint] * link_frame``; hardpoints,
    ball joints, closures and the ground carry a translation only; the spring and axis nodes
    carry a rotation taking local z onto their direction, times a scale of local z by their
    length (so ``np.linalg.norm(T[:3, 2])`` is the seat-to-seat distance of a spring).

    Args:
        model: The suspension.
        data: ``pin.Data`` of ``model.model`` (or a :class:`~macpherson.model.model.SuspensionData`,
            or ``None`` for a fresh one); overwritten.
        q: Configuration (nq,).
    """
    q = np.asarray(q, float)
    if q.shape != (model.model.nq,):
        raise ViewerError(f"q has shape {q.shape}, the model needs ({model.model.nq},)")
    data = _pin_data(model, data)
    pin.forwardKinematics(model.model, data, q)
    omi = data.oMi

    def world(a: Attachment) -> pin.SE3:
        return omi[a.joint] * a.placement

    def point(a: Attachment) -> np.ndarray:
        return omi[a.joint].act(a.placement.translation)

    e = _elements(model)
    out: dict[str, np.ndarray] = {}
    for n, a in e.links:
        out[_node("links", _safe(n))] = world(a).homogeneous
    for n, a in e.hardpoints:
        out[_node("hardpoints", _safe(n))] = _translation(point(a))
    for n, a in e.bushings:
        out[_node("bushings", _safe(n))] = world(a).homogeneous
    for n, a in e.ball_joints:
        out[_node("ball_joints", _safe(n))] = _translation(point(a))
    for n, a in e.closures:
        out[_node("closures", _safe(n))] = _translation(point(a))
    for n, a, b in e.springs:
        out[_node("springs", _safe(n))] = _segment(point(a), point(b))

    centre = point(model.wheel_centre)
    spin = omi[model.wheel_centre.joint].rotation @ model.spin_axis
    contact = cv.contact_point(centre, spin, model.tyre_radius)
    if model.steer_mode == "fixed":
        lower, upper = point(model.steer_lower), point(model.steer_upper)
        k = upper - lower
        u = k / np.linalg.norm(k)
        below = (lower[2] - contact[2]) / u[2] if u[2] > 1e-6 else 0.1  # down to the ground
        out[_node("steer_axis")] = _segment(lower - below * u, upper + _STEER_EXT_UP * u)
    else:  # no axis fixed in a body to draw (instantaneous, or no steering)
        out[_node("steer_axis")] = _segment(contact, contact)
    start = centre - _SPIN_BEFORE * spin
    out[_node("spin_axis")] = _segment(start, start + _SPIN_LENGTH * spin)
    out[_node("ground")] = _translation(contact)
    return out


def _wheel_placement(model: SuspensionModel, data, q: np.ndarray) -> pin.SE3:
    pin.forwardKinematics(model.model, data, np.asarray(q, float))
    j, m = model.link_frames[model.spec.wheel.link]
    return data.oMi[j] * m


def ghost_transforms(
    model: SuspensionModel,
    result: SweepResult,
    ghosts: Mapping[str, GhostInput],
    *,
    scale: float = 1.0,
) -> dict[str, np.ndarray]:
    """Transforms (n, 4, 4) of the ghost wheels over the sweep: node
    ``suspension/ghosts/<name>`` is the wheel link frame of that ghost at position ``i``.

    Args:
        model: The nominal suspension.
        result: The nominal sweep.
        ghosts: Name -> configurations (:data:`GhostInput`), one per travel position.
        scale: Magnification of each ghost's deviation from the nominal wheel (the relative
            placement ``M`` becomes ``exp(scale * log(M))``); 1 draws it true to size.

    Raises:
        ViewerError: a ghost on another travel grid, of the wrong shape, or a bad ``scale``.
    """
    scale = float(scale)
    if not (math.isfinite(scale) and scale > 0):
        raise ViewerError(f"ghost scale = {scale} must be a positive number")
    data = model.model.createData()
    nominal = [_wheel_placement(model, data, q) for q in result.q]
    out = {}
    for name, gm, qs in _ghost_sets(model, result, ghosts):
        gd = gm.model.createData()
        mats = []
        for nom, q in zip(nominal, qs, strict=True):
            g = _wheel_placement(gm, gd, q)
            if scale != 1.0:
                g = nom * pin.exp6(scale * pin.log6(nom.actInv(g)))
            mats.append(g.homogeneous)
        out[_node("ghosts", _safe(name))] = np.stack(mats)
    return out


# ----------------------------------------------------------------------------- scene


def _camera(vis, centre: np.ndarray) -> None:
    """Frame the scene: meshcat's orbit camera turns about the world origin, so the
    suspension's root node is shifted by ``-centre``; the camera sits at :data:`_VIEW_OFFSET`."""
    vis[ROOT].set_transform(_translation(-centre))
    x, y, z = _VIEW_OFFSET  # the camera sits in a y-up frame: world (x, y, z) -> (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])


def build_scene(vis: meshcat.Visualizer, model: SuspensionModel, *, labels: bool = True) -> None:
    """Draw the suspension's geometry into ``vis`` at the design configuration.

    Links get their URDF visuals (cylinders turned from meshcat's y axis to URDF's z axis);
    hardpoints small yellow spheres with a text label each; bushings orange sleeves along their
    z axis; ball joints red and closures purple spheres; the spring a coil; the steer axis
    (purple) and the spin axis (teal) lines; the ground a thin grey slab under the contact
    patch. meshcat's grid and axes are hidden, the background is a light uniform grey and the
    camera looks at the suspension from the front, inboard and above.

    Args:
        vis: Any meshcat visualizer (live, or a :class:`SceneRecorder` window).
        model: The suspension.
        labels: Draw the hardpoint names.
    """
    e = _elements(model)
    root = vis[ROOT]
    for name, _ in e.links:
        link = root["links"][_safe(name)]
        for i, visual in enumerate(model.spec.link(name).visuals):
            geom, mat, t = _visual_object(visual)
            link[str(i)].set_object(geom, mat)
            link[str(i)].set_transform(t)
    face = _facing(_VIEW_OFFSET)
    label_t = np.eye(4)
    label_t[:3, :3] = face
    label_t[:3, 3] = [0.0, 0.0, 0.035]
    for name, _ in e.hardpoints:
        hp = root["hardpoints"][_safe(name)]
        hp["point"].set_object(mg.Sphere(_HARDPOINT_RADIUS), _lambert(_COLOURS["hardpoint"]))
        if labels:
            hp["label"].set_object(_label(name))
            hp["label"].set_transform(label_t)
    for name, _ in e.bushings:
        b = root["bushings"][_safe(name)]["sleeve"]
        b.set_object(mg.Cylinder(_BUSHING_LENGTH, _BUSHING_RADIUS), _lambert(_COLOURS["bushing"]))
        b.set_transform(_Y_TO_Z)
    for name, _ in e.ball_joints:
        root["ball_joints"][_safe(name)].set_object(
            mg.Sphere(_JOINT_RADIUS), _lambert(_COLOURS["ball_joint"])
        )
    for name, _ in e.closures:
        root["closures"][_safe(name)].set_object(
            mg.Sphere(_JOINT_RADIUS), _lambert(_COLOURS["closure"])
        )
    for name, _, _ in e.springs:
        root["springs"][_safe(name)].set_object(_helix())
    root["steer_axis"].set_object(_unit_segment(_COLOURS["steer_axis"]))
    root["spin_axis"].set_object(_unit_segment(_COLOURS["spin_axis"]))
    slab = root["ground"]["slab"]
    slab.set_object(
        mg.Box([_GROUND_SIZE, _GROUND_SIZE, _GROUND_THICKNESS]), _lambert(_COLOURS["ground"])
    )
    slab.set_transform(_translation(np.array([0.0, 0.0, -_GROUND_THICKNESS / 2])))

    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", _BACKGROUND)
    vis["/Background"].set_property("bottom_color", _BACKGROUND)
    t0 = frame_transforms(model, None, model.q0)
    pts = [t[:3, 3] for p, t in t0.items() if "/hardpoints/" in p] or [t0[_node("ground")][:3, 3]]
    centre = np.mean(pts, axis=0)
    centre[2] = 0.5 * (centre[2] + t0[_node("ground")][2, 3])  # include the ground
    _camera(vis, centre)
    display(vis, model, model.q0)


def _tyre_cage(model: SuspensionModel) -> np.ndarray:
    """Line segments (3, 2k) of a tyre outline in the wheel link frame: both sidewall circles
    of the tyre radius and the tread lines joining them."""
    _, m = model.link_frames[model.spec.wheel.link]
    spin = m.rotation.T @ model.spin_axis  # in the wheel link frame; centre = its origin
    width = 0.2
    for v in model.spec.link(model.spec.wheel.link).visuals:
        if v.kind == "cylinder":
            width = float(v.size[1])
            break
    a = np.cross(spin, [0.0, 0.0, 1.0] if abs(spin[2]) < 0.9 else [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(spin, a)
    phi = np.linspace(0.0, 2.0 * np.pi, 49)
    ring = model.tyre_radius * (np.outer(np.cos(phi), a) + np.outer(np.sin(phi), b))
    segs = []
    for side in (-0.5, 0.5):
        pts = ring + side * width * spin
        segs += [pts[:-1], pts[1:]]
    starts = np.concatenate([segs[0], segs[2], ring[:-1:4] - 0.5 * width * spin])
    ends = np.concatenate([segs[1], segs[3], ring[:-1:4] + 0.5 * width * spin])
    return np.stack([starts, ends], axis=1).reshape(-1, 3).T


def _build_ghosts(vis, model: SuspensionModel, names: list[str]) -> None:
    cage = mg.PointsGeometry(_tyre_cage(model).astype(np.float32))
    opacity = float(np.clip(3.0 / max(len(names), 1), 0.15, 0.9))
    for k, name in enumerate(names):
        colour = _GHOST_COLOURS[k % len(_GHOST_COLOURS)]
        mat = mg.LineBasicMaterial(color=colour, opacity=opacity, transparent=True)
        vis[ROOT]["ghosts"][_safe(name)].set_object(mg.LineSegments(cage, mat))


def display(vis: meshcat.Visualizer, model: SuspensionModel, q: np.ndarray, data=None) -> None:
    """Place every node at configuration ``q`` (after :func:`build_scene`).

    Args:
        vis: The visualizer the scene was built in.
        model: The suspension.
        q: Configuration (nq,).
        data: Optional ``pin.Data`` workspace.
    """
    for path, t in frame_transforms(model, data, q).items():
        vis[path].set_transform(t)


# ----------------------------------------------------------------------------- animation


def _check_fps(fps: float) -> float:
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise ViewerError(f"fps = {fps} must be a positive number of frames per second")
    return fps


def _check_result(model: SuspensionModel, result: SweepResult) -> int:
    q = np.asarray(result.q)
    n = int(np.asarray(result.travel).size)
    if n == 0 or q.ndim != 2 or q.shape[0] == 0:
        raise ViewerError("the sweep has no travel positions: nothing to animate")
    if q.shape != (n, model.model.nq):
        raise ViewerError(
            f"the sweep's configurations have shape {q.shape}, expected ({n}, "
            f"{model.model.nq}) for {n} positions of this model ({model.mode} mode)"
        )
    return n


def _ghost_sets(
    model: SuspensionModel, result: SweepResult, ghosts: Mapping[str, GhostInput] | None
) -> list[tuple[str, SuspensionModel, np.ndarray]]:
    """Validated (name, model, q (n, nq)) of each ghost."""
    out = []
    n = result.travel.size
    used: set[str] = set()
    for name, g in (ghosts or {}).items():
        gm, g = g if isinstance(g, tuple) else (model, g)
        if isinstance(g, SweepResult):
            if g.travel.shape != result.travel.shape or not np.allclose(
                g.travel, result.travel, rtol=0.0, atol=1e-9
            ):
                raise ViewerError(
                    f"ghost '{name}': its sweep has other travel positions than the nominal "
                    f"one ({g.travel.size} vs {n}); sweep it over the same grid"
                )
            q = np.asarray(g.q, float)
        else:
            q = np.asarray(g, float)
        if q.shape != (n, gm.model.nq):
            raise ViewerError(
                f"ghost '{name}': configurations of shape {q.shape}, expected ({n}, "
                f"{gm.model.nq}) (one per travel position of the nominal sweep)"
            )
        if _safe(name) in used:
            raise ViewerError(f"ghost '{name}': two ghosts have the same name")
        used.add(_safe(name))
        out.append((str(name), gm, q))
    return out


def _decompose(m: np.ndarray) -> tuple[list, list, list]:
    """Position, quaternion (x, y, z, w) and scale of ``m = T R S``."""
    scale = np.linalg.norm(m[:3, :3], axis=0)
    r = m[:3, :3] / np.where(scale > 0, scale, 1.0)
    quat = pin.Quaternion(r).normalized()
    return m[:3, 3].tolist(), [quat.x, quat.y, quat.z, quat.w], scale.tolist()


def sweep_transforms(model: SuspensionModel, result: SweepResult) -> dict[str, np.ndarray]:
    """:func:`frame_transforms` over a sweep: node path -> (n, 4, 4), row ``i`` at
    ``result.q[i]``."""
    data = model.model.createData()
    frames = [frame_transforms(model, data, q) for q in result.q]
    return {p: np.stack([f[p] for f in frames]) for p in frames[0]}


def animate_sweep(
    vis: meshcat.Visualizer,
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
) -> Animation:
    """Animate the scene of :func:`build_scene` over a sweep: frame ``i`` is travel position
    ``i`` (time ``i / fps``), for every node that moves.

    Each moving node gets a position and a quaternion track (and a scale track where its length
    changes: spring, axes); nodes that do not move are only placed. The animation is loaded
    paused (``vis.set_animation(anim, play=False)``) and the scene shows frame 0.

    Args:
        vis: The visualizer.
        model: The suspension the sweep was made with.
        result: The sweep.
        fps: Frames (travel positions) per second of playback.
        ghosts: Tolerance envelope: name -> configurations (:data:`GhostInput`: e.g. the sweeps
            of the +-3 sigma variants, or of Monte Carlo samples, over the same travel grid),
            each drawn as a coloured, semi-transparent tyre outline moving with the wheel.
        ghost_scale: Magnification of the ghosts' deviations from the nominal wheel (see
            :func:`ghost_transforms`); 1 is true to size.

    Returns:
        The meshcat animation that was sent.

    Raises:
        ViewerError: an empty sweep, a sweep of another model, a ghost on another travel grid or
            of the wrong size, a bad ``fps``.
    """
    fps = _check_fps(fps)
    _check_result(model, result)
    moving = sweep_transforms(model, result)
    if ghosts:
        ghost_mats = ghost_transforms(model, result, ghosts, scale=ghost_scale)
        _build_ghosts(vis, model, list(ghosts))
        moving.update(ghost_mats)
    anim = Animation(default_framerate=fps)
    for path, mats in moving.items():
        vis[path].set_transform(mats[0])
        if np.allclose(mats, mats[0], rtol=0.0, atol=1e-12):
            continue  # fixed to the chassis
        decomposed = [_decompose(m) for m in mats]
        scaled = any(not np.allclose(s, 1.0, rtol=0.0, atol=1e-12) for _, _, s in decomposed)
        prev = None
        for i, (pos, quat, scale) in enumerate(decomposed):
            if prev is not None and np.dot(prev, quat) < 0.0:
                quat = [-c for c in quat]  # keep the sign continuous for interpolation
            prev = quat
            frame = anim.at_frame(vis, i)[path]
            frame.set_property("position", "vector3", pos)
            frame.set_property("quaternion", "quaternion", quat)
            if scaled:
                frame.set_property("scale", "vector3", scale)
    vis.set_animation(anim, play=False)
    return anim


def show_sweep(
    vis: meshcat.Visualizer,
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    labels: bool = True,
) -> Animation:
    """:func:`build_scene` then :func:`animate_sweep` (arguments as there)."""
    fps = _check_fps(fps)
    _check_result(model, result)
    ghost_transforms(model, result, ghosts or {}, scale=ghost_scale)  # fail before drawing
    build_scene(vis, model, labels=labels)
    return animate_sweep(vis, model, result, fps=fps, ghosts=ghosts, ghost_scale=ghost_scale)


# ----------------------------------------------------------------------------- static HTML


class SceneRecorder:
    """A meshcat window that records the drawing commands instead of sending them.

    It keeps them as meshcat's server does (the last object, transform and properties of each
    path, and the last animation), so ``meshcat.Visualizer(window=SceneRecorder())`` builds a
    scene with no server; :meth:`commands` returns them packed (msgpack), in the order a
    viewer must replay them: the tree depth-first, then the animation.
    """

    def __init__(self):
        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.paths: list[str] = []  # every path that received an object, in order

    def send(self, command) -> None:
        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_animation":
            self.animation = packed
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
            self.paths.append(data["path"])
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "delete":  # pragma: no cover - not used by this module
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:  # pragma: no cover
            raise ViewerError(f"meshcat command '{kind}' cannot be recorded")

    def commands(self) -> list[bytes]:
        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def close(self) -> None:
        pass


def _meshcat_js() -> str:
    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:  # pragma: no cover - a broken meshcat install
        raise ViewerError(f"meshcat's viewer bundle {path} cannot be read: {exc}") from None


_HTML = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<meta name="generator" content="macpherson.viewer.viewer">
<title>{title}</title>
<style>
body {{ margin: 0; font-family: sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#sus-overlay {{ position: absolute; left: 8px; top: 8px; padding: 6px 10px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; font-size: 13px;
  color: #222; min-width: 300px; }}
#sus-overlay table {{ border-collapse: collapse; font-family: monospace; }}
#sus-overlay td {{ padding: 0 6px 0 0; }}
#sus-overlay td.v {{ text-align: right; }}
#sus-overlay input[type=range] {{ width: 100%; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="sus-overlay">
 <div><b>{title_html}</b></div>
 <div><button id="sus-play" type="button">play</button>
  frame <span id="sus-frame">1</span> / {n}</div>
 <input id="sus-slider" type="range" min="0" max="{last}" step="1" value="0">
 <table id="sus-values"></table>
 <div id="sus-legend">{legend}</div>
</div>
<script>
{meshcat_js}
</script>
<script type="application/json" id="sus-data">{data}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var data = JSON.parse(document.getElementById("sus-data").textContent);
  data.commands.forEach(function (b64) {{
    var s = atob(b64), bytes = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) bytes[i] = s.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }});
  var an = viewer.animator, fps = data.fps, n = data.n_frames;
  an.play(); an.pause();  // activate the actions, paused: seeking then works
  var slider = document.getElementById("sus-slider");
  var frameEl = document.getElementById("sus-frame");
  var table = document.getElementById("sus-values");
  var button = document.getElementById("sus-play");
  var rows = [["travel", "mm", data.travel_mm]].concat(data.values);
  rows.forEach(function (r) {{
    var tr = table.insertRow(); tr.insertCell().textContent = r[0];
    var v = tr.insertCell(); v.className = "v"; tr.insertCell().textContent = r[1];
  }});
  var shown = -1;
  function current() {{
    var t = an.actions.reduce(function (m, a) {{ return Math.max(m, a.time); }}, 0);
    return Math.min(n - 1, Math.max(0, Math.round(t * fps)));
  }}
  function show(i) {{
    if (i === shown) return;
    shown = i; slider.value = i; frameEl.textContent = i + 1;
    rows.forEach(function (r, k) {{
      table.rows[k].cells[1].textContent = r[2][i].toFixed(r[3] === undefined ? 2 : r[3]);
    }});
  }}
  function seek(i) {{
    i = Math.min(n - 1, Math.max(0, Math.round(i)));
    if (an.playing) an.pause();
    an.seek(i / fps); an.display_progress(i / fps); show(i);
  }}
  slider.addEventListener("input", function () {{ seek(Number(slider.value)); }});
  button.addEventListener("click", function () {{
    if (an.playing) {{ an.pause(); }} else {{ if (current() >= n - 1) seek(0); an.play(); }}
  }});
  (function loop() {{
    button.textContent = an.playing ? "pause" : "play";
    if (an.playing) show(current());
    requestAnimationFrame(loop);
  }})();
  seek(0);
  window.suspensionViewer = {{
    viewer: viewer, nFrames: n, fps: fps, travel_mm: data.travel_mm, seek: seek,
    frame: function () {{ return shown; }}, ready: true
  }};
}})();
</script>
</body>
</html>
"""


def _overlay_values(result: SweepResult) -> list:
    rows = []
    for name in _OVERLAY:
        if name in result.values:
            ch = CHARACTERISTICS[name]
            digits = 3 if ch.unit == "deg" else 1
            vals = np.asarray(result.values[name], float) * ch.factor
            rows.append([name, ch.unit, [round(float(v), 6) for v in vals], digits])
    return rows


def static_html(
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    title: str | None = None,
) -> str:
    """Self-contained HTML page replaying the sweep (see :func:`export_html`)."""
    rec = SceneRecorder()
    vis = meshcat.Visualizer(window=rec)
    show_sweep(vis, model, result, fps=fps, ghosts=ghosts, ghost_scale=ghost_scale)
    n = int(result.travel.size)
    title = title or (
        f"{model.spec.name}: {result.mode} sweep, {result.travel[0] * 1e3:+.0f} to "
        f"{result.travel[-1] * 1e3:+.0f} mm ({n} positions)"
    )
    data = {
        "n_frames": n,
        "fps": float(fps),
        "travel_mm": [round(float(t) * 1e3, 6) for t in result.travel],
        "values": _overlay_values(result),
        "commands": [base64.b64encode(c).decode("ascii") for c in rec.commands()],
    }
    legend = " ".join(
        f'<span style="color:#{_GHOST_COLOURS[k % len(_GHOST_COLOURS)]:06x}">&#9679;</span>'
        f" {html.escape(str(name))}"
        for k, name in enumerate(ghosts or {})
    )
    if legend and ghost_scale != 1.0:
        legend += f" (deviations &times;{ghost_scale:g})"
    # JSON inside a <script> element: no "</" may appear in it
    text = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    return _HTML.format(
        title=html.escape(title),
        title_html=html.escape(title),
        n=n,
        last=n - 1,
        legend=("ghosts: " + legend) if legend else "",
        meshcat_js=_meshcat_js(),
        data=text,
    )


def export_html(
    path: str | os.PathLike,
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    title: str | None = None,
) -> Path:
    """Write one HTML file that replays the sweep in a browser, offline.

    The file holds meshcat's JavaScript bundle and every drawing command (msgpack, base64) in
    the page itself, replayed synchronously in order when it loads; nothing is fetched. An
    overlay shows the travel and the toe, camber, caster, KPI, spring length and wheel load of
    the frame shown, with a slider and a play button. It is written whole or not at all.

    Args:
        path: Output file.
        model, result, fps, ghosts, ghost_scale: As :func:`animate_sweep`.
        title: Page title (default: model name, mode and travel range).

    Returns:
        The path written.

    Raises:
        ViewerError: bad arguments (see :func:`animate_sweep`), or the file cannot be written
            (a directory, a parent that is a file...).
    """
    path = Path(path)
    if path.is_dir():
        raise ViewerError(f"cannot write the viewer page to {path}: it is a directory")
    text = static_html(model, result, fps=fps, ghosts=ghosts, ghost_scale=ghost_scale, title=title)
    try:
        return write_text_atomic(path, text)
    except (OSError, OutputPathError) as exc:
        raise ViewerError(f"cannot write the viewer page to {path}: {exc}") from None


# ----------------------------------------------------------------------------- live server


def _allowed_hosts(port: int) -> frozenset[str]:
    """``Host`` header values of the server on ``port`` (lower case)."""
    return frozenset(f"{name}:{port}" for name in LOOPBACK_NAMES)


def _request_allowed(host: str | None, origin: str | None, port: int) -> bool:
    """A request addressed to the loopback server on ``port``: ``Host`` one of the loopback
    names with that port, and ``Origin``, if sent, ``http://`` and one of those too. Refuses
    DNS rebinding (a page of ``evil.example`` whose name now resolves to 127.0.0.1 sends
    ``Host: evil.example:PORT``) and other sites' pages opening the WebSocket."""
    allowed = _allowed_hosts(port)
    if host is None or host.strip().lower() not in allowed:
        return False
    if origin is None:
        return True
    scheme, sep, rest = origin.strip().lower().partition("://")
    return scheme == "http" and bool(sep) and rest.rstrip("/") in allowed


def _loopback_only(handler: type) -> type:
    """``handler`` refusing (403) requests not addressed to the loopback server."""
    import tornado.web

    class Handler(handler):
        def prepare(self):
            port = self.application.settings["loopback_port"]
            headers = self.request.headers
            if not _request_allowed(headers.get("Host"), headers.get("Origin"), port):
                raise tornado.web.HTTPError(403, "not a loopback request for port %s", port)
            return super().prepare()

        def check_origin(self, origin):  # WebSocket: prepare() has checked it
            return True

    Handler.__name__ = Handler.__qualname__ = f"Loopback{handler.__name__}"
    return Handler


def _watch_parent(parent: int) -> None:
    """Exit this process when ``parent`` is gone: its end of our stdin closed (it exited,
    was killed, or closed the pipe), or we were re-parented. Runs in a daemon thread."""
    while True:
        if os.getppid() != parent:
            os._exit(0)
        if os.name != "posix":  # select() takes sockets only: the parent id alone
            time.sleep(_WATCHDOG_PERIOD)
            continue
        ready, _, _ = select.select([0], [], [], _WATCHDOG_PERIOD)
        if ready and not os.read(0, 4096):
            os._exit(0)


def _bridge_main(argv: list[str] | None = None) -> None:
    """Entry point of the server subprocess: meshcat's ZMQ/websocket bridge, listening on
    127.0.0.1 only (meshcat's own ``main`` binds the web server to every interface) and
    answering only requests addressed to it by a loopback name (:func:`_request_allowed`).
    With ``--parent PID`` it exits as soon as that process is gone (:func:`_watch_parent`)."""
    import argparse

    import tornado.web
    from meshcat.servers import zmqserver

    p = argparse.ArgumentParser(prog="python -m macpherson.viewer.viewer")
    p.add_argument("--port", type=int, default=None)
    p.add_argument("--parent", type=int, default=None)
    args = p.parse_args(argv)
    if args.parent is not None:
        threading.Thread(target=_watch_parent, args=(args.parent,), daemon=True).start()

    class _LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            # meshcat's two routes, each behind the Host/Origin check
            app = tornado.web.Application(
                [
                    (
                        r"/static/(.*)",
                        _loopback_only(zmqserver.StaticFileHandlerNoCache),
                        {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                    ),
                    (r"/", _loopback_only(zmqserver.WebSocketHandler), {"bridge": self}),
                ],
                loopback_port=None,
            )
            listen = app.listen

            def listen_on_loopback(port, **kw):
                app.settings["loopback_port"] = port
                return listen(port, address=LOOPBACK, **kw)

            app.listen = listen_on_loopback
            return app

    # the ZMQ socket binds to host (127.0.0.1); the web server through make_app above
    bridge = _LoopbackBridge(host=LOOPBACK, port=args.port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def _read_line(proc: subprocess.Popen, deadline: float) -> str:
    line = b""
    while not line.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0 or proc.poll() is not None:
            break
        ready, _, _ = select.select([proc.stdout], [], [], min(left, 0.2))
        if ready:
            ch = os.read(proc.stdout.fileno(), 1)
            if not ch:
                break
            line += ch
    return line.decode("utf-8", "replace").strip()


class LiveViewer:
    """meshcat's server on 127.0.0.1 showing a sweep, as a context manager.

    Starts the server as a subprocess (``python -m macpherson.viewer.viewer``) in its own process
    group, connects a ``meshcat.Visualizer`` to it, draws the scene and loads the animation.
    :meth:`close` (or leaving the ``with`` block) ends the server's process group and waits
    for it. The server never outlives this process: it watches the pipe of its stdin, which
    closes when this process ends however it ends (even by SIGKILL), and its parent id.

    Attributes:
        url: The page to open, ``http://127.0.0.1:PORT/static/``.
        zmq_url: Where the server takes drawing commands, ``tcp://127.0.0.1:PORT``.
        vis: The connected visualizer.
        process: The server subprocess.
        animation: The animation sent.

    Args:
        model, result, fps, ghosts, ghost_scale: As :func:`animate_sweep`.
        port: Web port (default: the first free one from 7000).
        timeout: Seconds to wait for the server to start.

    Raises:
        ViewerError: bad arguments, or the server did not start (port in use...).
    """

    def __init__(
        self,
        model: SuspensionModel,
        result: SweepResult,
        *,
        port: int | None = None,
        fps: float = 30.0,
        ghosts: Mapping[str, GhostInput] | None = None,
        ghost_scale: float = 1.0,
        timeout: float = 30.0,
    ):
        fps = _check_fps(fps)
        _check_result(model, result)
        ghost_transforms(model, result, ghosts or {}, scale=ghost_scale)
        self.process: subprocess.Popen | None = None
        self.vis: meshcat.Visualizer | None = None
        args = [
            sys.executable,
            "-u",
            "-m",
            "macpherson.viewer.viewer",
            "--parent",
            str(os.getpid()),
        ]
        if port is not None:
            args += ["--port", str(int(port))]
        env = dict(os.environ)
        here = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH")) if p)
        self.process = subprocess.Popen(
            args,
            stdin=subprocess.PIPE,  # never written: it closes when we end (the watchdog)
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            start_new_session=True,  # Ctrl-C in a terminal reaches us, and we end it
        )
        try:
            deadline = time.monotonic() + timeout
            zmq_line = _read_line(self.process, deadline)
            web_line = _read_line(self.process, deadline)
            if not (zmq_line.startswith("zmq_url=") and web_line.startswith("web_url=")):
                err = ""
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.process.wait(timeout=5)  # it may be exiting: let it say why
                if self.process.poll() is not None:
                    err = self.process.stderr.read().decode("utf-8", "replace").strip()
                    err = err.splitlines()[-1] if err else ""
                raise ViewerError(
                    "the meshcat server did not start"
                    + (f" on {LOOPBACK}:{port}" if port is not None else "")
                    + (f": {err}" if err else f" within {timeout:g} s")
                )
            self.url = web_line.partition("=")[2]
            self.zmq_url = zmq_url = zmq_line.partition("=")[2]
            # the server's pipes must not fill up: drain them in the background
            for stream in (self.process.stdout, self.process.stderr):
                threading.Thread(target=_drain, args=(stream,), daemon=True).start()
            with contextlib.redirect_stdout(io.StringIO()):  # it prints the URL itself
                window = meshcat.visualizer.ViewerWindow(
                    zmq_url=zmq_url, start_server=False, server_args=[]
                )
            window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
            self.vis = meshcat.Visualizer(window=window)
            self.animation = show_sweep(
                self.vis, model, result, fps=fps, ghosts=ghosts, ghost_scale=ghost_scale
            )
        except BaseException:
            self.close()
            raise

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return self.process.pid

    def close(self) -> None:
        """End the server's process group (SIGTERM, then SIGKILL after 5 s) and wait for
        the server."""
        if self.vis is not None:
            try:
                self.vis.window.zmq_socket.close(linger=0)
            except Exception:  # pragma: no cover - already closed
                pass
            self.vis = None
        proc = self.process
        if proc is None:
            return
        if proc.poll() is None:
            _signal_group(proc, kill=False)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                _signal_group(proc, kill=True)
                proc.wait()
        _signal_group(proc, kill=True)  # anything the server itself left in its group
        if proc.stdin is not None:
            with contextlib.suppress(OSError):
                proc.stdin.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _signal_group(proc: subprocess.Popen, *, kill: bool) -> None:
    """SIGTERM (or SIGKILL) to the process group of ``proc`` (its own: ``start_new_session``);
    where there are no process groups (Windows), to ``proc`` alone while it runs."""
    if not hasattr(os, "killpg"):
        if proc.poll() is None and kill:
            proc.kill()
        elif proc.poll() is None:
            proc.terminate()
        return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL if kill else signal.SIGTERM)


class _Stopped(Exception):
    """A stop signal (:data:`STOP_SIGNALS`) reached :func:`serve`."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_stopped(signum: int, _frame) -> None:
    for name in STOP_SIGNALS:  # once: a second signal must not interrupt the shutdown
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    raise _Stopped(signum)


@contextlib.contextmanager
def _stop_signals():
    """While it lives, SIGTERM and SIGHUP raise :class:`_Stopped` (main thread only: a
    library caller in another thread keeps its own handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    try:
        for name in STOP_SIGNALS:
            if hasattr(signal, name):
                sig = getattr(signal, name)
                previous[sig] = signal.signal(sig, _raise_stopped)
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _drain(stream) -> None:
    try:
        while stream.read(65536):
            pass
    except (OSError, ValueError):  # pragma: no cover - closed under us
        pass


def serve(
    model: SuspensionModel,
    result: SweepResult,
    *,
    port: int | None = None,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    open_browser: bool = False,
    file=None,
) -> None:
    """Serve the animated sweep on http://127.0.0.1:PORT/static/ until Ctrl-C.

    Prints the URL, optionally opens it in the default browser, and on Ctrl-C, SIGTERM or
    SIGHUP (or if the server dies) ends the server process before returning: nothing is left
    running.

    Args:
        model, result, fps, ghosts, ghost_scale: As :func:`animate_sweep`.
        port: Web port (default: the first free one from 7000).
        open_browser: Open the page with :mod:`webbrowser`.
        file: Where to print (default ``sys.stdout``).

    Raises:
        ViewerError: bad arguments; the server did not start or stopped by itself.
    """
    out = sys.stdout if file is None else file
    viewer = None
    with _stop_signals():
        try:
            viewer = LiveViewer(
                model, result, port=port, fps=fps, ghosts=ghosts, ghost_scale=ghost_scale
            )
            print(f"macpherson view: serving {viewer.url}  (Ctrl-C to stop)", file=out, flush=True)
            print(
                "# the animation is loaded paused: Open Controls > Animations > default > play",
                file=out,
                flush=True,
            )
            if open_browser:
                webbrowser.open(viewer.url, new=2)
            while viewer.process.poll() is None:
                time.sleep(0.2)
            raise ViewerError(
                f"the meshcat server stopped (exit status {viewer.process.returncode})"
            )
        except KeyboardInterrupt:
            print("macpherson view: stopped", file=out, flush=True)
        except _Stopped as stop:
            print(f"macpherson view: stopped ({stop})", file=out, flush=True)
        finally:
            if viewer is not None:
                viewer.close()


if __name__ == "__main__":
    _bridge_main()
