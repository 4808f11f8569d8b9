"""The nonlinear reliability methods at one travel position, on the full model with
exact gradients at every iterate (direct differentiation at the perturbed design): the limit
state of a band's tail, FORM (and SORM), importance sampling around the FORM design points,
and the limit state and event as OpenTURNS objects."""

from __future__ import annotations

import numpy as np

import reliability as rel
from macpherson.analysis.estimates import PointEstimate
from macpherson.exceptions import ModelError
from macpherson.sensitivity.perturbed import PositionModel

__all__ = [
    "limit_state_at",
    "form_at",
    "importance_sampling_at",
    "openturns_function_at",
    "openturns_event_at",
]


def limit_state_at(
    pm: PositionModel, name: str, bound: float, *, side: str = "upper"
) -> rel.LimitState:
    """The limit state of one tail of ``name``'s band at ``pm``'s position, on the full
    nonlinear model with its exact gradient: ``g(x) = bound - c(x)`` for the ``"upper"``
    side, ``c(x) - bound`` for the ``"lower"`` one (failure ``g <= 0``; x over the
    components [SI]). Export it with
    ``reliability.openturns_interop.to_openturns_function(ls, len(pm.tol.components))``."""
    if side not in ("upper", "lower"):
        raise ModelError(f"side = {side!r} must be 'upper' or 'lower'")
    sign = -1.0 if side == "upper" else 1.0
    return rel.LimitState(
        lambda x: sign * (pm.values(x)[name] - bound),
        lambda x: sign * pm.values_and_gradients(x)[1][name],
        name=f"{name} {side}",
    )


def form_at(
    pm: PositionModel,
    name: str,
    lower: float,
    upper: float,
    *,
    tolerances: np.ndarray | None = None,
    with_sorm: bool = False,
    form_tol: float = 1e-6,
) -> list[PointEstimate]:
    """FORM (and optionally SORM) of ``lower < c(x) < upper`` at one position, both tails,
    on the full nonlinear model with exact gradients."""
    tol = pm.tol
    rv = tol.random_vector(tolerances, nominal=pm.map.nominal)

    def value(x):
        return pm.values(x)[name]

    def grad(x):
        return pm.values_and_gradients(x)[1][name]

    ls = rel.LimitState(value, grad, name=name)
    # the limit state comes from a Newton solve converged to ~1e-12 relative: ask FORM for
    # 1e-6 on the design-point change and |g| rather than its default 1e-8
    res = rel.form(
        rel.IntervalEvent(ls, lower=lower, upper=upper), rv, on_failure="warn", tol=form_tol
    )
    cm = tol.component_matrix()
    tails = [t for t in (res.lower, res.upper)]
    imp_tail = max(tails, key=lambda t: t.pf)  # the dominant tail's importance
    importance = cm @ np.asarray(imp_tail.importance)
    out = [
        PointEstimate(
            name,
            "form",
            pm.travel,
            float(res.reliability),
            n_samples=int(sum(t.n_calls for t in tails)),
            converged=bool(all(t.converged for t in tails)),
            importance=importance,
            details={"beta_lower": float(res.lower.beta), "beta_upper": float(res.upper.beta)},
        )
    ]
    if with_sorm and not out[0].converged:
        out.append(
            PointEstimate(
                name,
                "sorm",
                pm.travel,
                float("nan"),
                converged=False,
                details={"reason": "FORM did not converge"},
            )
        )
    elif with_sorm:
        pf = 0.0
        for t, sign in ((res.lower, 1.0), (res.upper, -1.0)):
            bound = lower if sign > 0 else upper
            tail = rel.LimitState(
                lambda x, b=bound, s=sign: s * (value(x) - b),
                lambda x, s=sign: s * grad(x),
                name=f"{name} tail",
            )
            pf += float(rel.sorm(tail, rv, form_result=t).pf_tvedt)
        out.append(PointEstimate(name, "sorm", pm.travel, 1.0 - pf, converged=out[0].converged))
    return out


def importance_sampling_at(
    pm: PositionModel,
    name: str,
    lower: float,
    upper: float,
    *,
    n_samples: int = 2000,
    seed: int = 0,
    tolerances: np.ndarray | None = None,
    target_cov: float = 0.05,
) -> PointEstimate:
    """Importance sampling of both tails of ``lower < c(x) < upper`` around their FORM design
    points, in the standard space of the tolerance file's random vector (its distributions
    and copula), on the full nonlinear model.

    Returns:
        A :class:`PointEstimate` (method ``"is"``) with a normal 95 % interval.
    """
    rv = pm.tol.random_vector(tolerances, nominal=pm.map.nominal)
    pf, var, calls = 0.0, 0.0, 0
    for side, bound in (("lower", lower), ("upper", upper)):
        ls = limit_state_at(pm, name, bound, side=side)
        fr = rel.form(ls, rv, on_failure="warn", tol=1e-6)
        r = rel.importance_sampling(
            ls,
            rv,
            rng=np.random.default_rng(seed),
            design_point_u=fr.u_star,
            target_cov=target_cov,
            max_samples=n_samples,
            batch_size=min(n_samples, 500),
        )
        pf += r.pf
        var += (r.cov * r.pf) ** 2
        calls += r.n_samples
    half = 1.96 * np.sqrt(var)
    return PointEstimate(
        name,
        "is",
        pm.travel,
        1.0 - pf,
        (max(0.0, 1.0 - pf - half), min(1.0, 1.0 - pf + half)),
        calls,
    )


def openturns_function_at(pm: PositionModel, name: str, bound: float, *, side: str = "upper"):
    """:func:`limit_state_at` as an ``openturns.Function`` of the components [SI] with the
    exact gradient (needs ``openturns``)."""
    from reliability.openturns_interop import to_openturns_function

    return to_openturns_function(limit_state_at(pm, name, bound, side=side), len(pm.tol.components))


def openturns_event_at(
    pm: PositionModel,
    name: str,
    bound: float,
    *,
    side: str = "upper",
    tolerances: np.ndarray | None = None,
):
    """The tail ``g <= 0`` of :func:`limit_state_at` as an ``openturns.ThresholdEvent`` on the
    tolerance file's distribution (marginals and normal copula), for OpenTURNS' own
    algorithms (FORM, subset simulation, directional sampling...). Clearance vectors with
    ``uniform_ball``/``rayleigh`` have no OpenTURNS counterpart and are refused."""
    from reliability.openturns_interop import to_openturns_event

    rv = pm.tol.random_vector(tolerances, nominal=pm.map.nominal)
    return to_openturns_event(limit_state_at(pm, name, bound, side=side), rv)
