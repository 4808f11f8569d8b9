"""``macpherson compare``: the same analysis of several designs (suspensions or result JSON
files), overlaid: one PNG per characteristic and an offline HTML page with the values at the
design position and their differences to the first design (:mod:`macpherson.output.compare`).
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
from macpherson.cli.tables import print_table
from macpherson.exceptions import ModelError
from macpherson.solve.sweep import travel_grid

__all__ = ["add_compare_parser", "EVENTS"]

#: The analyses ``compare`` runs on a suspension.
EVENTS = ("sweep", "steer")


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
        help="two or more designs: suspensions (URDF, hardpoint table, bundled name) or "
        "result files of sweep/steer --json (*.json)",
    )
    add_template_arg(p)
    add_travel_args(p)
    p.add_argument(
        "--event",
        choices=EVENTS,
        default=None,
        help="the analysis: a wheel-travel sweep (default) or a steering sweep (rack travel); "
        "default with result files: their kind",
    )
    p.add_argument(
        "--rack",
        type=travel_arg,
        default=travel_grid("-40:40:5"),
        metavar="FROM:TO:STEP",
        help="rack travel [mm] of --event steer (default -40:40:5; must include 0)",
    )
    p.add_argument(
        "--at",
        type=finite_float,
        default=0.0,
        metavar="MM",
        help="wheel travel at which --event steer holds the wheel-centre height [mm]",
    )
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


def _event(args: argparse.Namespace, files: dict[str, dict]) -> str:
    """``--event``, else the kind of the result files when they agree, else a sweep."""
    from macpherson.output.result_panels import result_kind

    if args.event is not None:
        return args.event
    kinds = {result_kind(d, path=s) for s, d in files.items()}
    return kinds.pop() if len(kinds) == 1 and kinds <= set(EVENTS) else "sweep"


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
    event = _event(args, files)
    if event == "steer" and 0.0 not in {round(float(r) * 1e3, 9) for r in args.rack}:
        raise ModelError(
            "--rack must include 0 (the design position of the comparison table), e.g. "
            "--rack=-40:40:5"
        )
    names = design_names(args.designs)
    results = {}
    for name, source in zip(names, args.designs, strict=True):
        results[name] = files[source] if source in files else _analyse(source, event, args)
    sources = dict(zip(names, args.designs, strict=True))
    comparison = compare_results(results, only=args.only, sources=sources)
    if comparison.kind != event:
        raise ModelError(
            f"--event {event}: the result files are {comparison.kind} results; give "
            f"--event {comparison.kind} or files of the event"
        )
    mode = "kinematic" if args.kinematic else "compliant"
    if event == "sweep":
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
