"""Frozen result records returned by the reliability methods.

All probabilities are probabilities of failure ``pf`` unless named otherwise; ``reliability`` is
``1 - pf``. Results are frozen deeply (:func:`freeze_fields`): arrays are stored as read-only
copies, dictionaries as read-only mappings, lists as tuples, so a result cannot be altered after
the fact. Variable-indexed arrays (gradients, ``alpha``, importances) follow the order of the
:class:`~reliability.random_vector.RandomVector`, whose names are kept in ``names``.
"""

from __future__ import annotations

import copyreg
import types
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtri

__all__ = [
    "FORMResult",
    "FORMSystemResult",
    "FrozenResult",
    "MVFOResult",
    "SORMResult",
    "SamplingResult",
    "freeze",
    "freeze_fields",
]

FloatOrArray = float | NDArray[np.float64]


def _mappingproxy(d: dict) -> types.MappingProxyType:
    return types.MappingProxyType(d)


def _reduce_mappingproxy(m: types.MappingProxyType) -> tuple:
    return _mappingproxy, (dict(m),)


# A frozen result crosses process boundaries (process pools, Dask): let its read-only mappings
# pickle (and deep-copy) as read-only mappings of a fresh dict.
copyreg.pickle(types.MappingProxyType, _reduce_mappingproxy)


def _read_only(a: np.ndarray) -> bool:
    """``a`` cannot change: neither it nor any array it is a view of is writable."""
    while a is not None:
        if not isinstance(a, np.ndarray) or a.flags.writeable:
            return False
        a = a.base
    return True


def freeze(value: Any) -> Any:
    """A read-only version of ``value``, deeply.

    A numpy array becomes a read-only copy (kept as is when neither it nor what it is a view
    of can change), a dict or mapping a :class:`types.MappingProxyType` of frozen values, a
    list or tuple a tuple of frozen values (named tuples keep their type); anything else
    (numbers, strings, frozen dataclasses) is returned unchanged.
    """
    if isinstance(value, np.ndarray):
        if not _read_only(value):
            value = value.copy()
            value.flags.writeable = False
        return value
    if isinstance(value, dict | types.MappingProxyType):
        return types.MappingProxyType({k: freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(freeze(v) for v in value)
    if isinstance(value, tuple):
        items = [freeze(v) for v in value]
        if all(a is b for a, b in zip(items, value, strict=True)):
            return value
        return type(value)(*items) if hasattr(value, "_fields") else tuple(items)
    return value


def freeze_fields(obj: Any) -> None:
    """Freeze every field of a (frozen) dataclass instance in place with :func:`freeze`; call it
    from ``__post_init__``."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        frozen = freeze(value)
        if frozen is not value:
            object.__setattr__(obj, f.name, frozen)


class FrozenResult:
    """Mixin freezing a frozen dataclass deeply (:func:`freeze_fields`), also when unpickled.

    Base of every result record (``@dataclass(frozen=True, eq=False) class R(FrozenResult)``).
    """

    def __post_init__(self) -> None:
        freeze_fields(self)

    def __setstate__(self, state: dict) -> None:  # unpickled: frozen again
        self.__dict__.update(state)
        freeze_fields(self)


@dataclass(frozen=True, eq=False)
class MVFOResult(FrozenResult):
    """Mean-value first-order (MVFO / FOSM) result of an event ``Y <= lower or Y >= upper``.

    A limit state ``g`` is the event ``lower = 0``, ``upper = inf``: then ``mean`` is
    ``g(mu_x)``, ``beta = beta_lower`` the Cornell index and ``pf = Phi(-beta)``. Scalars become
    arrays of shape ``(m,)`` (and ``(d,)`` arrays ``(m, d)``) when
    :func:`~reliability.mvfo_from_gradient` is called on ``m`` responses at once.

    Attributes:
        beta: Reliability index: that of the finite bound for a one-sided event
            (``beta_lower`` or ``beta_upper``), the generalized index ``-Phi^-1(pf)`` for a
            two-sided one.
        pf: ``pf_lower + pf_upper`` (the tails are disjoint).
        reliability: ``1 - pf``, evaluated as ``Phi(beta)`` for a one-sided event and
            ``Phi(beta_upper) + Phi(beta_lower) - 1`` for a two-sided one.
        mean: First-order mean ``mu_Y = Y(mean point)``.
        std: First-order standard deviation ``sigma_Y = sqrt(a^T Sigma a)``.
        lower: Lower bound (``-inf`` if none).
        upper: Upper bound (``+inf`` if none).
        beta_lower: ``(mu_Y - lower) / sigma_Y`` (``inf`` without a lower bound).
        beta_upper: ``(upper - mu_Y) / sigma_Y`` (``inf`` without an upper bound).
        pf_lower: ``P(Y <= lower) = Phi(-beta_lower)``.
        pf_upper: ``P(Y >= upper) = Phi(-beta_upper)``.
        gradient: ``a = dY/dx`` at the mean point, shape ``(d,)``.
        alpha: Sensitivity factors of the more probable tail (the lower one on a tie), a unit
            vector of the independent standard space towards its failure: ``-a_i sigma_i /
            sigma_Y`` for the lower tail, ``+a_i sigma_i / sigma_Y`` for the upper one
            (independent variables).
        importance: Variance shares ``(a_i sigma_i)^2 / sigma_Y^2`` (sum to 1; covariance
            shares with a copula).
        n_calls: Evaluations of ``Y`` (including finite differences); 0 for array input.
        names: Variable names, or None.
    """

    beta: FloatOrArray
    pf: FloatOrArray
    reliability: FloatOrArray
    mean: FloatOrArray
    std: FloatOrArray
    lower: FloatOrArray
    upper: FloatOrArray
    beta_lower: FloatOrArray
    beta_upper: FloatOrArray
    pf_lower: FloatOrArray
    pf_upper: FloatOrArray
    gradient: NDArray[np.float64]
    alpha: NDArray[np.float64]
    importance: NDArray[np.float64]
    n_calls: int = 0
    names: tuple[str, ...] | None = None


@dataclass(frozen=True, eq=False)
class FORMResult(FrozenResult):
    """First-order reliability method result.

    Attributes:
        beta: Signed Hasofer-Lind index ``alpha . u*``: ``|u*|`` when the mean (median) point
            is safe, ``-|u*|`` when it lies in the failure domain.
        pf: ``Phi(-beta)``.
        reliability: ``1 - pf``.
        u_star: Design point in standard normal space, shape ``(d,)``.
        x_star: Design point in physical space.
        alpha: ``-grad_u G / |grad_u G|`` at ``u*`` (unit vector, ``u* = beta alpha``).
        importance: ``alpha_i^2`` (sum to 1).
        g_star: ``g(x*)`` (close to 0 when converged).
        gradient_u: ``grad_u G(u*)``.
        iterations: iHL-RF iterations performed.
        n_calls: Evaluations of ``g`` spent (finite differences included).
        n_grad_calls: Gradient requests.
        converged: Whether both convergence criteria were met. A result with ``converged=False``
            is the last iterate, not an estimate.
        residual: Last convergence measure (max of both criteria relative to ``tol``; <= 1 when
            converged).
        names: Variable names.
        side: The tail: ``"lower"`` (limit state ``Y - lower``, also a plain limit state
            ``g``), ``"upper"`` (``upper - Y``) or ``"interval"`` (both tails of a two-sided
            event).
        tails: For ``side="interval"``: the FORM results of the lower and upper tails; then
            ``pf`` is their sum (disjoint tails), ``reliability = 1 - pf``, ``beta`` the
            generalized index ``-Phi^-1(pf)``, ``iterations``, ``n_calls`` and
            ``n_grad_calls`` sums, ``converged`` both, and the design-point fields (``u_star``,
            ``x_star``, ``alpha``, ``importance``, ``g_star``, ``gradient_u``, ``residual``)
            those of the more probable tail. Empty for one tail.
    """

    beta: float
    pf: float
    reliability: float
    u_star: NDArray[np.float64]
    x_star: NDArray[np.float64]
    alpha: NDArray[np.float64]
    importance: NDArray[np.float64]
    g_star: float
    gradient_u: NDArray[np.float64]
    iterations: int
    n_calls: int
    n_grad_calls: int
    converged: bool
    residual: float
    names: tuple[str, ...] | None = None
    side: str = "lower"
    tails: tuple[FORMResult, ...] = ()

    def tail(self, side: str) -> FORMResult | None:
        """The result of tail ``side`` (``"lower"``/``"upper"``): this one for a one-tail
        result of that side, a member of :attr:`tails` for an interval, else None."""
        if self.side == side:
            return self
        return next((t for t in self.tails if t.side == side), None)

    @property
    def lower(self) -> FORMResult | None:
        """FORM of the lower tail ``Y - lower`` (None if the event has no lower bound)."""
        return self.tail("lower")

    @property
    def upper(self) -> FORMResult | None:
        """FORM of the upper tail ``upper - Y`` (None if the event has no upper bound)."""
        return self.tail("upper")


@dataclass(frozen=True, eq=False)
class SORMResult(FrozenResult):
    """Second-order reliability result at the FORM design point.

    Attributes:
        beta_breitung: Generalized index ``-Phi^-1(pf_breitung)``.
        pf_breitung: Breitung (1984) asymptotic formula.
        beta_hr: Generalized index of the Hohenbichler-Rackwitz formula.
        pf_hr: Hohenbichler-Rackwitz (1988) formula.
        beta_tvedt: Generalized index of Tvedt's formula.
        pf_tvedt: Tvedt (1984) three-term formula.
        curvatures: Main curvatures ``kappa_i`` (``d - 1``), positive when the limit-state
            surface curves away from the origin (smaller ``pf`` than FORM); of the more probable
            tail for a two-sided event.
        form: The underlying FORM result (``side="interval"`` for a two-sided event).
        n_calls: Evaluations of ``g`` spent by the Hessian (FORM excluded).
        tails: For a two-sided event, the SORM results of the lower and upper tails; the three
            probabilities are then their sums (disjoint tails) and the indices
            ``-Phi^-1(pf)``. Empty for one tail.
    """

    beta_breitung: float
    pf_breitung: float
    beta_hr: float
    pf_hr: float
    beta_tvedt: float
    pf_tvedt: float
    curvatures: NDArray[np.float64]
    form: FORMResult
    n_calls: int = 0
    tails: tuple[SORMResult, ...] = ()

    def tail(self, side: str) -> SORMResult | None:
        """The result of tail ``side`` (``"lower"``/``"upper"``), as :meth:`FORMResult.tail`."""
        if self.form.side == side:
            return self
        return next((t for t in self.tails if t.form.side == side), None)


@dataclass(frozen=True, eq=False)
class SamplingResult(FrozenResult):
    """Sampling estimate of a probability of failure with its uncertainty.

    Attributes:
        pf: Estimate of the probability.
        cov: Coefficient of variation of the estimator ``std_error / pf`` (inf if ``pf == 0``).
        std_error: Estimated standard deviation of the estimator.
        ci_low: Lower bound of the confidence interval.
        ci_high: Upper bound of the confidence interval.
        confidence: Confidence level of the interval, e.g. 0.95.
        ci_method: ``"normal"``, ``"wilson"`` or ``"clopper-pearson"``.
        n_samples: Samples drawn.
        n_failures: Samples in the failure domain.
        converged: True if ``cov <= target_cov`` with at least ``min_failures`` failures was
            reached before the sample budget ran out.
        target_cov: Requested coefficient of variation.
        method: ``"monte carlo"``, ``"importance sampling"``, ...
        design_point_u: Centre of the importance density (importance sampling only).
    """

    pf: float
    cov: float
    std_error: float
    ci_low: float
    ci_high: float
    confidence: float
    ci_method: str
    n_samples: int
    n_failures: int
    converged: bool
    target_cov: float
    method: str = "monte carlo"
    design_point_u: NDArray[np.float64] | None = None

    @property
    def reliability(self) -> float:
        """``1 - pf``."""
        return 1.0 - self.pf

    @property
    def beta(self) -> float:
        """Generalized reliability index ``-Phi^-1(pf)``."""
        return float(-ndtri(self.pf))


@dataclass(frozen=True, eq=False)
class FORMSystemResult(FrozenResult):
    """First-order bounds of a series system ``F = F_1 u ... u F_m``.

    Attributes:
        pf_lower_unimodal: ``max_k pf_k``.
        pf_upper_unimodal: ``min(1, sum_k pf_k)``.
        pf_lower_ditlevsen: Ditlevsen lower bound (components ordered by decreasing ``pf``).
        pf_upper_ditlevsen: Ditlevsen upper bound.
        correlation: ``rho_kl = alpha_k . alpha_l``, shape ``(m, m)``.
        components: FORM result of each component.
    """

    pf_lower_unimodal: float
    pf_upper_unimodal: float
    pf_lower_ditlevsen: float
    pf_upper_ditlevsen: float
    correlation: NDArray[np.float64]
    components: tuple[FORMResult, ...]
