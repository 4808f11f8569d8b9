"""``macpherson batch``: the reliability of many design variants, one summary table.

``macpherson batch FOLDER`` runs every ``*.urdf`` of the folder (each with its
``<stem>.tolerances.toml``); ``macpherson batch TABLE.csv [--base URDF]`` runs the variants of a
table of hardpoint overrides (:mod:`macpherson.analysis.batch`,
:mod:`macpherson.analysis.variants`). Prints the table and writes it as
CSV.
Exit status 0 when every variant ran, 3 when some failed (their error is in the table's
``error`` column), 2 on bad input.
"""

from __future__ import annotations

import argparse
import time

from macpherson.analysis.batch import BatchOptions, format_batch_table, run_batch, write_batch_csv
from macpherson.analysis.variants import MAX_MOVE
from macpherson.cli.args import (
    add_output,
    add_quiet_arg,
    add_seed_arg,
    add_target_arg,
    add_template_arg,
    add_tolerance_arg,
    add_travel_args,
    add_workers_args,
    positive_float,
    positive_int,
    print_warnings,
)
from macpherson.output.paper import TARGET

__all__ = ["add_batch_parser", "SOME_FAILED"]

#: Exit status when some variants failed (each one's error is in the table's error column).
SOME_FAILED = 3


def add_batch_parser(sub) -> argparse.ArgumentParser:
    """Add the ``batch`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser(
        "batch",
        help="reliability of many design variants (folder of URDF or CSV of overrides)",
    )
    p.add_argument(
        "source",
        help="folder of URDF files (each with <stem>.tolerances.toml) or a CSV table of "
        "overrides: variant,<joint or closure>.<x|y|z> [mm],...; a bundled table by name "
        "(macpherson.variants.csv)",
    )
    p.add_argument(
        "--base",
        metavar="SUSPENSION",
        default=None,
        help="base suspension of a CSV table: a URDF, a hardpoint table (*.toml) or a bundled "
        "name (default: the bundled MacPherson strut)",
    )
    add_template_arg(p)
    add_tolerance_arg(
        p, help="tolerance file of the base (default: <URDF stem>.tolerances.toml beside it)"
    )
    add_travel_args(p)
    add_output(
        p,
        "--out",
        default="batch.csv",
        help="summary table (CSV; default batch.csv)",
    )
    p.add_argument(
        "--nonlinear",
        action="store_true",
        help="also Monte Carlo on the full nonlinear model at each variant's MVFO minima",
    )
    p.add_argument(
        "--samples",
        type=positive_int,
        default=2000,
        metavar="N",
        help="nonlinear Monte Carlo samples per variant (with --nonlinear; default 2000)",
    )
    p.add_argument(
        "--chunk",
        type=positive_int,
        default=250,
        metavar="N",
        help="Monte Carlo samples per task (default 250)",
    )
    p.add_argument(
        "--optimize",
        action="store_true",
        help="also the minimum-cost tolerance allocation of each variant (its cost)",
    )
    add_target_arg(p, default=TARGET)
    add_seed_arg(p)
    add_workers_args(p, what="the variants (LocalCluster workers with --dask)")
    p.add_argument(
        "--dask",
        action="store_true",
        help="run on a Dask LocalCluster of --workers workers started for the run",
    )
    p.add_argument(
        "--max-move",
        type=positive_float,
        default=MAX_MOVE * 1e3,
        metavar="MM",
        help="warn (row and stderr) when a CSV hardpoint override moves its point further "
        f"than this from the base (default {MAX_MOVE * 1e3:g} mm: a link-frame value?)",
    )
    add_quiet_arg(p)
    p.set_defaults(func=_cmd_batch)
    return p


def _cmd_batch(args: argparse.Namespace) -> int:
    opts = BatchOptions(
        travel=args.travel,
        mode="kinematic" if args.kinematic else "compliant",
        nonlinear=args.nonlinear,
        mc_samples=args.samples,
        chunk=args.chunk,
        optimize=args.optimize,
        target=TARGET if args.target is None else args.target,
        seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        executor="dask" if args.dask else "auto",
        progress=not args.quiet,
        max_move=args.max_move * 1e-3,
    )
    t0 = time.perf_counter()
    from macpherson.description.load import resolve

    source = resolve(
        args.source, what="variants table", suffixes=(".variants.csv", ".csv"), folders=True
    )
    res = run_batch(
        source, opts, base=args.base, tolerances=args.tolerances, template=args.template
    )
    write_batch_csv(res, args.out)  # files first
    for v in res.variants:
        print_warnings("batch", [f"variant '{v.name}': {w}" for w in v.warnings])
    print(
        f"# {len(res.variants)} variants, {args.travel.size} positions, {opts.mode} mode; "
        "R_min: minimum MVFO reliability over the travel and its position"
    )
    print(format_batch_table(res))
    print(f"# wrote {args.out} ({time.perf_counter() - t0:.1f} s)")
    if res.failed:
        print(f"# {len(res.failed)} variant(s) failed: see the error column")
        return SOME_FAILED
    return 0
