"""A reliability estimate of one characteristic at one position or over the travel
(FORM, SORM, Monte Carlo, importance sampling), with ppm and its interval, and a table of
them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from reliability.results import freeze_fields

__all__ = ["PointEstimate", "estimates_dataframe"]


@dataclass(frozen=True)
class PointEstimate:
    """A reliability estimate of one characteristic at one position (or over the travel).

    Attributes:
        method: ``"form"``, ``"sorm"``, ``"mc"``, ``"is"``, ``"mc-whole-travel"``,
            ``"linear-whole-travel"``.
        travel: [m] (``nan`` for whole-travel estimates).
        reliability: Estimate of P(inside the band).
        ci: Confidence interval of the reliability (sampling methods), else ``None``.
        n_samples: Samples or limit-state calls.
        converged: The method's own convergence flag.
        importance: alpha^2 per variable (FORM), else ``None``.
        failed_samples: Samples (of ``n_samples``) whose equilibrium failed even by
            continuation: counted as outside the specification (sampling methods).
        retried_samples: Samples whose first solve failed and that were retried by
            continuation from the nominal design (``failed_samples`` among them), where the
            method counts them (the axle's Monte Carlo), else ``None``.
    """

    name: str
    method: str
    travel: float
    reliability: float
    ci: tuple[float, float] | None = None
    n_samples: int = 0
    converged: bool = True
    importance: np.ndarray | None = None
    details: dict = field(default_factory=dict, repr=False)
    failed_samples: int = 0
    retried_samples: int | None = None

    @property
    def ppm(self) -> float:
        """Parts per million outside the band, ``1e6 (1 - R)``."""
        return 1e6 * (1.0 - self.reliability)

    @property
    def ppm_ci(self) -> tuple[float, float] | None:
        """Confidence interval of :attr:`ppm` (sampling methods), else ``None``."""
        if self.ci is None:
            return None
        return 1e6 * (1.0 - self.ci[1]), 1e6 * (1.0 - self.ci[0])

    def sampled_dict(self) -> dict:
        """A sampling estimate's entry of a ``reliability --json`` file: ``value``, ``ci``,
        ``ppm``, ``ppm_ci`` and ``samples`` (and ``retried_samples`` where counted).

        Raises:
            ValueError: not a sampling estimate (no confidence interval).
        """
        if self.ci is None:
            raise ValueError(f"{self.name}: a {self.method} estimate has no confidence interval")
        out = {
            "value": self.reliability,
            "ci": list(self.ci),
            "ppm": self.ppm,
            "ppm_ci": list(self.ppm_ci),
            "samples": self.n_samples,
        }
        if self.retried_samples is not None:
            out["retried_samples"] = self.retried_samples
        return out

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


def estimates_dataframe(estimates: Mapping[str, Sequence[PointEstimate]]):
    """Point estimates (``monte_carlo_at``, ``form_at``...) as a ``pandas.DataFrame``: one
    row per characteristic and position (travel in mm, reliability, ppm and their
    intervals)."""
    from macpherson.analysis.quality import dataframe

    rows = [e for ests in estimates.values() for e in ests]
    ci = [e.ci or (np.nan, np.nan) for e in rows]
    pci = [e.ppm_ci or (np.nan, np.nan) for e in rows]
    return dataframe(
        {
            "characteristic": [e.name for e in rows],
            "method": [e.method for e in rows],
            "travel [mm]": [e.travel * 1e3 for e in rows],
            "reliability": [e.reliability for e in rows],
            "reliability_low": [c[0] for c in ci],
            "reliability_high": [c[1] for c in ci],
            "ppm": [e.ppm for e in rows],
            "ppm_low": [c[0] for c in pci],
            "ppm_high": [c[1] for c in pci],
            "n_samples": [e.n_samples for e in rows],
            "failed_samples": [e.failed_samples for e in rows],
        }
    )
