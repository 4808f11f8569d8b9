"""One way in for every command: "a path, a bundled name or a hardpoint table" -> a
suspension and its tolerances.

* :func:`resolve` turns what the user typed into a file: an existing path as it is, else a
  bare name looked up among the bundled files (``double_wishbone`` -> the bundled
  ``double_wishbone.urdf``, ``five_link`` -> ``five_link.hardpoints.toml``,
  ``macpherson.variants.csv``), else one line listing the bundled names.
* :func:`load_suspension` reads a URDF (:func:`macpherson.description.urdf_format.load_spec`) or
builds a
  hardpoint table (``*.toml``) with its template (the table's ``template = ...``, or the
  ``template`` argument, ``--template`` on the command line) and parses the built text,
  without writing any file.
* :func:`load_suspension_tolerances` finds the matching tolerance file: the one given, else
  ``<stem>.tolerances.toml`` beside the suspension file (a table's stem without its
  ``.hardpoints``), else, for a table, the tolerance file generated in memory from its
  ``[tolerances]`` section.
"""

from __future__ import annotations

import tomllib
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from macpherson.description.hardpoints import HardpointTable, load_hardpoints
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import ToleranceSpec, parse_tolerances, read_tolerance_data
from macpherson.description.urdf_format import load_spec, parse_spec
from macpherson.exceptions import FormatError, ToleranceFileError
from macpherson.resources import DEFAULT_URDF, bundled, bundled_names

__all__ = [
    "Suspension",
    "SUSPENSION_SUFFIXES",
    "bundled_suspensions",
    "resolve",
    "beside",
    "load_suspension",
    "load_suspension_tolerances",
    "suspension_tolerance_data",
]

#: How a bundled suspension's file ends: a URDF or a hardpoint table.
BUNDLED_SUFFIXES = (".urdf", ".hardpoints.toml")
#: Endings tried after a bare suspension name (``macpherson.hardpoints`` finds the table).
SUSPENSION_SUFFIXES = (*BUNDLED_SUFFIXES, ".toml")
#: Suffixes of a hardpoint table (stripped for the file names beside it).
_TABLE_SUFFIXES = (".hardpoints.toml", ".toml")


@dataclass(frozen=True)
class Suspension:
    """A suspension read from a URDF or built from a hardpoint table.

    Attributes:
        spec: The validated suspension.
        path: The file read (URDF or hardpoint table).
        table: The hardpoint table, or ``None`` for a URDF.
        template: The template the table was built with, or ``None`` for a URDF.
    """

    spec: SuspensionSpec
    path: Path
    table: HardpointTable | None = None
    template: str | None = None


def bundled_suspensions() -> list[str]:
    """Names of the bundled suspensions (``macpherson``, ``double_wishbone``, ...)."""
    names = set()
    for f in bundled_names():
        for suffix in BUNDLED_SUFFIXES:
            if f.endswith(suffix):
                names.add(f[: -len(suffix)])
    return sorted(names)


def _bundled_files() -> list[str]:
    from macpherson.resources import bundled_dir

    return sorted(
        p.name for p in bundled_dir().iterdir() if p.is_file() and not p.name.startswith("_")
    )


def resolve(
    source: str | Path,
    *,
    what: str = "suspension",
    suffixes=SUSPENSION_SUFFIXES,
    folders: bool = False,
) -> Path:
    """The file ``source`` names: an existing file, else a bundled file of that name.

    Args:
        source: A path, or a bare bundled name (``double_wishbone``, ``macpherson.urdf``,
            ``macpherson.variants.csv``). A folder of that name (the checkout's
            ``macpherson/`` package) does not hide the bundled name.
        what: What is looked for, for the message (``"suspension"``, ``"variants table"``).
        suffixes: Endings tried after a bare name among the bundled files.
        folders: An existing folder is returned as it is (``macpherson batch FOLDER``).

    Raises:
        FormatError: neither an existing file nor a bundled name (one line listing the
            bundled names of that kind).
    """
    p = Path(source)
    if p.is_file() or (p.exists() and (folders or not p.is_dir())):
        return p
    text = str(source)
    if p.name == text:  # a bare name, not a path into a folder
        files = set(_bundled_files())
        for cand in (text, *(text + s for s in suffixes)):
            if cand in files:
                return bundled(cand)
    if what == "suspension":
        have = bundled_suspensions()
    else:
        have = sorted(f for f in _bundled_files() if f.endswith(suffixes))
    problem = "is a folder, not a file" if p.is_dir() else "no such file"
    raise FormatError(
        f"{problem}, and no bundled {what} of that name (bundled: {', '.join(have)})",
        path=text,
    )


def beside(path: str | Path, suffix: str) -> Path:
    """``<stem><suffix>`` beside a suspension file: ``x.urdf`` -> ``x.tolerances.toml``,
    ``x.hardpoints.toml`` -> ``x.tolerances.toml`` (``suffix = ".tolerances.toml"``)."""
    p = Path(path)
    name = p.name
    for s in (".urdf", *_TABLE_SUFFIXES):
        if name.endswith(s) and len(name) > len(s):
            return p.with_name(name[: -len(s)] + suffix)
    return p.with_name(p.stem + suffix)


def is_table(path: str | Path) -> bool:
    """Whether ``path`` is read as a hardpoint table (its name ends in ``.toml``)."""
    return str(path).lower().endswith(".toml")


def load_suspension(
    source: str | Path | None = None,
    *,
    template: str | None = None,
    warn: Callable[[str], None] | None = None,
) -> Suspension:
    """Read a suspension: a URDF, or a hardpoint table built with its template.

    Args:
        source: Path, bundled name (:func:`resolve`), or ``None`` for the bundled strut.
        template: Template for a table that names none (``macpherson templates``); must agree
            with the table's ``template`` when it names one. Refused for a URDF.
        warn: Called with each plausibility warning of a table's build (one line each);
            default: issued as :class:`~macpherson.description.sanity.HardpointWarning`.

    Raises:
        FormatError: no such file or bundled name, an invalid URDF or table, no template,
            a tolerance file given as the suspension.
    """
    path = bundled(DEFAULT_URDF) if source is None else resolve(source)
    if not is_table(path):
        if template is not None:
            raise FormatError(
                f"--template {template} applies to a hardpoint table (*.toml), not to a URDF",
                path=str(path),
            )
        return Suspension(load_spec(path), path)
    from macpherson.description.sanity import HardpointWarning
    from macpherson.description.templates import build_urdf

    _refuse_tolerance_file(path)
    table = load_hardpoints(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HardpointWarning)
        text = build_urdf(table, template)
    for w in caught:
        if warn is not None and issubclass(w.category, HardpointWarning):
            warn(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    spec = parse_spec(text, path=str(path))
    return Suspension(spec, path, table, template or table.template)


def _refuse_tolerance_file(path: Path) -> None:
    """A tolerance or vehicle file named where the suspension goes: say so in one line."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return  # the table reader says what is wrong
    if "hardpoints" not in data and ("variable" in data or "limits" in data):
        raise FormatError(
            "is a tolerance file, not a suspension: give the URDF or hardpoint table first "
            "and this file with --tolerances",
            path=str(path),
        )


def _tolerance_source(susp: Suspension, path: str | Path | None) -> Path | None:
    """The tolerance file to read (None: the table's ``[tolerances]`` section).

    Raises:
        ToleranceFileError: no tolerance file and no section to make one from.
    """
    if path is not None:
        return Path(path)
    guess = beside(susp.path, ".tolerances.toml")
    if guess.is_file():
        return guess
    if susp.table is not None and susp.table.tolerances:
        return None
    extra = " and no [tolerances] section in the table" if susp.table is not None else ""
    raise ToleranceFileError(
        f"no --tolerances given and no tolerance file beside the suspension{extra}",
        path=str(guess),
    )


def _section_text(susp: Suspension) -> tuple[str, str]:
    from macpherson.description.tolerance_table import tolerance_text

    label = f"{susp.path} [tolerances]"
    return tolerance_text(susp.table, susp.spec, susp.path.name), label


def load_suspension_tolerances(susp: Suspension, path: str | Path | None = None) -> ToleranceSpec:
    """The tolerances of ``susp``: the file ``path``, else ``<stem>.tolerances.toml`` beside
    the suspension file, else (a table) its ``[tolerances]`` section, in memory.

    Raises:
        ToleranceFileError: none of these, or an invalid tolerance file.
        FormatError: an invalid ``[tolerances]`` section.
    """
    data, label = suspension_tolerance_data(susp, path)
    return parse_tolerances(data, susp.spec, path=label)


def suspension_tolerance_data(susp: Suspension, path: str | Path | None = None) -> tuple[dict, str]:
    """The decoded tolerance file of ``susp`` (found as :func:`load_suspension_tolerances`
    does) and its name, for callers that edit the nominals (``macpherson batch``).

    Raises:
        ToleranceFileError: no tolerance file, unreadable or not TOML.
        FormatError: an invalid ``[tolerances]`` section.
    """
    src = _tolerance_source(susp, path)
    if src is None:
        text, label = _section_text(susp)
        return tomllib.loads(text), label
    return read_tolerance_data(src), str(src)
