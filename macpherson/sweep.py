"""Wheel-travel sweep: continuation of the static equilibrium over a list of positions.

The sweep starts at the design position (travel 0), then marches outwards in both directions.
Each position is started from a tangent predictor: the derivative of the solution with respect
to the imposed travel, one back-substitution on the previous position's factorized Newton
matrix. That same derivative gives the wheel rate exactly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from reliability.results import freeze_fields

from .characteristics import (
    CHARACTERISTICS,
    feature_context,
    features,
    geometric_values,
)
from .equilibrium import Equilibrium, kkt_solve, solve_equilibrium, wheel_centre_height
from .events import knuckle_twist, screw_arrays
from .exceptions import AssemblyError, ConvergenceError, SingularConfigurationError
from .model import SuspensionData, SuspensionModel

__all__ = ["SweepResult", "sweep", "travel_grid"]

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
        features: Feature vectors (n, 18) (see :mod:`macpherson.characteristics`).
        warnings: Positions no real suspension reaches (first bad position and value per
            quantity, :func:`macpherson.physical_checks.check_sweep`); empty when all is well.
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
            out[key] = [_json_number(v * ch.factor) for v in self.values[name]]
            if name in self.design:
                out["design"][key] = _json_number(self.design[name] * ch.factor)
        return out


def _json_number(v: float) -> float | None:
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
ANCHOR_SPACING = 0.02


def _newton_batch(
    sm: SuspensionModel,
    sd: SuspensionData,
    travel: np.ndarray,
    starts,
    z0: float,
    index: np.ndarray,
    *,
    tol_force: float = 1e-7,
    tol_position: float = 1e-11,
    tol_step: float = 1e-13,
    max_iter: int = 30,
    max_step: float = 0.05,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
):
    """Newton on many positions at once: one batched assembly
    (:func:`~macpherson.kinetics.evaluate_batch`) and one batched LU solve per iteration,
    with the convergence tests and step-size acceptance of
    :func:`~macpherson.equilibrium.solve_equilibrium` applied per position.

    Args:
        rates: Optional per-position bushing rates, (n, nb, 3) each (perturbed designs).

    Yields ``(index, equilibrium, dsol_dtravel, world_jacobian)`` per position.
    """
    from .kinetics import evaluate_batch

    model, kern = sm.model, sm.kernel
    a = sm.active
    na, m = a.size, sm.n_constraints
    nb = travel.size
    q = np.array([s[0] for s in starts])
    lam = np.array([s[1] for s in starts])
    target = z0 + travel
    done = np.zeros(nb, dtype=bool)
    iters = np.zeros(nb, dtype=int)
    resn = np.zeros(nb)
    prev = np.full(nb, np.inf)
    jw_all = np.zeros((nb, 6, model.nv))
    kkt_last = np.zeros((nb, na + m, na + m))
    nu = len(kern.used)
    for it in range(max_iter + 1):
        todo = np.flatnonzero(~done)
        if todo.size == 0:
            break
        jw = np.empty((todo.size, 6, model.nv))
        rot = np.empty((todo.size, nu, 3, 3))
        tr = np.empty((todo.size, nu, 3))
        for j, b in enumerate(todo):
            pin.computeJointJacobians(model, sd.data, q[b])
            jw[j] = sd.data.J
            rot[j], tr[j] = kern.placements(sd.data)
        sub_rates = None if rates is None else (rates[0][todo], rates[1][todo])
        res, phi, phi_q, k, _ = evaluate_batch(
            kern, jw, rot, tr, lam[todo], target[todo], rates=sub_rates
        )
        r = np.concatenate([res[:, a], phi], axis=1)
        if not np.all(np.isfinite(r)):
            bad = todo[np.flatnonzero(~np.all(np.isfinite(r), axis=1))[0]]
            raise ConvergenceError(
                "residual is not finite", travel=float(travel[bad]), iterations=it
            )
        rf = np.max(np.abs(r[:, :na]), axis=1)
        rp = np.max(np.abs(phi), axis=1)
        kkt = np.zeros((todo.size, na + m, na + m))
        kkt[:, :na, :na] = k[:, a][:, :, a]
        kkt[:, :na, na:] = np.swapaxes(phi_q[:, :, a], 1, 2)
        kkt[:, na:, :na] = phi_q[:, :, a]
        jw_all[todo] = jw
        kkt_last[todo] = kkt
        resn[todo] = np.maximum(rf, rp)
        iters[todo] = it
        conv = (rf <= tol_force) & (rp <= tol_position)
        done[todo[conv]] = True
        live = ~conv
        if not np.any(live) or it == max_iter:
            break
        try:
            step = -np.linalg.solve(kkt[live], r[live][:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            raise SingularConfigurationError(
                "the equilibrium matrix is singular (a motion is unrestrained, a constraint is "
                "redundant, or the mechanism is at a dead point)",
                travel=float(travel[todo[live][0]]),
                iterations=it,
            ) from None
        dv = step[:, :na]
        size = np.max(np.abs(dv), axis=1)
        nrm = np.linalg.norm(dv, axis=1)
        scale = np.where(nrm <= max_step, 1.0, max_step / np.maximum(nrm, 1e-300))
        for j, b in enumerate(todo[live]):
            if it > 0 and rp[live][j] <= 10.0 * tol_position and size[j] <= tol_step:
                done[b] = True  # roundoff-limited (stiff elements)
                continue
            full = np.zeros(model.nv)
            full[a] = scale[j] * dv[j]
            q[b] = pin.integrate(model, q[b], full)
            lam[b] = lam[b] + scale[j] * step[j, na:]
            if scale[j] == 1.0 and it > 0 and size[j] ** 2 <= 0.1 * tol_position * prev[b]:
                done[b] = True  # accepted on step size, as in solve_equilibrium
                iters[b] = it + 1
            prev[b] = size[j]
    if not np.all(done):
        b = int(np.flatnonzero(~done)[0])
        raise ConvergenceError(
            "Newton did not converge (the travel may be out of the mechanism's reach)",
            travel=float(travel[b]),
            residual=float(resn[b]),
            iterations=max_iter,
        )
    rhs = np.zeros((nb, na + m, 1))
    rhs[:, -1, 0] = 1.0
    d = np.linalg.solve(kkt_last, rhs)[:, :, 0]
    for b in range(nb):
        eq = Equilibrium(q[b], lam[b], float(travel[b]), True, int(iters[b]), float(resn[b]), None)
        yield index[b], eq, d[b], jw_all[b]


def _predict(
    sm: SuspensionModel, eq: Equilibrium, d: np.ndarray, dtravel: float
) -> tuple[np.ndarray, np.ndarray]:
    """Tangent predictor: q and lam at ``travel + dtravel``."""
    na = sm.n_active
    dv = np.zeros(sm.nv)
    dv[sm.active] = d[:na] * dtravel
    return pin.integrate(sm.model, eq.q, dv), eq.lam + d[na:] * dtravel


def sweep(
    sm: SuspensionModel,
    travel: Sequence[float] | np.ndarray,
    *,
    data: SuspensionData | None = None,
    visitor: Visitor | None = None,
    q_start: np.ndarray | None = None,
    vehicle=None,
    checks: bool = True,
    **newton,
) -> SweepResult:
    """Solve the equilibrium at every travel position and evaluate the characteristics.

    Args:
        sm: Suspension model.
        travel: Wheel-centre travel positions [m] (any order; solved from 0 outwards).
        data: Workspace to reuse (default: a new one).
        visitor: Called as ``visitor(index, equilibrium, dsol_dtravel, data)`` at each
            converged position, while ``data`` holds the Newton matrix factorized at the
            solution's last iterate.
        vehicle: :class:`~macpherson.events.Vehicle` parameters: adds anti-dive/lift/squat
            and ride rate to the instant-screw geometry (which is always computed).
        q_start: Configuration to start from (default ``sm.q0``). Its parameter-joint
            coordinates are held: they are the values of the kinematic design variables (a
            perturbed design). Travel stays measured from the *nominal* design wheel-centre
            height.
        checks: Check the solved positions for what no real suspension does
            (:func:`macpherson.physical_checks.check_sweep`: ``warnings``); a design
            position that is already impossible raises ``ModelError``.
        **newton: Options of :func:`~macpherson.equilibrium.solve_equilibrium` (including
            ``rates``, bushing rates of a perturbed design).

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
    ctx = feature_context(sm, sd)
    z0 = wheel_centre_height(sm, sd, sm.q0)
    n = travel.size
    q_out = np.zeros((n, sm.model.nq))
    lam_out = np.zeros((n, sm.n_constraints))
    x_out = np.zeros((n, 18))
    load = np.zeros(n)
    rate = np.zeros(n)
    iters = np.zeros(n, dtype=int)
    res = np.zeros(n)

    twists = np.zeros((n, 6))

    def record(i: int, eq: Equilibrium, d: np.ndarray, jw: np.ndarray | None = None) -> None:
        q_out[i], lam_out[i] = eq.q, eq.lam
        x_out[i] = features(sm, sd, eq.q)
        # the Jacobians of the last Newton iterate (within the final step of eq.q)
        dv = np.zeros(sm.nv)
        dv[sm.active] = d[: sm.n_active]
        twists[i] = knuckle_twist(sm, sd.data.J if jw is None else jw, dv)
        load[i] = eq.wheel_load
        rate[i] = -d[-1]
        iters[i], res[i] = eq.iterations, eq.residual_norm
        if visitor is not None:
            visitor(i, eq, d, sd)

    eq0 = solve_equilibrium(sm, sd, 0.0, q=q_start, z_design=z0, **newton)
    d0 = _derivative(sm, sd)
    x0 = features(sm, sd, eq0.q)
    design = {k: float(v) for k, v in geometric_values(x0, ctx).items()}
    design["wheel_load"] = eq0.wheel_load
    design["wheel_rate"] = float(-d0[-1])
    dv0 = np.zeros(sm.nv)
    dv0[sm.active] = d0[: sm.n_active]
    pin.computeJointJacobians(sm.model, sd.data, eq0.q)
    geo0 = screw_arrays(sm, x0, knuckle_twist(sm, sd.data.J, dv0), [design["wheel_rate"]], vehicle)
    design.update({k: float(v[0]) for k, v in geo0.items()})

    order = np.argsort(travel)
    # the batched Newton leaves no per-position factorization in ``sd``: a visitor or other
    # solver options take the one-by-one path
    batched = (
        n >= BATCH_MIN
        and visitor is None
        and set(newton)
        <= {"tol_force", "tol_position", "tol_step", "max_iter", "max_step", "rates"}
    )
    anchors: dict[int, tuple[Equilibrium, np.ndarray]] = {}
    for branch in (order[travel[order] >= 0.0], order[travel[order] < 0.0][::-1]):
        eq, d, s_prev = eq0, d0, 0.0
        for i in branch:
            s = float(travel[i])
            if batched and abs(s - s_prev) < ANCHOR_SPACING and i != branch[-1]:
                continue  # solved below, in the batch, from this anchor's predictor
            q_pred, lam_pred = _predict(sm, eq, d, s - s_prev)
            eq = solve_equilibrium(
                sm,
                sd,
                s,
                q=q_pred,
                lam=lam_pred,
                z_design=z0,
                check_singular=False,
                **newton,
            )
            d = _derivative(sm, sd)
            record(i, eq, d)
            anchors[int(i)] = (eq, d)
            s_prev = s
    if batched:
        rest = np.array([i for i in range(n) if i not in anchors], dtype=int)
        if rest.size:
            known = [(0.0, eq0, d0)] + [(float(travel[i]), e, dd) for i, (e, dd) in anchors.items()]
            svals = np.array([k[0] for k in known])
            starts = []
            for i in rest:
                _, e, dd = known[int(np.argmin(np.abs(svals - travel[i])))]
                starts.append(_predict(sm, e, dd, float(travel[i]) - e.travel))
            opts = {k: v for k, v in newton.items() if k != "rates"}
            if newton.get("rates") is not None:  # one perturbed design: the same rates
                kt, kr = newton["rates"]
                opts["rates"] = (
                    np.broadcast_to(kt, (rest.size,) + np.shape(kt)),
                    np.broadcast_to(kr, (rest.size,) + np.shape(kr)),
                )
            for i, eq, d, jw in _newton_batch(sm, sd, travel[rest], starts, z0, rest, **opts):
                record(int(i), eq, d, jw)

    values = geometric_values(x_out, ctx)
    values["wheel_load"] = load
    values["wheel_rate"] = rate
    values.update(screw_arrays(sm, x_out, twists, rate, vehicle))
    warnings = ()
    if checks:
        from .physical_checks import check_sweep

        warnings = check_sweep(
            sm,
            travel,
            q_out,
            lam_out,
            rate,
            design_q=eq0.q,
            design_lam=eq0.lam,
            design_rate=design["wheel_rate"],
            rates=newton.get("rates"),
            data=sd,
        )
    return SweepResult(travel, sm.mode, q_out, lam_out, values, design, iters, res, x_out, warnings)
