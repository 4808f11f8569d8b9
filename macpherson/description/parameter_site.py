"""Where a design variable enters the model: a parameter site (the description's side of
the parameter joints :func:`macpherson.model.model.build_model` inserts).

The tolerance file's reader (:mod:`macpherson.description.tolerance_sites`) and the hardpoint
binding (:mod:`macpherson.description.hardpoint_binding`) say where each variable acts; the
model (stage 2) turns each site into a parameter joint held at zero. The record lives here, in
the description stage, so that the description imports nothing of the model.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ParameterSite"]


@dataclass(frozen=True)
class ParameterSite:
    """Where a design variable enters the model as a parameter joint (held at zero).

    Attributes:
        name: Parameter-joint name (unique).
        target: ``"joint:<name>"`` (inserted just before that tree joint, at the joint's
            origin with axes of the parent link frame, so it moves the joint),
            ``"closure:<name>:A"`` / ``"closure:<name>:B"`` (moves that side's point of a ball
            closure, in its body's frame), or one of the targets a hardpoint binds
            (:mod:`macpherson.description.hardpoint_binding`): ``"child:<joint>"`` (between a
            tree joint and its child link: moves the child link's geometry against the joint),
            ``"frame:<name>"`` (a ``sus:frame``'s point on its link; in kinematic mode the
            frame A of a bushing that becomes a tree joint moves that joint, its frame C the
            child link's geometry against it), ``"spring:<name>:A"`` / ``":B"`` (a spring
            seat), ``"bump_stop:<name>:A"`` / ``":B"`` (an end of a stop; any registered
            element kind's ``targets``), ``"steer:lower"`` / ``"steer:upper"`` (a steer-axis
            point), ``"wheel"`` (the wheel centre on its link).
        kind: ``"prismatic"`` (translation along ``axis``) or ``"revolute"`` (rotation about
            ``axis`` through the site).
        axis: Unit axis in the frame described above (``frame="local"``), or in vehicle axes
            at the design position (``frame="vehicle"``: mapped into the local frame when the
            model is built).
        frame: ``"local"`` or ``"vehicle"``.
    """

    name: str
    target: str
    kind: str
    axis: tuple[float, float, float]
    frame: str = "local"
