"""Hardpoint tables: a suspension corner described in vehicle coordinates (TOML, mm).

A table declares its frame (``"project"``: x rearward, y outboard for a right wheel, z up;
``"iso8855"``: x forward, y left, z up), the corner it describes (``side = "right"|"left"``)
and its length unit (``"mm"``, the default, or ``"m"``). Reading converts everything to this
project's frame in SI units; :meth:`HardpointTable.mirrored` gives the other corner. The
format is documented in ``docs/hardpoint-tables.md``.

Reading is strict: an unknown key is refused with the nearest valid key suggested, and every
error is one :class:`~macpherson.exceptions.FormatError` line naming the file, the key, the
value and the valid range. The plausibility checks of :mod:`macpherson.description.sanity`
run on every table a template builds.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from macpherson.elements.bump_stop import check_curve, check_stop_type
from macpherson.exceptions import FormatError

__all__ = [
    "FRAMES",
    "Bushing",
    "Rack",
    "SpringTable",
    "StopTable",
    "WheelTable",
    "HardpointTable",
    "load_hardpoints",
    "parse_hardpoints",
    "suggest",
    "to_project",
    "design_free_length",
]

#: Frames a table may be written in: name -> diagonal of the rotation to the project frame.
FRAMES: dict[str, tuple[float, float, float]] = {
    "project": (1.0, 1.0, 1.0),  # x rearward, y outboard (right wheel), z up
    "iso8855": (-1.0, -1.0, 1.0),  # x forward, y left, z up: a half turn about z
}
_UNITS = {"mm": 1e-3, "m": 1.0}
_DEG = math.pi / 180.0

_TOP_KEYS = (
    "template",
    "name",
    "title",
    "generated_by",
    "frame",
    "side",
    "unit",
    "hardpoints",
    "wheel",
    "spring",
    "bushings",
    "rack",
    "universal",
    "bump_stops",
    "tolerances",
)
_WHEEL_KEYS = ("centre", "tyre_radius", "width", "spin_axis", "static_toe", "static_camber")
_SPRING_KEYS = ("rate", "free_length", "preload", "upper", "lower", "on")
_BUSHING_KEYS = ("radial", "axial", "conical", "torsional", "axis")
_RACK_KEYS = ("axis", "travel")
_UNIVERSAL_KEYS = ("chassis", "link")
_STOP_KEYS = ("type", "upper", "lower", "on", "clearance", "deflection_mm", "force_N")


def suggest(key: str, valid: tuple[str, ...] | list[str]) -> str:
    """``" (did you mean 'x'?)"`` for the nearest valid key, or a list of the valid keys."""
    near = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    if near:
        return f" (did you mean '{near[0]}'?)"
    return f" (valid: {', '.join(valid)})"


def to_project(v, frame: str) -> np.ndarray:
    """A vector of ``frame`` expressed in the project frame (no unit change)."""
    return np.asarray(FRAMES[frame]) * np.asarray(v, float)


@dataclass(frozen=True)
class WheelTable:
    """The wheel: centre [m], outboard spin axis (unit, project frame) or static angles.

    Attributes:
        centre: Wheel centre [m], project frame.
        tyre_radius: Loaded tyre radius [m].
        width: Tyre width [m] (the viewer's cylinder).
        spin_axis: Outboard spin axis (unit, project frame) at design, or ``None``: along
            the outboard y axis, turned by ``static_toe``/``static_camber``.
        static_toe: Static toe [rad] (toe-in positive); 0 when ``spin_axis`` is given.
        static_camber: Static camber [rad] (top outward positive).
    """

    centre: np.ndarray
    tyre_radius: float
    width: float = 0.205
    spin_axis: np.ndarray | None = None
    static_toe: float = 0.0
    static_camber: float = 0.0


@dataclass(frozen=True)
class SpringTable:
    """The coil spring (or coil-over) between a body seat and a suspension seat.

    Attributes:
        rate: Spring rate [N/m].
        upper: Seat on the body (``S0``) [m]; lower: seat on the suspension (``S1``) [m].
        free_length: Free length [m], or ``None`` when ``preload`` is given.
        preload: Spring force at design [N] (compression positive), or ``None``.
        on: The link carrying the lower seat (template-specific, e.g. ``"lower_arm"``), or
            ``None`` for the template's default.
    """

    rate: float
    upper: np.ndarray
    lower: np.ndarray
    free_length: float | None = None
    preload: float | None = None
    on: str | None = None


@dataclass(frozen=True)
class Bushing:
    """Rates of one bushing: translational [N/m] (radial, radial, axial) and rotational
    [N m/rad] (conical, conical, torsional) in the bushing frame, whose z axis is ``axis``
    (unit, project frame) or the template's default axis when ``None``."""

    force: tuple[float, float, float]
    torque: tuple[float, float, float]
    axis: np.ndarray | None = None


@dataclass(frozen=True)
class StopTable:
    """A bump or rebound stop (``sus:bump_stop``) from the body to the suspension.

    Attributes:
        stop: ``"bump"`` (touches when the ends close by ``clearance``) or ``"rebound"``
            (when they part by it).
        upper: End on the body: a point name (:meth:`HardpointTable.point`) or a position
            [m], project frame.
        lower: End on the suspension (link ``on``): a point name or a position [m].
        clearance: Change of the ends' distance from the design position to contact [m].
        deflection_mm: Curve deflections [mm] (from 0, strictly increasing).
        force_N: Curve forces [N] (from 0, never decreasing, the last above 0).
        on: The link carrying the lower end (the template's spring links), or ``None`` for
            the template's default.
    """

    stop: str
    upper: str | np.ndarray
    lower: str | np.ndarray
    clearance: float
    deflection_mm: tuple[float, ...]
    force_N: tuple[float, ...]
    on: str | None = None


@dataclass(frozen=True)
class Rack:
    """Steering rack: slide axis (unit, project frame) and travel limit [m] either way."""

    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    travel: float = 0.08


@dataclass(frozen=True)
class HardpointTable:
    """A hardpoint table, converted to the project frame and SI units.

    Attributes:
        path: Source file (``"<string>"`` or ``"<chrono:...>"`` when built in code).
        points: Hardpoint name -> position [m], project frame (read-only mapping).
        wheel, spring, rack: The corresponding sections.
        bushings: Bushing name -> rates (read-only mapping).
        universals: Rod name -> (axis fixed to the body, axis fixed to the rod) of its
            universal joint (unit, project frame), where the table gives them.
        stops: Stop name -> :class:`StopTable` of ``[bump_stops.NAME]`` (read-only mapping).
        side: ``+1`` right corner, ``-1`` left corner.
        template: Template named by the table, or ``None``.
        name: URDF robot name, or ``None`` for the template's.
        title: First line of the URDF's header comment, or ``None`` for the template's.
        generated_by: What the header names as the generator, or ``None`` (``macpherson
            build`` and the table's file name).
        tolerances: The raw ``[tolerances]`` section (see
            :mod:`macpherson.description.tolerance_table`), or ``None``.
        source_frame: Frame the file was written in (for messages).
    """

    path: str
    points: MappingProxyType
    wheel: WheelTable
    spring: SpringTable | None
    bushings: MappingProxyType
    rack: Rack | None
    side: int = 1
    template: str | None = None
    name: str | None = None
    title: str | None = None
    generated_by: str | None = None
    tolerances: Any = None
    source_frame: str = "project"
    unit: str = "mm"
    universals: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    #: Stop name -> :class:`StopTable` (read-only mapping).
    stops: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))

    def stop_ends(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Body end and suspension end [m] of stop ``name`` (point names resolved)."""
        s = self.stops[name]
        return tuple(
            self.point(e) if isinstance(e, str) else np.array(e, float) for e in (s.upper, s.lower)
        )

    def point(self, name: str) -> np.ndarray:
        """Hardpoint ``name`` [m] (a copy); ``"wheel.centre"``, ``"spring.upper"`` and
        ``"spring.lower"`` name the points of those sections."""
        if name == "wheel.centre":
            return np.array(self.wheel.centre, float)
        if name in ("spring.upper", "spring.lower"):
            return np.array(getattr(self.spring, name[7:]), float)
        return np.array(self.points[name], float)

    def mirrored(self, *, centreline_y: float = 0.0) -> HardpointTable:
        """The same suspension on the other side of the vehicle: mirrored about the vehicle
        centre plane ``y = centreline_y`` [m] (points ``y -> 2 centreline_y - y``, directions
        ``y -> -y``); mirroring twice gives the table back."""
        m = np.array([1.0, -1.0, 1.0])
        shift = np.array([0.0, 2.0 * centreline_y, 0.0])

        def mir(v):  # a direction
            return None if v is None else m * np.asarray(v, float)

        def mir_point(v):  # a point (y = 0 itself: the exact negation, as directions)
            if v is None:
                return None
            return mir(v) + shift if centreline_y else mir(v)

        def mir_end(e):  # a stop end: a point name follows its (mirrored) point
            return e if isinstance(e, str) else mir_point(e)

        w = self.wheel
        spring = self.spring
        return replace(
            self,
            points=MappingProxyType({k: mir_point(v) for k, v in self.points.items()}),
            wheel=replace(w, centre=mir_point(w.centre), spin_axis=mir(w.spin_axis)),
            spring=None
            if spring is None
            else replace(spring, upper=mir_point(spring.upper), lower=mir_point(spring.lower)),
            bushings=MappingProxyType(
                {k: replace(b, axis=mir(b.axis)) for k, b in self.bushings.items()}
            ),
            rack=None if self.rack is None else replace(self.rack, axis=mir(self.rack.axis)),
            universals=MappingProxyType(
                {k: (mir(a), mir(b)) for k, (a, b) in self.universals.items()}
            ),
            stops=MappingProxyType(
                {
                    k: replace(st, upper=mir_end(st.upper), lower=mir_end(st.lower))
                    for k, st in self.stops.items()
                }
            ),
            side=-self.side,
            title=None if self.title is None else _swap_side(self.title),
        )


def _swap_side(text: str) -> str:
    """``text`` with "right wheel" and "left wheel" exchanged (a mirrored table's title)."""
    return (
        text.replace("right wheel", "\0")
        .replace("left wheel", "right wheel")
        .replace("\0", "left wheel")
    )


def design_free_length(spring: SpringTable) -> float:
    """Free length [m]: the table's, or from its preload at the design seat distance (rounded
    to 0.1 mm, so the preload is met to within 0.05 mm times the rate)."""
    if spring.free_length is not None:
        return spring.free_length
    return round(
        float(np.linalg.norm(spring.upper - spring.lower)) + spring.preload / spring.rate, 4
    )


class _Reader:
    """Typed access to the decoded TOML with one-line errors."""

    def __init__(self, path: str, frame: str, scale: float):
        self.path, self.frame, self.scale = path, frame, scale

    def fail(self, key: str, msg: str) -> FormatError:
        return FormatError(msg, path=self.path, element=key)

    def table(self, data: dict, key: str, valid: tuple[str, ...], *, required=True) -> dict:
        raw = data.get(key.rpartition(".")[2])
        if raw is None:
            if required:
                raise self.fail(key, f"missing table [{key}]")
            return {}
        if not isinstance(raw, dict):
            raise self.fail(key, f"{key} = {raw!r} must be a table [{key}]")
        self.known(raw, key, valid)
        return raw

    def named_tables(
        self, data: dict, key: str, item: str, valid: tuple[str, ...]
    ) -> dict[str, tuple[str, dict]]:
        """The ``[key.NAME]`` tables of ``data``: name -> (``"key.NAME"``, table), each
        checked for unknown keys (``item`` names NAME in the message)."""
        raw = data.get(key, {})
        if not isinstance(raw, dict):
            raise self.fail(key, f"{key} must be a table of [{key}.{item}] tables")
        out = {}
        for name, t in raw.items():
            where = f"{key}.{name}"
            if not isinstance(t, dict):
                raise self.fail(where, f"{where} = {t!r} must be a table")
            self.known(t, where, valid)
            out[name] = (where, t)
        return out

    def numbers(self, raw: dict, key: str, where: str) -> tuple[float, ...]:
        """A list of finite numbers (at least one)."""
        v = raw.get(key)
        ok = isinstance(v, list) and len(v) > 0
        ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        if not ok or not all(math.isfinite(x) for x in v):
            raise self.fail(f"{where}.{key}", f"{key} = {v!r} must be a list of numbers")
        return tuple(float(x) for x in v)

    def known(self, raw: dict, where: str, valid: tuple[str, ...]) -> None:
        for k in raw:
            if k not in valid:
                raise self.fail(f"{where}.{k}", f"unknown key '{k}'{suggest(k, valid)}")

    def number(self, raw: dict, key: str, where: str, *, lo=None, hi=None, default=None):
        v = raw.get(key, default)
        name = f"{where}.{key}"
        if v is None:
            raise self.fail(name, f"missing key '{key}'")
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(name, f"{key} = {v!r} is not a finite number")
        if (lo is not None and v <= lo) or (hi is not None and v >= hi):
            rng = f"> {lo}" if hi is None else f"in ({lo}, {hi})"
            raise self.fail(name, f"{key} = {v!r} is out of range (must be {rng})")
        return float(v)

    def vector(self, v, name: str) -> np.ndarray:
        ok = isinstance(v, list) and len(v) == 3
        ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        if not ok or not all(math.isfinite(x) for x in v):
            raise self.fail(name, f"{name.rpartition('.')[2]} = {v!r} must be [x, y, z]")
        return np.asarray(v, float)

    def length(self, v):
        """A length in the file's unit -> [m] (``v / 1000`` for mm, exactly as written)."""
        return v / 1000.0 if self.scale == 1e-3 else v

    def point(self, v, name: str) -> np.ndarray:
        """A position in the file's frame and unit -> project frame [m]."""
        return to_project(self.length(self.vector(v, name)), self.frame)

    def direction(self, v, name: str) -> np.ndarray:
        d = self.vector(v, name)
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            raise self.fail(name, f"{name.rpartition('.')[2]} = {v!r} has zero length")
        return to_project(d / n, self.frame)


def parse_hardpoints(data: dict, *, path: str = "<string>") -> HardpointTable:
    """Validate a decoded hardpoint table (see the module docstring).

    Raises:
        FormatError: one line naming the file, the key, the value and the valid range.
    """
    probe = _Reader(path, "project", 1e-3)
    probe.known(data, "table", _TOP_KEYS)
    frame = data.get("frame")
    if frame not in FRAMES:
        raise probe.fail(
            "frame",
            f"frame = {frame!r} must be one of {', '.join(map(repr, FRAMES))} (project: x "
            "rearward, y outboard, z up; iso8855: x forward, y left, z up)",
        )
    side_txt = data.get("side", "right")
    if side_txt not in ("right", "left"):
        raise probe.fail("side", f"side = {side_txt!r} must be 'right' or 'left'")
    unit = data.get("unit", "mm")
    if unit not in _UNITS:
        raise probe.fail("unit", f"unit = {unit!r} must be 'mm' or 'm'")
    rd = _Reader(path, frame, _UNITS[unit])
    texts = {}
    for key in ("template", "name", "title", "generated_by"):
        v = data.get(key)
        if v is not None and (not isinstance(v, str) or not v.strip()):
            raise rd.fail(key, f"{key} = {v!r} must be a non-empty string")
        texts[key] = v

    raw_pts = data.get("hardpoints")
    if not isinstance(raw_pts, dict) or not raw_pts:
        raise rd.fail("hardpoints", "missing table [hardpoints] (name = [x, y, z])")
    points = {k: rd.point(v, f"hardpoints.{k}") for k, v in raw_pts.items()}

    w = rd.table(data, "wheel", _WHEEL_KEYS)
    if "centre" not in w:
        raise rd.fail("wheel.centre", "missing key 'centre' ([x, y, z] of the wheel centre)")
    has_angles = "static_toe" in w or "static_camber" in w
    if "spin_axis" in w and has_angles:
        raise rd.fail("wheel.spin_axis", "give spin_axis or static_toe/static_camber, not both")
    wheel = WheelTable(
        centre=rd.point(w["centre"], "wheel.centre"),
        tyre_radius=rd.length(rd.number(w, "tyre_radius", "wheel", lo=0.0)),
        width=rd.length(
            rd.number(w, "width", "wheel", lo=0.0, default=205.0 if unit == "mm" else 0.205)
        ),
        spin_axis=rd.direction(w["spin_axis"], "wheel.spin_axis") if "spin_axis" in w else None,
        static_toe=rd.number(w, "static_toe", "wheel", lo=-10.0, hi=10.0, default=0.0) * _DEG,
        static_camber=rd.number(w, "static_camber", "wheel", lo=-10.0, hi=10.0, default=0.0) * _DEG,
    )

    spring = None
    s = rd.table(data, "spring", _SPRING_KEYS, required=False)
    if s:
        for key in ("upper", "lower"):
            if key not in s:
                raise rd.fail(f"spring.{key}", f"missing key '{key}' (spring seat [x, y, z])")
        if ("free_length" in s) == ("preload" in s):
            raise rd.fail("spring", "give exactly one of free_length [length unit] or preload [N]")
        on = s.get("on")
        if on is not None and not isinstance(on, str):
            raise rd.fail("spring.on", f"on = {on!r} must be a link name")
        spring = SpringTable(
            rate=rd.number(s, "rate", "spring", lo=0.0) * 1e3,  # N/mm -> N/m
            upper=rd.point(s["upper"], "spring.upper"),
            lower=rd.point(s["lower"], "spring.lower"),
            free_length=rd.length(rd.number(s, "free_length", "spring", lo=0.0))
            if "free_length" in s
            else None,
            preload=rd.number(s, "preload", "spring") if "preload" in s else None,
            on=on,
        )

    bushings = {}
    for name, (where, b) in rd.named_tables(data, "bushings", "NAME", _BUSHING_KEYS).items():
        radial = rd.number(b, "radial", where, lo=0.0) * 1e3  # N/mm -> N/m
        axial = rd.number(b, "axial", where, lo=0.0) * 1e3
        conical = rd.number(b, "conical", where, lo=0.0) * 1e-3 / _DEG  # N mm/deg -> N m/rad
        torsional = rd.number(b, "torsional", where, lo=0.0) * 1e-3 / _DEG
        bushings[name] = Bushing(
            (radial, radial, axial),
            (conical, conical, torsional),
            rd.direction(b["axis"], f"{where}.axis") if "axis" in b else None,
        )

    rack = None
    r = rd.table(data, "rack", _RACK_KEYS, required=False)
    if "rack" in data:
        rack = Rack(
            axis=rd.direction(r["axis"], "rack.axis") if "axis" in r else np.array([0.0, 1, 0]),
            travel=rd.length(
                rd.number(r, "travel", "rack", lo=0.0, default=80.0 if unit == "mm" else 0.08)
            ),
        )
    universals = {}
    for name, (where, u) in rd.named_tables(data, "universal", "ROD", _UNIVERSAL_KEYS).items():
        for k in _UNIVERSAL_KEYS:
            if k not in u:
                raise rd.fail(f"{where}.{k}", f"missing key '{k}' (axis [x, y, z])")
        a, b = (
            rd.direction(u["chassis"], f"{where}.chassis"),
            rd.direction(u["link"], f"{where}.link"),
        )
        if np.linalg.norm(np.cross(a, b)) < 0.1:
            raise rd.fail(
                where, f"the two axes {u['chassis']} and {u['link']} are (nearly) parallel"
            )
        universals[name] = (a, b)
    names = (*points, "wheel.centre") + (("spring.upper", "spring.lower") if spring else ())
    stops = {
        name: _stop(rd, where, st, names)
        for name, (where, st) in rd.named_tables(data, "bump_stops", "NAME", _STOP_KEYS).items()
    }
    tol = data.get("tolerances")
    if tol is not None and not isinstance(tol, dict):
        raise rd.fail("tolerances", "tolerances must be a table [tolerances]")
    return HardpointTable(
        path=path,
        points=MappingProxyType(points),
        wheel=wheel,
        spring=spring,
        bushings=MappingProxyType(bushings),
        rack=rack,
        side=1 if side_txt == "right" else -1,
        template=texts["template"],
        name=texts["name"],
        title=texts["title"],
        generated_by=texts["generated_by"],
        tolerances=tol,
        source_frame=frame,
        unit=unit,
        universals=MappingProxyType(universals),
        stops=MappingProxyType(stops),
    )


def _stop(rd: _Reader, where: str, st: dict, names: tuple[str, ...]) -> StopTable:
    """One ``[bump_stops.NAME]`` table (``names``: the table's named points)."""
    kind = st.get("type", "bump")
    check_stop_type(kind, path=rd.path, element=f"{where}.type")
    ends = {}
    for key in ("upper", "lower"):
        v = st.get(key)
        if v is None:
            raise rd.fail(f"{where}.{key}", f"missing key '{key}' (a hardpoint name or [x, y, z])")
        if isinstance(v, str) and v not in names:
            raise rd.fail(
                f"{where}.{key}", f"{key} = {v!r} is not a point of this table{suggest(v, names)}"
            )
        ends[key] = v if isinstance(v, str) else rd.point(v, f"{where}.{key}")
    on = st.get("on")
    if on is not None and not isinstance(on, str):
        raise rd.fail(f"{where}.on", f"on = {on!r} must be a link name")
    clearance = rd.number(st, "clearance", where)
    if clearance < 0.0:
        raise rd.fail(
            f"{where}.clearance", f"clearance = {clearance!r} is out of range (must be >= 0)"
        )
    clearance = rd.length(clearance)
    d_mm = rd.numbers(st, "deflection_mm", where)
    f_n = rd.numbers(st, "force_N", where)
    check_curve(d_mm, f_n, path=rd.path, element=where)
    return StopTable(kind, ends["upper"], ends["lower"], clearance, d_mm, f_n, on)


def load_hardpoints(path: str | Path) -> HardpointTable:
    """Read and validate a hardpoint table (TOML).

    Raises:
        FormatError: unreadable file, invalid TOML, or an invalid table.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise FormatError(f"cannot read file ({exc.strerror})", path=str(p)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FormatError(f"not valid TOML ({exc})", path=str(p)) from None
    return parse_hardpoints(data, path=str(p))
