"""The tolerance file of a built suspension, from the ``[tolerances]`` section of its
hardpoint table: the same layout as ``docs/tolerances.md`` without ``nominal`` (the nominals
are read off the built URDF, so they always match the geometry).

The text written is validated with :func:`macpherson.description.tolerances.parse_tolerances`
against the
built suspension before it is returned: a nominal that disagreed would be an error here, not
in the user's next command.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np

from macpherson.description.hardpoints import HardpointTable, suggest
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import BUSHING_AXES, KINDS, UNITS, parse_tolerances
from macpherson.description.writer import toml_value
from macpherson.exceptions import FormatError, ToleranceFileError

__all__ = ["tolerance_text", "nominal"]

_TOP = ("sigma_rule", "compare_with_paper", "limits", "variable")
_VAR = (
    "name",
    "label",
    "kind",
    "element",
    "component",
    "unit",
    "tolerance",
    "cost_weight",
    "distribution",
    "tolerance_min",
    "tolerance_max",
)


def nominal(spec: SuspensionSpec, kind: str, element: str, component: str | None) -> float:
    """Nominal value of a design variable in the suspension, in the kind's unit.

    Raises:
        KeyError: the element does not exist (the validation names it properly).
    """
    f = UNITS[KINDS[kind][0]]
    if kind == "length":
        cname, _, side = element.partition(":")
        c = next(c for c in spec.closures if c.name == cname)
        return float(np.linalg.norm(c.p_ap if side == "A" else c.p_bq)) / f
    if kind == "position":
        return spec.joint(element).xyz["xyz".index(component)] / f
    if kind in BUSHING_AXES:
        trans, axes = BUSHING_AXES[kind]
        b = next(b for b in spec.bushings if b.name == element)
        return (b.force_stiffness if trans else b.torque_stiffness)[axes[0]] / f
    return 0.0  # clearances: zero at nominal


def tolerance_text(table: HardpointTable, spec: SuspensionSpec, urdf_name: str) -> str:
    """The tolerance file (TOML text) of ``spec`` built from ``table``.

    Raises:
        FormatError: no ``[tolerances]`` section, an unknown key, or a variable naming an
            element the template does not have (one line naming the table and the key).
    """
    raw = table.tolerances

    def fail(key: str, msg: str) -> FormatError:
        return FormatError(msg, path=table.path, element=key)

    if not raw:
        raise fail("tolerances", "no [tolerances] section: nothing to write for --tolerances-out")
    for k in raw:
        if k not in _TOP:
            raise fail(f"tolerances.{k}", f"unknown key '{k}'{suggest(k, _TOP)}")
    variables = raw.get("variable")
    if not isinstance(variables, list) or not variables:
        raise fail("tolerances.variable", "no [[tolerances.variable]] entries")
    lines = [
        f"# Design variables and tolerances of {urdf_name}, written by macpherson build from",
        f"# {table.path}: the nominals are those of the built geometry.",
        "# Layout and kinds: docs/tolerances.md.",
        "",
        f"suspension = {toml_value(urdf_name)}",
        f"sigma_rule = {toml_value(raw.get('sigma_rule', 3.0))}",
    ]
    if "compare_with_paper" in raw:
        lines.append(f"compare_with_paper = {toml_value(raw['compare_with_paper'])}")
    limits = raw.get("limits", {})
    if limits:
        if not isinstance(limits, dict):
            raise fail("tolerances.limits", "limits must be a table")
        lines += ["", "[limits]"] + [f"{k} = {toml_value(v)}" for k, v in limits.items()]
    for i, v in enumerate(variables):
        where = f"tolerances.variable[{i}]"
        if not isinstance(v, dict):
            raise fail(where, "each [[tolerances.variable]] must be a table")
        for k in v:
            if k == "nominal":
                raise fail(f"{where}.nominal", "nominal is computed from the hardpoints: remove it")
            if k not in _VAR:
                raise fail(f"{where}.{k}", f"unknown key '{k}'{suggest(k, _VAR)}")
        kind, element = v.get("kind"), v.get("element")
        if kind not in KINDS:
            raise fail(f"{where}.kind", f"kind = {kind!r} is unknown (kinds: {', '.join(KINDS)})")
        try:
            nom = nominal(spec, kind, str(element), v.get("component"))
        except (KeyError, StopIteration, ValueError, TypeError):
            raise fail(
                f"{where}.element",
                f"element = {element!r} (component = {v.get('component')!r}) is not a "
                f"{kind} site of the built suspension",
            ) from None
        entry = dict(v)
        entry.setdefault("unit", KINDS[kind][0])
        entry["nominal"] = round(nom, 6) if math.isfinite(nom) else nom
        order = [k for k in _VAR if k in entry and k != "tolerance"] + ["nominal", "tolerance"]
        lines += ["", "[[variable]]"] + [
            f"{k} = {toml_value(entry[k])}" for k in order if k in entry
        ]
    text = "\n".join(lines) + "\n"
    try:
        parse_tolerances(tomllib.loads(text), spec, path=f"<tolerances of {table.path}>")
    except ToleranceFileError as exc:
        raise fail("tolerances", str(exc)) from None
    return text
