"""The driving constraint: the wheel centre's height is imposed (``z = z_target``), one row,
always the last of the constraints (its multiplier is minus the vertical wheel load)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from macpherson.elements.base import Attachment, BuildContext, ElementKind

__all__ = ["DriveModel", "Drive"]


@dataclass(frozen=True)
class DriveModel:
    """The driven point (the wheel centre) and the world axis it is driven along."""

    name: str
    point: Attachment
    axis: int = 2


class Drive(ElementKind):
    """The wheel-travel driving constraint (exactly one instance)."""

    kind = "drive"
    role = "constraint"

    def __init__(self, instances: tuple, kernel, point) -> None:
        super().__init__(instances, kernel, point)
        (self.model,) = self.instances
        self.index = point(self.model.point)
        self.rows = 1

    @classmethod
    def specs(cls, spec) -> tuple:
        return (spec.wheel,)

    @classmethod
    def build(cls, ctx: BuildContext) -> tuple[DriveModel, ...]:
        return (DriveModel("wheel_travel", ctx.wheel),)

    def incidence(self, n_points: int) -> np.ndarray:
        inc = np.zeros((3 * n_points, 1))
        inc[3 * self.index + self.model.axis, 0] = 1.0
        return inc
