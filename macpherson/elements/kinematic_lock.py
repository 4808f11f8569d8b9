"""Kinematic lock (``sus:kinematic_lock``): in kinematic mode the named tree joint is held at
its design value (its coordinates leave the free set); no force, no constraint row."""

from __future__ import annotations

from macpherson.elements.base import ElementKind

__all__ = ["KinematicLocks"]


class KinematicLocks(ElementKind):
    """Acts on the model's structure only: :meth:`locked_joints`."""

    kind = "kinematic_lock"
    role = "builder"
    tag = "kinematic_lock"
    spec_field = "kinematic_locks"
    named = False
    attributes = {"kinematic_lock": ("joint",)}
    children: dict = {}

    @classmethod
    def specs(cls, spec) -> tuple:
        return tuple(spec.kinematic_locks)

    @classmethod
    def locked_joints(cls, spec, mode: str) -> frozenset[str]:
        """Names of the joints this kind holds in ``mode``."""
        return frozenset(spec.kinematic_locks) if mode == "kinematic" else frozenset()

    @classmethod
    def read(cls, rd, el, ctx) -> str:
        """A ``<sus:kinematic_lock joint=...>``: the joint's name.

        Raises:
            FormatError: an unknown joint (with the nearest name).
        """
        jn = rd.attr(el, "joint", "sus:kinematic_lock")
        if jn not in ctx.joint_names:
            raise rd.fail(
                f"unknown joint '{jn}'{rd.suggest(jn, ctx.joint_names)}", "sus:kinematic_lock"
            )
        return jn
