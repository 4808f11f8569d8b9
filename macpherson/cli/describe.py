"""``macpherson build``, ``macpherson templates`` and ``macpherson import-chrono``.

::

    macpherson build TEMPLATE HARDPOINTS.toml -o OUT.urdf [--tolerances-out FILE]
                     [--side left|right]
    macpherson templates
    macpherson import-chrono FILE.json -o OUT.urdf [--side left|right] [--tyre-radius MM]
                             [--hardpoints-out FILE]

:func:`add_description_parsers` adds the subcommands to the main parser of
:mod:`macpherson.cli.main`. Outputs are written whole or not at all, and only after everything
has been built and checked.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from macpherson.cli.args import add_output
from macpherson.description.sanity import HardpointWarning

__all__ = ["add_description_parsers"]


def add_description_parsers(subparsers) -> None:
    """Add ``build``, ``templates`` and ``import-chrono`` to ``subparsers``."""
    p = subparsers.add_parser(
        "build",
        help="hardpoint table (TOML, mm) -> suspension URDF with an installed template",
        description="Turn a hardpoint table (TOML, mm, vehicle coordinates) into a suspension URDF "
        "with an installed template (list them with 'macpherson templates').",
    )
    p.add_argument("template", help="template name (macpherson templates)")
    p.add_argument("hardpoints", help="hardpoint table (TOML)")
    add_output(p, "-o", "--output", required=True, metavar="OUT.urdf", help="URDF to write")
    add_output(
        p,
        "--tolerances-out",
        metavar="FILE",
        default=None,
        help="also write the tolerance file of the table's [tolerances] section, with the "
        "nominals of the built geometry",
    )
    p.add_argument(
        "--side",
        choices=("right", "left"),
        default=None,
        help="corner to build (default: the table's side; the other one is its mirror image)",
    )
    p.set_defaults(func=_cmd_build)

    p = subparsers.add_parser("templates", help="list the installed templates and their points")
    p.set_defaults(func=_cmd_templates)

    p = subparsers.add_parser(
        "import-chrono",
        help="Chrono::Vehicle suspension JSON -> suspension URDF",
        description="Import a Chrono::Vehicle JSON suspension template (MacPhersonStrut, "
        "DoubleWishbone) through a hardpoint table. Chrono's files describe the left corner "
        "(x forward, y left, z up, m); --side right (default) mirrors it.",
    )
    p.add_argument("json", help="Chrono suspension file (JSON)")
    add_output(p, "-o", "--output", required=True, metavar="OUT.urdf", help="URDF to write")
    p.add_argument("--side", choices=("right", "left"), default="right", help="default: right")
    p.add_argument(
        "--tyre-radius",
        type=float,
        default=None,
        metavar="MM",
        help="loaded tyre radius in mm (Chrono suspension files carry none; default 300)",
    )
    add_output(
        p,
        "--hardpoints-out",
        metavar="FILE",
        default=None,
        help="also write the intermediate hardpoint table (TOML, mm, project frame)",
    )
    p.set_defaults(func=_cmd_import_chrono)


def _warn_lines(command: str, caught: list) -> None:
    for w in caught:
        if issubclass(w.category, HardpointWarning):
            print(f"macpherson {command}: warning: {w.message}", file=sys.stderr)
        else:  # pragma: no cover - not ours: let Python show it
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def _built(command: str, table, template: str | None):
    from macpherson.description.templates import build_urdf
    from macpherson.description.urdf_format import parse_spec

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HardpointWarning)
        text = build_urdf(table, template)
    _warn_lines(command, caught)
    return text, parse_spec(text, path="<built>")


def _cmd_build(args: argparse.Namespace) -> int:
    from macpherson.description.hardpoints import load_hardpoints
    from macpherson.description.templates import get_template
    from macpherson.description.tolerance_table import tolerance_text
    from macpherson.output.io import write_text_atomic

    get_template(args.template)
    table = load_hardpoints(args.hardpoints)
    if args.side is not None and (args.side == "right") != (table.side > 0):
        table = table.mirrored()
    text, spec = _built("build", table, args.template)
    out = Path(args.output)
    tol = tolerance_text(table, spec, out.name) if args.tolerances_out else None
    write_text_atomic(out, text)
    print(f"# wrote {out} ({args.template}, {len(spec.joints)} joints)")
    if tol is not None:
        write_text_atomic(args.tolerances_out, tol)
        print(f"# wrote {args.tolerances_out}")
    return 0


def _cmd_templates(args: argparse.Namespace) -> int:
    from macpherson.description.templates import TEMPLATES

    for t in TEMPLATES.values():
        print(f"{t.name}: {t.summary}")
        for p in t.points:
            key = p.name if "." in p.name else f"hardpoints.{p.name}"
            print(f"  {key:<18} {p.body:<9} {p.text}")
        rack = {True: "[rack] required", False: "no steering", None: "[rack] optional"}
        bushings = ", ".join(t.bushings) or "none (ideal joints)"
        print(f"  bushings: {bushings}; spring on: {'|'.join(t.spring_on)}; {rack[t.steering]}")
    return 0


def _cmd_import_chrono(args: argparse.Namespace) -> int:
    from macpherson.description.chrono import load_chrono
    from macpherson.description.writer import table_toml
    from macpherson.exceptions import ModelError
    from macpherson.output.io import write_text_atomic

    if args.tyre_radius is not None and not args.tyre_radius > 0:
        raise ModelError(f"--tyre-radius = {args.tyre_radius} mm must be positive")
    radius = None if args.tyre_radius is None else args.tyre_radius / 1000.0
    imp = load_chrono(args.json, side=args.side, tyre_radius=radius)
    text, spec = _built("import-chrono", imp.table, imp.template)
    toml = table_toml(imp.table) if args.hardpoints_out else None
    for note in imp.notes:
        print(f"# note: {note}")
    write_text_atomic(args.output, text)
    print(f"# wrote {args.output} (Chrono {imp.chrono_template} -> {imp.template}, {args.side})")
    if toml is not None:
        write_text_atomic(args.hardpoints_out, toml)
        print(f"# wrote {args.hardpoints_out}")
    return 0
