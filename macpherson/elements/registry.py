"""The registry of element kinds: kind -> class, in assembly order.

:func:`register` adds a kind (the one line an element needs besides its module, in
:mod:`macpherson.elements`); the model builder, the assembly's index structure, the
description reader and the viewer read :data:`KINDS` each time they build or read, so a kind
registered later (a plug-in, a test) is used by every model built after it.
"""

from __future__ import annotations

from types import MappingProxyType

from macpherson.elements.base import ElementKind

__all__ = ["KINDS", "register", "unregister", "kinds_with_tags"]

_KINDS: dict[str, type[ElementKind]] = {}
#: kind -> class, in registration order (read-only view).
KINDS = MappingProxyType(_KINDS)


def register(cls: type[ElementKind], *, before: str | None = None) -> type[ElementKind]:
    """Register an element kind (usable as a class decorator).

    Args:
        cls: A subclass of :class:`~macpherson.elements.base.ElementKind` with a unique
            ``kind``.
        before: Insert it before this registered kind (default: at the end). Order matters
            for the constraint rows (the driving constraint stays last) and the summation
            order of the forces.

    Raises:
        ValueError: not an element kind, no ``kind``, the kind or its ``sus:`` tag already
            registered, or ``before`` unknown.
    """
    if not (isinstance(cls, type) and issubclass(cls, ElementKind)) or not cls.kind:
        raise ValueError(f"{cls!r} is not an ElementKind subclass with a 'kind'")
    if cls.kind in _KINDS:
        raise ValueError(f"element kind '{cls.kind}' is already registered")
    if cls.tag and any(k.tag == cls.tag for k in _KINDS.values()):
        raise ValueError(f"the tag sus:{cls.tag} is already read by another kind")
    if before is not None and before not in _KINDS:
        raise ValueError(f"before = '{before}': no such kind ({', '.join(_KINDS)})")
    items = list(_KINDS.items())
    at = len(items) if before is None else [k for k, _ in items].index(before)
    items.insert(at, (cls.kind, cls))
    _KINDS.clear()
    _KINDS.update(items)
    return cls


def unregister(kind: str) -> None:
    """Remove a registered kind (models built before keep it)."""
    _KINDS.pop(kind, None)


def kinds_with_tags() -> tuple[type[ElementKind], ...]:
    """The registered kinds that read their own ``sus:`` element."""
    return tuple(cls for cls in _KINDS.values() if cls.tag)
