"""Plain-text tables of the commands (engineering units in the headers)."""

from __future__ import annotations

import sys

__all__ = ["per", "print_table"]


def per(unit: str, denominator: str) -> str:
    """``unit`` per ``denominator``, unambiguous: a compound denominator is parenthesized
    (``deg/(N/mm)``, ``deg/(N mm/deg)``, ``mm/mm``)."""
    if any(c in denominator for c in "/ *"):
        denominator = f"({denominator})"
    return f"{unit}/{denominator}"


def print_table(head: list[str], rows: list[list[str]], *, file=None) -> None:
    """Print ``rows`` of strings under ``head``, each column left-aligned to its widest cell.

    Args:
        head: Column headers.
        rows: Rows of cells (strings), as many as ``head``.
        file: Where to print (default ``sys.stdout``).
    """
    file = sys.stdout if file is None else file
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)), file=file)
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)), file=file)
