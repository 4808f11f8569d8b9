"""The optimized tolerances as tolerance files: the study's tolerance file (TOML) with every
``tolerance`` replaced by an optimum's, read back exactly (``--tolerances``)."""

from __future__ import annotations

from collections.abc import Mapping

from macpherson.analysis.study import StudyResult
from macpherson.description.writer import toml_key, toml_value
from macpherson.exceptions import ModelError
from macpherson.output.tables import formulation

__all__ = ["TOLERANCE_FILES", "optimal_tolerance_text"]

#: The optimized tolerances as tolerance files (the tolerance file's layout), per optimum.
TOLERANCE_FILES = {
    "min_cost": "optimal_min_cost.tolerances.toml",
    "paper": "optimal_paper.tolerances.toml",
}


def optimal_tolerance_text(r: StudyResult, key: str) -> str:
    """The study's tolerance file with every ``tolerance`` replaced by the optimum ``key``'s
    (``"paper"``, ``"min_cost"``): the same suspension, nominals, limits and options, so it
    is read back (``--tolerances``) to the optimum's tolerances exactly."""
    data = r.tolerance_data
    if not data:
        raise ModelError("the study holds no tolerance file to write the optimum into")
    t_opt = r.optima[key].allocation.T_opt
    variables = data.get("variable", [])
    if len(variables) != len(t_opt):  # pragma: no cover - the study read this very file
        raise ModelError("the tolerance file and the optimum disagree on the variables")
    lines = [
        f"# Optimal tolerances ({formulation(r, key)}) of the study of {r.spec.name},",
        f"# written by macpherson study from {r.tolerances.path}; target reliability "
        f"{r.options.target}. Layout: docs/tolerances.md.",
        "",
    ]
    tables = {k: v for k, v in data.items() if isinstance(v, Mapping)}
    lines += [
        f"{toml_key(k)} = {toml_value(v)}"
        for k, v in data.items()
        if k != "variable" and k not in tables
    ]
    for name, table in tables.items():
        lines += ["", f"[{toml_key(name)}]"]
        lines += [f"{toml_key(k)} = {toml_value(v)}" for k, v in table.items()]
    for v, t in zip(variables, t_opt, strict=True):
        entry = dict(v)
        entry["tolerance"] = float(t)
        lines += ["", "[[variable]]"]
        lines += [f"{toml_key(k)} = {toml_value(x)}" for k, x in entry.items()]
    return "\n".join(lines) + "\n"
