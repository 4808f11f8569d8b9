"""The applied loads of an axle's load event, drawn as arrows on both wheels.

The load event (:func:`~macpherson.axle.events.axle_event`, ``event="load"``) applies the
same world load to both wheels (:func:`~macpherson.events.loads.load_array`: a force at the
contact patch, a traction force at the wheel centre, or an aligning couple). Each side gets
one arrow node, its tail at the point the load is applied (the corner's contact patch, a
point fixed in the wheel, or its wheel centre) and pointing along the force (a couple: along
its moment vector, right-hand rule), its length proportional to the load: the event's
largest load is :data:`ARROW_LENGTH` long. A label above each arrow gives the scale with its
unit (``150 mm/kN``, :func:`scale_text`); the page's legend the kind, its sign and the scale
(:func:`load_label`: ``lateral force (ISO: + to the left): 150 mm per kN``)::

    axle/loads/<side>/arrow        unit arrow along local z (shaft and head), scaled to the
                                   load's length (a zero load: length 0)
    axle/loads/<side>/label        the label's position (beside the application point)
"""

from __future__ import annotations

from collections.abc import Sequence

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from macpherson.axle.events import AxleEvent
from macpherson.axle.model import AxleModel
from macpherson.events.loads import LOAD_KINDS, LOAD_SIGNS, load_array
from macpherson.exceptions import ViewerError
from macpherson.viewer.shapes import Y_TO_Z, facing, label, lambert, segment_transform, translation

__all__ = [
    "ARROW_LENGTH",
    "LOADS_ROOT",
    "arrow_scale",
    "draw_load_arrows",
    "load_arrow_paths",
    "load_arrow_transforms",
    "load_label",
    "load_vectors",
    "scale_text",
]

#: Root of the load arrows' nodes.
LOADS_ROOT = "axle/loads"
#: Length [m] of the arrow of the event's largest load.
ARROW_LENGTH = 0.3
_SHAFT, _RADIUS, _HEAD_RADIUS = 0.8, 0.006, 0.016  # shaft fraction of the length; [m]
_COLOUR = 0xD81B60
_LABEL_OFFSET = np.array([0.0, 0.0, 0.12])  # [m] above the application point
_SIDES = ("left", "right")
_FONT = 40  # label font [px of its 256 px canvas]: "150 mm/kN m" fits


def load_arrow_paths(am: AxleModel) -> list[str]:
    """The arrow and label nodes of both sides (relative to the visualizer)."""
    return [f"{LOADS_ROOT}/{side}/{n}" for side in _SIDES for n in ("arrow", "label")]


def _check(ev: AxleEvent) -> str:
    if ev.event != "load" or ev.load not in LOAD_KINDS:
        raise ViewerError(f"the {ev.event} event applies no load to draw")
    return ev.load


def arrow_scale(ev: AxleEvent) -> float:
    """Arrow length per unit load [m/N or m/(N m)]: the event's largest load is
    :data:`ARROW_LENGTH` long (1 when every load is 0).

    Raises:
        ViewerError: not a load event.
    """
    _check(ev)
    big = float(np.max(np.abs(ev.x))) if np.size(ev.x) else 0.0
    return ARROW_LENGTH / big if big > 0.0 else 1.0


def load_label(ev: AxleEvent) -> str:
    """The arrows' label: the load kind, its sign and the scale with its unit."""
    kind = _check(ev)
    couple = LOAD_KINDS[kind][0] == "couple"
    what, unit = ("moment vector", "kN m") if couple else ("force", "kN")
    return f"{kind} {what} ({LOAD_SIGNS[kind]}): {arrow_scale(ev) * 1e6:.3g} mm per {unit}"


def scale_text(ev: AxleEvent) -> str:
    """The arrows' scale with its unit, short (``150 mm/kN``, ``300 mm/kN m``)."""
    couple = LOAD_KINDS[_check(ev)][0] == "couple"
    return f"{arrow_scale(ev) * 1e6:.3g} mm/{'kN m' if couple else 'kN'}"


def load_vectors(
    am: AxleModel, ev: AxleEvent, datas: Sequence[pin.Data], qs: Sequence[np.ndarray], i: int
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per side (left, right) the application point [m] and the load vector (force [N] or
    moment [N m], vehicle axes) of step ``i`` (forward kinematics run on ``datas``)."""
    kind = _check(ev)
    loads = load_array(kind, float(ev.x[i]))
    row = 1 if np.any(loads[1]) else 0  # traction at the wheel centre, else the patch
    couple = LOAD_KINDS[kind][0] == "couple"
    vec = loads[row, 3:] if couple else loads[row, :3]
    out = []
    for sm, data, q in zip(am.corners, datas, qs, strict=True):
        pin.forwardKinematics(sm.model, data, np.asarray(q, float))
        att = sm.wheel_centre if row == 1 else sm.contact_patch
        out.append((data.oMi[att.joint].act(att.placement.translation), vec.copy()))
    return out


def load_arrow_transforms(
    am: AxleModel, ev: AxleEvent, datas: Sequence[pin.Data], qs: Sequence[np.ndarray], i: int
) -> dict[str, np.ndarray]:
    """The arrow and label nodes' transforms (4, 4) at step ``i``: each arrow from its
    application point along its load, :func:`arrow_scale` long per unit load."""
    scale = arrow_scale(ev)
    out = {}
    for side, (p, vec) in zip(_SIDES, load_vectors(am, ev, datas, qs, i), strict=True):
        out[f"{LOADS_ROOT}/{side}/arrow"] = segment_transform(p, p + scale * vec)
        out[f"{LOADS_ROOT}/{side}/label"] = translation(p + _LABEL_OFFSET)
    return out


def draw_load_arrows(vis: meshcat.Visualizer, ev: AxleEvent, offset: np.ndarray) -> None:
    """Draw both arrows (a shaft and a cone head along local z, 0 to 1) and their labels
    (facing the camera ``offset``); :func:`load_arrow_transforms` places them."""
    text = scale_text(ev)
    for side in _SIDES:
        node = vis[LOADS_ROOT][side]
        shaft, head = node["arrow"]["shaft"], node["arrow"]["head"]
        shaft.set_object(mg.Cylinder(_SHAFT, _RADIUS), lambert(_COLOUR))
        shaft.set_transform(translation(np.array([0.0, 0.0, _SHAFT / 2])) @ Y_TO_Z)
        cone = mg.Cylinder(1.0 - _SHAFT, radiusTop=0.0, radiusBottom=_HEAD_RADIUS)
        head.set_object(cone, lambert(_COLOUR))
        head.set_transform(translation(np.array([0.0, 0.0, (1.0 + _SHAFT) / 2])) @ Y_TO_Z)
        t = np.eye(4)
        t[:3, :3] = facing(np.asarray(offset, float))
        node["label"]["text"].set_object(label(text, font_size=_FONT))
        node["label"]["text"].set_transform(t)
