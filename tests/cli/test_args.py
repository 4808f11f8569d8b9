"""The shared argument groups: one spelling and one validation of each option in every command,
and the command line's module structure (commands import the groups, main imports the
commands; no cycle, no private name across modules)."""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

import pytest

from macpherson.cli import args as cli_args
from macpherson.cli.main import COMMANDS, build_parser, main

CLI = Path(cli_args.__file__).parent

#: Commands that show progress (bars or stage lines).
PROGRESS_COMMANDS = ("study", "reliability", "batch", "design")
#: Positional arguments a command needs to parse.
POSITIONAL = {
    "batch": ["v.csv"],
    "build": ["macpherson", "t.toml"],
    "import-chrono": ["c.json"],
    "design": ["p.toml"],
    "doe": ["p.toml"],
}


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def _run(argv: list[str], capsys) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("command", PROGRESS_COMMANDS)
def test_quiet_is_one_option_with_a_hidden_no_progress_alias(command, capsys):
    parser = build_parser()
    base = [command, *POSITIONAL.get(command, [])]
    assert parser.parse_args(base).quiet is False
    assert parser.parse_args([*base, "--quiet"]).quiet is True
    assert parser.parse_args([*base, "--no-progress"]).quiet is True
    helptext = _subparsers(parser)[command].format_help()
    assert "--quiet" in helptext and "--no-progress" not in helptext


def test_no_command_spells_progress_otherwise():
    for name, sub in _subparsers(build_parser()).items():
        flags = {f for a in sub._actions for f in a.option_strings}
        assert not flags & {"--progress", "--silent"}, name
        assert ("--quiet" in flags) == ("--no-progress" in flags) == (name in PROGRESS_COMMANDS)


#: The value types of counts and seeds.
COUNT_TYPES = (cli_args.positive_int, cli_args.non_negative_int, cli_args.seed)
#: Options that are counts (or seeds) wherever they appear.
COUNT_OPTIONS = {
    "--workers",
    "--samples",
    "--whole-samples",
    "--sobol-samples",
    "--chunk",
    "--seed",
    "--top",
    "--every",
}


def test_every_count_option_is_validated_as_a_count():
    """A count (one of :data:`COUNT_OPTIONS`) is a positive or non-negative integer, or a seed,
    in every command; no option of any command is a bare ``int`` (which takes -3)."""
    seen = set()
    for name, sub in _subparsers(build_parser()).items():
        for action in sub._actions:
            flags = set(action.option_strings) & COUNT_OPTIONS
            if flags:
                assert action.type in COUNT_TYPES, (name, flags)
                seen |= flags
            assert action.type is not int, (name, action.option_strings)
    assert seen == COUNT_OPTIONS


def _commands_with(flag: str) -> list[str]:
    return sorted(
        name
        for name, sub in _subparsers(build_parser()).items()
        if any(flag in a.option_strings for a in sub._actions)
    )


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--workers", "0", r"argument --workers: '0' must be a positive integer, >= 1"),
        ("--workers", "2.5", r"argument --workers: '2\.5' is not an integer"),
        ("--samples", "-3", r"argument --samples: '-3' must be a positive integer, >= 1"),
        ("--seed", "-1", r"argument --seed: '-1' must be a seed: an integer >= 0"),
        ("--target", "1.5", r"argument --target: '1\.5' must be between 0\.5 and 1"),
        ("--target", "nan", r"argument --target: 'nan' is not a finite number"),
    ],
)
def test_shared_options_refuse_bad_values_in_every_command(flag, value, message, capsys):
    commands = _commands_with(flag)
    assert commands, flag
    for command in commands:
        code, err = _run([command, *POSITIONAL.get(command, []), flag, value], capsys)
        line = _one_line(err)
        assert code == 2, (command, err)
        assert line.startswith(f"macpherson {command}: error: "), line
        assert re.search(message, line), line


def test_workers_and_target_in_the_commands_that_run_in_parallel():
    assert _commands_with("--workers") == ["batch", "doe", "reliability", "study"]
    assert _commands_with("--scheduler") == ["batch", "doe", "reliability", "study"]
    assert _commands_with("--target") == ["batch", "study"]
    assert _commands_with("--strict") == ["reliability", "study"]


# ------------------------------------------------------------------------------ structure


def _imports(path: Path) -> list[ast.ImportFrom | ast.Import]:
    tree = ast.parse(path.read_text())
    return [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]


def test_commands_import_the_groups_and_main_imports_the_commands():
    """Module-level imports inside ``macpherson.cli``: only :mod:`macpherson.cli.args`,
    :mod:`macpherson.cli.axle_options` and :mod:`macpherson.cli.tables` are imported by the
    commands, nothing imports main, and every
    command module is listed in :data:`COMMANDS`."""
    shared = {"macpherson.cli.args", "macpherson.cli.axle_options", "macpherson.cli.tables"}
    for path in sorted(CLI.glob("*.py")):
        for node in _imports(path):
            names = (
                [node.module] if isinstance(node, ast.ImportFrom) else [a.name for a in node.names]
            )
            for name in names:
                if name and name.startswith("macpherson.cli"):
                    assert name in shared, f"{path.name} imports {name}"
                if isinstance(node, ast.ImportFrom) and name == "macpherson.cli":
                    raise AssertionError(f"{path.name} imports from macpherson.cli")
    modules = {m for m, _ in COMMANDS}
    commands = {
        f"macpherson.cli.{p.stem}"
        for p in CLI.glob("*.py")
        if p.stem not in ("__init__", "main", "args", "axle_options", "tables")
    }
    assert modules == commands


@pytest.mark.parametrize("package", ["cli", "viewer"])
def test_no_private_name_is_imported_across_modules(package):
    root = CLI.parent / package
    for path in sorted(root.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("macpherson"):
                private = [
                    a.name
                    for a in node.names
                    if a.name.startswith("_") and not a.name.endswith("__")
                ]
                assert not private, f"{path.name} imports {private} from {node.module}"


@pytest.mark.parametrize("package", ["cli", "viewer"])
def test_modules_stay_small(package):
    for path in sorted((CLI.parent / package).glob("*.py")):
        n = len(path.read_text().splitlines())
        assert n <= 600, f"{path.name}: {n} lines"


def test_study_takes_the_monte_carlo_design_and_checks_it_first(capsys, monkeypatch):
    """``study --design/--replicates`` reach StudyOptions; a bad combination is one line and
    exit 2 before anything is computed (the study itself would raise if reached)."""
    import macpherson.analysis.study as study_mod

    def unreachable(*a, **k):
        raise AssertionError("the study ran")

    monkeypatch.setattr(study_mod, "run_study", unreachable)
    code, err = _run(["study", "--design", "lhs", "--replicates", "1"], capsys)
    assert code == 2 and "--replicates 1: an lhs design needs at least 2" in err
    assert len(err.strip().splitlines()) == 1
    args = build_parser().parse_args(["study", "--design", "sobol", "--replicates", "8"])
    assert (args.design, args.replicates) == ("sobol", 8)
