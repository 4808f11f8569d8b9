"""``macpherson study``: the whole study (sweeps, sensitivities, reliability, tolerance
optimization) and its report folder; prints the paper's Tables 4 and 5 beside ours."""

from __future__ import annotations

import argparse
import time

from macpherson.cli.args import (
    add_design_args,
    add_model_args,
    add_output,
    add_quiet_arg,
    add_seed_arg,
    add_strict_arg,
    add_target_arg,
    add_tolerance_arg,
    add_vehicle_arg,
    add_workers_args,
    load_suspension_args,
    non_negative_int,
    positive_int,
    print_warnings,
    sampling_from_args,
)
from macpherson.cli.axle_options import add_axle_reliability_args, refuse_axle_options
from macpherson.cli.tables import print_table
from macpherson.exceptions import ModelError
from macpherson.output.paper import TARGET

__all__ = ["add_study_parser"]


def add_study_parser(sub) -> argparse.ArgumentParser:
    """Add the ``study`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser(
        "study",
        help="the whole study: sweeps, sensitivities, reliability, tolerance optimization, report",
    )
    add_model_args(p)
    add_tolerance_arg(p)
    add_output(
        p,
        "--out",
        kind="report",
        default="study",
        help="report folder, replaced whole (default: study/)",
    )
    p.add_argument(
        "--samples",
        type=positive_int,
        default=2000,
        metavar="N",
        help="nonlinear Monte Carlo samples per checked position (default 2000)",
    )
    p.add_argument(
        "--whole-samples",
        type=non_negative_int,
        default=200,
        metavar="N",
        help="nonlinear whole-travel Monte Carlo sweeps (default 200; 0 skips)",
    )
    p.add_argument(
        "--sobol-samples",
        type=non_negative_int,
        default=0,
        metavar="N",
        help="base samples of the Sobol indices at each characteristic's worst position "
        "((variables + 2) x N solves per position; default 0: none)",
    )
    add_seed_arg(p)
    add_design_args(p)
    add_workers_args(p, what="the Monte Carlo checks")
    add_target_arg(p, default=TARGET)
    p.add_argument("--no-viewer", action="store_true", help="skip the 3-D viewer file")
    add_vehicle_arg(
        p,
        help="vehicle parameters for the K&C summary (default: <stem>.vehicle.toml "
        "beside the suspension file, else generic values)",
    )
    add_axle_reliability_args(p)
    add_quiet_arg(p)
    add_strict_arg(p)
    p.set_defaults(func=_cmd_study)
    return p


def _axle_inputs(args: argparse.Namespace):
    """With ``--axle``: the axle and both sides' tolerances (the axle file's tolerance file),
    read and checked (``[axle_limits]`` required); without it, the axle options refused."""
    if args.axle is None:
        refuse_axle_options(args)
        return None
    from macpherson.axle.description import load_axle
    from macpherson.axle.tolerances import load_axle_tolerances

    spec = load_axle(args.axle or None)
    atol = load_axle_tolerances(spec, side_correlation=args.side_correlation)
    atol.require_axle_limits()
    return spec, atol


def _cmd_study(args: argparse.Namespace) -> int:
    from macpherson.analysis.study import StudyOptions, run_study
    from macpherson.output.report import write_report
    from macpherson.output.tables import t4_head, t5_head, table4, table5, table_title

    if args.kinematic:
        raise ModelError("the study runs both modes itself; drop --kinematic")
    axle = _axle_inputs(args)  # checked before the long run
    susp = load_suspension_args(args)
    opts = StudyOptions(
        travel=args.travel,
        mc_samples=args.samples,
        whole_samples=args.whole_samples,
        sobol_samples=args.sobol_samples,
        mc_design=args.design,
        mc_replicates=args.replicates,
        seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        strict=args.strict,
        **({} if args.target is None else {"target": args.target}),
    )
    sampling_from_args(args, n_samples=args.samples, seed=args.seed)  # a bad design: now
    t0 = time.perf_counter()
    res = run_study(susp, args.tolerances, options=opts, vehicle=args.vehicle)
    for mode, sw in res.sweeps.items():
        print_warnings("study", [f"{mode} sweep: {w}" for w in sw.warnings])
    axle_study = None
    if axle is not None:
        from macpherson.axle.study import run_axle_study

        if not args.quiet:
            print("[axle] the axle specifications over travel and roll, both modes")
        axle_study = run_axle_study(*axle, args.travel, roll=args.roll, bar=not args.no_arb)
    if not args.quiet:
        print(f"[7/7] writing the report to {args.out}/")
    write_report(res, args.out, viewer=not args.no_viewer, axle=axle_study)
    beside = " (ours beside the paper's)" if res.tolerances.paper_reference else ""
    print(f"\n{table_title(res, 4)}{beside}:")
    print_table(t4_head(res), table4(res))
    print(f"\n{table_title(res, 5)}{beside}:")
    print_table(t5_head(res), table5(res))
    if axle_study is not None:
        from macpherson.axle.study import axle_table
        from macpherson.output.axle_report import AXLE_TITLE

        print(f"\n{AXLE_TITLE}:")
        print_table(*axle_table(axle_study))
    print(f"\n# report: {args.out}/report.html ({time.perf_counter() - t0:.1f} s)")
    return 0
