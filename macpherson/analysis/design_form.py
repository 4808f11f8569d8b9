"""FORM reliability constraints of the geometry design (``method = "form"`` in the design
problem's ``[reliability]``; :mod:`macpherson.analysis.design_setup`).

At every position ``p`` and for both tails of the band ``c0(h) -+ b`` about the nominal curve,
FORM runs on the full nonlinear model of the moved geometry ``h`` (the tolerance file's random
vector with the tolerances ``T``: its marginals and copula), with exact gradients at every
iterate (:class:`~macpherson.sensitivity.perturbed.PositionModel`). The tail limit states are
``G_up(u) = c0(h) + b - c(x(u), h)`` and ``G_lo(u) = c(x(u), h) - c0(h) + b``.

Gradients are FORM's parametric sensitivities (Hohenbichler & Rackwitz; Ditlevsen & Madsen
ch. 10): with ``u*`` the design point, ``d beta / d d = (dG/dd)(u*) / |grad_u G(u*)|``.

* ``dG/dh`` at ``u*``: ``dc0/dh`` (eq. 15 at the nominal) and ``dc/dh`` at the perturbed
  design ``x*``, both exact: the design variables are extra position components of the
  perturbed model (direct differentiation there), plus the turn of every length tolerance's
  direction, ``x*_len (du/dh) . a_e(x*)`` (:meth:`DesignSetup.length_turns`).
* ``dG/d log T_v = sum_{c in v} (dG/dx_c)(x*) (x*_c - x0_c)``: the components are
  ``x = x0 + T s(u)`` (scale families about their centre: normal, uniform, truncated at
  ``-+T``, uniform ball, Rayleigh, with any normal copula); a lognormal or an explicitly
  bounded truncated normal is not, and is refused with tolerance co-optimization.

The two tails give ``pf = Phi(-beta_lo) + Phi(-beta_up)`` and the equivalent index
``beta_eq = -Phi^-1(pf / 2)``; the constraint is ``2 log(beta_eq / beta_t) >= 0`` with
``beta_t = Phi^-1((1 + R_target) / 2)``: the MVFO constraint ``log(sigma*^2 / sigma^2)``
exactly when the limit state is linear in normal tolerances (``beta_eq = b / sigma``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.special import log_ndtr, ndtri, ndtri_exp

import reliability as rel
from macpherson.exceptions import ModelError
from macpherson.sensitivity.perturbed import PositionModel
from reliability.results import freeze_fields

__all__ = ["FORM_TOL", "FormState", "FormConstraints", "axis_move"]

_MM = 1e-3
#: iHL-RF tolerance of the design constraints, the position FORM's (the model converges to
#: ~1e-12 relative; 1e-8 stalls at that noise floor in the far tails, beta ~ 7). beta is
#: stationary at the design point: its error is second order in the point's.
FORM_TOL = 1e-6
_LOG2 = math.log(2.0)


@dataclass(frozen=True)
class FormState:
    """FORM of the FORM-constrained characteristics at one design ``(h, T)``.

    Attributes:
        beta: (n_f, n_p, 2) tail indices (lower, upper).
        dbeta_dh: (n_f, n_p, 2, n_var) per mm of the design variables.
        dbeta_dlogt: (n_f, n_p, 2, n_v) per unit of ``log T_v``.
        u_star: (n_f, n_p, 2, n_c) design points.
        n_iterations: iHL-RF iterations spent.
    """

    beta: np.ndarray
    dbeta_dh: np.ndarray
    dbeta_dlogt: np.ndarray
    u_star: np.ndarray
    n_iterations: int

    def __post_init__(self) -> None:
        freeze_fields(self)

    @property
    def log_pf(self) -> np.ndarray:
        """(n_f, n_p) ``log(Phi(-beta_lo) + Phi(-beta_up))`` (no underflow)."""
        lt = log_ndtr(-self.beta)
        return np.logaddexp(lt[..., 0], lt[..., 1])

    @property
    def pf(self) -> np.ndarray:
        """(n_f, n_p) ``Phi(-beta_lo) + Phi(-beta_up)``."""
        return np.exp(self.log_pf)

    @property
    def beta_eq(self) -> np.ndarray:
        """(n_f, n_p) ``-Phi^-1(pf / 2)``."""
        return -ndtri_exp(self.log_pf - _LOG2)

    def beta_eq_gradient(self, d_beta: np.ndarray) -> np.ndarray:
        """``d beta_eq`` from the tails' ``d beta`` (n_f, n_p, 2, n):
        ``phi(beta_t) / (2 phi(beta_eq))`` per tail."""
        be = self.beta_eq[..., None]
        w = 0.5 * np.exp(-0.5 * (self.beta - be) * (self.beta + be))
        return np.einsum("fpt,fptn->fpn", w, d_beta)


def axis_move(dx: np.ndarray, dirs: np.ndarray, revs: list) -> np.ndarray:
    """``R_all^T (R_pre d - d)`` (n_coordinates, 3) of :meth:`~macpherson.analysis.
    design_geometry.DesignGeometry.rotation_turns` at the component offsets ``dx`` [SI, rad]:
    the translation after the rotations at a joint that the parameter model adds to the
    rebuilt geometry per unit move of each coordinate (``R_pre`` the rotations before the
    coordinate's site, ``R_all`` all of them, in chain order)."""
    r_all = np.eye(3)
    r_pre = np.broadcast_to(np.eye(3), (len(dirs), 3, 3)).copy()
    for ci, omega, before in revs:
        r = Rotation.from_rotvec(dx[ci] * omega).as_matrix()
        r_all = r_all @ r
        r_pre[before > 0] = r_pre[before > 0] @ r
    return (np.einsum("kab,kb->ka", r_pre, dirs) - dirs) @ r_all


class FormConstraints:
    """The FORM constraints of ``setup`` (a :class:`~macpherson.analysis.design_setup.
    DesignSetup`) for its characteristics ``rows`` (indices into ``setup.names``)."""

    def __init__(self, setup, rows: list[int]) -> None:
        self.setup = setup
        self.rows = list(rows)
        self.names = tuple(setup.names[r] for r in self.rows)
        self._cache: dict[bytes, FormState] = {}
        self.beta_t = float(ndtri(0.5 * (1.0 + setup.problem.reliability_target)))
        if setup.method != "exact":
            why = setup.notes[0] if setup.notes else "second_order = 'central'"
            raise ModelError(
                f"{setup.problem.path}: FORM reliability constraints need the exact design "
                f"sensitivities at the perturbed designs: {why}"
            )
        tol = setup.tol0
        if setup.problem.optimize_tolerances:
            bad = [
                v.name
                for v in tol.variables
                if v.distribution == "lognormal"
                or (v.distribution == "truncated_normal" and (v.low, v.high) != (None, None))
            ]
            if bad:
                raise ModelError(
                    f"{tol.path}: FORM constraints with co-optimized tolerances scale the "
                    f"components about their centre; {bad[0]} is lognormal or truncated at "
                    "explicit bounds (valid: normal, uniform, truncated at -+T, uniform_ball, "
                    "rayleigh)"
                )

    def state(self, h: np.ndarray, T: np.ndarray) -> FormState:
        """FORM at ``(h, T)`` (cached)."""
        key = np.concatenate([np.asarray(h, float), np.asarray(T, float)]).tobytes()
        if key not in self._cache:
            self._cache[key] = self._solve(np.asarray(h, float), np.asarray(T, float))
        return self._cache[key]

    def clear_cache(self) -> None:
        self._cache.clear()

    def reliability(self, h: np.ndarray, T: np.ndarray) -> np.ndarray:
        """(n_f, n_p) FORM reliability ``1 - pf``."""
        return 1.0 - self.state(h, T).pf

    def constraints(self, h: np.ndarray, T: np.ndarray, *, jacobian: bool = True):
        """``2 log(beta_eq / beta_t)`` (n_f * n_p,) and, with ``jacobian``, its derivatives
        in ``h`` [per mm] (n_f * n_p, n_var) and in ``log T`` (n_f * n_p, n_v)."""
        st = self.state(h, T)
        be = st.beta_eq
        if np.any(be <= 0.0):
            f, p = np.unravel_index(int(np.argmin(be)), be.shape)
            raise ModelError(
                f"{self.setup.problem.path}: FORM of '{self.names[f]}' at "
                f"{self.setup.problem.travel_mm[p]:+g} mm: failure more probable than not "
                f"(pf = {st.pf[f, p]:.3g}), no reliability index for the constraint"
            )
        g = (2.0 * np.log(be / self.beta_t)).ravel()
        if not jacobian:
            return g
        dh = 2.0 * st.beta_eq_gradient(st.dbeta_dh) / be[..., None]
        dt = 2.0 * st.beta_eq_gradient(st.dbeta_dlogt) / be[..., None]
        n = be.size
        return g, dh.reshape(n, -1), dt.reshape(n, -1)

    def _solve(self, h: np.ndarray, T: np.ndarray) -> FormState:
        s = self.setup
        ev = s.evaluate(h)
        spec, sm, tol_ext, sw, cols, _, _ = ev.model
        n_tc = s.n_tc
        tol = tol_ext.select(s.tol0.names)
        if len(tol.components) != n_tc:  # pragma: no cover - the file's variables come first
            raise ModelError("design: the tolerance components are not the file's first ones")
        turns = s.length_turns(ev)
        rotations = s.rotation_turns(ev)
        cm = s.cm  # (n_v, n_c)
        n_f, n_p = len(self.rows), len(s.travel)
        beta = np.zeros((n_f, n_p, 2))
        dbh = np.zeros((n_f, n_p, 2, s.n_var))
        dbt = np.zeros((n_f, n_p, 2, len(T)))
        ustar = np.zeros((n_f, n_p, 2, n_tc))
        iters = 0
        n_ext = len(tol_ext.components)
        for p in range(n_p):
            pm = PositionModel(
                sm, tol_ext, float(s.travel[p]), q_guess=sw.q[p], lam_guess=sw.lam[p]
            )
            x0 = pm.map.nominal[:n_tc]
            rv = tol.random_vector(T, nominal=x0)
            memo: dict[bytes, tuple[dict, dict]] = {}

            def full(x: np.ndarray, pm=pm, memo=memo):
                xe = np.zeros(n_ext)
                xe[:n_tc] = x
                xe[n_tc:] = pm.map.nominal[n_tc:]
                k = xe.tobytes()
                if k not in memo:
                    memo.clear()
                    memo[k] = pm.values_and_gradients(xe)
                return memo[k]

            for f, name in enumerate(self.names):
                c0 = float(ev.values[name][p])
                b = float(s.band[self.rows[f]])
                dc0 = ev.g[name][p]  # (n_var,) per mm
                ls = rel.LimitState(
                    lambda x, n=name: full(x)[0][n],
                    lambda x, n=name: full(x)[1][n][:n_tc],
                    name=name,
                )
                for t, side in enumerate(("lower", "upper")):
                    sign = 1.0 if side == "lower" else -1.0  # G = sign (c - bound)
                    bound = c0 - b if side == "lower" else c0 + b
                    tail = rel.LimitState(
                        lambda x, ls=ls, sg=sign, bd=bound: sg * (ls(x) - bd),
                        lambda x, ls=ls, sg=sign: sg * ls.gradient(x),
                        name=f"{name} {side}",
                    )
                    # from the origin: a warm start close to the surface makes iHL-RF's
                    # |G| criterion relative to a tiny |G(u0)| and it stalls at the noise
                    try:
                        r = rel.form(tail, rv, tol=FORM_TOL, on_failure="raise")
                    except rel.ConvergenceError as exc:
                        raise ModelError(
                            f"{s.problem.path}: FORM of '{name}' ({side} tail) at "
                            f"{s.problem.travel_mm[p]:+g} mm: {exc}"
                        ) from None
                    iters += r.iterations
                    _, grads = full(np.asarray(r.x_star))
                    xs = np.asarray(r.x_star)
                    gc = grads[name]
                    # dc(x*)/d coordinate [per m]: the design columns plus the length turns
                    dcoord = gc[cols].copy()
                    for ci, hv, du in turns:
                        dcoord += (xs[ci] - x0[ci]) * (du @ gc[hv])
                    for hv, dirs, revs in rotations:
                        dcoord -= axis_move(xs - x0, dirs, revs) @ gc[hv]
                    dc = dcoord * _MM @ s.L  # per mm of the design variables
                    norm = float(np.linalg.norm(r.gradient_u))
                    beta[f, p, t] = r.beta
                    dbh[f, p, t] = sign * (dc - dc0) / norm
                    dbt[f, p, t] = cm @ (sign * gc[:n_tc] * (xs - x0)) / norm
                    ustar[f, p, t] = r.u_star
        return FormState(beta, dbh, dbt, ustar, iters)
