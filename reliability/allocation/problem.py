"""The tolerance-allocation problem: MVFO reliability of every response and position as a
function of the tolerances, its exact gradient, ``log pf``, the cost and admissible spreads
(see :mod:`reliability.allocation` for the formulas)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import log_ndtr, ndtr, ndtri

from ..exceptions import InputError
from ..linear_variance import (
    check_correlation,
    quadratic_variance,
    quadratic_variance_half_gradient,
    variance_matrices,
)
from .checks import (
    broadcast_band,
    check_target,
    first_index,
    float_array,
    format_index,
    require_finite,
    unique_names,
)
from .softmin import ks_min

__all__ = ["AllocationProblem"]

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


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
        sigma_rule: ``k`` in ``sigma = T f / k`` (``T = k sigma``), ``> 0``; default 3. One
            number for every variable, or one per variable, shape ``(n_v,)`` (a variable's own
            rule, capability or distribution: ``k_v = T_v f_v / sigma_v``); stored as a
            ``float`` or a read-only array.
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
    sigma_rule: float | NDArray[np.float64] = 3.0
    variable_names: tuple[str, ...] | None = None
    response_names: tuple[str, ...] | None = None
    correlation: NDArray[np.float64] | None = None
    _s: NDArray[np.float64] = field(init=False, repr=False)
    _k: NDArray[np.float64] = field(init=False, repr=False)
    _q: NDArray[np.float64] | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        a = float_array("gradients", self.gradients)
        if a.ndim != 3 or 0 in a.shape:
            raise InputError(
                f"gradients must have shape (n_r, n_p, n_c) with no empty axis, got shape {a.shape}"
            )
        require_finite("gradients", a)
        n_r, n_p, n_c = a.shape
        mean = float_array("mean", self.mean, (n_r, n_p))
        require_finite("mean", mean)
        lo = broadcast_band("lower", self.lower, (n_r, n_p))
        up = broadcast_band("upper", self.upper, (n_r, n_p))
        for name, arr in (("lower", lo), ("upper", up)):
            if np.any(np.isnan(arr)):
                idx = first_index(np.isnan(arr))
                raise InputError(f"{name} must not be NaN, got {name}{format_index(idx)}=nan")
        if np.any(lo >= up):
            idx = first_index(lo >= up)
            raise InputError(
                f"lower must be < upper, got lower{format_index(idx)}={lo[idx]} >= "
                f"upper{format_index(idx)}={up[idx]}"
            )
        for name, bad in (("lower", ~(lo < mean)), ("upper", ~(mean < up))):
            if np.any(bad):
                idx = first_index(bad)
                limit = (lo if name == "lower" else up)[idx]
                raise InputError(
                    f"the mean must lie strictly inside its band, got mean{format_index(idx)}="
                    f"{mean[idx]} and {name}{format_index(idx)}={limit}"
                )

        t0 = float_array("tolerances", self.tolerances)
        if t0.ndim != 1 or t0.size == 0:
            raise InputError(f"tolerances must have shape (n_v,), got shape {t0.shape}")
        n_v = t0.size
        vnames = unique_names("variable_names", self.variable_names, n_v, "v")
        rnames = unique_names("response_names", self.response_names, n_r, "r")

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
            idx = first_index(bad)
            raise InputError(
                f"component_variable must hold integers in [0, {n_v}), got "
                f"component_variable{format_index(idx)}={cv_raw[idx]!r}"
            )
        cv = cv_f.astype(np.int64)
        counts = np.bincount(cv, minlength=n_v)
        if np.any(counts == 0):
            v = int(np.argmin(counts))
            raise InputError(
                f"variable {vnames[v]!r} (index {v}) owns no component in component_variable"
            )

        def per_variable(name: str, value: Any, default: float | None) -> NDArray[np.float64]:
            arr = np.full(n_v, default) if value is None else float_array(name, value)
            if arr.ndim == 0:
                arr = np.full(n_v, float(arr))
            if arr.shape != (n_v,):
                raise InputError(f"{name} must have shape (n_v,) = ({n_v},), got shape {arr.shape}")
            require_finite(name, arr)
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
        if np.ndim(k) == 0:
            if not (isinstance(k, int | float | np.floating) and math.isfinite(k) and k > 0):
                raise InputError(f"sigma_rule must be a finite number > 0, got sigma_rule={k!r}")
            k = float(k)
            k_c = np.full(n_c, k)
        else:  # one rule per variable
            k = per_variable("sigma_rule", k, None)
            k_c = k[cv]

        # s[r, p, v] = sum_{c in v} (a[r, p, c] f_v / k_v)^2, so sigma_Y^2 = s @ T^2.
        onehot = np.zeros((n_c, n_v))
        onehot[np.arange(n_c), cv] = 1.0
        s = ((a * (factor[cv] / k_c)) ** 2) @ onehot
        corr, q = None, None
        if self.correlation is not None:
            corr = check_correlation(self.correlation, n_c)
            if not np.array_equal(corr, np.eye(n_c)):  # independent: the diagonal form
                q = variance_matrices(a * (factor[cv] / k_c), cv, n_v, corr)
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
            ("_k", k_c),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "correlation", corr)
        object.__setattr__(self, "_q", q)
        if isinstance(k, np.ndarray):
            k.setflags(write=False)
        object.__setattr__(self, "sigma_rule", k)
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
        """``s[r, p, v] = sum_{c in v} (a[r,p,c] f_v / k_v)^2``: ``sigma_Y^2 = s @ T^2``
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
        """``"response 'stress' (index 0) at position 3"``, for messages."""
        return f"response {self.response_names[r]!r} (index {r}) at position {p}"

    # -- evaluation ----------------------------------------------------------------------------

    def check_tolerances(self, T: ArrayLike, name: str = "T") -> NDArray[np.float64]:
        """Validate a tolerance vector: shape ``(n_v,)``, finite, ``> 0``; return a copy."""
        t = float_array(name, T, (self.n_variables,))
        require_finite(name, t)
        if np.any(t <= 0.0):
            v = int(np.argmin(t))
            raise InputError(
                f"{name} must be > 0, got {name}[{v}]={t[v]} (variable {self.variable_names[v]!r})"
            )
        return t

    def component_std(self, T: ArrayLike) -> NDArray[np.float64]:
        """``sigma_c = T_{v(c)} f_{v(c)} / k_{v(c)}``, shape ``(n_c,)``."""
        t = self.check_tolerances(T)
        cv = self.component_variable
        return t[cv] * self.factor[cv] / self._k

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
        alpha = 1.0 - check_target(target)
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
