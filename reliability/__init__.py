"""Generic structural-reliability toolbox.

Random variables (:mod:`~reliability.variables`, :mod:`~reliability.distributions`), random
vectors with a Gaussian copula (:mod:`~reliability.random_vector`, :mod:`~reliability.copula`),
limit states ``g(x)`` with ``g > 0`` safe (:mod:`~reliability.limit_state`), one event object
for every method, a response leaving an interval (:class:`~reliability.IntervalEvent`,
:mod:`~reliability.events`; a limit state is the event ``g <= 0``), and the methods MVFO
(:mod:`~reliability.mvfo`), FORM by iHL-RF (:mod:`~reliability.form`), SORM
(:mod:`~reliability.sorm`), crude Monte Carlo and importance sampling
(:mod:`~reliability.sampling`, with Latin hypercube and Sobol' designs from
:mod:`~reliability.designs` and the options of :mod:`~reliability.sampling_options`), Sobol
indices (:mod:`~reliability.sensitivity_indices`), capability and ppm
(:mod:`~reliability.capability`), tolerance allocation (:mod:`~reliability.allocation`), and an
optional OpenTURNS export (:mod:`~reliability.openturns_interop`, not imported here).
Benchmarks with known answers are in :mod:`~reliability.usecases`. Runtime dependencies:
numpy, scipy, tqdm.
"""

from . import usecases
from .allocation import (
    AllocationCheck,
    AllocationProblem,
    AllocationRecord,
    AllocationResult,
    allocate_min_cost,
    allocate_target_matching,
    ks_min,
    target_deviation_index,
    verify_allocation,
)
from .capability import (
    CapabilityResult,
    capability_from_moments,
    capability_from_samples,
    cp,
    cpk,
    ppm,
    ppm_interval,
    ppm_normal,
    ppm_of_sampling,
    sigma_from_tolerance,
    sigma_rule,
    tolerance_from_sigma,
)
from .copula import GaussianCopula, validate_correlation
from .designs import (
    DESIGNS,
    ReplicatedEstimate,
    as_seed_sequence,
    replicated_estimate,
    replicated_mean,
    standard_normal_design,
)
from .distributions import RayleighVector, TruncatedNormal, UniformBall
from .events import EventLike, IntervalEvent, as_event
from .exceptions import (
    ConvergenceError,
    ConvergenceWarning,
    InputError,
    LimitStateError,
    ReliabilityError,
)
from .form import form, form_series_bounds
from .limit_state import LimitState, as_limit_state
from .mvfo import mvfo, mvfo_from_gradient
from .random_vector import RandomVector
from .results import (
    FORMResult,
    FORMSystemResult,
    MVFOResult,
    SamplingResult,
    SORMResult,
)
from .sampling import (
    binomial_interval,
    estimate_probability,
    importance_sampling,
    monte_carlo,
    monte_carlo_system,
)
from .sampling_options import SamplingOptions
from .sensitivity_indices import SobolResult, sobol_indices
from .sorm import main_curvatures, sorm, sorm_probabilities
from .variables import (
    LogNormal,
    Normal,
    RandomBlock,
    RandomVariable,
    Uniform,
    as_generator,
)

__all__ = [
    "AllocationCheck",
    "AllocationProblem",
    "AllocationRecord",
    "AllocationResult",
    "CapabilityResult",
    "ConvergenceError",
    "ConvergenceWarning",
    "DESIGNS",
    "EventLike",
    "FORMResult",
    "FORMSystemResult",
    "GaussianCopula",
    "InputError",
    "IntervalEvent",
    "LimitState",
    "LimitStateError",
    "LogNormal",
    "MVFOResult",
    "Normal",
    "RandomBlock",
    "RandomVariable",
    "RandomVector",
    "RayleighVector",
    "ReliabilityError",
    "ReplicatedEstimate",
    "SORMResult",
    "SamplingOptions",
    "SamplingResult",
    "SobolResult",
    "TruncatedNormal",
    "Uniform",
    "UniformBall",
    "allocate_min_cost",
    "allocate_target_matching",
    "as_event",
    "as_generator",
    "as_limit_state",
    "as_seed_sequence",
    "binomial_interval",
    "capability_from_moments",
    "capability_from_samples",
    "cp",
    "cpk",
    "estimate_probability",
    "form",
    "form_series_bounds",
    "importance_sampling",
    "ks_min",
    "main_curvatures",
    "monte_carlo",
    "monte_carlo_system",
    "mvfo",
    "mvfo_from_gradient",
    "ppm",
    "ppm_interval",
    "ppm_normal",
    "ppm_of_sampling",
    "replicated_estimate",
    "replicated_mean",
    "sigma_from_tolerance",
    "sigma_rule",
    "sobol_indices",
    "sorm",
    "sorm_probabilities",
    "standard_normal_design",
    "target_deviation_index",
    "tolerance_from_sigma",
    "usecases",
    "validate_correlation",
    "verify_allocation",
]
