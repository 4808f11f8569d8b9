"""What a ``sus:hardpoint`` names: the URDF entities at that point, and how to move it.

A hardpoint (``<sus:hardpoint name link xyz>``) is a point of the vehicle at the design position:
its link and link-local ``xyz`` give its vehicle-frame position (this project's axes: x
rearward, y outboard, z up). It *binds* every entity of the file whose point coincides with it
there (within :data:`BIND_TOLERANCE`), on whichever link:

==========================  ===========================================================
entity at the point         what moving the hardpoint by ``d`` (vehicle axes) does
==========================  ===========================================================
tree joint origin           the joint origin moves by ``d`` in its parent link
                            (``joint:<name>``) and, unless the joint is ``fixed``, the
                            child link's geometry moves by ``-d`` against the joint
                            (``child:<name>``): the point moves on both bodies, the child
                            link's other points stay where they are
``fixed`` joint origin      the child link moves with it as a whole (e.g. the wheel
                            with its centre)
``floating`` joint origin   nothing: a free-flyer's reference is no point of the
                            mechanism (the bushing frames there are bound instead)
ball closure point          that side's point on its body (``closure:<name>:A|B``)
``sus:frame`` of a bushing  the frame's point on its link (``frame:<name>``): a bushing
                            point moves its frames on both sides
spring seat                 ``spring:<name>:A|B``
end of a two-point element  ``<kind>:<name>:A|B`` (a bump or rebound stop:
                            ``bump_stop:<name>:A|B``); the stop's contact length stays,
                            so its clearance changes with the ends' distance (as a
                            spring's free length stays and its preload changes)
steer-axis point            ``steer:lower|upper``
wheel centre                ``wheel``
==========================  ===========================================================

Entities on a link that hangs from a bound ``fixed`` joint move with it and are not bound again.
Joint axes keep their direction (a slide moved across its axis moves parallel). A hardpoint
that binds nothing is refused where it is used (:func:`bind_hardpoint`).

One implementation serves two uses: :meth:`HardpointBinding.sites` gives the parameter sites
of a tolerance variable on a hardpoint coordinate (exact sensitivities, eq. 15) and
:func:`move_hardpoint` the edited suspension (``macpherson batch`` overrides), the same motion
written into the file's coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
import pinocchio as pin

from macpherson.description.parameter_site import ParameterSite
from macpherson.description.spec import SuspensionSpec
from macpherson.exceptions import ModelError

__all__ = [
    "BIND_TOLERANCE",
    "HardpointBinding",
    "design_placements",
    "hardpoint_position",
    "bind_hardpoint",
    "unbound_hardpoints",
    "two_point_elements",
    "label_warnings",
    "move_hardpoint",
]

#: Distance [m] within which an entity coincides with a hardpoint at the design position.
BIND_TOLERANCE = 1e-6


def _se3(xyz, rpy) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*map(float, rpy)), np.asarray(xyz, float))


def design_placements(spec: SuspensionSpec) -> dict[str, pin.SE3]:
    """Every link's frame in vehicle axes at the design position (all joints at zero)."""
    out = {spec.root: pin.SE3.Identity()}
    pending = list(spec.joints)
    while pending:
        left = [j for j in pending if j.parent not in out]
        if len(left) == len(pending):  # pragma: no cover - the parser checks the tree
            raise ModelError(f"{spec.path}: joints {[j.name for j in left]} are not connected")
        for j in pending:
            if j.parent in out:
                out[j.child] = out[j.parent] * _se3(j.xyz, j.rpy)
        pending = left
    return out


def _hardpoint(spec: SuspensionSpec, name: str):
    for h in spec.hardpoints:
        if h.name == name:
            return h
    have = ", ".join(h.name for h in spec.hardpoints) or "none"
    raise ModelError(f"{spec.path}: no sus:hardpoint '{name}' (hardpoints: {have})")


def hardpoint_position(spec: SuspensionSpec, name: str) -> np.ndarray:
    """Vehicle-frame position [m] of hardpoint ``name`` at the design position.

    Raises:
        ModelError: no such hardpoint.
    """
    h = _hardpoint(spec, name)
    return design_placements(spec)[h.link].act(np.asarray(h.xyz, float))


def two_point_elements(spec: SuspensionSpec) -> tuple:
    """The registered elements of ``spec.elements`` between two link-local points
    (``link_a``/``point_a``, ``link_b``/``point_b``: bump and rebound stops), whose ends a
    hardpoint binds as ``<kind>:<name>:A|B``."""
    return tuple(
        e
        for e in spec.elements
        if all(hasattr(e, k) for k in ("kind", "name", "link_a", "point_a", "link_b", "point_b"))
    )


def _entities(spec: SuspensionSpec):
    """Every point entity: (target, link of its coordinates, link-local point, sign)."""
    bushing_frames = {f for b in spec.bushings for f in (b.frame_a, b.frame_c)}
    for j in spec.joints:
        if j.type == "floating":
            continue
        yield f"joint:{j.name}", j.parent, j.xyz, 1.0
        if j.type != "fixed":
            yield f"child:{j.name}", j.child, (0.0, 0.0, 0.0), -1.0
    for c in spec.closures:
        yield f"closure:{c.name}:A", c.body_a, c.p_ap, 1.0
        yield f"closure:{c.name}:B", c.body_b, c.p_bq, 1.0
    for f in spec.frames:
        if f.name in bushing_frames:
            yield f"frame:{f.name}", f.link, f.xyz, 1.0
    for s in spec.springs:
        yield f"spring:{s.name}:A", s.link_a, s.point_a, 1.0
        yield f"spring:{s.name}:B", s.link_b, s.point_b, 1.0
    for e in two_point_elements(spec):
        yield f"{e.kind}:{e.name}:A", e.link_a, e.point_a, 1.0
        yield f"{e.kind}:{e.name}:B", e.link_b, e.point_b, 1.0
    if spec.steer_axis is not None:
        sa = spec.steer_axis
        yield "steer:lower", sa.lower_link, sa.lower_xyz, 1.0
        yield "steer:upper", sa.upper_link, sa.upper_xyz, 1.0
    if spec.wheel is not None:
        yield "wheel", spec.wheel.link, (0.0, 0.0, 0.0), 1.0


@dataclass(frozen=True)
class HardpointBinding:
    """The entities a hardpoint binds.

    Attributes:
        name: The hardpoint.
        link: Its link.
        point: Its vehicle-frame position at the design position [m].
        targets: Parameter-site targets (:class:`~macpherson.model.model.ParameterSite`) moved with
            it, with the sign of their motion (``-1``: a child link's geometry moved against
            its joint).
    """

    name: str
    link: str
    point: tuple[float, float, float]
    targets: tuple[tuple[str, float], ...]

    def sites(self, prefix: str, direction) -> tuple[ParameterSite, ...]:
        """Prismatic parameter sites moving the point along ``direction`` (vehicle axes, unit)
        on every bound entity; one coordinate, the same value on each site."""
        d = np.asarray(direction, float)
        d = d / np.linalg.norm(d)
        return tuple(
            ParameterSite(
                f"{prefix}@{t}", t, "prismatic", tuple(float(x) for x in s * d), "vehicle"
            )
            for t, s in self.targets
        )


def bind_hardpoint(spec: SuspensionSpec, name: str) -> HardpointBinding:
    """The entities hardpoint ``name`` binds (module docstring).

    Raises:
        ModelError: no such hardpoint, or one that coincides with nothing that can move.
    """
    h = _hardpoint(spec, name)
    world = design_placements(spec)
    p = world[h.link].act(np.asarray(h.xyz, float))
    found = [
        (t, link)
        for t, link, xyz, _ in _entities(spec)
        if np.linalg.norm(world[link].act(np.asarray(xyz, float)) - p) <= BIND_TOLERANCE
    ]
    signs = {t: s for t, _, _, s in _entities(spec)}
    # links carried rigidly by a bound fixed joint move with it: their entities are not bound
    fixed_children = {
        j.child: j.name
        for j in spec.joints
        if j.type == "fixed" and (f"joint:{j.name}", j.parent) in found
    }
    rigid, grew = set(fixed_children), True
    while grew:
        grew = False
        for j in spec.joints:
            if j.type == "fixed" and j.parent in rigid and j.child not in rigid:
                rigid.add(j.child)
                grew = True
    targets = tuple((t, signs[t]) for t, link in found if link not in rigid)
    if not targets:
        mm = ", ".join(f"{x * 1e3:.3f}" for x in p)
        raise ModelError(
            f"{spec.path}: sus:hardpoint '{name}' (link '{h.link}', at ({mm}) mm in vehicle "
            "axes) coincides with no joint origin, closure point, bushing frame, spring seat, "
            "stop end, "
            f"steer-axis point or wheel centre within {BIND_TOLERANCE * 1e3:g} mm: it is a label "
            "only and cannot be moved"
        )
    return HardpointBinding(name, h.link, tuple(float(x) for x in p), targets)


def unbound_hardpoints(spec: SuspensionSpec) -> tuple[str, ...]:
    """Names of the hardpoints that bind nothing (labels only)."""
    return tuple(name for name, _ in _label_messages(spec))


@lru_cache(maxsize=16)
def _label_messages(spec: SuspensionSpec) -> tuple[tuple[str, str], ...]:
    out = []
    for h in spec.hardpoints:
        try:
            bind_hardpoint(spec, h.name)
        except ModelError as exc:
            out.append((h.name, str(exc)))
    return tuple(out)


def label_warnings(spec: SuspensionSpec) -> tuple[str, ...]:
    """One warning per hardpoint that binds nothing: moving it in the file moves nothing (a
    sweep reports them with its physical-check warnings)."""
    return tuple(
        f"{msg} (moving it in the file changes nothing: put it exactly at the entity it names)"
        for _, msg in _label_messages(spec)
    )


def move_hardpoint(spec: SuspensionSpec, name: str, delta) -> SuspensionSpec:
    """The suspension with hardpoint ``name`` moved by ``delta`` [m, vehicle axes] on every
    entity it binds: the file's coordinates edited as a designer would edit the URDF
    (joint origins in their parent, the child link's own coordinates compensated, closure
    points, bushing frames, spring seats, the ends of two-point elements (bump stops, their
    contact length kept), steer-axis points, the hardpoints and the child link's visuals), so
    every loop stays closed at the design position.

    Raises:
        ModelError: as :func:`bind_hardpoint`; a wheel centre bound without its link's joint.
    """
    b = bind_hardpoint(spec, name)
    world = design_placements(spec)
    d = np.asarray(delta, float)

    def local(link: str, sign: float) -> np.ndarray:
        return sign * (world[link].rotation.T @ d)

    shift: dict[tuple, np.ndarray] = {}

    def add(key: tuple, v: np.ndarray) -> None:
        shift[key] = shift.get(key, np.zeros(3)) + v

    compensated = {spec.joint(t[6:]).child for t, _ in b.targets if t.startswith("child:")}
    two_point = two_point_elements(spec)
    by_key = {(e.kind, e.name): e for e in two_point}
    for t, _ in b.targets:
        kind, _, rest = t.partition(":")
        if kind == "joint":
            add(("joint", rest), local(spec.joint(rest).parent, 1.0))
        elif kind == "child":
            pass  # below: the child link's own coordinates
        elif kind == "closure":
            cname, side = rest[:-2], rest[-1]
            c = next(c for c in spec.closures if c.name == cname)
            add(("closure", cname, side), local(c.body_a if side == "A" else c.body_b, 1.0))
        elif kind == "frame":
            add(("frame", rest), local(spec.frame(rest).link, 1.0))
        elif kind == "spring":
            sname, side = rest[:-2], rest[-1]
            s = next(s for s in spec.springs if s.name == sname)
            add(("spring", sname, side), local(s.link_a if side == "A" else s.link_b, 1.0))
        elif (kind, rest[:-2]) in by_key:
            ename, side = rest[:-2], rest[-1]
            e = by_key[kind, ename]
            add((kind, ename, side), local(e.link_a if side == "A" else e.link_b, 1.0))
        elif kind == "steer":
            sa = spec.steer_axis
            add(("steer", rest), local(sa.lower_link if rest == "lower" else sa.upper_link, 1.0))
        elif spec.wheel.link not in compensated:  # the wheel centre is its link's origin
            raise ModelError(
                f"{spec.path}: hardpoint '{name}' is the wheel centre (origin of link "
                f"'{spec.wheel.link}') but not its joint's origin: move the joint instead"
            )
    for h_i, h in enumerate(spec.hardpoints):
        at = np.linalg.norm(world[h.link].act(np.asarray(h.xyz, float)) - np.asarray(b.point))
        if at <= BIND_TOLERANCE:
            add(("hardpoint", h_i), local(h.link, 1.0))
    for link in compensated:  # the child link's own coordinates move back by d
        v = local(link, -1.0)
        for j in spec.joints:
            if j.parent == link:
                add(("joint", j.name), v)
        for c in spec.closures:
            for side, body in (("A", c.body_a), ("B", c.body_b)):
                if body == link:
                    add(("closure", c.name, side), v)
        for f in spec.frames:
            if f.link == link:
                add(("frame", f.name), v)
        for s in spec.springs:
            for side, lk in (("A", s.link_a), ("B", s.link_b)):
                if lk == link:
                    add(("spring", s.name, side), v)
        for e in two_point:
            for side, lk in (("A", e.link_a), ("B", e.link_b)):
                if lk == link:
                    add((e.kind, e.name, side), v)
        if spec.steer_axis is not None:
            if spec.steer_axis.lower_link == link:
                add(("steer", "lower"), v)
            if spec.steer_axis.upper_link == link:
                add(("steer", "upper"), v)
        for h_i, h in enumerate(spec.hardpoints):
            if h.link == link:
                add(("hardpoint", h_i), v)
        for k, _ in enumerate(spec.link(link).visuals):
            add(("visual", link, k), v)

    def moved(xyz, key: tuple) -> tuple[float, float, float]:
        v = np.asarray(xyz, float) + shift.get(key, np.zeros(3))
        return (float(v[0]), float(v[1]), float(v[2]))

    sa = spec.steer_axis
    return replace(
        spec,
        joints=tuple(replace(j, xyz=moved(j.xyz, ("joint", j.name))) for j in spec.joints),
        closures=tuple(
            replace(
                c,
                p_ap=moved(c.p_ap, ("closure", c.name, "A")),
                p_bq=moved(c.p_bq, ("closure", c.name, "B")),
            )
            for c in spec.closures
        ),
        frames=tuple(replace(f, xyz=moved(f.xyz, ("frame", f.name))) for f in spec.frames),
        springs=tuple(
            replace(
                s,
                point_a=moved(s.point_a, ("spring", s.name, "A")),
                point_b=moved(s.point_b, ("spring", s.name, "B")),
            )
            for s in spec.springs
        ),
        elements=tuple(
            replace(
                e,
                point_a=moved(e.point_a, (e.kind, e.name, "A")),
                point_b=moved(e.point_b, (e.kind, e.name, "B")),
            )
            if e in two_point
            else e
            for e in spec.elements
        ),
        steer_axis=None
        if sa is None
        else replace(
            sa,
            lower_xyz=moved(sa.lower_xyz, ("steer", "lower")),
            upper_xyz=moved(sa.upper_xyz, ("steer", "upper")),
        ),
        hardpoints=tuple(
            replace(h, xyz=moved(h.xyz, ("hardpoint", i))) for i, h in enumerate(spec.hardpoints)
        ),
        links=tuple(
            replace(
                lk,
                visuals=tuple(
                    replace(vis, xyz=moved(vis.xyz, ("visual", lk.name, k)))
                    for k, vis in enumerate(lk.visuals)
                ),
            )
            for lk in spec.links
        ),
    )
