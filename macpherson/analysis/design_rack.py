"""Reliability constraints over rack travel of the geometry design (``[[rack_reliability]]``
tables of the design problem, :class:`~macpherson.description.design_targets.RackReliability`):
the constrained rows (table, characteristic, rack position), the steering events that give
their values and exact sensitivities, and the minima reported per table and characteristic.
The constraints themselves are the MVFO ones of :class:`~macpherson.analysis.design_setup.
DesignSetup` (the same variance form) with the second order at the steered equilibria
(:meth:`~macpherson.analysis.design_geometry.DesignGeometry.rack_second_order`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from macpherson.description.design_problem import DesignProblem
from macpherson.description.design_targets import RACK_ONLY, RACK_TARGETS
from macpherson.events.steering import steering_sensitivities, steering_sweep
from macpherson.exceptions import ModelError
from reliability.results import freeze_fields

__all__ = ["RackRows", "rack_reliability_sweeps", "rack_rows"]

_MM = 1e-3


@dataclass(frozen=True)
class RackRows:
    """The rows of the reliability constraints over rack travel.

    Attributes:
        tables: Per table: (characteristics, rack positions [m], wheel travel [m]).
        rows: Per row: (table index, characteristic, rack position [mm], wheel travel [mm]),
            table by table, characteristic by characteristic, rack position by position.
        band: (n_rows,) half-widths of the rows' limit bands [SI].
    """

    tables: tuple[tuple[tuple[str, ...], np.ndarray, float], ...]
    rows: tuple[tuple[int, str, float, float], ...]
    band: np.ndarray

    def __post_init__(self) -> None:
        freeze_fields(self)

    def minima(self, r: np.ndarray) -> dict[str, tuple[float, float]]:
        """``"<characteristic> #k"`` (k: the table) -> (the minimum of the rows' reliability
        ``r`` over its rack positions, its rack position [mm])."""
        out: dict[str, tuple[float, float]] = {}
        for i, (k, n, x, _) in enumerate(self.rows):
            key = f"{n} #{k + 1}"
            if key not in out or r[i] < out[key][0]:
                out[key] = (float(r[i]), x)
        return out


def rack_rows(problem: DesignProblem, names: tuple[str, ...], tol, label: str) -> RackRows:
    """The rows of ``problem``'s ``[[rack_reliability]]`` tables (a table without
    characteristics takes ``names``, the ``[reliability]`` ones), with the bands of the
    tolerance data ``tol`` (read from ``label``).

    Raises:
        ModelError: a characteristic without a band in the tolerance file's ``[limits]`` or
            that the steering event does not have.
    """
    have = [lim.characteristic for lim in tol.limits]
    tables, rows = [], []
    for k, rr in enumerate(problem.rack_reliability):
        rn = rr.names or names
        bad = [n for n in rn if n not in have or n not in RACK_TARGETS or n in RACK_ONLY]
        if bad:
            raise ModelError(
                f"{problem.path}: [[rack_reliability]] #{k + 1}: '{bad[0]}' has no band in "
                f"{label} [limits] or is not a characteristic of the steering event "
                f"(valid: {', '.join(n for n in have if n in RACK_TARGETS)})"
            )
        tables.append((tuple(rn), rr.rack_mm * _MM, rr.travel_mm * _MM))
        rows += [(k, n, float(x), rr.travel_mm) for n in rn for x in rr.rack_mm]
    band = np.array([tol.limit(n).band for _, n, _, _ in rows])
    return RackRows(tuple(tables), tuple(rows), band)


def rack_reliability_sweeps(
    sm, tol, tables, *, where: str
) -> list[tuple[dict, dict, np.ndarray, np.ndarray]]:
    """The steering event of every table (:attr:`RackRows.tables`) on the design model
    ``sm`` (tolerance data ``tol``) with its exact sensitivities (eq. 15 at every steered
    equilibrium, :func:`~macpherson.events.steering.steering_sensitivities`).

    Returns:
        Per table: (values by characteristic (n_rack,) [SI], sensitivities by characteristic
        (n_rack, n_components), steered ``q`` (n_rack, nq), ``lam`` (n_rack, m)).
    """
    out = []
    for k, (names, rack, travel) in enumerate(tables):
        try:
            st = steering_sweep(sm, rack, travel=travel)
        except ModelError as exc:
            raise ModelError(f"{where}: [[rack_reliability]] #{k + 1}: {exc}") from None
        sens = steering_sensitivities(sm, tol, st)
        q = np.array([e.q for e in st.equilibria])
        lam = np.array([e.lam for e in st.equilibria])
        out.append(
            ({n: np.asarray(st.values[n]) for n in names}, {n: sens[n] for n in names}, q, lam)
        )
    return out
