"""Exact design sensitivities by direct differentiation of the equilibrium (paper eq. 9-15).

At a converged equilibrium, for every design-variable component ``b`` at once,

    [[ R_q, Phi_q^T ], [ Phi_q, 0 ]] [q_b; lam_b] = -[ R_b ; Phi_b ],

solved with the Newton matrix already factorized by the solver, then chained (eq. 6) into
every characteristic: ``dc/db = dc/dx (dx/dq q_b + dx/db)`` with ``x`` the features of
:mod:`macpherson.characteristics`, and ``d(wheel load)/db = -dlam_drive/db``.

Right-hand sides: kinematic variables are parameter joints of the model (held at zero), so
``R_b`` and ``Phi_b`` are their columns of the exact tangent and constraint Jacobian; bushing
rates enter only the bushing wrench, ``R_b = nu^T dw/dk`` with ``nu`` the relative-motion
Jacobian of the bushing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from reliability.results import freeze_fields

from .characteristics import (
    CHARACTERISTICS,
    GEOMETRIC,
    feature_context,
    feature_jacobian,
    features,
    geometric_gradients,
)
from .equilibrium import Equilibrium, _assemble_kkt, _factorize, evaluate, kkt_solve
from .exceptions import ModelError
from .model import SuspensionData, SuspensionModel, build_model
from .spec import SuspensionSpec
from .sweep import SweepResult, sweep
from .tolerances import ToleranceSpec

__all__ = [
    "SENSITIVITY_CHARACTERISTICS",
    "DERIVED",
    "travel_derivative_sensitivities",
    "SensitivityResult",
    "build_sensitivity_model",
    "sensitivity_sweep",
    "equilibrium_sensitivities",
    "solution_sensitivities",
]

#: Characteristics whose design sensitivities are computed.
SENSITIVITY_CHARACTERISTICS = GEOMETRIC + ("wheel_load",)
#: Quantities built on the travel derivative, differentiated on request
#: (``sensitivity_sweep(..., travel_derivatives=True)``).
DERIVED = (
    "wheel_rate",
    "bump_steer",
    "camber_gain",
    "fv_ic_y",
    "fv_ic_z",
    "sv_ic_x",
    "sv_ic_z",
    "roll_centre_height",
    "fvsa_length",
    "svsa_length",
    "roll_camber",
)


def build_sensitivity_model(
    spec: SuspensionSpec, tol: ToleranceSpec, *, mode: str = "compliant", require_closed=True
) -> SuspensionModel:
    """The model with the tolerance file's kinematic variables as parameter joints (options as
    :func:`~macpherson.model.build_model`)."""
    return build_model(
        spec, mode=mode, parameter_sites=tol.parameter_sites, require_closed=require_closed
    )


@dataclass(frozen=True)
class SensitivityResult:
    """Characteristics and their exact gradients over the travel.

    Attributes:
        sweep: The underlying sweep (values in SI).
        tolerances: The tolerance file.
        gradient: Characteristic -> (n_positions, n_components) d(char)/d(component), SI per
            SI (component order of ``tolerances.components``).
    """

    sweep: SweepResult
    tolerances: ToleranceSpec
    gradient: dict[str, np.ndarray] = field(repr=False)

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    @property
    def travel(self) -> np.ndarray:
        return self.sweep.travel

    def gradient_file_units(self, name: str) -> np.ndarray:
        """(n, n_components) in the characteristic's engineering unit per the variable's file
        unit (e.g. deg/mm, deg per N/mm)."""
        f_var = np.array(
            [self.tolerances.variables[c.variable].factor for c in self.tolerances.components]
        )
        return self.gradient[name] * f_var[None, :] * CHARACTERISTICS[name].factor

    def variable_gradient(self, name: str) -> np.ndarray:
        """(n, n_variables) per variable in engineering units: the component's derivative for
        one-component variables, the root-sum-square over components otherwise (a clearance
        has no sign; its effect is the RSS)."""
        g = self.gradient_file_units(name)
        out = np.zeros((g.shape[0], len(self.tolerances.variables)))
        for i, v in enumerate(self.tolerances.variables):
            cols = list(v.components)
            out[:, i] = (
                g[:, cols[0]] if len(cols) == 1 else np.sqrt(np.sum(g[:, cols] ** 2, axis=1))
            )
        return out

    def contributions(self, name: str, tolerances: np.ndarray | None = None) -> np.ndarray:
        """(n, n_variables) variance contribution ``sum_c (a_c sigma_c)^2`` [SI^2] of each
        variable (MVFO, eq. 3)."""
        s = self.tolerances.sigma(tolerances)
        return (self.gradient[name] * s[None, :]) ** 2 @ self.tolerances.component_matrix().T

    def std(self, name: str, tolerances: np.ndarray | None = None) -> np.ndarray:
        """First-order standard deviation of a characteristic at each position [SI]."""
        return np.sqrt(self.contributions(name, tolerances).sum(axis=1))


def _kinematic_columns(tol: ToleranceSpec) -> list[int]:
    """Indices of the components that are kinematic (a parameter joint's), in file order;
    they correspond one to one, in that order, to ``sm.parameters``."""
    return [c for c, comp in enumerate(tol.components) if comp.site is not None]


def _design_rhs(
    sm: SuspensionModel, tangent: np.ndarray, phi_q: np.ndarray, aux: dict, tol: ToleranceSpec
) -> np.ndarray:
    """``[R_b; Phi_b]`` (..., n_active + m, n_components) of eq. 15 from one assembly or a
    batch of them (any leading axes): the parameter joints' columns of the exact tangent and
    constraint Jacobian for the kinematic components, ``nu^T dw/dk`` for the bushing-rate
    ones (zero in kinematic mode, where bushings carry no force)."""
    from .kinetics import stiffness_rhs_batch

    a = sm.active
    na = a.size
    kin_cols = _kinematic_columns(tol)
    pidx = sm.parameters  # tangent index of each parameter joint, in site order
    rhs = np.zeros(tangent.shape[:-2] + (na + sm.n_constraints, len(tol.components)))
    rhs[..., :na, kin_cols] = tangent[..., a, :][..., pidx]
    rhs[..., na:, kin_cols] = phi_q[..., pidx]
    if sm.bushings:
        per_rate = stiffness_rhs_batch(aux)  # (..., nb, 6, nv)
        index = {b.name: i for i, b in enumerate(sm.bushings)}
        for c, comp in enumerate(tol.components):
            if comp.bushing is not None and comp.bushing in index:
                rates = [ax if comp.translational else 3 + ax for ax in comp.axes]
                rhs[..., :na, c] += per_rate[..., index[comp.bushing], rates, :].sum(axis=-2)[
                    ..., a
                ]
    return rhs


def _chain_features(
    sm: SuspensionModel, jx: np.ndarray, sol: np.ndarray, tol: ToleranceSpec
) -> np.ndarray:
    """dx/db (..., 18, n_components) from the feature Jacobian ``jx`` (..., 18, nv) and the
    solution's design derivatives ``sol`` (..., n_active + m, n_components): eq. 6, plus the
    parameter joints' own columns for the kinematic components."""
    a = sm.active
    dx = jx[..., a] @ sol[..., : a.size, :]
    dx[..., _kinematic_columns(tol)] += jx[..., sm.parameters]
    return dx


def _check_sites(sm: SuspensionModel, tol: ToleranceSpec) -> None:
    if len(sm.parameter_sites) != len(tol.parameter_sites) or any(
        a.name != b.name for a, b in zip(sm.parameter_sites, tol.parameter_sites, strict=True)
    ):
        raise ModelError(
            "the model was not built with this tolerance file's parameter sites "
            "(use build_sensitivity_model)"
        )


def solution_sensitivities(
    sm: SuspensionModel,
    sd: SuspensionData,
    eq: Equilibrium,
    tol: ToleranceSpec,
    rates=None,
    loads=None,
) -> np.ndarray:
    """Derivatives of the solution (free coordinates, then multipliers) with respect to every
    component, ``(n_active + m, n_components)``, by eq. 15 at ``eq`` (the exact tangent is
    re-evaluated at ``eq.q`` with the bushing ``rates`` of the design, and the Newton matrix
    factorized there and left in ``sd``)."""
    ev = evaluate(sm, sd, eq.q, eq.lam, 0.0, rates=rates, loads=loads)
    _factorize(sd, _assemble_kkt(sm, sd, ev), eq.travel, eq.residual_norm, eq.iterations)
    return -kkt_solve(sd, _design_rhs(sm, ev.tangent, ev.phi_q, ev.aux, tol))


def _feature_sensitivities(
    sm: SuspensionModel,
    sd: SuspensionData,
    eq: Equilibrium,
    tol: ToleranceSpec,
    rates=None,
    loads=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Features x (18,), their design derivatives dx/db (18, n_components) and the wheel
    load's (n_components,) at one equilibrium."""
    sol = solution_sensitivities(sm, sd, eq, tol, rates, loads)
    jx = feature_jacobian(sm, sd)  # kinematics of eq.q are in sd (evaluate above)
    return features(sm, sd), _chain_features(sm, jx, sol, tol), -sol[-1]


def equilibrium_sensitivities(
    sm: SuspensionModel,
    sd: SuspensionData,
    eq: Equilibrium,
    tol: ToleranceSpec,
    ctx=None,
    rates=None,
    loads=None,
) -> dict[str, np.ndarray]:
    """Gradients (n_components,) of every characteristic at one converged equilibrium.

    The exact tangent and constraint Jacobian are evaluated at ``eq.q`` and the Newton
    matrix factorized there (left in ``sd``), so the result does not depend on how the
    equilibrium was reached (Newton or chord steps).

    Raises:
        ModelError: the model was not built with this tolerance file's parameter sites.
    """
    _check_sites(sm, tol)
    ctx = feature_context(sm, sd) if ctx is None else ctx
    x, dx, dload = _feature_sensitivities(sm, sd, eq, tol, rates, loads)
    grads = geometric_gradients(x, ctx)
    out = {name: grads[name] @ dx for name in GEOMETRIC}
    out["wheel_load"] = dload
    return out


#: From this many positions on, the sensitivities are solved for all positions at once.
BATCH_SENSITIVITIES = 12


def sensitivity_sweep(
    sm: SuspensionModel,
    tol: ToleranceSpec,
    travel: Sequence[float] | np.ndarray,
    *,
    travel_derivatives: bool = False,
    vehicle=None,
    **newton,
) -> SensitivityResult:
    """Sweep the travel and compute every characteristic's design sensitivities at each
    position (one multi-right-hand-side back-substitution per position).

    Args:
        sm: Model built by :func:`build_sensitivity_model` with ``tol``.
        tol: Tolerance file.
        travel: Positions [m].
        travel_derivatives: Also the sensitivities of the quantities built on the travel
            derivative (:data:`DERIVED`: wheel rate, bump steer, camber gain, instant
            centres, roll centre, swing arms, roll camber; with ``vehicle``, anti-geometry
            and ride rate), by :func:`travel_derivative_sensitivities`.
        **newton: Options of :func:`~macpherson.equilibrium.solve_equilibrium`.
    """
    _check_sites(sm, tol)
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    n = np.asarray(travel).size
    ncomp = len(tol.components)
    dx = np.zeros((n, 18, ncomp))
    dload = np.zeros((n, ncomp))

    if n >= BATCH_SENSITIVITIES:
        res = sweep(sm, travel, data=sd, **newton)
        dx[:], dload[:] = batched_feature_sensitivities(sm, sd, res.q, res.lam, tol)
    else:

        def visit(i: int, eq: Equilibrium, _d: np.ndarray, data: SuspensionData) -> None:
            _, dx[i], dload[i] = _feature_sensitivities(sm, data, eq, tol)

        res = sweep(sm, travel, data=sd, visitor=visit, **newton)
    grads = geometric_gradients(res.features, ctx)  # all positions at once
    out = {name: np.einsum("nf,nfc->nc", grads[name], dx) for name in GEOMETRIC}
    out["wheel_load"] = dload
    if travel_derivatives:
        out.update(travel_derivative_sensitivities(sm, sd, res.q, res.lam, tol, ctx, vehicle))
    return SensitivityResult(res, tol, out)


def feature_jacobian_batch(kern, jw: np.ndarray, rot: np.ndarray, aux: dict) -> np.ndarray:
    """d(features)/dv (n, 18, nv) from a batched assembly's point Jacobians (real or complex)."""
    jp = aux["point_jacobians"]  # (n, Np, 3, nv)
    n, nv = jw.shape[0], jw.shape[2]
    jx = np.zeros((n, 18, nv), dtype=jp.dtype)
    jx[:, 0:3] = jp[:, kern.wheel]
    spin = rot[:, kern.wheel_slot] @ kern.spin_local
    skew = -np.einsum("ijk,nk->nij", _EPS3, spin)
    jx[:, 3:6] = -skew @ (jw[:, 3:] * kern.wheel_mask[None, None, :])
    jx[:, 6:9] = jp[:, kern.steer_lower]
    jx[:, 9:12] = jp[:, kern.steer_upper]
    if kern.spring_a.size:
        jx[:, 12:15] = jp[:, kern.spring_a[0]]
        jx[:, 15:18] = jp[:, kern.spring_b[0]]
    return jx


def batched_feature_sensitivities(
    sm: SuspensionModel, sd: SuspensionData, q: np.ndarray, lam: np.ndarray, tol: ToleranceSpec
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 15 at n converged equilibria at once: one batched exact tangent at the solutions
    (:func:`~macpherson.kinetics.evaluate_batch`) and one batched solve for all components.

    Returns:
        ``dx`` (n, 18, n_components), the features' design derivatives, and ``dload``
        (n, n_components), the wheel load's.
    """
    jw, rot, _, _, aux, sol = design_assembly(sm, sd, q, lam, tol)
    return _feature_derivatives(sm, jw, rot, aux, sol, tol), -sol[:, -1]


def design_assembly(
    sm: SuspensionModel, sd: SuspensionData, q: np.ndarray, lam: np.ndarray, tol: ToleranceSpec
):
    """The batched exact assembly at n converged equilibria ``(q, lam)`` (n, nq), (n, m) and
    the solution's design derivatives there (eq. 15), the common start of every batched
    sensitivity.

    Returns:
        ``(jw, rot, tr, kkt, aux, sol)``: the kinematic inputs (:func:`gather_batch`), the
        Newton matrices (n, na + m, na + m), the assembly's intermediates and ``sol``
        (n, na + m, n_components).
    """
    from .kinetics import evaluate_batch

    jw, rot, tr = gather_batch(sm, sd, q)
    _, _, phi_q, k, aux = evaluate_batch(sm.kernel, jw, rot, tr, lam, np.zeros(q.shape[0]))
    kkt = kkt_batch(sm, k, phi_q)
    return jw, rot, tr, kkt, aux, _batched_solution_sensitivities(sm, kkt, k, phi_q, aux, tol)


_H = 1e-30  # complex-step size (exact to rounding: no subtraction)


def _input_directions(
    sm: SuspensionModel, jw: np.ndarray, rot: np.ndarray, tr: np.ndarray, u: np.ndarray
):
    """Directional derivatives of the kinematic inputs of the batched assembly along tangent
    directions ``u`` (B, nv): the twists move as ``dS_k = sum_i u_i S_i x S_k`` over the
    ancestors ``i`` of ``k``, the used joints' placements with their twists."""
    kern = sm.kernel
    # twist of the ancestors' motion seen by each column k: W_k = sum_i anc_t[k, i] u_i S_i
    w = np.einsum("bsi,ki->bsk", jw * u[:, None, :], kern.anc_t)  # (B, 6, nv)
    ws, wv = w[:, 3:], w[:, :3]
    sv, so = jw[:, :3], jw[:, 3:]
    djw = np.empty_like(jw)
    djw[:, :3] = np.cross(ws, sv, axis=1) + np.cross(wv, so, axis=1)
    djw[:, 3:] = np.cross(ws, so, axis=1)
    # joint twists: V_j = sum_i desc[i, j] u_i S_i for the used joints
    v = np.einsum("bsi,ij->bjs", jw * u[:, None, :], kern.desc[:, kern.used])  # (B, nu, 6)
    om = v[..., 3:]
    drot = np.einsum("bjik,bjkl->bjil", -np.einsum("ijk,bnk->bnij", _EPS3, om), rot)
    dtr = v[..., :3] + np.cross(om, tr, axis=-1)
    return djw, drot, dtr


_EPS3 = np.zeros((3, 3, 3))
_EPS3[0, 1, 2] = _EPS3[1, 2, 0] = _EPS3[2, 0, 1] = 1.0
_EPS3[0, 2, 1] = _EPS3[2, 1, 0] = _EPS3[1, 0, 2] = -1.0


def travel_derivative_sensitivities(
    sm: SuspensionModel,
    sd: SuspensionData,
    q: np.ndarray,
    lam: np.ndarray,
    tol: ToleranceSpec,
    ctx,
    vehicle=None,
) -> dict[str, np.ndarray]:
    """Exact design sensitivities (n, n_components) of the quantities built on the travel
    derivative of the solution: the wheel rate and the instant-screw geometry
    (:data:`macpherson.events.SCREW_KEYS`, plus the vehicle ones with a vehicle).

    The travel derivative ``t`` solves ``KKT t = e``; its design derivative
    ``dt/db = -KKT^-1 (dKKT/db) t`` needs the derivative of the exact tangent along the
    solution's own design derivative ``(q_b, lam_b, b)``: obtained by the complex step on the
    batched assembly (:func:`~macpherson.kinetics.evaluate_batch`), whose kinematic inputs
    (Jacobian columns, placements) are moved along that direction analytically
    (``dS_k = S_i x S_k``, :func:`design_inputs`); exact to rounding, no finite differences.
    """
    from .events import knuckle_twist, screw_arrays
    from .kinetics import evaluate_batch

    model, kern = sm.model, sm.kernel
    n = q.shape[0]
    # the solution's design derivatives (eq. 15) and the features'
    jw, rot, tr, kkt, aux, sol = design_assembly(sm, sd, q, lam, tol)
    dx = _feature_derivatives(sm, jw, rot, aux, sol, tol)
    a = sm.active
    na, m = a.size, sm.n_constraints
    e = np.zeros((n, na + m, 1))
    e[:, -1, 0] = 1.0
    t = np.linalg.solve(kkt, e)[:, :, 0]  # travel derivative (n, na + m)
    x = np.array([features(sm, sd, qq) for qq in q])
    dv_t = np.zeros((n, model.nv))
    dv_t[:, a] = t[:, :na]
    twist = np.array([knuckle_twist(sm, jw[b], dv_t[b]) for b in range(n)])
    rate = -t[:, -1]
    out: dict[str, np.ndarray] = {}
    for c in range(len(tol.components)):
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, c)
        _, _, pq_c, k_c, _ = evaluate_batch(kern, jwc, rotc, trc, lamc, np.zeros(n), rates=rates)
        dkkt = kkt_batch(sm, k_c, pq_c).imag / _H
        dt = -np.linalg.solve(kkt, (dkkt @ t[:, :, None]))[:, :, 0]
        ddv = np.zeros((n, model.nv))
        ddv[:, a] = dt[:, :na]
        djw = jwc.imag / _H
        dtwist = np.array(
            [
                knuckle_twist(sm, djw[b], dv_t[b]) + knuckle_twist(sm, jw[b], ddv[b])
                for b in range(n)
            ]
        )
        drate = -dt[:, -1]
        geo = screw_arrays(
            sm, x + 1j * _H * dx[:, :, c], twist + 1j * _H * dtwist, rate + 1j * _H * drate, vehicle
        )
        for key, val in geo.items():
            out.setdefault(key, np.zeros((n, len(tol.components))))[:, c] = np.imag(val) / _H
        out.setdefault("wheel_rate", np.zeros((n, len(tol.components))))[:, c] = drate
    return out


def gather_batch(sm: SuspensionModel, sd: SuspensionData, q: np.ndarray):
    """WORLD Jacobians (n, 6, nv) and used-joint placements of configurations ``q`` (n, nq),
    the kinematic inputs of :func:`~macpherson.kinetics.evaluate_batch`."""
    import pinocchio as pin

    kern, model = sm.kernel, sm.model
    n = q.shape[0]
    nu = len(kern.used)
    jw = np.empty((n, 6, model.nv))
    rot = np.empty((n, nu, 3, 3))
    tr = np.empty((n, nu, 3))
    for b in range(n):
        pin.computeJointJacobians(model, sd.data, q[b])
        jw[b] = sd.data.J
        rot[b], tr[b] = kern.placements(sd.data)
    return jw, rot, tr


def kkt_batch(sm: SuspensionModel, k: np.ndarray, phi_q: np.ndarray) -> np.ndarray:
    """Newton (KKT) matrices (n, na + m, na + m) of a batched assembly (real or complex)."""
    a = sm.active
    na, m = a.size, sm.n_constraints
    out = np.zeros((k.shape[0], na + m, na + m), dtype=k.dtype)
    out[:, :na, :na] = k[:, a][:, :, a]
    out[:, :na, na:] = np.swapaxes(phi_q[:, :, a], 1, 2)
    out[:, na:, :na] = phi_q[:, :, a]
    return out


def design_inputs(sm: SuspensionModel, tol: ToleranceSpec, jw, rot, tr, lam, sol, c: int):
    """Complex-step inputs of the batched assembly for design component ``c``: Jacobians,
    placements and multipliers moved by ``i h`` along the solution's design derivative
    ``sol[:, :, c]`` (eq. 15), and the bushing rates with ``i h`` on that component's rate.

    Returns ``(jw, rot, tr, lam, rates)``, complex (``rates`` is None for a kinematic one)."""
    kern = sm.kernel
    a = sm.active
    n = jw.shape[0]
    comp = tol.components[c]
    u = np.zeros((n, sm.model.nv))
    u[:, a] = sol[:, : a.size, c]
    if comp.site is not None:
        u[:, sm.parameters[_kinematic_columns(tol).index(c)]] = 1.0
    djw, drot, dtr = _input_directions(sm, jw, rot, tr, u)
    rates = None
    index = {b.name: i for i, b in enumerate(sm.bushings)}
    if comp.bushing is not None and comp.bushing in index:
        kt = np.broadcast_to(kern.b_kt, (n,) + kern.b_kt.shape).astype(complex)
        kr = np.broadcast_to(kern.b_kr, (n,) + kern.b_kr.shape).astype(complex)
        for ax in comp.axes:
            (kt if comp.translational else kr)[:, index[comp.bushing], ax] += 1j * _H
        rates = (kt, kr)
    return (
        jw + 1j * _H * djw,
        rot + 1j * _H * drot,
        tr + 1j * _H * dtr,
        lam + 1j * _H * sol[:, a.size :, c],
        rates,
    )


def _feature_derivatives(sm, jw, rot, aux, sol, tol) -> np.ndarray:
    """dx/db (n, 18, n_components) from the solution's design derivatives."""
    return _chain_features(sm, feature_jacobian_batch(sm.kernel, jw, rot, aux), sol, tol)


def _batched_solution_sensitivities(sm, kkt, k, phi_q, aux, tol) -> np.ndarray:
    """Eq. 15 for all positions from an already assembled batch (n, na + m, n_components)."""
    return -np.linalg.solve(kkt, _design_rhs(sm, k, phi_q, aux, tol))
