"""``macpherson compare``: the same analysis of several designs (suspensions, axle files or
result JSON files), overlaid: one PNG per characteristic and an offline HTML page with the
values at the design position and their differences to the first design
(:mod:`macpherson.output.compare`). Corners take ``--event sweep|steer``, axles (axle files
or ``macpherson axle --json`` results) ``--event parallel|opposite|single|roll|steer|load``
(the load event with one of ``--lateral``, ``--longitudinal``, ``--aligning``, ``--vertical``
as ``macpherson axle``; its table at every load level of the range but 0).
"""

from __future__ import annotations

import argparse

from macpherson.cli.args import (
    add_output,
    add_template_arg,
    add_travel_args,
    finite_float,
    name_list,
    print_warnings,
    travel_arg,
)
from macpherson.cli.axle_options import (
    add_axle_event_args,
    given_loads,
    refuse_load_options,
    run_axle_event,
)
from macpherson.cli.tables import print_table
from macpherson.exceptions import ModelError
from macpherson.solve.sweep import travel_grid

__all__ = ["add_compare_parser", "AXLE_EVENTS", "EVENTS"]

#: The analyses ``compare`` runs on a suspension.
EVENTS = ("sweep", "steer")
#: The analyses ``compare`` runs on an axle (:data:`macpherson.axle.events.EVENTS`).
AXLE_EVENTS = ("parallel", "opposite", "single", "roll", "steer", "load")


def add_compare_parser(sub) -> argparse.ArgumentParser:
    """Add the ``compare`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser(
        "compare",
        help="overlay several designs: one PNG per characteristic and an HTML table",
    )
    p.add_argument(
        "designs",
        nargs="+",
        metavar="DESIGN",
        help="two or more designs: suspensions (URDF, hardpoint table, bundled name), axle "
        "files (*.axle.toml) or result files of sweep/steer/axle --json (*.json); all corners "
        "or all axles",
    )
    add_template_arg(p)
    add_travel_args(p)
    p.add_argument(
        "--event",
        choices=tuple(dict.fromkeys(EVENTS + AXLE_EVENTS)),
        default=None,
        help="the analysis: corners a wheel-travel sweep (default) or a steering sweep (rack "
        "travel); axles an axle event (default parallel); default with result files: theirs",
    )
    p.add_argument(
        "--rack",
        type=travel_arg,
        default=travel_grid("-40:40:5"),
        metavar="FROM:TO:STEP",
        help="rack travel [mm] of --event steer (default -40:40:5; must include 0); axles: "
        "along the right corner's rack axis",
    )
    p.add_argument(
        "--at",
        type=finite_float,
        default=0.0,
        metavar="MM",
        help="wheel travel at which --event steer (corners and axles) and the axles' --event "
        "load hold the wheel-centre height [mm]",
    )
    add_axle_event_args(p, steer=False, loads=True)
    p.add_argument(
        "--only",
        type=name_list,
        default=None,
        metavar="NAME,NAME",
        help="characteristics to compare (names or JSON keys); default: the sweep table's "
        "characteristics (sweep), every steering quantity (steer)",
    )
    add_output(
        p,
        "--out",
        kind="compare",
        required=True,
        help="comparison folder (compare.html, compare.csv, <key>.png), replaced whole",
    )
    p.set_defaults(func=_cmd_compare)
    return p


def _is_json(source: str) -> bool:
    return source.lower().endswith(".json")


def _axles(args: argparse.Namespace, files: dict[str, dict]) -> bool:
    """Whether the designs are axles (axle files, axle results); refused when mixed."""
    from macpherson.axle.description import is_axle_file
    from macpherson.output.result_panels import result_kind

    axle = {
        s: result_kind(files[s], path=s) == "axle" if s in files else is_axle_file(s)
        for s in args.designs
    }
    if len(set(axle.values())) > 1:
        a = next(s for s, v in axle.items() if v)
        c = next(s for s, v in axle.items() if not v)
        raise ModelError(f"compare designs of one kind: {a} is an axle, {c} a corner")
    return next(iter(axle.values()))


def _event(args: argparse.Namespace, files: dict[str, dict], axle: bool) -> str:
    """``--event``, else the kind (axles: the event) of the result files when they agree,
    else a sweep (axles: parallel travel); an event of the other kind of design refused."""
    from macpherson.output.result_panels import result_kind

    valid, default = (AXLE_EVENTS, "parallel") if axle else (EVENTS, "sweep")
    if args.event is not None:
        if args.event not in valid:
            what = "axles" if axle else "corners (suspensions)"
            raise ModelError(
                f"--event {args.event}: {what} take --event {', '.join(valid)}"
                + (" (parallel is the axle's wheel-travel sweep)" if axle else "")
            )
        return args.event
    if axle:
        kinds = {d.get("event") for d in files.values()}
    else:
        kinds = {result_kind(d, path=s) for s, d in files.items()}
    return kinds.pop() if len(kinds) == 1 and kinds <= set(valid) else default


def _check_loads(args: argparse.Namespace, event: str, axle: bool, computed: bool) -> None:
    """The load options: exactly one, with a level other than 0, with the axles' load event
    when an axle file is analysed (``computed``); none with another event
    (:class:`ModelError`)."""
    given = [flag for flag, _, _, _ in given_loads(args)]
    if event != "load" or not axle:
        refuse_load_options(args, event, axle=axle)
        return
    if not computed:
        return
    if len(given) != 1:
        raise ModelError(
            "--event load needs exactly one of --lateral, --longitudinal, --aligning, "
            f"--vertical (got {len(given)})"
        )
    if not any(v != 0.0 for v in getattr(args, given[0][2:])):
        raise ModelError(
            f"{given[0]}: no load level other than 0 (the load cases of the comparison "
            f"table), e.g. {given[0]}=0:2:1"
        )


def _analyse_axle(source: str, event: str, args: argparse.Namespace) -> dict:
    """The result dictionary of one axle file's event."""
    opts = argparse.Namespace(**{**vars(args), "event": event, "rack": args.rack * 1e3})
    _, _, ev = run_axle_event(opts, source)
    print_warnings("compare", [f"{source}: {w}" for w in ev.warnings])
    return ev.to_dict()


def _analyse(source: str, event: str, args: argparse.Namespace) -> dict:
    """The result dictionary of one suspension: its sweep or steering sweep."""
    from macpherson.description.load import is_table, load_suspension
    from macpherson.model.model import build_model

    susp = load_suspension(
        source,
        template=args.template if is_table(source) else None,
        warn=lambda w: print_warnings("compare", [f"{source}: {w}"]),
    )
    sm = build_model(susp.spec, mode="kinematic" if args.kinematic else "compliant")
    if event == "sweep":
        from macpherson.solve.sweep import sweep

        res = sweep(sm, args.travel)
        print_warnings("compare", [f"{source}: {w}" for w in res.warnings])
        return res.to_dict()
    from macpherson.events.steering import steering_sweep

    return steering_sweep(sm, args.rack, travel=args.at * 1e-3).to_dict()


def _cmd_compare(args: argparse.Namespace) -> int:
    from macpherson.output.compare import (
        compare_results,
        comparison_table,
        design_names,
        write_comparison,
    )
    from macpherson.output.result_panels import read_result

    if len(args.designs) < 2:
        raise ModelError(
            f"compare needs at least two designs, got {len(args.designs)} ({args.designs[0]})"
        )
    files = {s: read_result(s) for s in args.designs if _is_json(s)}  # bad files: first
    axle = _axles(args, files)
    event = _event(args, files, axle)
    if event == "steer" and 0.0 not in {round(float(r) * 1e3, 9) for r in args.rack}:
        raise ModelError(
            "--rack must include 0 (the design position of the comparison table), e.g. "
            "--rack=-40:40:5"
        )
    _check_loads(args, event, axle, computed=len(files) < len(args.designs))
    names = design_names(args.designs)
    results = {}
    for name, source in zip(names, args.designs, strict=True):
        if source in files:
            results[name] = files[source]
        else:
            results[name] = (_analyse_axle if axle else _analyse)(source, event, args)
    sources = dict(zip(names, args.designs, strict=True))
    comparison = compare_results(results, only=args.only, sources=sources)
    found = next(iter(results.values())).get("event") if axle else comparison.kind
    if found != event:
        raise ModelError(
            f"--event {event}: the result files are {found} results; give "
            f"--event {found} or files of the event"
        )
    mode = "kinematic" if args.kinematic else "compliant"
    if axle and event == "load":
        load = next(iter(results.values())).get("load", "?")
        held = "" if files else f", wheels held at {args.at:+g} mm travel"
        note = f"Axle load event: {load} load on both wheels{held}, {mode} mode" + (
            ", no bar" if args.no_arb else ""
        )
    elif axle:
        note = f"Axle {event} event, {mode} mode" + (", no bar" if args.no_arb else "")
    elif event == "sweep":
        t = args.travel * 1e3
        note = f"Wheel-travel sweep {t[0]:+g} to {t[-1]:+g} mm ({t.size} positions), {mode} mode"
    else:
        r = args.rack * 1e3
        note = f"Steering sweep, rack {r[0]:+g} to {r[-1]:+g} mm at {args.at:+g} mm travel, {mode}"
    note += " (result files: as written)." if files else "."
    written = write_comparison(comparison, args.out, note=note)
    head, rows = comparison_table(comparison)
    print(f"# {len(names)} designs, {comparison.kind}; differences to {names[0]}")
    print_table(head[:-1], [row[:-1] for row in rows])
    print(f"# wrote {args.out} ({len(written)} files)")
    return 0
