"""``macpherson sweep``: a wheel-travel sweep, printed as a K&C characteristics table.

Files (``--json``, ``--csv``) hold every characteristic at every position; the terminal table
shows the main ones, every ``--every``-th position.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from macpherson.characteristics.registry import CHARACTERISTICS, column_key, names
from macpherson.cli.args import (
    add_model_args,
    add_output,
    add_vehicle_arg,
    load_model,
    positive_int,
    print_warnings,
)
from macpherson.output.io import write_csv, write_json
from macpherson.solve.sweep import SweepResult, sweep

__all__ = ["add_sweep_parser", "print_sweep_table", "SWEEP_COLUMNS"]

#: Characteristics in the terminal table, in that order (the registry's "table" view).
SWEEP_COLUMNS = names(view="table")


def add_sweep_parser(sub) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("sweep", help="wheel-travel sweep: K&C characteristics table")
    add_model_args(p)
    add_output(p, "--json", help="write the sweep as JSON (units in the keys)")
    add_vehicle_arg(p, help="vehicle parameters (TOML) for anti-dive/lift/squat and ride rate")
    add_output(p, "--csv", help="write the sweep as CSV")
    p.add_argument(
        "--every",
        type=positive_int,
        default=None,
        metavar="N",
        help="print every N-th position (default: all up to 25 positions, else "
        "every 10th; files get all)",
    )
    p.set_defaults(func=_cmd_sweep)
    return p


def print_sweep_table(res: SweepResult, *, every: int = 1, file=None) -> None:
    """Print the :data:`SWEEP_COLUMNS` of a sweep in engineering units, every ``every``-th
    position and always the last one."""
    file = sys.stdout if file is None else file
    cols = [n for n in SWEEP_COLUMNS if n in res.values]  # no steer axis: none of its own
    heads = ["travel"] + cols
    units = ["mm"] + [CHARACTERISTICS[n].unit for n in cols]
    widths = [max(len(h), len(u) + 2, 8) for h, u in zip(heads, units, strict=True)]
    print(" ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True)), file=file)
    print(" ".join(f"[{u}]".rjust(w) for u, w in zip(units, widths, strict=True)), file=file)
    idx = list(range(0, res.travel.size, max(every, 1)))
    if idx[-1] != res.travel.size - 1:
        idx.append(res.travel.size - 1)
    for i in idx:
        vals = [res.travel[i] * 1e3] + [res.values[n][i] * CHARACTERISTICS[n].factor for n in cols]
        print(" ".join(f"{v:{w}.3f}" for v, w in zip(vals, widths, strict=True)), file=file)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from macpherson.description.vehicle import load_vehicle

    sm = load_model(args)
    vehicle = load_vehicle(args.vehicle) if args.vehicle else None
    res = sweep(sm, args.travel, vehicle=vehicle)
    print_warnings("sweep", res.warnings)
    wrote = []  # files first: a reader that stops early (| head) must not cost them
    if args.json is not None:
        wrote.append(write_json(args.json, res.to_dict()))
    if args.csv is not None:
        names = [n for n in CHARACTERISTICS if n in res.values]
        rows = (
            [float(res.travel[i] * 1e3)]
            + [float(res.values[n][i] * CHARACTERISTICS[n].factor) for n in names]
            for i in range(res.travel.size)
        )
        keys = [column_key(n) for n in names]
        wrote.append(write_csv(args.csv, ["travel_mm"] + keys, rows))
    print(f"# {sm.spec.name} ({sm.spec.path}), {res.mode} mode, {res.travel.size} positions")
    print(
        "# axes: x rearward, y outboard, z up; toe-in, camber top-out, caster top-rearward, "
        "KPI top-inboard positive"
    )
    every = args.every or (1 if res.travel.size <= 25 else 10)
    print_sweep_table(res, every=every)
    d = res.design
    shown = [("toe", "toe"), ("camber", "camber"), ("caster", "caster"), ("kpi", "KPI")]
    angles = ", ".join(f"{t} {np.degrees(d[n]):.4f} deg" for n, t in shown if n in d)
    print(
        f"# design: {angles}, wheel load {d['wheel_load']:.1f} N, wheel rate "
        f"{d['wheel_rate'] * 1e-3:.3f} N/mm"
    )
    for path in wrote:
        print(f"# wrote {path}")
    return 0
