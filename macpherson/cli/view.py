"""``macpherson view``: the sweep in a browser (live meshcat server, or one static HTML file).

::

    macpherson view [SUSPENSION] [--travel FROM:TO:STEP] [--kinematic] [--html FILE]
                    [--no-browser] [--fps N] [--port N]

:func:`add_view_parser` adds the subcommand to the parser of :mod:`macpherson.cli.main`.
"""

from __future__ import annotations

import argparse
import math
import time

from macpherson.cli.args import add_live_args, add_model_args, add_output, load_model
from macpherson.solve.sweep import sweep

__all__ = ["add_view_parser"]


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"fps '{text}' is not a positive number")
    return value


def add_view_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``view`` subcommand to ``subparsers`` (from ``parser.add_subparsers()``).

    Returns:
        The subcommand's parser; its ``func`` default runs the command and returns the exit
        status.
    """
    p = subparsers.add_parser(
        "view",
        help="3-D view of the sweep in a browser (live, or a static HTML file)",
        description="Sweep the wheel through its travel and show the suspension moving in a "
        "browser: a live meshcat server on 127.0.0.1 until Ctrl-C, or, with --html, one "
        "self-contained HTML file that replays the sweep offline. One animation frame per "
        "travel position.",
    )
    add_model_args(p)
    add_output(p, "--html", help="write a self-contained HTML file and exit (no server)")
    add_live_args(p)
    p.add_argument(
        "--fps",
        type=_fps,
        default=30.0,
        metavar="N",
        help="travel positions per second of playback (default 30)",
    )
    p.set_defaults(func=_cmd_view)
    return p


def _cmd_view(args: argparse.Namespace) -> int:
    from macpherson import viewer  # meshcat is only needed here

    sm = load_model(args)
    res = sweep(sm, args.travel)
    if args.html is not None:
        t0 = time.perf_counter()
        path = viewer.export_html(args.html, sm, res, fps=args.fps)
        size = path.stat().st_size
        print(
            f"# wrote {path} ({size / 1e6:.2f} MB, {res.travel.size} frames, "
            f"{time.perf_counter() - t0:.2f} s): open it in a browser, no network needed"
        )
        return 0
    print(f"# {sm.spec.name} ({sm.spec.path}), {res.mode} mode, {res.travel.size} positions")
    # Ctrl-C stops the server, then interrupts the command (130); SIGTERM/SIGHUP: 0
    viewer.serve(
        sm, res, port=args.port, fps=args.fps, open_browser=not args.no_browser, interrupt=True
    )
    return 0
