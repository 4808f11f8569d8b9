"""Reliability of the axle's alignment specifications: MVFO (paper section 4, eq. 26-31)
from the exact axle sensitivities (:mod:`macpherson.axle.sensitivity` over parallel travel,
:mod:`macpherson.axle.roll_sensitivity` over the roll event) with both sides' tolerances as
one random vector (:class:`~macpherson.axle.tolerances.AxleToleranceSpec`: independent
sides, or correlated through ``side_correlation``), and the first-order model's
whole-range reliability.

Each axle characteristic with an ``[axle_limits]`` band (``total_toe``, ``cross_camber``,
``cross_caster`` over parallel travel; ``roll_steer`` over the roll event, its
:class:`TravelReliability` ``travel`` then the roll angles [rad]) must stay inside
``nominal +- band`` about its nominal curve, as the corner's toe, camber and caster do
(:func:`~macpherson.analysis.travel_reliability.mvfo_curves`, the same interval event and
the same first-order moments: the copula's linear correlation, the distributions' standard
deviations).
"""

from __future__ import annotations

import numpy as np

from macpherson.analysis.estimates import PointEstimate
from macpherson.analysis.travel_reliability import (
    TravelReliability,
    mvfo_curves,
    whole_travel_linear,
)
from macpherson.axle.description import AxleSpec
from macpherson.axle.roll_sensitivity import roll_steer_sensitivity
from macpherson.axle.sensitivity import (
    AxleSensitivity,
    axle_sensitivity_sweep,
    build_axle_sensitivity_model,
)
from macpherson.axle.tolerances import AxleToleranceSpec

__all__ = ["axle_mvfo", "axle_travel_reliability", "axle_whole_travel_linear"]


def axle_mvfo(
    sens: AxleSensitivity, *, tolerances: np.ndarray | None = None
) -> dict[str, TravelReliability]:
    """MVFO reliability of every axle characteristic with a band that ``sens`` has (the
    characteristics of its event), at every position.

    Args:
        sens: Axle sensitivity sweep (parallel travel) or roll-steer sensitivities (roll).
        tolerances: Tolerances in file units, per axle variable (default: the file's).

    Raises:
        ToleranceFileError: the tolerance file has no ``[axle_limits]``.
    """
    atol = sens.tolerances
    atol.require_axle_limits()
    curves = {
        lim.characteristic: (
            lim.band,
            sens.values[lim.characteristic],
            sens.gradient[lim.characteristic],
        )
        for lim in atol.axle_limits
        if lim.characteristic in sens.gradient
    }
    return mvfo_curves(atol, curves, sens.travel, tolerances=tolerances)


def axle_whole_travel_linear(
    sens: AxleSensitivity,
    tr: dict[str, TravelReliability],
    *,
    n_samples: int = 200_000,
    seed: int = 0,
) -> dict[str, PointEstimate]:
    """P(inside the band at every position) under the first-order model of the axle
    characteristics (:func:`~macpherson.analysis.travel_reliability.whole_travel_linear`
    with both sides' random vector)."""
    return whole_travel_linear(sens, tr, n_samples=n_samples, seed=seed)  # type: ignore[arg-type]


def axle_travel_reliability(
    spec: AxleSpec,
    atol: AxleToleranceSpec,
    travel: np.ndarray,
    *,
    mode: str = "compliant",
    bar: bool = True,
    roll: np.ndarray | None = None,
) -> tuple[list[AxleSensitivity], dict[str, TravelReliability]]:
    """MVFO reliability of the axle specifications from in-memory objects: builds the axle
    with each side's parameter sites, sweeps the sensitivities over parallel travel
    ``travel`` [m] (and over the roll event at ``roll`` [rad] when the file limits
    ``roll_steer``; default -3..3 deg in 0.5 deg steps) and applies :func:`axle_mvfo`.

    Returns:
        The sensitivities (parallel travel, then the roll event if limited) and the
        reliability per limited characteristic.

    Raises:
        ToleranceFileError: the tolerances have no ``[axle_limits]``.
    """
    atol.require_axle_limits()
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    sens = [axle_sensitivity_sweep(am, atol, np.asarray(travel, float))]
    if any(lim.characteristic == "roll_steer" for lim in atol.axle_limits):
        grid = np.radians(np.arange(-3.0, 3.0 + 1e-9, 0.5)) if roll is None else roll
        sens.append(roll_steer_sensitivity(am, atol, np.asarray(grid, float)))
    out: dict[str, TravelReliability] = {}
    for s in sens:
        out.update(axle_mvfo(s))
    return sens, out
