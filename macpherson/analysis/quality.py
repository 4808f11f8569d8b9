"""Quality outputs of the tolerance analysis: ppm outside the band, Cp/Cpk, sample export.

The quality engineer's reading of the reliability results (``reliability.capability`` holds
the formulas and their intervals):

* first order, per characteristic and position (:class:`~macpherson.analysis.reliability.
  TravelReliability`): ``ppm``, ``cp``, ``cpk`` and the worst position (``min_index``);
* sampled, per characteristic and Monte Carlo position (:func:`sampled_capability`): ppm
  outside the band with its Clopper-Pearson interval (a sample that does not assemble counts
  as outside, as in :func:`~macpherson.analysis.reliability.monte_carlo_at`), ``Cp`` with its
  chi-square and ``Cpk`` with its Bissell interval (from the samples that assembled);
* the samples themselves (inputs and outputs) as CSV, or Parquet when ``pyarrow`` is
  importable (:func:`write_samples`), written whole or not at all.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

import reliability as rel
from macpherson.characteristics.registry import CHARACTERISTICS
from macpherson.exceptions import ModelError
from macpherson.output.io import write_csv, write_text_atomic

__all__ = [
    "SampledQuality",
    "sampled_capability",
    "worst_position",
    "write_samples",
    "sample_columns",
    "dataframe",
]


def dataframe(columns: Mapping[str, object]):
    """``pandas.DataFrame(columns)``.

    Raises:
        ImportError: one line, when pandas is not installed.
    """
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("to_dataframe() needs pandas: pip install pandas") from None
    return pd.DataFrame(dict(columns))


@dataclass(frozen=True)
class SampledQuality:
    """Sampled quality of one characteristic at one position.

    Attributes:
        name, travel [m]; capability: ``reliability.CapabilityResult`` of the samples that
            assembled (values in SI); ppm, ppm_low, ppm_high: outside the band with the
            Clopper-Pearson interval, failed samples counted as outside; n_samples,
            failed_samples.
    """

    name: str
    travel: float
    capability: rel.CapabilityResult
    ppm: float
    ppm_low: float
    ppm_high: float
    n_samples: int
    failed_samples: int

    @property
    def cp(self) -> float:
        return self.capability.cp

    @property
    def cpk(self) -> float:
        return self.capability.cpk


def sampled_capability(samples, *, confidence: float = 0.95) -> dict[str, list[SampledQuality]]:
    """ppm and Cp/Cpk with intervals of every characteristic at every position of a Monte
    Carlo run (``monte_carlo_at(..., return_samples=True)``).

    The intervals (Clopper-Pearson, chi-square, Bissell) assume independent samples: for a
    run with an LHS or Sobol' design they are NaN (the estimate's replicated interval,
    ``PointEstimate.ci``, is the honest one for the ppm); the point values stay.

    Raises:
        ModelError: fewer than two samples assembled at a position.
    """
    out: dict[str, list[SampledQuality]] = {}
    for k, name in enumerate(samples.names):
        lo, up = samples.limits[name]
        rows = []
        for j, s in enumerate(samples.positions):
            y = samples.outputs[:, j, k]
            ok = np.isfinite(y)
            if ok.sum() < 2:
                raise ModelError(
                    f"{name} at travel {s * 1e3:+.1f} mm: {int(ok.sum())} of {y.size} samples "
                    "assembled, too few for a capability"
                )
            cap = rel.capability_from_samples(y[ok], lo[j], up[j], confidence=confidence)
            outside = int(np.count_nonzero(~((y > lo[j]) & (y < up[j]))))
            p, p_lo, p_hi = rel.ppm_interval(outside, y.size, confidence=confidence)
            if getattr(samples, "design", "random") != "random":  # not independent samples
                nan = math.nan
                cap = replace(cap, ppm_low=nan, ppm_high=nan, cp_low=nan, cp_high=nan)
                cap = replace(cap, cpk_low=nan, cpk_high=nan)
                p_lo = p_hi = nan
            rows.append(
                SampledQuality(
                    name, float(s), cap, p, p_lo, p_hi, int(y.size), int(np.count_nonzero(~ok))
                )
            )
        out[name] = rows
    return out


def worst_position(rows: list[SampledQuality]) -> SampledQuality:
    """The position with the most ppm outside (ties: the lowest Cpk)."""
    return max(rows, key=lambda r: (r.ppm, -r.cpk if math.isfinite(r.cpk) else 0.0))


def sample_columns(samples) -> dict[str, np.ndarray]:
    """Columns of the samples in file units: ``sample``, every input component (``name
    [mm]`` offsets, ``[deg]``, ``[N/mm]`` or ``[N mm/deg]`` rates), then every characteristic
    at every position (``toe@+25.0mm [deg]``)."""
    cols: dict[str, np.ndarray] = {"sample": np.arange(samples.n_samples)}
    units = samples.component_units
    for i, (c, (u, f)) in enumerate(zip(samples.components, units, strict=True)):
        cols[f"{c} [{u}]"] = samples.inputs[:, i] / f
    for k, name in enumerate(samples.names):
        ch = CHARACTERISTICS.get(name)
        f, u = (ch.factor, ch.unit) if ch is not None else (1.0, "SI")
        for j, s in enumerate(samples.positions):
            cols[f"{name}@{s * 1e3:+.1f}mm [{u}]"] = samples.outputs[:, j, k] * f
    return cols


def write_samples(path: str | Path, samples, *, format: str | None = None) -> Path:
    """Write the samples (:func:`sample_columns`) as CSV or Parquet, whole or not at all.

    Args:
        path: Output file.
        format: ``"csv"`` or ``"parquet"``; default from the suffix (``.parquet``: Parquet,
            else CSV). Parquet needs ``pyarrow``.

    Raises:
        ModelError: unknown format, or Parquet without pyarrow (one line).
    """
    p = Path(path)
    fmt = format or ("parquet" if p.suffix.lower() in (".parquet", ".pq") else "csv")
    cols = sample_columns(samples)
    if fmt == "csv":
        rows = zip(*(c.tolist() for c in cols.values()), strict=True)
        return write_csv(p, list(cols), rows)
    if fmt != "parquet":
        raise ModelError(f"format = {fmt!r} is not 'csv' or 'parquet'")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ModelError(
            f"{p}: Parquet needs pyarrow (pip install pyarrow); or write a .csv"
        ) from None
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(cols), sink)
    return write_text_atomic(p, sink.getvalue().to_pybytes())
