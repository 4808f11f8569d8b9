"""Analytic benchmark problems with known answers.

Each function returns a :class:`UseCase` named tuple ``(limit_state, variables, reference)``
that unpacks like a plain tuple. ``limit_state`` has an analytic gradient, Hessian and a
vectorized ``g_batch``; ``reference`` maps names to reference values:

* ``pf``: the published reference probability; ``pf_quadrature``: the same probability
  recomputed by one-dimensional quadrature of the exact expression (used to check ``pf``);
* ``beta_form``, ``beta_mvfo``, ...: reference indices of the named method.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import integrate
from scipy.special import ndtr

from .limit_state import LimitState
from .random_vector import RandomVector
from .variables import Normal

__all__ = ["UseCase", "cubic", "four_branch", "four_branch_system", "r_minus_s", "rp22"]

_SQRT2 = math.sqrt(2.0)
_PHI0 = 1.0 / math.sqrt(2.0 * math.pi)


class UseCase(NamedTuple):
    """A benchmark: limit state(s), random variables and reference values."""

    limit_state: LimitState | tuple[LimitState, ...]
    variables: RandomVector
    reference: dict[str, float]


def r_minus_s() -> UseCase:
    """Resistance minus load: ``g = R - S``, ``R ~ N(7, 1)``, ``S ~ N(2, 1)``.

    Linear and Gaussian, so MVFO and FORM are exact: ``beta = 5 / sqrt(2) = 3.5355339``,
    ``pf = Phi(-beta) = 2.0348e-4``.
    """
    variables = RandomVector((Normal(7.0, 1.0, "R"), Normal(2.0, 1.0, "S")))
    ls = LimitState(
        lambda x: x[0] - x[1],
        lambda x: np.array([1.0, -1.0]),
        g_batch=lambda X: X[:, 0] - X[:, 1],
        hessian=lambda x: np.zeros((2, 2)),
        name="R - S",
    )
    beta = 5.0 / _SQRT2
    ref = {"beta": beta, "beta_form": beta, "beta_mvfo": beta, "pf": float(ndtr(-beta))}
    return UseCase(ls, variables, ref)


def _rp22_g(X: NDArray[np.float64]) -> NDArray[np.float64]:
    x1, x2 = X[..., 0], X[..., 1]
    return 2.5 - (x1 + x2) / _SQRT2 + 0.1 * (x1 - x2) ** 2


def rp22() -> UseCase:
    """Reliability problem 22 (Rackwitz): ``g = 2.5 - (x1 + x2)/sqrt2 + 0.1 (x1 - x2)^2``.

    ``x1, x2`` iid ``N(0, 1)``. With ``v1 = (x1 + x2)/sqrt2``, ``v2 = (x1 - x2)/sqrt2``:
    ``g = 2.5 - v1 + 0.2 v2^2``, so FORM gives ``beta = 2.5`` exactly, the single main
    curvature is ``0.4`` and ``pf = E[Phi(-(2.5 + 0.2 V^2))] = 4.2073e-3``.
    """
    variables = RandomVector((Normal(0.0, 1.0, "x1"), Normal(0.0, 1.0, "x2")))
    ls = LimitState(
        lambda x: float(_rp22_g(x)),
        lambda x: np.array([-1 / _SQRT2 + 0.2 * (x[0] - x[1]), -1 / _SQRT2 - 0.2 * (x[0] - x[1])]),
        g_batch=_rp22_g,
        hessian=lambda x: 0.2 * np.array([[1.0, -1.0], [-1.0, 1.0]]),
        name="RP22",
    )
    pf_quad, _ = integrate.quad(
        lambda v: _PHI0 * math.exp(-0.5 * v * v) * float(ndtr(-(2.5 + 0.2 * v * v))),
        -math.inf,
        math.inf,
        epsabs=1e-14,
        epsrel=1e-12,
    )
    ref = {
        "beta_form": 2.5,
        "pf_form": float(ndtr(-2.5)),
        "curvature": 0.4,
        "pf": 4.2073e-3,
        "pf_quadrature": pf_quad,
    }
    return UseCase(ls, variables, ref)


def cubic() -> UseCase:
    """Cubic limit state ``g = x1^3 + x2^3 - 18``, ``X1 ~ N(10, 5)``, ``X2 ~ N(9.9, 5)``.

    A classic case where MVFO (``beta = 0.9295``, linearized at the mean) and FORM
    (``beta = 2.2260``) disagree strongly. The exact ``pf = 5.7085e-3`` (quadrature of
    ``P(X2 < (18 - X1^3)^(1/3))``) differs from FORM's ``Phi(-2.226) = 1.30e-2`` too.
    """
    variables = RandomVector((Normal(10.0, 5.0, "x1"), Normal(9.9, 5.0, "x2")))
    ls = LimitState(
        lambda x: float(x[0] ** 3 + x[1] ** 3 - 18.0),
        lambda x: 3.0 * np.asarray(x) ** 2,
        g_batch=lambda X: X[:, 0] ** 3 + X[:, 1] ** 3 - 18.0,
        hessian=lambda x: np.diag(6.0 * np.asarray(x)),
        name="cubic",
    )
    ref = {
        "beta_form": 2.2260,
        "beta_mvfo": 0.9295,
        "beta_form_precise": 2.225988118788897,
        "beta_mvfo_precise": 0.9295248731268136,
        "pf_quadrature": 5.708460813757934e-3,
    }
    return UseCase(ls, variables, ref)


def _branches(k: float) -> tuple[LimitState, ...]:
    def quad_branch(sign: float, name: str) -> LimitState:
        def g(X: NDArray[np.float64]) -> NDArray[np.float64]:
            x1, x2 = X[..., 0], X[..., 1]
            return 3.0 + 0.1 * (x1 - x2) ** 2 - sign * (x1 + x2) / _SQRT2

        return LimitState(
            lambda x: float(g(x)),
            lambda x: np.array(
                [0.2 * (x[0] - x[1]) - sign / _SQRT2, -0.2 * (x[0] - x[1]) - sign / _SQRT2]
            ),
            g_batch=g,
            hessian=lambda x: 0.2 * np.array([[1.0, -1.0], [-1.0, 1.0]]),
            name=name,
        )

    def lin_branch(sign: float, name: str) -> LimitState:
        return LimitState(
            lambda x: float(sign * (x[0] - x[1]) + k / _SQRT2),
            lambda x: np.array([sign, -sign]),
            g_batch=lambda X: sign * (X[:, 0] - X[:, 1]) + k / _SQRT2,
            hessian=lambda x: np.zeros((2, 2)),
            name=name,
        )

    return (
        quad_branch(1.0, "branch 1"),
        quad_branch(-1.0, "branch 2"),
        lin_branch(1.0, "branch 3"),
        lin_branch(-1.0, "branch 4"),
    )


def _four_branch_reference(k: float) -> dict[str, float]:
    # v1 = (x1 + x2)/sqrt2, v2 = (x1 - x2)/sqrt2: failure iff |v2| >= k/2 or
    # |v1| >= 3 + 0.2 v2^2, hence pf = 2 Phi(-k/2) + int_{|v| < k/2} phi(v) 2 Phi(-3 - 0.2 v^2).
    inner, _ = integrate.quad(
        lambda v: _PHI0 * math.exp(-0.5 * v * v) * 2.0 * float(ndtr(-(3.0 + 0.2 * v * v))),
        -k / 2.0,
        k / 2.0,
        epsabs=1e-15,
        epsrel=1e-12,
    )
    pf_quad = 2.0 * float(ndtr(-k / 2.0)) + inner
    return {"pf": 2.2228e-3 if k == 7.0 else pf_quad, "pf_quadrature": pf_quad, "k": k}


def four_branch_system(k: float = 7.0) -> UseCase:
    """Four-branch series system (Waarts 2000) as its four component limit states.

    ``x1, x2`` iid ``N(0, 1)``; components ``3 + 0.1 (x1 - x2)^2 -+ (x1 + x2)/sqrt2`` and
    ``+-(x1 - x2) + k/sqrt2``. For ``k = 7`` the reference is ``pf = 2.2228e-3``.
    """
    variables = RandomVector((Normal(0.0, 1.0, "x1"), Normal(0.0, 1.0, "x2")))
    return UseCase(_branches(k), variables, _four_branch_reference(k))


def four_branch(k: float = 7.0) -> UseCase:
    """Four-branch series system as one limit state ``g = min_k g_k`` (see
    :func:`four_branch_system`). Its gradient is that of the active (smallest) branch."""
    branches, variables, ref = four_branch_system(k)

    def g_batch(X: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.min(np.stack([b.batch_func(X) for b in branches]), axis=0)  # type: ignore[misc]

    def active(x: NDArray[np.float64]) -> LimitState:
        return branches[int(np.argmin([b.g_func(x) for b in branches]))]  # type: ignore[misc]

    ls = LimitState(
        lambda x: float(g_batch(np.asarray(x)[None, :])[0]),
        lambda x: active(x).grad_func(x),  # type: ignore[misc]
        g_batch=g_batch,
        hessian=lambda x: active(x).hessian_func(x),  # type: ignore[misc]
        name="four-branch",
    )
    return UseCase(ls, variables, ref)
