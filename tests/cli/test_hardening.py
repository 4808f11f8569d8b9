"""Hardening of the command line (issue 12): output paths checked before any computation and
never destroyed, report folders replaced whole, bad arguments refused in one line, the exit
status contract (docs/cli.md, "Exit status and errors")."""

from __future__ import annotations

import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from macpherson.cli.main import build_parser, main
from macpherson.exceptions import OutputPathError, OutputValueError
from macpherson.output import report
from macpherson.output.io import check_output_dir, check_output_path, write_json, write_text_atomic

from ..conftest import URDF_DIR
from ..procs import child_pids

FAST = "--travel=-10:10:10"
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONUNBUFFERED": ""}


def _run(argv: list[str], capsys) -> tuple[int, str]:
    """Exit status and stderr of ``macpherson argv`` run in this process."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(("usage:", " "))]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# ------------------------------------------------------------------------------ output paths


def _paths(tmp: Path) -> dict[str, str]:
    """Bad output paths of every kind, made in ``tmp``."""
    os.mkfifo(tmp / "fifo")
    (tmp / "folder").mkdir()
    (tmp / "file").write_text("keep\n")
    return {
        "device": "/dev/full",
        "fifo": str(tmp / "fifo"),
        "folder": str(tmp / "folder"),
        "parent_file": str(tmp / "file" / "out.json"),
        "sys": "/sys/kernel/macpherson_out.json",
        "proc": "/proc/macpherson_out.json",
        "empty": "",
        "slash": str(tmp / "new") + "/",
    }


BAD_PATH = {
    "device": r"/dev/full: is a device",
    "fifo": r"fifo: is a FIFO",
    "folder": r"folder: is a directory",
    "parent_file": r"parent .*file is not a directory",
    "sys": r"sysfs file system",
    "proc": r"proc file system",
    "empty": r"'': an empty path",
    "slash": r"a folder name, not a file name",
}

#: (command line before the option, the option) for every output file option of every command.
FILE_OPTIONS = [
    (["sweep", FAST], "--json"),
    (["sweep", FAST], "--csv"),
    (["sensitivity", FAST], "--json"),
    (["reliability", FAST], "--json"),
    (["steer", "--rack=-5:5:5"], "--json"),
    (["load", "--lateral=0:1:1"], "--csv"),
    (["compliance"], "--json"),
    (["view", FAST], "--html"),
    (["batch", "no_such_folder"], "--out"),
]


@pytest.fixture
def no_work(monkeypatch):
    """Any computation fails the test: outputs must be refused before it."""

    def boom(*a, **k):
        raise AssertionError("computation started before the output path was checked")

    import macpherson.analysis.study
    import macpherson.cli.batch
    import macpherson.description.load

    monkeypatch.setattr(macpherson.description.load, "load_suspension", boom)
    monkeypatch.setattr(macpherson.analysis.study, "run_study", boom)
    monkeypatch.setattr(macpherson.cli.batch, "run_batch", boom)


@pytest.mark.parametrize("kind", list(BAD_PATH))
@pytest.mark.parametrize(
    ("argv", "option"), FILE_OPTIONS, ids=[f"{a[0]}{o}" for a, o in FILE_OPTIONS]
)
def test_bad_output_file_refused_before_work(argv, option, kind, tmp_path, capsys, no_work):
    path = _paths(tmp_path)[kind]
    code, err = _run([*argv, option, path], capsys)
    assert code == 2, err
    line = _one_line(err)
    assert re.search(rf"^macpherson {argv[0]}: error: {option} .*{BAD_PATH[kind]}", line), line
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)  # still the device
    assert stat.S_ISFIFO(os.stat(tmp_path / "fifo").st_mode)
    assert (tmp_path / "file").read_text() == "keep\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo", "file", "folder"]
    assert not os.path.lexists("/sys/kernel/macpherson_out.json")


@pytest.mark.parametrize(
    "argv",
    [["reliability", FAST], ["study", FAST, "--no-viewer"], ["doe", "p.toml"], ["batch", "v"]],
    ids=lambda a: a[0],
)
def test_bad_start_method_refused_before_work(argv, capsys, monkeypatch, no_work):
    """``MACPHERSON_START_METHOD`` is checked with the other inputs (it was refused only when
    the pool started, after the MVFO stage): exit 2, one line naming the variable, the value
    and the valid methods, nothing computed."""
    import multiprocessing

    monkeypatch.setenv("MACPHERSON_START_METHOD", "thread")
    code, err = _run(argv, capsys)
    assert code == 2, err
    valid = ", ".join(multiprocessing.get_all_start_methods())
    assert _one_line(err) == (
        f"macpherson {argv[0]}: error: MACPHERSON_START_METHOD = 'thread' is not a start "
        f"method of this platform ({valid})"
    )


def test_start_method_checked_only_where_local_workers_start(monkeypatch):
    import argparse

    from macpherson.cli.args import check_workers_args
    from macpherson.exceptions import ExecutionError

    monkeypatch.setenv("MACPHERSON_START_METHOD", "thread")
    with pytest.raises(ExecutionError, match=r"^MACPHERSON_START_METHOD = 'thread' is not"):
        check_workers_args(argparse.Namespace(workers=None, scheduler=None))
    check_workers_args(argparse.Namespace(workers=2, scheduler="tcp://127.0.0.1:9"))
    check_workers_args(argparse.Namespace(workers=2, scheduler=None, dask=True))
    check_workers_args(argparse.Namespace(travel=None))  # a command without workers
    monkeypatch.setenv("MACPHERSON_START_METHOD", "spawn")
    check_workers_args(argparse.Namespace(workers=None, scheduler=None))


@pytest.mark.parametrize(
    ("argv", "regex"),
    [
        (["--out", "{file}"], r"--out .*file: is a file, not a folder"),
        (["--out", "{fifo}"], r"--out .*fifo: is a FIFO"),
        (["--out", ""], r"--out '': an empty path is not a folder name"),
        (["--out", "{file}/sub"], r"parent .*file is not a directory"),
        (["--out", "/sys/kernel/macpherson_study"], r"sysfs file system"),
        (["--out", "{foreign}"], r"holds 1 file\(s\) the report does not write \(notes.txt\)"),
        (["--out", "."], r"is the current folder or contains it"),
    ],
)
def test_study_out_refused_before_work(argv, regex, tmp_path, capsys, monkeypatch, no_work):
    """Issue 12, item 2: `study --out FILE` failed with FileExistsError after the whole study."""
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "file").write_text("keep\n")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine\n")
    (tmp_path / "here").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    names = {"file": tmp_path / "file", "fifo": tmp_path / "fifo", "foreign": tmp_path / "foreign"}
    t0 = time.perf_counter()
    code, err = _run(["study", *(a.format(**names) for a in argv)], capsys)
    assert code == 2, err
    assert re.search(regex, _one_line(err)), err
    assert time.perf_counter() - t0 < 10  # refused at once (run_study would raise anyway)
    assert (tmp_path / "file").read_text() == "keep\n"
    assert (tmp_path / "foreign" / "notes.txt").read_text() == "mine\n"


def test_same_file_for_two_outputs(tmp_path, capsys, no_work):
    f = str(tmp_path / "x")
    code, err = _run(["sweep", FAST, "--json", f, "--csv", f], capsys)
    assert code == 2
    assert re.search(r"--csv .*x: is also the file of --json", _one_line(err))


@pytest.mark.parametrize("option", ["--json", "--csv"])
def test_output_over_an_input_refused(option, tmp_path, capsys, no_work):
    urdf = tmp_path / "s.urdf"
    urdf.write_text((URDF_DIR / "macpherson.urdf").read_text())
    link = tmp_path / "l.json"
    link.symlink_to(urdf.name)
    code, err = _run(["sweep", str(urdf), FAST, option, str(link)], capsys)
    assert code == 2
    assert re.search(rf"{option} .*l\.json: is also the input .*s\.urdf", _one_line(err))
    assert urdf.read_text() == (URDF_DIR / "macpherson.urdf").read_text()


def test_every_output_option_is_checked():
    """Every --json/--csv/--out/--html/-o option of every command is registered with
    cli.add_output, so cli.check_outputs checks it before the command runs."""
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    seen = 0
    for name, p in sub.choices.items():
        registered = {dest for dest, _, _ in p.get_default("output_args") or ()}
        for action in p._actions:
            if set(action.option_strings) & {"--json", "--csv", "--out", "--html", "-o"}:
                assert action.dest in registered, (name, action.option_strings)
                seen += 1
    assert seen >= 12


def test_symlink_target_rewritten_link_kept(tmp_path, capsys):
    target = tmp_path / "target.json"
    target.write_text("old\n")
    target.chmod(0o640)
    link = tmp_path / "link.json"
    link.symlink_to(target.name)
    assert main(["sweep", FAST, "--json", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == "target.json"
    assert json.loads(target.read_text())["travel_mm"] == [-10.0, 0.0, 10.0]
    assert stat.S_IMODE(target.stat().st_mode) == 0o640  # the file keeps its mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "target.json"]


def test_dangling_symlink_writes_its_target(tmp_path):
    link = tmp_path / "link"
    link.symlink_to("sub/target.txt")
    write_text_atomic(link, "x")
    assert link.is_symlink() and (tmp_path / "sub" / "target.txt").read_text() == "x"


def test_write_failure_leaves_no_temporary_file(tmp_path, monkeypatch):
    """A full disk (ENOSPC at the rename): one-line package error, old file intact, no
    temporary file left."""
    f = tmp_path / "out.json"
    f.write_text("old\n")

    def full(*a):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OutputPathError, match=r"out.json: cannot be written \(No space left"):
        write_json(f, {"a": 1})
    assert f.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_check_output_functions(tmp_path):
    (tmp_path / "d").mkdir()
    assert check_output_path(tmp_path / "new" / "f.json") == tmp_path.resolve() / "new/f.json"
    assert check_output_dir(tmp_path / "d") == (tmp_path / "d").resolve()
    with pytest.raises(OutputPathError, match="is a directory"):
        check_output_path(tmp_path / "d")
    with pytest.raises(OutputPathError, match="root folder"):
        check_output_dir("/")
    with pytest.raises(OutputPathError, match="not a file name"):
        check_output_path("a\0b")
    assert issubclass(OutputPathError, ValueError)


@pytest.mark.parametrize(
    ("fault", "regex"),
    [
        ("read_only_fs", r"is on a read-only file system"),
        ("no_permission", r"folder .* is not writable"),
    ],
)
def test_unwritable_folder_refused(fault, regex, tmp_path, monkeypatch, capsys, no_work):
    """Root bypasses permission bits and no read-only mount is at hand: the file system's
    answers are replaced (os.statvfs, os.access) for the folder of the output only."""
    real_statvfs, real_access = os.statvfs, os.access
    mine = str(tmp_path)

    class ReadOnly:
        f_flag = os.ST_RDONLY

    if fault == "read_only_fs":
        monkeypatch.setattr(os, "statvfs", lambda p: ReadOnly() if p == mine else real_statvfs(p))
    else:
        monkeypatch.setattr(os, "access", lambda p, m: p != mine and real_access(p, m))
    code, err = _run(["sweep", FAST, "--json", str(tmp_path / "x.json")], capsys)
    assert code == 2 and re.search(rf"--json .*x\.json: .*{regex}", _one_line(err)), err
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------- report folder swap


def _old_set(out: Path) -> dict[str, str]:
    out.mkdir()
    files = {name: f"old {name}\n" for name in ("study.json", "report.html", "viewer.html")}
    for name, text in files.items():
        (out / name).write_text(text)
    return files


@pytest.mark.slow
@pytest.mark.parametrize("fault", [KeyboardInterrupt, RuntimeError])
def test_interrupted_report_keeps_previous_set(fault, coarse_strut_study, tmp_path, monkeypatch):
    """Issue 12, item 3: an interrupted report left the new study.json beside the old
    report.html. The writer of report.html (the last file) fails here."""
    out = tmp_path / "study"
    old = _old_set(out)

    def interrupted(*a, **k):
        raise fault("interrupted midway")

    monkeypatch.setattr(report, "_html", interrupted)
    with pytest.raises(fault):
        report.write_report(coarse_strut_study, out, viewer=False)
    assert {p.name: p.read_text() for p in out.iterdir()} == old
    assert [p.name for p in tmp_path.iterdir()] == ["study"]  # no temporary folder left


@pytest.mark.slow
def test_report_replaced_whole(coarse_strut_study, tmp_path):
    out = tmp_path / "study"
    _old_set(out)
    out.chmod(0o750)
    link = tmp_path / "link"
    link.symlink_to("study")
    written = report.write_report(coarse_strut_study, link, viewer=False)
    assert link.is_symlink()
    names = {p.name for p in out.iterdir()}
    assert names == set(report.ARTEFACTS) - {"viewer.html"}  # the old viewer.html went too
    assert {p.name for p in written} == names and all(str(p).startswith(str(link)) for p in written)
    assert json.loads((out / "study.json").read_text())["optimum_min_cost"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "study"]
    assert stat.S_IMODE(out.stat().st_mode) == 0o750  # the folder keeps its mode


def test_report_refuses_folder_with_other_files(coarse_strut_study, tmp_path):
    out = tmp_path / "study"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    with pytest.raises(OutputPathError, match=r"holds 1 file\(s\) the report does not write"):
        report.write_report(coarse_strut_study, out, viewer=False)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["study"]


# ------------------------------------------------------------------------------ bad arguments


@pytest.mark.parametrize(
    ("argv", "regex"),
    [
        (["reliability", "--seed", "-1"], r"--seed: '-1' must be a seed: an integer >= 0"),
        (["study", "--seed=-1"], r"--seed: '-1' must be a seed"),
        (["batch", "x", "--seed=-3"], r"--seed: '-3' must be a seed"),
        (["sweep", "--travel=-80:90:1e-9"], r"gives 170000000001 positions, more than the 100000"),
        (["sweep", "--travel=-80:90:0.0001"], r"gives 1700001 positions, more than the 100000"),
        (["sweep", "--travel=-80:90:1e-320"], r"gives inf positions"),
        (["steer", "--rack=-40:40:1e-6"], r"gives 80000001 positions"),
        (["sweep", "--every", "0"], r"--every: '0' must be a positive integer"),
        (["sensitivity", "--top", "-5"], r"--top: '-5' must be a positive integer"),
        (["sensitivity", "--top", "x"], r"--top: 'x' is not an integer"),
        (["study", "--samples", "0"], r"--samples: '0' must be a positive integer"),
        (["study", "--whole-samples", "-1"], r"--whole-samples: '-1' must be a non-negative"),
        (["study", "--workers", "0"], r"--workers: '0' must be a positive integer"),
        (["compliance", "--at", "nan"], r"--at: 'nan' is not a finite number"),
        (["steer", "--at=-inf"], r"--at: '-inf' is not a finite number"),
        (["reliability", "--positions", "nan"], r"positions 'nan' is not a comma list of mm"),
        (["sweep", "--json", ""], r"--json '': an empty path is not a file name"),
        (["reliability", "--json="], r"--json '': an empty path"),
        (
            ["reliability", "--method", "mc", "--positions", "400"],
            r"--positions 400 mm is outside the travel grid -80\.\.\+90 mm",
        ),
        (
            ["reliability", "--travel=-80:90:10", "--method", "form", "--positions", "15"],
            r"--positions 15 mm is not on the travel grid .*step 10 mm \(nearest: \+10 mm\)",
        ),
    ],
)
def test_bad_argument_one_line(argv, regex, capsys, no_work):
    code, err = _run(argv, capsys)
    assert code == 2, err
    line = _one_line(err)
    assert line.startswith(f"macpherson {argv[0]}: error: ") and re.search(regex, line), line


def test_infinite_number_in_json_is_one_line(tmp_path, capsys):
    with pytest.raises(OutputValueError, match=r"x.json, \$\.toe\.band\[1\]: the value inf"):
        write_json(tmp_path / "x.json", {"toe": {"band": [0.1, float("inf")]}})
    assert not (tmp_path / "x.json").exists()
    text = (URDF_DIR / "macpherson.tolerances.toml").read_text()
    text = text.replace("toe = { band = 0.2,", "toe = { band = inf,")
    text = text.replace(
        'suspension = "macpherson.urdf"', f'suspension = "{URDF_DIR}/macpherson.urdf"'
    )
    tol = tmp_path / "inf.toml"
    tol.write_text(text)
    out = tmp_path / "r.json"
    argv = ["reliability", "--travel=-80:90:85", "--tolerances", str(tol), "--json", str(out)]
    code, err = _run(argv, capsys)
    assert code == 2 and "inf" in _one_line(err)  # refused (here or, better, at read time)
    assert not out.exists()


# ---------------------------------------------------------------------------- error contract


def test_internal_error_is_exit_1_with_traceback(monkeypatch, capsys):
    import macpherson.cli.sweep

    def bug(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(macpherson.cli.sweep, "sweep", bug)
    code, err = _run(["sweep", FAST], capsys)
    assert code == 1
    assert "Traceback" in err and "ZeroDivisionError: a bug" in err
    assert err.strip().splitlines()[-1] == (
        "macpherson sweep: internal error (a bug: please report it with the traceback above)"
    )


@pytest.mark.parametrize(
    ("exc", "regex"),
    [
        (PermissionError(13, "Permission denied", "s.urdf"), r"s\.urdf: Permission denied"),
        (IsADirectoryError(21, "Is a directory", "d.urdf"), r"d\.urdf: Is a directory"),
        (FileNotFoundError(2, "No such file or directory", "n.urdf"), r"n\.urdf: No such file"),
        (
            UnicodeDecodeError("utf-8", b"\xe9", 0, 1, "invalid continuation byte"),
            r"an input file is not UTF-8 text \(invalid continuation byte at byte 0\)",
        ),
    ],
)
def test_input_errors_are_exit_2_one_line(exc, regex, monkeypatch, capsys):
    import macpherson.description.load

    def fail(*a, **k):
        raise exc

    monkeypatch.setattr(macpherson.description.load, "load_suspension", fail)
    code, err = _run(["sweep", FAST], capsys)
    assert code == 2 and re.search(regex, _one_line(err)), err


# ----------------------------------------------------------------------- pipes and interrupts


def _cli(*argv: str) -> list[str]:
    return [sys.executable, "-m", "macpherson", *argv]


@pytest.mark.slow
def test_closed_stdout_is_quiet_and_files_are_written(tmp_path):
    """Issue 12, item 11: `sweep --json F | head -1` printed a BrokenPipe traceback and never
    wrote F. Here the reader is gone before the first line (deterministic), then the same
    through a real `| head -1`."""
    j, c = tmp_path / "s.json", tmp_path / "s.csv"
    p = subprocess.Popen(
        _cli("sweep", "--every", "1", "--json", str(j), "--csv", str(c)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=ENV,
        cwd=tmp_path,
    )
    p.stdout.close()  # nobody reads
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141, err
    assert err == ""
    assert len(json.loads(j.read_text())["travel_mm"]) == 171
    assert len(c.read_text().splitlines()) == 172
    j.unlink()
    r = subprocess.run(
        f"{sys.executable} -m macpherson sweep --every 1 --json {j} | head -1",
        shell=True,
        capture_output=True,
        text=True,
        env=ENV,
        timeout=120,
    )
    assert r.stdout.startswith("# macpherson_strut") and len(r.stdout.splitlines()) == 1
    assert "Traceback" not in r.stderr and r.stderr == ""
    assert len(json.loads(j.read_text())["travel_mm"]) == 171


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "started"),
    [
        # the whole study (about 10 s on a quiet machine; a 17,001-position sweep now ends in
        # under the 4 s wait): interrupted during its computation, it writes nothing
        (["study", "--no-viewer", "--workers", "1", "--out", "report"], None),
        (["reliability", "--method", "mc", "--samples", "200000", "--workers", "2"], 2),
    ],
    ids=["study", "monte-carlo-pool"],
)
def test_sigint_is_one_line_exit_130(argv, started, tmp_path):
    err_file = tmp_path / "err"
    with open(err_file, "wb") as err:
        p = subprocess.Popen(
            _cli(*argv), stdout=subprocess.DEVNULL, stderr=err, env=ENV, cwd=tmp_path
        )
        t0 = time.monotonic()
        if started is None:
            time.sleep(4.0)
        else:  # wait for the pool to be at work (no progress bar: stderr is not a terminal)
            while len(child_pids(p.pid)) < started and time.monotonic() - t0 < 120:
                assert p.poll() is None, err_file.read_text()
                time.sleep(0.05)
            time.sleep(0.5)
        assert p.poll() is None, "finished before the interrupt: make the run longer"
        p.send_signal(signal.SIGINT)
        code = p.wait(timeout=120)
    text = err_file.read_text()
    assert code == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text
    last = [ln for ln in re.split(r"[\r\n]", text) if ln.strip()][-1]
    assert re.fullmatch(rf"macpherson( {argv[0]})?: interrupted", last), text
    assert not (tmp_path / "report").exists()  # nothing half-written


def test_sigint_deferred_over_a_block():
    """A Ctrl-C inside the block does not cut it: the block finishes, then it is raised."""
    from macpherson.output.io import sigint_deferred

    done = []
    with pytest.raises(KeyboardInterrupt):
        with sigint_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here: it only records the signal
            done.append(1)
    assert done == [1]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


@pytest.mark.parametrize("delay", [0.3, 0.8])
def test_sigint_while_the_libraries_load_is_one_line(delay):
    """Ctrl-C during ``import macpherson`` (Pinocchio, numpy, scipy load for about a second)
    of ``python -m macpherson``: one line and status 130, no traceback."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "macpherson", "sweep", "--kinematic"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # a fast machine finished first: nothing to check
        pytest.skip("the sweep finished before the interrupt")
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == [err.strip().splitlines()[-1]], err
    assert err.strip().endswith("interrupted") and "Traceback" not in err


@pytest.mark.parametrize(
    "argv",
    [["sweep", "--every", "0"], ["sweep", "--no-such-option"], ["nosuchcommand"]],
)
def test_bad_option_is_one_line_without_usage(argv, capsys):
    code, err = _run(argv, capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert not err.startswith("usage:") and "--help" in err
