"""Generic structural-reliability toolbox.

Random variables (:mod:`~reliability.variables`), limit states ``g(x)`` with ``g > 0`` safe
(:mod:`~reliability.limit_state`), and the methods MVFO (:mod:`~reliability.mvfo`), FORM by
iHL-RF (:mod:`~reliability.form`), SORM (:mod:`~reliability.sorm`), crude Monte Carlo and
importance sampling (:mod:`~reliability.sampling`). Benchmarks with known answers are in
:mod:`~reliability.usecases`. Runtime dependencies: numpy, scipy, tqdm.
"""

from . import usecases
from .allocation import (
    AllocationCheck,
    AllocationProblem,
    AllocationRecord,
    AllocationResult,
    allocate_min_cost,
    allocate_paper,
    ks_min,
    paper_objective,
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
    replicated_mean,
    standard_normal_design,
)
from .distributions import RayleighVector, TruncatedNormal, UniformBall
from .exceptions import (
    ConvergenceError,
    ConvergenceWarning,
    InputError,
    LimitStateError,
    ReliabilityError,
)
from .form import form, form_series_bounds, form_two_sided
from .limit_state import LimitState, as_limit_state
from .mvfo import mvfo, mvfo_from_gradient, mvfo_two_sided, mvfo_two_sided_from_gradient
from .results import (
    FORMResult,
    FORMSystemResult,
    MVFOResult,
    SamplingResult,
    SORMResult,
    TwoSidedFORMResult,
    TwoSidedMVFOResult,
)
from .sampling import (
    binomial_interval,
    estimate_probability,
    importance_sampling,
    monte_carlo,
    monte_carlo_system,
    monte_carlo_two_sided,
)
from .sensitivity_indices import SobolResult, sobol_indices
from .sorm import main_curvatures, sorm, sorm_probabilities
from .variables import (
    LogNormal,
    Normal,
    RandomBlock,
    RandomVariable,
    RandomVector,
    Uniform,
    as_generator,
)

__all__ = [
    "tolerance_from_sigma",
    "sigma_rule",
    "sigma_from_tolerance",
    "ppm_of_sampling",
    "ppm_normal",
    "ppm_interval",
    "ppm",
    "cpk",
    "cp",
    "capability_from_samples",
    "capability_from_moments",
    "CapabilityResult",
    "sobol_indices",
    "SobolResult",
    "standard_normal_design",
    "replicated_mean",
    "as_seed_sequence",
    "ReplicatedEstimate",
    "DESIGNS",
    "RandomBlock",
    "validate_correlation",
    "UniformBall",
    "TruncatedNormal",
    "RayleighVector",
    "GaussianCopula",
    "AllocationCheck",
    "AllocationProblem",
    "AllocationRecord",
    "AllocationResult",
    "ConvergenceError",
    "ConvergenceWarning",
    "FORMResult",
    "FORMSystemResult",
    "InputError",
    "LimitState",
    "LimitStateError",
    "LogNormal",
    "MVFOResult",
    "Normal",
    "RandomVariable",
    "RandomVector",
    "ReliabilityError",
    "SORMResult",
    "SamplingResult",
    "TwoSidedFORMResult",
    "TwoSidedMVFOResult",
    "Uniform",
    "allocate_min_cost",
    "allocate_paper",
    "as_generator",
    "as_limit_state",
    "binomial_interval",
    "estimate_probability",
    "form",
    "form_series_bounds",
    "form_two_sided",
    "importance_sampling",
    "ks_min",
    "main_curvatures",
    "monte_carlo",
    "monte_carlo_system",
    "monte_carlo_two_sided",
    "mvfo",
    "mvfo_from_gradient",
    "mvfo_two_sided",
    "mvfo_two_sided_from_gradient",
    "paper_objective",
    "sorm",
    "sorm_probabilities",
    "usecases",
    "verify_allocation",
]
