"""Read a suspension URDF with its extension elements into a :class:`SuspensionSpec`.

The only module that knows the XML. Standard URDF elements (``link``, ``joint``, ``visual``)
follow the URDF specification; what URDF lacks lives in the namespace
``urn:rbdo-suspension:urdf:1`` (prefix ``sus`` by convention), described in
``docs/urdf-format.md``. Every error names the file, the element and the offending value.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from .exceptions import FormatError
from .spec import (
    JOINT_TYPES,
    KINEMATIC_JOINT_TYPES,
    BallConstraint,
    Bushing,
    Frame,
    Hardpoint,
    Joint,
    Link,
    SteerAxis,
    SuspensionSpec,
    Visual,
    Wheel,
)
from .spec import Spring as SpringSpec

__all__ = ["NAMESPACE", "load_spec", "parse_spec"]

NAMESPACE = "urn:rbdo-suspension:urdf:1"
_NS = "{" + NAMESPACE + "}"
_KNOWN_EXT = {
    "frame",
    "linear_bushing",
    "ball_constraint",
    "coil_spring",
    "wheel",
    "steer_axis",
    "hardpoint",
    "kinematic_lock",
    "rack",
}


class _Reader:
    def __init__(self, path: str):
        self.path = path

    def fail(self, msg: str, element: str | None = None) -> FormatError:
        return FormatError(msg, path=self.path, element=element)

    def floats(self, text: str | None, n: int, what: str, element: str) -> tuple[float, ...]:
        if text is None:
            raise self.fail(f"missing {what}", element)
        try:
            vals = tuple(float(t) for t in text.split())
        except ValueError:
            raise self.fail(f"{what} = {text!r} is not a list of numbers", element) from None
        if len(vals) != n:
            raise self.fail(f"{what} = {text!r} needs {n} numbers, has {len(vals)}", element)
        if not all(math.isfinite(v) for v in vals):
            raise self.fail(f"{what} = {text!r} is not finite (NaN or inf)", element)
        return vals

    def attr(self, el: ET.Element, name: str, element: str) -> str:
        val = el.get(name)
        if val is None or not val.strip():
            raise self.fail(f"missing attribute '{name}'", element)
        return val.strip()

    def number(
        self,
        el: ET.Element,
        name: str,
        element: str,
        *,
        positive: bool = False,
        default: float | None = None,
    ) -> float:
        raw = el.get(name)
        if raw is None:
            if default is None:
                raise self.fail(f"missing attribute '{name}'", element)
            return default
        (val,) = self.floats(raw, 1, name, element)
        if positive and not val > 0.0:
            raise self.fail(f"{name} = {val!r} must be positive", element)
        return val

    def child(self, el: ET.Element, tag: str, element: str) -> ET.Element:
        found = el.find(tag)
        if found is None:
            raise self.fail(f"missing child element <{tag.replace(_NS, 'sus:')}>", element)
        return found

    def origin(self, el: ET.Element, element: str) -> tuple[tuple, tuple]:
        o = el.find("origin")
        if o is None:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        xyz = self.floats(o.get("xyz", "0 0 0"), 3, "origin xyz", element)
        rpy = self.floats(o.get("rpy", "0 0 0"), 3, "origin rpy", element)
        return xyz, rpy


def _unit(v: tuple[float, ...], rd: _Reader, what: str, element: str) -> tuple[float, ...]:
    n = math.sqrt(sum(x * x for x in v))
    if n < 1e-12:
        raise rd.fail(f"{what} = {v} has zero length", element)
    return tuple(x / n for x in v)


def _visuals(rd: _Reader, link_el: ET.Element, element: str) -> tuple[Visual, ...]:
    out = []
    for vis in link_el.findall("visual"):
        xyz, rpy = rd.origin(vis, element + " visual")
        geom = vis.find("geometry")
        if geom is None or len(geom) == 0:
            raise rd.fail("visual without geometry", element)
        shape = geom[0]
        rgba = (0.7, 0.7, 0.7, 1.0)
        color = vis.find("material/color")
        if color is not None and color.get("rgba"):
            rgba = rd.floats(color.get("rgba"), 4, "color rgba", element)
        if shape.tag == "cylinder":
            size = (
                rd.number(shape, "radius", element, positive=True),
                rd.number(shape, "length", element, positive=True),
            )
        elif shape.tag == "sphere":
            size = (rd.number(shape, "radius", element, positive=True),)
        elif shape.tag == "box":
            size = rd.floats(shape.get("size"), 3, "box size", element)
        else:
            continue  # meshes are not drawn by our viewer; they do not affect the model
        out.append(Visual(shape.tag, tuple(size), xyz, rpy, tuple(rgba)))
    return tuple(out)


def parse_spec(text: str, *, path: str = "<string>") -> SuspensionSpec:
    """Parse URDF text with ``sus:`` extensions into a validated spec.

    Args:
        text: The XML document.
        path: Where it came from, for error messages.

    Raises:
        FormatError: malformed XML, missing or unknown elements, unknown link/joint/frame
            names, non-positive stiffness, NaN, a link with two parents, no wheel, ...
    """
    rd = _Reader(path)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise rd.fail(f"not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise rd.fail(f"root element is <{root.tag}>, expected <robot>")
    name = root.get("name", Path(path).stem)

    links: list[Link] = []
    for el in root.findall("link"):
        lname = rd.attr(el, "name", "<link>")
        links.append(Link(lname, _visuals(rd, el, f"link '{lname}'")))
    link_names = [lk.name for lk in links]
    if not links:
        raise rd.fail("no <link> element")
    dup = {n for n in link_names if link_names.count(n) > 1}
    if dup:
        raise rd.fail(f"duplicate link name(s) {sorted(dup)}")

    def need_link(lname: str, element: str) -> str:
        if lname not in link_names:
            raise rd.fail(f"unknown link '{lname}' (links: {', '.join(link_names)})", element)
        return lname

    joints: list[Joint] = []
    children: dict[str, str] = {}
    for el in root.findall("joint"):
        jname = rd.attr(el, "name", "<joint>")
        element = f"joint '{jname}'"
        jtype = rd.attr(el, "type", element)
        ext = el.find(_NS + "joint_type")
        if ext is not None:
            ext_type = rd.attr(ext, "value", element + " sus:joint_type")
            if ext_type != "spherical" or jtype != "floating":
                raise rd.fail(
                    f"sus:joint_type value = '{ext_type}' on a '{jtype}' joint: only "
                    "'spherical' on a 'floating' joint is defined",
                    element,
                )
            jtype = "spherical"
        if jtype not in JOINT_TYPES:
            raise rd.fail(
                f"joint type '{jtype}' is not supported (use one of {JOINT_TYPES})", element
            )
        parent = need_link(rd.attr(rd.child(el, "parent", element), "link", element), element)
        child = need_link(rd.attr(rd.child(el, "child", element), "link", element), element)
        if child in children:
            raise rd.fail(
                f"link '{child}' is the child of two joints ('{children[child]}' and "
                f"'{jname}'): close loops with sus:ball_constraint",
                element,
            )
        children[child] = jname
        xyz, rpy = rd.origin(el, element)
        axis = (1.0, 0.0, 0.0)
        if jtype in ("revolute", "continuous", "prismatic"):
            ax = el.find("axis")
            if ax is not None:
                axis = _unit(rd.floats(ax.get("xyz"), 3, "axis xyz", element), rd, "axis", element)
        limit = None
        lim = el.find("limit") if jtype in ("revolute", "prismatic") else None
        if lim is not None and lim.get("lower") is not None and lim.get("upper") is not None:
            limit = (rd.number(lim, "lower", element), rd.number(lim, "upper", element))
            if not limit[0] <= limit[1]:
                raise rd.fail(f"limit lower = {limit[0]!r} above upper = {limit[1]!r}", element)
        joints.append(Joint(jname, jtype, parent, child, xyz, rpy, axis, limit))
    jnames = [j.name for j in joints]
    dupj = {n for n in jnames if jnames.count(n) > 1}
    if dupj:
        raise rd.fail(f"duplicate joint name(s) {sorted(dupj)}")
    roots = [n for n in link_names if n not in children]
    if len(roots) != 1:
        raise rd.fail(f"the links must form one tree with one root; roots found: {roots}")
    # cycle check: walk up from each link
    parent_of = {j.child: j.parent for j in joints}
    for lname in link_names:
        seen, cur = set(), lname
        while cur in parent_of:
            if cur in seen:
                raise rd.fail(f"the joints form a cycle through link '{lname}'")
            seen.add(cur)
            cur = parent_of[cur]

    for el in root:
        if isinstance(el.tag, str) and el.tag.startswith(_NS):
            tag = el.tag[len(_NS) :]
            if tag not in _KNOWN_EXT:
                raise rd.fail(
                    f"unknown extension element <sus:{tag}> (known: "
                    f"{', '.join(sorted(_KNOWN_EXT))})"
                )

    frames: list[Frame] = []
    for el in root.findall(_NS + "frame"):
        fname = rd.attr(el, "name", "<sus:frame>")
        element = f"sus:frame '{fname}'"
        frames.append(
            Frame(
                fname,
                need_link(rd.attr(el, "link", element), element),
                rd.floats(el.get("xyz", "0 0 0"), 3, "xyz", element),
                rd.floats(el.get("rpy", "0 0 0"), 3, "rpy", element),
            )
        )
    frame_names = [f.name for f in frames]

    def need_frame(fname: str, element: str) -> str:
        if fname not in frame_names:
            raise rd.fail(f"unknown frame '{fname}' (declare it with <sus:frame>)", element)
        return fname

    def stiffness(el: ET.Element, tag: str, element: str) -> tuple[float, float, float]:
        vals = rd.floats(
            rd.attr(rd.child(el, _NS + tag, element), "value", element), 3, f"sus:{tag}", element
        )
        if not all(v > 0.0 for v in vals):
            raise rd.fail(f"sus:{tag} = {vals} must be positive in every axis", element)
        return vals

    bushings: list[Bushing] = []
    for el in root.findall(_NS + "linear_bushing"):
        bname = rd.attr(el, "name", "<sus:linear_bushing>")
        element = f"sus:linear_bushing '{bname}'"
        fa = need_frame(
            rd.attr(rd.child(el, _NS + "bushing_frameA", element), "name", element), element
        )
        fc = need_frame(
            rd.attr(rd.child(el, _NS + "bushing_frameC", element), "name", element), element
        )
        kt = stiffness(el, "bushing_force_stiffness", element)
        kr = stiffness(el, "bushing_torque_stiffness", element)
        kin = el.find(_NS + "kinematic_joint")
        ktype, kaxis = "none", (0.0, 0.0, 1.0)
        if kin is not None:
            ktype = rd.attr(kin, "type", element + " sus:kinematic_joint")
            if ktype not in KINEMATIC_JOINT_TYPES:
                raise rd.fail(
                    f"sus:kinematic_joint type = '{ktype}' (use one of {KINEMATIC_JOINT_TYPES})",
                    element,
                )
            if ktype == "revolute":
                kaxis = _unit(
                    rd.floats(kin.get("axis", "0 0 1"), 3, "axis", element), rd, "axis", element
                )
        bushings.append(Bushing(bname, fa, fc, kt, kr, ktype, kaxis))

    closures: list[BallConstraint] = []
    for el in root.findall(_NS + "ball_constraint"):
        cname = rd.attr(el, "name", "<sus:ball_constraint>")
        element = f"sus:ball_constraint '{cname}'"
        body_a = need_link(
            rd.attr(rd.child(el, _NS + "ball_constraint_body_A", element), "name", element), element
        )
        body_b = need_link(
            rd.attr(rd.child(el, _NS + "ball_constraint_body_B", element), "name", element), element
        )
        p_ap = rd.floats(
            rd.attr(rd.child(el, _NS + "ball_constraint_p_AP", element), "value", element),
            3,
            "p_AP",
            element,
        )
        p_bq = rd.floats(
            rd.attr(rd.child(el, _NS + "ball_constraint_p_BQ", element), "value", element),
            3,
            "p_BQ",
            element,
        )
        closures.append(BallConstraint(cname, body_a, body_b, p_ap, p_bq))

    springs: list[SpringSpec] = []
    for el in root.findall(_NS + "coil_spring"):
        sname = rd.attr(el, "name", "<sus:coil_spring>")
        element = f"sus:coil_spring '{sname}'"
        seats = []
        for tag in ("seat_A", "seat_B"):
            seat = rd.child(el, _NS + tag, element)
            seats.append(
                (
                    need_link(rd.attr(seat, "link", element), element),
                    rd.floats(seat.get("xyz", "0 0 0"), 3, f"sus:{tag} xyz", element),
                )
            )
        free = rd.number(el, "free_length", element, positive=True)
        solid = rd.number(el, "solid_length", element, default=0.0)
        if not 0.0 <= solid < free:
            raise rd.fail(
                f"solid_length = {solid!r} must be in [0, free_length = {free!r}) m", element
            )
        springs.append(
            SpringSpec(
                sname,
                rd.number(el, "stiffness", element, positive=True),
                free,
                seats[0][0],
                seats[0][1],
                seats[1][0],
                seats[1][1],
                solid,
            )
        )

    wheel_els = root.findall(_NS + "wheel")
    if len(wheel_els) != 1:
        raise rd.fail(f"exactly one <sus:wheel> is needed, found {len(wheel_els)}")
    el = wheel_els[0]
    element = "sus:wheel"
    side_txt = el.get("side", "right")
    if side_txt not in ("right", "left"):
        raise rd.fail(f"side = '{side_txt}' must be 'right' or 'left'", element)
    wheel = Wheel(
        need_link(rd.attr(el, "link", element), element),
        _unit(
            rd.floats(el.get("spin_axis", "0 1 0"), 3, "spin_axis", element),
            rd,
            "spin_axis",
            element,
        ),
        rd.number(el, "tyre_radius", element, positive=True, default=0.3),
        1 if side_txt == "right" else -1,
        rd.number(el, "static_toe", element, default=0.0),
        rd.number(el, "static_camber", element, default=0.0),
    )

    steer_els = root.findall(_NS + "steer_axis")
    if len(steer_els) != 1:
        raise rd.fail(f"exactly one <sus:steer_axis> is needed, found {len(steer_els)}")
    el = steer_els[0]
    element = "sus:steer_axis"
    lo = rd.child(el, _NS + "lower", element)
    up = rd.child(el, _NS + "upper", element)
    steer = SteerAxis(
        need_link(rd.attr(lo, "link", element), element),
        rd.floats(lo.get("xyz", "0 0 0"), 3, "lower xyz", element),
        need_link(rd.attr(up, "link", element), element),
        rd.floats(up.get("xyz", "0 0 0"), 3, "upper xyz", element),
    )

    hardpoints = []
    for el in root.findall(_NS + "hardpoint"):
        hname = rd.attr(el, "name", "<sus:hardpoint>")
        element = f"sus:hardpoint '{hname}'"
        hardpoints.append(
            Hardpoint(
                hname,
                need_link(rd.attr(el, "link", element), element),
                rd.floats(el.get("xyz", "0 0 0"), 3, "xyz", element),
            )
        )

    locks = []
    for el in root.findall(_NS + "kinematic_lock"):
        jn = rd.attr(el, "joint", "sus:kinematic_lock")
        if jn not in jnames:
            raise rd.fail(f"unknown joint '{jn}'", "sus:kinematic_lock")
        locks.append(jn)

    racks = root.findall(_NS + "rack")
    if len(racks) > 1:
        raise rd.fail(f"at most one <sus:rack>, found {len(racks)}")
    rack = None
    if racks:
        rack = rd.attr(racks[0], "joint", "sus:rack")
        if rack not in jnames:
            raise rd.fail(f"unknown joint '{rack}'", "sus:rack")
        if next(j for j in joints if j.name == rack).type != "prismatic":
            raise rd.fail(f"joint '{rack}' must be prismatic (the rack slides)", "sus:rack")

    for kind, items in (
        ("frame", frames),
        ("linear_bushing", bushings),
        ("ball_constraint", closures),
        ("coil_spring", springs),
        ("hardpoint", hardpoints),
    ):
        names = [it.name for it in items]
        dupe = {n for n in names if names.count(n) > 1}
        if dupe:
            raise rd.fail(f"duplicate sus:{kind} name(s) {sorted(dupe)}")

    return SuspensionSpec(
        name=name,
        path=path,
        root=roots[0],
        links=tuple(links),
        joints=tuple(joints),
        frames=tuple(frames),
        bushings=tuple(bushings),
        closures=tuple(closures),
        springs=tuple(springs),
        wheel=wheel,
        steer_axis=steer,
        hardpoints=tuple(hardpoints),
        kinematic_locks=tuple(locks),
        rack=rack,
    )


def load_spec(path: str | Path) -> SuspensionSpec:
    """Read and validate a suspension file.

    Raises:
        FormatError: the file is missing, unreadable or invalid (see :func:`parse_spec`).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise FormatError(f"cannot read file ({exc.strerror})", path=str(p)) from None
    return parse_spec(text, path=str(p))
