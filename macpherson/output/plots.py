"""Plots of analysis results, as matplotlib figures for scripts, notebooks and the command line.

Any result the command line writes as JSON (a sweep, a steering or load sweep, a reliability
run, an axle event: :mod:`macpherson.output.result_panels` recognizes it by its keys and gives
its panels, with units and sign conventions in the labels) is drawn by :func:`plot_result` as
one figure, a grid of panels; :func:`plot_results` and :func:`plot_sweeps` overlay several
results, one figure per characteristic. Figures are :class:`matplotlib.figure.Figure` objects
drawn with the Agg canvas, outside pyplot's global state (nothing to close, no backend
switched).
"""

from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import replace

from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from macpherson.exceptions import FormatError
from macpherson.output.result_panels import (
    PPM_FLOOR,
    TRAVEL_LABEL,
    Panel,
    characteristic_label,
    read_result,
    result_kind,
    result_plot,
    select_panels,
)
from macpherson.solve.sweep import SweepResult

__all__ = [
    "PANEL_SIZE",
    "draw_panel",
    "figure_bytes",
    "new_figure",
    "plot_result",
    "plot_results",
    "plot_sweeps",
    # what the plots are made of, by their usual names here
    "PPM_FLOOR",
    "TRAVEL_LABEL",
    "characteristic_label",
    "read_result",
    "result_kind",
    "result_plot",
]

#: Size of one panel [inch] (width, height).
PANEL_SIZE = (4.2, 3.4)
_DPI = 110
_COLUMNS = 3  # panels per row of a figure
_WRAP = 44  # characters per line of an axis label


def new_figure(n_panels: int, *, columns: int = _COLUMNS) -> tuple[Figure, list]:
    """A figure with a grid of ``n_panels`` axes (``columns`` a row), Agg canvas, outside
    pyplot; the grid's unused cells are switched off. Returns ``(figure, axes)``."""
    cols = max(1, min(columns, n_panels))
    rows = max(1, math.ceil(n_panels / cols))
    fig = Figure(figsize=(PANEL_SIZE[0] * cols, PANEL_SIZE[1] * rows), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.subplots(rows, cols, squeeze=False)
    axes = [ax for row in grid for ax in row]
    for ax in axes[n_panels:]:
        ax.set_axis_off()
    return fig, axes[:n_panels]


def draw_panel(ax, panel: Panel, xlabel: str, *, prefix: str = "") -> None:
    """Draw ``panel`` on ``ax``: its curves (``prefix`` before their labels), labels with
    units and signs, a grid, a legend when there is more than one curve."""
    for c in panel.curves:
        label = f"{prefix}{c.label}" if prefix else c.label
        if c.points:
            ax.plot(c.x, c.y, "o", ms=4, label=label)
        else:
            ax.plot(c.x, c.y, label=label)
    if panel.log:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel("\n".join(textwrap.wrap(panel.ylabel, _WRAP)), fontsize=8)
    ax.grid(alpha=0.3, which="both" if panel.log else "major")
    if len(ax.get_lines()) > 1:
        ax.legend(fontsize=7, loc="best")


def plot_result(
    data: Mapping, *, only: Sequence[str] | None = None, path: str = "<data>"
) -> Figure:
    """One figure of a result dictionary (a ``--json`` file's content, or
    ``SweepResult.to_dict()``): a grid of panels, three a row.

    Args:
        data: The result (module docstring: the kinds recognized).
        only: Characteristic names or JSON keys to draw (default: :func:`result_plot`'s).
        path: Named in errors (the file the result came from).

    Raises:
        FormatError: not a result, an inconsistent one, or an unknown name in ``only``.
    """
    rp = result_plot(data, path=path)
    panels = select_panels(rp, only)
    if not panels:
        raise FormatError(f"this {rp.kind} result has nothing to plot", path=path)
    fig, axes = new_figure(len(panels))
    for ax, panel in zip(axes, panels, strict=True):
        draw_panel(ax, panel, rp.xlabel)
    fig.suptitle(rp.title)
    return fig


def plot_results(
    results: Mapping[str, Mapping], *, only: Sequence[str] | None = None
) -> dict[str, Figure]:
    """Overlays of several results of one kind: one figure per panel (by JSON key), every
    result's curves on it labelled by its name.

    Args:
        results: Name -> result dictionary (all of one kind), in legend order.
        only: Names or keys to draw (default: the first result's default selection).

    Raises:
        FormatError: no result, results of different kinds, or an unknown name in ``only``.
    """
    if not results:
        raise FormatError("nothing to compare: no result given", path="<results>")
    plots = {name: result_plot(d, path=name) for name, d in results.items()}
    kinds = {rp.kind for rp in plots.values()}
    if len(kinds) > 1:
        raise FormatError(
            f"results of different kinds ({', '.join(sorted(kinds))}) cannot be overlaid",
            path=", ".join(results),
        )
    first = next(iter(plots.values()))
    out = {}
    for panel in select_panels(first, only):
        fig, (ax,) = new_figure(1)
        for name, rp in plots.items():
            mine = next((p for p in rp.panels if p.key == panel.key), None)
            if mine is None:
                continue
            if len(mine.curves) == 1:  # one curve a result: labelled by the result's name
                mine = replace(mine, curves=(replace(mine.curves[0], label=name),))
                draw_panel(ax, mine, rp.xlabel)
            else:
                draw_panel(ax, mine, rp.xlabel, prefix=f"{name} ")
        ax.set_title(first.title, fontsize=9)
        out[panel.key] = fig
    return out


def plot_sweeps(
    sweeps: Mapping[str, SweepResult], *, only: Sequence[str] | None = None
) -> dict[str, Figure]:
    """Overlays of several sweeps (:func:`plot_results` of their ``to_dict()``): JSON key
    (``toe_deg``, ...) -> figure with one curve per sweep, labelled by its name."""
    return plot_results({name: res.to_dict() for name, res in sweeps.items()}, only=only)


def figure_bytes(fig: Figure, fmt: str = "png") -> bytes:
    """The bytes of a figure as ``"png"`` (110 dpi) or ``"svg"``, tight bounding box."""
    buf = io.BytesIO()
    # the same figure gives the same file: no date, fixed SVG element ids
    meta = {"Date": None} if fmt == "svg" else {}
    with rc_context({"svg.hashsalt": "macpherson"}):
        fig.savefig(buf, format=fmt, dpi=_DPI, bbox_inches="tight", metadata=meta)
    return buf.getvalue()
