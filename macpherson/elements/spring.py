"""Linear coil spring between two seats (``sus:coil_spring``): force
``k (L0 - L)`` along the seat-to-seat line, positive pushing the seats apart."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from macpherson.elements.base import Attachment, BuildContext
from macpherson.elements.line import LineElementKind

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
