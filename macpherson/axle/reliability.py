"""Reliability of the axle's alignment specifications over parallel travel: MVFO (paper
section 4, eq. 26-31) from the exact axle sensitivities (:mod:`macpherson.axle.sensitivity`)
with both sides' tolerances as one random vector (:class:`~macpherson.axle.tolerances.
AxleToleranceSpec`: independent sides, or correlated through ``side_correlation``), and the
first-order model's whole-travel reliability.

Each axle characteristic with an ``[axle_limits]`` band (``total_toe``, ``cross_camber``,
``cross_caster``) must stay inside ``nominal +- band`` about its nominal curve, as the
corner's toe, camber and caster do (:func:`~macpherson.analysis.travel_reliability.
mvfo_curves`, the same interval event and the same first-order moments: the copula's
linear correlation, the distributions' standard deviations).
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
    """MVFO reliability of every axle characteristic with a band, at every position.

    Args:
        sens: Axle sensitivity sweep.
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
) -> tuple[AxleSensitivity, dict[str, TravelReliability]]:
    """MVFO reliability of the axle specifications over parallel travel ``travel`` [m] from
    in-memory objects: builds the axle with each side's parameter sites, sweeps the
    sensitivities and applies :func:`axle_mvfo`.

    Raises:
        ToleranceFileError: the tolerances have no ``[axle_limits]``.
    """
    atol.require_axle_limits()
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    sens = axle_sensitivity_sweep(am, atol, np.asarray(travel, float))
    return sens, axle_mvfo(sens)
