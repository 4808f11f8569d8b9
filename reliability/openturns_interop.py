"""Export limit states and random vectors to OpenTURNS (optional dependency ``openturns``).

* :func:`to_openturns_function`: a :class:`~reliability.LimitState` as an
  ``openturns.Function`` evaluating ``g`` (batched through ``g_batch`` when given) with the
  limit state's own gradient (analytic when it has one, so OpenTURNS' gradient-based
  algorithms do not fall back to finite differences) and Hessian when given.
* :func:`to_openturns_distribution`: a :class:`~reliability.RandomVector` of scalar marginals
  as an ``openturns.JointDistribution`` of the matching marginals with an
  ``openturns.NormalCopula`` holding the same normal-space correlation. OpenTURNS' generalized
  Nataf transform of that distribution is ``u = L^-1 Phi^-1(F(x))``, which is exactly
  :meth:`~reliability.RandomVector.to_u`, so FORM design points and indices coincide.
  Random blocks (:class:`~reliability.UniformBall`, :class:`~reliability.RayleighVector`)
  have no OpenTURNS counterpart and are refused.
* :func:`to_openturns_event`: an event (a limit state's ``g(X) <= 0``, an
  :class:`~reliability.IntervalEvent`) as an ``openturns.ThresholdEvent`` (one tail) or
  ``openturns.UnionEvent`` (two) for OpenTURNS' algorithms (FORM, subset simulation,
  directional sampling, ...).

Importing this module without OpenTURNS installed raises :class:`ImportError` with the
installation hint; the rest of :mod:`reliability` never imports it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .distributions import TruncatedNormal
from .events import EventLike, as_event
from .exceptions import InputError
from .limit_state import LimitStateLike, as_limit_state
from .random_vector import RandomVector
from .variables import LogNormal, Normal, RandomBlock, RandomVariable, Uniform

try:
    import openturns as ot
except ImportError as exc:  # pragma: no cover - exercised only without openturns
    raise ImportError(
        "reliability.openturns_interop needs OpenTURNS: pip install openturns"
    ) from exc

__all__ = ["to_openturns_distribution", "to_openturns_event", "to_openturns_function"]


def to_openturns_function(limit_state: LimitStateLike, dim: int, *, name: str | None = None) -> Any:
    """``openturns.Function`` of ``g`` with its gradient (and Hessian if the limit state has one).

    Args:
        limit_state: ``g(x)`` as a :class:`~reliability.LimitState` or callable.
        dim: Input dimension ``d``.
        name: Name of the function (default the limit state's name).

    Returns:
        An ``openturns.Function`` from R^d to R. Its evaluations are counted by the limit
        state's ``n_calls`` as usual.
    """
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise InputError(f"to_openturns_function: dim must be an integer >= 1, got dim={dim!r}")
    ls = as_limit_state(limit_state)

    def value(x: Any) -> list[float]:
        return [ls(np.asarray(x, dtype=float))]

    def value_sample(X: Any) -> list[list[float]]:
        return ls.batch(np.asarray(X, dtype=float)).reshape(-1, 1).tolist()

    def gradient(x: Any) -> list[list[float]]:
        # OpenTURNS gradients are (input dim) x (output dim)
        return ls.gradient(np.asarray(x, dtype=float)).reshape(-1, 1).tolist()

    def hessian(x: Any) -> list[list[list[float]]]:
        h = ls.hessian(np.asarray(x, dtype=float))
        return h[:, :, None].tolist()

    fn = ot.PythonFunction(
        int(dim),
        1,
        func=value,
        func_sample=value_sample,
        gradient=gradient,
        hessian=hessian if ls.has_hessian else None,
    )
    fn.setName(name or ls.name)
    return fn


def _marginal(var: RandomVariable, label: str) -> Any:
    if isinstance(var, Normal):
        return ot.Normal(var.mean, var.std)
    if isinstance(var, LogNormal):
        return ot.LogNormal(var.mu_log, var.sigma_log, 0.0)
    if isinstance(var, Uniform):
        return ot.Uniform(var.low, var.high)
    if isinstance(var, TruncatedNormal):
        if math.isfinite(var.low) and math.isfinite(var.high):
            return ot.TruncatedNormal(var.mu, var.sigma, var.low, var.high)
        side = (
            ot.TruncatedDistribution.LOWER
            if math.isfinite(var.low)
            else ot.TruncatedDistribution.UPPER
        )
        bound = var.low if math.isfinite(var.low) else var.high
        return ot.TruncatedDistribution(ot.Normal(var.mu, var.sigma), bound, side)
    raise InputError(
        f"to_openturns_distribution: variable {label!r} of type {type(var).__name__} has no "
        f"OpenTURNS counterpart here"
    )


def to_openturns_distribution(variables: RandomVector) -> Any:
    """``openturns.JointDistribution`` of the marginals with a ``NormalCopula``.

    Raises:
        InputError: If the vector holds a random block or an unsupported marginal.
    """
    names = variables.names or ()
    marginals = []
    for var, sl in zip(variables.variables, variables.slices, strict=True):
        if isinstance(var, RandomBlock):
            raise InputError(
                f"to_openturns_distribution: the random block {names[sl.start]!r}... "
                f"({type(var).__name__}) has no OpenTURNS counterpart"
            )
        m = _marginal(var, names[sl.start])
        m.setDescription([names[sl.start]])
        marginals.append(m)
    R = variables.copula.correlation  # type: ignore[union-attr]
    corr = ot.CorrelationMatrix(variables.dim)
    for i in range(variables.dim):
        for j in range(i):
            corr[i, j] = float(R[i, j])
    copula = ot.NormalCopula(corr) if not variables.copula.is_independent else None  # type: ignore[union-attr]
    joint_cls = getattr(ot, "JointDistribution", None) or ot.ComposedDistribution
    dist = joint_cls(marginals, copula) if copula is not None else joint_cls(marginals)
    dist.setDescription(list(names))
    return dist


def to_openturns_event(event: EventLike, variables: RandomVector) -> Any:
    """An event as an OpenTURNS event on the matching distribution.

    A limit state ``g`` (or a one-sided :class:`~reliability.IntervalEvent`, through its tail's
    limit state) becomes ``openturns.ThresholdEvent(g(X), LessOrEqual, 0)``; a two-sided
    interval ``openturns.UnionEvent`` of ``Y(X) <= lower`` and ``Y(X) >= upper`` (OpenTURNS'
    sampling algorithms take it; its FORM takes threshold events only).
    """
    ev = as_event(event)
    X = ot.RandomVector(to_openturns_distribution(variables))
    if not ev.is_two_sided:
        fn = to_openturns_function(ev.limit_states()[0], variables.dim)
        return ot.ThresholdEvent(ot.CompositeRandomVector(fn, X), ot.LessOrEqual(), 0.0)
    Y = ot.CompositeRandomVector(to_openturns_function(ev.response, variables.dim), X)
    return ot.UnionEvent(
        [
            ot.ThresholdEvent(Y, ot.LessOrEqual(), ev.lower),
            ot.ThresholdEvent(Y, ot.GreaterOrEqual(), ev.upper),
        ]
    )
