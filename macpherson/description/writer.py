"""A :class:`~macpherson.description.hardpoints.HardpointTable` written back as TOML (project
frame, mm): the editable form of an imported suspension (``import-chrono
--hardpoints-out``). Reading the text back gives the same table (to rounding in the last
digit of the mm values)."""

from __future__ import annotations

import json
import math

import numpy as np

from macpherson.description.hardpoints import HardpointTable

__all__ = ["table_toml"]

_DEG = math.pi / 180.0


def _mm(v) -> str:
    return "[" + ", ".join(repr(round(float(x) * 1e3, 9)) for x in np.asarray(v)) + "]"


def _s(text: str) -> str:
    return json.dumps(text)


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
    out += [f"{k} = {_mm(v)}" for k, v in table.points.items()]
    out += ["", "[wheel]", f"centre = {_mm(w.centre)}"]
    out += [f"tyre_radius = {round(w.tyre_radius * 1e3, 9)!r}", f"width = {w.width * 1e3!r}"]
    if w.spin_axis is not None:
        out.append(f"spin_axis = [{', '.join(repr(float(x) + 0.0) for x in w.spin_axis)}]")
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
            f"[bushings.{name}]           # N/mm, N mm/deg",
            f"radial = {b.force[0] * 1e-3!r}",
            f"axial = {b.force[2] * 1e-3!r}",
            f"conical = {b.torque[0] * 1e3 * _DEG!r}",
            f"torsional = {b.torque[2] * 1e3 * _DEG!r}",
        ]
        if b.axis is not None:
            out.append(f"axis = [{', '.join(repr(float(x) + 0.0) for x in b.axis)}]")
    for name, (a, b) in table.universals.items():
        out += [
            "",
            f"[universal.{name}]",
            f"chassis = [{', '.join(repr(float(x) + 0.0) for x in a)}]",
            f"link = [{', '.join(repr(float(x) + 0.0) for x in b)}]",
        ]
    if table.rack is not None:
        out += [
            "",
            "[rack]",
            f"axis = [{', '.join(repr(float(x) + 0.0) for x in table.rack.axis)}]",
            f"travel = {round(table.rack.travel * 1e3, 9)!r}",
        ]
    return "\n".join(out) + "\n"
