"""Ball loop closure (``sus:ball_constraint``, and in kinematic mode the spherical
``sus:kinematic_joint`` of a bushing that closes a loop): point A of one body coincides with
point B of another, three constraint rows ``p_A - p_B = 0``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from macpherson.elements.base import Attachment, BuildContext, ElementKind, Primitive

__all__ = ["ClosureModel", "BallClosures"]


@dataclass(frozen=True)
class ClosureModel:
    """One ball closure: points ``a`` and ``b`` that coincide (``name`` is
    ``"kinematic:<bushing>"`` for a bushing's ideal ball joint)."""

    name: str
    a: Attachment
    b: Attachment


class BallClosures(ElementKind):
    """Every ball closure of a model: rows ``3 c .. 3 c + 2`` of the constraints."""

    kind = "ball_closure"
    role = "constraint"
    tag = "ball_constraint"
    spec_field = "closures"
    attributes = {
        "ball_constraint": ("name",),
        "ball_constraint_body_A": ("name",),
        "ball_constraint_body_B": ("name",),
        "ball_constraint_p_AP": ("value",),
        "ball_constraint_p_BQ": ("value",),
    }
    children = {
        "ball_constraint": (
            "ball_constraint_body_A",
            "ball_constraint_body_B",
            "ball_constraint_p_AP",
            "ball_constraint_p_BQ",
        )
    }

    def __init__(self, instances: tuple, kernel, point) -> None:
        super().__init__(instances, kernel, point)
        self.a = np.array([point(c.a) for c in self.instances], dtype=int)
        self.b = np.array([point(c.b) for c in self.instances], dtype=int)
        self.rows = 3 * self.n

    @classmethod
    def specs(cls, spec) -> tuple:
        return tuple(spec.closures)

    @classmethod
    def targets(cls, spec) -> set[str]:
        return {f"closure:{c.name}:{side}" for c in spec.closures for side in "AB"}

    @classmethod
    def build(cls, ctx: BuildContext) -> tuple[ClosureModel, ...]:
        att, spec = ctx.attach, ctx.spec
        out = [
            ClosureModel(
                c.name,
                att(c.body_a, c.p_ap, target=f"closure:{c.name}:A"),
                att(c.body_b, c.p_bq, target=f"closure:{c.name}:B"),
            )
            for c in spec.closures
        ]
        for name, fa_name, fc_name in ctx.kinematic_closures:
            fa, fc = spec.frame(fa_name), spec.frame(fc_name)
            out.append(
                ClosureModel(
                    "kinematic:" + name,
                    att(fa.link, fa.xyz, target="frame:" + fa_name),
                    att(fc.link, fc.xyz, target="frame:" + fc_name),
                )
            )
        return tuple(out)

    def incidence(self, n_points: int) -> np.ndarray:
        inc = np.zeros((3 * n_points, self.rows))
        for c in range(self.n):
            for ax in range(3):
                inc[3 * self.a[c] + ax, 3 * c + ax] = 1.0
                inc[3 * self.b[c] + ax, 3 * c + ax] = -1.0
        return inc

    def primitives(self) -> tuple[Primitive, ...]:
        return tuple(Primitive("closures", c.name, "sphere", (c.a,)) for c in self.instances)

    @classmethod
    def read(cls, rd, el, ctx):
        """A ``<sus:ball_constraint>`` as a
        :class:`macpherson.description.spec.BallConstraint`.

        Raises:
            FormatError: unknown links, both bodies one link, a point out of range.
        """
        from macpherson.description.spec import BallConstraint

        ns = ctx.ns
        cname = rd.attr(el, "name", "<sus:ball_constraint>")
        element = f"sus:ball_constraint '{cname}'"

        def value(tag: str, attr: str) -> str:
            return rd.attr(rd.child(el, ns + tag, element), attr, element)

        body_a = ctx.need_link(value("ball_constraint_body_A", "name"), element)
        body_b = ctx.need_link(value("ball_constraint_body_B", "name"), element)
        if body_a == body_b:
            raise rd.fail(
                f"body_A and body_B are both link '{body_a}': a loop closure joins two "
                "different links",
                element,
            )
        p_ap = rd.point(value("ball_constraint_p_AP", "value"), "p_AP", element)
        p_bq = rd.point(value("ball_constraint_p_BQ", "value"), "p_BQ", element)
        return BallConstraint(cname, body_a, body_b, p_ap, p_bq)
