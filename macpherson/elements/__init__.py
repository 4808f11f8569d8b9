"""Force elements and constraints, one kind per module, registered by kind.

Each kind (:class:`~macpherson.elements.base.ElementKind`) reads its instances from the
description (its ``sus:`` element), builds their frozen models, contributes its residual and
exact tangent to the one batched assembly (:func:`macpherson.solve.assembly.assemble`),
reports its design derivatives and tells the viewer what to draw.

How to add an element: write one module here with its description entry, its per-instance
model and its kind (``calc``, ``calc_diff``, ``primitives``, ``read``, ``build``; a two-point
axial element only needs ``axial``, see :mod:`macpherson.elements.bump_stop`), then add one
``register(...)`` line below. Order matters only for the constraint rows (closures, then the
driving constraint last) and the order in which forces are summed.
"""

from __future__ import annotations

from macpherson.elements.anti_roll_bar import ArbLinks
from macpherson.elements.ball_closure import BallClosures
from macpherson.elements.base import Attachment, BuildContext, ElementKind, Primitive
from macpherson.elements.bump_stop import BumpStops
from macpherson.elements.bushing import Bushings
from macpherson.elements.drive import Drive
from macpherson.elements.kinematic_lock import KinematicLocks
from macpherson.elements.registry import KINDS, kinds_with_tags, register, unregister
from macpherson.elements.spring import Springs

__all__ = [
    "KINDS",
    "Attachment",
    "BuildContext",
    "ElementKind",
    "Primitive",
    "kinds_with_tags",
    "register",
    "unregister",
]

register(Springs)
register(BumpStops)
register(BallClosures)
register(Drive)
register(Bushings)
register(KinematicLocks)
register(ArbLinks)
