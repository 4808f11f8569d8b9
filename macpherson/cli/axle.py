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
    degree_grid,
    finite_float,
    positive_float,
    print_warnings,
)
from macpherson.cli.tables import print_table
from macpherson.exceptions import ModelError
from macpherson.output.io import write_csv, write_json
from macpherson.solve.sweep import travel_grid

__all__ = ["add_axle_event_args", "add_axle_parser", "run_axle_event"]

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


def _grid(text: str) -> np.ndarray:
    """argparse type: ``FROM:TO:STEP`` in the option's own unit (returned as given)."""
    try:
        return travel_grid(text) * 1e3
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace(" in mm", "")) from None


#: The load options of the load event: (option, load kind, factor to SI, unit).
_LOADS = (
    ("--lateral", "lateral", 1e3, "kN, ISO: + to the left"),
    ("--longitudinal", "longitudinal", 1e3, "kN, ISO: + forward (traction), - braking"),
    ("--aligning", "aligning", 1e3, "kN m, ISO: + turns the wheels to the left"),
    ("--vertical", "vertical", 1e3, "kN, + upward"),
)


def add_axle_event_args(
    p: argparse.ArgumentParser, *, steer: bool = True, loads: bool = True
) -> None:
    """Add the options of the axle events but ``--event`` and the travel: ``--roll``,
    ``--side``, ``--no-arb``, with ``steer`` also ``--rack`` [mm] and ``--at`` [mm], with
    ``loads`` the load options (``macpherson axle``; ``macpherson compare`` has its own
    ``--rack`` and ``--at`` and no load event)."""
    p.add_argument(
        "--roll",
        type=degree_grid,
        default=degree_grid("-3:3:0.5"),
        metavar="FROM:TO:STEP",
        help="roll angles [deg] of the roll event (default -3:3:0.5)",
    )
    p.add_argument(
        "--side",
        choices=("left", "right"),
        default="left",
        help="the moving wheel of the single event (default left)",
    )
    if not steer:
        _add_loads_and_bar(p, loads)
        return
    p.add_argument(
        "--rack",
        type=_grid,
        default=_grid("-40:40:5"),
        metavar="FROM:TO:STEP",
        help="rack travel [mm] of the steer event, along the right corner's rack axis "
        "(default -40:40:5)",
    )
    p.add_argument(
        "--at",
        type=finite_float,
        default=0.0,
        metavar="MM",
        help="steer and load events: both wheels' travel, held [mm] (default 0)",
    )
    _add_loads_and_bar(p, loads)


def _add_loads_and_bar(p: argparse.ArgumentParser, loads: bool) -> None:
    if loads:
        for flag, _, _, unit in _LOADS:
            p.add_argument(
                flag,
                type=_grid,
                default=None,
                metavar="FROM:TO:STEP",
                help=f"load event: this load on both wheels [{unit}]",
            )
    p.add_argument("--no-arb", action="store_true", help="remove the anti-roll bar")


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


def run_axle_event(args: argparse.Namespace, source: str | None = None):
    """The axle event the options ask for (:func:`add_axle_event_args`, ``--event``,
    ``--travel``, ``--kinematic``) on the axle file ``source`` (default ``args.axle``).

    Returns:
        ``(spec, axle model, event)``: the :class:`~macpherson.axle.description.AxleSpec`,
        the :class:`~macpherson.axle.model.AxleModel` and the
        :class:`~macpherson.axle.events.AxleEvent`.

    Raises:
        ModelError: the load event without exactly one load option.
        FormatError: a bad axle file.
    """
    from macpherson.axle.description import load_axle
    from macpherson.axle.events import axle_event
    from macpherson.axle.model import build_axle

    spec = load_axle(args.axle if source is None else source)
    mode = "kinematic" if args.kinematic else "compliant"
    am = build_axle(spec, mode=mode, bar=not args.no_arb)
    kind = "lateral"
    if args.event == "roll":
        values = args.roll
    elif args.event == "steer":
        values = args.rack * 1e-3
    elif args.event == "load":
        given = [(k, f) for flag, k, f, _ in _LOADS if getattr(args, flag[2:]) is not None]
        if len(given) != 1:
            raise ModelError(
                "the load event needs exactly one of --lateral, --longitudinal, --aligning, "
                f"--vertical (got {len(given)})"
            )
        kind, factor = given[0]
        values = getattr(args, kind) * factor
    else:
        values = args.travel
    ev = axle_event(am, args.event, values, side=args.side, travel=args.at * 1e-3, load=kind)
    return spec, am, ev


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
            kind = next(k for flag, k, _, _ in _LOADS if getattr(args, flag[2:]) is not None)
            title = f"{spec.name}: {kind} load event, {mode} mode ({ev.x.size} steps)"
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
