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

from . import __version__
from .characteristics import CHARACTERISTICS
from .exceptions import SuspensionError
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
)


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
    return parser


def _load_model(args: argparse.Namespace, **kw):
    path = args.urdf or bundled("macpherson.urdf")
    spec = load_spec(path)
    return build_model(spec, mode="kinematic" if args.kinematic else "compliant", **kw)


def _key(name: str) -> str:
    return f"{name}_{CHARACTERISTICS[name].unit.replace('/', '_per_')}"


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
    sm = _load_model(args)
    res = sweep(sm, args.travel)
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
        names = list(CHARACTERISTICS)
        rows = (
            [float(res.travel[i] * 1e3)]
            + [float(res.values[n][i] * CHARACTERISTICS[n].factor) for n in names]
            for i in range(res.travel.size)
        )
        write_csv(args.csv, ["travel_mm"] + [_key(n) for n in names], rows)
        print(f"# wrote {args.csv}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SuspensionError as exc:
        print(f"macpherson {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"macpherson {args.command}: error: {exc}", file=sys.stderr)
        return 2
