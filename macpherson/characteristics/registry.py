"""The characteristic registry: every characteristic defined once.

A :class:`Characteristic` holds what every part of the toolkit needs to know about one
quantity read off an equilibrium: its name, engineering unit and factor from SI, its output
key, its sign convention, its kind, its formula and how its gradient is obtained, and, for
the computed ones, the function that evaluates it. Every list of characteristics (the
sweep's values, the sensitivities' and the travel-derivative ones), every JSON/CSV key
(:func:`column_key`), report column and viewer label is derived from :data:`CHARACTERISTICS`.

Adding a characteristic is one :func:`define` call in the module of its kind
(:mod:`~macpherson.characteristics.wheel`, :mod:`~macpherson.characteristics.steer_axis`,
:mod:`~macpherson.characteristics.screw`); see docs/architecture.md.

Sources (what the ``value`` function receives):

* ``"features"``: ``value(x, ctx)``, a function of the feature vectors ``x`` (..., 18) and the
  :class:`~macpherson.characteristics.features.FeatureContext` (real or complex: its design
  gradient is the complex step on the features chained with eq. 15).
* ``"screw"``: ``value(state)``, a function of the instant-screw state
  (:class:`~macpherson.characteristics.screw.ScrewState`: features, knuckle twist per unit
  travel, wheel rate, vehicle), differentiated by the complex step through the travel
  derivative (:func:`~macpherson.sensitivity.direct.travel_derivative_sensitivities`).
* ``"equilibrium"``: set by the solver itself (wheel load: the driving constraint's
  multiplier; wheel rate: the travel derivative); no ``value`` function.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

__all__ = [
    "CHARACTERISTICS",
    "KINDS",
    "SOURCES",
    "VIEWS",
    "Characteristic",
    "column_key",
    "define",
    "names",
    "register",
    "registered",
    "unit_key",
    "unregister",
]

#: Kind -> what it groups (the report and docs order them so).
KINDS = {
    "wheel": "wheel attitude and position (toe, camber, wheel-centre and contact-patch motion)",
    "steer_axis": "steer-axis geometry (caster, KPI, scrub radius, trail)",
    "spring": "spring length and force",
    "load": "wheel load and rate (from the equilibrium itself)",
    "screw": "instant-screw geometry (instant centres, roll centre, swing arms, gains)",
    "vehicle": "vehicle-level geometry needing vehicle data (anti-geometry, ride rate)",
}
#: Source -> what its ``value`` function receives (see the module docstring).
SOURCES = ("features", "screw", "equilibrium")
#: View -> where a characteristic tagged with it is shown (besides every JSON/CSV file, which
#: hold all of them).
VIEWS = {
    "table": "the console table of `macpherson sweep`",
    "steer": "the steering event's table and CSV (`macpherson steer`)",
    "report": "the console and JSON report of `macpherson sensitivity`",
    "summary": "the K&C summary at the design position (kc_summary, study report)",
    "viewer": "the value overlay of the viewer's animation",
}


def unit_key(unit: str) -> str:
    """The unit as it appears in a column/JSON key: ``deg`` -> ``deg``, ``N/mm`` ->
    ``N_per_mm``, ``%`` -> ``percent``, ``deg/deg`` -> ``deg_per_deg``."""
    return unit.replace(" ", "_").replace("/", "_per_").replace("%", "percent")


@dataclass(frozen=True)
class Characteristic:
    """One characteristic, defined once.

    Attributes:
        name: Identifier (``toe``, ``scrub_radius``, ...): the key of SI values in results.
        unit: Engineering unit at the interfaces (``deg``, ``mm``, ``N/mm``, ``%``, ...).
        factor: From SI to ``unit`` (value [unit] = value [SI] x factor).
        sign: Sign convention, one phrase ("toe-in positive").
        kind: One of :data:`KINDS`.
        source: One of :data:`SOURCES`: what ``value`` receives.
        formula: How it is computed, one line (for docs and reports).
        gradient: How its design gradient is obtained, one line.
        value: The evaluation function (``None`` for the ``"equilibrium"`` source).
        order: Position in reports and tables (lower first).
        needs_vehicle: Only with vehicle data (``sweep(..., vehicle=...)``).
        standard: The standard or tool whose definition it follows (docs).
        views: Where it is shown besides the files (:data:`VIEWS`).
    """

    name: str
    unit: str
    factor: float
    sign: str
    kind: str
    source: str
    formula: str
    gradient: str
    value: Callable | None = None
    order: float = 1000.0
    needs_vehicle: bool = False
    standard: str = ""
    views: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        object.__setattr__(self, "views", frozenset(self.views))
        if not self.views <= VIEWS.keys():
            raise ValueError(
                f"characteristic {self.name!r}: views {set(self.views)} not in {VIEWS}"
            )
        if self.kind not in KINDS:
            raise ValueError(f"characteristic {self.name!r}: kind {self.kind!r} not in {KINDS}")
        if self.source not in SOURCES:
            raise ValueError(
                f"characteristic {self.name!r}: source {self.source!r} not in {SOURCES}"
            )
        if (self.value is None) != (self.source == "equilibrium"):
            raise ValueError(
                f"characteristic {self.name!r}: a value function is needed exactly when the "
                "source is not 'equilibrium'"
            )

    @property
    def key(self) -> str:
        """Column/JSON name with its unit, e.g. ``toe_deg``, ``wheel_rate_N_per_mm``,
        ``anti_dive_percent`` (:func:`column_key`)."""
        return column_key(self.name)

    @property
    def label(self) -> str:
        """Axis/viewer label: ``name [unit]``."""
        return f"{self.name} [{self.unit}]"


#: Every registered characteristic by name, in report order (:func:`register` keeps the
#: order). Read it; change it only through :func:`register` / :func:`unregister`.
CHARACTERISTICS: dict[str, Characteristic] = {}


def register(ch: Characteristic) -> Characteristic:
    """Add ``ch`` to :data:`CHARACTERISTICS` (kept sorted by ``order``, then registration).

    Raises:
        ValueError: a characteristic of that name is already registered.
    """
    if ch.name in CHARACTERISTICS:
        raise ValueError(f"characteristic {ch.name!r} is already registered")
    items = sorted([*CHARACTERISTICS.values(), ch], key=lambda c: c.order)  # stable
    CHARACTERISTICS.clear()
    CHARACTERISTICS.update((c.name, c) for c in items)
    return ch


def define(
    name: str,
    unit: str,
    factor: float,
    sign: str,
    kind: str,
    formula: str,
    value: Callable | None,
    order: float,
    *,
    source: str,
    gradient: str,
    needs_vehicle: bool = False,
    standard: str = "",
    views: str = "",
) -> Characteristic:
    """Build a :class:`Characteristic` from its fields and :func:`register` it (each kind's
    module binds its ``source`` and ``gradient`` once with :func:`functools.partial`).

    Args:
        name, unit, factor, sign, kind, formula, value, order, source, gradient,
            needs_vehicle, standard: As in :class:`Characteristic`.
        views: Where it is shown, as space-separated :data:`VIEWS` names (``"table report"``).

    Returns:
        The registered characteristic.

    Raises:
        ValueError: As :class:`Characteristic` and :func:`register`.
    """
    return register(
        Characteristic(
            name,
            unit,
            factor,
            sign,
            kind,
            source,
            formula,
            gradient,
            value,
            order,
            needs_vehicle=needs_vehicle,
            standard=standard,
            views=frozenset(views.split()),
        )
    )


def unregister(name: str) -> None:
    """Remove a characteristic (e.g. a test's throwaway one)."""
    del CHARACTERISTICS[name]


@contextmanager
def registered(ch: Characteristic) -> Iterator[Characteristic]:
    """``with registered(ch):`` the characteristic exists only inside the block."""
    register(ch)
    try:
        yield ch
    finally:
        unregister(ch.name)


def names(
    *,
    source: str | None = None,
    kind: str | None = None,
    vehicle: bool | None = None,
    view: str | None = None,
) -> tuple[str, ...]:
    """Registered names in report order, optionally of one ``source``/``kind``/``view``;
    ``vehicle``: only those needing vehicle data (True) or only those not (False)."""
    return tuple(
        c.name
        for c in CHARACTERISTICS.values()
        if (source is None or c.source == source)
        and (kind is None or c.kind == kind)
        and (vehicle is None or c.needs_vehicle == vehicle)
        and (view is None or view in c.views)
    )


def column_key(name: str, *, prefix: str = "") -> str:
    """The one way a column/JSON key is built: ``prefix + name + "_" + unit_key(unit)``
    (``toe_deg``, ``kinematic_toe_deg``, ``std_camber_deg``, ``anti_dive_percent``)."""
    return f"{prefix}{name}_{unit_key(CHARACTERISTICS[name].unit)}"
