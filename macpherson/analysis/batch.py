"""Design-variant studies: the reliability of many variants of a suspension, one table.

A *variant* is a suspension and its tolerance file, from either

* a folder of URDF files, each with ``<stem>.tolerances.toml`` beside it (variant name: the
  stem), or
* a CSV table of hardpoint overrides applied to a base URDF: first column the variant name,
  then one column per coordinate, in mm (an empty cell keeps the base value):

  - ``<hardpoint>.<x|y|z>``: a ``sus:hardpoint``'s coordinate in the **vehicle frame** (x
    rearward, y outboard, z up; Table 1's values: ``B.x`` = 975.4 for the bundled strut), on
    the chassis or on a link. The point moves on every body that shares it (every joint
    origin, closure point, bushing frame, spring seat, steer-axis point it binds, with the
    child link's own coordinates compensated: :mod:`macpherson.description.hardpoint_binding`, the
    same code as the tolerance variables on ``hardpoint:<name>``), so every loop stays
    closed. A cell ``+=5`` / ``-=5``, or any number in a column headed
    ``<hardpoint>.<x|y|z>+=``, is a change instead of a value.
  - link-frame forms (kept from before): ``joint:<joint>.<x|y|z>`` (a bare joint name that
    is no hardpoint also) is that joint's origin in its parent link's frame, the child link
    and everything on it moving with it (as the tolerance kind ``position`` on a joint);
    ``<ball_constraint>:<A|B>.<x|y|z>`` is that side's point in its link's frame.

  Hardpoints move first, on the base geometry, in column order; then the link-frame forms.
  The tolerance file's nominal values (kinds ``position`` and ``length``) of every variable
  whose model value the overrides change follow.

Per variant (one task each, on :mod:`macpherson.execution.parallel`): sweep with exact
sensitivities,
MVFO reliability of every limited characteristic over the travel (its minimum and where), the
design toe/camber/caster/KPI; optionally (``optimize``) the minimum-cost tolerance allocation
and (``nonlinear``) Monte Carlo on the full nonlinear model at the MVFO minima, its chunks
spread over the workers with the seeds of :func:`macpherson.execution.parallel.chunk_seeds` (every
variant gets the same seed: common random numbers, so variants compare with less noise). The
variants travel to the workers as parsed specifications: the workers need the package, not
the files. A variant whose solve fails gets its error in the table; the others go on.

A folder variant gets every check of ``macpherson sweep``: its loops must close at the
file's geometry (an open loop is an error row naming the closure and the gap), and the
physical checks of :mod:`macpherson.solve.physical_checks` go to the ``warnings`` column. A CSV
variant of hardpoint overrides gets the closure check too; one with a link-frame override
may move one side of a closure (``H:A.z``): that opens the loop at the file's geometry on
purpose, and the equilibrium re-closes it (as for tolerance perturbations), so it is built
without the closure check. A variant name (CSV cell or file stem) with
a control or other non-printable character is refused: it would reach the terminal and the
CSV table.
"""

from __future__ import annotations

import copy
import csv
import io
import math
import time
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

import reliability as rel
from macpherson.analysis import reliability as ra
from macpherson.analysis.monte_carlo import ChunkValues, monte_carlo_chunk, sampled_std
from macpherson.analysis.sampling import binomial_reliability_interval
from macpherson.description.hardpoint_binding import (
    bind_hardpoint,
    hardpoint_position,
    move_hardpoint,
)
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import (
    ToleranceSpec,
    not_utf8_message,
    parse_tolerances,
    read_tolerance_data,
)
from macpherson.description.urdf_format import load_spec
from macpherson.exceptions import ModelError, SuspensionError, ToleranceFileError
from macpherson.execution.parallel import chunk_seeds, executor_session, run_chunks
from macpherson.output import paper
from macpherson.output.io import write_csv
from macpherson.resources import bundled, bundled_names
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel
from reliability.results import freeze_fields

__all__ = [
    "DESIGN_COLUMNS",
    "Variant",
    "BatchOptions",
    "VariantSummary",
    "BatchResult",
    "apply_overrides",
    "link_frame_overrides",
    "variants_from_folder",
    "variants_from_csv",
    "load_variants",
    "run_batch",
    "write_batch_csv",
    "format_batch_table",
]

#: Design-position characteristics of the summary table.
DESIGN_COLUMNS = ("toe", "camber", "caster", "kpi")
_AXES = {"x": 0, "y": 1, "z": 2}
_MM = 1e-3
_MODEL_CACHE = 4


@dataclass(frozen=True)
class Variant:
    """One design variant: a suspension and its (decoded) tolerance file.

    Attributes:
        name: Variant name (the URDF stem or the CSV row's first cell).
        spec: The suspension.
        tolerance_data: The decoded tolerance file, nominal values matching ``spec``.
        tolerance_path: Where the tolerance file came from (for messages).
        source: The URDF file, or ``<table>:<row>`` for a CSV row.
        overrides: ``(column, value [mm])`` applied to the base suspension.
        require_closed: Check that every loop closes at the file's geometry (folder
            variants, hardpoint overrides); ``False`` for CSV variants with a link-frame
            override, which may move one side of a closure on purpose.
    """

    name: str
    spec: SuspensionSpec
    tolerance_data: dict = field(repr=False)
    tolerance_path: str = "<dict>"
    source: str = ""
    overrides: tuple[tuple[str, float], ...] = ()
    require_closed: bool = True

    def tolerances(self) -> ToleranceSpec:
        """The validated tolerance file of this variant."""
        return parse_tolerances(self.tolerance_data, self.spec, path=self.tolerance_path)


@dataclass(frozen=True)
class BatchOptions:
    """Options of :func:`run_batch` (SI travel).

    Attributes:
        travel: Positions [m].
        mode: ``"compliant"`` or ``"kinematic"``.
        nonlinear: Also Monte Carlo on the full nonlinear model at each variant's MVFO minima.
        mc_samples: Samples per variant (each re-solves the equilibrium at every checked
            position).
        chunk: Samples per task.
        optimize: Also the minimum-cost tolerance allocation (its cost beside the initial).
        target: Target reliability of the allocation.
        seed: Seed of every variant's Monte Carlo.
        workers, scheduler, executor: Where the tasks run
            (:func:`macpherson.execution.parallel.run_chunks`).
        progress: Progress bars.
    """

    travel: np.ndarray = field(default_factory=lambda: np.arange(-80, 91, 1) * 1e-3)
    mode: str = "compliant"
    nonlinear: bool = False
    mc_samples: int = 2000
    chunk: int = 250
    optimize: bool = False
    target: float = paper.TARGET
    seed: int = 0
    workers: int | None = None
    scheduler: str | None = None
    executor: Any = "auto"
    progress: bool = False


@dataclass(frozen=True)
class VariantSummary:
    """One row of the summary table (SI values).

    Attributes:
        name, source: The variant.
        design: Toe, camber, caster, KPI at the design position [rad].
        mvfo: Limited characteristic -> (minimum MVFO reliability, its travel [m]).
        mc: Limited characteristic -> nonlinear Monte Carlo at that travel (``nonlinear``).
        cost_initial, cost_min_cost: Tolerance cost of the file's tolerances and of the
            minimum-cost allocation (``optimize``); min_cost_success: the allocation's flag.
        error: Why the variant has no (or incomplete) results, else ``None``.
        warnings: The sweep's physical-check warnings
            (:func:`macpherson.solve.physical_checks.check_sweep`).
    """

    name: str
    source: str
    design: dict[str, float] = field(default_factory=dict)
    mvfo: dict[str, tuple[float, float]] = field(default_factory=dict)
    mc: dict[str, ra.PointEstimate] = field(default_factory=dict)
    cost_initial: float | None = None
    cost_min_cost: float | None = None
    min_cost_success: bool | None = None
    error: str | None = None
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


@dataclass(frozen=True)
class BatchResult:
    """The summary of a batch.

    Attributes:
        variants: One summary per variant, in input order.
        characteristics: Limited characteristics over all variants (table columns).
        options: The options.
        timings: Seconds per stage (``mvfo``, ``nonlinear``).
    """

    variants: tuple[VariantSummary, ...]
    characteristics: tuple[str, ...]
    options: BatchOptions
    timings: dict[str, float]

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    @property
    def failed(self) -> tuple[VariantSummary, ...]:
        """The variants with an error."""
        return tuple(v for v in self.variants if v.error)

    def table(self) -> tuple[list[str], list[list]]:
        """Header and rows of the CSV table: angles in deg, travel in mm."""
        head = ["variant", "source"] + [f"{n}_deg" for n in DESIGN_COLUMNS]
        for c in self.characteristics:
            head += [f"{c}_R_min_mvfo", f"{c}_at_mm"]
        if self.options.nonlinear:
            for c in self.characteristics:
                head += [f"{c}_R_mc", f"{c}_R_mc_ci_low", f"{c}_R_mc_ci_high"]
            head += ["mc_samples", "mc_failed_samples"]
        if self.options.optimize:
            head += ["cost_initial", "cost_min_cost", "min_cost_success"]
        head += ["warnings", "error"]
        rows = []
        for v in self.variants:
            row: list = [v.name, v.source]
            row += [_deg(v.design.get(n)) for n in DESIGN_COLUMNS]
            for c in self.characteristics:
                r, s = v.mvfo.get(c, (None, None))
                row += [r, None if s is None else s / _MM]
            if self.options.nonlinear:
                for c in self.characteristics:
                    e = v.mc.get(c)
                    row += [None, None, None] if e is None else [e.reliability, *e.ci]
                row.append(next((e.n_samples for e in v.mc.values()), None))
                row.append(max((e.failed_samples for e in v.mc.values()), default=None))
            if self.options.optimize:
                ok = v.min_cost_success
                row += [v.cost_initial, v.cost_min_cost, None if ok is None else str(ok).lower()]
            row += ["; ".join(v.warnings), v.error or ""]
            rows.append(["" if x is None else x for x in row])
        return head, rows


def _deg(v: float | None) -> float | None:
    return None if v is None else math.degrees(v)


# ---------------------------------------------------------------------------------------
# Variants


def _beside(urdf: Path) -> Path:
    tol = urdf.with_name(urdf.stem + ".tolerances.toml")
    if not tol.is_file():
        raise ToleranceFileError("no tolerance file beside the URDF", path=str(tol))
    return tol


def _printable(text: str) -> str:
    """``text`` with every non-printable character escaped (for messages)."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _check_name(name: str, where: str) -> None:
    """Refuse a variant name with a control (or other non-printable) character."""
    bad = sorted({c for c in name if not c.isprintable()})
    if bad:
        codes = ", ".join(f"U+{ord(c):04X}" for c in bad)
        raise ModelError(
            f"{_printable(where)}: variant name '{_printable(name)}' contains the "
            f"non-printable character(s) {codes}: use printable characters only"
        )


def _close(a, b) -> bool:
    return bool(np.allclose(a, b, rtol=0.0, atol=1e-9))


def _split_key(key: str, pre: str) -> tuple[str, str, bool]:
    """``"<element>.<axis>"`` or ``"<element>.<axis>+="`` -> (element, axis, delta?)."""
    text = str(key).strip()
    delta = text.endswith("+=")
    body = text[:-2].rstrip() if delta else text
    name, _, axis = body.rpartition(".")
    if axis not in _AXES or not name:
        raise ModelError(
            f"{pre}column '{key}' is not <hardpoint>.<x|y|z> (vehicle frame), "
            "<hardpoint>.<x|y|z>+= (a delta), joint:<joint>.<x|y|z> or "
            "<closure>:<A|B>.<x|y|z> (link frame)"
        )
    return name, axis, delta


def _variable_value(spec: SuspensionSpec, v: dict) -> float | None:
    """The model value [mm] of a ``position``/``length`` variable of decoded tolerance data
    (``None`` for the other kinds or an element the suspension does not have)."""
    kind, element, comp = v.get("kind"), str(v.get("element")), v.get("component")
    try:
        if kind == "position" and comp in _AXES and element.startswith("hardpoint:"):
            return float(hardpoint_position(spec, element[len("hardpoint:") :])[_AXES[comp]]) / _MM
        if kind == "position" and comp in _AXES:
            return spec.joint(element).xyz[_AXES[comp]] / _MM
        if kind == "length":
            cname, _, side = element.partition(":")
            c = next(c for c in spec.closures if c.name == cname)
            return float(np.linalg.norm(c.p_ap if side == "A" else c.p_bq)) / _MM
    except (KeyError, StopIteration, ModelError):
        return None
    return None


def apply_overrides(
    spec: SuspensionSpec, tolerance_data: dict, overrides: Mapping[str, float], *, where: str = ""
) -> tuple[SuspensionSpec, dict]:
    """Move hardpoints, joint origins and closure points of ``spec`` (module docstring).

    Args:
        spec: Base suspension.
        tolerance_data: Its decoded tolerance file (not modified).
        overrides: ``"<hardpoint>.<x|y|z>"`` -> the hardpoint's vehicle-frame coordinate
            [mm] (x rearward, y outboard, z up; Table 1's values), ``"<hardpoint>.<x|y|z>+="``
            -> a change of it [mm]; the link-frame forms ``"joint:<joint>.<x|y|z>"`` (a bare
            joint name that is no hardpoint also) and ``"<closure>:<A|B>.<x|y|z>"`` -> that
            coordinate in its link's frame [mm] (``+=`` for a change). Hardpoints move first,
            on the base geometry, in column order; then the link-frame forms.
        where: Prefix of error messages (e.g. ``"table.csv, row 3"``).

    Returns:
        The new suspension and a copy of the tolerance data whose ``position``/``length``
        nominal values follow (each by the change of its model value).

    Raises:
        ModelError: an unknown element or axis, a bad delta, a hardpoint that binds nothing.
    """
    pre = f"{where}: " if where else ""
    joints = {j.name: j for j in spec.joints}
    closures = {c.name: c for c in spec.closures}
    hardpoints = {h.name: h for h in spec.hardpoints}
    points: dict[str, np.ndarray] = {}  # hardpoint -> new vehicle-frame position [m]
    link_items: list[tuple[tuple[str, str], str, bool, float]] = []
    for key, value in overrides.items():
        name, axis, delta = _split_key(key, pre)
        if not math.isfinite(value):
            raise ModelError(f"{pre}column '{key}': {value!r} is not a finite number of mm")
        if name in hardpoints:
            try:
                bind_hardpoint(spec, name)
            except ModelError as exc:
                raise ModelError(f"{pre}column '{key}': {exc}") from None
            p = points.setdefault(name, hardpoint_position(spec, name))
            p[_AXES[axis]] = (p[_AXES[axis]] if delta else 0.0) + float(value) * _MM
            continue
        jname = name[len("joint:") :] if name.startswith("joint:") else name
        if jname in joints:
            target = ("joint", jname)
        else:
            cname, colon, side = name.partition(":")
            c = closures.get(cname)
            if c is None or not colon:
                raise ModelError(
                    f"{pre}column '{key}': '{name}' is not a hardpoint "
                    f"(hardpoints: {', '.join(hardpoints) or 'none'}), a joint (joint:<name>; "
                    f"joints: {', '.join(joints)}) or a closure side "
                    f"({', '.join(f'{n}:A, {n}:B' for n in closures) or 'none'})"
                )
            if side not in ("A", "B"):
                raise ModelError(f"{pre}column '{key}': closure side '{side}' is not A or B")
            target = ("closure", f"{cname}:{side}")
        link_items.append((target, axis, delta, float(value)))
    new = spec
    for name, p in points.items():
        try:
            new = move_hardpoint(new, name, p - hardpoint_position(new, name))
        except ModelError as exc:
            raise ModelError(f"{pre}{exc}") from None
    # the link-frame forms, from the geometry the hardpoints left
    moved: dict[tuple[str, str], list[float]] = {}
    for target, axis, delta, value in link_items:
        if target[0] == "joint":
            start = new.joint(target[1]).xyz
        else:
            cname, _, side = target[1].partition(":")
            c = next(x for x in new.closures if x.name == cname)
            start = c.p_ap if side == "A" else c.p_bq
        xyz = moved.setdefault(target, list(start))
        xyz[_AXES[axis]] = (xyz[_AXES[axis]] if delta else 0.0) + value * _MM
    new_joints = list(new.joints)
    new_closures = list(new.closures)
    new_hardpoints = list(new.hardpoints)
    for (kind, name), xyz in moved.items():
        xyz_t = (xyz[0], xyz[1], xyz[2])
        if kind == "joint":
            new_joints = [replace(j, xyz=xyz_t) if j.name == name else j for j in new_joints]
            continue
        cname, _, side = name.partition(":")
        c = next(x for x in new_closures if x.name == cname)
        old, link = (c.p_ap, c.body_a) if side == "A" else (c.p_bq, c.body_b)
        nc = replace(c, p_ap=xyz_t) if side == "A" else replace(c, p_bq=xyz_t)
        new_closures = [nc if x.name == cname else x for x in new_closures]
        new_hardpoints = [
            replace(h, xyz=xyz_t)
            if h.name == cname and h.link == link and _close(h.xyz, old)
            else h
            for h in new_hardpoints
        ]
    new = replace(
        new,
        joints=tuple(new_joints),
        closures=tuple(new_closures),
        hardpoints=tuple(new_hardpoints),
    )
    data = copy.deepcopy(tolerance_data)
    variables = data.get("variable") if isinstance(data.get("variable"), list) else []
    for v in variables:
        if not isinstance(v, dict) or not isinstance(v.get("nominal"), int | float):
            continue
        before, after = _variable_value(spec, v), _variable_value(new, v)
        if before is not None and after is not None and not _close(before * _MM, after * _MM):
            v["nominal"] = after
    return new, data


def link_frame_overrides(spec: SuspensionSpec, overrides: Mapping[str, float]) -> bool:
    """Whether any override uses a link-frame form: it may open a loop at the file's
    geometry on purpose, so such a variant is built without the closure check (hardpoint
    overrides move every side of the point and keep the loops closed)."""
    names = {h.name for h in spec.hardpoints}
    return any(_split_key(k, "")[0] not in names for k in overrides)


def variants_from_folder(folder: str | Path) -> list[Variant]:
    """Every ``*.urdf`` of ``folder`` (sorted by name) with its ``<stem>.tolerances.toml``.

    Raises:
        ModelError: no URDF in the folder. FormatError, ToleranceFileError: a bad file.
    """
    folder = Path(folder)
    urdfs = sorted(folder.glob("*.urdf"))
    if not urdfs:
        raise ModelError(f"{folder}: no *.urdf files")
    out = []
    for u in urdfs:
        _check_name(u.stem, str(u))
        spec = load_spec(u)
        tol = _beside(u)
        v = Variant(u.stem, spec, read_tolerance_data(tol), str(tol), str(u))
        # validate now: an input error stops the batch before it starts (every variant gets
        # reliabilities: the tolerance file needs its [limits])
        v.tolerances().require_limits()
        out.append(v)
    return out


def _cell(column: str, cell: str, where: str) -> tuple[str, float]:
    """One CSV cell -> (override key, mm): ``5`` sets the coordinate, ``+=5`` / ``-=5``
    changes it (as does any number in a ``<element>.<axis>+=`` column)."""
    text = cell.strip()
    key = column.strip()
    sign = 1.0
    if text[:2] in ("+=", "-="):
        if key.endswith("+="):
            raise ModelError(
                f"{where}, column '{column}': {cell!r}: the column already holds changes "
                "(+=): write the number alone"
            )
        sign = -1.0 if text[0] == "-" else 1.0
        text, key = text[2:].strip(), key + "+="
    try:
        value = float(text)
    except ValueError:
        raise ModelError(
            f"{where}, column '{column}': {cell!r} is not a number (valid: a coordinate in mm, "
            "or +=<mm> / -=<mm> for a change)"
        ) from None
    return key, sign * value


def variants_from_csv(
    table: str | Path,
    base: str | Path | None = None,
    tolerances: str | Path | None = None,
    *,
    template: str | None = None,
) -> list[Variant]:
    """The variants of a CSV table of overrides applied to ``base``.

    Args:
        table: CSV file: header ``variant,<element>.<x|y|z>,...``; one row per variant; rows
            whose first cell starts with ``#`` are comments.
        base: Base suspension: a URDF, a hardpoint table (built with ``template`` if it
            names none) or a bundled name (default: the bundled strut).
        tolerances: Base tolerance file (default: ``<stem>.tolerances.toml`` beside ``base``,
            else a table's ``[tolerances]`` section).

    Raises:
        ModelError: an unreadable or malformed table (the message names file, row, column).
    """
    from macpherson.description.load import load_suspension, suspension_tolerance_data

    table = Path(table)
    base_susp = load_suspension(base, template=template)
    spec = base_susp.spec
    data, tol_path = suspension_tolerance_data(base_susp, tolerances)
    try:
        text = table.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise ModelError(f"{table}: cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ModelError(f"{table}: {not_utf8_message(exc, 'CSV')}") from None
    # io.StringIO, not splitlines: a quoted cell may hold a line break (refused below)
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
    rows = [r for r in rows if not r[0].lstrip().startswith("#")]
    if len(rows) < 2:
        raise ModelError(f"{table}: needs a header row and at least one variant row")
    head = [h.strip() for h in rows[0]]
    out, seen = [], set()
    for k, r in enumerate(rows[1:], 2):
        where = f"{table}, row {k}"
        if len(r) > len(head):
            raise ModelError(f"{where}: {len(r)} cells for {len(head)} columns")
        name = r[0].strip()
        if not name:
            raise ModelError(f"{where}: no variant name in the first column")
        _check_name(name, where)
        if name in seen:
            raise ModelError(f"{where}: duplicate variant name '{name}'")
        seen.add(name)
        ov: dict[str, float] = {}
        for col, cell in zip(head[1:], r[1:], strict=False):
            if cell.strip():
                key, value = _cell(col, cell, where)
                ov[key] = value
        vspec, vdata = apply_overrides(spec, data, ov, where=where)
        vspec = replace(vspec, name=f"{spec.name} [{name}]")
        # a link-frame override may move one side of a closure: the loop is open at the
        # file's geometry on purpose and the equilibrium re-closes it, so no closure check
        # (require_closed); hardpoint overrides keep every loop closed and get the check
        closed = not link_frame_overrides(spec, ov)
        v = Variant(name, vspec, vdata, str(tol_path), f"{table}:{k}", tuple(ov.items()), closed)
        v.tolerances().require_limits()
        out.append(v)
    return out


def load_variants(
    source: str | Path,
    *,
    base: str | Path | None = None,
    tolerances: str | Path | None = None,
    template: str | None = None,
) -> list[Variant]:
    """Variants of a folder of URDF files or of a CSV table of overrides (see module); a
    bare file name that does not exist but is a bundled table (``macpherson.variants.csv``)
    is that table."""
    source = Path(source)
    if source.is_dir():
        if base is not None or tolerances is not None or template is not None:
            raise ModelError("a base URDF / tolerance file applies to a CSV table, not a folder")
        return variants_from_folder(source)
    if source.suffix.lower() == ".csv":
        if not source.exists() and source.name == str(source) and source.name in bundled_names():
            source = bundled(source.name)  # a shipped example table, by name
        return variants_from_csv(source, base, tolerances, template=template)
    if not source.exists():
        raise ModelError(f"{source}: no such folder or CSV table")
    raise ModelError(f"{source}: not a folder of URDF files or a .csv table of overrides")


# ---------------------------------------------------------------------------------------
# Tasks (module level: they run in worker processes)


def _variant_context(travel: tuple[float, ...], mode: str, optimize: bool, target: float):
    return {"travel": np.asarray(travel, float), "mode": mode, "opt": optimize, "target": target}


def _variant_job(ctx: dict, index: int, variant: Variant) -> dict:
    """MVFO of one variant (and its allocation): what the table and the nonlinear stage need."""
    try:
        tol = variant.tolerances()
        # folder variants: the closure check of ``macpherson sweep``; CSV override variants
        # may leave a closure open at the file's geometry on purpose (see Variant)
        sm = build_sensitivity_model(
            variant.spec, tol, mode=ctx["mode"], require_closed=variant.require_closed
        )
        sens = sensitivity_sweep(sm, tol, ctx["travel"])
        tr = ra.mvfo_over_travel(sens)
        out: dict = {
            "warnings": tuple(sens.sweep.warnings),
            "design": {n: float(sens.sweep.design[n]) for n in DESIGN_COLUMNS},
            "mvfo": {n: (t.min_value, t.min_travel) for n, t in tr.items()},
        }
        pos = sorted({t.min_index for t in tr.values()})
        out["check"] = {
            "positions": tuple(float(sens.travel[i]) for i in pos),
            "guesses": tuple((sens.sweep.q[i], sens.sweep.lam[i]) for i in pos),
            "limits": {
                n: (t.nominal[pos] - t.band, t.nominal[pos] + t.band) for n, t in tr.items()
            },
            "at": {n: pos.index(t.min_index) for n, t in tr.items()},
        }
        if ctx["opt"]:
            from macpherson.analysis.study import StudyOptions, allocation_problem

            problem = allocation_problem(sens, StudyOptions(travel=ctx["travel"]))
            a = rel.allocate_min_cost(problem, target=ctx["target"])
            out["cost"] = (float(a.cost_initial), float(a.cost_optimal), bool(a.success))
        return out
    except (SuspensionError, rel.ReliabilityError) as exc:
        return {"error": f"{type(exc).__name__}: {exc}"}


def _mc_context(jobs: tuple, chunk: int = 0) -> dict:
    return {"jobs": jobs, "models": OrderedDict(), "chunk": chunk}


def _variant_mc(ctx: dict, job: int, seed: np.random.SeedSequence, n: int) -> ChunkValues | str:
    """(n, n_positions, n_names) characteristic values of one variant's samples (NaN for a
    sample that does not assemble, :func:`macpherson.analysis.reliability.monte_carlo_at`),
    or the error."""
    spec, data, tol_path, mode, positions, guesses, names, closed = ctx["jobs"][job]
    models = ctx["models"]
    try:
        if job not in models:
            tol = parse_tolerances(data, spec, path=tol_path)
            sm = build_sensitivity_model(spec, tol, mode=mode, require_closed=closed)
            pms = [
                PositionModel(sm, tol, s, q_guess=q, lam_guess=lam)
                for s, (q, lam) in zip(positions, guesses, strict=True)
            ]
            models[job] = {"tol": tol, "pms": pms, "chunk": ctx["chunk"]}
            while len(models) > _MODEL_CACHE:
                models.popitem(last=False)
        models.move_to_end(job)
        return monte_carlo_chunk(models[job], seed, n, names, None)
    except SuspensionError as exc:
        return f"{type(exc).__name__}: {exc}"


# ---------------------------------------------------------------------------------------


def run_batch(
    variants: Sequence[Variant] | str | Path,
    options: BatchOptions | None = None,
    *,
    base: str | Path | None = None,
    tolerances: str | Path | None = None,
    template: str | None = None,
) -> BatchResult:
    """Run every variant (see the module docstring) and collect the summary.

    Args:
        variants: The variants, or a folder / CSV table to read them from
            (:func:`load_variants`, with ``base`` and ``tolerances``).
        options: Options (default :class:`BatchOptions`).

    Raises:
        ModelError: bad options or inputs. ExecutionError: the execution layer failed.
    """
    options = BatchOptions() if options is None else options
    if isinstance(variants, str | Path):
        variants = load_variants(variants, base=base, tolerances=tolerances, template=template)
    variants = list(variants)
    if not variants:
        raise ModelError("no variants to run")
    names = [v.name for v in variants]
    for v in variants:
        _check_name(v.name, v.source or "variant")
    if len(set(names)) != len(names):
        raise ModelError(f"duplicate variant names in {names}")
    if options.mode not in ("compliant", "kinematic"):
        raise ModelError(f"mode = {options.mode!r} is not 'compliant' or 'kinematic'")
    if options.nonlinear and (options.mc_samples < 1 or options.chunk < 1):
        raise ModelError(
            f"mc_samples = {options.mc_samples} and chunk = {options.chunk} must be positive"
        )
    travel = np.asarray(options.travel, float)
    timings = {}
    mc: dict[int, dict[str, ra.PointEstimate] | str] = {}
    with executor_session(
        workers=options.workers, scheduler=options.scheduler, executor=options.executor
    ) as where:
        t = time.perf_counter()
        jobs = run_chunks(
            _variant_job,
            [(i, v) for i, v in enumerate(variants)],
            initializer=_variant_context,
            initargs=(tuple(travel), options.mode, options.optimize, options.target),
            progress=options.progress,
            desc="variants",
            **where,
        )
        timings["mvfo"] = time.perf_counter() - t
        if options.nonlinear:
            t = time.perf_counter()
            mc = _nonlinear(variants, jobs, options, where)
            timings["nonlinear"] = time.perf_counter() - t
    chars: list[str] = []
    rows = []
    for i, (v, job) in enumerate(zip(variants, jobs, strict=True)):
        if "error" in job:
            rows.append(VariantSummary(v.name, v.source, error=job["error"]))
            continue
        chars += [c for c in job["mvfo"] if c not in chars]
        cost = job.get("cost", (None, None, None))
        est = mc.get(i, {})
        rows.append(
            VariantSummary(
                v.name,
                v.source,
                job["design"],
                job["mvfo"],
                est if isinstance(est, dict) else {},
                *cost,
                error=None if isinstance(est, dict) else f"nonlinear check: {est}",
                warnings=job.get("warnings", ()),
            )
        )
    return BatchResult(tuple(rows), tuple(chars), options, timings)


def _nonlinear(variants, jobs, options: BatchOptions, where: dict) -> dict:
    """Monte Carlo at each variant's MVFO minima, all variants' chunks in one run."""
    payload, owner = [], []
    for i, (v, job) in enumerate(zip(variants, jobs, strict=True)):
        if "error" in job or not job["mvfo"]:
            continue
        chk = job["check"]
        names = tuple(job["mvfo"])
        payload.append(
            (
                v.spec,
                v.tolerance_data,
                v.tolerance_path,
                options.mode,
                chk["positions"],
                chk["guesses"],
                names,
                v.require_closed,
            )
        )
        owner.append(i)
    seeds = chunk_seeds(options.seed, options.mc_samples, options.chunk)
    chunks = [(j, s, n) for j in range(len(payload)) for s, n in seeds]
    if not chunks:
        return {}
    parts = run_chunks(
        _variant_mc,
        chunks,
        initializer=_mc_context,
        initargs=(tuple(payload), options.chunk),
        progress=options.progress,
        desc="nonlinear checks",
        **where,
    )
    out: dict = {}
    per = len(seeds)
    for j, i in enumerate(owner):
        got = parts[j * per : (j + 1) * per]
        err = next((g for g in got if isinstance(g, str)), None)
        if err is not None:
            out[i] = err
            continue
        for g in got:
            for f in g.failures:
                ra.log.warning(
                    "variant '%s': %s; counted as outside", variants[i].name, f.message()
                )
        vals = np.concatenate([g.values for g in got], axis=0)
        if vals.shape[0] != options.mc_samples:
            out[i] = f"{vals.shape[0]} samples for {options.mc_samples}"
            continue
        chk = jobs[i]["check"]
        ests = {}
        for k, name in enumerate(payload[j][6]):
            p = chk["at"][name]
            lo, up = chk["limits"][name]
            x = vals[:, p, k]
            n_in = int(np.sum((x > lo[p]) & (x < up[p])))
            n = vals.shape[0]
            ests[name] = ra.PointEstimate(
                name,
                "mc",
                chk["positions"][p],
                n_in / n,
                binomial_reliability_interval(n_in, n, 0.95),
                n,
                details={"std": sampled_std(x)},
                failed_samples=int(np.isnan(x).sum()),
            )
        out[i] = ests
    return out


def write_batch_csv(result: BatchResult, path: str | Path) -> Path:
    """Write the summary table as CSV (written whole or not at all)."""
    head, rows = result.table()
    return write_csv(path, head, rows)


def format_batch_table(result: BatchResult) -> str:
    """The summary as a text table: design angles [deg], MVFO minima (and nonlinear Monte
    Carlo with its 95 % interval) per limited characteristic, costs, physical-check
    warnings, errors (those two columns only when a variant has one)."""
    head = ["variant"] + [f"{n} [deg]" for n in DESIGN_COLUMNS]
    head += [f"R_min {c} @ [mm]" for c in result.characteristics]
    opt = result.options
    if opt.nonlinear:
        head += [f"R_mc {c} [95% CI]" for c in result.characteristics]
    if opt.optimize:
        head += ["cost initial", "cost min-cost"]
    head += ["warnings", "error"]
    rows = []
    for v in result.variants:
        r = [v.name] + [
            f"{math.degrees(v.design[n]):+.4f}" if n in v.design else "" for n in DESIGN_COLUMNS
        ]
        for c in result.characteristics:
            m = v.mvfo.get(c)
            r.append("" if m is None else f"{m[0]:.4f} @ {m[1] / _MM:+.0f}")
        if opt.nonlinear:
            for c in result.characteristics:
                e = v.mc.get(c)
                r.append("" if e is None else f"{e.reliability:.4f} [{e.ci[0]:.4f}, {e.ci[1]:.4f}]")
        if opt.optimize:
            for x in (v.cost_initial, v.cost_min_cost):
                r.append("" if x is None else f"{x:.2f}")
            if v.min_cost_success is False:
                r[-1] += " (not converged)"
        r += ["; ".join(v.warnings), v.error or ""]
        rows.append(r)
    used = [any(v.warnings for v in result.variants), any(v.error for v in result.variants)]
    for col in [c for c, u in zip((-2, -1), used, strict=True) if not u]:
        head.pop(col)
        for r in rows:
            r.pop(col)
    widths = [
        max(len(h), *(len(x) for x in col))
        for h, col in zip(head, zip(*rows, strict=True), strict=True)
    ]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(x.ljust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(line.rstrip() for line in lines)
