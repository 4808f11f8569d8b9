"""Exact design sensitivities by direct differentiation of the equilibrium (paper eq. 9-15).

At a converged equilibrium, for every design-variable component ``b`` at once,

    [[ R_q, Phi_q^T ], [ Phi_q, 0 ]] [q_b; lam_b] = -[ R_b ; Phi_b ],

solved with the Newton matrix already factorized by the solver, then chained (eq. 6) into
every characteristic: ``dc/db = dc/dx (dx/dq q_b + dx/db)`` with ``x`` the features of
:mod:`macpherson.characteristics.features`, and ``d(wheel load)/db = -dlam_drive/db``.

Right-hand sides: kinematic variables are parameter joints of the model (held at zero), so
``R_b`` and ``Phi_b`` are their columns of the exact tangent and constraint Jacobian; bushing
rates enter only the bushing wrench, ``R_b = nu^T dw/dk`` with ``nu`` the relative-motion
Jacobian of the bushing.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from macpherson.characteristics.features import (
    COMPLEX_STEP,
    feature_context,
    feature_jacobian_batch,
    feature_names,
    features,
    features_batch,
    geometric_gradients,
)
from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.characteristics.screw import knuckle_twist, screw_arrays
from macpherson.characteristics.steer_axis import axis_values, instantaneous_features, rack_twist
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import ToleranceSpec
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionData, SuspensionModel, build_model
from macpherson.solve.assembly import assemble, gather, stiffness_rhs_batch
from macpherson.solve.equilibrium import Equilibrium
from macpherson.solve.newton import NewtonOptions, active_kernel, kkt_matrix, lu_factor
from macpherson.solve.sweep import SweepResult, sweep
from reliability.results import freeze_fields

__all__ = [
    "SENSITIVITY_CHARACTERISTICS",
    "DERIVED",
    "travel_derivative_sensitivities",
    "SensitivityResult",
    "build_sensitivity_model",
    "sensitivity_sweep",
    "equilibrium_sensitivities",
    "solution_sensitivities",
    "instantaneous_axis_sensitivities",
    "check_sites",
    "design_assembly",
    "complex_step_rates",
    "design_inputs",
    "design_kernel",
    "input_directions",
    "feature_derivatives",
    "feature_sensitivities",
    "design_rhs",
]

#: Characteristics whose design sensitivities are computed (those of the features and the
#: wheel load, at import: :func:`~macpherson.characteristics.features.feature_names`).
SENSITIVITY_CHARACTERISTICS = feature_names() + ("wheel_load",)
#: Quantities built on the travel derivative, differentiated on request
#: (``sensitivity_sweep(..., travel_derivatives=True)``): the wheel rate and the instant-screw
#: characteristics without vehicle data (registry source ``"screw"``).
DERIVED = ("wheel_rate",) + names(source="screw", vehicle=False)


def build_sensitivity_model(
    spec: SuspensionSpec, tol: ToleranceSpec, *, mode: str = "compliant", require_closed=True
) -> SuspensionModel:
    """The model with the tolerance file's kinematic variables as parameter joints (options as
    :func:`~macpherson.model.model.build_model`)."""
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


def _parameter_columns(sm: SuspensionModel, a, tol: ToleranceSpec) -> np.ndarray:
    """The parameter joints' columns of ``a`` (..., nv) summed into the components' (...,
    n_components): a component moves every one of its sites (``tol.site_matrix``) by its
    value; zero for the bushing-rate components."""
    return a[..., sm.parameters] @ tol.site_matrix()


def _design_rhs(
    sm: SuspensionModel, tangent: np.ndarray, phi_q: np.ndarray, aux: dict, tol: ToleranceSpec
) -> np.ndarray:
    """``[R_b; Phi_b]`` (..., n_active + m, n_components) of eq. 15 from one assembly or a
    batch of them (any leading axes): the parameter joints' columns of the exact tangent and
    constraint Jacobian for the kinematic components, ``nu^T dw/dk`` for the bushing-rate
    ones (zero in kinematic mode, where bushings carry no force). ``tangent`` is (..., nv,
    nv), or (..., n_active, nv) over the active rows only (:func:`design_kernel`)."""
    a = sm.active
    na = a.size
    rhs = np.zeros(
        tangent.shape[:-2] + (na + sm.n_constraints, len(tol.components)), dtype=tangent.dtype
    )
    rows = tangent if tangent.shape[-2] == na and na != sm.nv else tangent[..., a, :]
    rhs[..., :na, :] = _parameter_columns(sm, rows, tol)
    rhs[..., na:, :] = _parameter_columns(sm, phi_q, tol)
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
    dx += _parameter_columns(sm, jx, tol)
    return dx


def check_sites(sm: SuspensionModel, tol: ToleranceSpec) -> None:
    """Refuse a model not built with ``tol``'s parameter sites, or limits on steer-axis
    characteristics of a corner that does not steer (:class:`ModelError`)."""
    if sm.steer_mode is None:
        steer = [lim.characteristic for lim in tol.limits]
        steer = [n for n in steer if CHARACTERISTICS[n].kind == "steer_axis"]
        if steer:
            raise ModelError(
                f"{tol.path}: [limits] {', '.join(steer)}: {sm.spec.path} has no steer axis "
                "and no rack (the corner does not steer): remove these limits"
            )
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
    return _single_design(sm, sd, eq, tol, rates, loads)[1][0]


def _single_design(sm, sd, eq, tol, rates, loads):
    """:func:`design_assembly` at one equilibrium, its factorization left in ``sd``."""
    jw, rot, _, _, aux, sol, fac = design_assembly(
        sm, sd, eq.q[None], eq.lam[None], tol, rates=rates, loads=loads, travel=[eq.travel]
    )
    sd.lu, sd.piv = fac.lu[0], fac.piv[0]
    return (jw, rot, aux), sol


def feature_sensitivities(
    sm: SuspensionModel,
    sd: SuspensionData,
    eq: Equilibrium,
    tol: ToleranceSpec,
    rates=None,
    loads=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Features x (18,), their design derivatives dx/db (18, n_components) and the wheel
    load's (n_components,) at one equilibrium."""
    (jw, rot, aux), sol = _single_design(sm, sd, eq, tol, rates, loads)
    dx = feature_derivatives(sm, jw, rot, aux, sol, tol)[0]
    return features(sm, sd), dx, -sol[0, -1]  # kinematics of eq.q are in sd (gather above)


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
    check_sites(sm, tol)
    ctx = feature_context(sm, sd) if ctx is None else ctx
    x, dx, dload = feature_sensitivities(sm, sd, eq, tol, rates, loads)
    grads = geometric_gradients(x, ctx)
    out = {name: grads[name] @ dx for name in grads}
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
    options: NewtonOptions | None = None,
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
        vehicle: Vehicle parameters (anti-geometry and ride rate).
        options: Newton's tolerances (:class:`~macpherson.solve.newton.NewtonOptions`).
    """
    check_sites(sm, tol)
    sd = sm.create_data()
    ctx = feature_context(sm, sd)
    n = np.asarray(travel).size
    ncomp = len(tol.components)
    dx = np.zeros((n, 18, ncomp))
    dload = np.zeros((n, ncomp))

    if n >= BATCH_SENSITIVITIES:
        res = sweep(sm, travel, data=sd, options=options, keep_kinematics=True)
        dx[:], dload[:] = batched_feature_sensitivities(sm, sd, res.q, res.lam, tol)
    else:

        def visit(i: int, eq: Equilibrium, _d: np.ndarray, data: SuspensionData) -> None:
            _, dx[i], dload[i] = feature_sensitivities(sm, data, eq, tol)

        res = sweep(sm, travel, data=sd, visitor=visit, options=options)
    grads = geometric_gradients(res.features, ctx)  # all positions at once
    out = {name: np.einsum("nf,nfc->nc", grads[name], dx) for name in grads}
    out["wheel_load"] = dload
    if ctx.steer_mode == "instantaneous":
        out.update(instantaneous_axis_sensitivities(sm, sd, res.q, res.lam, tol, ctx))
    if travel_derivatives:
        out.update(travel_derivative_sensitivities(sm, sd, res.q, res.lam, tol, ctx, vehicle))
    return SensitivityResult(res, tol, out)


def batched_feature_sensitivities(
    sm: SuspensionModel, sd: SuspensionData, q: np.ndarray, lam: np.ndarray, tol: ToleranceSpec
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 15 at n converged equilibria at once: one batched exact tangent at the solutions
    (:func:`~macpherson.solve.assembly.assemble`) and one batched solve for all components.

    Returns:
        ``dx`` (n, 18, n_components), the features' design derivatives, and ``dload``
        (n, n_components), the wheel load's.
    """
    jw, rot, _, _, aux, sol, _ = design_assembly(sm, sd, q, lam, tol)
    return feature_derivatives(sm, jw, rot, aux, sol, tol), -sol[:, -1]


_DESIGN: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def design_kernel(sm: SuspensionModel):
    """The model's kernel with the tangent over the active rows only
    (:meth:`~macpherson.solve.assembly.Kernel.with_tangent_rows`, built once per model): eq.
    15 needs ``R_q`` over the active coordinates and ``R_b``, the active rows of the parameter
    joints' columns; the parameter joints' own rows (more than half of a sensitivity model's
    tangent) are never used."""
    k = _DESIGN.get(sm.kernel)
    if k is None:
        k = _DESIGN[sm.kernel] = sm.kernel.with_tangent_rows(sm.active)
    return k


def design_assembly(
    sm: SuspensionModel,
    sd: SuspensionData,
    q: np.ndarray,
    lam: np.ndarray,
    tol: ToleranceSpec,
    *,
    rates=None,
    loads=None,
    travel=None,
    overrides=None,
):
    """The batched exact assembly at n converged equilibria ``(q, lam)`` (n, nq), (n, m) and
    the solution's design derivatives there (eq. 15), the common start of every sensitivity
    (one position is a batch of one).

    Args:
        rates, loads, overrides: Bushing rates, external loads and element inputs (e.g. an
            anti-roll bar's torque) of the design (see
            :func:`~macpherson.solve.assembly.assemble`).
        travel: The positions' travel (n,) [m], for the error of a singular matrix.

    Returns:
        ``(jw, rot, tr, kkt, aux, sol, factors)``: the kinematic inputs
        (:func:`~macpherson.solve.assembly.gather`), the Newton matrices (n, na + m, na + m), the
        assembly's intermediates, ``sol`` (n, na + m, n_components) and the LU factors.
    """
    kept = sd.kinematics_at(q)  # gathered by the sweep at these solutions
    jw, rot, tr = gather(sm.kernel, sm.model, sd.data, q) if kept is None else kept
    kern = design_kernel(sm)  # the tangent's active rows only: all eq. 15 needs
    asm = assemble(
        kern,
        jw,
        rot,
        tr,
        lam,
        np.zeros(q.shape[0]),
        rates=rates,
        loads=loads,
        overrides=overrides,
    )
    kkt = kkt_matrix(sm, asm.tangent, asm.phi_q)
    fac = lu_factor(kkt, travel=travel)
    sol = -fac.solve(_design_rhs(sm, asm.tangent, asm.phi_q, asm.aux, tol))
    return jw, rot, tr, kkt, asm.aux, sol, fac


_H = COMPLEX_STEP  # complex-step size (exact to rounding: no subtraction)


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


def input_directions(
    sm: SuspensionModel, jw: np.ndarray, rot: np.ndarray, tr: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directional derivatives ``(djw, drot, dtr)`` of the batched assembly's kinematic
    inputs (:func:`~macpherson.solve.assembly.gather`, leading axis B) along tangent
    directions ``u`` (B, nv) of the coordinates (every coordinate, parameter joints
    included): for complex-step derivatives along any direction (e.g. the axle's roll
    steer, :mod:`macpherson.axle.roll_sensitivity`)."""
    return _input_directions(sm, jw, rot, tr, u)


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
    (:func:`macpherson.characteristics.screw.screw_keys`, plus the vehicle ones with a vehicle).

    The travel derivative ``t`` solves ``KKT t = e``; its design derivative
    ``dt/db = -KKT^-1 (dKKT/db) t`` needs the derivative of the exact tangent along the
    solution's own design derivative ``(q_b, lam_b, b)``: obtained by the complex step on the
    batched assembly (:func:`~macpherson.solve.assembly.assemble`), whose kinematic inputs
    (Jacobian columns, placements) are moved along that direction analytically
    (``dS_k = S_i x S_k``, :func:`design_inputs`); exact to rounding, no finite differences.
    """
    model, kern = sm.model, sm.kernel
    n = q.shape[0]
    # the solution's design derivatives (eq. 15) and the features'
    jw, rot, tr, kkt, aux, sol, fac = design_assembly(sm, sd, q, lam, tol)
    dx = feature_derivatives(sm, jw, rot, aux, sol, tol)
    a = sm.active
    na, m = a.size, sm.n_constraints
    e = np.zeros((n, na + m, 1))
    e[:, -1, 0] = 1.0
    t = fac.solve(e)[:, :, 0]  # travel derivative (n, na + m)
    x = features_batch(kern, rot, tr)  # at q, from the placements gathered above
    dv_t = np.zeros((n, model.nv))
    dv_t[:, a] = t[:, :na]
    twist = knuckle_twist(sm, jw, dv_t)
    rate = -t[:, -1]
    akern = active_kernel(sm)
    out: dict[str, np.ndarray] = {}
    for c in range(len(tol.components)):
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, c)
        # only the Newton matrix is differentiated: the assembly over the active columns
        asm_c = assemble(akern, jwc[..., a], rotc, trc, lamc, np.zeros(n), rates=rates)
        dkkt = kkt_matrix(sm, asm_c.tangent, asm_c.phi_q).imag / _H
        dt = -fac.solve(dkkt @ t[:, :, None])[:, :, 0]
        ddv = np.zeros((n, model.nv))
        ddv[:, a] = dt[:, :na]
        djw = jwc.imag / _H
        dtwist = knuckle_twist(sm, djw, dv_t) + knuckle_twist(sm, jw, ddv)
        drate = -dt[:, -1]
        geo = screw_arrays(
            sm, x + 1j * _H * dx[:, :, c], twist + 1j * _H * dtwist, rate + 1j * _H * drate, vehicle
        )
        for key, val in geo.items():
            out.setdefault(key, np.zeros((n, len(tol.components))))[:, c] = np.imag(val) / _H
        out.setdefault("wheel_rate", np.zeros((n, len(tol.components))))[:, c] = drate
    return out


def instantaneous_axis_sensitivities(
    sm: SuspensionModel,
    sd: SuspensionData,
    q: np.ndarray,
    lam: np.ndarray,
    tol: ToleranceSpec,
    ctx,
    *,
    rates=None,
) -> dict[str, np.ndarray]:
    """Exact design sensitivities (n, n_components) of the steer-axis characteristics of an
    instantaneous steer axis (:mod:`macpherson.characteristics.steer_axis`) at n equilibria
    (of a design with bushing ``rates``, default nominal): the rack twist
    (``KKT t = -[R_r; Phi_r]``) and the features carried through the complex step along the
    solution's own design derivative (:func:`design_inputs`, as
    :func:`travel_derivative_sensitivities`); exact to rounding."""
    jw, rot, tr, _, aux, sol, _ = design_assembly(sm, sd, q, lam, tol, rates=rates)
    dx = feature_derivatives(sm, jw, rot, aux, sol, tol)
    x = features_batch(sm.kernel, rot, tr)
    out: dict[str, np.ndarray] = {}
    for c in range(len(tol.components)):
        jwc, rotc, trc, lamc, rc = design_inputs(sm, tol, jw, rot, tr, lam, sol, c, rates)
        tw = rack_twist(sm, jwc, rotc, trc, lamc, rates=rc)
        vals = axis_values(instantaneous_features(x + 1j * _H * dx[:, :, c], tw), ctx)
        for key, val in vals.items():
            out.setdefault(key, np.zeros((q.shape[0], len(tol.components))))[:, c] = (
                np.imag(val) / _H
            )
    return out


def complex_step_rates(sm: SuspensionModel, rows, n: int, rates=None):
    """The bushing rates of a batch of ``n`` rows, complex, with ``i h`` on the rate of each
    ``(row, component)`` of ``rows`` (a row index or a slice; components not on a bushing of
    ``sm`` are left out).

    Args:
        rates: The design's ``(kt, kr)`` (each (n_bushings, 3) or (n, n_bushings, 3)), or None
            for the nominal ones.

    Returns:
        ``(kt, kr)`` complex (n, n_bushings, 3), or ``rates`` unchanged when no component of
        ``rows`` is a bushing rate of ``sm``.
    """
    index = {b.name: i for i, b in enumerate(sm.bushings)}
    rows = [(r, comp) for r, comp in rows if comp.bushing is not None and comp.bushing in index]
    if not rows:
        return rates
    kern = sm.kernel
    kt0, kr0 = (kern.b_kt, kern.b_kr) if rates is None else rates
    kt = np.broadcast_to(kt0, (n,) + kern.b_kt.shape).astype(complex)
    kr = np.broadcast_to(kr0, (n,) + kern.b_kr.shape).astype(complex)
    for r, comp in rows:
        for ax in comp.axes:
            (kt if comp.translational else kr)[r, index[comp.bushing], ax] += 1j * _H
    return (kt, kr)


def design_inputs(
    sm: SuspensionModel, tol: ToleranceSpec, jw, rot, tr, lam, sol, c: int, rates=None
):
    """Complex-step inputs of the batched assembly for design component ``c``: Jacobians,
    placements and multipliers moved by ``i h`` along the solution's design derivative
    ``sol[:, :, c]`` (eq. 15), and the bushing rates (the nominal ones, or the design's
    ``rates`` (n, n_bushings, 3) each or (n_bushings, 3)) with ``i h`` on that component's rate.

    Returns ``(jw, rot, tr, lam, rates)``, complex (``rates`` is the design's ``rates`` for a
    kinematic component, None at nominal)."""
    a = sm.active
    n = jw.shape[0]
    comp = tol.components[c]
    u = np.zeros((n, sm.model.nv))
    u[:, a] = sol[:, : a.size, c]
    if comp.site is not None:
        u[:, sm.parameters] += tol.site_matrix()[:, c]
    djw, drot, dtr = _input_directions(sm, jw, rot, tr, u)
    rates = complex_step_rates(sm, [(slice(None), comp)], n, rates)
    return (
        jw + 1j * _H * djw,
        rot + 1j * _H * drot,
        tr + 1j * _H * dtr,
        lam + 1j * _H * sol[:, a.size :, c],
        rates,
    )


def feature_derivatives(sm: SuspensionModel, jw, rot, aux, sol, tol: ToleranceSpec) -> np.ndarray:
    """dx/db (n, n_features, n_components): the features' design derivatives from the
    solution's ``sol`` (n, n_active + m, n_components) and the kinematic inputs of the
    assembly (real or complex)."""
    jx = feature_jacobian_batch(sm.kernel, jw, rot, aux["point_jacobians"])
    return _chain_features(sm, jx, sol, tol)


def design_rhs(
    sm: SuspensionModel, tangent: np.ndarray, phi_q: np.ndarray, aux: dict, tol: ToleranceSpec
) -> np.ndarray:
    """``[R_b; Phi_b]`` (..., n_active + m, n_components), the right-hand sides of eq. 15, from
    one assembly or a batch of them (real or complex: the second-order sensitivities of
    :mod:`macpherson.sensitivity.second_order` differentiate them by the complex step)."""
    return _design_rhs(sm, tangent, phi_q, aux, tol)
