"""Read a suspension URDF with its extension elements into a :class:`SuspensionSpec`.

The only module that knows the XML. Standard URDF elements (``link``, ``joint``, ``visual``)
follow the URDF specification; what URDF lacks lives in the namespace
``urn:rbdo-suspension:urdf:1`` (prefix ``sus`` by convention), described in
``docs/urdf-format.md``. Every error names the file, the element and the offending value.
"""

from __future__ import annotations

import difflib
import math
import re
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

from macpherson.description.spec import (
    JOINT_TYPES,
    Frame,
    Hardpoint,
    Joint,
    Link,
    SteerAxis,
    SuspensionSpec,
    Visual,
    Wheel,
)
from macpherson.elements import kinds_with_tags
from macpherson.exceptions import FormatError

__all__ = [
    "NAMESPACE",
    "MAX_ANGLE",
    "MAX_COORDINATE",
    "MIN_STEER_AXIS",
    "Reader",
    "ReadContext",
    "load_spec",
    "parse_spec",
]

NAMESPACE = "urn:rbdo-suspension:urdf:1"
_NS = "{" + NAMESPACE + "}"
_KNOWN_EXT = {"frame", "wheel", "steer_axis", "hardpoint", "rack"}
#: Attributes of every ``sus:`` element, and the ``sus:`` children it may have (each once).
_ATTRIBUTES = {
    "frame": ("name", "link", "xyz", "rpy"),
    "wheel": ("link", "spin_axis", "tyre_radius", "side", "static_toe", "static_camber"),
    "steer_axis": ("mode",),
    "lower": ("link", "xyz"),
    "upper": ("link", "xyz"),
    "hardpoint": ("name", "link", "xyz"),
    "rack": ("joint",),
    "joint_type": ("value",),
}
_CHILDREN = {"steer_axis": ("lower", "upper")}
# the registered element kinds that read their own sus: element (macpherson.elements)


def _vocabulary() -> tuple[set[str], dict, dict]:
    """The known top-level ``sus:`` tags, attributes and children: the format's own plus those
    of the registered element kinds (:data:`macpherson.elements.KINDS`, read at each parse)."""
    known, attributes, children = set(_KNOWN_EXT), dict(_ATTRIBUTES), dict(_CHILDREN)
    for kind in kinds_with_tags():
        known.add(kind.tag)
        attributes.update(kind.attributes)
        children.update(kind.children)
    return known, attributes, children


#: Largest static toe / camber angle accepted on ``sus:wheel`` [rad] (10 deg).
MAX_ANGLE = math.radians(10.0)
#: Largest coordinate of a point or origin accepted [m]: a suspension is a few metres across
#: (a value in mm written where m is expected is refused).
MAX_COORDINATE = 100.0
#: Shortest steer axis and spring (distance between its two points at design) [m].
MIN_STEER_AXIS = 1e-3
_RPY_MAX = 2.0 * math.pi + 1e-9
_ENCODING_DECL = re.compile(rb"""^<\?xml[^>]*?encoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")


def _nearest(word: str, valid) -> str:
    """``" (did you mean 'x'?)"`` for the nearest valid word, or ``""``."""
    by_lower = {v.lower(): v for v in valid}
    best = difflib.get_close_matches(word.lower(), list(by_lower), n=1, cutoff=0.6)
    return f" (did you mean '{by_lower[best[0]]}'?)" if best else ""


def _rpy_matrix(rpy) -> list[list[float]]:
    """URDF roll-pitch-yaw -> rotation matrix ``Rz(y) Ry(p) Rx(r)``."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


def _mat_vec(m, v) -> tuple[float, float, float]:
    return tuple(m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] for i in range(3))


def _mat_mat(a, b) -> list[list[float]]:
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


class Reader:
    """Checked reading of one file's values: every failure is a :class:`FormatError` naming
    the file, the element and the value (the element kinds' readers use it too)."""

    def __init__(self, path: str):
        self.path = path
        self.known, self.attributes, self.children = _vocabulary()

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
            raise self.fail(
                f"{what} = {text!r} is not finite (NaN or inf): finite numbers only", element
            )
        return vals

    def bounded(
        self, text: str | None, n: int, what: str, element: str, lo: float, hi: float, unit: str
    ) -> tuple[float, ...]:
        """:meth:`floats` with every value in ``[lo, hi]``."""
        vals = self.floats(text, n, what, element)
        if not all(lo <= v <= hi for v in vals):
            raise self.fail(
                f"{what} = {text!r} is outside the valid range: each value in "
                f"[{lo:g}, {hi:g}]" + (f" {unit}" if unit else ""),
                element,
            )
        return vals

    def point(self, text: str | None, what: str, element: str) -> tuple[float, ...]:
        """A position [m], each coordinate within +-MAX_COORDINATE."""
        return self.bounded(text, 3, what, element, -MAX_COORDINATE, MAX_COORDINATE, "m")

    def rpy(self, text: str | None, what: str, element: str) -> tuple[float, ...]:
        """Roll-pitch-yaw [rad], each within +-2 pi."""
        return self.bounded(text, 3, what, element, -_RPY_MAX, _RPY_MAX, "rad (|angle| <= 2 pi)")

    def unit(self, v: tuple[float, ...], what: str, element: str) -> tuple[float, ...]:
        """``v`` normalized (refused when of zero length)."""
        return _unit(v, self, what, element)

    def suggest(self, word: str, valid) -> str:
        """``" (did you mean 'x'?)"`` for the nearest valid word, or ``""``."""
        return _nearest(word, valid)

    def check_ext(self, el: ET.Element, tag: str, element: str) -> None:
        """Refuse unknown, misplaced or repeated attributes and children of a ``sus:``
        element (recursively), suggesting the nearest valid name."""
        valid = self.attributes[tag]
        for key in el.attrib:
            if key not in valid:
                shown = key.replace(_NS, "sus:")
                raise self.fail(
                    f"unknown attribute '{shown}' on <sus:{tag}>{_nearest(shown, valid)} "
                    f"(valid: {', '.join(valid) or 'none'})",
                    element,
                )
        kids = self.children.get(tag, ())
        seen: set[str] = set()
        for ch in el:
            if not isinstance(ch.tag, str):
                continue
            ctag = ch.tag[len(_NS) :] if ch.tag.startswith(_NS) else None
            if ctag not in kids:
                shown = "sus:" + ctag if ctag else ch.tag.replace(_NS, "sus:")
                bare = ctag or ch.tag.rpartition("}")[2]
                hint = _nearest(bare, kids)
                raise self.fail(
                    f"unknown child element <{shown}> in <sus:{tag}>"
                    + (hint.replace("'", "'sus:", 1) if hint else "")
                    + f" (valid: {', '.join('sus:' + k for k in kids) or 'none'})",
                    element,
                )
            if ctag in seen:
                raise self.fail(f"<sus:{ctag}> is given twice in <sus:{tag}>", element)
            seen.add(ctag)
            self.check_ext(ch, ctag, element)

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
        bound: float | None = None,
        unit: str = "",
    ) -> float:
        """A number attribute; ``positive``: > 0; ``bound``: ``|value| <= bound`` [unit]."""
        raw = el.get(name)
        if raw is None:
            if default is None:
                raise self.fail(f"missing attribute '{name}'", element)
            return default
        (val,) = self.floats(raw, 1, name, element)
        if positive and not val > 0.0:
            valid = f" (valid: > 0 {unit})" if unit else ""
            raise self.fail(f"{name} = {val!r} must be positive{valid}", element)
        if bound is not None and not abs(val) <= bound:
            raise self.fail(
                f"{name} = {raw.strip()} {unit} is outside the valid range "
                f"[{-bound:.6g}, {bound:.6g}] {unit} (|{name}| <= {math.degrees(bound):g} deg)"
                if unit == "rad"
                else f"{name} = {raw.strip()} {unit} is outside the valid range "
                f"[{-bound:.6g}, {bound:.6g}] {unit}",
                element,
            )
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
        xyz = self.point(o.get("xyz", "0 0 0"), "origin xyz", element)
        rpy = self.rpy(o.get("rpy", "0 0 0"), "origin rpy", element)
        return xyz, rpy


def _unit(v: tuple[float, ...], rd: Reader, what: str, element: str) -> tuple[float, ...]:
    n = math.sqrt(sum(x * x for x in v))
    if n < 1e-12:
        raise rd.fail(f"{what} = {v} has zero length", element)
    return tuple(x / n for x in v)


def _visuals(rd: Reader, link_el: ET.Element, element: str) -> tuple[Visual, ...]:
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
            rgba = rd.bounded(color.get("rgba"), 4, "color rgba", element, 0.0, 1.0, "")
        if shape.tag == "cylinder":
            size = (
                rd.number(shape, "radius", element, positive=True, unit="m"),
                rd.number(shape, "length", element, positive=True, unit="m"),
            )
        elif shape.tag == "sphere":
            size = (rd.number(shape, "radius", element, positive=True, unit="m"),)
        elif shape.tag == "box":
            size = rd.floats(shape.get("size"), 3, "box size", element)
            if not all(v > 0.0 for v in size):
                raise rd.fail(f"box size = {shape.get('size')!r} m must be positive", element)
        else:
            continue  # meshes are not drawn by our viewer; they do not affect the model
        out.append(Visual(shape.tag, tuple(size), xyz, rpy, tuple(rgba)))
    return tuple(out)


def _no_duplicates(rd: Reader, kind: str, names: list[str]) -> None:
    """Refuse repeated names (linear time)."""
    dup = sorted(n for n, k in Counter(names).items() if k > 1)
    if dup:
        raise rd.fail(f"duplicate {kind} name(s) {dup[:20]}")


def _check_extension_elements(rd: Reader, root: ET.Element) -> None:
    """Every ``sus:`` element in its place, with known attributes and children only."""
    for parent in root.iter():
        if not isinstance(parent.tag, str) or parent.tag.startswith(_NS):
            continue  # sus: subtrees are checked from their top element
        for el in parent:
            if not isinstance(el.tag, str) or not el.tag.startswith(_NS):
                continue
            tag = el.tag[len(_NS) :]
            if parent is root and tag in rd.known:
                name = el.get("name")
                rd.check_ext(el, tag, f"sus:{tag}" + (f" '{name}'" if name else ""))
            elif parent.tag == "joint" and tag == "joint_type":
                rd.check_ext(el, tag, f"joint '{parent.get('name')}' sus:joint_type")
            elif parent is root:
                raise rd.fail(
                    f"unknown extension element <sus:{tag}>"
                    f"{_nearest(tag, rd.known).replace(chr(39), chr(39) + 'sus:', 1)} "
                    f"(known: {', '.join(sorted(rd.known))})"
                )
            else:
                raise rd.fail(
                    f"extension element <sus:{tag}> inside <{parent.tag}>: only "
                    "<sus:joint_type> goes inside a <joint>; the others are children of <robot>"
                )


class _LinkPoses:
    """World placement of every link at the design position (all joints at zero): the
    product of the joint origins from the root (kinematic joints keep the link frames)."""

    def __init__(self, joints: list[Joint], root: str):
        self._joint_of = {j.child: j for j in joints}
        self._pose = {root: ([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], (0.0,) * 3)}

    def pose(self, link: str):
        chain = []
        while link not in self._pose:
            chain.append(link)
            link = self._joint_of[link].parent
        for lk in reversed(chain):
            j = self._joint_of[lk]
            rot, pos = self._pose[j.parent]
            d = _mat_vec(rot, j.xyz)
            self._pose[lk] = (
                _mat_mat(rot, _rpy_matrix(j.rpy)),
                tuple(pos[i] + d[i] for i in range(3)),
            )
        return self._pose[chain[0] if chain else link]

    def point(self, link: str, xyz) -> tuple[float, float, float]:
        rot, pos = self.pose(link)
        d = _mat_vec(rot, xyz)
        return tuple(pos[i] + d[i] for i in range(3))


class ReadContext:
    """What an element kind's reader (``cls.read(rd, el, ctx)``) may look up.

    Attributes:
        ns: The ``sus:`` namespace prefix of tags (``"{urn:...}"``).
        need_link: ``need_link(name, element)``: a link name, checked.
        need_frame: ``need_frame(name, element)``: a ``sus:frame`` name, checked.
        frames: ``sus:frame`` by name.
        joint_names: Names of the tree joints.
        point: ``point(link, xyz)``: a link-local point's position at the design
            configuration [m].
        min_length: Shortest line of action between two points at design [m].
    """

    def __init__(self, ns, need_link, need_frame, frames, joint_names, poses) -> None:
        self.ns = ns
        self.need_link = need_link
        self.need_frame = need_frame
        self.frames = frames
        self.joint_names = joint_names
        self.point = poses.point
        self.min_length = MIN_STEER_AXIS


def _distance(a, b) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b, strict=True)))


def _check_encoding(data: bytes, rd: Reader) -> None:
    """Refuse bytes that the XML parser would misread: no declared encoding (or UTF-8
    declared) but not UTF-8; UTF-32 (the parser reads UTF-8, UTF-16 with its byte-order mark
    and the encodings an ``<?xml ... encoding=...?>`` declaration names)."""
    if data[:4] in (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff"):
        raise rd.fail("the file is UTF-32: save it as UTF-8 (or UTF-16 with a byte-order mark)")
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return  # UTF-16 with a byte-order mark: the parser reads it
    body = data[3:] if data[:3] == b"\xef\xbb\xbf" else data
    m = _ENCODING_DECL.match(body[:1024])
    declared = m.group(1).decode("ascii").lower().replace("_", "-") if m else None
    if declared not in (None, "utf-8", "utf8"):
        return  # the parser honours the declaration
    try:
        body.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = body.count(b"\n", 0, exc.start) + 1
        raise rd.fail(
            f"the file is not UTF-8 (byte 0x{body[exc.start]:02x} on line {line}); UTF-8 is "
            "needed unless the XML declaration names the encoding, e.g. "
            '<?xml version="1.0" encoding="ISO-8859-1"?>'
        ) from None


def parse_spec(text: str | bytes, *, path: str = "<string>") -> SuspensionSpec:
    """Parse URDF text with ``sus:`` extensions into a validated spec.

    Args:
        text: The XML document: text, or the file's bytes (then the encoding its
            ``<?xml ... encoding=...?>`` declaration names is honoured, UTF-8 without one;
            UTF-16 with a byte-order mark is read too).
        path: Where it came from, for error messages.

    Raises:
        FormatError: malformed XML, a file not in its declared encoding (UTF-8 by default),
            missing, unknown or misspelled elements and attributes, unknown link/joint/frame
            names, non-positive stiffness, NaN, values outside their range, a link with two
            parents, a steer axis of zero length, no wheel, ...
    """
    rd = Reader(path)
    if isinstance(text, bytes):
        _check_encoding(text, rd)
    try:
        # expat, as ElementTree uses it: external entities are not fetched and entity
        # expansion is bounded (billion laughs refused); bytes keep the declared encoding.
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise rd.fail(f"not well-formed XML ({exc})") from None
    except LookupError as exc:  # an encoding the declaration names but Python does not know
        raise rd.fail(f"the XML declaration names an {exc}: save the file as UTF-8") from None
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
    _no_duplicates(rd, "link", link_names)
    link_set = set(link_names)

    def need_link(lname: str, element: str) -> str:
        if lname not in link_set:
            shown = ", ".join(link_names[:20]) + (", ..." if len(link_names) > 20 else "")
            raise rd.fail(
                f"unknown link '{lname}'{_nearest(lname, link_names)} (links: {shown})", element
            )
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
    _no_duplicates(rd, "joint", jnames)
    jname_set = set(jnames)
    roots = [n for n in link_names if n not in children]
    if len(roots) != 1:
        raise rd.fail(f"the links must form one tree with one root; roots found: {roots[:20]}")
    # cycle check: walk up from each link, stopping at links already known to reach the root
    parent_of = {j.child: j.parent for j in joints}
    reaches_root: set[str] = {roots[0]}
    for lname in link_names:
        path_up, cur = [], lname
        on_path: set[str] = set()
        while cur not in reaches_root:
            if cur in on_path or cur not in parent_of:
                raise rd.fail(f"the joints form a cycle through link '{lname}'")
            on_path.add(cur)
            path_up.append(cur)
            cur = parent_of[cur]
        reaches_root.update(path_up)

    _check_extension_elements(rd, root)

    frames: list[Frame] = []
    for el in root.findall(_NS + "frame"):
        fname = rd.attr(el, "name", "<sus:frame>")
        element = f"sus:frame '{fname}'"
        frames.append(
            Frame(
                fname,
                need_link(rd.attr(el, "link", element), element),
                rd.point(el.get("xyz", "0 0 0"), "xyz", element),
                rd.rpy(el.get("rpy", "0 0 0"), "rpy", element),
            )
        )
    frames_by_name = {f.name: f for f in frames}
    frame_names = frames_by_name.keys()

    def need_frame(fname: str, element: str) -> str:
        if fname not in frame_names:
            raise rd.fail(
                f"unknown frame '{fname}'{_nearest(fname, frame_names)} (declare it with "
                "<sus:frame>)",
                element,
            )
        return fname

    pose = _LinkPoses(joints, roots[0])
    ctx = ReadContext(_NS, need_link, need_frame, frames_by_name, jnames, pose)
    fields: dict[str, list] = {}  # the registered element kinds read their own elements
    for cls in kinds_with_tags():
        items = [cls.read(rd, el, ctx) for el in root.findall(_NS + cls.tag)]
        if cls.named:
            _no_duplicates(rd, f"sus:{cls.tag}", [it.name for it in items])
        fields.setdefault(cls.spec_field, []).extend(items)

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
        rd.number(el, "tyre_radius", element, positive=True, default=0.3, unit="m"),
        1 if side_txt == "right" else -1,
        rd.number(el, "static_toe", element, default=0.0, bound=MAX_ANGLE, unit="rad"),
        rd.number(el, "static_camber", element, default=0.0, bound=MAX_ANGLE, unit="rad"),
    )

    steer_els = root.findall(_NS + "steer_axis")
    if len(steer_els) > 1:
        raise rd.fail(f"at most one <sus:steer_axis>, found {len(steer_els)}")
    steer = None  # none, or mode="instantaneous": the instantaneous screw axis (with a rack)
    if steer_els:
        el = steer_els[0]
        element = "sus:steer_axis"
        mode = el.get("mode", "fixed")
        if mode not in ("fixed", "instantaneous"):
            raise rd.fail(f"mode = '{mode}' must be 'fixed' or 'instantaneous'", element)
        if mode == "instantaneous" and len(el):
            raise rd.fail(
                "mode = 'instantaneous' takes no lower/upper points (the axis is the upright's "
                "instantaneous screw axis under rack motion): remove them or use mode='fixed'",
                element,
            )
        if mode == "instantaneous" and not root.findall(_NS + "rack"):
            raise rd.fail("mode = 'instantaneous' needs a <sus:rack> to steer with", element)
    if steer_els and steer_els[0].get("mode", "fixed") == "fixed":
        lo = rd.child(el, _NS + "lower", element)
        up = rd.child(el, _NS + "upper", element)
        steer = SteerAxis(
            need_link(rd.attr(lo, "link", element), element),
            rd.point(lo.get("xyz", "0 0 0"), "lower xyz", element),
            need_link(rd.attr(up, "link", element), element),
            rd.point(up.get("xyz", "0 0 0"), "upper xyz", element),
        )
        length = _distance(
            pose.point(steer.lower_link, steer.lower_xyz),
            pose.point(steer.upper_link, steer.upper_xyz),
        )
        if not length >= MIN_STEER_AXIS:
            raise rd.fail(
                f"the lower and upper points are {round(length * 1e3, 4):g} mm apart at the "
                f"design position: a steer axis needs them at least {MIN_STEER_AXIS * 1e3:g} mm "
                "apart",
                element,
            )
    hardpoints = []
    for el in root.findall(_NS + "hardpoint"):
        hname = rd.attr(el, "name", "<sus:hardpoint>")
        element = f"sus:hardpoint '{hname}'"
        hardpoints.append(
            Hardpoint(
                hname,
                need_link(rd.attr(el, "link", element), element),
                rd.point(el.get("xyz", "0 0 0"), "xyz", element),
            )
        )

    racks = root.findall(_NS + "rack")
    if len(racks) > 1:
        raise rd.fail(f"at most one <sus:rack>, found {len(racks)}")
    rack = None
    if racks:
        rack = rd.attr(racks[0], "joint", "sus:rack")
        if rack not in jname_set:
            raise rd.fail(f"unknown joint '{rack}'{_nearest(rack, jnames)}", "sus:rack")
        if next(j for j in joints if j.name == rack).type != "prismatic":
            raise rd.fail(f"joint '{rack}' must be prismatic (the rack slides)", "sus:rack")

    for kind, items in (("frame", frames), ("hardpoint", hardpoints)):
        _no_duplicates(rd, f"sus:{kind}", [it.name for it in items])

    return SuspensionSpec(
        name=name,
        path=path,
        root=roots[0],
        links=tuple(links),
        joints=tuple(joints),
        frames=tuple(frames),
        wheel=wheel,
        steer_axis=steer,
        hardpoints=tuple(hardpoints),
        rack=rack,
        **{field: tuple(items) for field, items in fields.items()},
    )


def load_spec(path: str | Path) -> SuspensionSpec:
    """Read and validate a suspension file.

    Raises:
        FormatError: the file is missing, unreadable or invalid (see :func:`parse_spec`).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise FormatError(f"cannot read file ({exc.strerror})", path=str(p)) from None
    return parse_spec(data, path=str(p))
