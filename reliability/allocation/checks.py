"""Validation helpers shared by the tolerance-allocation modules (one-line errors naming the
argument, the index and the value)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError

__all__ = [
    "broadcast_band",
    "check_solver_options",
    "check_target",
    "first_index",
    "float_array",
    "format_index",
    "require_finite",
    "unique_names",
]


def float_array(name: str, value: Any, shape: tuple[int, ...] | None = None) -> NDArray:
    """``value`` as a new ``float`` array (of ``shape`` if given).

    Raises:
        InputError: If ``value`` is not numeric or has another shape.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers, got {name}={value!r}") from None
    if shape is not None and arr.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got shape {arr.shape}")
    return arr


def broadcast_band(name: str, value: Any, shape: tuple[int, int]) -> NDArray:
    """``value`` broadcast to ``shape`` (e.g. one band per response for every position), a copy.

    Raises:
        InputError: If ``value`` is not numeric or does not broadcast to ``shape``.
    """
    arr = float_array(name, value)
    try:
        return np.array(np.broadcast_to(arr, shape))
    except ValueError:
        raise InputError(
            f"{name} must have shape {shape} (or broadcast to it), got shape {arr.shape}"
        ) from None


def first_index(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    """Index tuple of the first True entry of ``mask`` (C order); ``mask`` must hold one."""
    return tuple(int(i) for i in np.argwhere(mask)[0])


def format_index(idx: tuple[int, ...]) -> str:
    """``(1, 3)`` as ``"[1, 3]"``, for messages."""
    return "[" + ", ".join(str(i) for i in idx) + "]"


def require_finite(name: str, arr: NDArray) -> None:
    """Raise :class:`~reliability.InputError` naming the first non-finite entry of ``arr``."""
    bad = ~np.isfinite(arr)
    if np.any(bad):
        idx = first_index(bad)
        raise InputError(f"{name} must be finite, got {name}{format_index(idx)}={arr[idx]}")


def unique_names(kind: str, value: Sequence[str] | None, n: int, default: str) -> tuple[str, ...]:
    """``n`` unique strings ``value``, or ``default0, default1, ...`` when ``value`` is None.

    Raises:
        InputError: If ``value`` is not ``n`` unique strings.
    """
    if value is None:
        return tuple(f"{default}{i}" for i in range(n))
    names = tuple(value)
    if len(names) != n or not all(isinstance(s, str) for s in names):
        raise InputError(f"{kind} must be {n} strings, got {kind}={value!r}")
    if len(set(names)) != n:
        raise InputError(f"{kind} must be unique, got {kind}={value!r}")
    return names


def check_target(target: float) -> float:
    """``target`` as a float, a reliability strictly between 0 and 1.

    Raises:
        InputError: Otherwise.
    """
    if not (isinstance(target, int | float | np.floating) and 0.0 < target < 1.0):
        raise InputError(f"target must be a reliability in (0, 1), got target={target!r}")
    return float(target)


def check_solver_options(name: str, tol: float, max_iter: int, on_failure: str) -> None:
    """Validate the optimizer options shared by the formulations (``name`` labels messages).

    Raises:
        InputError: Unless ``tol > 0``, ``max_iter`` an integer >= 1 and ``on_failure`` one
            of ``"warn"``, ``"raise"``.
    """
    if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
        raise InputError(f"{name}: tol must be > 0, got tol={tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 1:
        raise InputError(f"{name}: max_iter must be an integer >= 1, got max_iter={max_iter!r}")
    if on_failure not in ("warn", "raise"):
        raise InputError(f"{name}: on_failure must be 'warn' or 'raise', got {on_failure!r}")
