"""Design comparison: the same analysis of several designs, overlaid, and their values at the
design position side by side with their differences to the first design.

The inputs are result dictionaries of one kind (``sweep``, ``steer`` or ``axle``: the ``--json``
layouts, :mod:`macpherson.output.result_panels`; axle results of one event), by design name. An
axle's table has a row per side (``left.toe_deg``, ``right.toe_deg``) and one per axle key
(``total_toe_deg``, ...), at its event's zero (travel, roll angle or rack 0; the load event's:
at every load level but 0, ``left.toe_deg@1000``, as :func:`load_levels`). The comparison
folder holds one overlay PNG per characteristic (``<json key>.png``, e.g. ``toe_deg.png``), the
table as ``compare.csv`` (full precision) and ``compare.html``, an offline page (the figures
inlined as data URIs) with the table. The folder is replaced whole, as the study's report folder
(:func:`macpherson.output.io.write_dir_whole`).
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from macpherson.exceptions import FormatError
from macpherson.output.io import (
    check_replaced_dir,
    write_csv,
    write_dir_whole,
    write_text_atomic,
)
from macpherson.output.plots import figure_bytes, plot_results
from macpherson.output.result_panels import result_kind, result_plot, select_panels
from macpherson.output.tables import html_table
from reliability.results import freeze_fields

__all__ = [
    "COMPARED_KINDS",
    "COMPARE_CSV",
    "COMPARE_HTML",
    "Comparison",
    "check_compare_dir",
    "compare_results",
    "comparison_table",
    "design_names",
    "design_values",
    "load_levels",
    "owns",
    "write_comparison",
]

#: Result kinds a comparison takes (their design position: travel 0, rack 0; an axle
#: event's abscissa 0).
COMPARED_KINDS = ("sweep", "steer", "axle")
_KINDS_TEXT = ", ".join(COMPARED_KINDS[:-1]) + " or " + COMPARED_KINDS[-1]
#: What the design position is, by result kind (an axle's: by its abscissa).
_POSITION = {
    "sweep": "wheel travel 0 mm",
    "steer": "rack travel 0 mm",
    "travel_mm": "wheel travel 0 mm",
    "roll_deg": "body roll 0 deg",
    "rack_travel_mm": "rack travel 0 mm",
}
#: The comparison folder's page and table.
COMPARE_HTML = "compare.html"
COMPARE_CSV = "compare.csv"
#: Suffixes stripped from a file name to name its design.
_STEM_SUFFIXES = (".hardpoints.toml", ".toml", ".urdf", ".json")


def owns(name: str) -> bool:
    """Whether a file name is one a comparison folder holds (its page, table, figures)."""
    return name in (COMPARE_HTML, COMPARE_CSV) or name.endswith(".png")


def check_compare_dir(out_dir: str | Path) -> Path:
    """Check that ``out_dir`` can take a comparison (replaced whole; only comparison files
    in it: :func:`macpherson.output.io.check_replaced_dir`), without touching anything."""
    return check_replaced_dir(out_dir, owns, what="comparison")


def design_names(sources: Sequence[str | Path]) -> list[str]:
    """The designs' names: their file stems (``my.hardpoints.toml`` -> ``my``, a bundled name
    as it is), deduplicated in order by ``-2``, ``-3``, ... (``a/x.urdf``, ``b/x.urdf`` ->
    ``x``, ``x-2``)."""
    out: list[str] = []
    for src in sources:
        stem = Path(str(src)).name
        for suffix in _STEM_SUFFIXES:
            if stem.lower().endswith(suffix) and len(stem) > len(suffix):
                stem = stem[: -len(suffix)]
                break
        name, k = stem, 1
        while name in out:
            k += 1
            name = f"{stem}-{k}"
        out.append(name)
    return out


def load_levels(data: Mapping) -> tuple[float, ...] | None:
    """The load cases of an axle load event's table: its load levels but 0 (in the
    abscissa's unit, N or N m, in the result's order); None for another result."""
    abscissa = data.get("abscissa", "") if data.get("kind") == "axle" else ""
    if not str(abscissa).startswith("load_"):
        return None
    return tuple(float(v) for v in data[abscissa] if v is not None and float(v) != 0.0)


def _no_load_level(path: str) -> FormatError:
    return FormatError(
        "has no load level other than 0 (the load cases of the comparison table): run the "
        "load event over a range such as --lateral=0:2:1",
        path=path,
    )


def _load_case(level: float, abscissa: str) -> str:
    """A load level [N or N m] as the table names it (``+1 kN``, ``-0.5 kN m``)."""
    return f"{level / 1e3:+g} {'kN m' if abscissa == 'load_Nm' else 'kN'}"


def design_values(data: Mapping, *, path: str = "<data>") -> dict[str, float | None]:
    """The values at the design position, by JSON key: a sweep's ``design`` (travel 0), a
    steering result's row at rack 0, an axle event's row at its abscissa's 0 (each side's
    keys as ``left.<key>``, ``right.<key>``); an axle load event's rows at each of its
    :func:`load_levels` (the keys suffixed ``@<level>``, ``left.toe_deg@1000.0``); ``None``:
    undefined there.

    Raises:
        FormatError: not a compared kind, a steering or axle result without its 0, or a
            load event without a load level other than 0.
    """
    kind = result_kind(data, path=path)
    if kind == "sweep":
        return {k: (None if v is None else float(v)) for k, v in data["design"].items()}
    if kind not in COMPARED_KINDS:
        raise FormatError(
            f"is a {kind} result; a comparison takes {_KINDS_TEXT} results",
            path=path,
        )
    abscissa = "rack_mm" if kind == "steer" else data["abscissa"]
    x = [float(r) for r in data[abscissa]]
    levels = load_levels(data)
    if levels is not None and not levels:
        raise _no_load_level(path)
    if levels is None and 0.0 not in x:
        hint = (
            "steer over a range that includes 0, e.g. --rack=-40:40:5"
            if kind == "steer"
            else "run the event over a range that includes 0"
        )
        raise FormatError(
            f"has no {'rack 0' if kind == 'steer' else abscissa + ' = 0'} position (the "
            f"design position of the comparison table): {hint}",
            path=path,
        )

    def row(d: Mapping, i: int, prefix: str = "", suffix: str = "") -> dict[str, float | None]:
        return {
            prefix + k + suffix: (None if v[i] is None else float(v[i]))
            for k, v in d.items()
            if isinstance(v, list | tuple) and len(v) == len(x) and k != abscissa
        }

    if kind == "steer":
        return row(data, x.index(0.0))
    out: dict[str, float | None] = {}
    for level in levels if levels is not None else (None,):
        i, suffix = (x.index(0.0), "") if level is None else (x.index(level), f"@{level!r}")
        out |= row(data["left"], i, "left.", suffix) | row(data["right"], i, "right.", suffix)
        out |= row(data, i, suffix=suffix)
    return out


@dataclass(frozen=True)
class Comparison:
    """Designs compared: their names (the first is the reference), the kind, the JSON keys
    compared with their labels, each design's values at the design position and the
    overlays' data.

    Attributes:
        names: Design names, in order (the first is the reference of the differences).
        kind: ``"sweep"``, ``"steer"`` or ``"axle"``.
        position: What the design position of the table is (``wheel travel 0 mm``, ...).
        keys: JSON keys compared (``toe_deg``, ...), in order: one figure each.
        rows: The table's rows, in order: the keys, an axle's side keys as ``left.<key>``
            and ``right.<key>``.
        labels: Row -> (name, unit, sign or definition) for the table's columns.
        values: Design name -> JSON key -> value at the design position (``None``: none).
        results: Design name -> its result dictionary.
        sources: Design name -> where it came from (a file, a bundled name).
    """

    names: tuple[str, ...]
    kind: str
    position: str
    keys: tuple[str, ...]
    rows: tuple[str, ...]
    labels: Mapping[str, tuple[str, str, str]]
    values: Mapping[str, Mapping[str, float | None]]
    results: Mapping[str, Mapping]
    sources: Mapping[str, str]

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply: read-only mappings, tuples


def _split_label(label: str) -> tuple[str, str, str]:
    """``toe [deg] (toe-in positive)`` -> ``("toe", "deg", "toe-in positive")``."""
    name, _, rest = label.partition(" [")
    unit, _, sign = rest.partition("]")
    sign = sign.strip()
    return name, unit, sign[1:-1] if sign.startswith("(") and sign.endswith(")") else sign


def compare_results(
    results: Mapping[str, Mapping],
    *,
    only: Sequence[str] | None = None,
    sources: Mapping[str, str] | None = None,
) -> Comparison:
    """The comparison of results of one kind (:data:`COMPARED_KINDS`).

    Args:
        results: Design name -> result dictionary, in order (the first is the reference).
        only: Characteristic names or JSON keys (default: the plots' default selection).
        sources: Design name -> where it came from (a file, a bundled name): named in the
            errors and on the page (default: the names).

    Raises:
        FormatError: fewer than two results, a kind that is not compared, results of
            different kinds, a steering result without rack 0, or an unknown name in ``only``.
    """
    if len(results) < 2:
        raise FormatError(
            f"a comparison needs at least two designs, got {len(results)}",
            path=", ".join(results) or "<results>",
        )
    src = {name: str((sources or {}).get(name, name)) for name in results}
    kinds = {name: result_kind(d, path=src[name]) for name, d in results.items()}
    first = next(iter(results))
    for name, kind in kinds.items():
        if kind not in COMPARED_KINDS:
            raise FormatError(
                f"is a {kind} result; a comparison takes {_KINDS_TEXT} results",
                path=src[name],
            )
        if kind != kinds[first]:
            raise FormatError(
                f"is a {kind} result, {src[first]} a {kinds[first]} one: compare results of "
                "one kind",
                path=src[name],
            )
    kind = kinds[first]
    position = _axle_position(results, src) if kind == "axle" else _POSITION[kind]
    rp = result_plot(results[first], path=src[first])
    panels = select_panels(rp, only)
    levels = load_levels(results[first])
    cases = [(None, "")] if levels is None else [(v, f"@{v!r}") for v in levels]
    abscissa = results[first].get("abscissa", "")
    rows, labels = [], {}
    for level, suffix in cases:
        at = "" if level is None else f" at {_load_case(level, abscissa)}"
        for p in panels:
            label = _split_label(p.ylabel)
            sides = [c.label for c in p.curves] if kind == "axle" and len(p.curves) == 2 else []
            for side in sides:
                rows.append(f"{side}.{p.key}{suffix}")
                labels[rows[-1]] = (f"{label[0]} ({side}){at}", *label[1:])
            if not sides:
                rows.append(p.key + suffix)
                labels[rows[-1]] = (f"{label[0]}{at}", *label[1:])
    return Comparison(
        names=tuple(results),
        kind=kind,
        position=position,
        keys=tuple(p.key for p in panels),
        rows=tuple(rows),
        labels=labels,
        values={name: design_values(d, path=src[name]) for name, d in results.items()},
        results=dict(results),
        sources=src,
    )


def _axle_position(results: Mapping[str, Mapping], src: Mapping[str, str]) -> str:
    """The design position of axle results, refused unless they are of one event (the
    load event: of one load kind, over the same load levels; the steer and load events: at
    one held travel)."""
    first = next(iter(results))
    ref = results[first]
    event = ref.get("event")
    for name, d in results.items():
        if d.get("event") != event or d["abscissa"] != ref["abscissa"]:
            raise FormatError(
                f"is an axle {d.get('event')} event, {src[first]} a {event} one: compare "
                "results of one event",
                path=src[name],
            )
        if d.get("load") != ref.get("load"):
            raise FormatError(
                f"is an axle {d.get('load')} load event, {src[first]} a {ref.get('load')} "
                "one: compare results of one load kind",
                path=src[name],
            )
        if d.get("held_travel_mm") != ref.get("held_travel_mm"):
            raise FormatError(
                f"holds the wheels at {d.get('held_travel_mm')} mm travel, {src[first]} at "
                f"{ref.get('held_travel_mm')} mm: compare events at one held travel (--at)",
                path=src[name],
            )
        if load_levels(d) == ():
            raise _no_load_level(src[name])
        if load_levels(d) != load_levels(ref):
            raise FormatError(
                f"has the load levels {list(load_levels(d) or ())} {ref['abscissa'][5:]}, "
                f"{src[first]} {list(load_levels(ref) or ())}: compare load events over the "
                "same levels",
                path=src[name],
            )
    levels = load_levels(ref)
    if levels is not None:
        cases = ", ".join(_load_case(v, ref["abscissa"]) for v in levels)
        return f"{ref.get('load', '?')} load {cases} on each wheel"
    return _POSITION.get(ref["abscissa"], f"{ref['abscissa']} 0")


def _number(v: float | None) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v + 0.0:.6g}"  # no "-0"


def comparison_table(c: Comparison, *, text: bool = True) -> tuple[list[str], list[list]]:
    """The table of design-position values: one row per characteristic (name, unit, each
    design's value and, after the first, its difference to the first), the sign last.

    Args:
        c: The comparison.
        text: Cells as strings (6 significant digits, ``n/a`` where undefined) for the page;
            else floats (``""`` where undefined) for the CSV.
    """
    ref = c.names[0]
    head = ["characteristic", "unit", ref]
    for n in c.names[1:]:
        head += [n, f"{n} - {ref}"]
    head.append("sign")
    rows = []
    for key in c.rows:
        name, unit, sign = c.labels[key]
        r = c.values[ref].get(key)
        cells: list[float | None] = [r]
        for n in c.names[1:]:
            v = c.values[n].get(key)
            cells += [v, None if v is None or r is None else v - r]
        if text:
            shown = [_number(v) for v in cells]
        else:
            shown = ["" if v is None or not math.isfinite(v) else float(v) for v in cells]
        rows.append([name, unit, *shown, sign])
    return head, rows


def write_comparison(c: Comparison, out_dir: str | Path, *, note: str = "") -> list[Path]:
    """Write the comparison folder (module docstring), replacing ``out_dir`` whole.

    Args:
        c: The comparison (:func:`compare_results`).
        out_dir: The folder (:func:`check_compare_dir`).
        note: One line on the analysis (travel, mode), for the page.

    Returns:
        The paths written, under ``out_dir`` as given.

    Raises:
        OutputPathError: the folder cannot take the comparison, or a file cannot be written.
    """
    figs = {
        f"{key}.png": figure_bytes(fig)
        for key, fig in plot_results(c.results, only=list(c.keys)).items()
    }

    def write(tmp: Path) -> list[Path]:
        written = [write_text_atomic(tmp / name, data) for name, data in figs.items()]
        written.append(write_csv(tmp / COMPARE_CSV, *comparison_table(c, text=False)))
        written.append(write_text_atomic(tmp / COMPARE_HTML, _page(c, figs, note)))
        return written

    return write_dir_whole(out_dir, write, owns, what="comparison")


def _page(c: Comparison, figs: Mapping[str, bytes], note: str) -> str:
    head, rows = comparison_table(c)
    loads = load_levels(next(iter(c.results.values())))
    at = "the design position" if loads is None else "the load cases"
    where = "".join(
        f"<li><b>{html.escape(n)}</b>: <code>{html.escape(c.sources[n])}"
        f"</code>{_mode(c.results[n])}</li>"
        for n in c.names
    )
    imgs = "".join(
        f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,'
        f'{base64.b64encode(data).decode()}"/><figcaption>{html.escape(name)}</figcaption>'
        "</figure>"
        for name, data in figs.items()
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>Design comparison: {html.escape(", ".join(c.names))}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 1400px; }}
table {{ border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }}
th, td {{ border: 1px solid #bbb; padding: 3px 8px; text-align: right; }}
th {{ background: #eee; }} td:first-child, td:last-child {{ text-align: left; }}
figure {{ display: inline-block; margin: 0.5em; }} img {{ max-width: 100%; }}
</style></head><body>
<h1>Design comparison ({c.kind})</h1>
<p>{html.escape(note)} Vehicle axes: x rearward, y outboard, z up; each characteristic's sign
convention is in the table's last column.</p>
<ul>{where}</ul>
<h2>At {at} ({c.position}); differences to {html.escape(c.names[0])}</h2>
{html_table(head, rows)}
<h2>Overlays</h2>{imgs}
</body></html>
"""


def _mode(data: Mapping) -> str:
    mode = data.get("mode")
    return f" ({html.escape(str(mode))} mode)" if mode else ""
