"""Steering event of the K&C rig: rack travel at a fixed wheel travel (wheel-centre height
held), steering ratio, Ackermann, and their exact design sensitivities. Steer angle is
positive to the left (ISO 8855)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from macpherson import conventions as cv
from macpherson.characteristics.features import (
    COMPLEX_STEP,
    feature_context,
    feature_jacobian,
    feature_jacobian_batch,
    features,
    geometric_gradients,
    geometric_values,
)
from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.characteristics.steer_axis import instantaneous_values
from macpherson.description.vehicle import Vehicle
from macpherson.events.rig import design_batch, reference_equilibrium
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.sensitivity.direct import (
    design_inputs,
    equilibrium_sensitivities,
    feature_derivatives,
    feature_sensitivities,
)
from macpherson.solve.assembly import assemble
from macpherson.solve.equilibrium import (
    Equilibrium,
    evaluate,
    factorize,
    kkt_solve,
    solve_equilibrium,
)
from macpherson.solve.newton import NewtonOptions, kkt_matrix
from reliability.results import freeze_fields

__all__ = [
    "CENTRED_STEER",
    "STEERING_QUANTITIES",
    "SteeringSweep",
    "column_derivative",
    "rack_index",
    "steering_ratio_sensitivities",
    "steering_sensitivities",
    "steering_sweep",
]


#: A steer angle within this of zero [rad] is centred (rounding: the rack-centred position
#: steers by +-1e-15 rad depending on the order of the assembly's sums): the wheel is then
#: neither the outer nor the inner one, and no Ackermann error is reported there.
CENTRED_STEER = 1e-9

#: The steering event's own quantities (not registered characteristics): name -> (unit, sign
#: or definition). Their JSON keys are ``name + "_" + unit_key(unit)`` (``steer_deg``,
#: ``ackermann_percent``); plots take their axis labels from here.
STEERING_QUANTITIES = {
    "rack": ("mm", "rack travel along the rack joint's axis"),
    "steer": ("deg", "road-wheel steer angle, positive to the left (ISO 8855)"),
    "inner": ("deg", "mirrored inner-wheel steer angle"),
    "ideal_inner": ("deg", "ideal Ackermann inner angle for the outer angle"),
    "ackermann_error": ("deg", "inner minus ideal inner angle"),
    "ackermann": ("%", "(inner - outer) / (ideal inner - outer)"),
}


@dataclass(frozen=True)
class SteeringSweep:
    """Steering event: rack travel at a fixed wheel travel.

    Attributes:
        rack: Rack positions [m] (positive along the rack joint's axis).
        steer: Road-wheel steer angle [rad], positive to the left (ISO).
        values: Characteristics (toe, camber, caster, kpi, scrub_radius, trail, ...) SI.
        ratio: Steering ratio d(rack)/d(steer) at rack 0 [m/rad], exact (eq. 15 on the rack).
        inner, ideal_inner, ackermann_error: Mirrored inner-wheel steer angle, the ideal
            Ackermann inner angle for the outer angle ``steer`` and their difference [rad]
            (NaN where the wheel is not the outer one or no symmetric rack position exists).
        ackermann_percent: (inner - outer) / (ideal inner - outer) x 100.
    """

    rack: np.ndarray
    travel: float
    steer: np.ndarray
    values: dict[str, np.ndarray]
    ratio: float
    inner: np.ndarray
    ideal_inner: np.ndarray
    ackermann_error: np.ndarray
    ackermann_percent: np.ndarray
    track: float
    wheelbase: float
    equilibria: tuple[Equilibrium, ...] = field(repr=False, default=())

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    def to_dict(self) -> dict:
        """Engineering-unit dictionary (the ``macpherson steer --json`` layout, docs/cli.md):
        ``rack_mm``, ``steering_ratio_mm_per_deg``, ``track_mm``, ``wheelbase_mm``,
        ``steer_deg``, the registry's "steer" view characteristics (``toe_deg``, ...) and the
        Ackermann keys; undefined values (NaN) are ``None``."""
        deg = 180.0 / math.pi
        out: dict = {
            "rack_mm": [float(v) for v in self.rack * 1e3],
            "steering_ratio_mm_per_deg": self.ratio * 1e3 / deg,
            "track_mm": self.track * 1e3,
            "wheelbase_mm": self.wheelbase * 1e3,
            "steer_deg": _numbers(self.steer * deg),
        }
        for name in names(view="steer"):
            ch = CHARACTERISTICS[name]
            out[ch.key] = _numbers(self.values[name] * ch.factor)
        out["inner_deg"] = _numbers(self.inner * deg)
        out["ideal_inner_deg"] = _numbers(self.ideal_inner * deg)
        out["ackermann_error_deg"] = _numbers(self.ackermann_error * deg)
        out["ackermann_percent"] = _numbers(self.ackermann_percent)
        return out


def _numbers(values: np.ndarray) -> list[float | None]:
    """JSON has no NaN: undefined values are ``None``."""
    return [float(v) if np.isfinite(v) else None for v in values]


def rack_index(sm: SuspensionModel) -> tuple[int, int]:
    """The rack joint's (q index, v index).

    Raises:
        ModelError: the model has no rack (``sus:rack``).
    """
    name = sm.spec.rack
    if name is None:
        raise ModelError(f"{sm.spec.path}: no <sus:rack>: the steering is not modelled")
    jm = sm.model.joints[sm.model.getJointId(name)]
    return jm.idx_q, jm.idx_v


def column_derivative(
    sm: SuspensionModel, sd: SuspensionData, eq: Equilibrium, col: int, loads=None, rates=None
) -> tuple[np.ndarray, np.ndarray]:
    """Derivative of the solution with respect to a held coordinate ``col`` (tangent index),
    and the exact features' derivative (eq. 15 with that coordinate as the variable)."""
    ev = evaluate(sm, sd, eq.q, eq.lam, 0.0, loads=loads, rates=rates)
    factorize(sm, sd, ev, travel=eq.travel)
    a = sm.active
    rhs = np.concatenate([ev.tangent[a, col], ev.phi_q[:, col]])
    d = -kkt_solve(sd, rhs)
    jx = feature_jacobian(sm, sd)
    return d, jx[:, a] @ d[: a.size] + jx[:, col]


def steering_sweep(
    sm: SuspensionModel,
    rack: np.ndarray,
    *,
    travel: float = 0.0,
    vehicle: Vehicle | None = None,
    q_start: np.ndarray | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    options: NewtonOptions | None = None,
) -> SteeringSweep:
    """Steer through rack positions at a fixed wheel travel (wheel-centre height held);
    ``q_start``/``rates``: a perturbed design, ``options``: Newton's rules."""
    iq, iv = rack_index(sm)
    rack = np.asarray(rack, float)
    if rack.ndim != 1 or rack.size == 0 or not np.all(np.isfinite(rack)):
        raise ModelError(f"rack positions must be finite, got {rack!r}")
    vehicle = Vehicle() if vehicle is None else vehicle
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    eq0, z0 = reference_equilibrium(sm, sd, travel, q=q_start, rates=rates, options=options)
    opt = replace(NewtonOptions() if options is None else options, check_singular=False)
    x0 = features(sm, sd, eq0.q)
    d0, dx0 = column_derivative(sm, sd, eq0, iv, rates=rates)
    na = sm.n_active
    eqs: list[Equilibrium | None] = [None] * rack.size
    xs = np.zeros((rack.size, 18))
    up = [int(i) for i in np.argsort(rack) if rack[i] >= 0]
    down = [int(i) for i in np.argsort(rack)[::-1] if rack[i] < 0]
    for branch in (up, down):
        eq, d, r_prev = eq0, d0, 0.0
        for i in branch:
            dv = np.zeros(sm.nv)
            dv[sm.active] = d[:na] * (rack[i] - r_prev)
            q = pin.integrate(sm.model, eq.q, dv)
            q[iq] = rack[i]
            eq = solve_equilibrium(
                sm,
                sd,
                travel,
                q=q,
                lam=eq.lam + d[na:] * (rack[i] - r_prev),
                z_design=z0,
                rates=rates,
                options=opt,
            )
            d, _ = column_derivative(sm, sd, eq, iv, rates=rates)
            eqs[i] = eq
            xs[i] = features(sm, sd, eq.q)
            r_prev = rack[i]
    values = geometric_values(xs, ctx)
    if sm.steer_mode == "instantaneous":  # the kingpin at each steered equilibrium
        q_all = np.array([e.q for e in eqs])
        lam_all = np.array([e.lam for e in eqs])
        values.update(instantaneous_values(sm, sd, q_all, lam_all, xs, ctx, rates=rates))
    toe0 = float(geometric_values(x0, ctx)["toe"])
    steer = sm.side * (values["toe"] - toe0)
    dsteer = sm.side * float(geometric_gradients(x0, ctx)["toe"] @ dx0)
    ratio = 1.0 / dsteer if dsteer != 0 else float("inf")
    contact = cv.contact_point(x0[0:3], x0[3:6], sm.tyre_radius)
    track = 2.0 * abs(float(contact[1]) - vehicle.centreline_y)
    inner = np.full(rack.size, np.nan)
    ideal = np.full(rack.size, np.nan)
    for i, r in enumerate(rack):
        j = np.flatnonzero(np.isclose(rack, -r, atol=1e-12))
        if steer[i] > CENTRED_STEER and j.size:  # this (right-side) wheel is the outer one
            inner[i] = -steer[j[0]]
            ideal[i] = math.atan(
                vehicle.wheelbase / (vehicle.wheelbase / math.tan(steer[i]) - track)
            )
    err = inner - ideal
    with np.errstate(invalid="ignore", divide="ignore"):
        pct = (inner - steer) / (ideal - steer) * 100.0
    return SteeringSweep(
        rack,
        float(travel),
        steer,
        values,
        ratio,
        inner,
        ideal,
        err,
        pct,
        track,
        vehicle.wheelbase,
        tuple(eqs),
    )


def steering_sensitivities(sm: SuspensionModel, tol, st: SteeringSweep) -> dict[str, np.ndarray]:
    """Exact design sensitivities (n_rack, n_components) of the steering sweep's
    characteristics (eq. 15 at every steered equilibrium; ``steer`` relative to rack 0).

    ``sm`` must be built with the tolerance file's parameter sites
    (:func:`~macpherson.sensitivity.direct.build_sensitivity_model`)."""
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    rows = [equilibrium_sensitivities(sm, sd, eq, tol, ctx) for eq in st.equilibria]
    out = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    i0 = int(np.argmin(np.abs(st.rack)))
    if st.rack[i0] != 0.0:
        eq0, _ = reference_equilibrium(sm, sd, st.travel)
        g0 = equilibrium_sensitivities(sm, sd, eq0, tol, ctx)["toe"]
    else:
        g0 = out["toe"][i0]
    out["steer"] = sm.side * (out["toe"] - g0[None, :])
    # Ackermann error of the mirrored inner wheel: inner = -steer(-rack), ideal from the outer
    # angle, the wheelbase and the track (contact patches at rack 0, their own sensitivity)
    ncomp = g0.size
    err = np.full((st.rack.size, ncomp), np.nan)
    tr_ = st.track
    if np.any(np.isfinite(st.ackermann_error)):
        eq0, _ = reference_equilibrium(sm, sd, st.travel)
        x0, dx0, _ = feature_sensitivities(sm, sd, eq0, tol)
        h = 1e-30
        dtrack = np.array(
            [
                np.imag(
                    2.0
                    * cv.contact_point(
                        x0[0:3] + 1j * h * dx0[0:3, c],
                        x0[3:6] + 1j * h * dx0[3:6, c],
                        sm.tyre_radius,
                    )[1]
                )
                / h
                for c in range(ncomp)
            ]
        ) * np.sign(st.track)
        big_l = st.wheelbase
        for i, r in enumerate(st.rack):
            j = np.flatnonzero(np.isclose(st.rack, -r, atol=1e-12))
            if not np.isfinite(st.ackermann_error[i]) or not j.size:
                continue
            d_o = st.steer[i]
            den = big_l / math.tan(d_o) - tr_
            # ideal = atan(L / den): d ideal = -(L / (den^2 + L^2)) d den
            dden_do = -big_l / math.sin(d_o) ** 2
            fac = -big_l / (den**2 + big_l**2)
            d_ideal = fac * (dden_do * out["steer"][i] - dtrack)
            err[i] = -out["steer"][j[0]] - d_ideal
    out["ackermann_error"] = err
    return out


def steering_ratio_sensitivities(sm: SuspensionModel, tol, *, travel: float = 0.0) -> np.ndarray:
    """Exact design sensitivities (n_components,) of the steering ratio d(rack)/d(steer) at
    rack 0 [m/rad per SI]: the rack derivative of the solution and of the features, and the
    toe gradient, all carried through the complex step along the solution's design derivative
    (as :func:`compliance_sensitivities`)."""
    _, col = rack_index(sm)
    kern = sm.kernel
    a = sm.active
    na = a.size
    sd, eq, jw, rot, tr, lam, aux, sol = design_batch(sm, tol, travel)
    x = features(sm, sd, eq.q)
    dx = feature_derivatives(sm, jw, rot, aux, sol, tol)[0]

    def rack_rate(kk, pq, aux_, jw_, rot_, xx):
        rhs = np.concatenate([kk[0][a, col], pq[0][:, col]])
        t = -np.linalg.solve(kkt_matrix(sm, kk, pq)[0], rhs)
        jx = feature_jacobian_batch(kern, jw_, rot_, aux_["point_jacobians"])[0]
        dxr = jx[:, a] @ t[:na] + jx[:, col]
        return sm.side * (cv.toe_gradient(xx[3:6], sm.side) @ dxr[3:6])

    out = np.zeros(len(tol.components))
    for c in range(len(tol.components)):
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, c)
        asm = assemble(kern, jwc, rotc, trc, lamc, np.zeros(1), rates=rates)
        dsteer = rack_rate(
            asm.tangent, asm.phi_q, asm.aux, jwc, rotc, x + 1j * COMPLEX_STEP * dx[:, c]
        )
        out[c] = np.imag(1.0 / dsteer) / COMPLEX_STEP
    return out
