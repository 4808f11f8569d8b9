"""Plain description of a suspension, as read from a URDF with extensions.

These frozen dataclasses are what :mod:`macpherson.description.urdf_format` produces and what
:mod:`macpherson.model.model` consumes. All values are SI (m, rad, N/m, N m/rad); vectors are
tuples of floats so that a spec is immutable and hashable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

Vec3 = tuple[float, float, float]

__all__ = [
    "Visual",
    "Link",
    "Joint",
    "Frame",
    "Bushing",
    "BallConstraint",
    "Spring",
    "Wheel",
    "SteerAxis",
    "Hardpoint",
    "SuspensionSpec",
    "JOINT_TYPES",
    "KINEMATIC_JOINT_TYPES",
]

#: Tree joint types understood (URDF's, plus ``spherical`` from ``sus:joint_type``).
JOINT_TYPES = ("fixed", "revolute", "continuous", "prismatic", "floating", "spherical")
#: What a bushing becomes in kinematic mode.
KINEMATIC_JOINT_TYPES = ("revolute", "spherical", "fixed", "none")


@dataclass(frozen=True)
class Visual:
    """One visual shape of a link: ``kind`` is ``cylinder`` (size = radius, length),
    ``sphere`` (radius,) or ``box`` (x, y, z) [m]; pose in the link frame."""

    kind: str
    size: tuple[float, ...]
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)


@dataclass(frozen=True)
class Link:
    name: str
    visuals: tuple[Visual, ...] = ()


@dataclass(frozen=True)
class Joint:
    """A tree joint. ``xyz``/``rpy``: joint frame in the parent link frame [m, rad];
    ``axis``: unit axis in the joint frame (revolute, continuous, prismatic); ``limit``: the
    URDF ``<limit lower upper>`` of a revolute or prismatic joint [rad or m], else ``None``
    (checked after a sweep, :mod:`macpherson.solve.physical_checks`)."""

    name: str
    type: str
    parent: str
    child: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (1.0, 0.0, 0.0)
    limit: tuple[float, float] | None = None


@dataclass(frozen=True)
class Frame:
    """A named placement on a link (link-local position [m] and roll-pitch-yaw [rad])."""

    name: str
    link: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Bushing:
    """Six-axis linear bushing between frame ``frame_a`` (deflections measured in it) and
    frame ``frame_c``. Stiffness along/about the frame axes x, y, z (z = bushing axis):
    ``force_stiffness`` [N/m], ``torque_stiffness`` [N m/rad]. ``kinematic_joint`` is the
    ideal joint that replaces it in kinematic mode; ``kinematic_axis`` is the revolute axis
    in ``frame_a``; ``rotation`` the rotational deflection measure (``"skew"``, ``"vector"``
    or ``"rpy"``, :mod:`macpherson.elements.bushing_rotation`)."""

    name: str
    frame_a: str
    frame_c: str
    force_stiffness: Vec3
    torque_stiffness: Vec3
    kinematic_joint: str = "none"
    kinematic_axis: Vec3 = (0.0, 0.0, 1.0)
    rotation: str = "skew"


@dataclass(frozen=True)
class BallConstraint:
    """Loop-closing ball joint: point ``p_ap`` of ``body_a`` coincides with ``p_bq`` of
    ``body_b`` (link-local [m])."""

    name: str
    body_a: str
    body_b: str
    p_ap: Vec3
    p_bq: Vec3


@dataclass(frozen=True)
class Spring:
    """Linear coil spring between seat points (link-local [m]); force
    ``stiffness * (free_length - length)`` pushes the seats apart when positive.
    ``solid_length`` [m]: the coils touch (``0.0``: not given; the seats may then not meet)."""

    name: str
    stiffness: float
    free_length: float
    link_a: str
    point_a: Vec3
    link_b: str
    point_b: Vec3
    solid_length: float = 0.0


@dataclass(frozen=True)
class Wheel:
    """Wheel: centre = origin of ``link``; ``spin_axis`` (outboard, link-local) before the
    static ``static_toe``/``static_camber`` [rad] (sign conventions of
    :mod:`macpherson.conventions`) are applied; ``side`` is ``+1`` for a right wheel (outboard
    = +y) and ``-1`` for a left one."""

    link: str
    spin_axis: Vec3 = (0.0, 1.0, 0.0)
    tyre_radius: float = 0.3
    side: int = 1
    static_toe: float = 0.0
    static_camber: float = 0.0


@dataclass(frozen=True)
class SteerAxis:
    """Steer (kingpin) axis through two points on bodies, from lower to upper."""

    lower_link: str
    lower_xyz: Vec3
    upper_link: str
    upper_xyz: Vec3


@dataclass(frozen=True)
class Hardpoint:
    name: str
    link: str
    xyz: Vec3


@dataclass(frozen=True)
class SuspensionSpec:
    """Everything a suspension file says, validated, in SI units."""

    name: str
    path: str
    root: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    frames: tuple[Frame, ...] = ()
    bushings: tuple[Bushing, ...] = ()
    closures: tuple[BallConstraint, ...] = ()
    springs: tuple[Spring, ...] = ()
    wheel: Wheel | None = None
    steer_axis: SteerAxis | None = None
    hardpoints: tuple[Hardpoint, ...] = ()
    kinematic_locks: tuple[str, ...] = ()
    rack: str | None = None
    #: Entries of the registered element kinds that read their own ``sus:`` tag (each with a
    #: ``kind`` attribute, e.g. :class:`macpherson.elements.bump_stop.BumpStopSpec`).
    elements: tuple = ()
    extras: dict = field(default_factory=dict, compare=False, hash=False)

    @cached_property
    def _by_name(self) -> dict[str, dict]:
        # built once, on first lookup (a frozen dataclass keeps it in its __dict__)
        return {
            "link": {x.name: x for x in self.links},
            "joint": {x.name: x for x in self.joints},
            "frame": {x.name: x for x in self.frames},
        }

    def link(self, name: str) -> Link:
        return self._by_name["link"][name]

    def joint(self, name: str) -> Joint:
        return self._by_name["joint"][name]

    def frame(self, name: str) -> Frame:
        return self._by_name["frame"][name]
