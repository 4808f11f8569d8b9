"""The geometry design problem file (TOML; mm, deg, vehicle frame): what ``macpherson design``
and ``macpherson doe`` optimize or explore (docs/geometry-design.md).

::

    suspension = "macpherson"            # bundled name, URDF or hardpoint table (relative to
    tolerances = "macpherson.tolerances.toml"   # this file); tolerances: optional
    mode = "compliant"                   # or "kinematic"
    [travel]                             # positions of the curves and reliability constraints
    from_mm = -50.0
    to_mm = 50.0
    step_mm = 10.0
    [[variable]]                         # design variables: hardpoint moves, vehicle frame
    hardpoint = "T"
    components = ["x", "y", "z"]         # default: all three
    min_mm = -15.0                       # bounds of the move [mm]
    max_mm = 15.0
    [[link]]                             # optional: a coordinate that follows a variable
    hardpoint = "S1"                     # (move = factor * the leader's move)
    component = "z"
    follows = "S0.z"
    factor = 1.0
    [[target]]                           # a steer-range target: over rack travel at a
    characteristic = "steer"             # wheel travel (steering event), rack 0 included
    curve = [[-40.0, 4.5], [40.0, -4.5]] # [rack mm, deg]
    over_rack_mm = [-40.0, 40.0]
    rack_step_mm = 10.0                  # default 10
    travel_mm = 0.0                      # wheel travel of the steering event, default 0
    [[target]]
    characteristic = "toe"
    change = true                        # relative to the value at 0 mm travel
    value = 0.0                          # or curve = [[mm, value], ...] or band = [lo, hi]
    over_mm = [-50.0, 50.0]              # or at_mm = 0.0
    weight = 1.0
    [reliability]                        # constraints: R >= target at every position
    target = 0.997
    characteristics = ["toe", "camber", "caster"]   # default: the tolerance file's [limits]
    method = "mvfo"                      # or "form", or per characteristic {toe = "form"}
    [[rack_reliability]]                 # optional: R >= target over rack travel (MVFO)
    characteristics = ["toe"]            # default: the [reliability] characteristics
    over_rack_mm = [-40.0, 40.0]         # the steering event's rack positions [mm]
    rack_step_mm = 10.0                  # default 10
    travel_mm = 0.0                      # its wheel travel [mm], default 0
    [tolerances_optimization]            # optional co-optimization of the tolerances
    optimize = true
    cost_cap = "min_cost"                # or a number (eq. 34's cost, sum w / T)
    [[packaging.box]]
    hardpoint = "T"
    min_mm = [-1e9, 300.0, -1e9]
    max_mm = [1e9, 400.0, 1e9]
    [[packaging.min_length]]
    from = "T"
    to = "H"
    min_mm = 300.0

Every refusal is one line naming the file, the key, the value and the valid range
(:class:`~macpherson.exceptions.FormatError`, exit 2 in the CLI).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from macpherson.characteristics.features import CHARACTERISTICS
from macpherson.description.design_targets import (
    RACK_TARGETS,
    TARGET_CHARACTERISTICS,
    RackReliability,
    Target,
    parse_rack_reliability,
    parse_target,
)
from macpherson.description.tolerances import is_number, nearest, not_utf8_message
from macpherson.exceptions import FormatError
from reliability.results import freeze_fields

__all__ = [
    "AXES",
    "TARGET_CHARACTERISTICS",
    "RELIABILITY_METHODS",
    "RACK_TARGETS",
    "Coordinate",
    "Target",
    "Box",
    "MinLength",
    "DesignProblem",
    "read_design_problem",
    "parse_design_problem",
]

AXES = ("x", "y", "z")
_TOP = (
    "suspension",
    "tolerances",
    "mode",
    "travel",
    "variable",
    "link",
    "target",
    "reliability",
    "rack_reliability",
    "tolerances_optimization",
    "packaging",
)
_VAR = ("hardpoint", "components", "min_mm", "max_mm")
_LINK = ("hardpoint", "component", "follows", "factor")
_REL = ("target", "characteristics", "method")
#: Keys of a steer-range target that the ``[reliability]`` table might carry: reliability
#: constraints over rack travel are ``[[rack_reliability]]`` tables (refused by name there).
_REL_RACK = ("over_rack_mm", "rack_step_mm", "travel_mm")
#: Reliability methods of the constraints (MVFO: the variance form; FORM: the full nonlinear
#: model at every position, :mod:`macpherson.analysis.design_form`).
RELIABILITY_METHODS = ("mvfo", "form")
_TOL = ("optimize", "cost_cap")
_PACK = ("box", "min_length")


@dataclass(frozen=True)
class Coordinate:
    """One moved hardpoint coordinate: ``variable`` index of the design variable that drives
    it and its ``factor`` (1 for the variable itself, a link's factor for a follower)."""

    hardpoint: str
    axis: str
    variable: int
    factor: float = 1.0

    @property
    def key(self) -> str:
        return f"{self.hardpoint}.{self.axis}"


@dataclass(frozen=True)
class Box:
    """A packaging box of a hardpoint [mm, vehicle frame]."""

    hardpoint: str
    min_mm: tuple[float, float, float]
    max_mm: tuple[float, float, float]


@dataclass(frozen=True)
class MinLength:
    """A minimum distance between two hardpoints [mm]."""

    a: str
    b: str
    min_mm: float


@dataclass(frozen=True)
class DesignProblem:
    """A validated design problem file (see the module docstring).

    Attributes:
        path: The file.
        suspension: Suspension source (path or bundled name); tolerances: tolerance file or None.
        mode: Model mode.
        travel_mm: Reliability/curve positions [mm].
        variables: Design variables as ``"<hardpoint>.<axis>"``; lower_mm/upper_mm their
            bounds on the move [mm].
        coordinates: Every moved coordinate (variables first, then links).
        targets, boxes, min_lengths: Objective and packaging.
        reliability_target: Target reliability; reliability_names: constrained
            characteristics (empty: the tolerance file's limits).
        reliability_method: Method of the constraints (:data:`RELIABILITY_METHODS`);
            reliability_method_of: per-characteristic overrides ``(name, method)``.
        rack_reliability: Reliability constraints over rack travel (MVFO, the steering event).
        optimize_tolerances: Co-optimize the tolerances; cost_cap: ``"min_cost"`` or a number.
    """

    path: str
    suspension: str
    tolerances: str | None
    mode: str
    travel_mm: np.ndarray
    variables: tuple[str, ...]
    lower_mm: np.ndarray
    upper_mm: np.ndarray
    coordinates: tuple[Coordinate, ...]
    targets: tuple[Target, ...]
    boxes: tuple[Box, ...] = ()
    min_lengths: tuple[MinLength, ...] = ()
    reliability_target: float = 0.997
    reliability_names: tuple[str, ...] = ()
    reliability_method: str = "mvfo"
    reliability_method_of: tuple[tuple[str, str], ...] = ()
    rack_reliability: tuple[RackReliability, ...] = ()
    optimize_tolerances: bool = False
    cost_cap: str | float = "min_cost"
    hardpoints: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        freeze_fields(self)

    def method_of(self, name: str) -> str:
        """The reliability method of ``name``'s constraints."""
        return dict(self.reliability_method_of).get(name, self.reliability_method)

    def link_matrix(self) -> np.ndarray:
        """(n_coordinates, n_variables): coordinate moves = matrix @ variable moves."""
        m = np.zeros((len(self.coordinates), len(self.variables)))
        for i, c in enumerate(self.coordinates):
            m[i, c.variable] = c.factor
        return m


def read_design_problem(path: str | Path) -> DesignProblem:
    """Read and validate a design problem file (paths in it are relative to it).

    Raises:
        FormatError: unreadable, not TOML, or any invalid entry (one line: file, key, value,
            valid range).
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        msg = f"cannot read the design problem file ({exc.strerror})"
        raise FormatError(msg, path=str(p)) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FormatError(not_utf8_message(exc), path=str(p)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FormatError(f"not valid TOML ({exc})", path=str(p)) from None
    return parse_design_problem(data, path=str(p), base=p.parent)


def parse_design_problem(
    data: dict, *, path: str = "<dict>", base: Path | None = None
) -> DesignProblem:
    """Validate decoded design-problem data (:func:`read_design_problem`); file names are
    resolved against ``base`` when they exist there."""
    base = Path(".") if base is None else base

    def fail(key: str, msg: str) -> FormatError:
        return FormatError(msg, path=path, element=key)

    def keys(table, valid, where: str) -> None:
        if not isinstance(table, dict):
            raise fail(where, f"must be a table, got {table!r}")
        for k in table:
            if k not in valid:
                raise fail(
                    where, f"unknown key '{k}'{nearest(k, valid)} (valid: {', '.join(valid)})"
                )

    def number(table, key, where, *, default=None, positive=False) -> float:
        if key not in table:
            if default is None:
                raise fail(where, f"missing '{key}'")
            return default
        v = table[key]
        if not is_number(v) or (positive and v <= 0):
            rng = "a finite number > 0" if positive else "a finite number"
            raise fail(f"{where} '{key}'", f"{key} = {v!r} (valid: {rng})")
        return float(v)

    def file_ref(v, key: str) -> str:
        if not isinstance(v, str) or not v:
            raise fail(key, f"{key} = {v!r} must be a file name or bundled name")
        cand = base / v
        return str(cand) if cand.exists() else v

    keys(data, _TOP, "top level")
    if "suspension" not in data:
        raise fail("top level", "missing 'suspension' (a URDF, hardpoint table or bundled name)")
    suspension = file_ref(data["suspension"], "suspension")
    tolerances = file_ref(data["tolerances"], "tolerances") if "tolerances" in data else None
    mode = data.get("mode", "compliant")
    if mode not in ("compliant", "kinematic"):
        raise fail("mode", f"mode = {mode!r} (valid: 'compliant' or 'kinematic')")

    tr = data.get("travel", {})
    keys(tr, ("from_mm", "to_mm", "step_mm"), "[travel]")
    lo = number(tr, "from_mm", "[travel]", default=-50.0)
    hi = number(tr, "to_mm", "[travel]", default=50.0)
    step = number(tr, "step_mm", "[travel]", default=10.0, positive=True)
    if not lo <= 0.0 <= hi or lo == hi:
        raise fail(
            "[travel]", f"from_mm = {lo}, to_mm = {hi}: need from_mm <= 0 <= to_mm, from < to"
        )
    n = int(round((hi - lo) / step))
    if abs(lo + n * step - hi) > 1e-9 * max(1.0, abs(hi)) or n > 400:
        raise fail(
            "[travel] 'step_mm'", f"step_mm = {step} must divide to_mm - from_mm into <= 400 steps"
        )
    grid = np.union1d(np.linspace(lo, hi, n + 1), [0.0])

    hps: list[str] = []
    variables: list[str] = []
    lower, upper = [], []
    coords: list[Coordinate] = []
    rows = data.get("variable", [])
    if not isinstance(rows, list) or not rows:
        raise fail("[[variable]]", "no design variables (at least one [[variable]] table)")
    for k, row in enumerate(rows):
        where = f"[[variable]] #{k + 1}"
        keys(row, _VAR, where)
        hp = row.get("hardpoint")
        if not isinstance(hp, str) or not hp:
            raise fail(where, f"hardpoint = {hp!r} must be a hardpoint name")
        comps = row.get("components", list(AXES))
        if not isinstance(comps, list) or not comps or any(c not in AXES for c in comps):
            raise fail(
                f"{where} 'components'", f"components = {comps!r} (valid: a list of 'x', 'y', 'z')"
            )
        lo_m = number(row, "min_mm", where)
        hi_m = number(row, "max_mm", where)
        if not lo_m <= 0.0 <= hi_m or lo_m == hi_m:
            raise fail(
                where,
                f"min_mm = {lo_m}, max_mm = {hi_m}: need min_mm <= 0 <= max_mm, min < max "
                "(moves from the file's geometry)",
            )
        for c in comps:
            key = f"{hp}.{c}"
            if key in variables:
                raise fail(where, f"{key} is a design variable twice")
            coords.append(Coordinate(hp, c, len(variables)))
            variables.append(key)
            lower.append(lo_m)
            upper.append(hi_m)
        hps.append(hp)
    for k, row in enumerate(data.get("link", [])):
        where = f"[[link]] #{k + 1}"
        keys(row, _LINK, where)
        hp, c, lead = row.get("hardpoint"), row.get("component"), row.get("follows")
        if not isinstance(hp, str) or c not in AXES:
            raise fail(
                where, f"hardpoint = {hp!r}, component = {c!r} (valid: a name and 'x'/'y'/'z')"
            )
        if lead not in variables:
            raise fail(f"{where} 'follows'", f"follows = {lead!r} (valid: {', '.join(variables)})")
        key = f"{hp}.{c}"
        if key in variables or any(x.key == key for x in coords):
            raise fail(where, f"{key} is already moved by a variable or another link")
        coords.append(
            Coordinate(hp, c, variables.index(lead), number(row, "factor", where, default=1.0))
        )
        hps.append(hp)

    targets = []
    rows = data.get("target", [])
    if not isinstance(rows, list):
        raise fail("[[target]]", "must be an array of tables")
    for k, row in enumerate(rows):
        targets.append(parse_target(row, f"[[target]] #{k + 1}", grid, fail, keys, number))

    rel = data.get("reliability", {})
    rack = [k for k in _REL_RACK if isinstance(rel, dict) and k in rel]
    if rack:
        raise fail(
            f"[reliability] '{rack[0]}'",
            "[reliability] holds at the [travel] wheel positions: reliability constraints over "
            "rack travel go in a [[rack_reliability]] table",
        )
    keys(rel, _REL, "[reliability]")
    r_target = number(rel, "target", "[reliability]", default=0.997)
    if not 0.0 < r_target < 1.0:
        raise fail("[reliability] 'target'", f"target = {r_target} (valid: 0 < target < 1)")
    names = rel.get("characteristics", [])
    if not isinstance(names, list) or any(n not in CHARACTERISTICS for n in names):
        raise fail(
            "[reliability] 'characteristics'",
            f"characteristics = {names!r} (valid: names of limited characteristics, e.g. 'toe')",
        )
    method, method_of = _methods(rel.get("method", "mvfo"), fail)
    rows = data.get("rack_reliability", [])
    if not isinstance(rows, list):
        raise fail("[[rack_reliability]]", "must be an array of tables")
    rack_rel = tuple(
        parse_rack_reliability(row, f"[[rack_reliability]] #{k + 1}", fail, keys, number)
        for k, row in enumerate(rows)
    )
    if not targets and not data.get("tolerances_optimization", {}).get("optimize", False):
        raise fail("[[target]]", "no targets and no tolerance co-optimization: nothing to optimize")

    topt = data.get("tolerances_optimization", {})
    keys(topt, _TOL, "[tolerances_optimization]")
    optimize = topt.get("optimize", False)
    if not isinstance(optimize, bool):
        raise fail(
            "[tolerances_optimization] 'optimize'",
            f"optimize = {optimize!r} (valid: true or false)",
        )
    cap = topt.get("cost_cap", "min_cost")
    if cap != "min_cost" and not (is_number(cap) and cap > 0):
        raise fail(
            "[tolerances_optimization] 'cost_cap'",
            f"cost_cap = {cap!r} (valid: 'min_cost' or a number > 0)",
        )

    pack = data.get("packaging", {})
    keys(pack, _PACK, "[packaging]")
    boxes, lengths = [], []
    for k, row in enumerate(pack.get("box", [])):
        where = f"[[packaging.box]] #{k + 1}"
        keys(row, ("hardpoint", "min_mm", "max_mm"), where)
        lo_b, hi_b = row.get("min_mm"), row.get("max_mm")
        ok = all(
            isinstance(v, list) and len(v) == 3 and all(is_number(x) for x in v)
            for v in (lo_b, hi_b)
        )
        if (
            not ok
            or not isinstance(row.get("hardpoint"), str)
            or any(a >= b for a, b in zip(lo_b, hi_b, strict=True))
        ):
            raise fail(
                where,
                f"hardpoint = {row.get('hardpoint')!r}, min_mm = {lo_b!r}, max_mm = {hi_b!r} "
                "(valid: a name and two [x, y, z] lists in mm with min < max)",
            )
        boxes.append(Box(row["hardpoint"], tuple(map(float, lo_b)), tuple(map(float, hi_b))))
        hps.append(row["hardpoint"])
    for k, row in enumerate(pack.get("min_length", [])):
        where = f"[[packaging.min_length]] #{k + 1}"
        keys(row, ("from", "to", "min_mm"), where)
        a, b = row.get("from"), row.get("to")
        if not isinstance(a, str) or not isinstance(b, str) or a == b:
            raise fail(where, f"from = {a!r}, to = {b!r} (valid: two different hardpoint names)")
        lengths.append(MinLength(a, b, number(row, "min_mm", where, positive=True)))
        hps += [a, b]
    return DesignProblem(
        path=path,
        suspension=suspension,
        tolerances=tolerances,
        mode=mode,
        travel_mm=grid,
        variables=tuple(variables),
        lower_mm=np.array(lower),
        upper_mm=np.array(upper),
        coordinates=tuple(coords),
        targets=tuple(targets),
        boxes=tuple(boxes),
        min_lengths=tuple(lengths),
        reliability_target=r_target,
        reliability_names=tuple(names),
        reliability_method=method,
        reliability_method_of=method_of,
        rack_reliability=rack_rel,
        optimize_tolerances=optimize,
        cost_cap=cap if cap == "min_cost" else float(cap),
        hardpoints=tuple(dict.fromkeys(hps)),
    )


def _methods(v, fail) -> tuple[str, tuple[tuple[str, str], ...]]:
    """``method = "mvfo" | "form"`` or ``{name = method, ...}`` (the others MVFO)."""
    valid = ", ".join(repr(m) for m in RELIABILITY_METHODS)
    if isinstance(v, str):
        if v not in RELIABILITY_METHODS:
            raise fail("[reliability] 'method'", f"method = {v!r} (valid: {valid})")
        return v, ()
    if not isinstance(v, dict) or not v:
        raise fail(
            "[reliability] 'method'",
            f"method = {v!r} (valid: {valid} or a table characteristic = method)",
        )
    for k, m in v.items():
        if k not in CHARACTERISTICS or m not in RELIABILITY_METHODS:
            raise fail(
                f"[reliability] 'method.{k}'",
                f"method.{k} = {m!r} (valid: a characteristic name = {valid})",
            )
    return "mvfo", tuple((k, m) for k, m in v.items())
