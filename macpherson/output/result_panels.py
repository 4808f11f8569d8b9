"""What a result file holds, ready to draw: its kind, recognized by its keys, and its panels
(one per characteristic: the curves in the file's units and the axis labels).

Kinds (the ``--json`` layouts of docs/cli.md):

* ``sweep`` (``macpherson sweep --json``, :meth:`SweepResult.to_dict`): ``mode``,
  ``travel_mm``, ``design``; characteristics against wheel travel;
* ``steer`` (``macpherson steer --json``, :meth:`SteeringSweep.to_dict`): ``rack_mm``,
  ``steer_deg``; against rack travel;
* ``load`` (``macpherson load --json``): ``kind`` (a load kind), ``slopes``, ``load_kN`` or
  ``load_kNm``; against the load;
* ``reliability`` (``macpherson reliability --json``): ``methods``, ``variables``,
  ``travel_mm`` and per characteristic ``reliability_mvfo``; ppm outside the band against
  travel (log axis), the nonlinear methods' estimates as points;
* ``axle`` (``macpherson axle --json``): ``kind: "axle"``, ``abscissa`` (``travel_mm``,
  ``roll_deg``, ``rack_travel_mm``, or the load event's ``load_N`` / ``load_Nm`` with its
  kind in ``load``), ``left`` and ``right`` (the sweep's characteristic
  keys: both sides on one panel) and the axle keys (``total_toe_deg``, ...: a panel each).

Axis labels carry the unit and the sign convention: a characteristic's from the registry
(:data:`~macpherson.characteristics.registry.CHARACTERISTICS`), an event quantity's from its
event module (:data:`~macpherson.events.steering.STEERING_QUANTITIES`,
:data:`~macpherson.events.loads.LOAD_QUANTITIES`), ``total_<characteristic>`` and
``cross_<characteristic>`` from the characteristic (left + right, left - right), the other
axle keys' from :data:`~macpherson.axle.events.AXLE_SIGNS`; any other key gets the unit its
name ends with. Drawing them is :mod:`macpherson.output.plots`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from macpherson.axle.events import AXLE_SIGNS
from macpherson.characteristics.registry import CHARACTERISTICS, names, unit_key
from macpherson.description.keys import nearest
from macpherson.events.loads import LOAD_KINDS, LOAD_QUANTITIES, LOAD_SIGNS
from macpherson.events.steering import STEERING_QUANTITIES
from macpherson.exceptions import FormatError
from reliability.results import freeze_fields

__all__ = [
    "AXLE_ABSCISSAE",
    "KINDS",
    "PPM_FLOOR",
    "TRAVEL_LABEL",
    "Curve",
    "Panel",
    "ResultPlot",
    "characteristic_label",
    "key_label",
    "read_result",
    "result_kind",
    "result_plot",
    "select_panels",
]

#: Result kinds recognized, in the order they are tried.
KINDS = ("axle", "reliability", "load", "steer", "sweep")
#: The abscissae of an axle result -> their axis label.
AXLE_ABSCISSAE = {
    "travel_mm": "wheel travel [mm]",
    "roll_deg": "body roll angle [deg]",
    "rack_travel_mm": "rack travel [mm]",
    "load_N": "load on each wheel [N]",
    "load_Nm": "load on each wheel [N m]",
}
#: Axis label of the wheel travel (sweeps, reliability, the study's figures).
TRAVEL_LABEL = AXLE_ABSCISSAE["travel_mm"]
#: ppm below which a log-axis reliability plot draws a value on its floor (0 ppm, a Monte
#: Carlo run without a sample outside, has no place on a log axis).
PPM_FLOOR = 1e-3
_UNIT_ATOMS = frozenset({"deg", "rad", "mm", "m", "N", "kN", "Nm", "kNm", "percent", "s"})
_AXLE_PREFIXES = {"total": "left + right", "cross": "left - right"}
_NONLINEAR = ("form", "sorm", "is", "mc")


@dataclass(frozen=True)
class Curve:
    """One line (or set of points) of a panel, in the file's units."""

    label: str
    x: np.ndarray
    y: np.ndarray
    points: bool = False

    def __post_init__(self) -> None:
        freeze_fields(self)  # read-only arrays


@dataclass(frozen=True)
class Panel:
    """One characteristic's panel: ``name`` selects it (``--only``), ``key`` is its JSON key."""

    name: str
    key: str
    ylabel: str
    curves: tuple[Curve, ...]
    log: bool = False

    def __post_init__(self) -> None:
        freeze_fields(self)


@dataclass(frozen=True)
class ResultPlot:
    """What a result draws: every panel it can draw and the ones drawn by default."""

    kind: str
    title: str
    xlabel: str
    panels: tuple[Panel, ...]
    default: tuple[str, ...]
    path: str = "<data>"

    def __post_init__(self) -> None:
        freeze_fields(self)


def characteristic_label(name: str) -> str:
    """``name [unit] (sign phrase)`` of a registered characteristic."""
    ch = CHARACTERISTICS[name]
    return f"{name} [{ch.unit}] ({ch.sign})"


def _unit_suffix(key: str) -> tuple[str, str]:
    """``("roll_stiffness", "Nm/deg")`` from ``roll_stiffness_Nm_per_deg``: the longest
    ending of unit words joined by ``_per_`` (``("key", "")`` if it ends in none)."""
    tokens = key.split("_")
    for i in range(1, len(tokens)):
        tail = tokens[i:]
        if len(tail) % 2 and all(
            (t in _UNIT_ATOMS) if j % 2 == 0 else t == "per" for j, t in enumerate(tail)
        ):
            unit = "_".join(tail).replace("_per_", "/").replace("percent", "%")
            return "_".join(tokens[:i]), unit
    return key, ""


def _quantities() -> dict[str, tuple[str, str]]:
    """JSON key -> (name, label) of every known quantity that is not a characteristic."""
    out = {}
    for table in (STEERING_QUANTITIES, LOAD_QUANTITIES):
        for name, (unit, sign) in table.items():
            out[f"{name}_{unit_key(unit)}"] = (name, f"{name} [{unit}] ({sign})")
    return out


def key_label(key: str) -> tuple[str, str]:
    """The selection name and the axis label of a JSON key (module docstring: where the
    unit and sign come from). ``toe_deg`` -> ``("toe", "toe [deg] (toe-in positive)")``."""
    by_key = {ch.key: ch.name for ch in CHARACTERISTICS.values()}
    if key in by_key:
        return by_key[key], characteristic_label(by_key[key])
    known = _quantities()
    if key in known:
        return known[key]
    prefix, _, rest = key.partition("_")
    if prefix in _AXLE_PREFIXES and rest in by_key:
        ch = CHARACTERISTICS[by_key[rest]]
        return (
            f"{prefix}_{ch.name}",
            f"{prefix} {ch.name} [{ch.unit}] ({ch.sign}; {_AXLE_PREFIXES[prefix]})",
        )
    name, unit = _unit_suffix(key)
    if key in AXLE_SIGNS:
        return name, f"{name} [{unit}] ({AXLE_SIGNS[key]})"
    return name, (f"{name} [{unit}]" if unit else name)


def read_result(path: str | Path) -> dict:
    """Read a result JSON file and check that it is one of :data:`KINDS`.

    Raises:
        FormatError: no such file, not JSON, or not a result the command line writes (one
            line naming the file).
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise FormatError(f"cannot be read ({exc.strerror or exc})", path=str(path)) from None
    except UnicodeDecodeError:
        raise FormatError("is not UTF-8 text (a result JSON file?)", path=str(path)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(
            f"is not JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})", path=str(path)
        ) from None
    result_kind(data, path=str(path))
    return data


def result_kind(data: object, *, path: str = "<data>") -> str:
    """The kind of a result dictionary (:data:`KINDS`), recognized by its keys.

    Raises:
        FormatError: none of the kinds (one line naming ``path`` and the keys found).
    """
    if isinstance(data, Mapping):
        if data.get("kind") == "axle" and {"abscissa", "left", "right"} <= data.keys():
            return "axle"
        if {"methods", "variables", "travel_mm"} <= data.keys():
            return "reliability"
        if data.get("kind") in LOAD_KINDS and "slopes" in data:
            return "load"
        if {"rack_mm", "steer_deg"} <= data.keys():
            return "steer"
        if {"mode", "travel_mm", "design"} <= data.keys():
            return "sweep"
        keys = ", ".join(list(data)[:6]) + (", ..." if len(data) > 6 else "")
        found = f"keys: {keys}" if data else "an empty object"
    else:
        found = f"a JSON {type(data).__name__}, not an object"
    raise FormatError(
        f"is not a result of macpherson sweep, steer, load, reliability or axle --json ({found})",
        path=path,
    )


def _array(data: Mapping, key: str, n: int | None, path: str, where: str = "") -> np.ndarray:
    """``data[key]`` as floats (``null`` -> NaN), checked against the abscissa's length."""
    values = data.get(key)
    try:
        y = np.array([np.nan if v is None else v for v in values], dtype=float)
    except (TypeError, ValueError):
        raise FormatError(f"'{where}{key}' is not a list of numbers", path=path) from None
    if y.ndim != 1 or (n is not None and y.size != n):
        raise FormatError(
            f"'{where}{key}' has {y.size} values, its abscissa {n}: not one result", path=path
        )
    return y


def _is_series(value: object, n: int) -> bool:
    return (
        isinstance(value, list | tuple)
        and len(value) == n
        and all(
            v is None or (isinstance(v, int | float) and v is not True and v is not False)
            for v in value
        )
    )


def _series_panels(data: Mapping, x: np.ndarray, skip: set[str], path: str) -> list[Panel]:
    """A one-curve panel for every list of ``x.size`` numbers of ``data`` (writer's order)."""
    out = []
    for key, value in data.items():
        if key in skip or not _is_series(value, x.size):
            continue
        name, label = key_label(key)
        out.append(Panel(name, key, label, (Curve(name, x, _array(data, key, x.size, path)),)))
    return out


def _present(default: Sequence[str], panels: Sequence[Panel]) -> tuple[str, ...]:
    have = {p.name for p in panels}
    return tuple(n for n in default if n in have)


def result_plot(data: Mapping, *, path: str = "<data>") -> ResultPlot:
    """Every panel a result can draw (module docstring), with its labels and the default
    selection: the sweep's console-table characteristics for a sweep (both sides) and the
    axle keys for an axle, everything for the other kinds.

    Raises:
        FormatError: not a result (:func:`result_kind`), or a series whose length is not its
            abscissa's.
    """
    kind = result_kind(data, path=path)
    table = names(view="table")
    if kind == "sweep":
        x = _array(data, "travel_mm", None, path)
        panels = _series_panels(data, x, {"travel_mm"}, path)
        title = f"Sweep ({data['mode']} mode)"
        return ResultPlot(kind, title, TRAVEL_LABEL, tuple(panels), _present(table, panels), path)
    if kind == "steer":
        x = _array(data, "rack_mm", None, path)
        panels = _series_panels(data, x, {"rack_mm"}, path)
        return ResultPlot(
            kind,
            f"Steering (ratio {data.get('steering_ratio_mm_per_deg', math.nan):.4g} mm/deg)",
            key_label("rack_mm")[1],
            tuple(panels),
            tuple(p.name for p in panels),
            path,
        )
    if kind == "load":
        load_key = next((k for k in data if k.startswith("load_")), None)
        if load_key is None:
            raise FormatError("a load result without its 'load_kN' or 'load_kNm'", path=path)
        x = _array(data, load_key, None, path)
        panels = _series_panels(data, x, {load_key}, path)
        unit = _unit_suffix(load_key)[1].replace("kNm", "kN m")
        load = data["kind"]
        return ResultPlot(
            kind,
            f"{load.capitalize()} load at {data.get('travel_mm', 0.0):+g} mm travel",
            f"{load} load [{unit}] ({LOAD_SIGNS[load]})",
            tuple(panels),
            tuple(p.name for p in panels),
            path,
        )
    if kind == "reliability":
        return _reliability_plot(data, path)
    return _axle_plot(data, path)


def _reliability_plot(data: Mapping, path: str) -> ResultPlot:
    x = _array(data, "travel_mm", None, path)
    panels = []
    for name, d in data.items():
        if not (isinstance(d, Mapping) and "reliability_mvfo" in d):
            continue
        ch = CHARACTERISTICS.get(name)
        unit = ch.unit if ch is not None else ""
        band = d.get("band_" + unit_key(unit)) if ch is not None else None
        ppm = _array(d, "ppm_mvfo", x.size, path, f"{name}.")
        curves = [Curve("MVFO", x, np.maximum(ppm, PPM_FLOOR))]
        for method in _NONLINEAR:
            est = d.get(f"reliability_{method}")
            if isinstance(est, Mapping):
                where = f"{name}.reliability_{method}."
                px = _array(est, "travel_mm", None, path, where)
                py = _array(est, "ppm", px.size, path, where)
                curves.append(Curve(method.upper(), px, np.maximum(py, PPM_FLOOR), points=True))
        shown = f" +-{band:g} {unit}" if isinstance(band, int | float) else ""
        panels.append(
            Panel(name, name, f"ppm {name} outside its band{shown}", tuple(curves), log=True)
        )
    how = "relative" if data.get("relative") else "absolute"
    title = (
        f"ppm outside the band over the travel ({data.get('mode', '?')} mode, {how} bands; "
        f"floor {PPM_FLOOR:g} ppm)"
    )
    return ResultPlot(
        "reliability", title, TRAVEL_LABEL, tuple(panels), tuple(p.name for p in panels), path
    )


def _axle_plot(data: Mapping, path: str) -> ResultPlot:
    abscissa = data["abscissa"]
    if abscissa not in AXLE_ABSCISSAE:
        raise FormatError(
            f"axle result: abscissa '{abscissa}' is not one of {', '.join(AXLE_ABSCISSAE)}",
            path=path,
        )
    x = _array(data, abscissa, None, path)
    sides = {}
    for side in ("left", "right"):
        if not isinstance(data[side], Mapping):
            raise FormatError(f"axle result: '{side}' is not an object", path=path)
        sides[side] = data[side]
    panels = []
    for key, value in sides["left"].items():
        if not _is_series(value, x.size):
            continue
        name, label = key_label(key)
        curves = [Curve("left", x, _array(sides["left"], key, x.size, path, "left."))]
        if key in sides["right"]:
            curves.append(Curve("right", x, _array(sides["right"], key, x.size, path, "right.")))
        panels.append(Panel(name, key, label, tuple(curves)))
    axle = _series_panels(data, x, {abscissa}, path)
    panels += axle
    title = f"Axle: {data.get('event', '?')} ({data.get('mode', '?')} mode)"
    xlabel = AXLE_ABSCISSAE[abscissa]
    load = data.get("load")
    if abscissa.startswith("load_") and load in LOAD_SIGNS:  # the load event: its kind
        title = f"Axle: {load} load on both wheels ({data.get('mode', '?')} mode)"
        xlabel = f"{load} {xlabel} ({LOAD_SIGNS[load]})"
    default = _present(names(view="table"), panels[: len(panels) - len(axle)])
    return ResultPlot(
        "axle",
        title,
        xlabel,
        tuple(panels),
        default + tuple(p.name for p in axle),
        path,
    )


def select_panels(rp: ResultPlot, only: Sequence[str] | None = None) -> tuple[Panel, ...]:
    """The panels named in ``only`` (names or JSON keys, in that order), else the default.

    Raises:
        FormatError: an unknown name (one line, the nearest name suggested).
    """
    if not only:
        return tuple(p for p in rp.panels if p.name in rp.default)
    by = {p.name: p for p in rp.panels} | {p.key: p for p in rp.panels}
    out = []
    for n in only:
        if n not in by:
            valid = [p.name for p in rp.panels]
            raise FormatError(
                f"no characteristic '{n}' in this {rp.kind} result{nearest(n, valid)} "
                f"(available: {', '.join(valid)})",
                path=rp.path,
                element="only",
            )
        if by[n] not in out:
            out.append(by[n])
    return tuple(out)
