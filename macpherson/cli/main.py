"""Command line: ``macpherson <command> [SUSPENSION] [options]`` (a URDF, hardpoint table or
bundled name: :mod:`macpherson.description.load`).

This module assembles the parser from the commands' modules (one per command, each adding its
subparser; their shared argument groups are :mod:`macpherson.cli.args`) and runs the command
under the error contract. Commands print tables in engineering units (mm, deg, N, N/mm) and
write JSON/CSV on request. Every output path of a command is checked before any computation
(:func:`macpherson.cli.args.check_outputs`), and files are written before the tables are
printed. Exit status (docs/cli.md, "Exit status and errors"): 0 done; 2 bad input (one line
naming the file, element, value and valid range); 130 interrupted (one line); 141 standard
output closed early (files written, rest of the table dropped); 3 some batch variants failed;
1 an internal error (a bug: the traceback is printed).

How to add a command: see docs/architecture.md ("How to add a command").
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import sys
import traceback
from collections.abc import Sequence

from macpherson import __version__
from macpherson.cli.args import ArgumentParser, check_outputs, check_workers_args
from macpherson.exceptions import SuspensionError
from reliability import ReliabilityError

__all__ = ["main", "build_parser", "run", "join_negative_values", "COMMANDS", "EPILOG"]

#: The commands, in the order of ``macpherson --help``: (module, the function adding its
#: subparser to the subparsers it is given). Imported by :func:`build_parser`, inside
#: :func:`main`'s guard: a Ctrl-C while their libraries load is the one-line interrupt.
COMMANDS = (
    ("macpherson.cli.sweep", "add_sweep_parser"),
    ("macpherson.cli.sensitivity", "add_sensitivity_parser"),
    ("macpherson.cli.study", "add_study_parser"),
    ("macpherson.cli.reliability", "add_reliability_parser"),
    ("macpherson.cli.events", "add_events_parser"),
    ("macpherson.cli.axle", "add_axle_parser"),
    ("macpherson.cli.view", "add_view_parser"),
    ("macpherson.cli.plot", "add_plot_parser"),
    ("macpherson.cli.compare", "add_compare_parser"),
    ("macpherson.cli.batch", "add_batch_parser"),
    ("macpherson.cli.describe", "add_description_parsers"),
    ("macpherson.cli.design", "add_design_parser"),
    ("macpherson.cli.doe", "add_doe_parser"),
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
  macpherson sweep --json s.json && macpherson plot s.json -o s.png   plots of any --json result
  macpherson compare macpherson double_wishbone --out cmp   overlays, HTML table of differences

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


def build_parser() -> argparse.ArgumentParser:
    """The ``macpherson`` parser with every command of :data:`COMMANDS`."""
    parser = ArgumentParser(
        prog="macpherson",
        description="Reliability-based tolerance design of suspensions (elasto-kinematics on "
        "Pinocchio). Units: mm, deg, N, N/mm at this interface.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for module, add in COMMANDS:
        getattr(importlib.import_module(module), add)(sub)
    return parser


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
    errors"): check every output path and the workers' environment first, then dispatch.

    Returns:
        0 done; 2 bad input (one line on stderr); 130 interrupted (one line); 141 standard
        output closed by its reader (files written); 1 an internal error (traceback printed).
    """
    command = args.command
    guard = _QuietPipe(sys.stdout)
    saved, sys.stdout = sys.stdout, guard
    try:
        check_outputs(args)
        check_workers_args(args)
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
