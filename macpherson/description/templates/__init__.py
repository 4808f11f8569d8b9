"""Installed suspension templates: hardpoint table -> URDF (``sus:`` format).

``TEMPLATES`` maps a template's name to its :class:`~.base.Template`; :func:`build_urdf`
checks a table against a template (required and unknown points, bushings, spring, rack, the
plausibility checks of :mod:`macpherson.description.sanity`), writes the URDF text and reads
it back with :func:`macpherson.description.urdf_format.parse_spec`, so what it returns always loads.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from macpherson.description.hardpoints import HardpointTable, suggest
from macpherson.description.sanity import check_table
from macpherson.description.templates import (
    double_wishbone,
    macpherson,
    multilink,
    semi_trailing_arm,
)
from macpherson.description.templates.base import Point, Template
from macpherson.exceptions import FormatError

__all__ = ["TEMPLATES", "Point", "Template", "get_template", "build_urdf"]

TEMPLATES: MappingProxyType = MappingProxyType(
    {
        t.name: t
        for t in (
            macpherson.TEMPLATE,
            double_wishbone.TEMPLATE,
            multilink.TEMPLATE,
            semi_trailing_arm.TEMPLATE,
        )
    }
)


def get_template(name: str) -> Template:
    """The template called ``name``.

    Raises:
        FormatError: no such template (the nearest name is suggested).
    """
    if name not in TEMPLATES:
        raise FormatError(
            f"unknown template '{name}'{suggest(name, tuple(TEMPLATES))}",
            path="<command line>",
            element="template",
        )
    return TEMPLATES[name]


def _check_against(table: HardpointTable, t: Template) -> None:
    def fail(key: str, msg: str) -> FormatError:
        return FormatError(msg, path=table.path, element=key)

    need = t.hardpoint_names
    for k in table.points:
        if k not in need:
            raise fail(
                f"hardpoints.{k}",
                f"template '{t.name}' has no hardpoint '{k}'{suggest(k, need)}",
            )
    for k in need:
        if k not in table.points:
            raise fail(f"hardpoints.{k}", f"missing hardpoint '{k}' (template '{t.name}')")
    for k in table.bushings:
        if k not in t.bushings:
            raise fail(
                f"bushings.{k}", f"template '{t.name}' has no bushing '{k}'{suggest(k, t.bushings)}"
            )
    for k in t.bushings:
        if k not in table.bushings:
            raise fail(
                f"bushings.{k}",
                f"missing table [bushings.{k}] (radial, axial [N/mm], conical, torsional "
                "[N mm/deg])",
            )
    for k in table.universals:
        if k not in t.universals:
            raise fail(
                f"universal.{k}",
                f"template '{t.name}' takes no universal-joint axes for '{k}'"
                + (suggest(k, t.universals) if t.universals else ""),
            )
    if table.spring is None:
        raise fail("spring", f"missing table [spring] (template '{t.name}')")
    if table.spring.on is not None and table.spring.on not in t.spring_on:
        raise fail(
            "spring.on",
            f"on = '{table.spring.on}' is not a link the spring can sit on in template "
            f"'{t.name}' (valid: {', '.join(t.spring_on)})",
        )
    if t.steering is True and table.rack is None:
        raise fail("rack", f"missing table [rack] (template '{t.name}' steers)")
    if t.steering is False and table.rack is not None:
        raise fail("rack", f"template '{t.name}' has no steering: remove [rack]")


def _check_stops(table: HardpointTable, t: Template) -> None:
    """A stop's ``on`` is one of the template's spring links; a named body end is a body
    point of the template, a named suspension end is not; the ends are at least 1 mm apart
    and a bump stop's clearance is below their distance."""

    def fail(key: str, msg: str) -> FormatError:
        return FormatError(msg, path=table.path, element=key)

    body = {p.name: p.body for p in t.points}
    for name, st in table.stops.items():
        where = f"bump_stops.{name}"
        if st.on is not None and st.on not in t.spring_on:
            raise fail(
                f"{where}.on",
                f"on = '{st.on}' is not a link a stop can act on in template '{t.name}' "
                f"(valid: {', '.join(t.spring_on)})",
            )
        for key, end in (("upper", st.upper), ("lower", st.lower)):
            if isinstance(end, str) and (body.get(end) == "chassis") != (key == "upper"):
                on = "the body" if key == "upper" else f"the {st.on or t.spring_on[0]}"
                raise fail(
                    f"{where}.{key}",
                    f"{key} = '{end}' is {'not ' if key == 'upper' else ''}a body point of "
                    f"template '{t.name}': the {key} end is on {on}",
                )
        length = float(np.linalg.norm(np.subtract(*table.stop_ends(name))))
        if length < 1e-3:
            raise fail(where, f"the ends are {length * 1e3:.4g} mm apart: a stop needs >= 1 mm")
        if st.stop == "bump" and not st.clearance < length:
            mm = 1e-3 if table.unit == "mm" else 1.0
            u = table.unit
            raise fail(
                f"{where}.clearance",
                f"clearance = {st.clearance / mm:.6g} {u} is out of range (a bump stop's must "
                f"be in [0, {length / mm:.6g}) {u}: below the ends' design distance)",
            )


def build_urdf(table: HardpointTable, template: str | None = None) -> str:
    """URDF text of ``table`` built with ``template`` (default: the table's ``template``).

    Raises:
        FormatError: no template named, a mismatch between the table and the template, an
            implausible table, or a generated file that does not load (a bug).
    """
    from macpherson.description.urdf_format import parse_spec

    name = template or table.template
    if name is None:
        raise FormatError(
            f"no template given and the table names none (templates: {', '.join(TEMPLATES)})",
            path=table.path,
            element="template",
        )
    if template and table.template and template != table.template:
        raise FormatError(
            f"template = '{table.template}' in the table, but '{template}' was asked for",
            path=table.path,
            element="template",
        )
    t = get_template(name)
    _check_against(table, t)
    check_table(table, t)
    _check_stops(table, t)
    text = t.build(table)
    parse_spec(text, path=f"<{t.name} from {table.path}>")
    return text
