"""Output files written whole or not at all (temporary file, then atomic rename).

Only a regular file or a new path is ever replaced. A symbolic link is followed: its target is
written atomically and the link is kept. A directory, device (``/dev/full``, ``/dev/stdout`` on
a terminal), FIFO or socket is refused, as is a path whose parent is not a writable folder or
lies on a read-only or pseudo file system (``/proc``, ``/sys``). :func:`check_output_path` and
:func:`check_output_dir` make these checks without touching anything, so that the command line
can refuse a bad output path before any computation.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import secrets
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from macpherson.exceptions import OutputPathError, OutputValueError

__all__ = [
    "check_output_path",
    "check_output_dir",
    "check_replaced_dir",
    "write_dir_whole",
    "write_text_atomic",
    "write_json",
    "write_csv",
    "sigint_deferred",
]

#: File systems on which no output file belongs (kernel interfaces, not storage).
PSEUDO_FILE_SYSTEMS = frozenset(
    {
        "proc",
        "sysfs",
        "devpts",
        "cgroup",
        "cgroup2",
        "debugfs",
        "tracefs",
        "securityfs",
        "configfs",
        "pstore",
        "bpf",
        "efivarfs",
        "fusectl",
        "binfmt_misc",
        "mqueue",
        "hugetlbfs",
    }
)


def _mount_type(path: str) -> str | None:
    """File-system type of the mount holding the absolute, resolved ``path`` (Linux
    ``/proc/self/mounts``; ``None`` where it cannot be told)."""
    try:
        with open("/proc/self/mounts", encoding="utf-8", errors="replace") as fh:
            mounts = [line.split()[1:3] for line in fh if len(line.split()) >= 3]
    except OSError:
        return None
    best, kind = "", None
    for point, fstype in mounts:
        point = point.replace("\\040", " ").replace("\\011", "\t").replace("\\134", "\\")
        inside = path == point or path.startswith(point.rstrip("/") + "/")
        if inside and len(point) >= len(best):
            best, kind = point, fstype
    return kind


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _writable_folder(folder: str, given: str) -> None:
    """``folder`` (resolved) is the folder an output will be created in, or the nearest existing
    ancestor of a folder still to be made: it must be a writable folder on real storage."""
    probe = folder
    while not os.path.lexists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    try:
        st = os.stat(probe)
    except OSError as exc:
        raise OutputPathError(
            f"parent {probe} cannot be read ({exc.strerror})", path=given
        ) from None
    if not stat.S_ISDIR(st.st_mode):
        raise OutputPathError(f"parent {probe} is not a directory", path=given)
    fstype = _mount_type(probe)
    if fstype in PSEUDO_FILE_SYSTEMS:
        raise OutputPathError(
            f"{probe} is on the kernel's {fstype} file system, not storage", path=given
        )
    if os.statvfs(probe).f_flag & os.ST_RDONLY:
        raise OutputPathError(f"{probe} is on a read-only file system", path=given)
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputPathError(f"folder {probe} is not writable", path=given)


def check_output_path(path: str | os.PathLike) -> Path:
    """Check that ``path`` can be written as an output file, without touching anything.

    Args:
        path: The output file as given (a symbolic link is followed to its target).

    Returns:
        The file that will be replaced: ``path`` with every symbolic link resolved.

    Raises:
        OutputPathError: empty path; a directory, device, FIFO or socket; a dangling link
            loop; a parent that is a file, missing permissions, a read-only or pseudo file
            system; a regular file without write permission.
    """
    given = os.fspath(path)
    if not isinstance(given, str) or not given.strip():
        raise OutputPathError("an empty path is not a file name", path=str(given))
    try:
        st = os.stat(given)  # follows links
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        st = None  # a parent is a file: reported below
    except OSError as exc:  # ELOOP, EACCES on a parent...
        raise OutputPathError(f"cannot be reached ({exc.strerror})", path=given) from None
    except ValueError as exc:  # an embedded NUL byte
        raise OutputPathError(f"is not a file name ({exc})", path=repr(given)) from None
    target = os.path.realpath(given)
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            what = _kind(st.st_mode)
            raise OutputPathError(
                f"is {what}; only a regular file or a new path is written", path=given
            )
        if not os.access(target, os.W_OK):
            raise OutputPathError("the existing file is read-only", path=given)
    elif given.endswith(("/", os.sep)):
        raise OutputPathError("ends with a '/': a folder name, not a file name", path=given)
    _writable_folder(os.path.dirname(target), given)
    return Path(target)


def check_output_dir(path: str | os.PathLike) -> Path:
    """Check that ``path`` can be made or replaced as an output folder, without touching
    anything. The folder is replaced whole (:func:`macpherson.output.report.write_report`), so its
    parent must be writable too.

    Args:
        path: The output folder as given (a symbolic link is followed to its target).

    Returns:
        The folder that will be written: ``path`` with every symbolic link resolved.

    Raises:
        OutputPathError: empty path; an existing file, device, FIFO or socket; a parent that
            is not a writable folder on real storage; the file system's root.
    """
    given = os.fspath(path)
    if not isinstance(given, str) or not given.strip():
        raise OutputPathError("an empty path is not a folder name", path=str(given))
    try:
        st = os.stat(given)
    except (FileNotFoundError, NotADirectoryError):
        st = None
    except OSError as exc:
        raise OutputPathError(f"cannot be reached ({exc.strerror})", path=given) from None
    except ValueError as exc:
        raise OutputPathError(f"is not a folder name ({exc})", path=repr(given)) from None
    target = os.path.realpath(given)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        what = "a file" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)
        raise OutputPathError(f"is {what}, not a folder", path=given)
    parent = os.path.dirname(target)
    if parent == target:
        raise OutputPathError("the root folder cannot be an output folder", path=given)
    _writable_folder(parent, given)
    if st is not None:
        _writable_folder(target, given)
    return Path(target)


def write_text_atomic(path: str | Path, text: str | bytes) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and an atomic
    rename, so a reader never sees a half-written file and a failure leaves no file.

    ``path`` is checked first (:func:`check_output_path`): a symbolic link is followed and its
    target replaced (the link stays), a device, FIFO, socket or directory is refused. An
    existing file keeps its permission bits.

    Returns:
        ``path`` as given.

    Raises:
        OutputPathError: the path is refused, or writing failed (disk full...).
    """
    given = path
    target = check_output_path(path)
    mode = "wb" if isinstance(text, bytes) else "w"
    tmp = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        try:
            perm = stat.S_IMODE(os.stat(target).st_mode)
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            perm = 0o666 & ~umask  # mkstemp makes 0600; give the file the usual mode
        os.chmod(tmp, perm)
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(text)
        os.replace(tmp, target)
    except OSError as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        raise OutputPathError(
            f"cannot be written ({exc.strerror or exc})", path=str(given)
        ) from None
    except BaseException:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return Path(given)


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """Hold a Ctrl-C (SIGINT) back while the block runs and raise its ``KeyboardInterrupt``
    right after: for steps that must not be cut in the middle (the two renames of a folder
    swap; a fork, whose at-fork hooks would swallow the exception and lose the interrupt).

    The signal is caught by a Python handler that only records it (blocking it in one thread
    is not enough: another thread may take it). A no-op outside the main thread.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            if callable(previous):
                previous(signal.SIGINT, None)  # the default handler raises KeyboardInterrupt
            elif previous == signal.SIG_DFL:
                raise KeyboardInterrupt


def _non_finite(obj, where: str = "$") -> tuple[str, float] | None:
    """First infinite or NaN float in a JSON-ready object: its location and value."""
    if isinstance(obj, float):
        return None if math.isfinite(obj) else (where, obj)
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            hit = _non_finite(v, f"{where}.{k}")
            if hit:
                return hit
    elif isinstance(obj, list | tuple):
        for i, v in enumerate(obj):
            hit = _non_finite(v, f"{where}[{i}]")
            if hit:
                return hit
    return None


def _json_default(obj):
    """Read-only mappings (of frozen results) are written as JSON objects."""
    if isinstance(obj, Mapping):
        return dict(obj)
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


def write_json(path: str | Path, obj) -> Path:
    """JSON (no NaN: ``allow_nan=False`` so that every file is valid JSON).

    Raises:
        OutputValueError: ``obj`` holds an infinite or NaN number (named by its location);
            undefined values must be ``None`` (``null``) before they get here.
        OutputPathError: as :func:`write_text_atomic`.
    """
    try:
        text = json.dumps(obj, indent=1, allow_nan=False, default=_json_default) + "\n"
    except ValueError:
        hit = _non_finite(obj)
        if hit is None:
            raise
        where, value = hit
        raise OutputValueError(
            f"the value {value} cannot be written: JSON has no infinity or NaN",
            path=str(path),
            where=where,
        ) from None
    return write_text_atomic(path, text)


def write_csv(path: str | Path, header: list[str], rows) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in row])
    return write_text_atomic(path, buf.getvalue())


def check_replaced_dir(out_dir: str | Path, owns: Callable[[str], bool], *, what: str) -> Path:
    """Check, without touching anything, that ``out_dir`` can be replaced whole by a set of
    files (a report folder): a new folder, or an existing one holding only files the set
    writes (``owns(name)``). Also refused: the current folder or one that contains it (it
    would be swapped away under the shell), and everything :func:`check_output_dir` refuses.

    Args:
        out_dir: The folder as given.
        owns: Whether a file name is one the set writes.
        what: What the set is, for the messages (``"report"``, ``"comparison"``).

    Returns:
        The folder that will be replaced, every symbolic link resolved.

    Raises:
        OutputPathError: the folder cannot take the set; the message says why.
    """
    target = check_output_dir(out_dir)
    if target.is_dir():
        cwd = Path.cwd().resolve()
        if cwd == target or target in cwd.parents:
            raise OutputPathError(
                f"is the current folder or contains it; the {what} replaces its folder "
                "whole: name a folder beside it, e.g. --out ../study",
                path=str(out_dir),
            )
        foreign = sorted(p.name for p in target.iterdir() if not owns(p.name))
        if foreign:
            shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
            raise OutputPathError(
                f"holds {len(foreign)} file(s) the {what} does not write ({shown}); the "
                f"{what} replaces its folder whole: choose another folder or empty this one",
                path=str(out_dir),
            )
    return target


def _swap_in(new: Path, target: Path) -> None:
    """Put the folder ``new`` in the place of ``target`` (renamed away, then removed)."""
    with sigint_deferred():  # not cut between the two renames
        if not target.exists():
            os.rename(new, target)
            return
        old = target.with_name(f".{target.name}.old-{secrets.token_hex(4)}")
        os.rename(target, old)
        try:
            os.rename(new, target)
        except BaseException:
            os.rename(old, target)
            raise
        shutil.rmtree(old, ignore_errors=True)


def write_dir_whole(
    out_dir: str | Path,
    write: Callable[[Path], list[Path]],
    owns: Callable[[str], bool],
    *,
    what: str,
) -> list[Path]:
    """Write a set of files into ``out_dir``, replacing the folder whole.

    ``write(folder)`` writes the set into a new temporary folder beside ``out_dir``
    (``.<name>.*.new``) and returns the paths it wrote; that folder then takes the place of
    ``out_dir`` (the previous one is renamed away and removed). An interruption (an
    exception, ``KeyboardInterrupt``) leaves the previous folder as it was and no temporary
    folder. A symbolic link ``out_dir`` is kept: its target folder is replaced.

    Args:
        out_dir: The folder (made, or replaced; :func:`check_replaced_dir` with ``owns``).
        write: Writes the set into the folder it is given; returns the paths written.
        owns: Whether a file name is one the set writes.
        what: What the set is, for the messages.

    Returns:
        The paths written, under ``out_dir`` as given.

    Raises:
        OutputPathError: ``out_dir`` cannot take the set, or a file cannot be written.
    """
    target = check_replaced_dir(out_dir, owns, what=what)
    umask = os.umask(0)
    os.umask(umask)
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o777 & ~umask
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".new", dir=target.parent))
    except OSError as exc:
        raise OutputPathError(
            f"cannot make a folder beside it ({exc.strerror or exc})", path=str(out_dir)
        ) from None
    try:
        written = write(tmp)
        os.chmod(tmp, mode)  # mkdtemp makes 0700
        _swap_in(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [Path(out_dir) / p.name for p in written]
