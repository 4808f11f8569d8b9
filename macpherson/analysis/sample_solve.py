"""Solving one sampled design on a worker: the worker's model context and the
continuation from the nominal design for a sample whose Newton fails.

A Monte Carlo or Sobol worker builds its model once (:func:`model_context`, the
``initializer`` of :func:`macpherson.execution.parallel.run_chunks`) from the sources that
travel to it (:func:`model_source`: a parsed spec or tolerance set as it is, a path as text).
A sampled design whose chord iteration from the nominal solution diverges is retried by
continuation: the designs ``x0 + t (x - x0)`` for ``t`` in :data:`CONTINUATION`, each started
from the previous one's solution with full Newton steps (:func:`continued_values`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import ToleranceSpec, load_tolerances
from macpherson.description.urdf_format import load_spec
from macpherson.sensitivity.direct import build_sensitivity_model
from macpherson.sensitivity.perturbed import PositionModel

__all__ = [
    "CONTINUATION",
    "continuation",
    "continued_values",
    "model_source",
    "model_context",
]

#: Continuation steps ``t`` from the nominal design toward a sample that fails to assemble.
CONTINUATION = (0.25, 0.5, 0.75, 1.0)

_S = TypeVar("_S")


def continuation(
    x0: np.ndarray,
    x: np.ndarray,
    step: Callable[[np.ndarray, _S | None], _S],
    *,
    steps: tuple[float, ...] = CONTINUATION,
) -> _S:
    """The continuation from the nominal design ``x0`` to the design ``x`` (components
    [SI]): ``step(x_t, previous)`` solves the design ``x_t = x0 + t (x - x0)`` for each ``t``
    of ``steps`` in order, started from the previous step's solution (``None`` for the first:
    the nominal solution); the last step's solution is returned (``steps`` ending at 1: the
    design ``x``'s). Used by the corner's and the axle's Monte Carlo for a sample whose
    Newton from the nominal solution fails.

    Raises:
        Whatever ``step`` raises (a step that fails: the design is not reached)."""
    start = None
    for t in steps:
        start = step(x0 + t * (x - x0), start)
    return start


def continued_values(pm: PositionModel, x: np.ndarray) -> dict[str, float]:
    """Characteristics [SI] of design ``x`` (components [SI]) at ``pm``'s position by
    continuation from the nominal design (:data:`CONTINUATION`), for a design whose Newton
    from the nominal solution fails.

    Raises:
        AssemblyError: it fails even so."""

    def step(xt: np.ndarray, start: tuple | None) -> tuple:
        return xt, pm.solve(xt, start=start)[0]

    return pm.values(x, start=continuation(pm.x0, x, step, steps=CONTINUATION[:-1]))


def model_source(
    x: str | Path | SuspensionSpec | ToleranceSpec,
) -> str | SuspensionSpec | ToleranceSpec:
    """A worker's model source (an ``initargs`` item of :func:`model_context`): a parsed spec
    or tolerance set as it is (a suspension built from a hardpoint table has no file), a path
    as text."""
    return x if isinstance(x, SuspensionSpec | ToleranceSpec) else str(x)


def model_context(
    urdf: str | SuspensionSpec,
    tolerances: str | ToleranceSpec,
    mode: str,
    positions: tuple[float, ...],
    guesses: tuple | None,
    chunk: int = 0,
    strict: bool = False,
) -> dict:
    """A worker's context (:func:`~macpherson.execution.parallel.run_chunks` initializer):
    the sensitivity model ``"sm"``, the tolerances ``"tol"``, a
    :class:`~macpherson.sensitivity.perturbed.PositionModel` per position (``"pms"``,
    started from ``guesses``, nominal ``(q, lam)`` per position, if given), and the run's
    ``"chunk"`` size and ``"strict"`` flag.

    Args:
        urdf, tolerances: :func:`model_source` items; positions: [m]."""
    spec = urdf if isinstance(urdf, SuspensionSpec) else load_spec(urdf)
    tol = tolerances if isinstance(tolerances, ToleranceSpec) else load_tolerances(tolerances, spec)
    sm = build_sensitivity_model(spec, tol, mode=mode)
    pms = []
    for i, s in enumerate(positions):
        qg, lg = guesses[i] if guesses is not None else (None, None)
        pms.append(PositionModel(sm, tol, s, q_guess=qg, lam_guess=lg))
    return {"sm": sm, "tol": tol, "pms": pms, "chunk": chunk, "strict": strict}
