"""Tolerance files: design variables, their tolerances, and the characteristics' limit bands.

A tolerance file (TOML, ``docs/tolerances.md``) lists design variables by the URDF element they
act on and their *kind*, in engineering units. :func:`load_tolerances` validates it against
the suspension (unknown elements, nominal values that disagree with the URDF, non-positive
tolerances...) and returns a :class:`ToleranceSpec`: per variable its *components* (the
independent random numbers it stands for) and, for kinematic kinds, the
:class:`~macpherson.model.model.ParameterSite` each component is modelled by.

Distributions, sigma rules, capability and correlations are read and modelled in
:mod:`macpherson.description.tolerance_statistics` (:meth:`ToleranceSpec.random_vector`); the
Python API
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

import difflib
import math
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

import reliability as rel
from macpherson.description.spec import SuspensionSpec
from macpherson.exceptions import ModelError, ToleranceFileError
from macpherson.model.model import ParameterSite

if TYPE_CHECKING:
    from macpherson.description.tolerance_statistics import CorrelationGroup, CorrelationPair

__all__ = [
    "KINDS",
    "UNITS",
    "Variable",
    "Component",
    "Limit",
    "ToleranceSpec",
    "load_tolerances",
    "parse_tolerances",
    "limits",
]

_DEG = math.pi / 180.0
#: Engineering unit -> factor to SI.
UNITS = {"mm": 1e-3, "deg": _DEG, "N/mm": 1e3, "N mm/deg": 1e-3 / _DEG}
#: kind -> (unit expected, number of components, kinematic?)
KINDS = {
    "length": ("mm", 1, True),
    "position": ("mm", 1, True),
    "ball_clearance": ("mm", 3, True),
    "cylindrical_radial_clearance": ("mm", 2, True),
    "cylindrical_conical_clearance": ("deg", 2, True),
    "bushing_radial": ("N/mm", 1, False),
    "bushing_axial": ("N/mm", 1, False),
    "bushing_conical": ("N mm/deg", 1, False),
    "bushing_torsional": ("N mm/deg", 1, False),
}
#: bushing kind -> (translational?, axes)
BUSHING_AXES = {
    "bushing_radial": (True, (0, 1)),
    "bushing_axial": (True, (2,)),
    "bushing_conical": (False, (0, 1)),
    "bushing_torsional": (False, (2,)),
}
_AXES = {"x": 0, "y": 1, "z": 2}
#: Keys a tolerance file may hold, per level.
TOP_KEYS = (
    "suspension",
    "sigma_rule",
    "cpk",
    "compare_with_paper",
    "limits",
    "correlation",
    "variable",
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


def nearest(word: str, valid) -> str:
    """``" (did you mean 'x'?)"`` for the nearest valid key, or ``""``."""
    best = difflib.get_close_matches(str(word), list(valid), n=1, cutoff=0.6)
    return f" (did you mean '{best[0]}'?)" if best else ""


def refuse_unknown_keys(table: dict, valid, where: str, fail) -> None:
    """Raise ``fail(message)`` for the first key of ``table`` not in ``valid``, suggesting
    the nearest valid one (a misspelled key would otherwise be ignored silently)."""
    for key in table:
        if key not in valid:
            raise fail(
                f"unknown key '{key}' in {where}{nearest(key, valid)} (valid: {', '.join(valid)})"
            )


def is_number(val) -> bool:
    return isinstance(val, int | float) and not isinstance(val, bool) and math.isfinite(val)


@dataclass(frozen=True)
class Component:
    """One independent random number of a variable.

    Attributes:
        variable: Index of its variable.
        name: e.g. ``"ball_B_clearance[x]"``.
        site: Parameter site for kinematic kinds (``None`` for stiffness); ``extra_sites``
            the further ones of a hardpoint coordinate (moved by the same value).
        bushing: Bushing name for stiffness kinds; ``translational``/``axes`` which stiffness
            entries the variable scales.
    """

    variable: int
    name: str
    site: ParameterSite | None = None
    bushing: str | None = None
    translational: bool = True
    axes: tuple[int, ...] = ()
    extra_sites: tuple[ParameterSite, ...] = ()

    @property
    def sites(self) -> tuple[ParameterSite, ...]:
        """Every parameter site of the component (a hardpoint coordinate has one per bound
        entity, all at the component's value)."""
        return () if self.site is None else (self.site, *self.extra_sites)


@dataclass(frozen=True)
class Variable:
    """A design variable of the tolerance file (values in its engineering ``unit``)."""

    name: str
    label: str
    kind: str
    element: str
    unit: str
    nominal: float
    tolerance: float
    components: tuple[int, ...]
    cost_weight: float = 1.0
    distribution: str = "normal"
    tolerance_min: float | None = None
    tolerance_max: float | None = None
    sigma_rule: float | None = None
    cpk: float | None = None
    low: float | None = None
    high: float | None = None

    @property
    def factor(self) -> float:
        """SI value of one file unit."""
        return UNITS[self.unit]

    @property
    def kinematic(self) -> bool:
        return KINDS[self.kind][2]

    def bounds(self, tolerance: float | None = None) -> tuple[float, float]:
        """Truncation bounds of a ``truncated_normal`` variable [file unit, absolute]: the
        file's ``low``/``high``, else ``nominal -+ tolerance`` (a sorted batch)."""
        t = self.tolerance if tolerance is None else float(tolerance)
        lo = self.nominal - t if self.low is None else self.low
        hi = self.nominal + t if self.high is None else self.high
        return lo, hi


@dataclass(frozen=True)
class Limit:
    """Two-sided band ``+- band`` [SI] about the nominal curve of a characteristic.

    ``unit`` is the file unit the band is written in; :attr:`band_file` is the band in it and
    :meth:`from_file_units` builds a limit from it (``Limit.from_file_units("toe", 0.2)``).
    """

    characteristic: str
    band: float
    unit: str

    @classmethod
    def from_file_units(cls, characteristic: str, band: float, unit: str | None = None) -> Limit:
        """The limit ``+- band`` [the characteristic's file unit, e.g. deg for toe].

        Raises:
            ToleranceFileError: unknown characteristic, band not finite and > 0, wrong unit.
        """
        from macpherson.characteristics.registry import CHARACTERISTICS

        if characteristic not in CHARACTERISTICS:
            raise ToleranceFileError(
                f"no characteristic '{characteristic}'{nearest(characteristic, CHARACTERISTICS)}"
                f" (known: {', '.join(CHARACTERISTICS)})"
            )
        ch = CHARACTERISTICS[characteristic]
        if not is_number(band) or not band > 0:
            raise ToleranceFileError(
                f"{characteristic}: band = {band!r} must be positive (valid: a finite number "
                f"> 0 {ch.unit})"
            )
        if unit is not None and unit != ch.unit:
            raise ToleranceFileError(f"{characteristic}: unit = '{unit}', expected '{ch.unit}'")
        return cls(characteristic, float(band) / ch.factor, ch.unit)

    @property
    def band_file(self) -> float:
        """The band in :attr:`unit` (the file's unit)."""
        from macpherson.characteristics.registry import CHARACTERISTICS

        return self.band * CHARACTERISTICS[self.characteristic].factor

    def __repr__(self) -> str:
        return f"Limit({self.characteristic!r}, band=+-{self.band_file:.6g} {self.unit})"


def limits(**bands: float) -> tuple[Limit, ...]:
    """Limits by characteristic name in file units: ``limits(toe=0.2, camber=0.1)`` (deg)."""
    return tuple(Limit.from_file_units(name, band) for name, band in bands.items())


@dataclass(frozen=True)
class ToleranceSpec:
    """A validated tolerance file."""

    path: str
    variables: tuple[Variable, ...]
    components: tuple[Component, ...]
    limits: tuple[Limit, ...]
    sigma_rule: float = 3.0
    paper_reference: bool = False
    cpk: float = 1.0
    groups: tuple[CorrelationGroup, ...] = ()
    pairs: tuple[CorrelationPair, ...] = ()

    @property
    def parameter_sites(self) -> tuple[ParameterSite, ...]:
        return tuple(s for c in self.components for s in c.sites)

    def site_matrix(self) -> np.ndarray:
        """(n_sites, n_components) 0/1 matrix: which component's value each parameter site
        (``parameter_sites`` order) takes; a component's design derivative is the sum of its
        sites' columns."""
        cols = [k for k, c in enumerate(self.components) for _ in c.sites]
        m = np.zeros((len(cols), len(self.components)))
        m[np.arange(len(cols)), cols] = 1.0
        return m

    @property
    def names(self) -> list[str]:
        return [v.name for v in self.variables]

    def sigma_factor(self) -> np.ndarray:
        """``T / sigma`` of every variable: its sigma rule (else the file's) times its
        capability ``cpk`` (else the file's): ``T = k Cpk sigma``."""
        return np.array(
            [
                (self.sigma_rule if v.sigma_rule is None else v.sigma_rule)
                * (self.cpk if v.cpk is None else v.cpk)
                for v in self.variables
            ]
        )

    def _tolerances(self, tolerances: np.ndarray | None) -> np.ndarray:
        t = np.array([v.tolerance for v in self.variables]) if tolerances is None else tolerances
        return np.asarray(t, float)

    def sigma(self, tolerances: np.ndarray | None = None) -> np.ndarray:
        """Scale ``sigma = T / (k Cpk)`` of every *component* [SI] (``tolerances`` in file
        units, per variable; default: the file's): the standard deviation of a normal,
        uniform or lognormal variable, the parent normal's of a truncated one, the Rayleigh
        scale (a uniform ball's radius is ``T`` itself)."""
        f = np.array([v.factor for v in self.variables])
        k = self.sigma_factor()
        per_var = self._tolerances(tolerances) * f / k
        return per_var[[c.variable for c in self.components]]

    @property
    def component_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.components)

    @property
    def is_independent(self) -> bool:
        """No correlation table."""
        return not (self.groups or self.pairs)

    def correlation_matrix(self) -> np.ndarray:
        """Normal-score correlation of the components (n_components, n_components), from
        the ``[correlation]`` groups and pairs (identity without them)."""
        from macpherson.description.tolerance_statistics import correlation_matrix

        return correlation_matrix(self)

    def nominal_values(self) -> np.ndarray:
        """Nominal value of every component [SI]: 0 for the kinematic offsets, the file's
        rate for stiffness."""
        return np.array(
            [
                0.0 if (v := self.variables[c.variable]).kinematic else v.nominal * v.factor
                for c in self.components
            ]
        )

    def random_vector(
        self, tolerances: np.ndarray | None = None, *, nominal: np.ndarray | None = None
    ) -> rel.RandomVector:
        """The components as a :class:`reliability.RandomVector` [SI], with the copula.

        Kinematic offsets are centred on 0, bushing rates on their nominal value
        (``nominal``: the components' nominal values, e.g. ``DesignMap.nominal``; default
        from the file). Per variable, with ``sigma`` from :meth:`sigma`: ``normal``;
        ``uniform`` of the same sigma (``+- sqrt(3) sigma``; ``sigma_rule = "uniform"`` makes
        it ``+- T``); ``lognormal`` of the same mean and sigma (rates); ``truncated_normal``:
        ``N(mean, sigma)`` restricted to ``[low, high]`` (default ``nominal -+ T``);
        ``uniform_ball``: uniform in the ball of radius ``T`` (a clearance); ``rayleigh``:
        isotropic, magnitude Rayleigh of scale sigma.

        Args:
            tolerances: Tolerances in file units, per variable (default: the file's).
        """
        from macpherson.description.tolerance_statistics import random_vector

        return random_vector(self, tolerances, nominal)

    def variable(self, name: str) -> Variable:
        """The variable called ``name``.

        Raises:
            ToleranceFileError: no such variable (the nearest name suggested).
        """
        for v in self.variables:
            if v.name == name:
                return v
        raise ToleranceFileError(
            f"no variable '{name}'{nearest(name, self.names)} (variables: {', '.join(self.names)})",
            path=self.path,
        )

    def with_tolerance(self, name: str, value: float) -> ToleranceSpec:
        """A copy with variable ``name``'s tolerance set to ``value`` [its file unit].

        Raises:
            ToleranceFileError: unknown variable, value not finite and > 0, or outside the
                variable's ``tolerance_min``/``tolerance_max``.
        """
        v = self.variable(name)
        if not is_number(value) or not value > 0:
            raise ToleranceFileError(
                f"tolerance = {value!r} {v.unit} must be positive (valid: > 0 {v.unit})",
                path=self.path,
                variable=name,
            )
        for bound, ok in (
            (v.tolerance_min, lambda b: value >= b),
            (v.tolerance_max, lambda b: value <= b),
        ):
            if bound is not None and not ok(bound):
                raise ToleranceFileError(
                    f"tolerance = {value} {v.unit} is outside [{v.tolerance_min}, "
                    f"{v.tolerance_max}] {v.unit} (tolerance_min/tolerance_max)",
                    path=self.path,
                    variable=name,
                )
        new = replace(v, tolerance=float(value))
        return replace(self, variables=tuple(new if w.name == name else w for w in self.variables))

    def with_limits(self, new: Iterable[Limit]) -> ToleranceSpec:
        """A copy with these limits (e.g. ``tol.with_limits(limits(toe=0.15))``) replacing
        those of the same characteristics."""
        new = tuple(new)
        names = {lim.characteristic for lim in new}
        return replace(
            self, limits=tuple(x for x in self.limits if x.characteristic not in names) + new
        )

    def select(self, names: Iterable[str]) -> ToleranceSpec:
        """A copy with only the variables ``names`` (in the file's order); the correlation
        restricted to them. The other variables stay at nominal.

        Raises:
            ToleranceFileError: an unknown name, or nothing selected.
        """
        from macpherson.description.tolerance_statistics import select

        return select(self, names)

    def exclude(self, names: Iterable[str]) -> ToleranceSpec:
        """A copy without the variables ``names`` (see :meth:`select`)."""
        drop = set(names)
        for n in drop:
            self.variable(n)
        return self.select(v.name for v in self.variables if v.name not in drop)

    def component_matrix(self) -> np.ndarray:
        """(n_variables, n_components) 0/1 matrix mapping components to their variable."""
        m = np.zeros((len(self.variables), len(self.components)))
        for j, c in enumerate(self.components):
            m[c.variable, j] = 1.0
        return m

    def limit(self, name: str) -> Limit:
        for lim in self.limits:
            if lim.characteristic == name:
                return lim
        raise KeyError(name)

    def require_limits(self, names: tuple[str, ...] | list[str] = ()) -> None:
        """Check that the file has a ``[limits]`` table (and a band for each of ``names``):
        the reliability methods and the optimization need them.

        Raises:
            ToleranceFileError: one line naming the file and what is missing.
        """
        if not self.limits:
            raise ToleranceFileError(
                "no [limits] table: reliability needs a limit band per characteristic, e.g. "
                '[limits] toe = { band = 0.2, unit = "deg" } (docs/tolerances.md)',
                path=self.path,
            )
        have = {lim.characteristic for lim in self.limits}
        missing = [n for n in names if n not in have]
        if missing:
            raise ToleranceFileError(
                f"[limits] has no band for {', '.join(missing)} (has: {', '.join(sorted(have))})",
                path=self.path,
            )


def _tup(v) -> tuple[float, float, float]:
    return tuple(float(x) for x in v)


def _perpendicular(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``u`` to a right-handed orthonormal basis (e1 close to
    the x or y axis)."""
    u = u / np.linalg.norm(u)
    ref = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ u) * u
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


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
    joints = {j.name: j for j in spec.joints}
    closures = {c.name: c for c in spec.closures}
    bushings = {b.name: b for b in spec.bushings}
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
        f = UNITS[unit]
        vi = len(variables)
        comps: list[Component] = []

        def closure_side(el: str) -> tuple[str, str, tuple, str]:
            cname, _, side = el.partition(":")
            if cname not in closures or side not in ("A", "B"):
                raise fail(
                    f"element = '{el}' is not '<ball_constraint>:A' or ':B' (closures: "
                    f"{', '.join(closures) or 'none'})",
                    name,
                )
            c = closures[cname]
            return (
                cname,
                side,
                (c.p_ap if side == "A" else c.p_bq),
                (c.body_a if side == "A" else c.body_b),
            )

        def joint_of(el: str, types: tuple[str, ...] | None = None):
            if el not in joints:
                raise fail(f"element = '{el}' is not a joint (joints: {', '.join(joints)})", name)
            j = joints[el]
            if types and j.type not in types:
                raise fail(f"joint '{el}' is {j.type}; kind '{kind}' needs {'/'.join(types)}", name)
            return j

        def check_nominal(model_value: float) -> None:
            # the paper prints lengths to 0.01 mm: accept its rounding, nothing coarser
            slack = 0.005 if unit == "mm" else 0.0
            if abs(model_value - nominal) > 1e-6 * max(1.0, abs(nominal)) + slack:
                raise fail(
                    f"nominal = {nominal} {unit} but the suspension file has "
                    f"{model_value:.6g} {unit}",
                    name,
                )

        if kind == "length":
            cname, side, p, _ = closure_side(element)
            p = np.asarray(p, float)
            check_nominal(float(np.linalg.norm(p)) / f)
            comps.append(
                Component(
                    vi,
                    name,
                    ParameterSite(
                        name, f"closure:{cname}:{side}", "prismatic", _tup(p / np.linalg.norm(p))
                    ),
                )
            )
        elif kind == "position" and element.startswith("hardpoint:"):
            comp = rv.get("component")
            if comp not in _AXES:
                raise fail(f"component = {comp!r} must be 'x', 'y' or 'z'", name)
            from macpherson.description.hardpoint_binding import bind_hardpoint

            hname = element[len("hardpoint:") :]
            have = [h.name for h in spec.hardpoints]
            if hname not in have:
                raise fail(
                    f"element = '{element}': no sus:hardpoint '{hname}'{nearest(hname, have)} "
                    f"(hardpoints: {', '.join(have) or 'none'})",
                    name,
                )
            try:
                binding = bind_hardpoint(spec, hname)
            except ModelError as exc:
                raise fail(f"element = '{element}': {exc}", name) from None
            check_nominal(binding.point[_AXES[comp]] / f)
            axis = np.zeros(3)
            axis[_AXES[comp]] = 1.0
            sites = binding.sites(name, axis)
            comps.append(Component(vi, name, sites[0], extra_sites=sites[1:]))
        elif kind == "position":
            comp = rv.get("component")
            if comp not in _AXES:
                raise fail(f"component = {comp!r} must be 'x', 'y' or 'z'", name)
            j = joint_of(element)
            check_nominal(j.xyz[_AXES[comp]] / f)
            axis = np.zeros(3)
            axis[_AXES[comp]] = 1.0
            comps.append(
                Component(
                    vi, name, ParameterSite(name, f"joint:{element}", "prismatic", _tup(axis))
                )
            )
        elif kind == "ball_clearance":
            check_nominal(0.0)
            target = (
                f"closure:{closure_side(element)[0]}:{element[-1]}"
                if ":" in element
                else f"joint:{joint_of(element).name}"
            )
            for ax, i in _AXES.items():
                e = np.zeros(3)
                e[i] = 1.0
                comps.append(
                    Component(
                        vi,
                        f"{name}[{ax}]",
                        ParameterSite(f"{name}[{ax}]", target, "prismatic", _tup(e)),
                    )
                )
        elif kind in ("cylindrical_radial_clearance", "cylindrical_conical_clearance"):
            check_nominal(0.0)
            j = joint_of(element, ("prismatic",))
            u = pin.rpy.rpyToMatrix(*j.rpy) @ np.asarray(j.axis)  # in the parent link frame
            e1, e2 = _perpendicular(u)
            ptype = "prismatic" if kind == "cylindrical_radial_clearance" else "revolute"
            for tag, e in (("1", e1), ("2", e2)):
                comps.append(
                    Component(
                        vi,
                        f"{name}[{tag}]",
                        ParameterSite(f"{name}[{tag}]", f"joint:{element}", ptype, _tup(e)),
                    )
                )
        else:
            if element not in bushings:
                raise fail(
                    f"element = '{element}' is not a bushing (bushings: "
                    f"{', '.join(bushings) or 'none'})",
                    name,
                )
            trans, axes = BUSHING_AXES[kind]
            b = bushings[element]
            k = b.force_stiffness if trans else b.torque_stiffness
            vals = {round(k[a] / f, 6) for a in axes}
            if len(vals) != 1:
                raise fail(
                    f"bushing '{element}' has different stiffness on the axes {axes} "
                    f"({[k[a] / f for a in axes]} {unit}): one variable cannot scale "
                    "them together",
                    name,
                )
            check_nominal(k[axes[0]] / f)
            comps.append(Component(vi, name, None, element, trans, axes))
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
