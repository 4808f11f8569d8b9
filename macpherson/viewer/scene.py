"""What to draw of a suspension, and where: the meshcat scene of its description.

The scene is built from the description itself (the links' URDF visuals, the hardpoints, the
bushings, the ball joints and closures, the spring, the steer and spin axes and the ground).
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
    suspension/ghosts/<name>           tolerance-envelope wheel (wheel link frame; drawn by
                                       :mod:`macpherson.viewer.animation`)

The per-element drawing (what each kind of element looks like, :func:`draw_corner`, and where
it is, :func:`frame_transforms`) is kept together here, the shapes in
:mod:`macpherson.viewer.shapes`. ``suspension`` is the default root (:data:`ROOT`); an axle
draws each corner by the same two functions under its own root (``axle/left``,
``axle/right``: :mod:`macpherson.viewer.axle_scene`). Vehicle axes: x rearward, y outboard,
z up; meshcat is z-up too, so no change of axes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from macpherson import conventions as cv
from macpherson.exceptions import ViewerError
from macpherson.model.model import Attachment, SuspensionModel
from macpherson.viewer.shapes import (
    COLOURS,
    Y_TO_Z,
    facing,
    hardpoint_sphere,
    helix,
    label,
    lambert,
    segment_transform,
    translation,
    unit_segment,
    visual_object,
)

__all__ = [
    "ROOT",
    "BACKGROUND",
    "VIEW_OFFSET",
    "GROUND_SIZE",
    "GROUND_THICKNESS",
    "safe_name",
    "node_path",
    "node_paths",
    "frame_transforms",
    "draw_corner",
    "frame_view",
    "scene_centre",
    "build_scene",
    "display",
]

#: Root of every node drawn, relative to the visualizer's own path.
ROOT = "suspension"
#: Background colour of the scene (RGB in 0..1): uniform and light, so that blank frames are
#: easy to recognise.
BACKGROUND = [0.95, 0.95, 0.96]
#: Camera position from the scene centre [m]: front, inboard, up.
VIEW_OFFSET = np.array([-0.95, -0.6, 0.38])

_STEER_EXT_UP = 0.10  # [m] steer axis drawn past the upper point
_SPIN_BEFORE, _SPIN_LENGTH = 0.15, 0.40  # [m] spin axis: from 0.15 m inboard, 0.4 m long
_BUSHING_RADIUS, _BUSHING_LENGTH = 0.026, 0.055
_JOINT_RADIUS = 0.02
#: The ground slab under a contact patch: side and thickness [m].
GROUND_SIZE, GROUND_THICKNESS = 1.2, 0.004


def safe_name(name: str) -> str:
    """A meshcat path element made of ``name`` ('/' separates elements; every character other
    than letters, digits and ``_.+-`` becomes ``_``).

    Args:
        name: Any element name.

    Returns:
        The path element (never empty).
    """
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", str(name)) or "_"


# ----------------------------------------------------------------------------- nodes


def node_path(*parts: str, root: str = ROOT) -> str:
    """Path of a node relative to the visualizer, under ``root``.

    Args:
        *parts: Path elements (already made safe with :func:`safe_name`).
        root: The corner's root node (:data:`ROOT`; an axle draws each corner under its own,
            :mod:`macpherson.viewer.axle_scene`).

    Returns:
        E.g. ``node_path("links", "knuckle") == "suspension/links/knuckle"``.
    """
    return "/".join((root, *parts))


@dataclass(frozen=True)
class _Elements:
    """What is drawn and where it is attached, in the order of :func:`node_paths`."""

    links: tuple[tuple[str, Attachment], ...]
    hardpoints: tuple[tuple[str, Attachment], ...]
    bushings: tuple[tuple[str, Attachment], ...]
    ball_joints: tuple[tuple[str, Attachment], ...]
    closures: tuple[tuple[str, Attachment], ...]
    springs: tuple[tuple[str, Attachment, Attachment], ...]
    segments: tuple[tuple[str, str, Attachment, Attachment], ...] = ()  # (group, name, A, B)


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
    # the force elements and constraints say what they draw (macpherson.elements)
    prims = [p for kind in model.kernel.kinds.values() for p in kind.primitives()]
    closures = tuple((p.name, *p.attachments) for p in prims if p.shape == "sphere")
    springs = tuple((p.name, *p.attachments) for p in prims if p.shape == "coil")
    segments = tuple((p.group, p.name, *p.attachments) for p in prims if p.shape == "segment")
    return _Elements(links, hps, tuple(bushings), balls, closures, springs, segments)


def node_paths(model: SuspensionModel, ghosts=(), *, root: str = ROOT) -> list[str]:
    """Paths of the nodes whose transforms :func:`frame_transforms` gives (relative to the
    visualizer, e.g. ``"suspension/links/knuckle"``), in drawing order.

    Args:
        model: The suspension.
        ghosts: Names of ghost wheels (their nodes are added at the end).
        root: The corner's root node (as :func:`node_path`).
    """
    e = _elements(model)

    def at(*parts: str) -> str:
        return node_path(*parts, root=root)

    out = [at("links", safe_name(n)) for n, _ in e.links]
    out += [at("hardpoints", safe_name(n)) for n, _ in e.hardpoints]
    out += [at("bushings", safe_name(n)) for n, _ in e.bushings]
    out += [at("ball_joints", safe_name(n)) for n, _ in e.ball_joints]
    out += [at("closures", safe_name(n)) for n, _ in e.closures]
    out += [at("springs", safe_name(n)) for n, _, _ in e.springs]
    out += [at(g, safe_name(n)) for g, n, _, _ in e.segments]
    out += [at("steer_axis"), at("spin_axis"), at("ground")]
    out += [at("ghosts", safe_name(g)) for g in ghosts]
    return out


# ----------------------------------------------------------------------------- transforms


def _pin_data(model: SuspensionModel, data):
    data = getattr(data, "data", data)  # a SuspensionData holds its pin.Data
    return model.model.createData() if data is None else data


def frame_transforms(
    model: SuspensionModel, data, q: np.ndarray, *, root: str = ROOT
) -> dict[str, np.ndarray]:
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
        root: The corner's root node (as :func:`node_path`).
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

    def at(*parts: str) -> str:
        return node_path(*parts, root=root)

    e = _elements(model)
    out: dict[str, np.ndarray] = {}
    for n, a in e.links:
        out[at("links", safe_name(n))] = world(a).homogeneous
    for n, a in e.hardpoints:
        out[at("hardpoints", safe_name(n))] = translation(point(a))
    for n, a in e.bushings:
        out[at("bushings", safe_name(n))] = world(a).homogeneous
    for n, a in e.ball_joints:
        out[at("ball_joints", safe_name(n))] = translation(point(a))
    for n, a in e.closures:
        out[at("closures", safe_name(n))] = translation(point(a))
    for n, a, b in e.springs:
        out[at("springs", safe_name(n))] = segment_transform(point(a), point(b))
    for g, n, a, b in e.segments:
        out[at(g, safe_name(n))] = segment_transform(point(a), point(b))

    centre = point(model.wheel_centre)
    spin = omi[model.wheel_centre.joint].rotation @ model.spin_axis
    contact = cv.contact_point(centre, spin, model.tyre_radius)
    if model.steer_mode == "fixed":
        lower, upper = point(model.steer_lower), point(model.steer_upper)
        k = upper - lower
        u = k / np.linalg.norm(k)
        below = (lower[2] - contact[2]) / u[2] if u[2] > 1e-6 else 0.1  # down to the ground
        out[at("steer_axis")] = segment_transform(lower - below * u, upper + _STEER_EXT_UP * u)
    else:  # no axis fixed in a body to draw (instantaneous, or no steering)
        out[at("steer_axis")] = segment_transform(contact, contact)
    start = centre - _SPIN_BEFORE * spin
    out[at("spin_axis")] = segment_transform(start, start + _SPIN_LENGTH * spin)
    out[at("ground")] = translation(contact)
    return out


# ----------------------------------------------------------------------------- scene


def frame_view(
    vis: meshcat.Visualizer,
    centre: np.ndarray,
    *,
    root: str = ROOT,
    offset: np.ndarray = VIEW_OFFSET,
) -> None:
    """Frame the scene: meshcat's grid and axes hidden, the light uniform background, the
    scene's root node ``root`` shifted by ``-centre`` (meshcat's orbit camera turns about the
    world origin) and the camera at ``offset`` [m] from it (vehicle axes).

    Args:
        vis: The visualizer.
        centre: The point looked at [m] (vehicle axes).
        root: The node everything is drawn under.
        offset: Camera position from ``centre`` [m].
    """
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", BACKGROUND)
    vis["/Background"].set_property("bottom_color", BACKGROUND)
    vis[root].set_transform(translation(-np.asarray(centre, float)))
    x, y, z = offset  # the camera sits in a y-up frame: world (x, y, z) -> (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])


def draw_corner(
    vis: meshcat.Visualizer,
    model: SuspensionModel,
    *,
    root: str = ROOT,
    labels: bool = True,
    offset: np.ndarray = VIEW_OFFSET,
    ground: bool = True,
) -> None:
    """Draw one corner's geometry under node ``root`` (no placement: :func:`display` or an
    animation places the nodes).

    Every link is drawn from its own model's URDF visuals in its own link frame (a left
    corner built from a mirrored description has its own visuals, in its own frames: nothing
    is drawn through a reflection, so no face is turned inside out).

    Args:
        vis: The visualizer.
        model: The corner.
        root: Its root node (as :func:`node_path`).
        labels: Draw the hardpoint names.
        offset: Camera offset the labels face (as :func:`frame_view`).
        ground: Draw the ground slab under the contact patch (an axle draws one for both
            corners instead).
    """
    e = _elements(model)
    node = vis[root]
    for name, _ in e.links:
        link = node["links"][safe_name(name)]
        for i, visual in enumerate(model.spec.link(name).visuals):
            geom, mat, t = visual_object(visual)
            link[str(i)].set_object(geom, mat)
            link[str(i)].set_transform(t)
    label_t = np.eye(4)
    label_t[:3, :3] = facing(np.asarray(offset, float))
    label_t[:3, 3] = [0.0, 0.0, 0.035]
    for name, _ in e.hardpoints:
        hp = node["hardpoints"][safe_name(name)]
        hp["point"].set_object(*hardpoint_sphere())
        if labels:
            hp["label"].set_object(label(name))
            hp["label"].set_transform(label_t)
    for name, _ in e.bushings:
        b = node["bushings"][safe_name(name)]["sleeve"]
        b.set_object(mg.Cylinder(_BUSHING_LENGTH, _BUSHING_RADIUS), lambert(COLOURS["bushing"]))
        b.set_transform(Y_TO_Z)
    for name, _ in e.ball_joints:
        node["ball_joints"][safe_name(name)].set_object(
            mg.Sphere(_JOINT_RADIUS), lambert(COLOURS["ball_joint"])
        )
    for name, _ in e.closures:
        node["closures"][safe_name(name)].set_object(
            mg.Sphere(_JOINT_RADIUS), lambert(COLOURS["closure"])
        )
    for name, _, _ in e.springs:
        node["springs"][safe_name(name)].set_object(helix())
    for group, name, _, _ in e.segments:
        node[group][safe_name(name)].set_object(unit_segment(COLOURS["closure"]))
    node["steer_axis"].set_object(unit_segment(COLOURS["steer_axis"]))
    node["spin_axis"].set_object(unit_segment(COLOURS["spin_axis"]))
    if not ground:
        return
    slab = node["ground"]["slab"]
    slab.set_object(
        mg.Box([GROUND_SIZE, GROUND_SIZE, GROUND_THICKNESS]), lambert(COLOURS["ground"])
    )
    slab.set_transform(translation(np.array([0.0, 0.0, -GROUND_THICKNESS / 2])))


def scene_centre(transforms: dict[str, np.ndarray]) -> np.ndarray:
    """The point a scene is framed on [m]: the mean of the hardpoints, halfway down to the
    ground (of the nodes of one or more :func:`frame_transforms`)."""
    grounds = [t[:3, 3] for p, t in transforms.items() if p.endswith("/ground")]
    pts = [t[:3, 3] for p, t in transforms.items() if "/hardpoints/" in p] or grounds
    centre = np.mean(pts, axis=0)
    centre[2] = 0.5 * (centre[2] + float(np.mean(grounds, axis=0)[2]))  # include the ground
    return centre


def build_scene(vis: meshcat.Visualizer, model: SuspensionModel, *, labels: bool = True) -> None:
    """Draw the suspension's geometry into ``vis`` at the design configuration.

    Links get their URDF visuals (cylinders turned from meshcat's y axis to URDF's z axis);
    hardpoints small yellow spheres with a text label each; bushings orange sleeves along their
    z axis; ball joints red and closures purple spheres; the spring a coil; the steer axis
    (purple) and the spin axis (teal) lines; the ground a thin grey slab under the contact
    patch (:func:`draw_corner`). meshcat's grid and axes are hidden, the background is a light
    uniform grey and the camera looks at the suspension from the front, inboard and above
    (:func:`frame_view`).

    Args:
        vis: Any meshcat visualizer (live, or a :class:`SceneRecorder` window).
        model: The suspension.
        labels: Draw the hardpoint names.
    """
    draw_corner(vis, model, labels=labels)
    frame_view(vis, scene_centre(frame_transforms(model, None, model.q0)))
    display(vis, model, model.q0)


def display(
    vis: meshcat.Visualizer, model: SuspensionModel, q: np.ndarray, data=None, *, root: str = ROOT
) -> None:
    """Place every node at configuration ``q`` (after :func:`build_scene`).

    Args:
        vis: The visualizer the scene was built in.
        model: The suspension.
        q: Configuration (nq,).
        data: Optional ``pin.Data`` workspace.
        root: The corner's root node (as :func:`node_path`).
    """
    for path, t in frame_transforms(model, data, q, root=root).items():
        vis[path].set_transform(t)
