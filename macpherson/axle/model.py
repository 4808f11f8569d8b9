"""The axle's model: two corner models (each a :class:`SuspensionModel`, the left one the
mirrored description) and the anti-roll bar joining them through forces only.

Each corner carries one drop link of the bar (:mod:`macpherson.elements.anti_roll_bar`,
the arm geometry of its side: the right side's points of the axle file, the left side's
their mirror image about the vehicle centre plane ``y = centreline_y``). The bar's torque is
an input of each corner's equilibrium; :mod:`macpherson.axle.solve` finds it. The arm angles
``phi_L`` and ``phi_R`` are both measured in their side's mirrored frame (``e1``, ``e2``
mirrored), so that a symmetric position has ``phi_L = phi_R`` and the bar twist is
``phi_L - phi_R``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from macpherson.axle.description import AxleSpec
from macpherson.elements.anti_roll_bar import ArbLinkSpec, arm_angle
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionModel, build_model

__all__ = ["AxleModel", "BarSide", "bar_sides", "build_axle", "shared_rack"]

_MIRROR = np.array([1.0, -1.0, 1.0])


@dataclass(frozen=True)
class BarSide:
    """One side's arm geometry (vehicle axes, SI): arm circle centre, plane vectors, arm
    length, drop-link length and the circle-sphere root (see
    :mod:`macpherson.elements.anti_roll_bar`), and the drop link's lower end at design."""

    centre: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    radius: float
    length: float
    branch: float
    attachment: np.ndarray


@dataclass(frozen=True)
class AxleModel:
    """Two corner models and the bar.

    Attributes:
        spec: The axle description.
        mode: ``"compliant"`` or ``"kinematic"``.
        left, right: The corners' models (with the bar's drop link when there is a bar).
        bar_rate: Torsion rate of the bar [N m/rad] (0 without a bar).
        sides: ``(left, right)`` arm geometry, or None without a bar.
        rack: The shared rack: ``((q index, factor) left, (q index, factor) right)``, each
            corner's rack coordinate per unit of rack travel (along the right corner's rack
            axis), or None when the corners have no rack.
    """

    spec: AxleSpec
    mode: str
    left: SuspensionModel
    right: SuspensionModel
    bar_rate: float
    sides: tuple[BarSide, BarSide] | None
    rack: tuple[tuple[int, float], tuple[int, float]] | None = None

    @property
    def corners(self) -> tuple[SuspensionModel, SuspensionModel]:
        """``(left, right)``."""
        return self.left, self.right

    @property
    def has_bar(self) -> bool:
        """Whether the axle has an anti-roll bar."""
        return self.sides is not None


def bar_sides(spec: AxleSpec) -> tuple[BarSide, BarSide]:
    """The arm geometry of both sides of the axle's bar (the left mirrored).

    Raises:
        ModelError: the axle has no bar.
    """
    bar = spec.bar
    if bar is None:
        raise ModelError(f"{spec.path}: the axle has no [anti_roll_bar]")
    centre = np.array([bar.pivot[0], bar.arm_end[1], bar.pivot[2]])
    radius = float(np.linalg.norm(bar.arm_end - centre))
    e1 = (bar.arm_end - centre) / radius
    e2 = np.cross(np.array([0.0, 1.0, 0.0]), e1)
    length = float(np.linalg.norm(bar.arm_end - bar.attachment))
    branch = 0.0
    for b in (1.0, -1.0):
        if abs(float(arm_angle(bar.attachment, centre, e1, e2, radius, length, b))) < 1e-9:
            branch = b
    right = BarSide(centre, e1, e2, radius, length, branch, bar.attachment.copy())
    shift = np.array([0.0, 2.0 * spec.vehicle.centreline_y, 0.0])  # points: about y = c
    left = BarSide(
        centre * _MIRROR + shift,
        e1 * _MIRROR,
        e2 * _MIRROR,
        radius,
        length,
        branch,
        bar.attachment * _MIRROR + shift,
    )
    return left, right


def _with_link(sm0: SuspensionModel, link: str, side: BarSide) -> ArbLinkSpec:
    """The drop-link entry of a corner: its lower end in the link's frame."""
    att = sm0.attachment(link)
    data = sm0.model.createData()
    pin.forwardKinematics(sm0.model, data, sm0.q0)
    world = data.oMi[att.joint] * att.placement
    local = world.actInv(side.attachment)
    return ArbLinkSpec(
        "arb",
        link,
        tuple(float(v) for v in local),
        tuple(float(v) for v in side.centre),
        tuple(float(v) for v in side.e1),
        tuple(float(v) for v in side.e2),
        side.radius,
        side.length,
        side.branch,
    )


def build_axle(
    spec: AxleSpec,
    *,
    mode: str = "compliant",
    bar: bool = True,
    parameter_sites: tuple[tuple, tuple] = ((), ()),
) -> AxleModel:
    """Build both corner models of an axle (``bar=False``: without its anti-roll bar;
    ``parameter_sites``: the left and right corners' design-variable sites, as
    :func:`~macpherson.model.model.build_model` takes them, e.g. from
    :func:`macpherson.axle.tolerances.load_axle_tolerances`).

    Raises:
        ModelError: as :func:`~macpherson.model.model.build_model`, for either corner.
    """
    sides = bar_sides(spec) if bar and spec.bar is not None else None
    models = []
    for k, cs in enumerate((spec.left, spec.right)):
        sites = parameter_sites[k]
        if sides is None:
            models.append(build_model(cs, mode=mode, parameter_sites=sites))
            continue
        sm0 = build_model(cs, mode=mode)
        entry = _with_link(sm0, spec.bar.link, sides[k])
        models.append(
            build_model(
                replace(cs, elements=(*cs.elements, entry)), mode=mode, parameter_sites=sites
            )
        )
    rate = spec.bar.rate if sides is not None else 0.0
    return AxleModel(spec, mode, models[0], models[1], rate, sides, shared_rack(spec, *models))


def _rack_axis(sm: SuspensionModel) -> tuple[int, np.ndarray]:
    jm = sm.model.joints[sm.model.getJointId(sm.spec.rack)]
    data = sm.model.createData()
    jac = pin.computeJointJacobians(sm.model, data, sm.q0)
    axis = np.reshape(jac, (6, sm.nv))[:3, jm.idx_v]
    return jm.idx_q, axis / np.linalg.norm(axis)


def shared_rack(
    spec: AxleSpec, left: SuspensionModel, right: SuspensionModel
) -> tuple[tuple[int, float], tuple[int, float]] | None:
    """One rack for both corners: each corner's rack coordinate per unit of rack travel
    along the right corner's rack axis (None when neither corner has a rack).

    Raises:
        ModelError: one corner has a rack and the other not, or the racks are not parallel
            (one rigid rack cannot drive both).
    """
    has = (left.spec.rack is not None, right.spec.rack is not None)
    if not any(has):
        return None
    if not all(has):
        which = "left" if has[0] else "right"
        raise ModelError(f"{spec.path}: only the {which} corner has a <sus:rack>")
    (iq_l, u_l), (iq_r, u_r) = _rack_axis(left), _rack_axis(right)
    dot = float(u_l @ u_r)
    if abs(dot) < 1.0 - 1e-9:
        raise ModelError(
            f"{spec.path}: the corners' racks are not parallel (angle "
            f"{np.degrees(np.arccos(np.clip(abs(dot), -1, 1))):.3g} deg): one rack cannot "
            "drive both"
        )
    return (iq_l, float(np.sign(dot))), (iq_r, 1.0)
