"""Checks of the keys and values of a decoded input file (TOML tables): an unknown key is
refused with the nearest valid one suggested, a number must be finite."""

from __future__ import annotations

import difflib
import math

__all__ = ["nearest", "refuse_unknown_keys", "is_number"]


def nearest(word: str, valid) -> str:
    """``" (did you mean 'x'?)"`` for the nearest valid key, or ``""``."""
    best = difflib.get_close_matches(str(word), list(valid), n=1, cutoff=0.6)
    return f" (did you mean '{best[0]}'?)" if best else ""


def refuse_unknown_keys(table: dict, valid, where: str, fail) -> None:
    """Raise ``fail(message)`` for the first key of ``table`` not in ``valid``, suggesting
    the nearest valid one (a misspelled key would otherwise be ignored silently)."""
    for key in table:
        if key not in valid:
            raise fail(
                f"unknown key '{key}' in {where}{nearest(key, valid)} (valid: {', '.join(valid)})"
            )


def is_number(val) -> bool:
    """Whether ``val`` is a finite int or float (not a bool, not a string)."""
    return isinstance(val, int | float) and not isinstance(val, bool) and math.isfinite(val)
