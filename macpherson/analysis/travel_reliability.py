"""MVFO reliability of the wheel-alignment specifications over the travel (paper
section 4, eq. 26-31) from the exact sensitivities, and the first-order model's
whole-travel reliability.

Each characteristic with a limit in the tolerance file must stay inside ``nominal +- band``
(eq. 20-25): the band is about the nominal curve of the characteristic, as absolute angles by
default (the paper's reading) or relative to the design position (as after a wheel alignment
that resets static values). The first-order variance is ``a^T Sigma a`` with the tolerance
file's distributions and correlation (:func:`first_order_moments`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr

import reliability as rel
from macpherson.analysis.estimates import PointEstimate
from macpherson.analysis.sampling import binomial_reliability_interval
from macpherson.characteristics.registry import CHARACTERISTICS
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import ToleranceSpec
from macpherson.exceptions import ModelError
from macpherson.output.paper import MIN_RELIABILITY
from macpherson.sensitivity.direct import (
    SensitivityResult,
    build_sensitivity_model,
    sensitivity_sweep,
)
from reliability.results import freeze_fields

__all__ = [
    "PAPER_MIN_RELIABILITY",
    "TravelReliability",
    "needs_travel_derivatives",
    "nonlinear_names",
    "mvfo_over_travel",
    "mvfo_curves",
    "first_order_moments",
    "tolerance_importance",
    "travel_reliability",
    "band_limits",
    "whole_travel_linear",
]

#: The paper's minimum reliabilities (see :mod:`macpherson.output.paper`).
PAPER_MIN_RELIABILITY = MIN_RELIABILITY


@dataclass(frozen=True)
class TravelReliability:
    """MVFO reliability of one characteristic over the travel.

    Attributes:
        name: Characteristic; band: half-width [SI]; relative: band about the curve relative
            to the design position.
        travel: [m] (n,); nominal: the nominal curve [SI]; std: first-order std [SI].
        reliability: P(inside the band) per position (eq. 29-31).
        beta_lower, beta_upper: Reliability indices of the two tails.
        min_index: Position of the minimum reliability.
        importance: (n, n_variables) variance share of each variable per position.
    """

    name: str
    band: float
    relative: bool
    travel: np.ndarray
    nominal: np.ndarray
    std: np.ndarray
    reliability: np.ndarray
    beta_lower: np.ndarray
    beta_upper: np.ndarray
    importance: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    @property
    def min_index(self) -> int:
        return int(np.argmin(self.reliability))

    @property
    def min_value(self) -> float:
        return float(self.reliability[self.min_index])

    @property
    def min_travel(self) -> float:
        return float(self.travel[self.min_index])

    @property
    def ppm(self) -> np.ndarray:
        """First-order parts per million outside the band per position (normal
        characteristic of the first-order mean and std; from the tails, accurate far out)."""
        return 1e6 * (ndtr(-self.beta_lower) + ndtr(-self.beta_upper))

    @property
    def cp(self) -> np.ndarray:
        """First-order ``Cp = (U - L) / (6 sigma)`` per position."""
        return 2.0 * self.band / (6.0 * self.std)

    @property
    def cpk(self) -> np.ndarray:
        """First-order ``Cpk = min(U - mu, mu - L) / (3 sigma)`` per position (equal to
        ``Cp`` unless a truncation off-centre shifts the first-order mean)."""
        return np.minimum(self.beta_lower, self.beta_upper) / 3.0

    def mvfo_dict(
        self,
        variables: Sequence[str],
        *,
        factor: float,
        unit: str,
        at: str = "travel_mm",
        at_factor: float = 1e3,
    ) -> dict:
        """The MVFO part of a ``reliability --json`` entry: the band, reliability, ppm and
        Cpk per position, the minimum (value, ppm, Cpk, where), the first-order std and the
        variance shares at the minimum by variable name.

        Args:
            variables: The variables' names, in the columns' order of ``importance``.
            factor: SI -> the characteristic's unit (``unit``, a key suffix: ``deg``, ...).
            at: Key of the position (``travel_mm``, ``roll_deg``); ``at_factor`` SI -> it.
        """
        i = self.min_index
        return {
            f"band_{unit}": self.band * factor,
            "reliability_mvfo": self.reliability.tolist(),
            "ppm_mvfo": self.ppm.tolist(),
            "cpk_mvfo": self.cpk.tolist(),
            "min_mvfo": {
                "value": self.min_value,
                "ppm": float(self.ppm[i]),
                "cpk": float(self.cpk[i]),
                at: self.min_travel * at_factor,
            },
            f"std_mvfo_{unit}": (self.std * factor).tolist(),
            "importance_mvfo": {n: float(self.importance[i, k]) for k, n in enumerate(variables)},
        }

    def to_dataframe(self):
        """A ``pandas.DataFrame``, one row per position (travel in mm, values and std in the
        characteristic's file unit, reliability, ppm, Cp, Cpk).

        Raises:
            ImportError: pandas is not installed (one line).
        """
        from macpherson.analysis.quality import dataframe

        f = CHARACTERISTICS[self.name].factor if self.name in CHARACTERISTICS else 1.0
        unit = CHARACTERISTICS[self.name].unit if self.name in CHARACTERISTICS else "SI"
        return dataframe(
            {
                "travel [mm]": self.travel * 1e3,
                f"nominal [{unit}]": self.nominal * f,
                f"std [{unit}]": self.std * f,
                "reliability": self.reliability,
                "ppm": self.ppm,
                "cp": self.cp,
                "cpk": self.cpk,
            }
        )


def needs_travel_derivatives(tol: ToleranceSpec) -> bool:
    """Whether a tolerance file limits a quantity built on the travel derivative."""
    from macpherson.sensitivity.direct import DERIVED

    return any(lim.characteristic in DERIVED for lim in tol.limits)


def nonlinear_names(tr: dict) -> list[str]:
    """Limited characteristics the nonlinear methods (Monte Carlo, FORM) evaluate: those of
    the configuration itself (not of its travel derivative)."""
    from macpherson.sensitivity.direct import SENSITIVITY_CHARACTERISTICS

    return [n for n in tr if n in SENSITIVITY_CHARACTERISTICS]


def _relative_parts(sens: SensitivityResult, name: str, sens0: SensitivityResult | None):
    vals = sens.sweep.values[name]
    grad = sens.gradient[name]
    if sens0 is None:
        return vals, grad
    return vals - sens0.sweep.values[name][0], grad - sens0.gradient[name][0][None, :]


def mvfo_over_travel(
    sens: SensitivityResult,
    *,
    relative: bool = False,
    tolerances: np.ndarray | None = None,
    design_sensitivity: SensitivityResult | None = None,
) -> dict[str, TravelReliability]:
    """MVFO reliability of every limited characteristic at every position.

    Args:
        sens: Sensitivity sweep.
        relative: Band about the curve relative to the design position (needs the
            sensitivities at travel 0: ``design_sensitivity``, computed if not given).
        tolerances: Tolerances in file units (default: the file's).
    """
    tol = sens.tolerances
    if relative and design_sensitivity is None:
        raise ModelError("relative=True needs design_sensitivity (a sensitivity sweep at travel 0)")
    curves = {}
    for lim in tol.limits:
        if lim.characteristic not in sens.gradient:
            raise ModelError(
                f"no sensitivities for limited characteristic '{lim.characteristic}' (a "
                "quantity of the travel derivative needs sensitivity_sweep(..., "
                "travel_derivatives=True))"
            )
        mean, grad = _relative_parts(
            sens, lim.characteristic, design_sensitivity if relative else None
        )
        curves[lim.characteristic] = (lim.band, mean, grad)
    return mvfo_curves(tol, curves, sens.travel, relative=relative, tolerances=tolerances)


def mvfo_curves(
    tol: ToleranceSpec,
    curves: Mapping[str, tuple[float, np.ndarray, np.ndarray]],
    travel: np.ndarray,
    *,
    relative: bool = False,
    tolerances: np.ndarray | None = None,
) -> dict[str, TravelReliability]:
    """MVFO reliability of characteristics given as curves: ``name -> (band [SI], nominal
    (n,) [SI], gradient (n, n_components))`` over ``travel`` (n,) [m], with the moments of
    ``tol``'s random vector (:func:`first_order_moments`: its distributions and
    correlation); the band is about the nominal curve. The common core of
    :func:`mvfo_over_travel` and the axle's (:mod:`macpherson.axle.reliability`)."""
    sig, corr, shift = first_order_moments(tol, tolerances)
    cm = tol.component_matrix()
    out = {}
    for name, (band, mean, grad) in curves.items():
        mu = mean if shift is None else mean + grad @ shift
        r = rel.mvfo_from_gradient(
            mu, grad, sig, lower=mean - band, upper=mean + band, correlation=corr
        )
        c = grad * sig[None, :]
        contrib = (c * (c if corr is None else c @ corr)) @ cm.T  # c_i (R c)_i per variable
        share = contrib / np.maximum(contrib.sum(axis=1, keepdims=True), 1e-300)
        out[name] = TravelReliability(
            name,
            band,
            relative,
            np.asarray(travel),
            mean,
            np.asarray(r.std),
            np.asarray(r.reliability),
            np.asarray(r.beta_lower),
            np.asarray(r.beta_upper),
            share,
        )
    return out


def first_order_moments(
    tol: ToleranceSpec, tolerances: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Moments of the components for the first-order model ``c = c0 + a . (x - x0)``:
    standard deviations [SI], linear correlation (``None`` if independent) and the mean
    offset ``E[x] - x0`` [SI] (``None`` if zero, e.g. a truncation off-centre). The moments are
    those of each variable's distribution (a truncated normal's std is below its parent's
    sigma, a uniform ball's ``radius / sqrt(5)`` per axis) and the copula's linear
    correlation (the normal-score rho for normal marginals, Nataf's otherwise): the
    first-order variance is ``a^T Sigma a``."""
    rv = tol.random_vector(tolerances)
    if rv.is_independent and all(type(v) is rel.Normal for v in rv.variables):
        return tol.sigma(tolerances), None, None
    cov = rv.covariance
    std = np.sqrt(np.diag(cov))
    corr = cov / np.outer(std, std)
    np.fill_diagonal(corr, 1.0)
    shift = rv.mean - tol.nominal_values()
    return (
        std,
        None if np.array_equal(corr, np.eye(corr.shape[0])) else corr,
        None if not np.any(shift) else shift,
    )


def tolerance_importance(
    tr: TravelReliability, tol: ToleranceSpec, top: int = 3
) -> list[tuple[str, float]]:
    """The ``top`` variables by variance share at the position of minimum reliability."""
    share = tr.importance[tr.min_index]
    order = np.argsort(-share)[:top]
    return [(tol.variables[i].name, float(share[i])) for i in order]


def travel_reliability(
    spec: SuspensionSpec,
    tol: ToleranceSpec,
    travel: np.ndarray,
    *,
    mode: str = "compliant",
    relative: bool = False,
    tolerances: np.ndarray | None = None,
) -> dict[str, TravelReliability]:
    """MVFO reliability over the travel from in-memory objects: builds the model with the
    tolerance file's parameter sites, sweeps the sensitivities and applies
    :func:`mvfo_over_travel` (``travel`` [m], e.g. ``macpherson.travel_grid("-80:90:5")``).

    Raises:
        ToleranceFileError: the tolerances have no ``[limits]``.
    """
    tol.require_limits()
    sm = build_sensitivity_model(spec, tol, mode=mode)
    sens = sensitivity_sweep(
        sm, tol, np.asarray(travel, float), travel_derivatives=needs_travel_derivatives(tol)
    )
    design = sensitivity_sweep(sm, tol, np.zeros(1)) if relative else None
    return mvfo_over_travel(
        sens, relative=relative, tolerances=tolerances, design_sensitivity=design
    )


def band_limits(
    tr: Mapping[str, TravelReliability], positions: Sequence[float]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``name -> (lower, upper)`` [SI] at ``positions`` [m] for :func:`monte_carlo_at`: each
    characteristic's band about its nominal curve (interpolated linearly between the sweep's
    positions; absolute bands)."""
    pos = np.asarray(positions, float)
    out = {}
    for name, t in tr.items():
        if t.relative:
            raise ModelError(f"{name}: band_limits needs absolute bands (relative=False)")
        nom = np.interp(pos, t.travel, t.nominal)
        out[name] = (nom - t.band, nom + t.band)
    return out


def whole_travel_linear(
    sens: SensitivityResult,
    tr: dict[str, TravelReliability],
    *,
    n_samples: int = 200_000,
    seed: int = 0,
    tolerances: np.ndarray | None = None,
    confidence: float = 0.95,
    batch: int = 20_000,
) -> dict[str, PointEstimate]:
    """P(inside the band at every position) under the first-order model
    ``c(s) = nominal(s) + a(s) . (x - x0)``, by Monte Carlo (cheap: a matrix product)."""
    tol = sens.tolerances
    sig = tol.sigma(tolerances)
    rv = tol.random_vector(tolerances)
    plain = rv.is_independent and all(type(v) is rel.Normal for v in rv.variables)
    x0 = tol.nominal_values()
    rng = np.random.default_rng(seed)
    out = {}
    for name, t in tr.items():
        grad = sens.gradient[name] if not t.relative else None
        if grad is None:
            continue
        n_in = 0
        for start in range(0, n_samples, batch):
            m = min(batch, n_samples - start)
            if plain:  # independent normals (the paper's): as before, bit for bit
                z = rng.standard_normal((m, sig.size)) * sig[None, :]
            else:  # the file's distributions and copula
                z = rv.sample(m, rng) - x0[None, :]
            dev = z @ grad.T  # (m, n_positions)
            n_in += int(np.sum(np.all(np.abs(dev) < t.band, axis=1)))
        out[name] = PointEstimate(
            name,
            "linear-whole-travel",
            float("nan"),
            n_in / n_samples,
            binomial_reliability_interval(n_in, n_samples, confidence),
            n_samples,
        )
    return out
