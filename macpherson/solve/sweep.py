"""Wheel-travel sweep: continuation of the static equilibrium over a list of positions.

The sweep starts at the design position (travel 0), then marches outwards in both directions.
Each position is started from a tangent predictor: the derivative of the solution with respect
to the imposed travel, one back-substitution on the previous position's factorized Newton
matrix. That same derivative gives the wheel rate exactly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from macpherson.characteristics.features import (
    feature_context,
    features_batch,
    geometric_values,
)
from macpherson.characteristics.registry import CHARACTERISTICS
from macpherson.characteristics.screw import knuckle_twist, screw_arrays
from macpherson.characteristics.steer_axis import instantaneous_values
from macpherson.exceptions import AssemblyError
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.solve.assembly import assemble, gather, placements
from macpherson.solve.equilibrium import (
    Equilibrium,
    kkt_solve,
    solve_equilibrium,
    wheel_centre_height,
)
from macpherson.solve.newton import (
    NewtonOptions,
    active_kernel,
    det_signs,
    is_singular,
    kkt_matrix,
    newton,
)
from reliability.results import freeze_fields

__all__ = ["SweepResult", "json_number", "position_values", "sweep", "travel_grid"]

Visitor = Callable[[int, Equilibrium, np.ndarray, SuspensionData], None]


@dataclass(frozen=True)
class SweepResult:
    """Equilibria and characteristics over the travel.

    Attributes:
        travel: Wheel travel [m] (n,), in the order requested.
        mode: ``"compliant"`` or ``"kinematic"``.
        q: Configurations (n, nq); lam: multipliers (n, m).
        values: Characteristic name -> (n,) array, SI units (:data:`CHARACTERISTICS`).
        design: Characteristic name -> value at travel 0 (design position).
        iterations: Newton iterations per position (n,).
        residual: Residual max-norm per position (n,).
        features: Feature vectors (n, 18) (see :mod:`macpherson.characteristics.features`).
        warnings: Positions no real suspension reaches (first bad position and value per
            quantity, :func:`macpherson.solve.physical_checks.check_sweep`); empty when all is well.
    """

    travel: np.ndarray
    mode: str
    q: np.ndarray
    lam: np.ndarray
    values: dict[str, np.ndarray]
    design: dict[str, float]
    iterations: np.ndarray
    residual: np.ndarray
    features: np.ndarray = field(repr=False)
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    def relative(self, name: str) -> np.ndarray:
        """Characteristic minus its value at the design position (SI)."""
        return self.values[name] - self.design[name]

    def to_dict(self) -> dict:
        """Engineering-unit dictionary (the ``--json`` layout, see docs/cli.md)."""
        out: dict = {"mode": self.mode, "travel_mm": (self.travel * 1e3).tolist(), "design": {}}
        out["warnings"] = list(self.warnings)
        for name, ch in CHARACTERISTICS.items():
            if name not in self.values:
                continue
            key = ch.key
            out[key] = [json_number(v * ch.factor) for v in self.values[name]]
            if name in self.design:
                out["design"][key] = json_number(self.design[name] * ch.factor)
        return out


def json_number(v: float) -> float | None:
    """JSON has no NaN: undefined values (e.g. an instant centre at infinity) are null."""
    return float(v) if np.isfinite(v) else None


#: Most positions a ``FROM:TO:STEP`` grid may have (a sweep of this many: about a minute).
MAX_POSITIONS = 100_000


def travel_grid(spec: str) -> np.ndarray:
    """Parse ``FROM:TO:STEP`` in mm (inclusive of TO when on the grid) into metres.

    Raises:
        ValueError: not ``FROM:TO:STEP``, ``FROM > TO``, ``STEP <= 0``, or more than
            :data:`MAX_POSITIONS` positions.
    """
    parts = spec.split(":")
    if len(parts) != 3:
        raise ValueError(f"travel '{spec}' is not FROM:TO:STEP in mm")
    try:
        lo, hi, step = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"travel '{spec}' is not FROM:TO:STEP in mm") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and np.isfinite(step)) or step <= 0 or hi < lo:
        raise ValueError(f"travel '{spec}' needs FROM <= TO and STEP > 0 (mm)")
    count = np.floor((hi - lo) / step + 1e-9) + 1  # may be inf for a tiny step
    if not count <= MAX_POSITIONS:
        shown = f"{count:.0f}" if count < 1e12 else f"{count:.3g}"
        raise ValueError(
            f"travel '{spec}' gives {shown} positions, more than the {MAX_POSITIONS} "
            "allowed: use a larger STEP"
        )
    n = int(count)
    return (lo + step * np.arange(n)) * 1e-3


def _derivative(sm: SuspensionModel, sd: SuspensionData) -> np.ndarray:
    """Derivative of the solution (free coordinates, then multipliers) with respect to the
    imposed travel, from the Newton matrix factorized last in ``sd``."""
    rhs = np.zeros(sm.n_active + sm.n_constraints)
    rhs[-1] = 1.0  # d(Phi_drive)/d(travel) = -1  ->  KKT d = -(-e)
    return kkt_solve(sd, rhs)


#: Below this many positions a sweep is solved position by position.
BATCH_MIN = 12
#: Spacing [m] of the anchor positions solved one by one before the rest are solved at once.
ANCHOR_SPACING = 0.03


def _newton_batch(sm, sd, travel, idx, q, lam, z0, options, rates, e, design=None):
    """Newton on the positions ``travel[idx]`` at once from ``q, lam`` (len(idx), nq),
    (len(idx), m): the :class:`~macpherson.solve.newton.NewtonResult`, the derivatives of
    the solutions with respect to the travel (len(idx), n_active + m) and the WORLD
    Jacobians of the last iterates over every column (len(idx), 6, nv). With ``design``
    (a start ``(q, lam)``), the design position (travel 0) is solved in the same batch as
    row 0 of the three (len(idx) + 1 rows)."""
    tr = travel[idx]
    if design is not None:
        q = np.concatenate([design[0][None], q])
        lam = np.concatenate([design[1][None], lam])
        tr = np.concatenate([[0.0], tr])
    sol = newton(sm, sd.data, q, lam, z0 + tr, tr, options=options, rates=rates)
    dsol = sol.factors.solve(np.broadcast_to(e, (tr.size, e.size)))
    jw = np.zeros((tr.size, 6, sm.nv))
    jw[:, :, sm.active] = sol.jw  # the Newton's Jacobians are over the active columns
    return sol, dsol, jw


def _solve_batch(sm, sd, travel, idx, starts, z0, options, rates, e, design=None):
    """Newton on the positions ``travel[idx]`` at once from ``starts``: ``(index,
    equilibrium, (dsol_dtravel, world_jacobian, sign of det KKT))`` per position, in the
    order of ``idx``. With ``design`` (see :func:`_newton_batch`): that list and the
    design's ``NewtonResult`` restricted to its row (a batch of one)."""
    sol, dsol, jw = _newton_batch(
        sm,
        sd,
        travel,
        idx,
        np.array([st[0] for st in starts]),
        np.array([st[1] for st in starts]),
        z0,
        options,
        rates,
        e,
        design,
    )
    head = 0 if design is None else 1
    out = []
    for b, i in enumerate(idx, start=head):
        eq = Equilibrium(
            sol.q[b],
            sol.lam[b],
            float(travel[i]),
            True,
            int(sol.iterations[b]),
            float(sol.residual[b]),
            None,
        )
        out.append((i, eq, (dsol[b], jw[b], sol.det_sign[b])))
    if design is None:
        return out
    row0 = replace(
        sol,
        q=sol.q[:1],
        lam=sol.lam[:1],
        iterations=sol.iterations[:1],
        residual=sol.residual[:1],
        factors=sol.factors[0],
        det_sign=sol.det_sign[:1],
        jw=sol.jw[:1],
        rot=sol.rot[:1],
        tr=sol.tr[:1],
    )
    return out, row0


def _predict(
    sm: SuspensionModel, eq: Equilibrium, d: np.ndarray, dtravel: float
) -> tuple[np.ndarray, np.ndarray]:
    """Tangent predictor: q and lam at ``travel + dtravel``."""
    na = sm.n_active
    dv = np.zeros(sm.nv)
    dv[sm.active] = d[:na] * dtravel
    return pin.integrate(sm.model, eq.q, dv), eq.lam + d[na:] * dtravel


def _hermite(sm: SuspensionModel, lo, hi):
    """Cubic Hermite interpolation of the solution between two solved positions ``lo`` and
    ``hi`` (each ``(equilibrium, dsol_dtravel)``), in the tangent space at ``lo``: the
    predictor of every position between them (fourth-order accurate in the spacing, where
    the tangent predictor from the nearest one is second-order). Returns ``predict(s)``:
    travel (k,) [m] -> q (k, nq), lam (k, m)."""
    (ea, da), (eb, db) = lo, hi
    h = eb.travel - ea.travel
    na, a = sm.n_active, sm.active
    if h == 0.0:
        eb, db, h = ea, np.zeros_like(da), 1.0  # one position: its own solution
    delta = pin.difference(sm.model, ea.q, eb.q)
    dvb = np.zeros(sm.nv)
    dvb[a] = db[:na]
    # hi's travel derivative carried into lo's tangent space
    dvb = pin.dDifference(sm.model, ea.q, eb.q, pin.ArgumentPosition.ARG1) @ dvb
    dva = np.zeros(sm.nv)
    dva[a] = da[:na]

    def predict(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = ((np.atleast_1d(np.asarray(s, float)) - ea.travel) / h)[:, None]
        h00, h10 = (1.0 + 2.0 * t) * (1.0 - t) ** 2, t * (1.0 - t) ** 2
        h01, h11 = t * t * (3.0 - 2.0 * t), t * t * (t - 1.0)
        v = (h10 * h) * dva + h01 * delta + (h11 * h) * dvb
        lam = h00 * ea.lam + (h10 * h) * da[na:] + h01 * eb.lam + (h11 * h) * db[na:]
        return np.array([pin.integrate(sm.model, ea.q, vi) for vi in v]), lam

    return predict


def position_values(
    sm: SuspensionModel,
    sd: SuspensionData,
    q: np.ndarray,
    lam: np.ndarray,
    dsol: np.ndarray,
    jw: np.ndarray,
    *,
    vehicle=None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    loads: np.ndarray | None = None,
    overrides: dict | None = None,
    kinematics: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[dict[str, np.ndarray], np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Every characteristic (n,) of n solved positions, SI (what a sweep reports).

    Args:
        sm, sd: Model and workspace.
        q, lam: Converged configurations (n, nq) and multipliers (n, m).
        dsol: Derivatives of the solution (free coordinates, multipliers) with respect to
            the imposed travel (n, n_active + m) (KKT solve with ``e``, last row).
        jw: WORLD Jacobians (n, 6, nv) at the positions.
        vehicle: Vehicle parameters of the instant-screw characteristics.
        rates, loads, overrides: Bushing rates, external wheel loads and element inputs of
            the equilibria (see :func:`~macpherson.solve.assembly.assemble`).
        kinematics: The used joints' placements ``(rot, tr)`` at ``q`` when already computed
            (default: forward kinematics here).

    Returns:
        The values, the feature vectors (n, 18) and the used joints' placements ``(rot, tr)``.
    """
    n = q.shape[0]
    if kinematics is None:
        rot, tr = placements(sm.kernel, sm.model, sd.data, q)
    else:
        rot, tr = kinematics
    x = features_batch(sm.kernel, rot, tr)
    ctx = feature_context(sm, sd)
    dv = np.zeros((n, sm.nv))
    dv[:, sm.active] = dsol[:, : sm.n_active]
    twists = knuckle_twist(sm, jw, dv)
    rate = -dsol[:, -1]
    values = geometric_values(x, ctx)
    values["wheel_load"] = -lam[:, -1]
    values["wheel_rate"] = rate
    values.update(screw_arrays(sm, x, twists, rate, vehicle))
    if sm.steer_mode == "instantaneous":
        values.update(
            instantaneous_values(
                sm, sd, q, lam, x, ctx, rates=rates, loads=loads, overrides=overrides
            )
        )
    return values, x, (rot, tr)


#: An anchor solved from the design's tangent predictor is kept when the solution lies
#: within this fraction of the predicted motion from the predictor (else: marching).
ANCHOR_PREDICTOR_TRUST = 0.5


def _start_tangent(sm, sd, q0, z0, options, rates):
    """The design Newton's first evaluation, at its start ``q0`` (multipliers zero): its
    Newton iterate and the travel derivative from its matrix, ``(q1, lam1, d)``, the base
    of the anchors' tangent predictor when they are solved in one batch with the design
    (their predictors are then as good as from the design's solution: the same Newton
    iterations on the bundled corners, the error being the travel's curvature). None when
    that evaluation is not finite or its matrix singular (the design then solved alone
    says why)."""
    na, nc = sm.n_active, sm.n_constraints
    kern = active_kernel(sm)
    jw, rot, tr = gather(kern, sm.model, sd.data, q0[None])
    asm = assemble(kern, jw[0], rot[0], tr[0], np.zeros(nc), z0, rates=rates)
    r = np.concatenate([asm.residual, asm.phi])
    if not np.all(np.isfinite(r)):
        return None
    kkt = kkt_matrix(sm, asm.tangent[None], asm.phi_q[None])[0]
    if options.check_singular and is_singular(kkt):
        return None
    lu, piv, info = lapack.dgetrf(kkt)
    if info != 0:
        return None
    rhs = np.zeros((na + nc, 2))
    rhs[:, 0], rhs[-1, 1] = -r, 1.0
    x = lapack.dgetrs(lu, piv, rhs)[0]
    dv = np.zeros(sm.nv)
    nrm = np.sqrt(np.sum(x[:na, 0] ** 2))
    dv[sm.active] = x[:na, 0] * min(1.0, options.max_step / max(nrm, 1e-300))
    return pin.integrate(sm.model, q0, dv), x[na:, 0], x[:, 1]


def _anchors_at_once(sm, sd, travel, members, eq0, d0, z0, options, rates, e, design=None):
    """Every anchor ``members`` ((branch, index) pairs) in one batch from the tangent
    predictor at ``eq0`` (the design's solution, or with ``design`` (the design's start
    ``(q, lam)``, solved in the same batch) its first Newton iterate: :func:`_start_tangent`)
    with the derivative ``d0``: :func:`_solve_batch`'s output, or None when the batch fails
    or a solution lies farther from its predictor than :data:`ANCHOR_PREDICTOR_TRUST` times
    the predicted motion (a jump to another branch of the mechanism)."""
    idx = np.array([i for _, i in members])
    starts = [_predict(sm, eq0, d0, float(travel[i])) for i in idx]
    try:
        found = _solve_batch(sm, sd, travel, idx, starts, z0, options, rates, e, design)
    except AssemblyError:
        return None
    batch = found if design is None else found[0]
    moved = np.abs(d0[: sm.n_active])
    for (i, eq, _), (q_pred, _) in zip(batch, starts, strict=True):
        err = pin.difference(sm.model, q_pred, eq.q)[sm.active]
        bound = ANCHOR_PREDICTOR_TRUST * np.max(moved) * abs(travel[i]) + 1e-9
        if np.max(np.abs(err)) > bound:
            return None
    return found


def _march_anchors(sm, sd, travel, lists, eq0, d0, z0, options, rates, e, record, known):
    """The anchors of each branch ``lists`` solved outwards in turn (both branches in one
    batch per step), each from the Hermite extrapolation of its branch's last two (the
    first from the design's tangent), retried from the tangent predictor on failure."""
    state: list[list] = [[(eq0, d0)], [(eq0, d0)]]  # each branch's anchors so far
    for k in range(max(len(x) for x in lists)):
        members = [(b, x[k]) for b, x in enumerate(lists) if k < len(x)]
        tangent, starts = [], []
        for b, i in members:
            last = state[b][-1]
            tangent.append(_predict(sm, last[0], last[1], travel[i] - last[0].travel))
            # Hermite extrapolation from the branch's last two anchors
            if len(state[b]) > 1:
                qh, lh = _hermite(sm, state[b][-2], last)(travel[i])
                starts.append((qh[0], lh[0]))
            else:
                starts.append(tangent[-1])
        idx = np.array([i for _, i in members])
        try:
            batch = _solve_batch(sm, sd, travel, idx, starts, z0, options, rates, e)
        except AssemblyError:  # far out, the extrapolation can mislead: tangent only
            batch = _solve_batch(sm, sd, travel, idx, tangent, z0, options, rates, e)
        for (b, _), (i, eq, d) in zip(members, batch, strict=True):
            record(int(i), eq, *d)
            state[b].append((eq, d[0]))
            known.append((eq, d[0]))


def sweep(
    sm: SuspensionModel,
    travel: Sequence[float] | np.ndarray,
    *,
    data: SuspensionData | None = None,
    visitor: Visitor | None = None,
    q_start: np.ndarray | None = None,
    vehicle=None,
    checks: bool = True,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    options: NewtonOptions | None = None,
    keep_kinematics: bool = False,
) -> SweepResult:
    """Solve the equilibrium at every travel position and evaluate the characteristics.

    Args:
        sm: Suspension model.
        travel: Wheel-centre travel positions [m] (any order; solved from 0 outwards).
        data: Workspace to reuse (default: a new one).
        visitor: Called as ``visitor(index, equilibrium, dsol_dtravel, data)`` at each
            converged position, while ``data`` holds the Newton matrix factorized at the
            solution's last iterate.
        vehicle: :class:`~macpherson.description.vehicle.Vehicle` parameters: adds
            anti-dive/lift/squat and ride rate to the instant-screw geometry (always computed).
        q_start: Configuration to start from (default ``sm.q0``). Its parameter-joint
            coordinates are held: they are the values of the kinematic design variables (a
            perturbed design). Travel stays measured from the *nominal* design wheel-centre
            height.
        checks: Check the solved positions for what no real suspension does
            (:func:`macpherson.solve.physical_checks.check_sweep`: ``warnings``); a design
            position that is already impossible raises ``ModelError``.
        rates: Bushing rates ``(kt, kr)`` (n_bushings, 3) of a perturbed design.
        options: Newton's tolerances and rules (:class:`~macpherson.solve.newton.NewtonOptions`).
        keep_kinematics: Gather the WORLD Jacobians with the placements at the solutions
            (one pass, instead of forward kinematics only) and keep them in
            ``data.kinematics`` (:class:`~macpherson.model.model.SuspensionData`), for the
            design sensitivities that follow at the same configurations.

    Raises:
        AssemblyError: a position cannot be reached (names the position).
        ModelError: with ``checks``, the design position itself is impossible (a spring at or
            below its solid length, a joint outside its limit).
    """
    travel = np.asarray(travel, float)
    if travel.ndim != 1 or travel.size == 0 or not np.all(np.isfinite(travel)):
        raise AssemblyError(
            f"travel must be a non-empty 1-D array of finite values, got {travel!r}"
        )
    sd = sm.create_data() if data is None else data
    z0 = wheel_centre_height(sm, sd, sm.q0)
    n = travel.size
    na, nc = sm.n_active, sm.n_constraints
    q_out = np.zeros((n, sm.model.nq))
    lam_out = np.zeros((n, nc))
    d_out = np.zeros((n, na + nc))
    jw_out = np.zeros((n, 6, sm.nv))
    sign_out = np.zeros(n)  # sign of det KKT, from the Newton's last factorization
    iters = np.zeros(n, dtype=int)
    res = np.zeros(n)

    def record(i: int, eq: Equilibrium, d: np.ndarray, jw: np.ndarray, sign: float) -> None:
        # jw: the Jacobians of the last Newton iterate (within the final step of eq.q)
        q_out[i], lam_out[i], d_out[i], jw_out[i] = eq.q, eq.lam, d, jw
        iters[i], res[i], sign_out[i] = eq.iterations, eq.residual_norm, sign
        if visitor is not None:
            visitor(i, eq, d, sd)

    opt = NewtonOptions() if options is None else options
    q0 = sm.q0 if q_start is None else np.asarray(q_start, float)
    opt_c = replace(opt, check_singular=False)
    order = np.argsort(travel)
    branches = (order[travel[order] >= 0.0], order[travel[order] < 0.0][::-1])
    e = np.zeros(na + nc)
    e[-1] = 1.0  # d(Phi_drive)/d(travel) = -1  ->  KKT d = -(-e)
    one_by_one = n < BATCH_MIN or visitor is not None
    lists: list[list[int]] = []
    if not one_by_one:
        # anchors every ANCHOR_SPACING along both branches
        for branch in branches:
            kept, s_prev = [], 0.0
            for i in branch:
                if abs(travel[i] - s_prev) >= ANCHOR_SPACING or i == branch[-1]:
                    kept.append(int(i))
                    s_prev = float(travel[i])
            lists.append(kept)
    members = [(b, i) for b, x in enumerate(lists) for i in x]
    # the design position and every anchor in one batch (the Newton's fixed cost of a small
    # batch is paid once, not once for the design and once for the anchors), the anchors
    # from the tangent predictor at the design Newton's first iterate; a failure, or a
    # solution that strays from its predictor (another branch), falls back to the design
    # alone and the marching below
    together = None
    if members:
        start = _start_tangent(sm, sd, q0, z0, opt, rates)
        if start is not None:
            q1, lam1, d1 = start
            base = Equilibrium(q1, lam1, 0.0, True, 0, np.inf, None)
            together = _anchors_at_once(
                sm, sd, travel, members, base, d1, z0, opt_c, rates, e, (q0, np.zeros(nc))
            )
    if together is None:
        sol0 = newton(
            sm,
            sd.data,
            q0[None],
            np.zeros((1, nc)),
            np.array([z0]),
            np.zeros(1),
            options=opt,
            rates=rates,
        )
        batch = None
    else:
        batch, sol0 = together
    sd.lu, sd.piv = sol0.factors.lu[0], sol0.factors.piv[0]
    sign0 = float(sol0.det_sign[0])
    eq0 = Equilibrium(
        sol0.q[0], sol0.lam[0], 0.0, True, int(sol0.iterations[0]), float(sol0.residual[0]), None
    )
    d0 = _derivative(sm, sd)
    pin.computeJointJacobians(sm.model, sd.data, eq0.q)
    jw0 = np.reshape(sd.data.J, (6, sm.nv)).copy()

    if one_by_one:
        # one by one: the visitor sees each position's factorization in ``sd``
        for branch in branches:
            eq, d, s_prev = eq0, d0, 0.0
            for i in branch:
                s = float(travel[i])
                q_pred, lam_pred = _predict(sm, eq, d, s - s_prev)
                eq = solve_equilibrium(
                    sm, sd, s, q=q_pred, lam=lam_pred, z_design=z0, rates=rates, options=opt_c
                )
                d = _derivative(sm, sd)
                sign = float(det_signs([sd.lu], [sd.piv])[0])
                record(int(i), eq, d, np.reshape(sd.data.J, (6, sm.nv)), sign)
                s_prev = s
    else:
        # the anchors (solved with the design above, or marching outwards), then every
        # other position at once from the Hermite predictor between the two around it
        known = [(eq0, d0)]
        solved = np.zeros(n, dtype=bool)
        if batch is not None:
            for i, eq, d in batch:
                record(int(i), eq, *d)
                known.append((eq, d[0]))
                solved[i] = True
        else:
            _march_anchors(sm, sd, travel, lists, eq0, d0, z0, opt_c, rates, e, record, known)
            solved[[i for x in lists for i in x]] = True
        rest = np.flatnonzero(~solved)
        if rest.size:
            # every other position lies between two solved ones of its branch (the design
            # and each branch's last position are solved): Hermite predictor between them
            known.sort(key=lambda k: k[0].travel)
            svals = np.array([eq.travel for eq, _ in known])
            cell = np.clip(np.searchsorted(svals, travel[rest]), 1, len(known) - 1)
            q_st, lam_st = np.empty((rest.size, sm.model.nq)), np.empty((rest.size, nc))
            for c in np.unique(cell):
                sel = np.flatnonzero(cell == c)
                q_st[sel], lam_st[sel] = _hermite(sm, known[c - 1], known[c])(travel[rest[sel]])
            sol, dsol, jw = _newton_batch(sm, sd, travel, rest, q_st, lam_st, z0, opt_c, rates, e)
            q_out[rest], lam_out[rest], d_out[rest], jw_out[rest] = sol.q, sol.lam, dsol, jw
            iters[rest], res[rest], sign_out[rest] = sol.iterations, sol.residual, sol.det_sign

    # characteristics of all positions at once, the design position's first (row 0), at
    # the converged configurations
    q_all = np.concatenate([eq0.q[None], q_out])
    kin = None
    if keep_kinematics:  # one kinematics pass for the characteristics and what follows
        jw_f, rot_f, tr_f = gather(sm.kernel, sm.model, sd.data, q_all)
        sd.keep_kinematics(q_out, jw_f[1:], rot_f[1:], tr_f[1:])
        kin = (rot_f, tr_f)
    values_all, x_all, (rot, tr) = position_values(
        sm,
        sd,
        q_all,
        np.concatenate([eq0.lam[None], lam_out]),
        np.concatenate([d0[None], d_out]),
        np.concatenate([jw0[None], jw_out]),
        vehicle=vehicle,
        rates=rates,
        kinematics=kin,
    )
    design = {k: float(v[0]) for k, v in values_all.items()}
    values = {k: v[1:] for k, v in values_all.items()}
    x_out, rot0, tr0, rot, tr = x_all[1:], rot[:1], tr[:1], rot[1:], tr[1:]
    rate = values["wheel_rate"]
    warnings = ()
    if checks:
        from macpherson.solve.physical_checks import check_sweep

        warnings = check_sweep(
            sm,
            travel,
            q_out,
            lam_out,
            rate,
            design_q=eq0.q,
            design_lam=eq0.lam,
            design_rate=design["wheel_rate"],
            rates=rates,
            data=sd,
            kkt_signs=(sign0, sign_out),
            kinematics=(rot, tr),
            design_kinematics=(rot0, tr0),
        )
        from macpherson.description.hardpoint_binding import label_warnings

        warnings = tuple(warnings) + label_warnings(sm.spec)
    return SweepResult(travel, sm.mode, q_out, lam_out, values, design, iters, res, x_out, warnings)
