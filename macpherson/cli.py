"""Command line: ``macpherson <command> [URDF] [options]``.

Commands print tables in engineering units (mm, deg, N, N/mm) and write JSON/CSV on request.
Errors of the package are printed as one line naming the file/element/position and exit with
status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from reliability import ReliabilityError

from . import __version__
from .characteristics import CHARACTERISTICS
from .exceptions import ModelError, SuspensionError, ToleranceFileError
from .format import load_spec
from .io import write_csv, write_json
from .model import build_model
from .resources import bundled
from .sweep import SweepResult, sweep, travel_grid

__all__ = ["main", "build_parser"]

_SWEEP_COLUMNS = (
    "toe",
    "camber",
    "caster",
    "kpi",
    "scrub_radius",
    "trail",
    "wheel_centre_dx",
    "wheel_centre_dy",
    "spring_force",
    "wheel_load",
    "wheel_rate",
    "roll_centre_height",
    "roll_camber",
)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"'{text}' must be a positive integer")
    return v


def _travel(text: str) -> np.ndarray:
    try:
        return travel_grid(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "urdf",
        nargs="?",
        default=None,
        help="suspension URDF (default: the bundled MacPherson strut)",
    )
    p.add_argument(
        "--travel",
        type=_travel,
        default=travel_grid("-80:90:1"),
        metavar="FROM:TO:STEP",
        help="wheel travel in mm, e.g. --travel=-80:90:1 (default)",
    )
    p.add_argument(
        "--kinematic", action="store_true", help="kinematic mode: bushings replaced by ideal joints"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="macpherson",
        description="Reliability-based tolerance design of suspensions (elasto-kinematics on "
        "Pinocchio). Units: mm, deg, N, N/mm at this interface.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("sweep", help="wheel-travel sweep: K&C characteristics table")
    _add_model_args(p)
    p.add_argument("--json", metavar="FILE", help="write the sweep as JSON (docs/cli.md)")
    p.add_argument(
        "--vehicle",
        metavar="FILE",
        default=None,
        help="vehicle parameters (TOML) for anti-dive/lift/squat and ride rate",
    )
    p.add_argument("--csv", metavar="FILE", help="write the sweep as CSV")
    p.add_argument(
        "--every",
        type=int,
        default=None,
        metavar="N",
        help="print every N-th position (default: all up to 25 positions, else "
        "every 10th; files get all)",
    )
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("sensitivity", help="exact design sensitivities and tolerance ranking")
    _add_model_args(p)
    _add_tolerance_arg(p)
    p.add_argument("--json", metavar="FILE", help="write sensitivities as JSON (docs/cli.md)")
    p.add_argument(
        "--top",
        type=int,
        default=8,
        metavar="N",
        help="variables listed per characteristic (default 8)",
    )
    p.set_defaults(func=_cmd_sensitivity)

    p = sub.add_parser(
        "study",
        help="the whole study: sweeps, sensitivities, reliability, tolerance optimization, report",
    )
    _add_model_args(p)
    _add_tolerance_arg(p)
    p.add_argument("--out", default="study", metavar="DIR", help="report folder (default: study/)")
    p.add_argument(
        "--samples",
        type=int,
        default=2000,
        metavar="N",
        help="nonlinear Monte Carlo samples per checked position (default 2000)",
    )
    p.add_argument(
        "--whole-samples",
        type=int,
        default=200,
        metavar="N",
        help="nonlinear whole-travel Monte Carlo sweeps (default 200; 0 skips)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: all)")
    p.add_argument(
        "--target", type=float, default=None, help="target reliability (default 0.997, the paper's)"
    )
    p.add_argument("--no-viewer", action="store_true", help="skip the 3-D viewer file")
    p.add_argument(
        "--vehicle",
        metavar="FILE",
        default=None,
        help="vehicle parameters for the K&C summary (default: <URDF stem>"
        ".vehicle.toml beside the URDF, else generic values)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run the Monte Carlo checks on a Dask cluster (tcp://HOST:PORT)",
    )
    p.set_defaults(func=_cmd_study)

    # these modules import this one: keep the imports lazy
    from .batch_cli import add_batch_parser
    from .events_cli import add_events_parser
    from .reliability_cli import add_reliability_parser
    from .viewer_cli import add_view_parser

    add_reliability_parser(sub)
    add_events_parser(sub)
    add_view_parser(sub)
    add_batch_parser(sub)
    __import__("macpherson.description_cli", fromlist=["_"]).add_description_parsers(sub)
    return parser


def _add_tolerance_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tolerances",
        metavar="FILE",
        default=None,
        help="tolerance file (TOML; default: <URDF stem>.tolerances.toml beside the "
        "URDF, or the bundled strut's)",
    )


def _tolerance_path(args: argparse.Namespace):
    from pathlib import Path

    if args.tolerances:
        return Path(args.tolerances)
    urdf = Path(args.urdf) if args.urdf else bundled("macpherson.urdf")
    guess = urdf.with_name(urdf.stem + ".tolerances.toml")
    if not guess.is_file():
        raise ToleranceFileError(
            "no --tolerances given and no tolerance file beside the URDF", path=str(guess)
        )
    return guess


def _load_sensitivity_model(args: argparse.Namespace):
    from .sensitivity import build_sensitivity_model
    from .tolerances import load_tolerances

    spec = load_spec(args.urdf or bundled("macpherson.urdf"))
    tol = load_tolerances(_tolerance_path(args), spec)
    mode = "kinematic" if args.kinematic else "compliant"
    return build_sensitivity_model(spec, tol, mode=mode), tol


def _load_model(args: argparse.Namespace, **kw):
    path = args.urdf or bundled("macpherson.urdf")
    spec = load_spec(path)
    return build_model(spec, mode="kinematic" if args.kinematic else "compliant", **kw)


def _key(name: str) -> str:
    return CHARACTERISTICS[name].key


def print_sweep_table(res: SweepResult, every: int = 1, file=None) -> None:
    file = sys.stdout if file is None else file
    heads = ["travel"] + [n for n in _SWEEP_COLUMNS]
    units = ["mm"] + [CHARACTERISTICS[n].unit for n in _SWEEP_COLUMNS]
    widths = [max(len(h), len(u) + 2, 8) for h, u in zip(heads, units, strict=True)]
    print(" ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True)), file=file)
    print(" ".join(f"[{u}]".rjust(w) for u, w in zip(units, widths, strict=True)), file=file)
    idx = list(range(0, res.travel.size, max(every, 1)))
    if idx[-1] != res.travel.size - 1:
        idx.append(res.travel.size - 1)
    for i in idx:
        vals = [res.travel[i] * 1e3] + [
            res.values[n][i] * CHARACTERISTICS[n].factor for n in _SWEEP_COLUMNS
        ]
        print(" ".join(f"{v:{w}.3f}" for v, w in zip(vals, widths, strict=True)), file=file)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .events import load_vehicle

    sm = _load_model(args)
    vehicle = load_vehicle(args.vehicle) if args.vehicle else None
    res = sweep(sm, args.travel, vehicle=vehicle)
    print(f"# {sm.spec.name} ({sm.spec.path}), {res.mode} mode, {res.travel.size} positions")
    print(
        "# axes: x rearward, y outboard, z up; toe-in, camber top-out, caster top-rearward, "
        "KPI top-inboard positive"
    )
    every = args.every or (1 if res.travel.size <= 25 else 10)
    print_sweep_table(res, every)
    d = res.design
    print(
        f"# design: toe {np.degrees(d['toe']):.4f} deg, camber {np.degrees(d['camber']):.4f} "
        f"deg, caster {np.degrees(d['caster']):.4f} deg, KPI {np.degrees(d['kpi']):.4f} deg, "
        f"wheel load {d['wheel_load']:.1f} N, wheel rate {d['wheel_rate'] * 1e-3:.3f} N/mm"
    )
    if args.json:
        write_json(args.json, res.to_dict())
        print(f"# wrote {args.json}")
    if args.csv:
        names = [n for n in CHARACTERISTICS if n in res.values]
        rows = (
            [float(res.travel[i] * 1e3)]
            + [float(res.values[n][i] * CHARACTERISTICS[n].factor) for n in names]
            for i in range(res.travel.size)
        )
        write_csv(args.csv, ["travel_mm"] + [_key(n) for n in names], rows)
        print(f"# wrote {args.csv}")
    return 0


#: Characteristics reported by ``macpherson sensitivity``.
SENSITIVITY_REPORT = ("toe", "camber", "caster", "kpi", "wheel_load")


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    from .sensitivity import sensitivity_sweep

    sm, tol = _load_sensitivity_model(args)
    res = sensitivity_sweep(sm, tol, args.travel)
    print(
        f"# {sm.spec.name}: {len(tol.variables)} design variables ({len(tol.components)} "
        f"random components) from {tol.path}; {res.sweep.mode} mode; sigma = T/"
        f"{tol.sigma_rule:g}"
    )
    travel_mm = res.travel * 1e3
    for name in SENSITIVITY_REPORT:
        ch = CHARACTERISTICS[name]
        contrib = res.contributions(name)
        total = contrib.sum(axis=1)
        i = int(np.argmax(total))
        grad = res.variable_gradient(name)[i]
        std = np.sqrt(total[i]) * ch.factor
        print(
            f"\n{name}: worst position {travel_mm[i]:+.1f} mm, value "
            f"{res.sweep.values[name][i] * ch.factor:.4f} {ch.unit}, first-order std "
            f"{std:.4g} {ch.unit}"
        )
        print(f"  {'rank':>4} {'variable':<26} {'tolerance':>16} {'sensitivity':>22} {'share':>7}")
        order = np.argsort(-contrib[i])
        for rank, k in enumerate(order[: args.top], 1):
            v = tol.variables[k]
            share = contrib[i, k] / total[i] if total[i] > 0 else 0.0
            sens = f"{grad[k]:+.4g} {ch.unit}/{v.unit}"
            print(
                f"  {rank:>4} {v.name:<26} {v.tolerance:>9.4g} {v.unit:<6} {sens:>22} {share:>6.1%}"
            )
    if args.json:
        out: dict = {
            "mode": res.sweep.mode,
            "travel_mm": travel_mm.tolist(),
            "variables": tol.names,
            "variable_units": [v.unit for v in tol.variables],
            "components": [c.name for c in tol.components],
        }
        for name in SENSITIVITY_REPORT:
            ch = CHARACTERISTICS[name]
            unit = ch.unit.replace("/", "_per_")
            out[f"{name}_{unit}"] = (res.sweep.values[name] * ch.factor).tolist()
            out[f"d_{name}"] = res.variable_gradient(name).tolist()
            out[f"d_{name}_components"] = res.gradient_file_units(name).tolist()
            out[f"std_{name}_{unit}"] = (res.std(name) * ch.factor).tolist()
        write_json(args.json, out)
        print(f"\n# wrote {args.json}")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    import time

    from .report import table4, table5, write_report
    from .study import StudyOptions, run_study

    if args.kinematic:
        raise ModelError("the study runs both modes itself; drop --kinematic")
    for key in ("samples", "whole_samples"):
        if getattr(args, key) < 0 or (key == "samples" and args.samples == 0):
            raise ModelError(f"--{key.replace('_', '-')} = {getattr(args, key)} is not allowed")
    if args.target is not None and not 0.5 < args.target < 1.0:
        raise ModelError(f"--target = {args.target} must be between 0.5 and 1")
    urdf = args.urdf or bundled("macpherson.urdf")
    tol_path = _tolerance_path(args)
    opts = StudyOptions(
        travel=args.travel,
        mc_samples=args.samples,
        whole_samples=args.whole_samples,
        seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        **({} if args.target is None else {"target": args.target}),
    )
    t0 = time.perf_counter()
    res = run_study(urdf, tol_path, opts, vehicle=args.vehicle)
    if not args.quiet:
        print(f"[7/7] writing the report to {args.out}/")
    write_report(res, args.out, viewer=not args.no_viewer)
    from .report import t4_head, t5_head

    beside = " (ours beside the paper's)" if res.tolerances.paper_reference else ""
    print(f"\nTable 4: cost and minimum reliability{beside}:")
    print_table(t4_head(res), table4(res))
    print(f"\nTable 5: tolerances{beside}:")
    print_table(t5_head(res), table5(res))
    print(f"\n# report: {args.out}/report.html ({time.perf_counter() - t0:.1f} s)")
    return 0


def print_table(head: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (SuspensionError, ReliabilityError) as exc:
        print(f"macpherson {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"macpherson {args.command}: error: {exc}", file=sys.stderr)
        return 2
