"""``macpherson view``: the sweep in a browser (live meshcat server, or one static HTML file).

::

    macpherson view [SUSPENSION] [--travel FROM:TO:STEP] [--kinematic] [--html FILE]
                    [--no-browser] [--fps N] [--port N]

:func:`add_view_parser` adds the subcommand to the parser of :mod:`macpherson.cli.main`.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import threading
import time

from macpherson.cli.args import add_model_args, add_output, load_model
from macpherson.solve.sweep import sweep

__all__ = ["add_view_parser", "fps_type"]


def fps_type(text: str) -> float:
    """argparse type: a positive, finite playback rate [frames per second]."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"fps '{text}' is not a positive number")
    return value


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port '{text}' is not in 1..65535")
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
    p.add_argument(
        "--no-browser", action="store_true", help="serve without opening a browser window"
    )
    p.add_argument(
        "--fps",
        type=fps_type,
        default=30.0,
        metavar="N",
        help="travel positions per second of playback (default 30)",
    )
    p.add_argument(
        "--port",
        type=_port,
        default=None,
        metavar="N",
        help="web port of the live viewer on 127.0.0.1 (default: first free from 7000)",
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
    with _ctrl_c_noted() as ctrl_c:
        viewer.serve(sm, res, port=args.port, fps=args.fps, open_browser=not args.no_browser)
    if ctrl_c:  # serve stopped the server; Ctrl-C is an interrupt: 130 (SIGTERM/SIGHUP: 0)
        raise KeyboardInterrupt
    return 0


@contextlib.contextmanager
def _ctrl_c_noted():
    """While it lives, Ctrl-C raises ``KeyboardInterrupt`` as usual and is noted in the list
    it yields (``serve`` catches the interrupt to stop its server; the command still exits
    130). Outside the main thread the list stays empty."""
    noted: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return

    def on_sigint(signum, _frame):
        noted.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield noted
    finally:
        signal.signal(signal.SIGINT, previous)
