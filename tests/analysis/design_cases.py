"""Shared cases of the geometry-design tests: the small design problems, their TOML text,
the moved geometry rebuilt from the bundled files, and central differences of a
:class:`~macpherson.analysis.design.DesignSetup`'s objective and constraints."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from macpherson.analysis.design import DesignSetup
from macpherson.analysis.variants import apply_overrides
from macpherson.description.load import load_suspension, suspension_tolerance_data
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerance_model import ToleranceSpec
from macpherson.description.tolerances import parse_tolerances

__all__ = [
    "EXAMPLES",
    "MOVE_MM",
    "MOVE_OVERRIDES",
    "central_constraints",
    "central_objective",
    "design_step",
    "dw_problem",
    "moved_z",
    "optimal_overrides",
    "rebuilt",
    "strut_problem",
    "toml",
]

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
#: The tie-rod points' move [mm] (T.z, H.x, H.z) of the "rebuilt from the files" checks, and
#: the same move as overrides of the bundled strut (``apply_overrides``).
MOVE_MM = (3.0, -2.0, 4.0)
MOVE_OVERRIDES = {"T.z+=": 3.0, "H.x+=": -2.0, "H.z+=": 4.0}


def strut_problem(**extra) -> dict:
    """A small strut problem: the tie-rod points in two coordinates, toe change target,
    tolerance co-optimization, three positions, a packaging box and a minimum length."""
    data = {
        "suspension": "macpherson",
        "travel": {"from_mm": -40.0, "to_mm": 40.0, "step_mm": 40.0},
        "variable": [
            {"hardpoint": "T", "components": ["z"], "min_mm": -15.0, "max_mm": 15.0},
            {"hardpoint": "H", "components": ["x", "z"], "min_mm": -15.0, "max_mm": 15.0},
        ],
        "target": [{"characteristic": "toe", "change": True, "value": 0.0, "over_mm": [-40, 40]}],
        "reliability": {"target": 0.997, "characteristics": ["toe", "camber", "caster"]},
        "tolerances_optimization": {"optimize": True, "cost_cap": "min_cost"},
        "packaging": {
            "box": [{"hardpoint": "H", "min_mm": [1090, 600, 140], "max_mm": [1120, 700, 170]}],
            "min_length": [{"from": "T", "to": "H", "min_mm": 330.0}],
        },
    }
    data.update(extra)
    return data


def dw_problem(**extra) -> dict:
    """The double wishbone: the upper arm's inner axis moved in z (UR linked to UF), camber
    gain target at 0, camber and caster reliability with the file's tolerances."""
    data = {
        "suspension": "double_wishbone",
        "travel": {"from_mm": -50.0, "to_mm": 50.0, "step_mm": 25.0},
        "variable": [{"hardpoint": "UF", "components": ["z"], "min_mm": -15.0, "max_mm": 15.0}],
        "link": [{"hardpoint": "UR", "component": "z", "follows": "UF.z"}],
        "target": [{"characteristic": "camber_gain", "value": -18.0, "at_mm": 0.0}],
        "reliability": {"target": 0.997, "characteristics": ["camber", "caster"]},
    }
    data.update(extra)
    return data


def _nested(v) -> bool:
    return isinstance(v, dict) or (isinstance(v, list) and bool(v) and isinstance(v[0], dict))


def toml(data: dict) -> str:
    """A tiny TOML writer for the test problems (tables, arrays of tables, scalars, lists)."""

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines, tables = [], []
    for k, v in data.items():
        if _nested(v):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {val(v)}")

    def emit(prefix, v):
        if isinstance(v, dict):
            scal = {a: b for a, b in v.items() if not _nested(b)}
            lines.append(f"[{prefix}]")
            lines.extend(f"{a} = {val(b)}" for a, b in scal.items())
            for a, b in v.items():
                if _nested(b):
                    emit(f"{prefix}.{a}", b)
        else:
            for row in v:
                lines.append(f"[[{prefix}]]")
                lines.extend(f"{a} = {val(b)}" for a, b in row.items())

    for k, v in tables:
        emit(k, v)
    return "\n".join(lines) + "\n"


def rebuilt(
    name: str, overrides: dict, *, tolerances: str | None = None
) -> tuple[SuspensionSpec, ToleranceSpec]:
    """The bundled suspension ``name`` rebuilt from its files with ``overrides``
    (``apply_overrides``: the tolerance nominals follow the move) and its tolerances
    (``tolerances``: another tolerance file)."""
    susp = load_suspension(name)
    data, label = suspension_tolerance_data(susp, tolerances)
    spec, data = apply_overrides(susp.spec, data, overrides)
    return spec, parse_tolerances(data, spec, path=label)


def optimal_overrides(optimal: dict, hardpoints: tuple[str, ...] = ("UF", "UR")) -> dict:
    """Overrides setting ``hardpoints`` to the design's reported optimum (the ``optimal``
    entry of ``macpherson design --json``: ``hardpoints_mm``)."""
    return {
        f"{hp}.{ax}": optimal["hardpoints_mm"][hp][k]
        for hp in hardpoints
        for k, ax in enumerate("xyz")
    }


def moved_z(s: DesignSetup, moves=(2.0, -3.0, 1.5)) -> np.ndarray:
    """The design vector with the hardpoints moved by ``moves`` [mm] and every log-tolerance
    moved by ``0.1 cos(k)``: a point off the initial design in every coordinate."""
    z = s.z0()
    z[: len(moves)] = moves
    z[len(moves) :] = 0.1 * np.cos(np.arange(z.size - len(moves)))
    return z


def design_step(s: DesignSetup, j: int) -> float:
    """The central-difference step of coordinate ``j``: 0.02 mm for a hardpoint, 1e-4 for a
    log-tolerance."""
    return 0.02 if j < s.n_var else 1e-4


def central_constraints(
    s: DesignSetup, z: np.ndarray, j: int, *, h: float | None = None, rows=slice(None)
) -> np.ndarray:
    """Central difference of ``s.constraints`` (the full computation: each side rebuilt and
    re-solved) in coordinate ``j`` of ``z``, step ``h`` (default :func:`design_step`), at
    ``rows``."""
    h = design_step(s, j) if h is None else h
    e = np.zeros(z.size)
    e[j] = h
    up = s.constraints(z + e, jacobian=False)[rows]
    return (up - s.constraints(z - e, jacobian=False)[rows]) / (2 * h)


def central_objective(s: DesignSetup, z: np.ndarray, j: int, *, h: float | None = None) -> float:
    """Central difference of the objective ``s.objective`` in coordinate ``j`` of ``z``,
    step ``h`` (default :func:`design_step`)."""
    h = design_step(s, j) if h is None else h
    e = np.zeros(z.size)
    e[j] = h
    return (s.objective(z + e)[0] - s.objective(z - e)[0]) / (2 * h)
