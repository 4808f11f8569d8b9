"""Tolerance files: reading and validating them (the design variables, their tolerances and
the characteristics' limit bands).

A tolerance file (TOML, ``docs/tolerances.md``) lists design variables by the URDF element they
act on and their *kind*, in engineering units. :func:`load_tolerances` validates it against
the suspension (unknown elements, nominal values that disagree with the URDF, non-positive
tolerances...) and returns a :class:`ToleranceSpec`: per variable its *components* (the
independent random numbers it stands for) and, for kinematic kinds, the
:class:`~macpherson.model.model.ParameterSite` each component is modelled by.

The model the file is read into is :mod:`macpherson.description.tolerance_model` (its names are
exported here too); which model parameters each kind of variable moves is
:mod:`macpherson.description.tolerance_sites`. Distributions, sigma rules, capability and
correlations are read and modelled in :mod:`macpherson.description.tolerance_statistics`
(:meth:`ToleranceSpec.random_vector`); the Python API
(:meth:`ToleranceSpec.with_tolerance`, :meth:`~ToleranceSpec.select`,
:meth:`~ToleranceSpec.exclude`, :func:`limits`) is in ``docs/python-api.md``.

Kinds (paper Table 2):

========================================  ===========  ===========================================
kind                                      element      components
========================================  ===========  ===========================================
``length``                                ``C:A|B``    1: closure C's point on that side moves
                                                       along the line from its link's origin
``position``                              joint        1: the joint's origin moves along
                                                       ``component`` x/y/z of the parent link
``position``                              ``hardpoint  1: the hardpoint moves along vehicle axis
                                          :<name>``    ``component`` on every entity it binds
                                                       (:mod:`macpherson.description.hardpoint_binding`)
``ball_clearance``                        joint or     3: ball centre offset in the housing
                                          ``C:A|B``    (parent link / that side's link) x, y, z
``cylindrical_radial_clearance``          prismatic    2: axis offset perpendicular to the slide
                                          joint
``cylindrical_conical_clearance``         prismatic    2: axis tilt about the two perpendicular
                                          joint        axes through the joint origin
``bushing_radial``/``_axial``/            bushing      1: stiffness along x and y / along z /
``_conical``/``_torsional``                            about x and y / about z of its frame A
========================================  ===========  ===========================================
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import reliability as rel
from macpherson.description.keys import is_number, nearest, refuse_unknown_keys
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerance_model import (
    BUSHING_AXES,
    KINDS,
    UNITS,
    Component,
    Limit,
    ToleranceSpec,
    Variable,
    limits,
)
from macpherson.description.tolerance_sites import variable_components
from macpherson.exceptions import ToleranceFileError

__all__ = [
    # the model (macpherson.description.tolerance_model)
    "KINDS",
    "UNITS",
    "BUSHING_AXES",
    "Variable",
    "Component",
    "Limit",
    "ToleranceSpec",
    "limits",
    # reading and validating a file
    "TOP_KEYS",
    "VARIABLE_KEYS",
    "LIMIT_KEYS",
    "load_tolerances",
    "parse_tolerances",
    "read_tolerance_data",
    "read_toml_text",
    "not_utf8_message",
    # key checks (macpherson.description.keys)
    "nearest",
    "refuse_unknown_keys",
    "is_number",
]

#: Keys a tolerance file may hold, per level.
TOP_KEYS = (
    "suspension",
    "sigma_rule",
    "cpk",
    "compare_with_paper",
    "limits",
    "correlation",
    "variable",
    "axle_limits",  # read by macpherson.axle.tolerances (the axle's specifications)
)
VARIABLE_KEYS = (
    "name",
    "label",
    "kind",
    "element",
    "unit",
    "nominal",
    "tolerance",
    "component",
    "cost_weight",
    "distribution",
    "tolerance_min",
    "tolerance_max",
    "sigma_rule",
    "cpk",
    "low",
    "high",
)
LIMIT_KEYS = ("band", "unit")


def parse_tolerances(data: dict, spec: SuspensionSpec, *, path: str = "<dict>") -> ToleranceSpec:
    """Validate a decoded tolerance file against a suspension.

    Raises:
        ToleranceFileError: naming the file, the variable and the offending value.
    """

    def fail(msg: str, var: str | None = None) -> ToleranceFileError:
        return ToleranceFileError(msg, path=path, variable=var)

    refuse_unknown_keys(data, TOP_KEYS, "the file's top level", fail)
    from macpherson.description.tolerance_statistics import (
        capability,
        parse_correlation,
        sigma_rule_factor,
        variable_statistics,
    )

    sigma_rule = sigma_rule_factor(data.get("sigma_rule", 3.0), fail)
    file_cpk = capability(data.get("cpk", 1.0), fail)
    suspension = data.get("suspension", "")
    if not isinstance(suspension, str):
        raise fail(f"suspension = {suspension!r} must be a string (a file name)")
    raw_vars = data.get("variable")
    if not isinstance(raw_vars, list) or not raw_vars:
        raise fail("no [[variable]] entries")
    variables: list[Variable] = []
    components: list[Component] = []
    seen = set()
    acts_on: dict[tuple, str] = {}  # (kind, element, component) -> variable name

    def one(k: int, rv) -> None:
        if not isinstance(rv, dict):
            raise fail(f"[[variable]] #{k + 1} is not a table")
        name = rv.get("name")
        if not isinstance(name, str) or not name:
            raise fail(f"[[variable]] #{k + 1} has no 'name'")
        if name in seen:
            raise fail("duplicate variable name", name)
        seen.add(name)
        refuse_unknown_keys(rv, VARIABLE_KEYS, "[[variable]]", lambda m: fail(m, name))
        for key in ("kind", "element", "unit", "nominal", "tolerance"):
            if key not in rv:
                raise fail(f"missing field '{key}'", name)
        for key in ("kind", "element", "unit", "label", "distribution", "component"):
            if key in rv and not isinstance(rv[key], str):
                raise fail(f"{key} = {rv[key]!r} must be a string", name)
        kind, element, unit = rv["kind"], rv["element"], rv["unit"]
        if kind not in KINDS:
            raise fail(f"kind = '{kind}' is unknown (kinds: {', '.join(KINDS)})", name)
        want_unit, ncomp, _ = KINDS[kind]
        if unit != want_unit:
            raise fail(f"unit = '{unit}' but kind '{kind}' is given in '{want_unit}'", name)
        if "component" in rv and kind != "position":
            raise fail(f"component = {rv['component']!r}: only kind 'position' takes one", name)
        nominal, tol = rv["nominal"], rv["tolerance"]
        for key, val in (("nominal", nominal), ("tolerance", tol)):
            if not is_number(val):
                raise fail(f"{key} = {val!r} is not a finite number (valid: a number)", name)
        if not tol > 0:
            raise fail(f"tolerance = {tol!r} {unit} must be positive (valid: > 0 {unit})", name)
        weight = rv.get("cost_weight", 1.0)
        if not is_number(weight) or not weight > 0:
            raise fail(f"cost_weight = {weight!r} must be positive (valid: finite, > 0)", name)
        bounds = []
        for key in ("tolerance_min", "tolerance_max"):
            b = rv.get(key)
            if b is not None and (not is_number(b) or not b > 0):
                raise fail(f"{key} = {b!r} must be a positive number (valid: > 0 {unit})", name)
            bounds.append(None if b is None else float(b))
        if bounds[0] is not None and bounds[0] > tol:
            raise fail(f"tolerance_min = {bounds[0]} is above tolerance = {tol}", name)
        if bounds[1] is not None and bounds[1] < tol:
            raise fail(f"tolerance_max = {bounds[1]} is below tolerance = {tol}", name)
        dist, v_rule, v_cpk, trunc = variable_statistics(
            rv, kind, unit, nominal, tol, lambda m: fail(m, name)
        )
        target = (kind, element, rv.get("component"))
        if target in acts_on:
            what = f"kind '{kind}' on element '{element}'" + (
                f" component '{target[2]}'" if target[2] else ""
            )
            raise fail(
                f"variables '{acts_on[target]}' and '{name}' are the same {what}: one "
                "manufacturing deviation listed twice would count twice; keep one"
            )
        acts_on[target] = name
        comps = variable_components(
            spec,
            name=name,
            kind=kind,
            element=element,
            unit=unit,
            nominal=nominal,
            component=rv.get("component"),
            index=len(variables),
            fail=fail,
        )
        idx = tuple(range(len(components), len(components) + len(comps)))
        assert len(comps) == ncomp
        components.extend(comps)
        variables.append(
            Variable(
                name,
                str(rv.get("label", name)),
                kind,
                element,
                unit,
                float(nominal),
                float(tol),
                idx,
                float(weight),
                dist,
                bounds[0],
                bounds[1],
                v_rule,
                v_cpk,
                trunc[0],
                trunc[1],
            )
        )

    for k, rv in enumerate(raw_vars):
        one(k, rv)

    limits = []
    raw_limits = data.get("limits", {})
    if not isinstance(raw_limits, dict):
        raise fail("[limits] must be a table")
    from macpherson.characteristics.registry import CHARACTERISTICS

    for cname, lim in raw_limits.items():
        if cname not in CHARACTERISTICS:
            raise fail(
                f"[limits] names unknown characteristic '{cname}'{nearest(cname, CHARACTERISTICS)}"
                f" (known: {', '.join(CHARACTERISTICS)})"
            )
        if not isinstance(lim, dict) or "band" not in lim:
            raise fail(f"[limits] {cname} needs {{ band = ..., unit = ... }}")
        refuse_unknown_keys(lim, LIMIT_KEYS, f"[limits] {cname}", fail)
        ch = CHARACTERISTICS[cname]
        unit = lim.get("unit", ch.unit)
        band = lim["band"]
        if not is_number(band) or not band > 0:
            raise fail(
                f"[limits] {cname}: band = {band!r} must be positive (valid: a finite number "
                f"> 0 {ch.unit})"
            )
        if unit != ch.unit:
            raise fail(f"[limits] {cname}: unit = '{unit}', expected '{ch.unit}'")
        limits.append(Limit(cname, float(band) / ch.factor, unit))
    flag = data.get("compare_with_paper", False)
    if not isinstance(flag, bool):
        raise fail(f"compare_with_paper = {flag!r} must be true or false")
    groups, pairs = parse_correlation(data.get("correlation"), variables, fail)
    out = ToleranceSpec(
        path,
        tuple(variables),
        tuple(components),
        tuple(limits),
        float(sigma_rule),
        flag,
        float(file_cpk),
        groups,
        pairs,
    )
    if not out.is_independent:
        try:
            rel.GaussianCopula(out.correlation_matrix(), out.component_names)
        except rel.InputError as exc:
            raise fail(f"[correlation]: {exc} (lower a rho or split a group)") from None
    return out


def load_tolerances(path: str | Path, spec: SuspensionSpec) -> ToleranceSpec:
    """Read and validate a tolerance file (TOML) against a suspension.

    Raises:
        ToleranceFileError: unreadable or invalid TOML, unknown names, missing fields,
            non-positive tolerances, nominal values that disagree with the suspension file.
    """
    p = Path(path)
    return parse_tolerances(read_tolerance_data(p), spec, path=str(p))


def read_tolerance_data(path: str | Path) -> dict:
    """The decoded TOML of a tolerance file (not yet checked against a suspension).

    Raises:
        ToleranceFileError: unreadable, not UTF-8, or not valid TOML (one line naming the
            file).
    """
    p = Path(path)
    try:
        return tomllib.loads(read_toml_text(p))
    except OSError as exc:
        raise ToleranceFileError(f"cannot read file ({exc.strerror})", path=str(p)) from None
    except UnicodeDecodeError as exc:
        raise ToleranceFileError(not_utf8_message(exc), path=str(p)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ToleranceFileError(f"not valid TOML ({exc})", path=str(p)) from None


def read_toml_text(path: Path) -> str:
    """A TOML file's text: TOML is UTF-8 (a leading byte-order mark is dropped).

    Raises:
        OSError, UnicodeDecodeError: as reading and decoding do.
    """
    return path.read_bytes().decode("utf-8-sig")


def not_utf8_message(exc: UnicodeDecodeError, kind: str = "TOML") -> str:
    """One line for a file that is not UTF-8 (``kind``: what such files are, e.g. "CSV")."""
    line = exc.object.count(b"\n", 0, exc.start) + 1
    return (
        f"the file is not UTF-8 (byte 0x{exc.object[exc.start]:02x} on line {line}): {kind} "
        "files must be UTF-8; save it as UTF-8"
    )
