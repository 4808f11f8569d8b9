"""Force elements and constraints, one kind per module, registered by kind.

Each kind (:class:`~macpherson.elements.base.ElementKind`) reads its instances from the
description, builds their frozen models, contributes its residual and exact tangent to the one
batched assembly (:func:`macpherson.solve.assembly.assemble`), reports its design derivatives
and tells the viewer what to draw. Adding an element is one new module plus one line in
:data:`KINDS` (its ``sus:`` tag, if it has one, is then read by
:mod:`macpherson.description.urdf_format`).

Order matters only for the constraint rows (closures, then the driving constraint last) and
for the order in which forces are summed.
"""

from __future__ import annotations

from types import MappingProxyType

from macpherson.elements.ball_closure import BallClosures
from macpherson.elements.base import Attachment, BuildContext, ElementKind, Primitive
from macpherson.elements.bump_stop import BumpStops
from macpherson.elements.bushing import Bushings
from macpherson.elements.drive import Drive
from macpherson.elements.kinematic_lock import KinematicLocks
from macpherson.elements.spring import Springs

__all__ = ["KINDS", "Attachment", "BuildContext", "ElementKind", "Primitive", "kinds_with_tags"]

#: kind -> class, in assembly order (the registration: one line per kind).
KINDS: MappingProxyType[str, type[ElementKind]] = MappingProxyType(
    {
        cls.kind: cls
        for cls in (
            Springs,
            BumpStops,
            BallClosures,
            Drive,
            Bushings,
            KinematicLocks,
        )
    }
)


def kinds_with_tags() -> tuple[type[ElementKind], ...]:
    """The registered kinds that read their own ``sus:`` element."""
    return tuple(cls for cls in KINDS.values() if cls.tag)
