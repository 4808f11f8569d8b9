"""One evaluated design of the geometry design (:mod:`macpherson.analysis.design`): its
objective and targets, minimum reliabilities over the travel (and over rack travel), cost,
hardpoints, curves and tolerances, as the JSON and the report show them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from macpherson.characteristics.features import CHARACTERISTICS
from macpherson.description.hardpoint_binding import hardpoint_position
from reliability.results import freeze_fields

if TYPE_CHECKING:  # pragma: no cover - typing only (design_setup imports this module)
    from macpherson.analysis.design_setup import DesignSetup

__all__ = ["DesignPoint", "design_point"]

_MM = 1e-3


@dataclass(frozen=True)
class DesignPoint:
    """One evaluated design.

    Attributes:
        moves_mm: Design-variable moves (n_variables,) [mm].
        tolerances: Tolerances (file units) by variable name.
        objective: ``f`` (module docstring) [unit^2].
        targets: Per target: RMS deviation [unit] (key ``"<characteristic> #k"``).
        min_reliability: Characteristic -> (MVFO minimum over the positions, travel [mm]).
        cost: Eq. 34's cost of the tolerances.
        hardpoints_mm: Hardpoint -> vehicle-frame position [mm].
        curves: Characteristic -> values at the problem's positions [unit].
        reliability: Characteristic -> reliability at the positions (MVFO, or FORM).
        rack_curves: Steer-range target ``"<characteristic> #k"`` -> its values at the
            target's rack positions [unit] (the change from rack 0 if the target's).
        rack_reliability: ``"<characteristic> #k"`` of the ``[[rack_reliability]]`` table k ->
            (MVFO minimum over its rack positions, rack position [mm]).
    """

    moves_mm: np.ndarray
    tolerances: dict[str, float]
    objective: float
    targets: dict[str, float]
    min_reliability: dict[str, tuple[float, float]]
    cost: float
    hardpoints_mm: dict[str, tuple[float, float, float]]
    curves: dict[str, np.ndarray] = field(repr=False)
    reliability: dict[str, np.ndarray] = field(repr=False)
    rack_curves: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    rack_reliability: dict[str, tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        freeze_fields(self)


def design_point(setup: DesignSetup, z: np.ndarray) -> DesignPoint:
    """The design of ``setup`` (a :class:`~macpherson.analysis.design_setup.DesignSetup`) at
    the decision variables ``z``, evaluated."""
    h, T = setup.split(z)
    f, _, rms = setup.objective(np.asarray(z, float))
    r = setup.reliability(h, T)
    grid = setup.problem.travel_mm
    spec, _ = setup.geometry(h)
    ev = setup.evaluate(h)
    curves = {
        n: ev.values[n] * CHARACTERISTICS[n].factor
        for n in dict.fromkeys(setup.names + setup.target_names)
    }
    return DesignPoint(
        moves_mm=h.copy(),
        tolerances=dict(zip(setup.tol0.names, map(float, T), strict=True)),
        objective=float(f),
        targets=rms,
        min_reliability={
            n: (float(r[i].min()), float(grid[int(np.argmin(r[i]))]))
            for i, n in enumerate(setup.names)
        },
        cost=float(np.sum(setup.weights / T)),
        hardpoints_mm={
            hp.name: tuple(float(x) for x in hardpoint_position(spec, hp.name) / _MM)
            for hp in spec.hardpoints
        },
        curves=curves,
        reliability={n: r[i] for i, n in enumerate(setup.names)},
        rack_curves={
            f"{t.characteristic} #{k + 1}": setup.target_curve(ev, k)[0]
            for k, t in enumerate(setup.problem.targets)
            if t.axis == "rack"
        },
        rack_reliability=setup.rack_minima(h, T),
    )
