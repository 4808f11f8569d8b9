"""One Newton for the static equilibrium, batched: a single configuration is a batch of one.

Unknowns per configuration: the free coordinates ``q`` (steps through ``pin.integrate``) and
the multipliers ``lam`` of the loop closures and of the driving constraint. Each iteration is
one :func:`~macpherson.solve.assembly.gather` and one :func:`~macpherson.solve.assembly.assemble`
over
every configuration still iterating, one KKT assembly (:func:`kkt_matrix`) and one LU
factorization per configuration (:func:`lu_factor`, LAPACK ``dgetrf`` on the small dense
matrix: cheaper than any batched solver at this size), with the convergence tests and
step-acceptance rules applied per configuration (:class:`NewtonOptions`).
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from macpherson.exceptions import ConvergenceError, SingularConfigurationError
from macpherson.solve.assembly import Assembly, assemble, batch_of_one, gather

__all__ = [
    "NewtonOptions",
    "NewtonResult",
    "LUFactors",
    "active_kernel",
    "det_signs",
    "kkt_matrix",
    "lu_factor",
    "is_singular",
    "singular_error",
    "newton",
]


@dataclass(frozen=True)
class NewtonOptions:
    """Convergence and step-acceptance rules of :func:`newton`.

    Attributes:
        tol_force: Tolerance on the free-coordinate force residual [N, N m].
        tol_position: Tolerance on the constraint residual [m].
        tol_step: A Newton step below this [m, rad] is roundoff: the iterate is accepted
            (stiff elements can keep the force residual above ``tol_force``).
        max_iter: Newton iteration limit.
        max_step: Largest allowed norm of one step in the free coordinates [m or rad];
            longer steps are scaled down (damping far from the solution).
        check_singular: Check the first Newton matrix for singularity (an unrestrained
            motion) with :func:`is_singular`; a failed solve is always checked.
        chord: Factorize the Newton matrix once (at the starting point, e.g. a predictor)
            and take chord steps with it, refreshing it only when a step fails to contract
            by ``1 / chord_contraction`` (perturbed designs near a nominal one).
        chord_contraction: With ``chord``, re-evaluate the tangent and refactorize when a
            step is larger than this fraction of the previous one.

    Both iterations accept on step size: when the last step ``d_k`` and the one before
    satisfy ``|d_k|^2 / |d_(k-1)| <= tol_position / 10`` (an upper estimate of the remaining
    error of a contracting iteration), ``q + d_k`` is returned without a further evaluation
    (the factorization returned then belongs to the previous iterate, within ``|d_k|`` of the
    solution).
    """

    tol_force: float = 1e-7
    tol_position: float = 1e-11
    tol_step: float = 1e-13
    max_iter: int = 30
    max_step: float = 0.05
    check_singular: bool = True
    chord: bool = False
    chord_contraction: float = 0.1

    def __post_init__(self) -> None:
        for name in ("tol_force", "tol_position", "tol_step", "max_step", "chord_contraction"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"NewtonOptions: {name} = {v!r} must be a positive number")
        if not isinstance(self.max_iter, (int, np.integer)) or self.max_iter < 1:
            raise ValueError(f"NewtonOptions: max_iter = {self.max_iter!r} must be an integer >= 1")


@dataclass(frozen=True)
class LUFactors:
    """LU factors (LAPACK ``dgetrf``) of B Newton matrices, one per configuration."""

    lu: tuple
    piv: tuple

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve every system: ``rhs`` (B, n) or (B, n, k) -> the same shape."""
        out = np.empty(np.shape(rhs))
        for b, (lu, piv) in enumerate(zip(self.lu, self.piv, strict=True)):
            out[b], _ = lapack.dgetrs(lu, piv, rhs[b])
        return out

    def __getitem__(self, index) -> LUFactors:
        idx = np.atleast_1d(np.arange(len(self.lu))[index])
        return LUFactors(tuple(self.lu[i] for i in idx), tuple(self.piv[i] for i in idx))


def kkt_matrix(sm, tangent: np.ndarray, phi_q: np.ndarray) -> np.ndarray:
    """Newton (KKT) matrices ``[[R_q, Phi_q^T], [Phi_q, 0]]`` over the active coordinates,
    (B, na + m, na + m), from a batch of tangents (B, nv, nv) and constraint Jacobians
    (B, m, nv) (real or complex), of ones already over the active coordinates only
    ((B, na, na) and (B, m, na), from :func:`active_kernel`), or of tangents over the active
    rows only ((B, na, nv), from a kernel with ``with_tangent_rows(active)``)."""
    a = sm.active
    na, m = a.size, sm.n_constraints
    out = np.zeros((tangent.shape[0], na + m, na + m), dtype=tangent.dtype)
    if tangent.shape[-1] == na:  # already over the active coordinates
        out[:, :na, :na] = tangent
        pq = phi_q
    elif tangent.shape[-2] == na:  # the active rows against every column
        out[:, :na, :na] = tangent[:, :, a]
        pq = phi_q[:, :, a]
    else:
        out[:, :na, :na] = tangent[:, a][:, :, a]
        pq = phi_q[:, :, a]
    out[:, :na, na:] = np.swapaxes(pq, 1, 2)
    out[:, na:, :na] = pq
    return out


_ACTIVE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def active_kernel(sm):
    """The model's kernel over its active coordinates only
    (:meth:`~macpherson.solve.assembly.Kernel.restricted`, built once per model): what the Newton
    assembles (the parameter joints of a sensitivity model double the cost of a full one)."""
    k = _ACTIVE.get(sm.kernel)
    if k is None:
        k = _ACTIVE[sm.kernel] = sm.kernel.restricted(sm.active)
    return k


def det_signs(lus: Sequence[np.ndarray], pivs: Sequence[np.ndarray]) -> np.ndarray:
    """Signs of the determinants (B,) of matrices from their LAPACK ``dgetrf`` factors: the
    signs of U's diagonal times the parity of the row interchanges."""
    if not len(lus):
        return np.zeros(0)
    d = np.diagonal(np.array(lus), axis1=1, axis2=2)
    piv = np.array(pivs)
    swaps = np.count_nonzero(piv != np.arange(piv.shape[1]), axis=1)
    return np.prod(np.sign(d), axis=1) * np.where(swaps % 2 == 0, 1.0, -1.0)


def singular_error(travel: float, res: float, it: int) -> SingularConfigurationError:
    """The error of a singular Newton matrix at ``travel`` [m]."""
    return SingularConfigurationError(
        "the equilibrium matrix is singular (a motion is unrestrained, a constraint is "
        "redundant, or the mechanism is at a dead point)",
        travel=travel,
        residual=res,
        iterations=it,
    )


def lu_factor(kkt: np.ndarray, travel=None, residual=None, iterations: int = 0) -> LUFactors:
    """LU factors of B Newton matrices (B, n, n).

    Raises:
        SingularConfigurationError: a matrix is exactly singular (names its travel, from
            ``travel`` (B,) [m] when given).
    """
    lus, pivs = [], []
    for b in range(kkt.shape[0]):
        lu, piv, info = lapack.dgetrf(kkt[b])
        if info != 0:
            raise singular_error(
                float(travel[b]) if travel is not None else float("nan"),
                float(residual[b]) if residual is not None else float("nan"),
                iterations,
            )
        lus.append(lu)
        pivs.append(piv)
    return LUFactors(tuple(lus), tuple(pivs))


def is_singular(kkt: np.ndarray, *, rtol: float = 1e-12, zero: float = 1e-14) -> bool:
    """Whether a KKT matrix is numerically singular, independent of its mixed units.

    A row or column whose entries are all below ``zero`` times the largest entry of the
    matrix (roundoff zero) is an unrestrained motion (or a redundant constraint); otherwise
    the matrix is equilibrated (Ruiz scaling) and its LAPACK reciprocal condition number
    compared with ``rtol``.
    """
    a = np.abs(kkt)
    big = a.max()
    if big == 0.0 or np.any(a.max(axis=0) < zero * big) or np.any(a.max(axis=1) < zero * big):
        return True
    b = kkt.copy()
    for _ in range(8):
        ab = np.abs(b)
        r = 1.0 / np.sqrt(ab.max(axis=1))
        c = 1.0 / np.sqrt(ab.max(axis=0))
        b = r[:, None] * b * c[None, :]
    lu, _, info = lapack.dgetrf(b)
    if info != 0:
        return True
    rcond, _ = lapack.dgecon(lu, np.abs(b).sum(axis=0).max(), norm="1")
    return bool(rcond < rtol)


@dataclass(frozen=True)
class NewtonResult:
    """Converged equilibria of a batch.

    Attributes:
        q: Configurations (B, nq); lam: multipliers (B, m).
        iterations: Newton iterations (B,); residual: max-norm of ``[R_free; Phi]`` at the
            last evaluated iterate (B,).
        factors: LU factors of each configuration's Newton matrix factorized last (at the
            solution's last evaluated iterate, or earlier with chord steps).
        det_sign: Sign of the determinant of each of those matrices (B,) (from ``factors``:
            a change from the design's marks a dead point or a loss of stability).
        jw, rot, tr: Kinematic inputs (:func:`~macpherson.solve.assembly.gather`) at each
            configuration's last evaluated iterate (``jw`` over the assembled columns).
        assembly: The last iteration's assembly (over the configurations still iterating
            then; for a batch of one, the evaluation at its last iterate), over every
            coordinate (``columns="all"``) or the active ones only (``columns="active"``).
    """

    q: np.ndarray
    lam: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    factors: LUFactors
    det_sign: np.ndarray
    jw: np.ndarray
    rot: np.ndarray
    tr: np.ndarray
    assembly: Assembly


def _apply(sm, q: np.ndarray, lam: np.ndarray, idx: np.ndarray, step: np.ndarray) -> None:
    """``q[idx], lam[idx]`` moved by the (small) steps ``step`` (len(idx), na + m)."""
    na = sm.n_active
    full = np.zeros((idx.size, sm.model.nv))
    full[:, sm.active] = step[:, :na]
    for j, b in enumerate(idx):
        q[b] = pin.integrate(sm.model, q[b], full[j])
    lam[idx] += step[:, na:]


def _take(x, idx: np.ndarray, batched: bool):
    return x[idx] if batched else x


def newton(
    sm,
    data: pin.Data,
    q: np.ndarray,
    lam: np.ndarray,
    target: np.ndarray,
    travel: np.ndarray,
    *,
    options: NewtonOptions | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    loads: np.ndarray | None = None,
    overrides: dict | None = None,
    columns: str = "active",
) -> NewtonResult:
    """Newton on B configurations at once, each with its own convergence tests.

    Args:
        sm: Suspension model.
        data: Pinocchio workspace (left at the last configuration evaluated).
        q, lam: Starting points (B, nq), (B, m).
        target: Imposed wheel-centre heights (B,) [m].
        travel: The positions' wheel travel (B,) [m] (for error messages).
        options: Convergence rules (default :class:`NewtonOptions`).
        rates: Bushing rates, (nb, 3) each shared or (B, nb, 3) each (perturbed designs).
        loads: External wheel loads, (2, 6) shared or (B, 2, 6) each (see
            :func:`~macpherson.solve.assembly.assemble`).
        overrides: Per-kind element inputs shared by the batch (see
            :func:`~macpherson.solve.assembly.assemble`).
        columns: ``"active"``: assemble over the active coordinates only (the Newton needs
            no more); ``"all"``: over every coordinate (the returned ``assembly`` is then the
            full evaluation, e.g. with the parameter joints' columns).

    Raises:
        ConvergenceError: a configuration does not converge within ``max_iter`` (the first
            one, by its travel) or its residual is not finite.
        SingularConfigurationError: a singular Newton matrix.
    """
    opt = NewtonOptions() if options is None else options
    if columns not in ("active", "all"):
        raise ValueError(f"newton: columns = {columns!r} must be 'active' or 'all'")
    model = sm.model
    kern = sm.kernel if columns == "all" else active_kernel(sm)
    a = sm.active if columns == "all" else slice(None)
    na, m = sm.n_active, sm.n_constraints
    q = np.array(q, float, ndmin=2)
    lam = np.array(lam, float, ndmin=2)
    target = np.asarray(target, float).reshape(-1)
    travel = np.asarray(travel, float).reshape(-1)
    nbat = q.shape[0]
    rates_b = rates is not None and np.ndim(rates[0]) == 3
    loads_b = loads is not None and np.ndim(loads) == 3
    done = np.zeros(nbat, dtype=bool)
    iters = np.zeros(nbat, dtype=int)
    resn = np.full(nbat, np.inf)
    prev = np.full(nbat, np.inf)
    refresh = np.ones(nbat, dtype=bool)
    lus: list = [None] * nbat
    pivs: list = [None] * nbat
    kkt_last: list = [None] * nbat
    nu = len(kern.used)
    jw_last = np.empty((nbat, 6, kern.nv))
    rot_last = np.empty((nbat, nu, 3, 3))
    tr_last = np.empty((nbat, nu, 3))
    asm = None
    for it in range(opt.max_iter + 1):
        todo = np.flatnonzero(~done)
        if todo.size == 0:
            break
        all_ = todo.size == nbat
        jw, rot, tr = gather(kern, model, data, q[todo])
        need = refresh[todo]
        if todo.size == 1:  # one configuration: the same assembly without the batch axis
            b0 = todo[0]
            asm = batch_of_one(
                assemble(
                    kern,
                    jw[0],
                    rot[0],
                    tr[0],
                    lam[b0],
                    target[b0],
                    tangent=bool(need[0]),
                    rates=None
                    if rates is None
                    else (_take(rates[0], b0, rates_b), _take(rates[1], b0, rates_b)),
                    loads=None if loads is None else _take(loads, b0, loads_b),
                    overrides=overrides,
                )
            )
        else:
            asm = assemble(
                kern,
                jw,
                rot,
                tr,
                lam if all_ else lam[todo],
                target if all_ else target[todo],
                tangent=bool(need.any()),
                rates=None
                if rates is None
                else (_take(rates[0], todo, rates_b), _take(rates[1], todo, rates_b)),
                loads=None if loads is None else _take(loads, todo, loads_b),
                overrides=overrides,
            )
        r = np.concatenate([asm.residual[:, a], asm.phi], axis=1)
        finite = np.all(np.isfinite(r), axis=1)
        if not finite.all():
            bad = todo[np.flatnonzero(~finite)[0]]
            raise ConvergenceError(
                "residual is not finite", travel=float(travel[bad]), iterations=it
            )
        rf = np.max(np.abs(r[:, :na]), axis=1) if na else np.zeros(todo.size)
        rp = np.max(np.abs(asm.phi), axis=1)
        res = np.maximum(rf, rp)
        resn[todo] = res
        iters[todo] = it
        jw_last[todo], rot_last[todo], tr_last[todo] = jw, rot, tr
        if need.any():
            sel = np.flatnonzero(need)
            kkt = kkt_matrix(sm, asm.tangent[sel], asm.phi_q[sel])
            check = it == 0 and opt.check_singular
            dgetrf = lapack.dgetrf
            for j, (i, b) in enumerate(zip(sel.tolist(), todo[sel].tolist(), strict=True)):
                kj = kkt[j]
                if check and is_singular(kj):
                    raise singular_error(float(travel[b]), float(res[i]), it)
                lu, piv, info = dgetrf(kj)
                if info != 0:
                    raise singular_error(float(travel[b]), float(res[i]), it)
                lus[b], pivs[b], kkt_last[b] = lu, piv, kj
        conv = (rf <= opt.tol_force) & (rp <= opt.tol_position)
        # one back-substitution per configuration on the factorization at hand: the Newton
        # (or chord) step, and for the converged ones a last step for free (no evaluation),
        # which leaves them as accurate as those accepted on step size
        dgetrs = lapack.dgetrs
        allstep = -np.array(
            [dgetrs(lus[b], pivs[b], ri)[0] for b, ri in zip(todo.tolist(), r, strict=True)]
        ).reshape(todo.size, na + m)
        cv = np.flatnonzero(conv)
        if cv.size:
            _apply(sm, q, lam, todo[cv], allstep[cv])
        done[todo[conv]] = True
        if conv.all() or it == opt.max_iter:
            break
        live = np.flatnonzero(~conv)
        lb = todo[live]  # their batch indices
        step = allstep[live]
        dv = step[:, :na]
        size = np.max(np.abs(dv), axis=1) if na else np.zeros(live.size)
        # roundoff-limited: very stiff elements turn 1e-16 m into more than tol_force
        stop = (size <= opt.tol_step) & (rp[live] <= 10.0 * opt.tol_position) & (it > 0)
        done[lb[stop]] = True
        go = ~stop
        nrm = np.sqrt(np.sum(dv * dv, axis=1))
        scale = np.where(nrm <= opt.max_step, 1.0, opt.max_step / np.maximum(nrm, 1e-300))
        full = np.zeros((live.size, model.nv))
        full[:, sm.active] = scale[:, None] * dv
        integrate = pin.integrate
        for j in np.flatnonzero(go).tolist():
            b = lb[j]
            q[b] = integrate(model, q[b], full[j])
        bg = lb[go]
        lam[bg] = lam[bg] + scale[go, None] * step[go, na:]
        # contracting fast enough that the remaining error is below tol_position / 10
        if it > 0:
            acc = go & (scale == 1.0) & (size * size <= 0.1 * opt.tol_position * prev[lb])
            done[lb[acc]] = True
            iters[lb[acc]] = it + 1
        if opt.chord:
            refresh[bg] = size[go] > opt.chord_contraction * prev[bg]
        prev[bg] = size[go]
    if not done.all():
        b = int(np.flatnonzero(~done)[0])
        if kkt_last[b] is not None and is_singular(kkt_last[b]):
            raise singular_error(float(travel[b]), float(resn[b]), opt.max_iter)
        raise ConvergenceError(
            "Newton did not converge (the travel may be out of the mechanism's reach)",
            travel=float(travel[b]),
            residual=float(resn[b]),
            iterations=opt.max_iter,
        )
    return NewtonResult(
        q,
        lam,
        iters,
        resn,
        LUFactors(tuple(lus), tuple(pivs)),
        det_signs(lus, pivs),
        jw_last,
        rot_last,
        tr_last,
        asm,
    )
