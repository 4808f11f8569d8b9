"""Linear coil spring between two seats (``sus:coil_spring``): force
``k (L0 - L)`` along the seat-to-seat line, positive pushing the seats apart."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from macpherson.elements.base import Attachment, BuildContext
from macpherson.elements.line import LineElementKind, read_ends

__all__ = ["SpringModel", "Springs"]


@dataclass(frozen=True)
class SpringModel:
    """One spring: seats ``a``, ``b``, rate ``stiffness`` [N/m], ``free_length`` [m]."""

    name: str
    a: Attachment
    b: Attachment
    stiffness: float
    free_length: float


class Springs(LineElementKind):
    """Every coil spring of a model (batched)."""

    kind = "spring"
    shape = "coil"
    group = "springs"
    tag = "coil_spring"
    spec_field = "springs"
    attributes = {
        "coil_spring": ("name", "stiffness", "free_length", "solid_length"),
        "seat_A": ("link", "xyz"),
        "seat_B": ("link", "xyz"),
    }
    children = {"coil_spring": ("seat_A", "seat_B")}

    def __init__(self, instances: tuple, kernel, point) -> None:
        super().__init__(instances, kernel, point)
        self.k = np.array([s.stiffness for s in self.instances])
        self.l0 = np.array([s.free_length for s in self.instances])
        self._minus_k = -self.k

    @classmethod
    def specs(cls, spec) -> tuple:
        return tuple(spec.springs)

    @classmethod
    def targets(cls, spec) -> set[str]:
        return {f"spring:{s.name}:{side}" for s in spec.springs for side in "AB"}

    @classmethod
    def build(cls, ctx: BuildContext) -> tuple[SpringModel, ...]:
        att = ctx.attach
        return tuple(
            SpringModel(
                s.name,
                att(s.link_a, s.point_a, target=f"spring:{s.name}:A"),
                att(s.link_b, s.point_b, target=f"spring:{s.name}:B"),
                s.stiffness,
                s.free_length,
            )
            for s in ctx.spec.springs
        )

    def axial(self, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.k * (self.l0 - length), self._minus_k

    @classmethod
    def read(cls, rd, el, ctx):
        """A ``<sus:coil_spring>`` as a :class:`macpherson.description.spec.Spring`.

        Raises:
            FormatError: both seats on one link, a non-positive rate or free length, a solid
                length outside [0, free length), seats less than ``ctx.min_length`` apart at
                the design position.
        """
        from macpherson.description.spec import Spring

        sname = rd.attr(el, "name", "<sus:coil_spring>")
        element = f"sus:coil_spring '{sname}'"
        seats = read_ends(rd, ctx, el, element, ("seat_A", "seat_B"), "seats", "spring")
        free = rd.number(el, "free_length", element, positive=True, unit="m")
        solid = rd.number(el, "solid_length", element, default=0.0, unit="m")
        if not 0.0 <= solid < free:
            raise rd.fail(
                f"solid_length = {solid!r} must be in [0, free_length = {free!r}) m", element
            )
        spring = Spring(
            sname,
            rd.number(el, "stiffness", element, positive=True, unit="N/m"),
            free,
            seats[0][0],
            seats[0][1],
            seats[1][0],
            seats[1][1],
            solid,
        )
        length = math.dist(ctx.point(*seats[0]), ctx.point(*seats[1]))
        if not length >= ctx.min_length:
            raise rd.fail(
                f"the seats are {round(length * 1e3, 4):g} mm apart at the design position: a "
                f"spring needs them at least {ctx.min_length * 1e3:g} mm apart (line of action)",
                element,
            )
        return spring
