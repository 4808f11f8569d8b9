"""``macpherson plot``: the standard plots of a result JSON file (sweep, steer, load,
reliability, axle ``--json``) as one PNG or SVG figure, a grid of panels.

The kind of result is recognized by its keys, the axis labels carry units and sign conventions
(:mod:`macpherson.output.result_panels`); ``--only`` chooses the characteristics.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from macpherson.cli.args import add_output, name_list
from macpherson.exceptions import OutputPathError
from macpherson.output.io import write_text_atomic
from macpherson.output.plots import figure_bytes, plot_result
from macpherson.output.result_panels import read_result, result_plot

__all__ = ["add_plot_parser", "FIGURE_FORMATS"]

#: Figure file suffix -> matplotlib format.
FIGURE_FORMATS = {".png": "png", ".svg": "svg"}


def add_plot_parser(sub) -> argparse.ArgumentParser:
    """Add the ``plot`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser(
        "plot",
        help="plot a result JSON (sweep, steer, load, reliability, axle --json) as PNG/SVG",
    )
    p.add_argument(
        "result",
        metavar="RESULT.json",
        help="a result file of macpherson sweep, steer, load, reliability or axle --json",
    )
    add_output(
        p,
        "-o",
        "--output",
        required=True,
        metavar="FIG",
        help="the figure: FIG.png or FIG.svg (the suffix chooses the format)",
    )
    p.add_argument(
        "--only",
        type=name_list,
        default=None,
        metavar="NAME,NAME",
        help="characteristics to plot (names or JSON keys, e.g. toe,camber); default: the "
        "sweep table's characteristics of a sweep or axle result (and the axle keys), "
        "everything of the other kinds",
    )
    p.set_defaults(func=_cmd_plot)
    return p


def _cmd_plot(args: argparse.Namespace) -> int:
    suffix = Path(args.output).suffix.lower()
    if suffix not in FIGURE_FORMATS:
        raise OutputPathError(
            f"the figure's name must end in {' or '.join(FIGURE_FORMATS)} "
            f"(not '{suffix or 'no suffix'}')",
            path=args.output,
            option="-o",
        )
    data = read_result(args.result)
    fig = plot_result(data, only=args.only, path=args.result)
    write_text_atomic(args.output, figure_bytes(fig, FIGURE_FORMATS[suffix]))
    rp = result_plot(data, path=args.result)
    shown = len(fig.axes) - sum(not ax.axison for ax in fig.axes)
    print(f"# {args.result}: {rp.kind} result, {shown} panels")
    print(f"# wrote {args.output}")
    return 0
