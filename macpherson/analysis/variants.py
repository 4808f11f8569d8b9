"""Design variants: a folder of URDF files, or a CSV table of overrides of a base suspension.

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

A hardpoint override that moves its point more than ``max_move`` (default 100 mm) from the base
position is not an error (it may be meant) but carries a warning in the variant's row and on
stderr: it is most likely a link-frame value written in a vehicle-frame column (``B.x=-33.6``,
the old link-frame form of the bundled strut's ``B``, moves the point by 1 m and gives a caster
of 58 deg). A variant name (CSV cell or file stem) with a control or other non-printable
character is refused: it would reach the terminal and the CSV table.
"""

from __future__ import annotations

import copy
import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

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
from macpherson.exceptions import ModelError, ToleranceFileError
from macpherson.resources import bundled, bundled_names

__all__ = [
    "AXES",
    "MAX_MOVE",
    "Variant",
    "check_variant_name",
    "apply_overrides",
    "link_frame_overrides",
    "override_warnings",
    "variants_from_folder",
    "variants_from_csv",
    "load_variants",
]

#: Axis name -> index (vehicle frame for hardpoints, link frame for the link-frame forms).
AXES = {"x": 0, "y": 1, "z": 2}
_MM = 1e-3
#: Default largest plausible move of a hardpoint by an override [m] (:func:`override_warnings`).
MAX_MOVE = 0.1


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
        warnings: What is implausible about the variant's overrides
            (:func:`override_warnings`); reported in its row.
    """

    name: str
    spec: SuspensionSpec
    tolerance_data: dict = field(repr=False)
    tolerance_path: str = "<dict>"
    source: str = ""
    overrides: tuple[tuple[str, float], ...] = ()
    require_closed: bool = True
    warnings: tuple[str, ...] = ()

    def tolerances(self) -> ToleranceSpec:
        """The validated tolerance file of this variant."""
        return parse_tolerances(self.tolerance_data, self.spec, path=self.tolerance_path)


def _beside(urdf: Path) -> Path:
    tol = urdf.with_name(urdf.stem + ".tolerances.toml")
    if not tol.is_file():
        raise ToleranceFileError("no tolerance file beside the URDF", path=str(tol))
    return tol


def _printable(text: str) -> str:
    """``text`` with every non-printable character escaped (for messages)."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def check_variant_name(name: str, where: str) -> None:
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
    if axis not in AXES or not name:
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
        if kind == "position" and comp in AXES and element.startswith("hardpoint:"):
            return float(hardpoint_position(spec, element[len("hardpoint:") :])[AXES[comp]]) / _MM
        if kind == "position" and comp in AXES:
            return spec.joint(element).xyz[AXES[comp]] / _MM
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
            p[AXES[axis]] = (p[AXES[axis]] if delta else 0.0) + float(value) * _MM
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
        xyz[AXES[axis]] = (xyz[AXES[axis]] if delta else 0.0) + value * _MM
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


def override_warnings(
    spec: SuspensionSpec, overrides: Mapping[str, float], *, max_move: float = MAX_MOVE
) -> tuple[str, ...]:
    """Warnings for hardpoint overrides that move their point implausibly far.

    A vehicle-frame override that moves a hardpoint more than ``max_move`` from its base
    position is most likely a link-frame value (the old form of these columns) or a value in
    another frame or unit: it is applied, and this says so.

    Args:
        spec: The base suspension.
        overrides: As :func:`apply_overrides`.
        max_move: Largest plausible move [m] (> 0).

    Returns:
        One warning per hardpoint moved further than ``max_move``, naming the hardpoint, its
        base and new position [mm] and the distance.

    Raises:
        ModelError: ``max_move`` is not a positive number; a bad override key.
    """
    if not (isinstance(max_move, int | float) and math.isfinite(max_move) and max_move > 0):
        raise ModelError(f"max_move = {max_move!r} m must be a positive number")
    names = {h.name for h in spec.hardpoints}
    points: dict[str, np.ndarray] = {}
    for key, value in overrides.items():
        name, axis, delta = _split_key(key, "")
        if name not in names or not math.isfinite(value):
            continue
        p = points.setdefault(name, hardpoint_position(spec, name).copy())
        p[AXES[axis]] = (p[AXES[axis]] if delta else 0.0) + float(value) * _MM
    out = []
    for name, p in points.items():
        base = hardpoint_position(spec, name)
        dist = float(np.linalg.norm(p - base))
        if dist > max_move:
            out.append(
                f"hardpoint {name} moves {dist / _MM:.1f} mm from the base's "
                f"({', '.join(f'{c / _MM:.1f}' for c in base)}) mm to "
                f"({', '.join(f'{c / _MM:.1f}' for c in p)}) mm, more than "
                f"{max_move / _MM:g} mm: <hardpoint>.<x|y|z> columns are vehicle-frame "
                "coordinates (a link-frame value? those are joint:<joint>.<x|y|z>)"
            )
    return tuple(out)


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
        check_variant_name(u.stem, str(u))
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
    max_move: float = MAX_MOVE,
) -> list[Variant]:
    """The variants of a CSV table of overrides applied to ``base``.

    Args:
        table: CSV file: header ``variant,<element>.<x|y|z>,...``; one row per variant; rows
            whose first cell starts with ``#`` are comments.
        base: Base suspension: a URDF, a hardpoint table (built with ``template`` if it
            names none) or a bundled name (default: the bundled strut).
        tolerances: Base tolerance file (default: ``<stem>.tolerances.toml`` beside ``base``,
            else a table's ``[tolerances]`` section).
        template: Template of a hardpoint-table ``base`` that names none.
        max_move: A hardpoint override moving its point further than this [m] gets a
            warning (:func:`override_warnings`).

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
        check_variant_name(name, where)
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
        warn = override_warnings(spec, ov, max_move=max_move)
        v = Variant(
            name, vspec, vdata, str(tol_path), f"{table}:{k}", tuple(ov.items()), closed, warn
        )
        v.tolerances().require_limits()
        out.append(v)
    return out


def load_variants(
    source: str | Path,
    *,
    base: str | Path | None = None,
    tolerances: str | Path | None = None,
    template: str | None = None,
    max_move: float = MAX_MOVE,
) -> list[Variant]:
    """Variants of a folder of URDF files or of a CSV table of overrides (see module); a
    bare file name that does not exist but is a bundled table (``macpherson.variants.csv``)
    is that table. ``max_move`` [m]: see :func:`variants_from_csv`."""
    source = Path(source)
    if source.is_dir():
        if base is not None or tolerances is not None or template is not None:
            raise ModelError("a base URDF / tolerance file applies to a CSV table, not a folder")
        return variants_from_folder(source)
    if source.suffix.lower() == ".csv":
        if not source.exists() and source.name == str(source) and source.name in bundled_names():
            source = bundled(source.name)  # a shipped example table, by name
        return variants_from_csv(source, base, tolerances, template=template, max_move=max_move)
    if not source.exists():
        raise ModelError(f"{source}: no such folder or CSV table")
    raise ModelError(f"{source}: not a folder of URDF files or a .csv table of overrides")
