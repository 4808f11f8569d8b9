"""Reliability-based tolerance allocation with mean-value first-order (MVFO) reliability.

``n_v`` design variables have tolerances ``T_v`` (the decision variables, in the caller's units).
Variable ``v`` stands for one or more independent normal *components* ``c`` (e.g. the x, y, z
components of a clearance), all with the standard deviation

.. math::

    \\sigma_c = T_{v(c)} f_{v(c)} / k,

where ``f_v`` converts the caller's unit to the unit of the gradients and ``k`` is the sigma rule
(``T = 3 sigma`` by default). ``n_r`` responses are each evaluated at ``n_p`` positions, with
first-order gradients ``a[r, p, c]`` at the mean design, mean values ``mu[r, p]`` and two-sided
limits ``lower[r, p] < Y < upper[r, p]``. The MVFO reliability of response ``r`` at position
``p`` is

.. math::

    \\sigma_Y^2 = \\sum_c (a_{rpc} \\sigma_c)^2 = \\sum_v s_{rpv} T_v^2, \\quad
    s_{rpv} = \\sum_{c \\in v} (a_{rpc} f_v / k)^2,

    R_{rp} = \\Phi(\\beta_u) + \\Phi(\\beta_l) - 1, \\quad
    \\beta_u = (\\text{upper} - \\mu) / \\sigma_Y, \\quad
    \\beta_l = (\\mu - \\text{lower}) / \\sigma_Y,

with the exact gradient (chain rule through ``sigma_Y``)

.. math::

    \\frac{\\partial R_{rp}}{\\partial T_v}
    = -\\frac{\\beta_u \\varphi(\\beta_u) + \\beta_l \\varphi(\\beta_l)}{\\sigma_Y}
      \\frac{\\partial \\sigma_Y}{\\partial T_v}
    = -\\frac{\\beta_u \\varphi(\\beta_u) + \\beta_l \\varphi(\\beta_l)}{\\sigma_Y^2}
      s_{rpv} T_v \\le 0.

The mean lies strictly inside its band, so ``R`` decreases strictly with ``sigma_Y`` and
``R_rp >= target`` is *equivalent* to ``sigma_Y <= sigma*_rp`` with ``R(sigma*_rp) = target``
(``sigma* = b / Phi^-1((1 + target)/2)`` for a symmetric band ``+-b``). The cost is the paper's
eq. 34, ``Cost(T) = sum_v w_v / T_v``.

Two formulations:

* :func:`allocate_min_cost`, the standard one: minimize ``Cost(T)`` subject to
  ``R_rp(T) >= target`` for every response and position (one smooth constraint each, exact) and
  the bounds. In ``x = log(T / T0)`` the cost is a sum of exponentials and the variance form of
  the constraints, ``log(sigma*^2) - log(sum_v s_v T_v^2) >= 0``, is concave: the problem is
  convex (a geometric program) and its KKT point is the global optimum.
* :func:`allocate_paper`, the paper's eq. 32-34: minimize
  ``I(T) = sum_r ((Rmin_r(T) - target) / target)^2`` with ``Rmin_r = min_p R_rp`` subject to
  ``Cost(T) <= cap`` and the bounds. The non-smooth ``min`` is replaced by the
  Kreisselmeier-Steinhauser soft-min (:func:`ks_min`),
  ``min_p R_p - log(n_p)/rho <= KS_rho(R) <= min_p R_p``, with ``rho`` chosen so that the gap
  bound is ``ks_gap * target`` (``1e-6`` relative by default), solved by continuation in
  ``rho``; ``I`` is reported with the true ``min``. Where ``R`` rounds to 1 the objective is
  flat; a warm start in ``-log(1 - R)`` (same zero set) leaves such plateaus.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize
from scipy.special import log_ndtr, ndtr, ndtri

from .exceptions import ConvergenceError, ConvergenceWarning, InputError
from .linear_variance import (
    check_correlation,
    quadratic_variance,
    quadratic_variance_half_gradient,
    variance_matrices,
)
from .results import _Frozen

__all__ = [
    "AllocationCheck",
    "AllocationProblem",
    "AllocationRecord",
    "AllocationResult",
    "allocate_min_cost",
    "allocate_paper",
    "ks_min",
    "paper_objective",
    "verify_allocation",
]

_METHODS = ("SLSQP", "trust-constr")
#: A point that violates a constraint by at most this relative amount is pulled back inside.
_RESTORE_TOL = 1e-6
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


# --------------------------------------------------------------------------------------------
# Soft minimum
# --------------------------------------------------------------------------------------------


def ks_min(values: ArrayLike, rho: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Kreisselmeier-Steinhauser soft minimum over the last axis, and its gradient.

    .. math::

        KS_\\rho(R) = -\\frac{1}{\\rho} \\log \\sum_p e^{-\\rho R_p}
        = m - \\frac{1}{\\rho} \\log \\sum_p e^{-\\rho (R_p - m)}, \\quad m = \\min_p R_p,

    evaluated with the shift ``m`` (log-sum-exp) so that no exponential overflows. Since the sum
    holds the term ``e^0 = 1`` and at most ``n`` terms ``<= 1``,
    ``m - log(n)/rho <= KS_rho(R) <= m`` (equality on the left when all ``R_p`` are equal).
    The gradient is the soft-max weight vector
    ``dKS/dR_p = e^{-rho (R_p - m)} / sum_q e^{-rho (R_q - m)}`` (positive, summing to 1).

    Args:
        values: Array ``(..., n)``; the minimum is taken over the last axis.
        rho: Sharpness ``> 0``; ``inf`` gives the exact minimum (weights on the first argmin).

    Returns:
        ``(ks, weights)``: ``ks`` of shape ``(...)`` and ``dks/dvalues`` of shape ``(..., n)``.

    Raises:
        InputError: If ``values`` is empty or not finite, or ``rho <= 0``.
    """
    r = np.asarray(values, dtype=float)
    if r.ndim == 0 or r.shape[-1] == 0:
        raise InputError(f"ks_min: values must have a non-empty last axis, got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise InputError(f"ks_min: values must be finite, got {r[~np.isfinite(r)][0]}")
    if not (isinstance(rho, int | float | np.floating) and rho > 0):
        raise InputError(f"ks_min: rho must be > 0, got rho={rho!r}")
    m = np.min(r, axis=-1, keepdims=True)
    if math.isinf(rho):
        weights = np.zeros_like(r)
        np.put_along_axis(weights, np.argmin(r, axis=-1)[..., None], 1.0, axis=-1)
        return m[..., 0], weights
    e = np.exp(-rho * (r - m))
    total = np.sum(e, axis=-1, keepdims=True)
    ks = m - np.log(total) / rho
    return ks[..., 0], e / total


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


def _float_array(name: str, value: Any, shape: tuple[int, ...] | None = None) -> NDArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers, got {name}={value!r}") from None
    if shape is not None and arr.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got shape {arr.shape}")
    return arr


def _band(name: str, value: Any, shape: tuple[int, int]) -> NDArray:
    arr = _float_array(name, value)
    try:
        return np.array(np.broadcast_to(arr, shape))
    except ValueError:
        raise InputError(
            f"{name} must have shape {shape} (or broadcast to it), got shape {arr.shape}"
        ) from None


def _first_bad(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _index(idx: tuple[int, ...]) -> str:
    return "[" + ", ".join(str(i) for i in idx) + "]"


def _require_finite(name: str, arr: NDArray) -> None:
    bad = ~np.isfinite(arr)
    if np.any(bad):
        idx = _first_bad(bad)
        raise InputError(f"{name} must be finite, got {name}{_index(idx)}={arr[idx]}")


def _names(kind: str, value: Sequence[str] | None, n: int, default: str) -> tuple[str, ...]:
    if value is None:
        return tuple(f"{default}{i}" for i in range(n))
    names = tuple(value)
    if len(names) != n or not all(isinstance(s, str) for s in names):
        raise InputError(f"{kind} must be {n} strings, got {kind}={value!r}")
    if len(set(names)) != n:
        raise InputError(f"{kind} must be unique, got {kind}={value!r}")
    return names


def _check_target(target: float) -> float:
    if not (isinstance(target, int | float | np.floating) and 0.0 < target < 1.0):
        raise InputError(f"target must be a reliability in (0, 1), got target={target!r}")
    return float(target)


def _check_options(name: str, tol: float, max_iter: int, on_failure: str) -> None:
    if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
        raise InputError(f"{name}: tol must be > 0, got tol={tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 1:
        raise InputError(f"{name}: max_iter must be an integer >= 1, got max_iter={max_iter!r}")
    if on_failure not in ("warn", "raise"):
        raise InputError(f"{name}: on_failure must be 'warn' or 'raise', got {on_failure!r}")


def _bphi(beta: NDArray[np.float64]) -> NDArray[np.float64]:
    """``beta * phi(beta)``, 0 for infinite ``beta``."""
    finite = np.isfinite(beta)
    b = np.where(finite, beta, 0.0)
    return np.where(finite, b * np.exp(-0.5 * b * b) / math.sqrt(2.0 * math.pi), 0.0)


# --------------------------------------------------------------------------------------------
# Problem
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False, kw_only=True)
class AllocationProblem:
    """A tolerance-allocation problem: gradients, limit bands, tolerances, bounds, cost weights.

    Every array argument accepts any array-like; it is validated and stored as a read-only
    ``float`` (``int`` for ``component_variable``) copy. Shapes: ``n_r`` responses, ``n_p``
    positions, ``n_c`` components, ``n_v`` variables. A scalar given for ``t_min``, ``t_max``,
    ``factor`` or ``weights`` applies to every variable.

    Attributes:
        gradients: ``a[r, p, c] = dY_r / dx_c`` at the mean design at position ``p``, shape
            ``(n_r, n_p, n_c)``, in response units per gradient unit.
        mean: Response at the mean design ``mu[r, p]``, shape ``(n_r, n_p)``.
        lower: Lower limits, shape ``(n_r, n_p)`` (any shape broadcasting to it, e.g.
            ``(n_r, 1)`` for one band per response); ``-inf`` for none. ``lower < mean``.
        upper: Upper limits, like ``lower``; ``+inf`` for none. ``mean < upper``.
        component_variable: Variable index ``v(c)`` of every component, integers in
            ``[0, n_v)``, shape ``(n_c,)``; every variable owns at least one component.
        tolerances: Initial tolerances ``T0`` (the default start point and the reference of
            ``cost_cap_ratio``), shape ``(n_v,)``, ``t_min <= T0 <= t_max``, caller's units.
        t_min: Lower bounds of the tolerances, ``> 0``, shape ``(n_v,)``.
        t_max: Upper bounds of the tolerances, ``>= t_min``, finite, shape ``(n_v,)``;
            ``t_max == t_min`` fixes the variable (it is left out of the optimization).
        factor: Unit factor ``f_v`` (caller's unit -> gradient unit), ``> 0``; default 1.
        weights: Cost weights ``w_v > 0`` of ``Cost = sum w_v / T_v``; default 1.
        sigma_rule: ``k`` in ``sigma = T f / k`` (``T = k sigma``), ``> 0``; default 3.
        variable_names: Names of the variables; default ``("v0", "v1", ...)``.
        response_names: Names of the responses; default ``("r0", "r1", ...)``.
        correlation: Linear correlation ``R`` of the components, shape ``(n_c, n_c)``;
            ``None`` (default): independent. With it the response variance is
            ``T^T Q T`` (:mod:`reliability.linear_variance`: ``Sigma = D R D`` with
            ``D = diag(T_v(c) f_v(c) / k)``), its gradient ``2 Q T`` exact. A negative
            entry of ``Q`` makes the min-cost problem non-convex in ``log T`` (its KKT point
            is then a local optimum) and ``R`` no longer decreasing in every tolerance.
    """

    gradients: NDArray[np.float64]
    mean: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    component_variable: NDArray[np.int64]
    tolerances: NDArray[np.float64]
    t_min: NDArray[np.float64]
    t_max: NDArray[np.float64]
    factor: NDArray[np.float64] | None = None
    weights: NDArray[np.float64] | None = None
    sigma_rule: float = 3.0
    variable_names: tuple[str, ...] | None = None
    response_names: tuple[str, ...] | None = None
    correlation: NDArray[np.float64] | None = None
    _s: NDArray[np.float64] = field(init=False, repr=False)
    _q: NDArray[np.float64] | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        a = _float_array("gradients", self.gradients)
        if a.ndim != 3 or 0 in a.shape:
            raise InputError(
                f"gradients must have shape (n_r, n_p, n_c) with no empty axis, got shape {a.shape}"
            )
        _require_finite("gradients", a)
        n_r, n_p, n_c = a.shape
        mean = _float_array("mean", self.mean, (n_r, n_p))
        _require_finite("mean", mean)
        lo = _band("lower", self.lower, (n_r, n_p))
        up = _band("upper", self.upper, (n_r, n_p))
        for name, arr in (("lower", lo), ("upper", up)):
            if np.any(np.isnan(arr)):
                raise InputError(
                    f"{name} must not be NaN, got {name}{_index(_first_bad(np.isnan(arr)))}=nan"
                )
        if np.any(lo >= up):
            idx = _first_bad(lo >= up)
            raise InputError(
                f"lower must be < upper, got lower{_index(idx)}={lo[idx]} >= "
                f"upper{_index(idx)}={up[idx]}"
            )
        for name, bad in (("lower", ~(lo < mean)), ("upper", ~(mean < up))):
            if np.any(bad):
                idx = _first_bad(bad)
                raise InputError(
                    f"the mean must lie strictly inside its band, got mean{_index(idx)}="
                    f"{mean[idx]} and {name}{_index(idx)}={(lo if name == 'lower' else up)[idx]}"
                )

        t0 = _float_array("tolerances", self.tolerances)
        if t0.ndim != 1 or t0.size == 0:
            raise InputError(f"tolerances must have shape (n_v,), got shape {t0.shape}")
        n_v = t0.size
        vnames = _names("variable_names", self.variable_names, n_v, "v")
        rnames = _names("response_names", self.response_names, n_r, "r")

        cv_raw = np.asarray(self.component_variable)
        if cv_raw.shape != (n_c,):
            raise InputError(
                f"component_variable must have shape (n_c,) = ({n_c},), got shape {cv_raw.shape}"
            )
        try:
            cv_f = cv_raw.astype(float)
        except (TypeError, ValueError):
            raise InputError(
                f"component_variable must hold integers, got {self.component_variable!r}"
            ) from None
        bad = ~np.isfinite(cv_f) | (cv_f != np.round(cv_f)) | (cv_f < 0) | (cv_f >= n_v)
        if np.any(bad):
            idx = _first_bad(bad)
            raise InputError(
                f"component_variable must hold integers in [0, {n_v}), got "
                f"component_variable{_index(idx)}={cv_raw[idx]!r}"
            )
        cv = cv_f.astype(np.int64)
        counts = np.bincount(cv, minlength=n_v)
        if np.any(counts == 0):
            v = int(np.argmin(counts))
            raise InputError(
                f"variable {vnames[v]!r} (index {v}) owns no component in component_variable"
            )

        def per_variable(name: str, value: Any, default: float | None) -> NDArray[np.float64]:
            arr = np.full(n_v, default) if value is None else _float_array(name, value)
            if arr.ndim == 0:
                arr = np.full(n_v, float(arr))
            if arr.shape != (n_v,):
                raise InputError(f"{name} must have shape (n_v,) = ({n_v},), got shape {arr.shape}")
            _require_finite(name, arr)
            if np.any(arr <= 0.0):
                v = int(np.argmin(arr))
                raise InputError(
                    f"{name} must be > 0, got {name}[{v}]={arr[v]} (variable {vnames[v]!r})"
                )
            return arr

        t0 = per_variable("tolerances", t0, None)
        t_min = per_variable("t_min", self.t_min, None)
        t_max = per_variable("t_max", self.t_max, None)
        factor = per_variable("factor", self.factor, 1.0)
        weights = per_variable("weights", self.weights, 1.0)
        if np.any(t_min > t_max):
            v = int(np.argmax(t_min - t_max))
            raise InputError(
                f"t_min must be <= t_max, got t_min[{v}]={t_min[v]} > t_max[{v}]={t_max[v]} "
                f"(variable {vnames[v]!r})"
            )
        out = (t0 < t_min) | (t0 > t_max)
        if np.any(out):
            v = int(np.argmax(out))
            raise InputError(
                f"tolerances must lie within [t_min, t_max], got tolerances[{v}]={t0[v]} outside "
                f"[{t_min[v]}, {t_max[v]}] (variable {vnames[v]!r})"
            )
        k = self.sigma_rule
        if not (isinstance(k, int | float | np.floating) and math.isfinite(k) and k > 0):
            raise InputError(f"sigma_rule must be a finite number > 0, got sigma_rule={k!r}")

        # s[r, p, v] = sum_{c in v} (a[r, p, c] f_v / k)^2, so sigma_Y^2 = s @ T^2.
        onehot = np.zeros((n_c, n_v))
        onehot[np.arange(n_c), cv] = 1.0
        s = ((a * (factor[cv] / float(k))) ** 2) @ onehot
        corr, q = None, None
        if self.correlation is not None:
            corr = check_correlation(self.correlation, n_c)
            if not np.array_equal(corr, np.eye(n_c)):  # independent: the diagonal form
                q = variance_matrices(a * (factor[cv] / float(k)), cv, n_v, corr)
                q.setflags(write=False)
                s = np.einsum("...vv->...v", q).copy()
            else:
                corr = None

        for name, arr in (
            ("gradients", a),
            ("mean", mean),
            ("lower", lo),
            ("upper", up),
            ("component_variable", cv),
            ("tolerances", t0),
            ("t_min", t_min),
            ("t_max", t_max),
            ("factor", factor),
            ("weights", weights),
            ("_s", s),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "correlation", corr)
        object.__setattr__(self, "_q", q)
        object.__setattr__(self, "sigma_rule", float(k))
        object.__setattr__(self, "variable_names", vnames)
        object.__setattr__(self, "response_names", rnames)

    # -- sizes ---------------------------------------------------------------------------------

    @property
    def n_responses(self) -> int:
        """``n_r``."""
        return int(self.gradients.shape[0])

    @property
    def n_positions(self) -> int:
        """``n_p``."""
        return int(self.gradients.shape[1])

    @property
    def n_components(self) -> int:
        """``n_c``."""
        return int(self.gradients.shape[2])

    @property
    def n_variables(self) -> int:
        """``n_v``."""
        return int(self.tolerances.shape[0])

    @property
    def variance_coefficients(self) -> NDArray[np.float64]:
        """``s[r, p, v] = sum_{c in v} (a[r,p,c] f_v / k)^2``: ``sigma_Y^2 = s @ T^2``
        (independent components; with a correlation, the diagonal of ``Q``)."""
        return self._s

    @property
    def variance_matrices(self) -> NDArray[np.float64] | None:
        """``Q[r, p]`` of ``sigma_Y^2 = T^T Q T`` with a correlation, else ``None``."""
        return self._q

    def response_variance(self, T: ArrayLike) -> NDArray[np.float64]:
        """``sigma_Y^2[r, p]``: ``s @ T^2``, or ``T^T Q T`` with a correlation."""
        return self._variance(self.check_tolerances(T))

    def response_variance_half_gradient(self, T: ArrayLike) -> NDArray[np.float64]:
        """``(1/2) d sigma_Y^2 / d T_v``: ``s T``, or ``Q T``; shape ``(n_r, n_p, n_v)``."""
        return self._half_dvar(self.check_tolerances(T))

    def _variance(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._s @ (t * t) if self._q is None else quadratic_variance(self._q, t)

    def _half_dvar(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._s * t if self._q is None else quadratic_variance_half_gradient(self._q, t)

    def describe(self, r: int, p: int) -> str:
        """``"response 'toe' (index 0) at position 3"``, for messages."""
        return f"response {self.response_names[r]!r} (index {r}) at position {p}"

    # -- evaluation ----------------------------------------------------------------------------

    def check_tolerances(self, T: ArrayLike, name: str = "T") -> NDArray[np.float64]:
        """Validate a tolerance vector: shape ``(n_v,)``, finite, ``> 0``; return a copy."""
        t = _float_array(name, T, (self.n_variables,))
        _require_finite(name, t)
        if np.any(t <= 0.0):
            v = int(np.argmin(t))
            raise InputError(
                f"{name} must be > 0, got {name}[{v}]={t[v]} (variable {self.variable_names[v]!r})"
            )
        return t

    def component_std(self, T: ArrayLike) -> NDArray[np.float64]:
        """``sigma_c = T_{v(c)} f_{v(c)} / k``, shape ``(n_c,)``."""
        t = self.check_tolerances(T)
        cv = self.component_variable
        return t[cv] * self.factor[cv] / self.sigma_rule

    def response_std(self, T: ArrayLike) -> NDArray[np.float64]:
        """``sigma_Y[r, p] = sqrt(sum_c (a[r,p,c] sigma_c)^2)``, shape ``(n_r, n_p)``."""
        t = self.check_tolerances(T)
        return np.sqrt(self._variance(t))

    def _betas(self, t: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        sigma = np.sqrt(self._variance(t))
        with np.errstate(divide="ignore"):
            beta_u = (self.upper - self.mean) / sigma
            beta_l = (self.mean - self.lower) / sigma
        return sigma, beta_u, beta_l

    def reliability(self, T: ArrayLike) -> NDArray[np.float64]:
        """MVFO ``R[r, p] = P(lower < Y < upper) = 1 - Phi(-beta_u) - Phi(-beta_l)``.

        Args:
            T: Tolerances, shape ``(n_v,)``.

        Returns:
            Array ``(n_r, n_p)``; 1 where ``sigma_Y = 0``.
        """
        _, beta_u, beta_l = self._betas(self.check_tolerances(T))
        return 1.0 - ndtr(-beta_u) - ndtr(-beta_l)

    def reliability_gradient(self, T: ArrayLike) -> NDArray[np.float64]:
        """Exact ``dR[r,p]/dT_v = -(beta_u phi(beta_u) + beta_l phi(beta_l)) s_rpv T_v / sigma^2``.

        Args:
            T: Tolerances, shape ``(n_v,)``.

        Returns:
            Array ``(n_r, n_p, n_v)`` (all entries ``<= 0``; 0 where ``sigma_Y = 0``).
        """
        t = self.check_tolerances(T)
        sigma, beta_u, beta_l = self._betas(t)
        var = sigma * sigma
        scale = np.where(var > 0.0, -(_bphi(beta_u) + _bphi(beta_l)) / np.where(var > 0, var, 1), 0)
        return scale[..., None] * self._half_dvar(t)

    def min_reliability(self, T: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """``Rmin_r = min_p R[r, p]`` and the position where it is reached.

        Returns:
            ``(rmin, position)``, both of shape ``(n_r,)`` (first position on ties).
        """
        r = self.reliability(T)
        return np.min(r, axis=1), np.argmin(r, axis=1)

    def ks_min_reliability(
        self, T: ArrayLike, rho: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """KS soft-min over the positions, ``KS_rho(R[r, :])``, and its gradient.

        ``dKS_r/dT_v = sum_p w_rp dR_rp/dT_v`` with the soft-max weights of :func:`ks_min`.

        Returns:
            ``(ks, gradient)`` of shapes ``(n_r,)`` and ``(n_r, n_v)``.
        """
        ks, w = ks_min(self.reliability(T), rho)
        return ks, np.einsum("rp,rpv->rv", w, self.reliability_gradient(T))

    def log_failure_probability(
        self, T: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``log pf[r, p]``, ``pf = 1 - R = Phi(-beta_u) + Phi(-beta_l)``, and its gradient.

        Computed with ``log Phi`` (``scipy.special.log_ndtr``), so it stays accurate and its
        gradient stays non-zero where ``R`` rounds to 1 (``beta`` up to ~1e150):

        .. math::

            \\frac{\\partial \\log p_f}{\\partial T_v}
            = \\frac{\\beta_u \\varphi(\\beta_u) + \\beta_l \\varphi(\\beta_l)}{p_f}
              \\frac{s_{rpv} T_v}{\\sigma_Y^2} \\ge 0,

        each ``beta phi(beta) / pf`` evaluated as ``beta exp(log phi(beta) - log pf)``.

        Returns:
            ``(log_pf, gradient)`` of shapes ``(n_r, n_p)`` and ``(n_r, n_p, n_v)``;
            ``log_pf = -inf`` (gradient 0) where ``sigma_Y = 0`` or both limits are infinite.
        """
        t = self.check_tolerances(T)
        sigma, beta_u, beta_l = self._betas(t)
        log_pf = np.logaddexp(log_ndtr(-beta_u), log_ndtr(-beta_l))
        finite = np.isfinite(log_pf)
        lp = np.where(finite, log_pf, 0.0)

        def term(beta: NDArray[np.float64]) -> NDArray[np.float64]:
            ok = np.isfinite(beta) & finite
            b = np.where(ok, beta, 0.0)
            return np.where(ok, b * np.exp(-0.5 * b * b - _LOG_SQRT_2PI - lp), 0.0)

        var = np.where(finite, sigma * sigma, 1.0)
        scale = np.where(finite, (term(beta_u) + term(beta_l)) / var, 0.0)
        return log_pf, scale[..., None] * self._half_dvar(t)

    def cost(self, T: ArrayLike) -> float:
        """``Cost(T) = sum_v w_v / T_v`` (eq. 34)."""
        return float(np.sum(self.weights / self.check_tolerances(T)))

    def cost_gradient(self, T: ArrayLike) -> NDArray[np.float64]:
        """``dCost/dT_v = -w_v / T_v^2``, shape ``(n_v,)``."""
        t = self.check_tolerances(T)
        return -self.weights / (t * t)

    def admissible_std(self, target: float) -> NDArray[np.float64]:
        """Largest ``sigma*[r, p]`` with ``R >= target``: the root of ``R(sigma*) = target``.

        ``R`` decreases strictly with ``sigma_Y`` (the mean is inside the band), so
        ``R >= target <=> sigma_Y <= sigma*``. With ``t = 1/sigma``, ``d_u = upper - mu``,
        ``d_l = mu - lower`` and ``d = min(d_u, d_l)``, the failure probability
        ``Phi(-d_u t) + Phi(-d_l t)`` lies between ``Phi(-d t)`` and ``2 Phi(-d t)``, which
        brackets the root in ``t`` in ``[-Phi^-1(1 - target)/d, -Phi^-1((1 - target)/2)/d]``;
        it is found by bisection to machine precision. ``inf`` when both limits are infinite.
        A symmetric band ``+-b`` gives ``b / Phi^-1((1 + target)/2)``.

        Returns:
            Array ``(n_r, n_p)``.
        """
        alpha = 1.0 - _check_target(target)
        du = self.upper - self.mean
        dl = self.mean - self.lower
        d = np.minimum(du, dl)
        finite = np.isfinite(d)
        d = np.where(finite, d, 1.0)
        lo = np.maximum(-ndtri(alpha) / d, 0.0)
        hi = -ndtri(alpha / 2.0) / d
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            pf = ndtr(-du * mid) + ndtr(-dl * mid)
            above = pf > alpha  # still too unreliable: t must grow
            lo = np.where(above, mid, lo)
            hi = np.where(above, hi, mid)
            if np.all(hi - lo <= 2.0 * np.finfo(float).eps * hi):
                break
        return np.where(finite, 1.0 / hi, np.inf)


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AllocationRecord(_Frozen):
    """One optimizer iteration (record 0 is the start point).

    Attributes:
        iteration: 0 for the start point, then 1, 2, ... (counted across continuation stages).
        objective: Objective of the formulation: ``Cost`` for min-cost, ``I`` with the true
            ``min`` for the paper formulation.
        cost: ``Cost(T)``.
        min_reliability: ``Rmin_r``, shape ``(n_r,)``.
        tolerances: ``T`` of the iterate (clipped to the bounds), shape ``(n_v,)``.
    """

    iteration: int
    objective: float
    cost: float
    min_reliability: NDArray[np.float64]
    tolerances: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class AllocationResult(_Frozen):
    """Result of :func:`allocate_min_cost` or :func:`allocate_paper`.

    A result with ``success=False`` holds the last iterate, not an optimum; ``message`` says
    why (optimizer failure, violated reliability constraint or cost cap).

    Attributes:
        success: The optimizer converged *and* the final point was verified feasible (every
            ``R[r, p] >= target - feasibility_tol`` for min-cost; ``Cost <= cap`` for paper;
            bounds for both).
        message: Optimizer message, followed by the verification outcome.
        formulation: ``"min_cost"`` or ``"paper"``.
        method: The scipy method, e.g. ``"SLSQP"``.
        target: Target reliability.
        T0: Start tolerances.
        T_opt: Final tolerances.
        cost_initial: ``Cost(T0)``.
        cost_optimal: ``Cost(T_opt)``.
        min_reliability_initial: ``Rmin_r(T0)``, shape ``(n_r,)``.
        min_position_initial: Positions of those minima, shape ``(n_r,)``.
        min_reliability_optimal: ``Rmin_r(T_opt)``.
        min_position_optimal: Positions of those minima.
        objective_initial: Formulation objective at ``T0`` (``Cost`` or ``I`` with true min).
        objective_optimal: Formulation objective at ``T_opt``.
        worst_margin: ``min_{r,p} (R[r, p](T_opt) - target)``.
        iterations: Optimizer iterations (summed over continuation stages).
        n_evaluations: Objective evaluations.
        history: Per-iteration records, record 0 at ``T0``.
        cost_cap: The cost cap (paper formulation), else None.
        rho: KS sharpness of the last stage (paper formulation with ``n_p > 1``), else None.
        ks_gap: Bound ``log(n_p)/rho`` on ``Rmin - KS`` at the last stage, else None.
        variable_names: Names of the variables.
        response_names: Names of the responses.
    """

    success: bool
    message: str
    formulation: str
    method: str
    target: float
    T0: NDArray[np.float64]
    T_opt: NDArray[np.float64]
    cost_initial: float
    cost_optimal: float
    min_reliability_initial: NDArray[np.float64]
    min_position_initial: NDArray[np.int64]
    min_reliability_optimal: NDArray[np.float64]
    min_position_optimal: NDArray[np.int64]
    objective_initial: float
    objective_optimal: float
    worst_margin: float
    iterations: int
    n_evaluations: int
    history: tuple[AllocationRecord, ...]
    cost_cap: float | None = None
    rho: float | None = None
    ks_gap: float | None = None
    variable_names: tuple[str, ...] = ()
    response_names: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class AllocationCheck(_Frozen):
    """Independent verification of a tolerance vector (:func:`verify_allocation`).

    Attributes:
        reliability: ``R[r, p]``, shape ``(n_r, n_p)``.
        min_reliability: ``Rmin_r``, shape ``(n_r,)``.
        min_position: Position of each minimum, shape ``(n_r,)``.
        worst_margin: ``min_{r,p} (R[r, p] - target)``.
        worst_response: Response index of the worst margin.
        worst_position: Position index of the worst margin.
        cost: ``Cost(T)``.
        within_bounds: ``t_min <= T <= t_max`` (to ``1e-12`` relative).
        feasible: ``within_bounds`` and ``worst_margin >= -tol``.
        target: The target used.
        tol: The tolerance used.
    """

    reliability: NDArray[np.float64]
    min_reliability: NDArray[np.float64]
    min_position: NDArray[np.int64]
    worst_margin: float
    worst_response: int
    worst_position: int
    cost: float
    within_bounds: bool
    feasible: bool
    target: float
    tol: float


def verify_allocation(
    problem: AllocationProblem, T: ArrayLike, *, target: float = 0.997, tol: float = 1e-9
) -> AllocationCheck:
    """Recompute every ``R[r, p]`` at ``T`` and compare with ``target``.

    Args:
        problem: The allocation problem.
        T: Tolerances, shape ``(n_v,)``.
        target: Target reliability in ``(0, 1)``.
        tol: Allowed shortfall: feasible if ``R[r, p] >= target - tol`` everywhere.

    Returns:
        :class:`AllocationCheck`.
    """
    target = _check_target(target)
    if not (isinstance(tol, int | float) and tol >= 0):
        raise InputError(f"verify_allocation: tol must be >= 0, got tol={tol!r}")
    t = problem.check_tolerances(T)
    rel = problem.reliability(t)
    margin = rel - target
    r, p = np.unravel_index(int(np.argmin(margin)), margin.shape)
    slack = 1e-12 * np.maximum(problem.t_max, 1.0)
    within = bool(np.all(t >= problem.t_min - slack) and np.all(t <= problem.t_max + slack))
    worst = float(margin[r, p])
    return AllocationCheck(
        reliability=rel,
        min_reliability=np.min(rel, axis=1),
        min_position=np.argmin(rel, axis=1),
        worst_margin=worst,
        worst_response=int(r),
        worst_position=int(p),
        cost=problem.cost(t),
        within_bounds=within,
        feasible=within and worst >= -tol,
        target=target,
        tol=float(tol),
    )


# --------------------------------------------------------------------------------------------
# Optimizer plumbing
# --------------------------------------------------------------------------------------------


class _Recorder:
    """Callback collecting :class:`AllocationRecord` s; counts iterations across stages."""

    def __init__(self, to_t: Callable[[NDArray], NDArray], objective: Callable) -> None:
        self.to_t = to_t
        self.objective = objective
        self.records: list[AllocationRecord] = []

    def record(self, t: NDArray[np.float64], problem: AllocationProblem) -> None:
        self.records.append(
            AllocationRecord(
                iteration=len(self.records),
                objective=float(self.objective(t)),
                cost=problem.cost(t),
                min_reliability=problem.min_reliability(t)[0],
                tolerances=t,
            )
        )

    def callback(self, problem: AllocationProblem) -> Callable[..., None]:
        def cb(xk: Any, *_: Any) -> None:
            x = xk.x if hasattr(xk, "x") else xk
            self.record(self.to_t(np.asarray(x, dtype=float)), problem)

        return cb


class _LogScale:
    """``x = log(T / T0)`` over the free variables; a variable with ``t_min == t_max`` is fixed.

    Derivatives in ``x`` are ``T dF/dT`` restricted to the free variables (:meth:`grad`).
    """

    def __init__(self, problem: AllocationProblem, t0: NDArray[np.float64]) -> None:
        self.problem = problem
        self.free = problem.t_min < problem.t_max
        if not np.any(self.free):
            raise InputError("every variable is fixed (t_min == t_max): nothing to optimize")
        self.t0 = np.where(self.free, t0, problem.t_min)
        self.lo = np.log(problem.t_min[self.free] / self.t0[self.free])
        self.hi = np.log(problem.t_max[self.free] / self.t0[self.free])
        self.bounds = list(zip(self.lo, self.hi, strict=True))
        self.x0 = np.zeros(int(np.sum(self.free)))

    def raw(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        t = self.t0.copy()
        t[self.free] = self.t0[self.free] * np.exp(x)
        return t

    def clipped(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.clip(self.raw(x), self.problem.t_min, self.problem.t_max)

    def clip_x(self, x: Any) -> NDArray[np.float64]:
        return np.clip(np.asarray(x, dtype=float), self.lo, self.hi)

    def grad(self, g_t: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        return (g_t * t)[..., self.free]


def _start(problem: AllocationProblem, T0: ArrayLike | None) -> NDArray[np.float64]:
    if T0 is None:
        return np.array(problem.tolerances)
    t0 = problem.check_tolerances(T0, "T0")
    out = (t0 < problem.t_min) | (t0 > problem.t_max)
    if np.any(out):
        v = int(np.argmax(out))
        raise InputError(
            f"T0 must lie within [t_min, t_max], got T0[{v}]={t0[v]} outside "
            f"[{problem.t_min[v]}, {problem.t_max[v]}] (variable {problem.variable_names[v]!r})"
        )
    return t0


def _run(
    fun: Callable,
    jac: Callable,
    x0: NDArray[np.float64],
    bounds: list[tuple[float, float]],
    constraints: list[dict[str, Any]],
    method: str,
    tol: float,
    max_iter: int,
    callback: Callable,
) -> Any:
    if method == "SLSQP":
        options: dict[str, Any] = {"ftol": tol, "maxiter": max_iter}
    else:
        options = {"gtol": tol, "xtol": tol, "maxiter": max_iter}
    with warnings.catch_warnings():
        # trust-constr warns about equal bounds and about its own tolerance handling.
        warnings.simplefilter("ignore", UserWarning)
        return minimize(
            fun,
            x0,
            jac=jac,
            bounds=bounds,
            constraints=constraints,
            method=method,
            options=options,
            callback=callback,
        )


def _finish(message: str, success: bool, on_failure: str, iterations: int, residual: float) -> None:
    if success:
        return
    if on_failure == "raise":
        raise ConvergenceError(
            message, method="tolerance allocation", iterations=iterations, residual=residual
        )
    warnings.warn(message, ConvergenceWarning, stacklevel=3)


# --------------------------------------------------------------------------------------------
# Formulations
# --------------------------------------------------------------------------------------------


def allocate_min_cost(
    problem: AllocationProblem,
    *,
    target: float = 0.997,
    T0: ArrayLike | None = None,
    method: str = "SLSQP",
    constraint: str = "variance",
    tol: float = 1e-12,
    max_iter: int = 500,
    feasibility_tol: float = 1e-9,
    on_failure: str = "warn",
) -> AllocationResult:
    """Cheapest tolerances meeting the target reliability at every response and position.

    .. math::

        \\min_T \\; \\sum_v w_v / T_v \\quad \\text{s.t.} \\quad R_{rp}(T) \\ge R_t \\;
        \\forall r, p, \\qquad T_{min} \\le T \\le T_{max}.

    One smooth constraint per ``(r, p)``, no ``min``: exact. The optimizer works in
    ``x_v = log(T_v / T0_v)`` with the objective ``Cost(T) / Cost(T0)``
    (``dCost/dx_v = -w_v / T_v``). ``constraint="variance"`` (default) uses the equivalent
    ``c_rp = log(sigma*_rp^2) - log(sigma_Y,rp^2) >= 0`` (``sigma*`` from
    :meth:`AllocationProblem.admissible_std`, ``dc/dx_v = -2 s_rpv T_v^2 / sigma_Y^2``), which
    makes the problem convex; ``constraint="reliability"`` uses
    ``c_rp = (R_rp - target) / (1 - target) >= 0`` with ``dR/dx_v = T_v dR/dT_v``.
    Both have analytic Jacobians and the same solution.

    Before optimizing, ``R`` is evaluated at ``T = t_min``: ``R`` decreases with every ``T_v``,
    so if some ``R_rp(t_min) < target`` no allocation can meet the target and
    :class:`~reliability.InputError` names that response and position. After optimizing, the
    point is clipped to the bounds; if it exceeds some ``sigma*`` by at most ``1e-6`` relative
    (optimizer tolerance) it is scaled by ``min(sigma*/sigma_Y)`` (which raises every ``R``,
    never below ``t_min``). It is then verified with :func:`verify_allocation`: success requires
    the optimizer's success *and* ``R_rp >= target - feasibility_tol`` everywhere.

    Args:
        problem: The allocation problem.
        target: Target reliability in ``(0, 1)``; default 0.997 (the paper's text; its eq. 33
            prints 0.977).
        T0: Start tolerances, within the bounds; default ``problem.tolerances``.
        method: ``"SLSQP"`` (default) or ``"trust-constr"``.
        constraint: ``"variance"`` (default) or ``"reliability"``.
        tol: Optimizer tolerance (SLSQP ``ftol`` on ``Cost/Cost(T0)``; trust-constr
            ``gtol``/``xtol``).
        max_iter: Iteration budget.
        feasibility_tol: Allowed shortfall of ``R`` below ``target`` in the final check.
        on_failure: ``"warn"`` returns ``success=False`` with a
            :class:`~reliability.ConvergenceWarning`; ``"raise"`` raises
            :class:`~reliability.ConvergenceError`.

    Returns:
        :class:`AllocationResult` with ``formulation="min_cost"``, ``objective = Cost``.

    Raises:
        InputError: On bad options, or a target that cannot be met even at ``t_min``.
        ConvergenceError: If not successful and ``on_failure="raise"``.
    """
    target = _check_target(target)
    _check_options("allocate_min_cost", tol, max_iter, on_failure)
    if method not in _METHODS:
        raise InputError(f"allocate_min_cost: method must be one of {_METHODS}, got {method!r}")
    if constraint not in ("variance", "reliability"):
        raise InputError(
            f"allocate_min_cost: constraint must be 'variance' or 'reliability', got {constraint!r}"
        )
    if not (isinstance(feasibility_tol, int | float) and feasibility_tol >= 0):
        raise InputError(f"feasibility_tol must be >= 0, got feasibility_tol={feasibility_tol!r}")
    t0 = _start(problem, T0)

    # Reachability: R is largest with every tolerance at its lower bound.
    r_best = problem.reliability(problem.t_min)
    short = r_best < target
    if np.any(short):
        r, p = np.unravel_index(int(np.argmin(r_best)), r_best.shape)
        raise InputError(
            f"target={target} cannot be met: {problem.describe(int(r), int(p))} reaches only "
            f"R={r_best[r, p]:.6g} with every tolerance at t_min ({int(np.sum(short))} "
            f"(response, position) pair(s) short of the target)"
        )

    s = problem.variance_coefficients
    s_adm = problem.admissible_std(target)
    keep = np.isfinite(s_adm) & np.any(s > 0.0, axis=-1)  # others hold for any T
    log_adm2 = 2.0 * np.log(s_adm[keep])
    c0 = problem.cost(t0)
    sc = _LogScale(problem, t0)

    def fun(x: NDArray[np.float64]) -> float:
        return problem.cost(sc.raw(x)) / c0

    def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        t = sc.raw(x)
        return sc.grad(problem.cost_gradient(t), t) / c0

    if constraint == "variance":

        def cfun(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return log_adm2 - np.log(problem.response_variance(sc.raw(x))[keep])

        def cjac(x: NDArray[np.float64]) -> NDArray[np.float64]:
            t = sc.raw(x)
            var = problem.response_variance(t)[keep]
            return sc.grad(
                -2.0 * problem.response_variance_half_gradient(t)[keep] / var[:, None], t
            )

    else:

        def cfun(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return (problem.reliability(sc.raw(x))[keep] - target) / (1.0 - target)

        def cjac(x: NDArray[np.float64]) -> NDArray[np.float64]:
            t = sc.raw(x)
            return sc.grad(problem.reliability_gradient(t)[keep], t) / (1.0 - target)

    constraints = [{"type": "ineq", "fun": cfun, "jac": cjac}] if np.any(keep) else []
    recorder = _Recorder(sc.clipped, problem.cost)
    recorder.record(t0, problem)
    cb = recorder.callback(problem)
    res = _run(fun, jac, sc.x0, sc.bounds, constraints, method, tol, max_iter, cb)

    t = sc.clipped(sc.clip_x(res.x))
    if np.any(keep):
        q = float(np.max(np.sqrt(problem.response_variance(t)[keep]) / s_adm[keep]))
        if 1.0 < q <= 1.0 + _RESTORE_TOL:
            t = np.maximum(t / q, problem.t_min)
    check = verify_allocation(problem, t, target=target, tol=feasibility_tol)
    success = bool(res.success) and check.feasible
    message = f"{method}: {res.message}"
    if check.feasible:
        message += f"; verified: every R >= target - {feasibility_tol:g} at every position"
    else:
        message += (
            f"; NOT FEASIBLE: {problem.describe(check.worst_response, check.worst_position)} "
            f"has R={check.reliability[check.worst_response, check.worst_position]:.12g} < "
            f"target={target} (margin {check.worst_margin:.3g})"
            + ("" if check.within_bounds else "; tolerances outside their bounds")
        )
    iterations = int(getattr(res, "nit", len(recorder.records) - 1))
    _finish(message, success, on_failure, iterations, -check.worst_margin)
    rmin0, pos0 = problem.min_reliability(t0)
    return AllocationResult(
        success=success,
        message=message,
        formulation="min_cost",
        method=method,
        target=target,
        T0=t0,
        T_opt=t,
        cost_initial=c0,
        cost_optimal=check.cost,
        min_reliability_initial=rmin0,
        min_position_initial=pos0,
        min_reliability_optimal=check.min_reliability,
        min_position_optimal=check.min_position,
        objective_initial=c0,
        objective_optimal=check.cost,
        worst_margin=check.worst_margin,
        iterations=iterations,
        n_evaluations=int(getattr(res, "nfev", 0)),
        history=tuple(recorder.records),
        variable_names=problem.variable_names,
        response_names=problem.response_names,
    )


def _saturated(problem: AllocationProblem, t: NDArray[np.float64], target: float) -> list[int]:
    """Responses stuck on a plateau of ``R``: off target, movable, but insensitive.

    Response ``r`` is flagged when ``|Rmin_r - target| > 1e-3 (1 - target)``, the variables that
    act on it at its worst position could still move towards the target (some below ``t_max``
    if ``Rmin_r`` is above it, some above ``t_min`` if below), and yet
    ``max_v |T_v dRmin_r/dT_v| < 1e-10 (1 - target)``: ``R`` is saturated (``beta`` so large or
    so small that ``phi(beta)`` vanishes) and the optimizer stopped on a flat objective.
    """
    rel = problem.reliability(t)
    grad = problem.reliability_gradient(t)
    out = []
    for r in range(problem.n_responses):
        p = int(np.argmin(rel[r]))
        dev = rel[r, p] - target
        acts = problem.variance_coefficients[r, p] > 0.0
        movable = t < problem.t_max if dev > 0 else t > problem.t_min
        sensitivity = np.max(np.abs(grad[r, p] * t))
        if abs(dev) > 1e-3 * (1 - target) and np.any(acts & movable):
            if sensitivity < 1e-10 * (1 - target):
                out.append(r)
    return out


def _run_warm_start(
    problem: AllocationProblem,
    target: float,
    sc: _LogScale,
    x0: NDArray[np.float64],
    constraints: list[dict[str, Any]],
    tol: float,
    max_iter: int,
    callback: Callable[..., None],
) -> Any:
    """Warm start off a plateau: the paper's problem in ``u = -log pf`` instead of ``R``.

    Minimizes ``sum_r ((KS_r(u) - u_t) / u_t)^2``, ``u_t = -log(1 - target)``, with the KS
    soft-min of ``u_rp = -log pf_rp`` over the positions (``rho = 100 log n_p``: within 0.01
    of the minimum), subject to the same cost cap and bounds. Its zero set is the paper's
    (``Rmin_r = target``) but its gradient does not vanish where ``R`` rounds to 1.
    """
    u_t = -math.log(1.0 - target)
    n_p = problem.n_positions
    rho = 100.0 * math.log(n_p) if n_p > 1 else math.inf
    log_pf0, _ = problem.log_failure_probability(sc.raw(x0))
    keep = np.isfinite(log_pf0)  # pf = 0 identically elsewhere (no sensitivity, no limit)
    rows = [r for r in range(problem.n_responses) if np.any(keep[r])]

    def parts(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        t = sc.raw(x)
        log_pf, grad = problem.log_failure_probability(t)
        dev = np.empty(len(rows))
        d_dev = np.empty((len(rows), x.size))
        for i, r in enumerate(rows):
            ks, w = ks_min(-log_pf[r, keep[r]], rho)
            dev[i] = (ks - u_t) / u_t
            d_dev[i] = sc.grad(-(w @ grad[r, keep[r]]), t) / u_t
        return dev, d_dev

    ref = max(float(np.sum(parts(x0)[0] ** 2)), 1.0)

    def fun(x: NDArray[np.float64]) -> float:
        return float(np.sum(parts(x)[0] ** 2)) / ref

    def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        dev, d_dev = parts(x)
        return 2.0 * dev @ d_dev / ref

    return _run(fun, jac, x0, sc.bounds, constraints, "SLSQP", tol, max_iter, callback)


def paper_objective(problem: AllocationProblem, T: ArrayLike, *, target: float = 0.997) -> float:
    """The paper's eq. 32 with the true minimum: ``I = sum_r ((Rmin_r - target)/target)^2``."""
    target = _check_target(target)
    rmin, _ = problem.min_reliability(T)
    return float(np.sum(((rmin - target) / target) ** 2))


def allocate_paper(
    problem: AllocationProblem,
    *,
    target: float = 0.997,
    cost_cap: float | None = None,
    cost_cap_ratio: float | None = None,
    T0: ArrayLike | None = None,
    ks_gap: float = 1e-6,
    continuation: bool = True,
    warm_start: bool | None = None,
    tol: float = 1e-12,
    max_iter: int = 500,
    cost_tol: float = 1e-9,
    on_failure: str = "warn",
) -> AllocationResult:
    """The paper's formulation (eq. 32-34): reliabilities closest to the target under a cost cap.

    .. math::

        \\min_T \\; I(T) = \\sum_r \\left(\\frac{R_{min,r}(T) - R_t}{R_t}\\right)^2, \\quad
        R_{min,r} = \\min_p R_{rp}, \\quad \\text{s.t.} \\quad \\sum_v w_v / T_v \\le C_{cap},
        \\quad T_{min} \\le T \\le T_{max}.

    ``I`` penalizes a minimum reliability above the target as well as below it, so an
    epigraph reformulation of ``min`` (which only bounds it from above) is not exact. The
    ``min`` over positions is therefore replaced by the KS soft-min (:func:`ks_min`):
    ``Rmin_r - log(n_p)/rho <= KS_r <= Rmin_r``, with ``rho = log(n_p) / (ks_gap * target)``
    so that ``0 <= Rmin_r - KS_r <= ks_gap * target``; the deviation ``(Rmin_r - R_t)/R_t``
    inside ``I`` is thus off by at most ``ks_gap`` (``1e-6``). With ``continuation=True``
    (default) the problem is solved for ``rho`` growing by factors of 10 from 1000 times smaller
    up to that value, each stage warm-started (a sharp KS alone is nearly as kinked as ``min``).
    ``n_p = 1`` needs no smoothing. SLSQP minimizes the positive multiple
    ``sum_r ((KS_r - R_t)/(1 - R_t))^2 = I (R_t/(1 - R_t))^2`` (same minimizers, O(1) values)
    in ``x = log(T / T0)`` with analytic gradients
    ``dKS_r/dx_v = T_v sum_p w_rp dR_rp/dT_v`` and the constraint
    ``log(C_cap) - log(Cost(T)) >= 0``. ``I`` is reported with the true ``min``; at any
    point the deviations ``(KS_r - R_t)/R_t`` and ``(Rmin_r - R_t)/R_t`` differ by at most
    ``ks_gap``.

    If the cap allows ``Rmin_r = target`` for every response, the minimum is ``I = 0`` (reached
    on a whole manifold of allocations: which one is returned depends on ``T0``); otherwise
    ``I > 0`` at a compromise set by the cap, the bounds or responses sharing variables.

    Plateaus: where ``beta`` is large, ``R`` rounds to 1 and ``dR/dT ~ beta phi(beta)``
    vanishes, so ``I`` is flat and SLSQP stops at once (e.g. when ``T0`` is much tighter than
    needed). With ``warm_start=None`` (default) this is detected at ``T0`` and a first stage
    minimizes ``sum_r ((KS_r(u) - u_t)/u_t)^2`` in ``u = -log pf`` (``pf = 1 - R`` from
    ``log Phi``, :meth:`AllocationProblem.log_failure_probability`; ``u_t = -log(1 - target)``),
    which has the same zero set and a non-vanishing gradient; the KS stages follow from its
    result. A final point still on a plateau (a response off target, movable, but with
    ``max_v |T_v dRmin_r/dT_v| < 1e-10 (1 - target)``) gives ``success=False``.

    Args:
        problem: The allocation problem.
        target: Target reliability; default 0.997 (the paper's text; its eq. 33 prints 0.977).
        cost_cap: Absolute cap ``C_cap`` on ``Cost``.
        cost_cap_ratio: Cap as a fraction of ``Cost(T0)`` (the paper: ``690/775.34 = 0.89``).
            Give exactly one of ``cost_cap`` and ``cost_cap_ratio``.
        T0: Start tolerances, within the bounds; default ``problem.tolerances``.
        ks_gap: Relative KS gap bound ``log(n_p)/(rho target)`` of the last stage.
        continuation: Solve a sequence of growing ``rho`` (default) or the final ``rho`` only.
        warm_start: Run the ``-log pf`` stage first: None (default) when a response is on a
            plateau at ``T0``, True always, False never.
        tol: SLSQP ``ftol``.
        max_iter: Iteration budget per stage.
        cost_tol: Allowed relative excess of ``Cost`` over the cap in the final check.
        on_failure: ``"warn"`` or ``"raise"``, as in :func:`allocate_min_cost`.

    Returns:
        :class:`AllocationResult` with ``formulation="paper"``, ``objective = I`` (true min),
        ``cost_cap``, ``rho`` and ``ks_gap`` (``log(n_p)/rho``).

    Raises:
        InputError: On bad options, or a cap below ``Cost(t_max)`` (no allocation is that
            cheap).
        ConvergenceError: If not successful and ``on_failure="raise"``.
    """
    target = _check_target(target)
    _check_options("allocate_paper", tol, max_iter, on_failure)
    if not (isinstance(ks_gap, int | float) and 0 < ks_gap < 1):
        raise InputError(f"allocate_paper: ks_gap must be in (0, 1), got ks_gap={ks_gap!r}")
    if not (isinstance(cost_tol, int | float) and cost_tol >= 0):
        raise InputError(f"allocate_paper: cost_tol must be >= 0, got cost_tol={cost_tol!r}")
    t0 = _start(problem, T0)
    c0 = problem.cost(t0)
    if (cost_cap is None) == (cost_cap_ratio is None):
        raise InputError(
            f"allocate_paper: give exactly one of cost_cap and cost_cap_ratio, got "
            f"cost_cap={cost_cap!r}, cost_cap_ratio={cost_cap_ratio!r}"
        )
    if cost_cap_ratio is not None:
        if not (isinstance(cost_cap_ratio, int | float) and 0 < cost_cap_ratio < math.inf):
            raise InputError(f"cost_cap_ratio must be > 0, got cost_cap_ratio={cost_cap_ratio!r}")
        cap = float(cost_cap_ratio) * c0
    else:
        if not (isinstance(cost_cap, int | float) and 0 < cost_cap < math.inf):
            raise InputError(f"cost_cap must be a finite number > 0, got cost_cap={cost_cap!r}")
        cap = float(cost_cap)
    cheapest = problem.cost(problem.t_max)
    if cap < cheapest:
        raise InputError(
            f"cost_cap={cap:.6g} is below Cost(t_max)={cheapest:.6g}, the cheapest allocation "
            f"within the bounds"
        )

    n_p = problem.n_positions
    rho_final = math.log(n_p) / (ks_gap * target) if n_p > 1 else math.inf
    if math.isinf(rho_final) or not continuation:
        rhos = [rho_final]
    else:
        rhos = [rho_final * 10.0**-k for k in (3, 2, 1, 0)]
    scale = 1.0 - target
    sc = _LogScale(problem, t0)

    def cfun(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.array([math.log(cap) - math.log(problem.cost(sc.raw(x)))])

    def cjac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        t = sc.raw(x)
        return sc.grad(-problem.cost_gradient(t) / problem.cost(t), t)[None, :]

    def objective(t: NDArray[np.float64]) -> float:
        return paper_objective(problem, t, target=target)

    constraints = [{"type": "ineq", "fun": cfun, "jac": cjac}]
    recorder = _Recorder(sc.clipped, objective)
    recorder.record(t0, problem)
    cb = recorder.callback(problem)
    x = sc.x0
    iterations = evaluations = 0
    messages = []
    ok = True
    if warm_start is None:
        warm_start = bool(_saturated(problem, t0, target))
    if warm_start:
        res = _run_warm_start(problem, target, sc, x, constraints, tol, max_iter, cb)
        x = sc.clip_x(res.x)
        iterations += int(res.nit)
        evaluations += int(res.nfev)
        messages.append(f"warm start (log pf): {res.message}")
    # O(1) objective for SLSQP's absolute ftol: J / max(J(x), 1), J = I (R_t / (1 - R_t))^2.
    j_ref = max(objective(sc.raw(x)) * (target / scale) ** 2, 1.0)
    for rho in rhos:

        def fun(x: NDArray[np.float64], rho: float = rho) -> float:
            ks, _ = ks_min(problem.reliability(sc.raw(x)), rho)
            return float(np.sum(((ks - target) / scale) ** 2)) / j_ref

        def jac(x: NDArray[np.float64], rho: float = rho) -> NDArray[np.float64]:
            t = sc.raw(x)
            ks, g = problem.ks_min_reliability(t, rho)
            return sc.grad((2.0 * (ks - target) / scale**2) @ g, t) / j_ref

        res = _run(fun, jac, x, sc.bounds, constraints, "SLSQP", tol, max_iter, cb)
        x = sc.clip_x(res.x)
        iterations += int(res.nit)
        evaluations += int(res.nfev)
        ok = bool(res.success)
        messages.append(f"rho={rho:.3g}: {res.message}")

    t = sc.clipped(x)
    excess = problem.cost(t) / cap
    if 1.0 < excess <= 1.0 + _RESTORE_TOL:
        t = np.minimum(t * excess, problem.t_max)
    check = verify_allocation(problem, t, target=target)
    cost_ok = check.cost <= cap * (1.0 + cost_tol)
    flat = _saturated(problem, t, target)
    success = ok and cost_ok and check.within_bounds and not flat
    message = "SLSQP " + "; ".join(messages)
    if cost_ok and check.within_bounds:
        message += f"; verified: Cost={check.cost:.10g} <= cap={cap:.10g}"
    else:
        message += (
            f"; NOT FEASIBLE: Cost={check.cost:.10g} exceeds cap={cap:.10g}"
            if not cost_ok
            else "; NOT FEASIBLE: tolerances outside their bounds"
        )
    for r in flat:
        message += (
            f"; NOT AN OPTIMUM: response {problem.response_names[r]!r} (index {r}) is saturated "
            f"at Rmin={check.min_reliability[r]:.17g}: its reliability no longer responds to "
            f"the tolerances (the objective is flat there); start from a T0 with "
            f"Rmin closer to the target, or use allocate_min_cost"
        )
    _finish(message, success, on_failure, iterations, max(check.cost / cap - 1.0, 0.0))
    rmin0, pos0 = problem.min_reliability(t0)
    return AllocationResult(
        success=success,
        message=message,
        formulation="paper",
        method="SLSQP",
        target=target,
        T0=t0,
        T_opt=t,
        cost_initial=c0,
        cost_optimal=check.cost,
        min_reliability_initial=rmin0,
        min_position_initial=pos0,
        min_reliability_optimal=check.min_reliability,
        min_position_optimal=check.min_position,
        objective_initial=objective(t0),
        objective_optimal=objective(t),
        worst_margin=check.worst_margin,
        iterations=iterations,
        n_evaluations=evaluations,
        history=tuple(recorder.records),
        cost_cap=cap,
        rho=None if math.isinf(rho_final) else rho_final,
        ks_gap=None if math.isinf(rho_final) else math.log(n_p) / rho_final,
        variable_names=problem.variable_names,
        response_names=problem.response_names,
    )
