"""Argument groups shared by the commands of ``macpherson``, and their value types.

Every command builds its parser from these groups, so that an option means, spells and
validates the same in every command:

* inputs: :func:`add_suspension_arg` (the positional suspension and ``--template``),
  :func:`add_tolerance_arg`, :func:`add_vehicle_arg`; travel: :func:`add_travel_args`
  (``--travel``, ``--kinematic``), :func:`add_model_args` (both);
* sampling and tolerances: :func:`add_seed_arg`, :func:`add_target_arg`, :func:`add_strict_arg`;
* execution: :func:`add_workers_args` (``--workers``, ``--scheduler``), and
  :func:`check_workers_args` (``MACPHERSON_START_METHOD``, checked before any computation);
* output: :func:`add_output` (every option naming a file or folder the command writes, checked
  before any computation by :func:`check_outputs`), :func:`add_quiet_arg` (``--quiet``;
  ``--no-progress`` is its hidden alias).

Counts are :func:`positive_int` (>= 1) or :func:`non_negative_int` (>= 0, 0 = none), seeds
:func:`seed`; a bad value is argparse's one-line error and exit status 2
(:class:`ArgumentParser`). The loaders (:func:`load_suspension_args`, :func:`load_model`,
:func:`load_sensitivity_model`) turn the input arguments into the objects a command needs.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence

import numpy as np

from macpherson.analysis.sampling import DESIGNS, SamplingOptions
from macpherson.exceptions import ModelError, OutputPathError
from macpherson.model.model import SuspensionModel, build_model
from macpherson.output.io import check_output_dir, check_output_path
from macpherson.solve.sweep import travel_grid

__all__ = [
    "ArgumentParser",
    "positive_int",
    "non_negative_int",
    "seed",
    "finite_float",
    "positive_float",
    "travel_arg",
    "name_list",
    "reliability_target",
    "DEFAULT_TRAVEL",
    "SUSPENSION_HELP",
    "INPUT_ARGS",
    "OUTPUT_KINDS",
    "add_suspension_arg",
    "add_template_arg",
    "add_travel_args",
    "add_model_args",
    "add_tolerance_arg",
    "add_vehicle_arg",
    "add_seed_arg",
    "add_target_arg",
    "add_strict_arg",
    "add_workers_args",
    "check_workers_args",
    "add_design_args",
    "sampling_from_args",
    "add_quiet_arg",
    "add_output",
    "check_outputs",
    "print_warnings",
    "port_number",
    "add_live_args",
    "load_suspension_args",
    "load_model",
    "load_sensitivity_model",
]


class ArgumentParser(argparse.ArgumentParser):
    """argparse with the error contract: a bad option or value is one line on stderr
    (``macpherson <command>: error: ...``) and exit status 2, no usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


# ----------------------------------------------------------------------------- value types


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


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    v = finite_float(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"'{text}' must be a positive number, > 0")
    return v


def travel_arg(text: str) -> np.ndarray:
    """argparse type: a wheel-travel grid ``FROM:TO:STEP`` in mm
    (:func:`macpherson.solve.sweep.travel_grid`), returned in [m]."""
    try:
        return travel_grid(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def name_list(text: str) -> tuple[str, ...]:
    """``NAME,NAME,...``: a comma list of names (``--only``), none of them empty."""
    out = tuple(t.strip() for t in text.split(","))
    if not all(out):
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma list of names")
    return out


def reliability_target(text: str) -> float:
    """argparse type: a target reliability, a number strictly between 0.5 and 1."""
    v = finite_float(text)
    if not 0.5 < v < 1.0:
        raise argparse.ArgumentTypeError(f"'{text}' must be between 0.5 and 1 (exclusive)")
    return v


# ----------------------------------------------------------------------------- inputs

#: The default wheel travel of every command: -80..+90 mm in 1 mm steps.
DEFAULT_TRAVEL = "-80:90:1"

#: What the positional suspension argument accepts (help text of every analysis command).
SUSPENSION_HELP = (
    "suspension: a URDF, a hardpoint table (*.toml, built with its template), or a bundled "
    "name (macpherson, double_wishbone, five_link); default: the bundled MacPherson strut"
)


def add_suspension_arg(p: argparse.ArgumentParser) -> None:
    """The positional suspension (URDF, hardpoint table or bundled name) and ``--template``."""
    p.add_argument("urdf", nargs="?", default=None, metavar="SUSPENSION", help=SUSPENSION_HELP)
    add_template_arg(p)


def add_template_arg(p: argparse.ArgumentParser) -> None:
    """``--template NAME``: the template of a hardpoint table that names none."""
    p.add_argument(
        "--template",
        metavar="NAME",
        default=None,
        help="template of a hardpoint table that names none (macpherson templates)",
    )


def add_travel_args(p: argparse.ArgumentParser) -> None:
    """``--travel FROM:TO:STEP`` [mm] (into ``args.travel`` [m]) and ``--kinematic``."""
    p.add_argument(
        "--travel",
        type=travel_arg,
        default=travel_grid(DEFAULT_TRAVEL),
        metavar="FROM:TO:STEP",
        help=f"wheel travel in mm, e.g. --travel {DEFAULT_TRAVEL} (default)",
    )
    p.add_argument(
        "--kinematic", action="store_true", help="kinematic mode: bushings replaced by ideal joints"
    )


def add_model_args(p: argparse.ArgumentParser) -> None:
    """:func:`add_suspension_arg` and :func:`add_travel_args`."""
    add_suspension_arg(p)
    add_travel_args(p)


def add_tolerance_arg(p: argparse.ArgumentParser, *, help: str | None = None) -> None:
    """``--tolerances FILE``: the tolerance file of the suspension.

    Args:
        p: The command's parser.
        help: Help text (default: the lookup of the analysis commands).
    """
    p.add_argument(
        "--tolerances",
        metavar="FILE",
        default=None,
        help=help
        or "tolerance file (TOML; default: <stem>.tolerances.toml beside the suspension "
        "file, else a hardpoint table's [tolerances] section)",
    )


def add_vehicle_arg(p: argparse.ArgumentParser, *, help: str) -> None:
    """``--vehicle FILE``: vehicle parameters (TOML), with the command's own ``help``."""
    p.add_argument("--vehicle", metavar="FILE", default=None, help=help)


# ----------------------------------------------------------------------------- sampling


def add_seed_arg(p: argparse.ArgumentParser) -> None:
    """``--seed N``: the random seed, an integer >= 0 (default 0)."""
    p.add_argument("--seed", type=seed, default=0, help="random seed, >= 0 (default 0)")


def add_target_arg(p: argparse.ArgumentParser, *, default: float) -> None:
    """``--target R``: a target reliability in (0.5, 1); ``args.target`` is ``None`` unless
    given, and ``default`` is only shown in the help."""
    p.add_argument(
        "--target",
        type=reliability_target,
        default=None,
        metavar="R",
        help=f"target reliability, between 0.5 and 1 (default {default:g}, the paper's)",
    )


def add_strict_arg(p: argparse.ArgumentParser) -> None:
    """``--strict``: a Monte Carlo sample that does not assemble stops the run."""
    p.add_argument(
        "--strict",
        action="store_true",
        help="stop at a Monte Carlo sample whose equilibrium fails (default: retry it by "
        "continuation, else count it as outside the specification and report the count)",
    )


# ----------------------------------------------------------------------------- execution


def add_workers_args(p: argparse.ArgumentParser, *, what: str = "Monte Carlo") -> None:
    """``--workers N`` (local processes, >= 1; default all cores) and ``--scheduler ADDRESS``
    (a Dask scheduler).

    Args:
        p: The command's parser.
        what: What runs in parallel (help text).
    """
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"local processes for {what} (default: all cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help=f"run {what} on the Dask scheduler at tcp://HOST:PORT (workers need the package)",
    )


def check_workers_args(args: argparse.Namespace) -> None:
    """Check, before any computation, what starting local worker processes will need: for a
    command with :func:`add_workers_args` run without a Dask scheduler (``--scheduler``,
    ``--dask``), the environment variable ``MACPHERSON_START_METHOD``
    (:func:`macpherson.execution.parallel.pick_start_method`), which would otherwise be
    refused only when the pool starts, after the command's first stages.

    Raises:
        ExecutionError: one line naming the variable, its value and the valid methods.
    """
    from macpherson.execution.parallel import pick_start_method

    if not hasattr(args, "workers"):
        return
    if getattr(args, "scheduler", None) is not None or getattr(args, "dask", False):
        return
    pick_start_method()


# ----------------------------------------------------------------------------- output


def add_quiet_arg(p: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress output (bars and stage lines) into ``args.quiet``;
    ``--no-progress`` is the same option under its older name (hidden from the help)."""
    p.add_argument("--quiet", action="store_true", help="no progress output (bars, stages)")
    p.add_argument("--no-progress", dest="quiet", action="store_true", help=argparse.SUPPRESS)


#: Arguments that name input files (an output naming one of them is refused).
INPUT_ARGS = ("urdf", "tolerances", "vehicle", "base", "source")

#: Kinds of output argument -> what :func:`check_outputs` checks.
OUTPUT_KINDS = ("file", "dir", "report", "compare")


def add_output(p: argparse.ArgumentParser, *flags: str, kind: str = "file", **kw) -> None:
    """Add an output-path option to ``p`` and register it, so that :func:`check_outputs`
    checks it before the command runs. Every option that names a file or folder the command
    writes must be added through this function.

    Args:
        p: The subcommand's parser.
        *flags: The option and its aliases, e.g. ``"--json"`` or ``"-o", "--output"``.
        kind: ``"file"`` (a file replaced atomically), ``"dir"`` (a folder), ``"report"``
            (a study report folder, replaced whole:
            :func:`macpherson.output.report.check_report_dir`) or ``"compare"`` (a
            comparison folder, replaced whole:
            :func:`macpherson.output.compare.check_compare_dir`).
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
            elif kind == "compare":
                from macpherson.output.compare import check_compare_dir

                target = check_compare_dir(value)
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


def print_warnings(command: str, warnings: Sequence[str]) -> None:
    """Warnings of a command (physical checks of a sweep, a table's plausibility), one line
    each on stderr: ``macpherson <command>: warning: ...``."""
    for w in warnings:
        print(f"macpherson {command}: warning: {w}", file=sys.stderr)


# ----------------------------------------------------------------------------- loaders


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


def load_model(args: argparse.Namespace, **kw) -> SuspensionModel:
    """The model of the command's suspension, in the mode of ``args.kinematic``.

    Args:
        args: The parsed arguments (:func:`add_model_args`).
        **kw: Passed to :func:`macpherson.model.model.build_model`.
    """
    spec = load_suspension_args(args).spec
    return build_model(spec, mode="kinematic" if args.kinematic else "compliant", **kw)


def load_sensitivity_model(args: argparse.Namespace):
    """The sensitivity model and the tolerances of the command's suspension (``--tolerances``,
    else the file found beside it), in the mode of ``args.kinematic``.

    Returns:
        ``(model, tolerances)``.
    """
    from macpherson.description.load import load_suspension_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    susp = load_suspension_args(args)
    tol = load_suspension_tolerances(susp, args.tolerances)
    mode = "kinematic" if args.kinematic else "compliant"
    return build_sensitivity_model(susp.spec, tol, mode=mode), tol


def add_design_args(p: argparse.ArgumentParser) -> None:
    """``--design random|lhs|sobol`` and ``--replicates R`` of the Monte Carlo runs
    (:mod:`macpherson.analysis.sampling`)."""
    p.add_argument(
        "--design",
        choices=DESIGNS,
        default="random",
        help="Monte Carlo sampling design: random (default; independent samples, exact "
        "binomial interval), lhs (Latin hypercube) or sobol (scrambled Sobol'); lhs and sobol "
        "split the samples into --replicates independent randomizations and give the "
        "Student interval over them (sobol: a power of 2 per replicate, rounded down)",
    )
    p.add_argument(
        "--replicates",
        type=positive_int,
        default=16,
        metavar="R",
        help="independent randomizations of an lhs/sobol design, >= 2 (default 16)",
    )


def sampling_from_args(args: argparse.Namespace, *, n_samples: int, seed: int) -> SamplingOptions:
    """The command's :class:`~macpherson.analysis.sampling.SamplingOptions` for one run.

    Raises:
        ModelError: an invalid combination (one line naming the option), e.g.
            ``--replicates 1`` or fewer samples than replicates.
    """
    design = getattr(args, "design", "random")
    replicates = getattr(args, "replicates", 16)
    if design != "random" and replicates < 2:
        raise ModelError(f"--replicates {replicates}: an {design} design needs at least 2")
    if design != "random" and n_samples < replicates:
        raise ModelError(
            f"--design {design}: {n_samples} samples for --replicates {replicates}: needs "
            "at least one sample per replicate"
        )
    return SamplingOptions(
        n_samples=n_samples,
        seed=seed,
        design=design,
        replicates=max(2, replicates),
        workers=args.workers,
        scheduler=getattr(args, "scheduler", None),
        progress=not getattr(args, "quiet", False),
        strict=getattr(args, "strict", False),
    )


def port_number(text: str) -> int:
    """argparse type: a TCP port, 1..65535."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port '{text}' is not in 1..65535")
    return value


def add_live_args(p: argparse.ArgumentParser) -> None:
    """The live viewer's options (``view``, ``axle --serve``): ``--no-browser`` and
    ``--port N``."""
    p.add_argument(
        "--no-browser", action="store_true", help="serve without opening a browser window"
    )
    p.add_argument(
        "--port",
        type=port_number,
        default=None,
        metavar="N",
        help="web port of the live viewer on 127.0.0.1 (default: first free from 7000)",
    )
