"""Command line: ``macpherson <command> [SUSPENSION] [options]`` (a URDF, hardpoint table or
bundled name: :mod:`macpherson.description.load`).

Commands print tables in engineering units (mm, deg, N, N/mm) and write JSON/CSV on request.
Every output path of a command is checked before any computation (:func:`check_outputs`), and
files are written before the tables are printed. Exit status (docs/cli.md, "Exit status and
errors"): 0 done; 2 bad input (one line naming the file, element, value and valid range); 130
interrupted (one line); 141 standard output closed early (files written, rest of the table
dropped); 3 some batch variants failed; 1 an internal error (a bug: the traceback is printed).
"""

from __future__ import annotations

import argparse
import io
import math
import os
import sys
import traceback
from collections.abc import Sequence

import numpy as np

from macpherson import __version__
from macpherson.characteristics.features import CHARACTERISTICS
from macpherson.exceptions import ModelError, OutputPathError, SuspensionError
from macpherson.model.model import build_model
from macpherson.output.io import check_output_dir, check_output_path, write_csv, write_json
from macpherson.solve.sweep import SweepResult, sweep, travel_grid
from reliability import ReliabilityError

__all__ = [
    "main",
    "build_parser",
    "run",
    "check_outputs",
    "add_output",
    "positive_int",
    "non_negative_int",
    "seed",
    "finite_float",
    "add_suspension_arg",
    "load_suspension_args",
    "per",
    "join_negative_values",
]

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


def _integer(text: str, minimum: int, what: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer ({what})") from None
    if v < minimum:
        raise argparse.ArgumentTypeError(f"'{text}' must be {what}")
    return v


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (counts: samples, workers, rows, steps)."""
    return _integer(text, 1, "a positive integer, >= 1")


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0 (a count where 0 means "none")."""
    return _integer(text, 0, "a non-negative integer, >= 0")


def seed(text: str) -> int:
    """argparse type: a random seed, an integer >= 0 (``numpy.random.SeedSequence``)."""
    return _integer(text, 0, "a seed: an integer >= 0")


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return v


#: Arguments that name input files (an output naming one of them is refused).
INPUT_ARGS = ("urdf", "tolerances", "vehicle", "base", "source")

#: Kinds of output argument -> what :func:`check_outputs` checks.
OUTPUT_KINDS = ("file", "dir", "report")


def add_output(p: argparse.ArgumentParser, *flags: str, kind: str = "file", **kw) -> None:
    """Add an output-path option to ``p`` and register it, so that :func:`check_outputs`
    checks it before the command runs. Every option that names a file or folder the command
    writes must be added through this function.

    Args:
        p: The subcommand's parser.
        *flags: The option and its aliases, e.g. ``"--json"`` or ``"-o", "--output"``.
        kind: ``"file"`` (a file replaced atomically), ``"dir"`` (a folder) or ``"report"``
            (a study report folder, replaced whole:
            :func:`macpherson.output.report.check_report_dir`).
        **kw: Passed to ``add_argument`` (``metavar`` defaults to ``FILE``/``DIR``).
    """
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"output kind '{kind}' is not one of {OUTPUT_KINDS}")
    kw.setdefault("metavar", "FILE" if kind == "file" else "DIR")
    action = p.add_argument(*flags, **kw)
    outputs = tuple(p.get_default("output_args") or ())
    p.set_defaults(output_args=outputs + ((action.dest, flags[-1], kind),))


def check_outputs(args: argparse.Namespace) -> None:
    """Check every output path of the command in ``args`` (registered by :func:`add_output`),
    without touching anything: run before any computation.

    Raises:
        OutputPathError: a path is refused (naming the option and the reason), two options
            name the same file, or an output is an input file of the command.
    """
    seen: dict[str, str] = {}
    for name in INPUT_ARGS:  # an output must not overwrite an input
        value = getattr(args, name, None)
        if isinstance(value, str) and value and os.path.isfile(value):
            seen[os.path.normcase(os.path.realpath(value))] = f"the input {value}"
    for dest, flag, kind in getattr(args, "output_args", None) or ():
        value = getattr(args, dest, None)
        if value is None:
            continue
        try:
            if kind == "file":
                target = check_output_path(value)
            elif kind == "dir":
                target = check_output_dir(value)
            else:
                from macpherson.output.report import check_report_dir

                target = check_report_dir(value)
        except OutputPathError as exc:
            raise OutputPathError(exc.reason, path=exc.path, option=flag) from None
        key = os.path.normcase(str(target))
        if key in seen:
            raise OutputPathError(
                f"is also {seen[key]}: give each output its own file",
                path=str(value),
                option=flag,
            )
        seen[key] = f"the file of {flag}"


def _travel(text: str) -> np.ndarray:
    try:
        return travel_grid(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: What the positional suspension argument accepts (help text of every analysis command).
SUSPENSION_HELP = (
    "suspension: a URDF, a hardpoint table (*.toml, built with its template), or a bundled "
    "name (macpherson, double_wishbone, five_link); default: the bundled MacPherson strut"
)


def add_suspension_arg(p: argparse.ArgumentParser) -> None:
    """The positional suspension (URDF, hardpoint table or bundled name) and ``--template``."""
    p.add_argument("urdf", nargs="?", default=None, metavar="SUSPENSION", help=SUSPENSION_HELP)
    p.add_argument(
        "--template",
        metavar="NAME",
        default=None,
        help="template of a hardpoint table that names none (macpherson templates)",
    )


def _add_model_args(p: argparse.ArgumentParser) -> None:
    add_suspension_arg(p)
    p.add_argument(
        "--travel",
        type=_travel,
        default=travel_grid("-80:90:1"),
        metavar="FROM:TO:STEP",
        help="wheel travel in mm, e.g. --travel -80:90:1 (default)",
    )
    p.add_argument(
        "--kinematic", action="store_true", help="kinematic mode: bushings replaced by ideal joints"
    )


#: ``macpherson --help``: a self-contained summary (the docs/ folder of the source tree is
#: not installed by pip; every command's own --help lists its options).
EPILOG = """\
getting started (no files needed: bundled suspensions by name):
  macpherson sweep double_wishbone --travel -80:90:10   K&C table of a bundled suspension
  macpherson templates                                  templates and their hardpoints
  macpherson sweep my.hardpoints.toml                   a hardpoint table, built in memory
  macpherson build macpherson my.hardpoints.toml -o my.urdf --tolerances-out my.tolerances.toml
  macpherson import-chrono chrono_strut.json -o my.urdf  a Chrono::Vehicle suspension
  macpherson study macpherson --out study               the whole study and its report
  macpherson batch macpherson.variants.csv              the bundled example design variants

suspension argument: a URDF, a hardpoint table (*.toml; --template NAME if the table
names none) or a bundled name (double_wishbone, five_link, macpherson). Its tolerance
file: --tolerances, else <stem>.tolerances.toml beside it, else the table's [tolerances].
Ranges: FROM:TO:STEP in mm (--travel -80:90:5 or --travel=-80:90:5).

exit status: 0 done; 2 bad input (one line naming file, element, value and valid range);
3 batch: some variants failed (the table's error column says why); 130 interrupted;
141 standard output closed early (files written); 1 an internal error (a bug).

documentation: `macpherson COMMAND --help`; the guides (describe your suspension, hardpoint
tables, tolerance files, conventions, the study's report) are the docs/ folder of the
source distribution."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with the error contract: a bad option or value is one line on stderr
    (``macpherson <command>: error: ...``) and exit status 2, no usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="macpherson",
        description="Reliability-based tolerance design of suspensions (elasto-kinematics on "
        "Pinocchio). Units: mm, deg, N, N/mm at this interface.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("sweep", help="wheel-travel sweep: K&C characteristics table")
    _add_model_args(p)
    add_output(p, "--json", help="write the sweep as JSON (units in the keys)")
    p.add_argument(
        "--vehicle",
        metavar="FILE",
        default=None,
        help="vehicle parameters (TOML) for anti-dive/lift/squat and ride rate",
    )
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

    p = sub.add_parser("sensitivity", help="exact design sensitivities and tolerance ranking")
    _add_model_args(p)
    _add_tolerance_arg(p)
    add_output(p, "--json", help="write sensitivities as JSON (gradients, std)")
    p.add_argument(
        "--top",
        type=positive_int,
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
    p.add_argument("--seed", type=seed, default=0, help="random seed, >= 0 (default 0)")
    p.add_argument(
        "--workers", type=positive_int, default=None, help="local processes (default: all)"
    )
    p.add_argument(
        "--target", type=float, default=None, help="target reliability (default 0.997, the paper's)"
    )
    p.add_argument("--no-viewer", action="store_true", help="skip the 3-D viewer file")
    p.add_argument(
        "--vehicle",
        metavar="FILE",
        default=None,
        help="vehicle parameters for the K&C summary (default: <stem>.vehicle.toml "
        "beside the suspension file, else generic values)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run the Monte Carlo checks on a Dask cluster (tcp://HOST:PORT)",
    )
    from macpherson.cli.reliability import add_strict_arg

    add_strict_arg(p)
    p.set_defaults(func=_cmd_study)

    # these modules import this one: keep the imports lazy
    from macpherson.cli.batch import add_batch_parser
    from macpherson.cli.events import add_events_parser
    from macpherson.cli.reliability import add_reliability_parser
    from macpherson.cli.view import add_view_parser

    add_reliability_parser(sub)
    add_events_parser(sub)
    add_view_parser(sub)
    add_batch_parser(sub)
    __import__("macpherson.cli.describe", fromlist=["_"]).add_description_parsers(sub)
    __import__("macpherson.cli.design", fromlist=["_"]).add_design_parser(sub)
    __import__("macpherson.cli.doe", fromlist=["_"]).add_doe_parser(sub)
    return parser


def _add_tolerance_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tolerances",
        metavar="FILE",
        default=None,
        help="tolerance file (TOML; default: <stem>.tolerances.toml beside the suspension "
        "file, else a hardpoint table's [tolerances] section)",
    )


def load_suspension_args(args: argparse.Namespace):
    """The suspension of the command (``args.urdf``, ``args.template``): a URDF, a hardpoint
    table or a bundled name (:func:`macpherson.description.load.load_suspension`); a table's
    plausibility warnings go to stderr, one line each."""
    from macpherson.description.load import load_suspension

    return load_suspension(
        args.urdf,
        template=getattr(args, "template", None),
        warn=lambda w: print_warnings(args.command, [w]),
    )


def _load_sensitivity_model(args: argparse.Namespace):
    from macpherson.description.load import load_suspension_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    susp = load_suspension_args(args)
    tol = load_suspension_tolerances(susp, args.tolerances)
    mode = "kinematic" if args.kinematic else "compliant"
    return build_sensitivity_model(susp.spec, tol, mode=mode), tol


def _load_model(args: argparse.Namespace, **kw):
    spec = load_suspension_args(args).spec
    return build_model(spec, mode="kinematic" if args.kinematic else "compliant", **kw)


def per(unit: str, denominator: str) -> str:
    """``unit`` per ``denominator``, unambiguous: a compound denominator is parenthesized
    (``deg/(N/mm)``, ``deg/(N mm/deg)``, ``mm/mm``)."""
    if any(c in denominator for c in "/ *"):
        denominator = f"({denominator})"
    return f"{unit}/{denominator}"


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


def print_warnings(command: str, warnings: Sequence[str]) -> None:
    """The physical-check warnings of a sweep, one line each on stderr."""
    for w in warnings:
        print(f"macpherson {command}: warning: {w}", file=sys.stderr)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from macpherson.events.kc import load_vehicle

    sm = _load_model(args)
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
        wrote.append(write_csv(args.csv, ["travel_mm"] + [_key(n) for n in names], rows))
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
    for path in wrote:
        print(f"# wrote {path}")
    return 0


#: Characteristics reported by ``macpherson sensitivity``.
SENSITIVITY_REPORT = ("toe", "camber", "caster", "kpi", "wheel_load")


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    from macpherson.sensitivity.direct import sensitivity_sweep

    sm, tol = _load_sensitivity_model(args)
    res = sensitivity_sweep(sm, tol, args.travel)
    travel_mm = res.travel * 1e3
    if args.json is not None:  # files first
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
    print(
        f"# {sm.spec.name}: {len(tol.variables)} design variables ({len(tol.components)} "
        f"random components) from {tol.path}; {res.sweep.mode} mode; sigma = T/"
        f"{tol.sigma_rule:g}"
    )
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
            sens = f"{grad[k]:+.4g} {per(ch.unit, v.unit)}"
            print(
                f"  {rank:>4} {v.name:<26} {v.tolerance:>9.4g} {v.unit:<6} {sens:>22} {share:>6.1%}"
            )
    if args.json is not None:
        print(f"\n# wrote {args.json}")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    import time

    from macpherson.analysis.study import StudyOptions, run_study
    from macpherson.output.report import table4, table5, write_report

    if args.kinematic:
        raise ModelError("the study runs both modes itself; drop --kinematic")
    if args.target is not None and not 0.5 < args.target < 1.0:
        raise ModelError(f"--target = {args.target} must be between 0.5 and 1")
    susp = load_suspension_args(args)
    opts = StudyOptions(
        travel=args.travel,
        mc_samples=args.samples,
        whole_samples=args.whole_samples,
        sobol_samples=args.sobol_samples,
        seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        strict=args.strict,
        **({} if args.target is None else {"target": args.target}),
    )
    t0 = time.perf_counter()
    res = run_study(susp, args.tolerances, options=opts, vehicle=args.vehicle)
    for mode, sw in res.sweeps.items():
        print_warnings("study", [f"{mode} sweep: {w}" for w in sw.warnings])
    if not args.quiet:
        print(f"[7/7] writing the report to {args.out}/")
    write_report(res, args.out, viewer=not args.no_viewer)
    from macpherson.output.report import t4_head, t5_head, table_title

    beside = " (ours beside the paper's)" if res.tolerances.paper_reference else ""
    print(f"\n{table_title(res, 4)}{beside}:")
    print_table(t4_head(res), table4(res))
    print(f"\n{table_title(res, 5)}{beside}:")
    print_table(t5_head(res), table5(res))
    print(f"\n# report: {args.out}/report.html ({time.perf_counter() - t0:.1f} s)")
    return 0


def print_table(head: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))


class _QuietPipe(io.TextIOBase):
    """Standard output that stops quietly when its reader goes away (``| head``): the first
    ``BrokenPipeError`` points the descriptor at ``/dev/null`` and later output is dropped, so
    the command finishes its work and writes its files."""

    def __init__(self, stream):
        self._stream = stream
        self.broken = False

    def _close_quietly(self) -> None:
        self.broken = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, io.UnsupportedOperation):
            pass

    def write(self, text: str) -> int:
        if not self.broken:
            try:
                self._stream.write(text)
            except BrokenPipeError:
                self._close_quietly()
        return len(text)

    def flush(self) -> None:
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._close_quietly()

    def writable(self) -> bool:
        return True

    def fileno(self) -> int:
        return self._stream.fileno()

    def isatty(self) -> bool:
        return self._stream.isatty()

    @property
    def encoding(self):  # type: ignore[override]
        return getattr(self._stream, "encoding", "utf-8")

    def __getattr__(self, name: str):  # buffer, reconfigure, ...: the real stream's
        return getattr(self._stream, name)


def _error(command: str, message: str) -> None:
    print(f"macpherson {command}: error: {' '.join(str(message).split())}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run the parsed command under the error contract (docs/cli.md, "Exit status and
    errors"): check every output path first, then dispatch.

    Returns:
        0 done; 2 bad input (one line on stderr); 130 interrupted (one line); 141 standard
        output closed by its reader (files written); 1 an internal error (traceback printed).
    """
    command = args.command
    guard = _QuietPipe(sys.stdout)
    saved, sys.stdout = sys.stdout, guard
    try:
        check_outputs(args)
        status = int(args.func(args) or 0)
        guard.flush()
        return 141 if guard.broken and status == 0 else status
    except KeyboardInterrupt:
        print(f"macpherson {command}: interrupted", file=sys.stderr)
        return 130
    except (SuspensionError, ReliabilityError) as exc:
        _error(command, str(exc))
        return 2
    except UnicodeDecodeError as exc:
        _error(command, f"an input file is not UTF-8 text ({exc.reason} at byte {exc.start})")
        return 2
    except OSError as exc:
        if exc.filename is None:  # not about a file the user named
            return _internal(command, exc)
        _error(command, f"{exc.filename}: {exc.strerror or exc}")
        return 2
    except Exception as exc:  # a bug: say so, with the traceback
        return _internal(command, exc)
    finally:
        sys.stdout = saved


def _internal(command: str, exc: BaseException | None) -> int:
    if exc is not None:
        traceback.print_exception(exc)
    print(
        f"macpherson {command}: internal error (a bug: please report it with the traceback above)",
        file=sys.stderr,
    )
    return 1


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option (of the parser and its subcommands) that takes exactly one value."""
    out: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                out |= _value_options(sub)
        elif action.option_strings and action.nargs is None:
            out.update(action.option_strings)
    return out


def join_negative_values(argv: Sequence[str], parser: argparse.ArgumentParser) -> list[str]:
    """``--travel -80:90:5`` -> ``--travel=-80:90:5``: argparse takes a value that starts with
    ``-`` and is not a plain number (``-80:90:5``, ``-40,0,40``) for an option; an option that
    takes one value gets the next word when that word starts with ``-`` and a digit or a dot."""
    takes_value = _value_options(parser)
    argv = list(argv)
    out: list[str] = []
    i = 0
    while i < len(argv):
        word = argv[i]
        if word == "--":
            out += argv[i:]
            break
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if word in takes_value and len(nxt) > 1 and nxt[0] == "-" and nxt[1] in "0123456789.":
            out.append(f"{word}={nxt}")
            i += 2
            continue
        out.append(word)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``macpherson <command> ...``; returns the exit status (see :func:`run`)."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        parser = build_parser()  # imports the commands' modules: Ctrl-C may land here
        args = parser.parse_args(join_negative_values(argv, parser))
    except KeyboardInterrupt:
        print("macpherson: interrupted", file=sys.stderr)
        return 130
    return run(args)
