"""``macpherson axle``: axle-level K&C events (both corners, the anti-roll bar, body fixed).

Events (docs/kc-events.md): ``parallel``, ``opposite`` (left +s, right -s), ``single``
(``--side``), over ``--travel`` [mm]; ``roll`` over ``--roll`` [deg] at constant axle load;
``steer`` over ``--rack`` [mm]; ``load`` (one of ``--lateral``, ``--longitudinal``,
``--aligning``, ``--vertical`` [kN, kN m], ISO signs, the same load on both wheels).
``--view FILE.html`` writes the event as a self-contained offline 3-D page (both corners,
the body, the shared rack and the bar; one animation frame per event step); ``--serve``
shows it in the live viewer (as ``macpherson view``) until Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from macpherson.cli.args import (
    add_live_args,
    add_output,
    add_travel_args,
    positive_float,
    print_warnings,
)
from macpherson.cli.axle_options import add_axle_event_args, load_kind, run_axle_event
from macpherson.cli.tables import print_table
from macpherson.output.io import write_csv, write_json

__all__ = ["add_axle_parser"]

#: Axle keys in the terminal table.
_SHOWN = (
    "roll_deg",
    "total_toe_deg",
    "cross_camber_deg",
    "track_change_mm",
    "roll_moment_Nm",
    "roll_stiffness_Nm_per_deg",
    "roll_centre_height_mm",
    "roll_centre_lateral_mm",
    "bar_torque_Nm",
)


def add_axle_parser(sub) -> argparse.ArgumentParser:
    """Add the ``axle`` subcommand to the subparsers ``sub``."""
    from macpherson.axle.events import EVENTS

    p = sub.add_parser(
        "axle", help="axle K&C events: parallel, opposite, single, roll, steer, load"
    )
    p.add_argument(
        "axle",
        nargs="?",
        default=None,
        metavar="AXLE",
        help="axle file (TOML; default: the bundled macpherson.axle.toml)",
    )
    p.add_argument("--event", required=True, choices=tuple(EVENTS), help="the event")
    add_travel_args(p)
    add_axle_event_args(p)
    add_output(
        p,
        "--json",
        help="write the event as JSON (units in the keys; left/right wheels and axle keys)",
    )
    add_output(p, "--csv", help="write the event as CSV (left_/right_ columns, axle keys)")
    add_output(
        p,
        "--view",
        help="write the event as a self-contained offline 3-D page (HTML: both corners, "
        "rack, bar; one animation frame per event step)",
    )
    p.add_argument(
        "--fps",
        type=positive_float,
        default=5.0,
        metavar="N",
        help="--view, --serve: event steps per second of playback (default 5)",
    )
    p.add_argument(
        "--serve",
        action="store_true",
        help="after the event, show it in the live 3-D viewer on 127.0.0.1 until Ctrl-C",
    )
    add_live_args(p)
    p.set_defaults(func=_cmd_axle)
    return p


def _cmd_axle(args: argparse.Namespace) -> int:
    spec, am, ev = run_axle_event(args)
    mode = ev.mode
    print_warnings("axle", ev.warnings)
    wrote = []
    if args.json is not None:
        wrote.append(write_json(args.json, ev.to_dict()))
    if args.csv is not None:
        head, rows = ev.csv_table()
        wrote.append(write_csv(args.csv, head, rows))
    if args.view is not None:
        from macpherson.viewer.axle_page import export_axle_html  # meshcat only here

        title = None
        if args.event == "load":
            title = f"{spec.name}: {load_kind(args)} load event, {mode} mode ({ev.x.size} steps)"
        wrote.append(export_axle_html(args.view, am, ev, fps=args.fps, title=title))
    bar = "no bar" if not am.has_bar else f"bar {am.bar_rate * np.pi / 180.0:.4g} N m/deg"
    print(f"# {spec.name} ({spec.path}), {args.event}, {mode} mode, {bar}")
    print(
        "# roll positive: body rolls right side down; toe-in, camber top-out positive each "
        "side; cross = left - right"
    )
    d = ev.to_dict()
    key = ev.abscissa
    shown = _SHOWN + (
        ("steer_left_deg", "steer_right_deg", "ackermann_error_deg")
        if args.event == "steer"
        else ()
    )
    cols = [key] + [k for k in shown if k != key]
    rows = [["-" if d[k][i] is None else f"{d[k][i]:.3f}" for k in cols] for i in range(ev.x.size)]
    print_table(cols, rows)
    for path in wrote:
        print(f"# wrote {path}")
    if args.serve:
        from meshcat import Visualizer
        from meshcat.animation import Animation

        from macpherson.viewer.axle_scene import event_transforms, show_axle_event
        from macpherson.viewer.server import serve

        event_transforms(am, ev)  # a scene that cannot be drawn fails before the server starts

        def draw(vis: Visualizer) -> Animation:
            return show_axle_event(vis, am, ev, fps=args.fps)

        sys.stdout.flush()
        serve(
            port=args.port,
            open_browser=not args.no_browser,
            draw=draw,
            name="macpherson axle",
            interrupt=True,  # Ctrl-C: the server ended, then 130; SIGTERM/SIGHUP: 0
        )
    return 0
