"""The interface every force element and constraint kind implements.

In the style of Crocoddyl's residual models and Pinocchio's constraint models: each kind of
element is one module holding

* a frozen per-instance **model** (its parameters and attachments, read from the description
  by :meth:`ElementKind.build`),
* the batched **kind** model (a subclass of :class:`ElementKind`): every instance of the kind
  stacked into arrays, built once per suspension model by the assembly's index structure
  (:class:`~macpherson.solve.assembly.Kernel`),
* a per-call **data** (whatever :meth:`ElementKind.calc` returns: the intermediates the tangent
  and the sensitivities reuse),

and the batched functions that contribute to the one assembly
(:func:`~macpherson.solve.assembly.assemble`): :meth:`ElementKind.calc` (forces, or constraint
rows through :meth:`ElementKind.incidence`) and :meth:`ElementKind.calc_diff` (its own part of
the exact tangent), each over every instance of the kind and every configuration of the batch
(leading axes ``...``). The viewer draws each instance from :meth:`ElementKind.primitives`.

Roles (how the assembly uses a kind):

* ``"point_force"``: forces at attachment points (``ws.he``, world [N]); the assembly maps
  them to generalized forces with the point Jacobians and adds the moment-arm and twist-motion
  parts of the tangent; the kind adds its own stiffness (e.g. the axial stiffness of a spring).
* ``"wrench"``: a body wrench between two frames (a bushing); the kind returns its generalized
  force and world wrench, and adds its own stiffness.
* ``"constraint"``: rows of the constraint residual ``phi = M^T p`` (linear in the attachment
  points: closures and the driving constraint), given as incidence columns ``M``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

__all__ = [
    "Attachment",
    "BuildContext",
    "Primitive",
    "Workspace",
    "ElementKind",
    "PointRegistrar",
    "sandwich",
    "skew_batch",
    "cross",
    "I3",
]

I3 = np.eye(3)
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_SKEW = (-_EPS).transpose(2, 0, 1).reshape(3, 9)  # v @ _SKEW = vec(skew(v))
#: Below this many elements a cross product is one product with the Levi-Civita tensor
#: (fewest numpy calls); above, elementwise (no per-vector matrix product).
SMALL = 96


def skew_batch(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices over the last axis: (..., 3) -> (..., 3, 3) (one matrix
    product over every vector at once: a stack would call BLAS once per leading index;
    exact either way, each entry being one component or zero)."""
    return (v.reshape(-1, 3) @ _SKEW).reshape(v.shape[:-1] + (3, 3))


def cross(a: np.ndarray, b: np.ndarray, *, small: bool | None = None) -> np.ndarray:
    """Cross product over the last axis (any leading shapes that broadcast); ``small``
    forces the Levi-Civita product (True) or the elementwise one (False), default by size
    (:data:`SMALL`)."""
    if small is None:
        small = a.size <= SMALL and b.size <= SMALL
    if small:
        return (skew_batch(a) @ b[..., None])[..., 0]
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


@dataclass(frozen=True)
class Attachment:
    """A point or frame fixed on a body: Pinocchio joint index and placement in that joint's
    frame."""

    joint: int
    placement: pin.SE3

    @property
    def point(self) -> np.ndarray:
        """The placement's origin in the joint frame [m]."""
        return self.placement.translation


#: ``point(attachment) -> index`` of that point in the assembly's point list.
PointRegistrar = Callable[[Attachment], int]


@dataclass(frozen=True)
class BuildContext:
    """What :meth:`ElementKind.build` needs from the model builder.

    Attributes:
        spec: The :class:`~macpherson.description.spec.SuspensionSpec`.
        mode: ``"compliant"`` or ``"kinematic"``.
        attach: ``attach(link, xyz, rpy, target)`` -> :class:`Attachment` of a link-local
            point/frame, through the parameter joints of the design-variable sites aimed at
            ``target`` (e.g. ``"spring:S:A"``).
        kinematic_closures: In kinematic mode, ``(bushing, frame A, frame C)`` of the bushings
            that become ball loop closures.
        wheel: The wheel-centre attachment (the driven point).
    """

    spec: Any
    mode: str
    attach: Callable[..., Attachment]
    kinematic_closures: tuple[tuple[str, str, str], ...] = ()
    wheel: Attachment | None = None


@dataclass(frozen=True)
class Primitive:
    """What the viewer draws for one element instance.

    Attributes:
        group: Node folder (``"springs"``, ``"bushings"``, ...).
        name: Instance name (the node under the folder).
        shape: ``"coil"`` (helix from attachment 0 to 1), ``"segment"`` (straight bar from 0 to
            1), ``"sleeve"`` (cylinder along the z axis of frame 0) or ``"sphere"`` (at point 0).
        attachments: One (sleeve, sphere) or two (coil, segment) attachments.
        colour: 0xRRGGBB, or None for the group's default.
    """

    group: str
    name: str
    shape: str
    attachments: tuple[Attachment, ...]
    colour: int | None = None


class Workspace:
    """The per-call inputs every kind reads in :meth:`ElementKind.calc` (leading batch axes
    ``lead``): world points ``p`` (..., Np, 3) and their Jacobians ``jp`` (..., Np, 3, nv),
    WORLD joint Jacobians ``jw`` (..., 6, nv), used-joint rotations ``rot`` and translations
    ``tr``, the point forces ``he`` (..., Np, 3) that point-force kinds add to, parameter
    overrides per kind (``overrides[kind]``, e.g. the bushing rates of a complex step), and
    the rows of the tangent assembled (``rows``: positions among the nv columns, None for
    all; :meth:`row_side` restricts the left factor of a kind's stiffness to them)."""

    __slots__ = ("lead", "nv", "p", "jp", "jw", "rot", "tr", "he", "overrides", "rows")

    def __init__(self, lead, nv, p, jp, jw, rot, tr, he, overrides, rows=None) -> None:
        self.lead, self.nv, self.p, self.jp = lead, nv, p, jp
        self.jw, self.rot, self.tr, self.he = jw, rot, tr, he
        self.overrides, self.rows = overrides, rows

    def row_side(self, a: np.ndarray) -> np.ndarray:
        """A Jacobian-like array (..., nv) restricted to the tangent's rows: the left factor
        ``a`` of a stiffness ``a^T K b`` added into the tangent (unchanged for all rows)."""
        return a if self.rows is None else a[..., self.rows]


def sandwich(a: np.ndarray, m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``sum_n a[..., n]^T m[..., n] b[..., n]`` for a (..., n, r, k), m (..., n, r, s),
    b (..., n, s, l) -> (..., k, l)."""
    lead, (n, r, k) = a.shape[:-3], a.shape[-3:]
    mb = m @ b
    return a.reshape(lead + (n * r, k)).swapaxes(-1, -2) @ mb.reshape(lead + (n * r, -1))


class ElementKind:
    """Batched model of every instance of one element kind (see the module docstring).

    Class attributes:
        kind: Registry key (``"spring"``, ``"bushing"``, ...).
        role: ``"point_force"``, ``"wrench"``, ``"constraint"`` or ``"builder"`` (acts on the
            model's structure only, e.g. a kinematic lock).
        tag: The ``sus:`` element that describes an instance, or None when the description
            reader has it built in.
    """

    kind: ClassVar[str] = ""
    role: ClassVar[str] = "point_force"
    tag: ClassVar[str | None] = None
    #: The description field the reader's entries go to (``SuspensionSpec.<spec_field>``).
    spec_field: ClassVar[str] = "elements"
    #: Entries have a ``name`` (refused twice).
    named: ClassVar[bool] = True
    #: Attributes of the ``sus:`` elements the kind reads (tag -> names) and their ``sus:``
    #: children (tag -> tags), checked by the description reader before :meth:`read`.
    attributes: ClassVar[dict[str, tuple[str, ...]]] = {}
    children: ClassVar[dict[str, tuple[str, ...]]] = {}

    def __init__(self, instances: tuple, kernel: Any, point: PointRegistrar) -> None:
        self.instances = tuple(instances)
        self.n = len(self.instances)

    # --- description -> model -------------------------------------------------------------
    @classmethod
    def specs(cls, spec) -> tuple:
        """This kind's entries of a description (default: ``spec.elements`` of this kind)."""
        return tuple(e for e in getattr(spec, "elements", ()) if e.kind == cls.kind)

    @classmethod
    def read(cls, rd, el, ctx) -> Any:
        """One ``sus:<tag>`` element as a description entry (kinds with a :attr:`tag`):
        ``rd`` is the format's :class:`~macpherson.description.urdf_format.Reader` (checked
        values, one-line errors), ``ctx`` its
        :class:`~macpherson.description.urdf_format.ReadContext` (links, frames, joints, design
        positions)."""
        raise NotImplementedError

    @classmethod
    def targets(cls, spec) -> set[str]:
        """Parameter-site targets this kind's instances accept (``"<kind>:<name>:A"``...)."""
        return set()

    @classmethod
    def locked_joints(cls, spec, mode: str) -> frozenset[str]:
        """Builder kinds: names of the tree joints held in ``mode`` (default: none)."""
        return frozenset()

    @classmethod
    def build(cls, ctx: BuildContext) -> tuple:
        """The per-instance models of this kind (empty when the description has none)."""
        return ()

    # --- assembly -------------------------------------------------------------------------
    def calc(self, ws: Workspace) -> Any:
        """Contribute the forces (or wrenches) of every instance at every configuration;
        return the data :meth:`calc_diff` reuses."""
        raise NotImplementedError

    def calc_diff(self, ws: Workspace, data: Any, k: np.ndarray) -> None:
        """Add this kind's own stiffness into the tangent ``k`` (..., n_rows, nv) in place
        (its left factors through :meth:`Workspace.row_side`)."""
        raise NotImplementedError

    def incidence(self, n_points: int) -> np.ndarray:
        """Constraint kinds: columns (3 n_points, rows) of ``M`` with ``phi = M^T p``."""
        raise NotImplementedError

    def restricted(self, columns: np.ndarray) -> ElementKind:
        """This kind over the tangent coordinates ``columns`` only (see
        :meth:`macpherson.solve.assembly.Kernel.restricted`): a kind that keeps arrays indexed
        by coordinate returns a copy with them restricted; the default has none."""
        return self

    def with_tangent_rows(self, rows: np.ndarray) -> ElementKind:
        """This kind for a tangent assembled over the rows ``rows`` only (see
        :meth:`macpherson.solve.assembly.Kernel.with_tangent_rows`): a kind whose tangent
        part uses arrays indexed by the row coordinate returns a copy with them restricted;
        the default has none (its :meth:`calc_diff` takes its left factors through
        :meth:`Workspace.row_side`)."""
        return self

    # --- viewer ---------------------------------------------------------------------------
    def primitives(self) -> tuple[Primitive, ...]:
        """What the viewer draws for each instance (default: nothing)."""
        return ()
