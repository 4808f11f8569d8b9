"""What to draw of an axle, and where: both corners, the body, the shared rack and the
anti-roll bar, animated over an axle event.

Each corner is drawn by the single-corner scene (:func:`~macpherson.viewer.scene.draw_corner`,
:func:`~macpherson.viewer.scene.frame_transforms`) under its own root, from its own model's
placements: the left corner is the model of the mirrored description, with its own links and
visuals in its own frames, so nothing is drawn through a reflection (no face turned inside
out) and every left node is where the left model puts it. The axle's own parts, in vehicle
axes (the body fixed, as the axle events solve it)::

    axle/left/...          the left corner's scene (nodes as macpherson.viewer.scene)
    axle/right/...         the right corner's
    axle/body              body/subframe reference: a translucent plate over both corners'
                           body-fixed hardpoints, and the vehicle centre line
    axle/ground            one ground slab for both wheels, through both contact patches
                           (the corners draw none): centred between them, its plane holding
                           the line through them (tilted in roll and opposite travel, as the
                           rig's pads)
    axle/rack              shared rack: the left tie rod's inner joint to the right one's
    axle/bar/tube          the bar's torsion tube, along its axis between the arms' planes
    axle/bar/arm_left      arm: circle centre on the axis -> arm end (and arm_right)
    axle/bar/link_left     drop link: arm end -> its lower end on the corner (and link_right)
    axle/bar/twist_<k>     the tube's twist: short fins on the tube at fractions k / 4 of its
                           length from the left end, each turned about the axis by the
                           rotation of the tube's cross-section there (linear between the
                           ends' rotations, which the arms fix: a fan in roll, aligned in
                           parallel travel)
    axle/loads/...         the load event's applied loads (macpherson.viewer.axle_loads)

Rods (rack, tube, arms, drop links) are unit cylinders along local z scaled to their length
(:func:`~macpherson.viewer.shapes.segment_transform`). The arm angle of each side is the
circle-sphere root of its drop link (:func:`~macpherson.elements.anti_roll_bar.arm_angle`) at
the link's lower end placed by that corner's configuration: the arms follow the solved link
ends.
"""

from __future__ import annotations

from collections.abc import Sequence

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation

from macpherson.axle.events import AxleEvent
from macpherson.axle.model import AxleModel
from macpherson.elements.anti_roll_bar import arm_angle
from macpherson.exceptions import ViewerError
from macpherson.model.model import SuspensionModel
from macpherson.viewer.animation import (
    animate_transforms,
    check_fps,
    configuration_transforms,
)
from macpherson.viewer.axle_loads import (
    draw_load_arrows,
    load_arrow_paths,
    load_arrow_transforms,
)
from macpherson.viewer.scene import (
    GROUND_SIZE,
    GROUND_THICKNESS,
    draw_corner,
    frame_transforms,
    frame_view,
    scene_centre,
)
from macpherson.viewer.shapes import COLOURS, Y_TO_Z, lambert, segment_transform, translation

__all__ = [
    "AXLE_ROOT",
    "AXLE_VIEW_OFFSET",
    "SIDES",
    "corner_root",
    "axle_node_paths",
    "rack_ends",
    "bar_points",
    "twist_fins",
    "ground_transform",
    "axle_transforms",
    "check_event",
    "event_transforms",
    "build_axle_scene",
    "show_axle_event",
]

#: Root of every node of an axle's scene.
AXLE_ROOT = "axle"
#: Camera position from the scene centre [m]: front, left, up (the whole axle in view).
AXLE_VIEW_OFFSET = np.array([-1.75, -0.8, 0.85])
#: The corners, in the order of :attr:`AxleModel.corners`.
SIDES = ("left", "right")

_RADIUS = {"rack": 0.012, "tube": 0.011, "arm": 0.009, "link": 0.006}  # [m]
_COLOURS = {
    "rack": 0x546E7A,
    "bar": 0x2E7D32,
    "link": 0x1565C0,
    "body": 0x90A4AE,
    "twist": 0xFFB300,
}
_BODY_THICKNESS, _BODY_OPACITY = 0.004, 0.25
#: Twist fins on the tube: count (at fractions 0, 1/4, ... 1 of its length) and length [m].
_N_FINS, _FIN_LENGTH, _FIN_RADIUS = 5, 0.045, 0.004
_BAR_NODES = ("tube", "arm_left", "arm_right", "link_left", "link_right") + tuple(
    f"twist_{k}" for k in range(_N_FINS)
)


def corner_root(side: str) -> str:
    """The root node of one corner's scene, e.g. ``"axle/left"``."""
    return f"{AXLE_ROOT}/{side}"


def axle_node_paths(am: AxleModel) -> list[str]:
    """Paths of the axle's own nodes (body, ground, rack, bar) that :func:`axle_transforms`
    places besides both corners' (relative to the visualizer; a load event's arrows:
    :func:`~macpherson.viewer.axle_loads.load_arrow_paths`)."""
    out = [f"{AXLE_ROOT}/body", f"{AXLE_ROOT}/ground"]
    if am.rack is not None:
        out.append(f"{AXLE_ROOT}/rack")
    if am.has_bar:
        out += [f"{AXLE_ROOT}/bar/{n}" for n in _BAR_NODES]
    return out


def _rack_link(sm: SuspensionModel) -> str:
    """The link the rack joint moves (its origin is the tie rod's inner joint)."""
    return next(j.child for j in sm.spec.joints if j.name == sm.spec.rack)


def _point(data: pin.Data, joint: int, local: np.ndarray) -> np.ndarray:
    return data.oMi[joint].act(np.asarray(local, float))


def rack_ends(
    am: AxleModel, datas: Sequence[pin.Data], qs: Sequence[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """The shared rack's ends [m]: each corner's rack link origin (the tie rod's inner
    joint) at its configuration (forward kinematics run on ``datas``, one ``pin.Data`` per
    corner)."""
    out = []
    for sm, data, q in zip(am.corners, datas, qs, strict=True):
        pin.forwardKinematics(sm.model, data, np.asarray(q, float))
        att = sm.attachment(_rack_link(sm))
        out.append(_point(data, att.joint, att.placement.translation))
    return out[0], out[1]


def bar_points(
    am: AxleModel, datas: Sequence[pin.Data], qs: Sequence[np.ndarray]
) -> dict[str, np.ndarray]:
    """Both sides' bar points [m] at the corners' configurations: ``centre_<side>`` (arm
    circle centre on the bar axis), ``arm_end_<side>`` (the drop link's upper end, at the arm
    angle the drop link's lower end fixes) and ``link_end_<side>`` (the drop link's lower
    end on the corner), and ``phi_<side>`` [rad].

    Raises:
        ViewerError: the axle has no bar, or a drop link cannot reach its arm's circle.
    """
    if not am.has_bar:
        raise ViewerError(f"{am.spec.path}: the axle has no anti-roll bar to draw")
    out: dict[str, np.ndarray] = {}
    for side, sm, data, q in zip(SIDES, am.corners, datas, qs, strict=True):
        pin.forwardKinematics(sm.model, data, np.asarray(q, float))
        link = sm.elements["arb_link"][0]
        p = _point(data, link.p.joint, link.p.point)
        phi = float(
            arm_angle(p, link.centre, link.e1, link.e2, link.radius, link.length, link.branch)
        )
        if not np.isfinite(phi):
            raise ViewerError(f"{am.spec.path}: the {side} drop link cannot reach its bar arm")
        arm = link.centre + link.radius * (np.cos(phi) * link.e1 + np.sin(phi) * link.e2)
        out |= {
            f"centre_{side}": link.centre,
            f"arm_end_{side}": arm,
            f"link_end_{side}": p,
            f"phi_{side}": np.array(phi),
        }
    return out


def _end_rotation(link, arm: np.ndarray, axis: np.ndarray) -> float:
    """Rotation [rad] of a bar end about ``axis`` from its design arm direction (``link.e1``,
    perpendicular to the axis) to the arm end ``arm``."""
    d = arm - link.centre
    return float(np.arctan2(axis @ np.cross(link.e1, d), link.e1 @ d))


def twist_fins(am: AxleModel, b: dict[str, np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The twist fins (start on the bar axis, end) [m] of the bar points ``b``
    (:func:`bar_points`): at fraction ``f = k / 4`` of the tube from its left end, the
    design arm direction turned about the axis by ``a_L + f (a_R - a_L)``, ``a_L``, ``a_R``
    the ends' rotations (their arms'), so that the end fins lie along the arms and the
    fins fan out by the bar's twist."""
    c_l, c_r = b["centre_left"], b["centre_right"]
    axis = (c_r - c_l) / np.linalg.norm(c_r - c_l)
    links = [sm.elements["arb_link"][0] for sm in am.corners]
    a_l, a_r = (
        _end_rotation(lk, b[f"arm_end_{side}"], axis) for lk, side in zip(links, SIDES, strict=True)
    )
    e1 = links[1].e1
    out = []
    for k in range(_N_FINS):
        f = k / (_N_FINS - 1)
        d = pin.AngleAxis(a_l + f * (a_r - a_l), axis).toRotationMatrix() @ e1
        start = c_l + f * (c_r - c_l)
        out.append((start, start + _FIN_LENGTH * d))
    return out


def ground_transform(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """The axle's ground slab node (4, 4): centred between the contact patches ``left`` and
    ``right`` [m], turned about x so that its plane holds the line through them."""
    d = right - left
    m = np.eye(4)
    m[:3, :3] = pin.AngleAxis(float(np.arctan2(d[2], d[1])), np.array([1.0, 0, 0])).matrix()
    m[:3, 3] = 0.5 * (left + right)
    return m


def _body_box(am: AxleModel) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest corner [m] of both corners' body-fixed hardpoints (the body
    plate spans them in x and y, at their lowest z)."""
    pts = [
        sm.attachment(h.link, h.xyz).placement.translation
        for sm in am.corners
        for h in sm.spec.hardpoints
        if h.link == sm.spec.root
    ] or [np.zeros(3)]
    return np.min(pts, axis=0), np.max(pts, axis=0)


def _body(am: AxleModel) -> np.ndarray:
    """The body plate's transform: a unit cube scaled over :func:`_body_box`."""
    lo, hi = _body_box(am)
    m = np.diag([max(hi[0] - lo[0], 0.05), max(hi[1] - lo[1], 0.05), _BODY_THICKNESS, 1.0])
    m[:3, 3] = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]]
    return m


def axle_transforms(am: AxleModel, q_left: np.ndarray, q_right: np.ndarray) -> dict:
    """World transforms (4, 4) of every node of the axle's scene at the corners'
    configurations: both corners' (:func:`~macpherson.viewer.scene.frame_transforms` under
    :func:`corner_root`) and :func:`axle_node_paths`'.

    Raises:
        ViewerError: a configuration of the wrong size (as ``frame_transforms``).
    """
    qs = (q_left, q_right)
    datas = tuple(sm.model.createData() for sm in am.corners)
    out: dict[str, np.ndarray] = {}
    for side, sm, data, q in zip(SIDES, am.corners, datas, qs, strict=True):
        out |= frame_transforms(sm, data, q, root=corner_root(side))
    out |= _own_transforms(am, datas, qs)
    out[f"{AXLE_ROOT}/ground"] = _ground(out)
    return out


def _ground(t: dict[str, np.ndarray]) -> np.ndarray:
    """:func:`ground_transform` of the corners' contact patches (their ``ground`` nodes, one
    transform or a stack)."""
    left, right = (t[f"{corner_root(side)}/ground"][..., :3, 3] for side in SIDES)
    if left.ndim == 1:
        return ground_transform(left, right)
    return np.stack([ground_transform(a, b) for a, b in zip(left, right, strict=True)])


def _own_transforms(
    am: AxleModel, datas: Sequence[pin.Data], qs: Sequence[np.ndarray]
) -> dict[str, np.ndarray]:
    out = {f"{AXLE_ROOT}/body": _body(am)}
    if am.rack is not None:
        out[f"{AXLE_ROOT}/rack"] = segment_transform(*rack_ends(am, datas, qs))
    if am.has_bar:
        b = bar_points(am, datas, qs)
        out[f"{AXLE_ROOT}/bar/tube"] = segment_transform(b["centre_left"], b["centre_right"])
        for side in SIDES:
            arm, end = b[f"arm_end_{side}"], b[f"link_end_{side}"]
            out[f"{AXLE_ROOT}/bar/arm_{side}"] = segment_transform(b[f"centre_{side}"], arm)
            out[f"{AXLE_ROOT}/bar/link_{side}"] = segment_transform(arm, end)
        for k, (start, end) in enumerate(twist_fins(am, b)):
            out[f"{AXLE_ROOT}/bar/twist_{k}"] = segment_transform(start, end)
    return out


def check_event(am: AxleModel, ev: AxleEvent) -> int:
    """Check that ``ev`` is an event of ``am`` with its configurations.

    Returns:
        The number of event steps.

    Raises:
        ViewerError: no configurations (an event made without them), none at all, or
            configurations of other models (another mode, another axle).
    """
    n = int(np.asarray(ev.x).size)
    if ev.q_left is None or ev.q_right is None:
        raise ViewerError(f"the {ev.event} event holds no configurations: nothing to draw")
    if n == 0:
        raise ViewerError(f"the {ev.event} event has no steps: nothing to animate")
    for side, sm, q in zip(SIDES, am.corners, (ev.q_left, ev.q_right), strict=True):
        if np.shape(q) != (n, sm.model.nq):
            raise ViewerError(
                f"the {ev.event} event's {side} configurations have shape {np.shape(q)}, "
                f"expected ({n}, {sm.model.nq}) for {n} steps of this axle ({am.mode} mode)"
            )
    return n


def event_transforms(am: AxleModel, ev: AxleEvent) -> dict[str, np.ndarray]:
    """:func:`axle_transforms` over an event: node path -> (n, 4, 4), row ``i`` at step ``i``.

    Raises:
        ViewerError: as :func:`check_event`.
    """
    n = check_event(am, ev)
    qs = (np.asarray(ev.q_left), np.asarray(ev.q_right))
    out: dict[str, np.ndarray] = {}
    for side, sm, q in zip(SIDES, am.corners, qs, strict=True):
        out |= configuration_transforms(sm, q, root=corner_root(side))
    datas = tuple(sm.model.createData() for sm in am.corners)
    frames = [_own_transforms(am, datas, (qs[0][i], qs[1][i])) for i in range(n)]
    if ev.event == "load":
        for i, f in enumerate(frames):
            f |= load_arrow_transforms(am, ev, datas, (qs[0][i], qs[1][i]), i)
    out |= {p: np.stack([f[p] for f in frames]) for p in frames[0]}
    out[f"{AXLE_ROOT}/ground"] = _ground(out)
    return out


def _rod(node: meshcat.Visualizer, radius: float, colour: int) -> None:
    """A unit cylinder along the node's local z from 0 to 1 (the node's scale makes it a
    rod of the segment's length)."""
    rod = node["rod"]
    rod.set_object(mg.Cylinder(1.0, radius), lambert(colour))
    rod.set_transform(translation(np.array([0.0, 0.0, 0.5])) @ Y_TO_Z)


def build_axle_scene(vis: meshcat.Visualizer, am: AxleModel, *, labels: bool = True) -> None:
    """Draw the axle into ``vis`` at the design configuration: both corners
    (:func:`~macpherson.viewer.scene.draw_corner`, without their ground slabs), one ground
    slab under both wheels, the body plate and centre line (grey, translucent), the shared
    rack (blue-grey), the bar's tube and arms (green), its twist fins (amber) and drop links
    (blue), framed from the front, left and above.

    Args:
        vis: Any meshcat visualizer (live, or a
            :class:`~macpherson.viewer.static_html.SceneRecorder` window).
        am: The axle.
        labels: Draw the hardpoint names.
    """
    for side, sm in zip(SIDES, am.corners, strict=True):
        draw_corner(
            vis, sm, root=corner_root(side), labels=labels, offset=AXLE_VIEW_OFFSET, ground=False
        )
    root = vis[AXLE_ROOT]
    t0 = axle_transforms(am, am.left.q0, am.right.q0)
    left, right = (t0[f"{corner_root(side)}/ground"][:3, 3] for side in SIDES)
    track = float(np.linalg.norm(right - left))
    slab = root["ground"]["slab"]
    slab.set_object(
        mg.Box([GROUND_SIZE, track + GROUND_SIZE, GROUND_THICKNESS]), lambert(COLOURS["ground"])
    )
    slab.set_transform(translation(np.array([0.0, 0.0, -GROUND_THICKNESS / 2])))
    root["body"]["plate"].set_object(
        mg.Box([1.0, 1.0, 1.0]), lambert(_COLOURS["body"], _BODY_OPACITY)
    )
    lo, hi = _body_box(am)
    yc = am.spec.vehicle.centreline_y
    line = np.array([[lo[0] - 0.2, hi[0] + 0.2], [yc, yc], [lo[2], lo[2]]])
    root["centre_line"].set_object(
        mg.Line(
            mg.PointsGeometry(line.astype(np.float32)),
            mg.LineBasicMaterial(color=_COLOURS["rack"]),
        )
    )
    if am.rack is not None:
        _rod(root["rack"], _RADIUS["rack"], _COLOURS["rack"])
    if am.has_bar:
        _rod(root["bar"]["tube"], _RADIUS["tube"], _COLOURS["bar"])
        for side in SIDES:
            _rod(root["bar"][f"arm_{side}"], _RADIUS["arm"], _COLOURS["bar"])
            _rod(root["bar"][f"link_{side}"], _RADIUS["link"], _COLOURS["link"])
        for k in range(_N_FINS):
            _rod(root["bar"][f"twist_{k}"], _FIN_RADIUS, _COLOURS["twist"])
    frame_view(vis, scene_centre(t0), root=AXLE_ROOT, offset=AXLE_VIEW_OFFSET)
    for path, t in t0.items():
        vis[path].set_transform(t)


def show_axle_event(
    vis: meshcat.Visualizer,
    am: AxleModel,
    ev: AxleEvent,
    *,
    fps: float = 5.0,
    labels: bool = True,
) -> Animation:
    """:func:`build_axle_scene` (a load event: with its load arrows,
    :func:`~macpherson.viewer.axle_loads.draw_load_arrows`), then the event's animation:
    frame ``i`` (time ``i / fps``) shows step ``i`` of ``ev``
    (:func:`~macpherson.viewer.animation.animate_transforms`).

    Args:
        vis: The visualizer.
        am: The axle the event was run on.
        ev: The event (:func:`~macpherson.axle.events.axle_event`).
        fps: Event steps per second of playback.
        labels: Draw the hardpoint names.

    Returns:
        The meshcat animation that was sent.

    Raises:
        ViewerError: as :func:`check_event`, or a bad ``fps``.
    """
    fps = check_fps(fps)
    moving = event_transforms(am, ev)  # fails before anything is drawn
    build_axle_scene(vis, am, labels=labels)
    if ev.event == "load":
        draw_load_arrows(vis, ev, AXLE_VIEW_OFFSET)
        for path in load_arrow_paths(am):
            vis[path].set_transform(moving[path][0])
    return animate_transforms(vis, moving, fps=fps)
