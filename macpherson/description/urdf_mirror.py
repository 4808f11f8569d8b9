"""A suspension URDF mirrored about the vehicle centre plane ``y = c``: the other corner.

The mirror is ``M = diag(1, -1, 1)`` in vehicle axes about the plane ``y = c`` (``c`` the
vehicle centre line, default 0). Every link's design placement ``(R, p)`` becomes
``(M R M, M p + 2c e_y)``; relative to its parent link that is ``(M R M, M p)``, plus
``2c e_y`` for what is given in the root (body) link's frame, the vehicle frame. A placement
written in URDF terms gets

* ``xyz (x, y, z) -> (x, -y, z)`` (``(x, 2c - y, z)`` for a joint whose parent is the root
  link, and a visual, collision or inertial origin of the root link),
  ``rpy (r, p, y) -> (-r, p, -y)``
  (``M Rx(r) M = Rx(-r)``, ``M Ry(p) M = Ry(p)``, ``M Rz(y) M = Rz(-y)``);
* a point or direction in a link or frame -> ``M v`` (``sus:`` points, the wheel's outboard
  ``spin_axis``, a prismatic joint's axis: the same ``q`` slides the mirrored way); a point
  on the root link (``link`` the root, a ball constraint's point on the root body) also
  ``+ 2c e_y``;
* the axis ``a`` of a rotation (revolute / continuous joint, a bushing's revolute
  ``sus:kinematic_joint``) -> ``-M a``: the same angle ``q`` turns the mirrored way, so
  ``M exp(q [a]) M = exp(q [-M a])`` and every joint value, limit and design ``q = 0``
  carry over unchanged;
* a mesh visual's ``scale`` -> ``(sx, -sy, sz)`` (the mesh mirrored in its own frame);
  boxes, cylinders and spheres are symmetric in their frames and only move;
* an ``<inertia>``: ``ixy`` and ``iyz`` change sign (``M I M``);
* the wheel's ``side`` flips; its static toe and camber, defined per side (toe-in, top
  outward positive each side, :mod:`macpherson.conventions`), stay;
* rates, lengths, clearances, curves, names, links and joint types stay. A bushing's rates
  are diagonal in its frame A (the format has no coupling terms); its deflections in the
  mirrored frames are ``M p`` and ``-M theta`` for each rotation measure, so its energy, and
  the rates, are unchanged.

Every ``sus:`` element and attribute the reader knows has a rule in :data:`RULES` (a test
checks that the reader's vocabulary, the registered element kinds' included, is covered);
an element kind without a rule is refused rather than copied unmirrored. Other URDF
elements (``transmission``, ``gazebo``, ...) are not read by this project and are copied as
they are. Comments are dropped (the original's would name the wrong side).

The mirrored text is parsed again by :func:`macpherson.description.urdf_format.parse_spec`,
so a mirrored corner is read and checked as any URDF is.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from macpherson.description.hardpoint_binding import design_placements
from macpherson.description.spec import SuspensionSpec
from macpherson.description.urdf_format import NAMESPACE, load_spec, parse_spec
from macpherson.exceptions import FormatError

__all__ = ["RULES", "SIDE_WORDS", "mirror_urdf", "mirrored_spec", "load_mirrored"]

_NS = "{" + NAMESPACE + "}"
#: ``sus:wheel side`` -> the mirrored corner's.
SIDE_WORDS = {"right": "left", "left": "right"}

#: How each attribute of a ``sus:`` element is mirrored, with its default when it has one
#: whose mirror image differs from it (then it is written): ``"point"`` (``M v``, also a
#: polar direction), ``"rpy"``, ``"rotation_axis"`` (``-M a``), ``"side"``, ``"same"``.
RULES: dict[str, dict[str, tuple[str, str | None]]] = {
    "frame": {
        "name": ("same", None),
        "link": ("same", None),
        "xyz": ("point", None),
        "rpy": ("rpy", None),
    },
    "wheel": {
        "link": ("same", None),
        "spin_axis": ("point", "0 1 0"),
        "tyre_radius": ("same", None),
        "side": ("side", "right"),
        "static_toe": ("same", None),
        "static_camber": ("same", None),
    },
    "steer_axis": {"mode": ("same", None)},
    "lower": {"link": ("same", None), "xyz": ("point", None)},
    "upper": {"link": ("same", None), "xyz": ("point", None)},
    "hardpoint": {"name": ("same", None), "link": ("same", None), "xyz": ("point", None)},
    "rack": {"joint": ("same", None)},
    "joint_type": {"value": ("same", None)},
    "ball_constraint": {"name": ("same", None)},
    "ball_constraint_body_A": {"name": ("same", None)},
    "ball_constraint_body_B": {"name": ("same", None)},
    "ball_constraint_p_AP": {"value": ("point", None)},
    "ball_constraint_p_BQ": {"value": ("point", None)},
    "coil_spring": {
        "name": ("same", None),
        "stiffness": ("same", None),
        "free_length": ("same", None),
        "solid_length": ("same", None),
    },
    "seat_A": {"link": ("same", None), "xyz": ("point", None)},
    "seat_B": {"link": ("same", None), "xyz": ("point", None)},
    "bump_stop": {"name": ("same", None), "type": ("same", None), "clearance": ("same", None)},
    "end_A": {"link": ("same", None), "xyz": ("point", None)},
    "end_B": {"link": ("same", None), "xyz": ("point", None)},
    "curve": {"deflection_mm": ("same", None), "force_N": ("same", None)},
    "linear_bushing": {"name": ("same", None), "rotation": ("same", None)},
    "bushing_frameA": {"name": ("same", None)},
    "bushing_frameC": {"name": ("same", None)},
    "bushing_force_stiffness": {"value": ("same", None)},
    "bushing_torque_stiffness": {"value": ("same", None)},
    # the revolute axis (in frame A) of the joint replacing the bushing in kinematic mode
    "kinematic_joint": {"type": ("same", None), "axis": ("rotation_axis", "0 0 1")},
    "kinematic_lock": {"joint": ("same", None)},
}
_ROTATING = ("revolute", "continuous")


def _num(v: float) -> str:
    """A number written back exactly (``repr``), integers without ``.0``, zeros as ``0``."""
    text = "0" if v == 0.0 else repr(v)
    return text[:-2] if text.endswith(".0") else text


def _vector(text: str, rule: str, where: str, path: str, offset: float = 0.0) -> str:
    """``text``'s vector mirrored by ``rule``; ``offset`` [m] added to a point's ``y`` (``2c``
    for a point in the root link's frame)."""
    try:
        v = [float(t) for t in text.split()]
    except ValueError:  # pragma: no cover - the reader checked the original
        raise FormatError(f"{text!r} is not a list of numbers", path=path, element=where) from None
    if len(v) != 3:  # pragma: no cover - the reader checked the original
        raise FormatError(f"{text!r} needs 3 numbers", path=path, element=where)
    if rule == "point":
        v = [v[0], -v[1] + offset if offset else -v[1], v[2]]
    elif rule == "rpy":
        v = [-v[0], v[1], -v[2]]
    else:  # rotation_axis: -M a
        v = [-v[0], v[1], -v[2]]
    return " ".join(_num(x) for x in v)


def _origin(el: ET.Element, where: str, path: str, offset: float = 0.0) -> None:
    o = el.find("origin")
    if o is None:
        return
    if o.get("xyz") is not None:
        o.set("xyz", _vector(o.get("xyz"), "point", where, path, offset))
    if o.get("rpy") is not None:
        o.set("rpy", _vector(o.get("rpy"), "rpy", where, path))


def _link(link: ET.Element, path: str, offset: float) -> None:
    """A link's visuals, collisions and inertial (``offset``: ``2c`` for the root link)."""
    where = f"link '{link.get('name')}'"
    for part in (*link.findall("visual"), *link.findall("collision")):
        _origin(part, where, path, offset)
        for mesh in part.findall("geometry/mesh"):
            mesh.set("scale", _vector(mesh.get("scale", "1 1 1"), "point", where, path))
    for inertial in link.findall("inertial"):
        _origin(inertial, where, path, offset)
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key in ("ixy", "iyz"):
                raw = inertia.get(key)
                if raw is not None and raw.strip():
                    inertia.set(key, _num(-float(raw)))


def _joint(joint: ET.Element, kind: str, path: str, offset: float) -> None:
    """A joint's origin and axis (``offset``: ``2c`` for a joint from the root link)."""
    where = f"joint '{joint.get('name')}'"
    _origin(joint, where, path, offset)
    if kind in (*_ROTATING, "prismatic"):
        axis = joint.find("axis")
        if axis is None:
            axis = ET.SubElement(joint, "axis")
        rule = "point" if kind == "prismatic" else "rotation_axis"
        axis.set("xyz", _vector(axis.get("xyz", "1 0 0"), rule, where, path))


def _extension(
    el: ET.Element, path: str, root: str, offset: float, on_root: frozenset = frozenset()
) -> None:
    """A ``sus:`` element and its ``sus:`` children, by :data:`RULES`; ``offset`` (``2c``)
    added to the ``y`` of a point on the ``root`` link (an ``xyz`` with ``link`` the root, or
    a child in ``on_root``: a ball constraint's point on the root body)."""
    tag = el.tag[len(_NS) :]
    rules = RULES.get(tag)
    name = el.get("name")
    where = f"sus:{tag}" + (f" '{name}'" if name else "")
    if rules is None:
        raise FormatError(
            f"cannot mirror <sus:{tag}>: no mirror rule for this element "
            f"(macpherson.description.urdf_mirror.RULES; known: {', '.join(sorted(RULES))})",
            path=path,
            element=where,
        )
    for attr, (rule, default) in rules.items():
        raw = el.get(attr, default)
        if raw is None or rule == "same":
            continue
        if rule == "side":
            el.set(attr, SIDE_WORDS[raw.strip()])
        elif rule == "rotation_axis" and tag == "kinematic_joint" and el.get("type") != "revolute":
            continue  # the axis of a revolute kinematic joint only
        else:
            in_root = (attr == "xyz" and el.get("link") == root) or tag in on_root
            off = offset if rule == "point" and in_root else 0.0
            el.set(attr, _vector(raw, rule, where, path, off))
    children = [c for c in el if isinstance(c.tag, str) and c.tag.startswith(_NS)]
    points = set()  # a ball constraint's points on the root body
    for side, point in (("A", "ball_constraint_p_AP"), ("B", "ball_constraint_p_BQ")):
        body = el.find(f"{_NS}ball_constraint_body_{side}")
        if body is not None and body.get("name") == root:
            points.add(point)
    for child in children:
        _extension(child, path, root, offset, frozenset(points))


def mirror_urdf(text: str | bytes, *, path: str = "<string>", centreline_y: float = 0.0) -> str:
    """The URDF text of ``text``'s corner mirrored about ``y = centreline_y`` (see the module
    docstring).

    Args:
        text: A suspension URDF with ``sus:`` extensions (text, or a file's bytes).
        path: Where it came from, for error messages.
        centreline_y: The vehicle centre line ``c`` [m]: the mirror plane ``y = c``.

    Returns:
        URDF text (UTF-8, no comments) of the mirror-image corner: a right corner's left one
        or a left corner's right one. Mirroring it again gives ``text``'s placements, points
        and axes exactly (numbers are written with ``repr``).

    Raises:
        FormatError: ``text`` is not a valid suspension URDF (the reader's message), its
            wheel centre is not outboard of the centre plane for its side (not a corner that
            mirrors into the other side), or it has a ``sus:`` element without a mirror rule.
    """
    spec = parse_spec(text, path=path)  # the reader's checks and messages first
    _refuse_centre_plane(spec, path, centreline_y)
    offset = 2.0 * centreline_y
    root = ET.fromstring(text)
    kinds = {}
    for joint in root.findall("joint"):
        ext = joint.find(_NS + "joint_type")
        kinds[joint.get("name")] = "spherical" if ext is not None else joint.get("type")
    for el in list(root):
        if not isinstance(el.tag, str):
            continue
        if el.tag == "link":
            _link(el, path, offset if el.get("name") == spec.root else 0.0)
        elif el.tag == "joint":
            parent = el.find("parent")
            from_root = parent is not None and parent.get("link") == spec.root
            _joint(el, kinds[el.get("name")], path, offset if from_root else 0.0)
        elif el.tag.startswith(_NS):
            _extension(el, path, spec.root, offset)
    ET.register_namespace("sus", NAMESPACE)
    word = "left" if spec.wheel.side > 0 else "right"
    note = ET.Comment(
        f" The {word} corner: {Path(path).name} mirrored about the vehicle centre plane "
        f"y = {_num(centreline_y)} m (macpherson.description.urdf_mirror). "
    )
    note.tail = "\n  "
    root.insert(0, note)
    body = ET.tostring(root, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n"


def _refuse_centre_plane(spec: SuspensionSpec, path: str, centreline_y: float) -> None:
    """Refuse a corner whose wheel centre is not on its side of the centre plane
    ``y = centreline_y`` (its mirror image would not be the other corner of an axle)."""
    centre_y = float(design_placements(spec)[spec.wheel.link].translation[1])
    if not spec.wheel.side * (centre_y - centreline_y) > 0.0:
        word = "right" if spec.wheel.side > 0 else "left"
        want = ">" if spec.wheel.side > 0 else "<"
        raise FormatError(
            f"the wheel centre is at y = {centre_y * 1e3:.6g} mm at design: a {word} corner "
            f"(side = '{word}') mirrors into the other side only with its wheel at y {want} "
            f"{centreline_y * 1e3:.6g} mm (the vehicle centre line)",
            path=path,
            element="sus:wheel",
        )


def mirrored_spec(
    text: str | bytes, *, path: str = "<string>", centreline_y: float = 0.0
) -> SuspensionSpec:
    """The mirror-image corner of URDF ``text`` about ``y = centreline_y`` [m], read as any
    URDF is (``path`` kept).

    Raises:
        FormatError: as :func:`mirror_urdf`.
    """
    return parse_spec(mirror_urdf(text, path=path, centreline_y=centreline_y), path=path)


def load_mirrored(
    path: str | Path, *, centreline_y: float = 0.0
) -> tuple[SuspensionSpec, SuspensionSpec]:
    """Read the URDF file ``path`` and its mirror image about ``y = centreline_y`` [m]:
    ``(the file's corner, the other)``.

    Raises:
        FormatError: unreadable, or as :func:`mirror_urdf`.
    """
    spec = load_spec(path)
    data = Path(path).read_bytes()
    return spec, mirrored_spec(data, path=str(path), centreline_y=centreline_y)
