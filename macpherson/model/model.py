"""Build the Pinocchio model of a suspension and our force elements and closures.

The only module that builds Pinocchio models. :func:`build_model` turns a
:class:`~macpherson.description.spec.SuspensionSpec` into an immutable :class:`SuspensionModel`
(Pinocchio ``Model`` + loop closures + bushings + springs + wheel + steer axis, every attachment
expressed as *(joint index, placement in the joint frame)*); :meth:`SuspensionModel.create_data`
makes the reusable workspace.

Two modes, as Adams/Car's kinematic/compliant switch:

* ``compliant`` (default): every body on bushings hangs from its partner on a free-flyer;
  the bushings' six-axis stiffness holds it.
* ``kinematic``: each bushing is replaced by the ideal joint it declares
  (``sus:kinematic_joint``): a revolute or spherical tree joint where its body hangs from its
  partner on a floating joint, otherwise a ball loop closure; bushings carry no force; joints
  named in ``sus:kinematic_lock`` are held.

:func:`build_model` refuses an over-constrained mechanism: at the design position the loop
closures' rows of the constraint Jacobian must be independent (SVD rank), in compliant mode also
with every bushing replaced by its kinematic joint, and the wheel centre must be free to travel
(:func:`check_constraint_rank`).

Design variables (see :mod:`macpherson.description.tolerances`) that move joints or points are
inserted as
*parameter joints*: extra Pinocchio joints held at zero, so that the derivatives of every
residual with respect to a design variable are columns of the same Jacobians and tangents as
the derivatives with respect to the configuration.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from macpherson.description.parameter_site import ParameterSite
from macpherson.description.spec import SuspensionSpec
from macpherson.elements import KINDS
from macpherson.elements.ball_closure import ClosureModel
from macpherson.elements.base import Attachment, BuildContext
from macpherson.elements.bushing import BushingModel
from macpherson.elements.spring import SpringModel
from macpherson.exceptions import AssemblyError, ModelError

__all__ = [
    "MODES",
    "Attachment",
    "ParameterSite",  # defined in macpherson.description.parameter_site, re-exported
    "SuspensionModel",
    "SuspensionData",
    "build_model",
    "check_constraint_rank",
]

MODES = ("compliant", "kinematic")
#: Largest gap [m] of a loop closure at the design geometry (the file's points are given to
#: about 1e-7 m).
CLOSURE_TOLERANCE = 1e-6
#: Relative tolerance on the singular values of the constraint Jacobian (to its largest one)
#: under which a constraint row counts as dependent on the others.
RANK_TOLERANCE = 1e-9


def _se3(xyz, rpy) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*map(float, rpy)), np.asarray(xyz, float))


def _static_rotation(toe: float, camber: float, side: int) -> np.ndarray:
    """Rotation taking the nominal outboard spin axis to one with the given static toe and
    camber (conventions of :mod:`macpherson.conventions`)."""
    # toe-in: outboard end of the spin axis turns forward (-x) for a right wheel.
    rz = pin.utils.rotate("z", side * toe)
    # camber top-out: outboard end of the spin axis dips (-z) for a right wheel.
    rx = pin.utils.rotate("x", -side * camber)
    return rz @ rx


@dataclass(frozen=True, eq=False)
class SuspensionModel:
    """Immutable description of a suspension ready for analysis.

    Attributes:
        spec: The description it was built from.
        mode: ``"compliant"`` or ``"kinematic"``.
        model: The Pinocchio model (gravity zero: the analysis is quasi-static with external
            loads only at the wheel).
        q0: Configuration at the design geometry (every joint at zero).
        active: Tangent indices of the free coordinates (neither parameter nor locked).
        parameters: Tangent index of each parameter joint, in ``parameter_sites`` order.
        elements: Per-instance models of every registered element kind present
            (:data:`macpherson.elements.KINDS` order), read-only mapping kind -> tuple;
            ``closures``, ``bushings``, ``springs`` are its ball-closure, bushing and spring
            entries.
        wheel_centre: Wheel-centre frame (its origin is the wheel centre).
        spin_axis: Outboard spin axis in the wheel-centre joint frame (unit).
        steer_lower, steer_upper: Steer-axis points (the wheel centre, twice, without a fixed
            axis).
        contact_patch: The contact patch centre at the design configuration, as a point
            fixed in the wheel (where static load events apply their forces).
        link_frames: Every link's attachment (joint and link frame in the joint frame).
        tyre_radius: [m]; side: +1 right wheel, -1 left.
        steer_mode: ``"fixed"``: the steer axis of ``sus:steer_axis`` (two points fixed in
            bodies); ``"instantaneous"``: the upright's instantaneous screw axis under rack
            motion (no fixed axis, a rack); ``None``: no steering (no axis, no rack): no
            steer-axis characteristics.
    """

    spec: SuspensionSpec
    mode: str
    model: pin.Model
    q0: np.ndarray
    active: np.ndarray
    parameters: np.ndarray
    parameter_sites: tuple[ParameterSite, ...]
    elements: Mapping[str, tuple]
    wheel_centre: Attachment
    spin_axis: np.ndarray
    steer_lower: Attachment
    steer_upper: Attachment
    contact_patch: Attachment
    link_frames: dict = field(repr=False)
    tyre_radius: float = 0.3
    side: int = 1
    steer_mode: str | None = "fixed"
    kernel: object = field(default=None, repr=False)

    def __post_init__(self) -> None:
        from macpherson.solve.assembly import Kernel

        object.__setattr__(self, "kernel", Kernel(self))

    @property
    def closures(self) -> tuple[ClosureModel, ...]:
        """Ball loop closures (the file's, then the kinematic joints of bushings)."""
        return self.elements.get("ball_closure", ())

    @property
    def bushings(self) -> tuple[BushingModel, ...]:
        """Bushings (none in kinematic mode)."""
        return self.elements.get("bushing", ())

    @property
    def springs(self) -> tuple[SpringModel, ...]:
        """Coil springs."""
        return self.elements.get("spring", ())

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def n_active(self) -> int:
        return int(self.active.size)

    @property
    def n_constraints(self) -> int:
        """Closure rows plus the wheel-travel driving constraint."""
        return 3 * len(self.closures) + 1

    def attachment(self, link: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> Attachment:
        """Attachment of a link-local point/frame."""
        if link not in self.link_frames:
            raise ModelError(f"unknown link '{link}' in {self.spec.path}")
        j, m = self.link_frames[link]
        return Attachment(j, m * _se3(xyz, rpy))

    def create_data(self) -> SuspensionData:
        """A fresh workspace for this model (create one per thread/process)."""
        return SuspensionData(self)


class SuspensionData:
    """Reusable workspace: Pinocchio ``Data``, external-force vector, KKT matrix storage.

    Create it with :meth:`SuspensionModel.create_data` once the model is final.
    """

    def __init__(self, model: SuspensionModel):
        self.model = model
        self.data = model.model.createData()
        self.fext = pin.StdVec_Force()
        for _ in range(model.model.njoints):
            self.fext.append(pin.Force.Zero())
        n = model.n_active + model.n_constraints
        self.kkt = np.zeros((n, n), order="F")
        self.lu = None  # LU factors of the last KKT matrix (scipy lapack dgetrf output)
        self.piv = None
        #: ``(q, jw, rot, tr)``: the kinematic inputs gathered at configurations ``q`` by the
        #: last sweep asked to keep them (read-only; see :meth:`kinematics_at`), or None.
        self.kinematics = None

    def keep_kinematics(self, q, jw, rot, tr) -> None:
        """Keep the kinematic inputs ``jw, rot, tr`` gathered at configurations ``q`` (read-
        only copies of ``q``; the arrays themselves made read-only)."""
        kept = (np.array(q), jw, rot, tr)
        for a in kept:
            a.flags.writeable = False
        self.kinematics = kept

    def kinematics_at(self, q):
        """The kept ``(jw, rot, tr)`` when they were gathered at exactly ``q``, else None."""
        kept = self.kinematics
        if kept is None or kept[0].shape != np.shape(q) or not np.array_equal(kept[0], q):
            return None
        return kept[1:]


def build_model(
    spec: SuspensionSpec,
    *,
    mode: str = "compliant",
    parameter_sites: tuple[ParameterSite, ...] | list[ParameterSite] = (),
    require_closed: bool = True,
) -> SuspensionModel:
    """Build the analysis model of a suspension and check that it is not over-constrained.

    Args:
        spec: Parsed description.
        mode: ``"compliant"`` (bushings elastic) or ``"kinematic"`` (ideal joints).
        parameter_sites: Design-variable sites to insert as parameter joints.
        require_closed: Check that every loop closure is closed at the design geometry (see
            :func:`_build`).

    Raises:
        ModelError: as :func:`_build`; and a redundant loop closure (its constraint rows
            depend on those of the closures before it at the design position), in this mode
            or, for the closures of the file in compliant mode, with every bushing replaced
            by its ``sus:kinematic_joint`` (a ball joint fighting the bushings); or loop
            closures that leave the wheel no vertical travel.
    """
    sm = _build(spec, mode=mode, parameter_sites=parameter_sites, require_closed=require_closed)
    check_constraint_rank(sm)
    if mode == "compliant" and spec.closures:
        try:
            ideal = _build(spec, mode="kinematic", require_closed=False)
        except (ModelError, AssemblyError):
            ideal = None  # the file declares no complete kinematic idealisation
        if ideal is not None:
            check_constraint_rank(ideal, idealised=True)
    return sm


def _point_rows(model: pin.Model, data: pin.Data, att: Attachment, active: np.ndarray):
    """World Jacobian (3, n_active) of an attachment point [m per unit of coordinate]."""
    # (6, nv) whatever nv: Pinocchio returns a (6,) vector for a single coordinate
    jw = np.asarray(pin.getJointJacobian(model, data, att.joint, pin.WORLD)).reshape(6, -1)
    p = data.oMi[att.joint].act(att.point)
    return (jw[:3] - pin.skew(p) @ jw[3:])[:, active]


def _rank(rows: np.ndarray, scale: float) -> int:
    if rows.size == 0:
        return 0
    s = np.linalg.svd(rows, compute_uv=False)
    return int(np.sum(s > RANK_TOLERANCE * scale))


def check_constraint_rank(sm: SuspensionModel, *, idealised: bool = False) -> None:
    """Refuse redundant loop closures at the design position (rank of the constraint
    Jacobian over the free coordinates, by SVD with a relative tolerance).

    A closure is redundant when some of its three rows are linear combinations of the rows
    of the closures before it (file order); the driving constraint (wheel-centre height)
    must be independent of the closures, or the wheel cannot travel.

    Args:
        sm: A built model.
        idealised: ``sm`` is the kinematic idealisation of a compliant model: its bushing
            closures (``kinematic:*``) are the structure and come first, and only the file's
            closures are blamed; the driving constraint is not checked (bushings may be
            meant to deflect).

    Raises:
        ModelError: naming the redundant closure(s) and the number of dependent rows.
    """
    model, data = sm.model, sm.model.createData()
    pin.computeJointJacobians(model, data, sm.q0)
    rows = {
        c.name: _point_rows(model, data, c.a, sm.active) - _point_rows(model, data, c.b, sm.active)
        for c in sm.closures
    }
    # bushings' spherical kinematic joints are the structure: first, blamed last
    order = [c.name for c in sm.closures if c.name.startswith("kinematic:")] + [
        c.name for c in sm.closures if not c.name.startswith("kinematic:")
    ]
    drive = _point_rows(model, data, sm.wheel_centre, sm.active)[2:3]
    stack = np.vstack([rows[n] for n in order] + ([] if idealised else [drive]))
    scale = float(np.linalg.norm(stack, 2)) if stack.size else 1.0
    if _rank(stack, scale) == stack.shape[0]:
        return  # the usual case: one SVD
    where = sm.spec.path
    redundant, rank = [], 0
    for k, n in enumerate(order):
        r = _rank(np.vstack([rows[m] for m in order[: k + 1]]), scale)
        if r < rank + 3 and not (idealised and n.startswith("kinematic:")):
            what = (
                f"the spherical sus:kinematic_joint of bushing '{n[len('kinematic:') :]}'"
                if n.startswith("kinematic:")
                else f"sus:ball_constraint '{n}'"
            )
            redundant.append(f"{what} ({rank + 3 - r} of its 3 rows)")
        rank = r
    how = (
        " with every bushing replaced by its sus:kinematic_joint (a ball joint that fights "
        "the bushings)"
        if idealised
        else f" in {sm.mode} mode"
    )
    if redundant:
        raise ModelError(
            f"{where}: over-constrained{how}: {', '.join(redundant)} only repeat(s) "
            "constraints of the joints and closures before it at the design position "
            f"(constraint Jacobian rank {rank} of {3 * len(order)} rows): remove the "
            "redundant closure or free a joint"
        )
    if not idealised:
        alone = float(np.linalg.norm(drive)) <= RANK_TOLERANCE * scale
        by = (
            f"the joints leave the wheel centre (link '{sm.spec.wheel.link}')"
            if alone or not order
            else f"the loop closures {', '.join(repr(n) for n in order)} leave the wheel centre"
        )
        raise ModelError(
            f"{where}: {by} no vertical travel in "
            f"{sm.mode} mode at the design position: the wheel cannot be driven through its "
            "travel"
        )


def _build(
    spec: SuspensionSpec,
    *,
    mode: str = "compliant",
    parameter_sites: tuple[ParameterSite, ...] | list[ParameterSite] = (),
    require_closed: bool = True,
) -> SuspensionModel:
    """Build the analysis model of a suspension (no rank check).

    Args:
        spec: Parsed description.
        mode: ``"compliant"`` (bushings elastic) or ``"kinematic"`` (ideal joints).
        parameter_sites: Design-variable sites to insert as parameter joints.
        require_closed: Check that every loop closure is closed at the design geometry (a
            file error otherwise). Design variants that move one side of a closure on
            purpose (``macpherson batch`` overrides) leave it open and let the equilibrium
            re-close it, as tolerance perturbations do.

    Raises:
        ModelError: unknown mode, a kinematic joint that cannot replace its bushing, a link
            left free in kinematic mode, a bad parameter site.
    """
    if mode not in MODES:
        raise ModelError(f"mode = '{mode}' is not one of {MODES}")
    where = spec.path
    joints_by_child = {j.child: j for j in spec.joints}

    # Kinematic substitutes for floating joints, and bushings that become closures.
    substitute: dict[str, tuple[str, object]] = {}
    kin_closures: list[tuple[str, str, str]] = []  # (name, frame_a, frame_c)
    if mode == "kinematic":
        for b in spec.bushings:
            if b.kinematic_joint == "none":
                continue
            fa, fc = spec.frame(b.frame_a), spec.frame(b.frame_c)
            j = joints_by_child.get(fc.link)
            if j is not None and j.type == "floating" and j.parent == fa.link:
                if j.name in substitute:
                    raise ModelError(
                        f"{where}: bushings '{substitute[j.name][2]}' and '{b.name}' both give "
                        f"a kinematic joint for link '{fc.link}'; set one to type='none'"
                    )
                substitute[j.name] = (b.kinematic_joint, b, b.name)
            elif b.kinematic_joint == "spherical":
                kin_closures.append((b.name, b.frame_a, b.frame_c))
            else:
                raise ModelError(
                    f"{where}: sus:linear_bushing '{b.name}': kinematic_joint "
                    f"'{b.kinematic_joint}' needs link '{fc.link}' to hang from '{fa.link}' on a "
                    "floating joint (only 'spherical' can close a loop)"
                )
        for j in spec.joints:
            if j.type == "floating" and j.name not in substitute:
                raise ModelError(
                    f"{where}: joint '{j.name}' (floating) has no bushing with a "
                    f"sus:kinematic_joint: link '{j.child}' would be free in kinematic mode"
                )

    sites_by_target: dict[str, list[ParameterSite]] = {}
    for s in parameter_sites:
        if s.kind not in ("prismatic", "revolute"):
            raise ModelError(f"parameter site '{s.name}': kind '{s.kind}' unknown")
        sites_by_target.setdefault(s.target, []).append(s)
    joint_names = {j.name for j in spec.joints}
    element_targets = set().union(*(cls.targets(spec) for cls in KINDS.values()))
    frame_names = {f.name for f in spec.frames}
    for t in sites_by_target:
        kind, _, rest = t.partition(":")
        ok = (
            (kind in ("joint", "child") and rest in joint_names)
            or t in element_targets
            or (kind == "frame" and rest in frame_names)
            or (kind == "steer" and rest in ("lower", "upper"))
            or t == "wheel"
        )
        if not ok:
            raise ModelError(f"{where}: parameter site target '{t}' names no joint or closure")
    for s in parameter_sites:
        if s.frame not in ("local", "vehicle"):
            raise ModelError(f"parameter site '{s.name}': frame '{s.frame}' unknown")

    model = pin.Model()
    model.name = spec.name
    model.gravity = pin.Motion.Zero()
    link_frames: dict[str, tuple[int, pin.SE3]] = {spec.root: (0, pin.SE3.Identity())}
    param_joint_ids: dict[str, int] = {}
    world: dict[int, pin.SE3] = {0: pin.SE3.Identity()}  # joint frames at the design position

    def add_joint(parent: int, jm, placement: pin.SE3, name: str) -> int:
        jid = model.addJoint(parent, jm, placement, name)
        model.appendBodyToJoint(jid, pin.Inertia.Zero(), pin.SE3.Identity())
        world[jid] = world[parent] * placement
        return jid

    def add_params(parent: int, placement: pin.SE3, sites: list[ParameterSite]) -> tuple:
        for s in sites:
            if s.name in param_joint_ids:
                raise ModelError(
                    f"{where}: parameter site '{s.name}' would be inserted twice: its target "
                    f"'{s.target}' is used by two elements; give each element its own frame"
                )
            axis = np.asarray(s.axis, float)
            if s.frame == "vehicle":  # vehicle axes at design -> axes of the insertion frame
                axis = (world[parent] * placement).rotation.T @ axis
            jm = (
                pin.JointModelPrismaticUnaligned(axis)
                if s.kind == "prismatic"
                else pin.JointModelRevoluteUnaligned(axis)
            )
            jid = add_joint(parent, jm, placement, "param:" + s.name)
            param_joint_ids[s.name] = jid
            parent, placement = jid, pin.SE3.Identity()
        return parent, placement

    locked_joint_ids: list[int] = []
    locked = frozenset().union(
        *(cls.locked_joints(spec, mode) for cls in KINDS.values() if cls.role == "builder")
    )
    pending = list(spec.joints)
    while pending:
        progressed = False
        for j in list(pending):
            if j.parent not in link_frames:
                continue
            pending.remove(j)
            progressed = True
            pj, pm = link_frames[j.parent]
            origin = pm * _se3(j.xyz, j.rpy)
            sites = sites_by_target.get("joint:" + j.name, [])
            if sites:
                if j.name in substitute or j.type == "floating":
                    raise ModelError(f"{where}: parameter site on floating joint '{j.name}'")
                # parameter joints at the joint's point, axes in the parent link frame
                pj, base = add_params(pj, pm * _se3(j.xyz, (0.0, 0.0, 0.0)), sites)
                origin = base * _se3((0.0, 0.0, 0.0), j.rpy)
            if j.type == "fixed":
                link_frames[j.child] = (pj, origin)
                continue
            child_in_joint = pin.SE3.Identity()
            jtype, axis = j.type, np.asarray(j.axis, float)
            after = sites_by_target.get("child:" + j.name, [])
            if j.name in substitute:
                ktype, b, _ = substitute[j.name]
                fa = spec.frame(b.frame_a)
                frame_a = pm * _se3(fa.xyz, fa.rpy)  # bushing frame A in parent joint frame
                # place the ideal joint at bushing frame A; the link hangs from it at its
                # frame C where the bushing is undeflected at design (frame C's point on the
                # link is what a moved hardpoint edits), else the link keeps its frame.
                fc = spec.frame(b.frame_c)
                fc_local = _se3(fc.xyz, fc.rpy)
                child_in_joint = frame_a.inverse() * origin
                if np.linalg.norm((origin * fc_local).translation - frame_a.translation) <= (
                    CLOSURE_TOLERANCE
                ):
                    child_in_joint = pin.SE3(
                        child_in_joint.rotation, -(child_in_joint.rotation @ fc_local.translation)
                    )
                origin = frame_a
                jtype, axis = ktype, np.asarray(b.kinematic_axis, float)
                # a hardpoint at the bushing: frame A's sites move the ideal joint, frame C's
                # the child link's geometry against it
                before = sites_by_target.get("frame:" + b.frame_a, [])
                if before:
                    pj, base = add_params(pj, pm * _se3(fa.xyz, (0.0, 0.0, 0.0)), before)
                    origin = base * _se3((0.0, 0.0, 0.0), fa.rpy)
                after = after + [  # frame C's point moves on the link: the link against it
                    replace(s, axis=tuple(-x for x in s.axis))
                    for s in sites_by_target.get("frame:" + b.frame_c, [])
                ]
            if jtype in ("revolute", "continuous"):
                jm = pin.JointModelRevoluteUnaligned(axis)
            elif jtype == "prismatic":
                jm = pin.JointModelPrismaticUnaligned(axis)
            elif jtype == "floating":
                jm = pin.JointModelFreeFlyer()
            elif jtype == "spherical":
                jm = pin.JointModelSpherical()
            elif jtype == "fixed":
                if after:
                    pj, origin = add_params(pj, origin, after)
                link_frames[j.child] = (pj, origin * child_in_joint)
                continue
            else:  # pragma: no cover - guarded by the parser
                raise ModelError(f"joint type {jtype}")
            jid = add_joint(pj, jm, origin, j.name)
            link_frames[j.child] = (jid, child_in_joint)
            if after:
                if j.type == "floating" and j.name not in substitute:
                    raise ModelError(f"{where}: parameter site on floating joint '{j.name}'")
                link_frames[j.child] = (
                    add_params(jid, pin.SE3.Identity(), after)[0],
                    child_in_joint,
                )
            if j.name in locked or j.name == spec.rack:
                locked_joint_ids.append(jid)
        if not progressed:  # pragma: no cover - the parser checks the tree
            raise ModelError(f"{where}: joints {[j.name for j in pending]} are not connected")

    def att(link: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), target=None) -> Attachment:
        jid, m = link_frames[link]
        sites = sites_by_target.get(target, []) if target else []
        if sites:  # parameter joints at the point, axes of the link frame
            jid, _ = add_params(jid, m * _se3(xyz, (0.0, 0.0, 0.0)), sites)
            return Attachment(jid, _se3((0.0, 0.0, 0.0), rpy))
        return Attachment(jid, m * _se3(xyz, rpy))

    w = spec.wheel
    wheel = att(w.link, target="wheel")
    ctx = BuildContext(spec, mode, att, tuple(kin_closures), wheel)
    elements = {}
    for kind, cls in KINDS.items():  # every registered kind builds its instances
        if cls.role != "builder":
            built = cls.build(ctx)
            if built:
                elements[kind] = built
    closures = elements.get("ball_closure", ())
    sa = spec.steer_axis
    if sa is not None:
        steer_lower = att(sa.lower_link, sa.lower_xyz, target="steer:lower")
        steer_upper = att(sa.upper_link, sa.upper_xyz, target="steer:upper")
        steer_mode = "fixed"
    else:  # the feature slots hold the wheel centre (no axis): see steer_mode
        steer_lower = steer_upper = wheel
        steer_mode = "instantaneous" if spec.rack is not None else None
    # a site whose entity this mode does not use (a bushing frame in kinematic mode): a
    # parameter joint that moves nothing (its derivatives are zero)
    for s in parameter_sites:
        if s.name not in param_joint_ids:
            add_params(0, pin.SE3.Identity(), [s])
    # Spin axis in the wheel's joint frame: the link's axis, then the static toe and camber
    # applied about the vehicle axes at the design configuration.
    rot = _static_rotation(w.static_toe, w.static_camber, w.side)
    q0 = pin.neutral(model)
    data = model.createData()
    pin.forwardKinematics(model, data, q0)
    r_joint = data.oMi[wheel.joint].rotation
    spin = r_joint.T @ (rot @ (r_joint @ wheel.placement.rotation @ np.asarray(w.spin_axis)))
    spin /= np.linalg.norm(spin)
    # design contact patch: lowest point of the wheel-plane circle (conventions.contact_point)
    from macpherson.conventions import contact_point

    centre_w = data.oMi[wheel.joint].act(wheel.point)
    contact_w = contact_point(centre_w, r_joint @ spin, w.tyre_radius)
    contact = Attachment(wheel.joint, pin.SE3(np.eye(3), data.oMi[wheel.joint].actInv(contact_w)))

    # every loop must be closed at the file's design geometry (all joints at zero)
    for c in closures if require_closed else ():
        gap = data.oMi[c.a.joint].act(c.a.point) - data.oMi[c.b.joint].act(c.b.point)
        if float(np.linalg.norm(gap)) > CLOSURE_TOLERANCE:
            parts = ", ".join(f"{g:.3f}" for g in gap * 1e3)
            raise AssemblyError(
                f"{where}: loop closure '{c.name}' is open by {np.linalg.norm(gap) * 1e3:.3f} mm "
                f"at the design geometry (its points differ by ({parts}) mm in vehicle axes): "
                "check p_AP/p_BQ, the bushing frames, or the joint origins"
            )

    param_idx = []
    for s in parameter_sites:
        param_idx.append(model.joints[param_joint_ids[s.name]].idx_v)
    excluded = set(param_idx)
    for jid in locked_joint_ids:
        jm = model.joints[jid]
        excluded.update(range(jm.idx_v, jm.idx_v + jm.nv))
    active = np.array([i for i in range(model.nv) if i not in excluded], dtype=int)
    return SuspensionModel(
        spec=spec,
        mode=mode,
        model=model,
        q0=q0,
        active=active,
        parameters=np.array(param_idx, dtype=int),
        parameter_sites=tuple(parameter_sites),
        elements=MappingProxyType(elements),
        wheel_centre=wheel,
        spin_axis=spin / np.linalg.norm(spin),
        steer_lower=steer_lower,
        steer_upper=steer_upper,
        contact_patch=contact,
        link_frames=link_frames,
        tyre_radius=w.tyre_radius,
        side=w.side,
        steer_mode=steer_mode,
    )
