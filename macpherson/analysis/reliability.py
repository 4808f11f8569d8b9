"""Reliability of the wheel-alignment specifications over the travel (paper section 4): the
public surface of the analysis, one import for scripts (``from macpherson.analysis import
reliability as ra``).

Each characteristic with a limit in the tolerance file must stay inside ``nominal +- band``
(eq. 20-25). Methods, each in its module:

* MVFO at every position (eq. 26-31) from the exact sensitivities, the paper's method, and the
  first-order model's whole-travel reliability (:mod:`~macpherson.analysis.travel_reliability`);
* FORM (and SORM), importance sampling and the OpenTURNS export on the full nonlinear model at
  chosen positions, with exact gradients (:mod:`~macpherson.analysis.position_reliability`);
* Monte Carlo on the full nonlinear model at chosen positions and over whole sweeps, in
  parallel, with a confidence interval honest for its sampling design
  (:mod:`~macpherson.analysis.monte_carlo`, :mod:`~macpherson.analysis.sampling`; a sample
  that does not assemble is retried by continuation, :mod:`~macpherson.analysis.sample_solve`,
  and otherwise counted as outside);
* every estimate a :class:`~macpherson.analysis.estimates.PointEstimate`.
"""

from __future__ import annotations

from macpherson.analysis.estimates import PointEstimate, estimates_dataframe
from macpherson.analysis.monte_carlo import (
    FailedSample,
    MonteCarloSamples,
    monte_carlo_at,
    whole_travel_monte_carlo,
)
from macpherson.analysis.position_reliability import (
    form_at,
    importance_sampling_at,
    limit_state_at,
    openturns_event_at,
    openturns_function_at,
)
from macpherson.analysis.sample_solve import (
    CONTINUATION,
    continued_values,
    model_context,
    model_source,
)
from macpherson.analysis.sampling import SamplingOptions, binomial_reliability_interval
from macpherson.analysis.travel_reliability import (
    PAPER_MIN_RELIABILITY,
    TravelReliability,
    band_limits,
    first_order_moments,
    mvfo_over_travel,
    needs_travel_derivatives,
    nonlinear_names,
    tolerance_importance,
    travel_reliability,
    whole_travel_linear,
)
from macpherson.characteristics.registry import CHARACTERISTICS
from macpherson.sensitivity.direct import sensitivity_sweep

__all__ = [
    "PAPER_MIN_RELIABILITY",
    "TravelReliability",
    "PointEstimate",
    "FailedSample",
    "MonteCarloSamples",
    "SamplingOptions",
    "CONTINUATION",
    "mvfo_over_travel",
    "form_at",
    "monte_carlo_at",
    "importance_sampling_at",
    "first_order_moments",
    "limit_state_at",
    "whole_travel_linear",
    "whole_travel_monte_carlo",
    "model_source",
    "model_context",
    "continued_values",
    "binomial_reliability_interval",
    "needs_travel_derivatives",
    "nonlinear_names",
    "tolerance_importance",
    "travel_reliability",
    "band_limits",
    "estimates_dataframe",
    "openturns_function_at",
    "openturns_event_at",
    "CHARACTERISTICS",
    "sensitivity_sweep",
]
