"""One vectorized assembly of the equilibrium residual, constraint Jacobian and exact tangent,
for any number of configurations at once (a single configuration is a batch of one).

Everything is expressed in world (vehicle) coordinates with Pinocchio's ``WORLD`` Jacobian
``J`` (6 x nv): column ``k`` is the spatial twist ``S_k = (v_k, w_k)`` of coordinate ``k``
about the world origin. A body carrying a world wrench ``W = (f, m)`` (moment about the world
origin) receives the generalized force ``S_k . W`` on every coordinate ``k`` that supports it.

Exact tangent of ``R = Phi_q^T lam - Q`` (``lam`` fixed):

* the motion of the twists themselves: ``dS_k/dv_i = S_i x S_k`` when coordinate ``i``'s joint
  is an ancestor of (or the same as) ``k``'s, so with ``W_k`` the sum of the wrenches on the
  bodies ``k`` supports, ``d(S_k . W_k)/dv_i = w_i . (v_k x f + w_k x m) + v_i . (w_k x f)``;
* the motion of the points where point forces act (their moment arm);
* the elements' own stiffness, from each registered element kind
  (:mod:`macpherson.elements`: the spring's and the stops' axial and geometric stiffness, the
  bushings' energy Hessian transported to the world and the rotation of their wrench with
  frame C).

The force elements and constraints are the registered kinds of :mod:`macpherson.elements`:
the assembly calls each kind present once per batch (every instance, every configuration):
point-force kinds add their forces at the points, wrench kinds their generalized forces,
constraint kinds their rows of the incidence matrix (built once in :class:`Kernel`).

The kinematic inputs (WORLD Jacobians and the placements of the few joints the elements use)
come from :func:`gather`; :func:`assemble` is then a fixed sequence of numpy calls on stacked
arrays with a leading batch axis ``B`` (points, bushings), so that the Python overhead is paid
once per batch, not once per configuration (docs/architecture.md, numerical core).
"""

from __future__ import annotations

import copy
import operator
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from macpherson.elements import KINDS
from macpherson.elements.base import SMALL, Workspace, cross, skew_batch
from macpherson.elements.bushing import rate_derivatives

__all__ = [
    "Kernel",
    "Assembly",
    "gather",
    "placements",
    "assemble",
    "point_jacobians",
    "stiffness_rhs_batch",
    "skew_batch",
]

_EYE4 = np.eye(4)
_SMALL = SMALL
_cross = cross


def _expanded(a: np.ndarray, size: int, *, axis: int = -1) -> np.ndarray:
    """``a`` with its length-one axis ``axis`` repeated ``size`` times (a contiguous copy)."""
    shape = list(a.shape)
    shape[axis] = size
    return np.ascontiguousarray(np.broadcast_to(a, tuple(shape)))


def _cross_cols(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``a x`` every column of ``m``: a (..., 3), m (..., 3, k) -> (..., 3, k) (one stacked
    3 x 3 product: 2-3x faster than elementwise products on strided slices at any batch)."""
    return skew_batch(a) @ m


class Kernel:
    """Precomputed index structure of a :class:`~macpherson.model.model.SuspensionModel`.

    Built once per model (it is part of the immutable model). Points are every attachment
    where a point force acts or a characteristic is read: spring seats, closure points, the
    wheel centre, the steer-axis points.
    """

    def __init__(self, sm) -> None:
        model = sm.model
        nv, nj = model.nv, model.njoints
        self.nv = nv
        parents = list(model.parents)
        jdof = np.zeros(nv, dtype=int)
        for j in range(1, nj):
            jm = model.joints[j]
            jdof[jm.idx_v : jm.idx_v + jm.nv] = j

        def ancestors(j: int) -> set[int]:
            out = set()
            while j > 0:
                out.add(j)
                j = parents[j]
            return out

        anc_sets = [ancestors(j) for j in range(nj)]
        # desc[k, j]: coordinate k supports (moves) joint j's body
        self.desc = np.array(
            [[1.0 if jdof[k] in anc_sets[j] else 0.0 for j in range(nj)] for k in range(nv)]
        )
        # anc_t[k, i]: coordinate i's joint is an ancestor of or the same as k's joint
        self.anc_t = np.array(
            [[1.0 if jdof[i] in anc_sets[jdof[k]] else 0.0 for i in range(nv)] for k in range(nv)]
        )

        points: list[tuple[int, np.ndarray]] = []

        def point(att) -> int:
            points.append((att.joint, np.array(att.point, float)))
            return len(points) - 1

        # every registered kind present, batched over its instances (KINDS order)
        kinds = {
            kind: cls(sm.elements[kind], self, point)
            for kind, cls in KINDS.items()
            if kind in sm.elements
        }
        self.kinds = kinds
        self.point_kinds = tuple(e for e in kinds.values() if e.role == "point_force")
        self.wrench_kinds = tuple(e for e in kinds.values() if e.role == "wrench")
        constraints = [e for e in kinds.values() if e.role == "constraint" and e.kind != "drive"]
        constraints.append(kinds["drive"])  # the driving constraint is the last row
        springs = kinds.get("spring")
        self.spring_a = springs.a if springs else np.zeros(0, dtype=int)
        self.spring_b = springs.b if springs else np.zeros(0, dtype=int)
        self.wheel = kinds["drive"].index
        self.steer_lower = point(sm.steer_lower)
        self.steer_upper = point(sm.steer_upper)
        self.contact = point(sm.contact_patch)
        self.n_closures = len(sm.closures)
        self.pt_joint = np.array([j for j, _ in points], dtype=int)
        self.pt_local = np.array([p for _, p in points]).reshape(-1, 3)
        self.pt_mask = self.desc[:, self.pt_joint].T.copy()  # (Np, nv)

        bushings = kinds.get("bushing")
        self.nb = bushings.n if bushings else 0
        self.b_kt = bushings.kt if bushings else np.zeros((0, 3))
        self.b_kr = bushings.kr if bushings else np.zeros((0, 3))

        # joints whose placements are needed, and each user's slot in that list
        b_joints = set(bushings.ja.tolist()) | set(bushings.jc.tolist()) if bushings else set()
        used = sorted(set(self.pt_joint.tolist()) | b_joints | {sm.wheel_centre.joint})
        slot = {j: i for i, j in enumerate(used)}
        self.used = used
        self.moving_slots = tuple((i, j) for i, j in enumerate(used) if j > 0)
        self.root_slot = used.index(0) if 0 in used else None
        self.pt_slot = np.array([slot[j] for j in self.pt_joint], dtype=int)
        if bushings:
            bushings.set_slots(slot)
        self.wheel_slot = slot[sm.wheel_centre.joint]
        self.spin_local = np.asarray(sm.spin_axis, float)
        self.wheel_mask = self.desc[:, sm.wheel_centre.joint].copy()
        # Constraint incidence: phi = M^T p_flat (- target), phi_q = M^T J_p_flat, and the
        # constraint forces on the points are M lam (closures +-lam, drive lam e_z).
        npts = len(points)
        inc = np.hstack([e.incidence(npts) for e in constraints])
        self.m = inc.shape[1]
        self.incidence = inc
        self.incidence_t = inc.T.copy()
        # constant arrays in the shapes the assembly uses
        self.pt_col = self.pt_local[:, :, None]
        # constants of the elementwise products over a batch, stored in the products' full
        # shapes (not broadcast): numpy then runs one inner loop over their whole extent
        # instead of one per 3 or nv elements (the same products, a fraction of the calls)
        self.pt_local_cols = tuple(_expanded(self.pt_local[:, None, c], 3) for c in range(3))
        self.pt_mask3 = _expanded(self.pt_mask[:, None, :], 3, axis=1)
        self.pt_mask_t = self.pt_mask.T.copy()
        self.wheel_mask_col = self.wheel_mask[:, None]
        #: Tangent coordinates the assembly runs over (None: all nv; see :meth:`restricted`).
        self.columns: np.ndarray | None = None
        #: Rows of the tangent assembled, as positions among the columns (None: every
        #: column's; see :meth:`with_tangent_rows`).
        self.rows: np.ndarray | None = None

    def restricted(self, columns: np.ndarray) -> Kernel:
        """The same kernel over the tangent coordinates ``columns`` only: :func:`gather`
        then returns those Jacobian columns and :func:`assemble` the residual, constraint
        Jacobian and tangent over them (the sub-blocks of the full ones; every term of the
        assembly is per coordinate or per pair of coordinates). The Newton needs no more
        than its active coordinates: a model with many parameter joints pays for them only
        where they are differentiated."""
        cols = np.asarray(columns, dtype=int)
        k = copy.copy(self)
        k.columns = cols
        k.nv = cols.size
        k.desc = self.desc[cols]
        k.anc_t = self.anc_t[np.ix_(cols, cols)]
        k.pt_mask = self.pt_mask[:, cols]
        k.wheel_mask = self.wheel_mask[cols]
        k.pt_mask3 = _expanded(k.pt_mask[:, None, :], 3, axis=1)
        k.pt_mask_t = k.pt_mask.T.copy()
        k.wheel_mask_col = k.wheel_mask[:, None]
        # kinds with arrays indexed by coordinate restrict them (ElementKind.restricted)
        k.kinds = {name: e.restricted(cols) for name, e in self.kinds.items()}
        k.point_kinds = tuple(e for e in k.kinds.values() if e.role == "point_force")
        k.wrench_kinds = tuple(e for e in k.kinds.values() if e.role == "wrench")
        return k

    def with_tangent_rows(self, rows: np.ndarray) -> Kernel:
        """The same kernel with the exact tangent assembled over the rows ``rows`` only
        (positions among the kernel's columns): :func:`assemble` then returns ``dR/dq``
        (..., rows.size, nv), the rows ``rows`` of the square one (every term of the tangent
        is a row coordinate's twist or wrench against a column coordinate's motion), the
        residual, constraint Jacobian and intermediates over every column as before. The
        design sensitivities need the active rows against every column (eq. 15's ``R_q``
        and ``R_b``), not the parameter joints' rows."""
        r = np.asarray(rows, dtype=int)
        k = copy.copy(self)
        k.rows = r
        k.anc_t = self.anc_t[r]
        k.pt_mask3_rows = np.ascontiguousarray(self.pt_mask3[..., r])
        k.pt_mask_t = self.pt_mask_t[r]
        k.wheel_mask_col = self.wheel_mask_col[r]
        k.kinds = {name: e.with_tangent_rows(r) for name, e in self.kinds.items()}
        k.point_kinds = tuple(e for e in k.kinds.values() if e.role == "point_force")
        k.wrench_kinds = tuple(e for e in k.kinds.values() if e.role == "wrench")
        return k


def gather(kernel: Kernel, model: pin.Model, data: pin.Data, q: np.ndarray):
    """The kinematic inputs of :func:`assemble` at configurations ``q`` (B, nq): WORLD
    Jacobians (B, 6, nv) (2-D per configuration whatever ``nv``, also for one coordinate)
    and the world rotations (B, n_used, 3, 3) and translations (B, n_used, 3) of the
    kernel's used joints. ``data`` is left at the last configuration (its ``oMi`` and ``J``).
    """
    return _kinematics(kernel, model, data, q, True)


def placements(kernel: Kernel, model: pin.Model, data: pin.Data, q: np.ndarray):
    """World rotations (B, n_used, 3, 3) and translations (B, n_used, 3) of the kernel's used
    joints at configurations ``q`` (B, nq) (forward kinematics only)."""
    return _kinematics(kernel, model, data, q, False)[1:]


def _placement_proxies(kernel: Kernel, data: pin.Data) -> list:
    """Pinocchio's ``data.oMi[j]`` of the kernel's moving used joints, fetched once per gather
    (each fetch builds a proxy, which then follows every computation of the gather).

    Not cached on ``data``: a proxy keeps its ``Data`` alive, so a cache on the ``Data`` is a
    reference cycle Python cannot collect (each workspace then leaked ~1.4 MB; the axle Monte
    Carlo builds workspaces per sample). A fetch costs a few microseconds per gather.
    """
    omi = data.oMi
    return [omi[j] for _, j in kernel.moving_slots]


_HOMOGENEOUS = operator.attrgetter("homogeneous")


def _kinematics(kernel: Kernel, model: pin.Model, data: pin.Data, q: np.ndarray, jac: bool):
    q = q.reshape(-1, q.shape[-1])
    n, nv, nu = q.shape[0], model.nv, len(kernel.used)
    prox = _placement_proxies(kernel, data)
    jws: list = []
    homs: list = []
    extend, homogeneous = homs.extend, _HOMOGENEOUS  # no Python frame per configuration
    for qb in q:
        if jac:
            jws.append(pin.computeJointJacobians(model, data, qb))
        else:
            pin.forwardKinematics(model, data, qb)
        extend(map(homogeneous, prox))
    moving = np.array(homs).reshape(n, len(prox), 4, 4)
    if len(prox) == nu:
        hom = moving
    else:  # the fixed root among the used joints
        hom = np.empty((n, nu, 4, 4))
        hom[:, [i for i, _ in kernel.moving_slots]] = moving
        hom[:, kernel.root_slot] = _EYE4
    jw = np.array(jws).reshape(n, 6, nv) if jac else None  # pin gives (6,) for one coordinate
    if jac and kernel.columns is not None:
        jw = jw[..., kernel.columns]
    return jw, hom[:, :, :3, :3], hom[:, :, :3, 3]


def _points(K: Kernel, jw, rot, tr):
    s = K.pt_slot
    r = rot.take(s, axis=-3)
    if r.ndim > 3:  # a batch: three products, cheaper than one 3 x 3 product per point
        lc = K.pt_local_cols
        p = r[..., 0] * lc[0] + r[..., 1] * lc[1] + r[..., 2] * lc[2] + tr.take(s, axis=-2)
    else:
        p = (r @ K.pt_col)[..., 0] + tr.take(s, axis=-2)  # (..., Np, 3)
    # v_k + w_k x p = v_k - p x w_k: every point's [p]x against the shared J_w at once
    lead, npt = p.shape[:-2], p.shape[-2]
    pxw = (skew_batch(p).reshape(lead + (3 * npt, 3)) @ jw[..., 3:, :]).reshape(
        lead + (npt, 3, jw.shape[-1])
    )
    jp = np.subtract(jw[..., None, :3, :], pxw, out=pxw)
    jp *= K.pt_mask3
    return p, jp  # (..., Np, 3), (..., Np, 3, nv)


def point_jacobians(kernel: Kernel, jw, rot, tr) -> np.ndarray:
    """World velocity Jacobians (..., Np, 3, nv) of the kernel's points (as in
    :func:`assemble`'s ``aux["point_jacobians"]``)."""
    return _points(kernel, jw, rot, tr)[1]


def batch_of_one(a: Assembly) -> Assembly:
    """An unbatched assembly (one configuration) as a batch of one (views, no copies)."""
    return Assembly(
        a.residual[None],
        a.q_forces[None],
        a.phi[None],
        a.phi_q[None],
        None if a.tangent is None else a.tangent[None],
        {k: v[None] for k, v in a.aux.items()},
    )


@dataclass(frozen=True)
class Assembly:
    """Residuals and exact derivatives at B configurations (leading axis B), over the full
    tangent space (free, locked and parameter coordinates alike).

    Attributes:
        residual: ``R = Phi_q^T lam - Q`` (B, nv) [N or N m].
        q_forces: Generalized forces ``Q`` of the elements and external loads (B, nv).
        phi: Constraint residual (B, m) [m]; the last row is the driving constraint.
        phi_q: Constraint Jacobian (B, m, nv).
        tangent: ``dR/dq`` (B, nv, nv) at fixed ``lam``, or None when not requested.
        aux: Intermediates (world points and their Jacobians, bushing kinematics) reused by
            the characteristics and the sensitivities.
    """

    residual: np.ndarray
    q_forces: np.ndarray
    phi: np.ndarray
    phi_q: np.ndarray
    tangent: np.ndarray | None
    aux: dict = field(default_factory=dict, repr=False)


def assemble(
    kernel: Kernel,
    jw: np.ndarray,
    rot: np.ndarray,
    tr: np.ndarray,
    lam: np.ndarray,
    z_target: np.ndarray | float,
    *,
    tangent: bool = True,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    loads: np.ndarray | None = None,
    overrides: dict | None = None,
) -> Assembly:
    """Residual, element forces, constraint residual and Jacobian, exact tangent of a batch
    of configurations (real, or complex for the complex-step sensitivities).

    The leading axes are the batch: ``(B,)`` for B configurations, or none for one (the same
    code on arrays of one rank less: no batch-axis overhead for a single configuration).

    Args:
        kernel: The model's index structure.
        jw, rot, tr: Kinematic inputs from :func:`gather`, (..., 6, nv), (..., n_used, 3, 3),
            (..., n_used, 3) (or moved copies of them, complex).
        lam: Multipliers (..., m), closures then the driving constraint.
        z_target: Imposed wheel-centre heights (...) [m].
        tangent: Also compute ``dR/dq``.
        rates: Optional ``(kt, kr)`` bushing rates replacing the model's [N/m, N m/rad],
            (n_bushings, 3) shared by the batch or (..., n_bushings, 3) each.
        loads: Optional external wheel loads, (2, 6) shared or (..., 2, 6) each, world
            ``[force; couple]``: row 0 at the contact patch (a point fixed in the wheel at
            its design position), row 1 at the wheel centre [N, N m].
        overrides: Optional per-kind inputs of the element kinds (kind -> value, e.g.
            ``{"arb_link": torques}``, :mod:`macpherson.elements.anti_roll_bar`), shared by
            the batch.
    """
    K = kernel
    lead = jw.shape[:-2]
    nv = jw.shape[-1]
    p, jp = _points(K, jw, rot, tr)
    npt = p.shape[-2]
    jp_flat = jp.reshape(lead + (3 * npt, nv))
    jo = jw[..., 3:, :]
    # constraints: phi = M^T p, phi_q = M^T J_p; their forces M lam enter R with a plus
    phi = p.reshape(lead + (3 * npt,)) @ K.incidence
    phi[..., -1] -= z_target
    phi_q = K.incidence_t @ jp_flat  # (..., m, nv)
    he = np.zeros(p.shape, p.dtype)  # element and external point forces (for Q)
    extra = {} if overrides is None else dict(overrides)
    if rates is not None:
        extra["bushing"] = rates
    ws = Workspace(lead, nv, p, jp, jw, rot, tr, he, extra, K.rows)
    point_data = [(e, e.calc(ws)) for e in K.point_kinds]  # forces into he
    couple = None
    if loads is not None:
        he[..., K.contact, :] += loads[..., 0, :3]
        he[..., K.wheel, :] += loads[..., 1, :3]
        couple = loads[..., 0, 3:] + loads[..., 1, 3:]  # (..., 3)
    q_forces = (he.reshape(lead + (1, 3 * npt)) @ jp_flat)[..., 0, :]
    if couple is not None:
        q_forces = q_forces + (couple[..., None, :] @ jo)[..., 0, :] * K.wheel_mask
    residual = (lam[..., None, :] @ phi_q)[..., 0, :] - q_forces
    aux = {"points": p, "point_jacobians": jp}
    wrench_data = []
    for e in K.wrench_kinds:  # body wrenches: their generalized forces directly
        d = e.calc(ws)
        residual += d.generalized
        q_forces -= d.generalized
        aux.update(d.aux)
        wrench_data.append((e, d))
    if not tangent:
        return Assembly(residual, q_forces, phi, phi_q, None, aux)

    # --- tangent -------------------------------------------------------------------
    # all point forces entering R (constraint forces minus element forces)
    h = (lam @ K.incidence_t).reshape(lead + (npt, 3)) - he
    # wrenches per joint (world, about the origin) for the motion of the twists
    # the product's kind by the number of configurations, not by the number of points (the
    # same arithmetic whatever points a model adds, e.g. stops that never engage)
    small = int(np.prod(lead)) <= 2
    wsub = K.pt_mask_t @ np.concatenate([h, _cross(p, h, small=small)], axis=-1)  # (..., nv, 6)
    if couple is not None:
        wsub[..., 3:] -= K.wheel_mask_col * couple[..., None, :]
    for e, d in wrench_data:
        wsub += e.mask_dt @ d.wrench
    # the rows k of the tangent (every column's, or K.rows of them)
    if K.rows is None:
        jw_r, nr, mask3 = jw, nv, K.pt_mask3
    else:
        jw_r, nr, mask3 = jw[..., K.rows], K.rows.size, K.pt_mask3_rows
    jw_t = jw_r.swapaxes(-1, -2)  # (..., nr, 6)
    fk, mk = wsub[..., :3], wsub[..., 3:]
    # rows [yv, x] against [J_v; J_w]: x = v_k x f + w_k x m, yv = w_k x f (each cross
    # product over whole (..., nr, 3) operands: no broadcast inner axis of two)
    # product over whole (..., nr, 3) operands: no broadcast inner axis of two), of the
    # kind the pair (..., nr, 2, 3) x (..., nr, 1, 3) had by its size
    jv_t, jo_t = jw_t[..., :3], jw_t[..., 3:]
    small_f = jw_t.size <= _SMALL
    x = _cross(jv_t, fk, small=small_f) + _cross(jo_t, mk)
    k = (np.concatenate([_cross(jo_t, fk, small=small_f), x], axis=-1) @ jw) * K.anc_t
    # moment arm of point forces: -w_i^T [h]x J_p
    om_p = jw_r[..., None, 3:, :] * mask3
    hj = _cross_cols(h, jp).reshape(lead + (3 * npt, nv))
    k -= om_p.reshape(lead + (3 * npt, nr)).swapaxes(-1, -2) @ hj
    for e, d in point_data:  # the elements' own stiffness
        e.calc_diff(ws, d, k)
    for e, d in wrench_data:
        e.calc_diff(ws, d, k)
    return Assembly(residual, q_forces, phi, phi_q, k, aux)


def stiffness_rhs_batch(aux: dict) -> np.ndarray:
    """dR/dk (..., nb, 6, nv) for each bushing's six rates (along x, y, z, then about x, y, z
    of frame A), from the intermediates of :func:`assemble` (leading axis B) or of a
    slice of it (:func:`macpherson.elements.bushing.rate_derivatives`)."""
    return rate_derivatives(aux)
