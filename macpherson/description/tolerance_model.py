"""The tolerance model: design variables, their independent random components, the
characteristics' limit bands, and :class:`ToleranceSpec`, which holds them all (values in the
file's engineering units, with their SI factors). Read from a tolerance file by
:func:`macpherson.description.tolerances.load_tolerances`."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

import reliability as rel
from macpherson.description.keys import is_number, nearest
from macpherson.description.parameter_site import ParameterSite
from macpherson.exceptions import ToleranceFileError

if TYPE_CHECKING:
    from macpherson.description.tolerance_statistics import CorrelationGroup, CorrelationPair

__all__ = [
    "UNITS",
    "KINDS",
    "BUSHING_AXES",
    "Component",
    "Variable",
    "Limit",
    "limits",
    "ToleranceSpec",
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
