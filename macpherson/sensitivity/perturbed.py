"""Perturbed designs: the full nonlinear model at a sample of the design variables.

A design is a vector ``x`` over the tolerance file's *components* (SI): offsets from nominal
for the kinematic components (they become the parameter-joint coordinates of the model) and
absolute rates for the bushing components. :class:`PositionModel` solves the equilibrium of
such designs at one travel position, warm-started from the nominal equilibrium there and
iterating with the nominal factorized Newton matrix (chord steps: a tolerance-sized
perturbation converges in two or three residual evaluations), and returns characteristic
values and, on request, their exact gradients (direct differentiation at the perturbed
design). Travel stays measured from the nominal design wheel-centre height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

import reliability as rel
from macpherson.characteristics.features import (
    feature_context,
    features,
    features_batch,
    geometric_gradients,
    geometric_values,
)
from macpherson.characteristics.steer_axis import instantaneous_values
from macpherson.description.tolerances import ToleranceSpec
from macpherson.model.model import SuspensionModel
from macpherson.sensitivity.direct import (
    check_sites,
    feature_sensitivities,
    instantaneous_axis_sensitivities,
    solution_sensitivities,
)
from macpherson.solve.assembly import placements
from macpherson.solve.equilibrium import Equilibrium, solve_equilibrium, wheel_centre_height
from macpherson.solve.newton import NewtonOptions, newton

__all__ = ["DesignMap", "PositionModel", "random_vector", "envelope_designs", "design_sweep"]


@dataclass(frozen=True)
class DesignMap:
    """How a component vector maps onto the model: parameter-joint ``idx_q`` of each
    parameter site and the kinematic component it takes its value from (``kin_cols``), and
    (bushing index, rate index 0..5) of each stiffness component."""

    kin_cols: np.ndarray
    kin_idx_q: np.ndarray
    stiff_cols: np.ndarray
    stiff_bushing: tuple[tuple[int, ...], ...]
    stiff_rate: tuple[tuple[int, ...], ...]
    nominal: np.ndarray  # (n_components,) nominal x: 0 for offsets, the rate for stiffness
    kt0: np.ndarray
    kr0: np.ndarray

    @classmethod
    def build(cls, sm: SuspensionModel, tol: ToleranceSpec) -> DesignMap:
        check_sites(sm, tol)
        kin_cols, kin_idx, st_cols, st_b, st_r = [], [], [], [], []
        nominal = np.zeros(len(tol.components))
        names = [b.name for b in sm.spec.bushings]
        present = [b.name for b in sm.bushings]
        for k, c in enumerate(tol.components):
            for site in c.sites:  # a hardpoint coordinate: several sites, one value
                kin_cols.append(k)
                jid = sm.model.getJointId("param:" + site.name)
                kin_idx.append(sm.model.joints[jid].idx_q)
            if c.site is None:
                b = sm.spec.bushings[names.index(c.bushing)]
                vals = b.force_stiffness if c.translational else b.torque_stiffness
                nominal[k] = vals[c.axes[0]]
                if c.bushing in present:  # kinematic mode: no bushing, no effect
                    st_cols.append(k)
                    st_b.append((present.index(c.bushing),) * len(c.axes))
                    st_r.append(tuple(a if c.translational else 3 + a for a in c.axes))
        kt0 = np.array([b.kt for b in sm.bushings]).reshape(-1, 3)
        kr0 = np.array([b.kr for b in sm.bushings]).reshape(-1, 3)
        return cls(
            np.array(kin_cols, int),
            np.array(kin_idx, int),
            np.array(st_cols, int),
            tuple(st_b),
            tuple(st_r),
            nominal,
            kt0,
            kr0,
        )

    def apply(self, q_nominal: np.ndarray, x: np.ndarray):
        """Starting configuration (parameter coordinates set) and bushing rates of design
        ``x`` (components, SI)."""
        q, rates = self.apply_batch(q_nominal, np.asarray(x, float)[None])
        return q[0], None if rates is None else (rates[0][0], rates[1][0])

    def apply_batch(self, q_nominal: np.ndarray, xs: np.ndarray):
        """:meth:`apply` for designs ``xs`` (n, n_components): configurations (n, nq) and
        bushing rates ``(kt, kr)`` (n, n_bushings, 3) each (``None`` without stiffness
        components)."""
        n = xs.shape[0]
        q = np.repeat(np.asarray(q_nominal, float)[None], n, axis=0)
        q[:, self.kin_idx_q] = xs[:, self.kin_cols]
        if not self.stiff_cols.size:
            return q, None
        nb = self.kt0.shape[0]
        r6 = np.repeat(np.concatenate([self.kt0, self.kr0], axis=1)[None], n, axis=0)
        flat = r6.reshape(n, 6 * nb)
        src = [c for c, bs in zip(self.stiff_cols, self.stiff_bushing, strict=True) for _ in bs]
        dst = [
            6 * b + r
            for bs, rs in zip(self.stiff_bushing, self.stiff_rate, strict=True)
            for b, r in zip(bs, rs, strict=True)
        ]
        flat[:, dst] = xs[:, src]
        return q, (r6[:, :, :3], r6[:, :, 3:])


def random_vector(
    tol: ToleranceSpec, tolerances: np.ndarray | None = None, design: DesignMap | None = None
) -> rel.RandomVector:
    """The random components as a :class:`reliability.RandomVector` (SI), with each
    variable's distribution and the file's copula: :meth:`ToleranceSpec.random_vector`
    centred on ``design``'s nominal values (kinematic offsets on 0, bushing rates on their
    nominal value)."""
    return tol.random_vector(tolerances, nominal=None if design is None else design.nominal)


#: Perturbed designs one by one: chord steps from the first-order predictor.
_CHORD = NewtonOptions(chord=True, check_singular=False)
#: A retry by continuation (from another solution than the nominal): full Newton steps.
_FULL = NewtonOptions(chord=False, check_singular=False)
#: Many perturbed designs at once: the same chord steps, one batch.
_BATCH = NewtonOptions(chord=True, check_singular=False)


class PositionModel:
    """The nonlinear model of perturbed designs at one travel position.

    Args:
        sm: Model built with the tolerance file's parameter sites.
        tol: Tolerance file.
        travel: Position [m].
        q_guess, lam_guess: Nominal equilibrium (or a guess) at that position, e.g. from a
            sweep; default: solved from the design configuration.
    """

    def __init__(
        self,
        sm: SuspensionModel,
        tol: ToleranceSpec,
        travel: float,
        *,
        q_guess: np.ndarray | None = None,
        lam_guess: np.ndarray | None = None,
    ):
        self.sm, self.tol, self.travel = sm, tol, float(travel)
        self.sd = sm.create_data()
        self.ctx = feature_context(sm, self.sd)
        self.z0 = wheel_centre_height(sm, self.sd, sm.q0)
        self.map = DesignMap.build(sm, tol)
        self.nominal: Equilibrium = solve_equilibrium(
            sm, self.sd, self.travel, q=q_guess, lam=lam_guess, z_design=self.z0
        )
        # first-order predictor of a perturbed design's solution: eq. 15 at nominal
        self._dsol = solution_sensitivities(sm, self.sd, self.nominal, tol)
        self.n_solves = 0

    @property
    def x0(self) -> np.ndarray:
        return self.map.nominal

    def solve(
        self, x: np.ndarray, *, start: tuple[np.ndarray, Equilibrium] | None = None
    ) -> tuple[Equilibrium, tuple | None]:
        """Equilibrium of design ``x``: from the first-order predictor (the nominal solution
        plus its design derivatives times ``x - x0``), one exact tangent, then chord steps.

        Args:
            start: ``(x_start, equilibrium of x_start)``, a solved design to continue from
                (predictor from there, full Newton steps): continuation toward a design too
                far from nominal for the chord iteration.
        """
        x = np.asarray(x, float)
        x_from, eq_from = (self.map.nominal, self.nominal) if start is None else start
        q, rates = self.map.apply(eq_from.q, x)
        d = self._dsol @ (x - np.asarray(x_from, float))
        na = self.sm.n_active
        dv = np.zeros(self.sm.nv)
        dv[self.sm.active] = d[:na]
        q = pin.integrate(self.sm.model, q, dv)
        eq = solve_equilibrium(
            self.sm,
            self.sd,
            self.travel,
            q=q,
            lam=eq_from.lam + d[na:],
            z_design=self.z0,
            rates=rates,
            options=_CHORD if start is None else _FULL,
        )
        self.n_solves += 1
        return eq, rates

    def values_batch(self, xs: np.ndarray) -> dict[str, np.ndarray]:
        """Characteristics (SI) of many designs ``xs`` (n, n_components) at once: batched
        Newton from each design's first-order predictor (same tolerances and acceptance as
        :meth:`solve`)."""
        xs = np.atleast_2d(np.asarray(xs, float))
        n = xs.shape[0]
        sm = self.sm
        na = sm.n_active
        q, rates = self.map.apply_batch(self.nominal.q, xs)
        d = (xs - self.map.nominal) @ self._dsol.T  # first-order predictor (n, na + m)
        dv = np.zeros((n, sm.nv))
        dv[:, sm.active] = d[:, :na]
        for i in range(n):
            q[i] = pin.integrate(sm.model, q[i], dv[i])
        sol = newton(
            sm,
            self.sd.data,
            q,
            self.nominal.lam + d[:, na:],
            np.full(n, self.z0 + self.travel),
            np.full(n, self.travel),
            options=_BATCH,
            rates=rates,
        )
        self.n_solves += n
        rot, tr = placements(sm.kernel, sm.model, self.sd.data, sol.q)
        xf = features_batch(sm.kernel, rot, tr)
        out = geometric_values(xf, self.ctx)
        if sm.steer_mode == "instantaneous":  # the kingpin of each design
            out.update(instantaneous_values(sm, self.sd, sol.q, sol.lam, xf, self.ctx, rates=rates))
        out["wheel_load"] = -sol.lam[:, -1]
        return out

    def values(
        self, x: np.ndarray, *, start: tuple[np.ndarray, Equilibrium] | None = None
    ) -> dict[str, float]:
        """Characteristics (SI) of design ``x`` (``start`` as for :meth:`solve`)."""
        eq, rates = self.solve(x, start=start)
        xf = features(self.sm, self.sd, eq.q)
        vals = geometric_values(xf, self.ctx)
        if self.sm.steer_mode == "instantaneous":
            vals.update(
                instantaneous_values(self.sm, self.sd, eq.q, eq.lam, xf, self.ctx, rates=rates)
            )
        out = {k: float(v) for k, v in vals.items()}
        out["wheel_load"] = eq.wheel_load
        return out

    def values_and_gradients(self, x: np.ndarray) -> tuple[dict[str, float], dict[str, np.ndarray]]:
        """Characteristics and their exact gradients (n_components,) at design ``x``."""
        eq, rates = self.solve(x)
        xf, dx, dload = feature_sensitivities(self.sm, self.sd, eq, self.tol, rates)
        vals = {k: float(v) for k, v in geometric_values(xf, self.ctx).items()}
        vals["wheel_load"] = eq.wheel_load
        g = geometric_gradients(xf, self.ctx)
        grads = {k: g[k] @ dx for k in g}
        if self.sm.steer_mode == "instantaneous":
            sm, q, lam = self.sm, eq.q[None], eq.lam[None]
            inst = instantaneous_values(sm, self.sd, eq.q, eq.lam, xf, self.ctx, rates=rates)
            vals.update({k: float(v) for k, v in inst.items()})
            g1 = instantaneous_axis_sensitivities(
                sm, self.sd, q, lam, self.tol, self.ctx, rates=rates
            )
            grads.update({k: v[0] for k, v in g1.items()})
        grads["wheel_load"] = dload
        return vals, grads


def envelope_designs(
    sens,
    names: tuple[str, ...] = ("toe", "camber"),
    *,
    k: float = 3.0,
    tolerances: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Designs at +-k sigma of each characteristic's worst position: the MVFO most probable
    points ``x0 +- k Sigma a / sigma_c`` (``Sigma`` the components' covariance, ``a`` the
    characteristic's gradient there), the designs that move the characteristic by exactly
    ``+-k`` first-order standard deviations with the least improbable tolerance combination.

    Returns:
        label (e.g. ``"toe +3 sigma"``) -> component vector (SI).
    """
    tol = sens.tolerances
    sig = tol.sigma(tolerances)
    out = {}
    for name in names:
        sd = sens.std(name, tolerances)
        i = int(np.argmax(sd))
        a = sens.gradient[name][i]
        direction = sig**2 * a / max(sd[i], 1e-300)
        for sign in (1.0, -1.0):
            out[f"{name} {'+' if sign > 0 else '-'}{k:g} sigma"] = sign * k * direction
    return out


def design_sweep(sm: SuspensionModel, tol: ToleranceSpec, travel, offset: np.ndarray):
    """Sweep of the design ``x0 + offset`` (offset over components, SI)."""
    from macpherson.solve.sweep import sweep

    dmap = DesignMap.build(sm, tol)
    q, rates = dmap.apply(sm.q0, dmap.nominal + np.asarray(offset, float))
    return sweep(sm, travel, q_start=q, rates=rates)
