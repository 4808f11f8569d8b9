"""Options and runs of the axle shared by the commands (``axle``, ``compare``, ``reliability
--axle``, ``study --axle``): the axle events' options, the event they ask for, the axle
reliability options and the checks of what goes with ``--axle``.
"""

from __future__ import annotations

import argparse

import numpy as np

from macpherson.cli.args import finite_float
from macpherson.exceptions import ModelError
from macpherson.solve.sweep import travel_grid

__all__ = [
    "LOADS",
    "add_axle_event_args",
    "add_axle_reliability_args",
    "degree_grid",
    "given_loads",
    "load_kind",
    "refuse_axle_options",
    "refuse_corner_options",
    "refuse_load_options",
    "run_axle_event",
]


def degree_grid(text: str) -> np.ndarray:
    """argparse type: ``FROM:TO:STEP`` in deg, returned in [rad]."""
    try:
        return np.radians(travel_grid(text) * 1e3)
    except ValueError as exc:
        msg = str(exc).replace(" in mm", " in deg").replace("travel '", "roll angles '", 1)
        raise argparse.ArgumentTypeError(msg) from None


def _grid(text: str) -> np.ndarray:
    """argparse type: ``FROM:TO:STEP`` in the option's own unit (returned as given)."""
    try:
        return travel_grid(text) * 1e3
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace(" in mm", "")) from None


#: The load options of the load event: (option, load kind, factor to SI, unit).
LOADS = (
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
        for flag, _, _, unit in LOADS:
            p.add_argument(
                flag,
                type=_grid,
                default=None,
                metavar="FROM:TO:STEP",
                help=f"load event: this load on both wheels [{unit}]",
            )
    p.add_argument("--no-arb", action="store_true", help="remove the anti-roll bar")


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

    refuse_load_options(args, args.event)
    spec = load_axle(args.axle if source is None else source)
    mode = "kinematic" if args.kinematic else "compliant"
    am = build_axle(spec, mode=mode, bar=not args.no_arb)
    kind = load_kind(args)
    if args.event == "roll":
        values = args.roll
    elif args.event == "steer":
        values = args.rack * 1e-3
    elif args.event == "load":
        given = given_loads(args)
        if len(given) != 1:
            raise ModelError(
                "the load event needs exactly one of --lateral, --longitudinal, --aligning, "
                f"--vertical (got {len(given)})"
            )
        values = getattr(args, kind) * given[0][2]
    else:
        values = args.travel
    ev = axle_event(am, args.event, values, side=args.side, travel=args.at * 1e-3, load=kind)
    return spec, am, ev


def refuse_load_options(args: argparse.Namespace, event: str, *, axle: bool = True) -> None:
    """Refuse a load option (``--lateral`` ...) with an event other than the axles' load
    event (``axle``: the designs are axles): it would be ignored (:class:`ModelError`)."""
    given = given_loads(args)
    if given and (event != "load" or not axle):
        raise ModelError(
            f"{given[0][0]} is an option of the axles' load event (--event load), not of "
            f"--event {event}"
        )


def given_loads(args: argparse.Namespace) -> list[tuple[str, str, float, str]]:
    """The entries of :data:`LOADS` whose option is given, in that order."""
    return [entry for entry in LOADS if getattr(args, entry[1], None) is not None]


def load_kind(args: argparse.Namespace) -> str:
    """The load kind of the load event's options (the first given; ``lateral`` if none)."""
    given = given_loads(args)
    return given[0][1] if given else "lateral"


def add_axle_reliability_args(p: argparse.ArgumentParser) -> None:
    """The axle options of ``macpherson reliability``: ``--axle [AXLE]``, ``--no-arb``,
    ``--side-correlation RHO``."""
    g = p.add_argument_group("axle (with --axle)")
    g.add_argument(
        "--axle",
        nargs="?",
        const="",
        default=None,
        metavar="AXLE",
        help="reliability of the axle specifications (total toe, cross camber, cross caster; "
        "[axle_limits] of the tolerance file) of an axle file (default: the bundled "
        "macpherson.axle.toml); MVFO",
    )
    g.add_argument("--no-arb", action="store_true", help="with --axle: remove the anti-roll bar")
    g.add_argument(
        "--roll",
        type=degree_grid,
        default=None,
        metavar="FROM:TO:STEP",
        help="with --axle: roll angles [deg] of the roll event for roll steer (default -3:3:0.5)",
    )
    g.add_argument(
        "--side-correlation",
        type=finite_float,
        default=None,
        metavar="RHO",
        help="with --axle: correlation of each tolerance with its mirror image on the other "
        "side, in [0, 1) (default: the axle file's side_correlation, else 0: independent)",
    )


def refuse_corner_options(args: argparse.Namespace) -> None:
    """With ``--axle``: refuse the options of a corner only (:class:`ModelError`)."""
    if args.urdf is not None:
        raise ModelError(
            f"--axle and a suspension ({args.urdf}) exclude each other: the axle file names "
            "its corners"
        )
    if args.method not in ("mvfo", "form", "mc"):
        raise ModelError(
            f"--axle: --method {args.method} is not available at axle level (valid: mvfo, form, mc)"
        )
    for flag, val in (
        ("--relative", args.relative),
        ("--positions", args.positions),
        ("--samples-out", getattr(args, "samples_out", None)),
    ):
        if val:
            raise ModelError(f"--axle: {flag} applies to a corner only")


def refuse_axle_options(args: argparse.Namespace) -> None:
    """Refuse the axle-only options without ``--axle`` (:class:`ModelError`)."""
    for flag, val in (
        ("--no-arb", args.no_arb),
        ("--side-correlation", args.side_correlation),
        ("--roll", args.roll),
    ):
        if val is not None and val is not False:
            raise ModelError(f"{flag} needs --axle")
