"""A :class:`~macpherson.description.hardpoints.HardpointTable` written back as TOML (project
frame, mm): the editable form of an imported suspension (``import-chrono
--hardpoints-out``). Reading the text back gives the same table, every section the reader
reads (stops and the raw ``[tolerances]`` section included), to rounding in the last digit
of the mm values (``tests/description/test_writer.py``)."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from macpherson.description.hardpoints import HardpointTable

__all__ = ["table_toml", "toml_value", "toml_key"]

_DEG = math.pi / 180.0
_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _mm(v) -> str:
    return "[" + ", ".join(repr(round(float(x) * 1e3, 9)) for x in np.asarray(v)) + "]"


def _s(text: str) -> str:
    return json.dumps(text)


def toml_key(k: str) -> str:
    """A TOML key: bare where TOML allows (``A-Za-z0-9_-``), else quoted."""
    return k if _BARE.fullmatch(k) else json.dumps(k)


def _vec(v) -> str:
    return "[" + ", ".join(repr(float(x) + 0.0) for x in v) + "]"


def toml_value(v: Any) -> str:
    """A TOML value (inline: booleans, numbers, strings, arrays, inline tables) for ``v``.

    Raises:
        TypeError: ``v`` (or an item of it) has no TOML form here (e.g. a datetime).
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else repr(v)  # numpy floats too
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML value for {v!r}")


def _section(name: str, raw: dict) -> list[str]:
    """Lines of table ``[name]`` holding the decoded ``raw``: its values first, then each
    sub-table ``[name.KEY]`` and each array of tables ``[[name.KEY]]`` (items inline)."""
    out = ["", f"[{name}]"]
    nested = []
    for k, v in raw.items():
        if isinstance(v, Mapping):
            nested += ["", f"[{name}.{toml_key(k)}]"] + [
                f"{toml_key(a)} = {toml_value(x)}" for a, x in v.items()
            ]
        elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
            for item in v:
                nested += ["", f"[[{name}.{toml_key(k)}]]"]
                nested += [f"{toml_key(a)} = {toml_value(x)}" for a, x in item.items()]
        else:
            out.append(f"{toml_key(k)} = {toml_value(v)}")
    return out + nested


def _end(e) -> str:
    """A stop end: a point name, or a position [m] written in mm."""
    return _s(e) if isinstance(e, str) else _mm(e)


def table_toml(table: HardpointTable) -> str:
    """TOML text of ``table`` in the project frame and mm (``docs/hardpoint-tables.md``)."""
    w = table.wheel
    out = [
        f"# Hardpoint table written from {table.path} (docs/hardpoint-tables.md).",
        "",
    ]
    for key in ("template", "name", "title", "generated_by"):
        v = getattr(table, key)
        if v is not None:
            out.append(f"{key} = {_s(v)}")
    out += [
        'frame = "project"          # x rearward, y outboard (right wheel), z up',
        f'side = "{"right" if table.side > 0 else "left"}"',
        'unit = "mm"',
        "",
        "[hardpoints]",
    ]
    out += [f"{toml_key(k)} = {_mm(v)}" for k, v in table.points.items()]
    out += ["", "[wheel]", f"centre = {_mm(w.centre)}"]
    out += [
        f"tyre_radius = {round(w.tyre_radius * 1e3, 9)!r}",
        f"width = {round(w.width * 1e3, 9)!r}",
    ]
    if w.spin_axis is not None:
        out.append(f"spin_axis = {_vec(w.spin_axis)}")
    else:
        out.append(f"static_toe = {w.static_toe / _DEG!r}       # deg")
        out.append(f"static_camber = {w.static_camber / _DEG!r}    # deg")
    s = table.spring
    if s is not None:
        out += ["", "[spring]", f"rate = {s.rate * 1e-3!r}             # N/mm"]
        if s.free_length is not None:
            out.append(f"free_length = {round(s.free_length * 1e3, 9)!r}")
        else:
            out.append(f"preload = {s.preload!r}          # N")
        out += [f"upper = {_mm(s.upper)}", f"lower = {_mm(s.lower)}"]
        if s.on is not None:
            out.append(f"on = {_s(s.on)}")
    for name, b in table.bushings.items():
        out += [
            "",
            f"[bushings.{toml_key(name)}]           # N/mm, N mm/deg",
            f"radial = {b.force[0] * 1e-3!r}",
            f"axial = {b.force[2] * 1e-3!r}",
            f"conical = {b.torque[0] * 1e3 * _DEG!r}",
            f"torsional = {b.torque[2] * 1e3 * _DEG!r}",
        ]
        if b.axis is not None:
            out.append(f"axis = {_vec(b.axis)}")
    for name, (a, b) in table.universals.items():
        out += [
            "",
            f"[universal.{toml_key(name)}]",
            f"chassis = {_vec(a)}",
            f"link = {_vec(b)}",
        ]
    if table.rack is not None:
        out += [
            "",
            "[rack]",
            f"axis = {_vec(table.rack.axis)}",
            f"travel = {round(table.rack.travel * 1e3, 9)!r}",
        ]
    for name, st in table.stops.items():
        out += [
            "",
            f"[bump_stops.{toml_key(name)}]",
            f"type = {_s(st.stop)}",
            f"upper = {_end(st.upper)}",
            f"lower = {_end(st.lower)}",
        ]
        if st.on is not None:
            out.append(f"on = {_s(st.on)}")
        out += [
            f"clearance = {round(st.clearance * 1e3, 9)!r}",
            f"deflection_mm = {toml_value(list(st.deflection_mm))}",
            f"force_N = {toml_value(list(st.force_N))}",
        ]
    if table.tolerances is not None:
        out += _section("tolerances", table.tolerances)
    return "\n".join(out) + "\n"
