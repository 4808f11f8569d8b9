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
* the elements' own stiffness: the spring's axial and geometric stiffness, the bushings'
  energy Hessian in relative-motion coordinates transported to the world, and the rotation of
  the bushing wrench with frame C.

Bushing model (energy-based, hence a symmetric tangent at equilibrium): frame C relative to
frame A, ``M = oMa^-1 oMc = (R, p)``; deflections ``p`` (translation, in A) and
``theta = vee(R - R^T)/2`` (axial vector of the skew part of R: the rotation vector to third
order, exact at zero and free of the log map's small-angle singularity); energy
``E = (p^T Kt p + theta^T Kr theta)/2``.

The kinematic inputs (WORLD Jacobians and the placements of the few joints the elements use)
come from :func:`gather`; :func:`assemble` is then a fixed sequence of numpy calls on stacked
arrays with a leading batch axis ``B`` (points, bushings), so that the Python overhead is paid
once per batch, not once per configuration (docs/architecture.md, numerical core).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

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

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_I3 = np.eye(3)
_EYE4 = np.eye(4)

_SKEW = (-_EPS).transpose(2, 0, 1).reshape(3, 9)  # v @ _SKEW = vec(skew(v))
_TH_P, _TH_M = np.array([7, 2, 3]), np.array([5, 6, 1])  # vee(R - R^T) from the flat R


def skew_batch(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices over the last axis: (..., 3) -> (..., 3, 3)."""
    return (v @ _SKEW).reshape(v.shape[:-1] + (3, 3))


#: Below this many elements a cross product is one product with the Levi-Civita tensor
#: (fewest numpy calls); above, elementwise (no per-vector matrix product).
_SMALL = 96


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (any leading shapes that broadcast)."""
    if a.size <= _SMALL and b.size <= _SMALL:
        return (skew_batch(a) @ b[..., None])[..., 0]
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _cross_cols(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``a x`` every column of ``m``: a (..., 3), m (..., 3, k) -> (..., 3, k)."""
    if m.size <= 4 * _SMALL:
        return skew_batch(a) @ m
    a0, a1, a2 = a[..., 0, None], a[..., 1, None], a[..., 2, None]
    m0, m1, m2 = m[..., 0, :], m[..., 1, :], m[..., 2, :]
    return np.stack([a1 * m2 - a2 * m1, a2 * m0 - a0 * m2, a0 * m1 - a1 * m0], axis=-2)


def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product (..., 3, 3) x (..., 3) -> (..., 3)."""
    return (m @ v[..., None])[..., 0]


def _mtv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched transposed matrix-vector product m^T v."""
    return (v[..., None, :] @ m)[..., 0, :]


def _sandwich(a: np.ndarray, m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """sum_n a[..., n]^T m[..., n] b[..., n] for a (..., n, r, k), m (..., n, r, s),
    b (..., n, s, l) -> (..., k, l)."""
    lead, (n, r, k) = a.shape[:-3], a.shape[-3:]
    mb = m @ b
    return a.reshape(lead + (n * r, k)).swapaxes(-1, -2) @ mb.reshape(lead + (n * r, -1))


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

        self.spring_a = np.array([point(s.a) for s in sm.springs], dtype=int)
        self.spring_b = np.array([point(s.b) for s in sm.springs], dtype=int)
        self.spring_k = np.array([s.stiffness for s in sm.springs])
        self.spring_l0 = np.array([s.free_length for s in sm.springs])
        self.closure_a = np.array([point(c.a) for c in sm.closures], dtype=int)
        self.closure_b = np.array([point(c.b) for c in sm.closures], dtype=int)
        self.wheel = point(sm.wheel_centre)
        self.steer_lower = point(sm.steer_lower)
        self.steer_upper = point(sm.steer_upper)
        self.contact = point(sm.contact_patch)
        self.n_closures = len(sm.closures)
        self.pt_joint = np.array([j for j, _ in points], dtype=int)
        self.pt_local = np.array([p for _, p in points]).reshape(-1, 3)
        self.pt_mask = self.desc[:, self.pt_joint].T.copy()  # (Np, nv)

        b = sm.bushings
        self.nb = len(b)
        self.b_ja = np.array([x.a.joint for x in b], dtype=int)
        self.b_jc = np.array([x.c.joint for x in b], dtype=int)
        self.b_ra = np.array([x.a.placement.rotation for x in b]).reshape(-1, 3, 3)
        self.b_ta = np.array([x.a.placement.translation for x in b]).reshape(-1, 3)
        self.b_rc = np.array([x.c.placement.rotation for x in b]).reshape(-1, 3, 3)
        self.b_tc = np.array([x.c.placement.translation for x in b]).reshape(-1, 3)
        self.b_kt = np.array([x.kt for x in b]).reshape(-1, 3)
        self.b_kr = np.array([x.kr for x in b]).reshape(-1, 3)
        self.b_mask_a = self.desc[:, self.b_ja].T.copy()
        self.b_mask_c = self.desc[:, self.b_jc].T.copy()

        # joints whose placements are needed, and each user's slot in that list
        used = sorted(
            set(self.pt_joint.tolist())
            | set(self.b_ja.tolist())
            | set(self.b_jc.tolist())
            | {sm.wheel_centre.joint}
        )
        slot = {j: i for i, j in enumerate(used)}
        self.used = used
        self.moving_slots = tuple((i, j) for i, j in enumerate(used) if j > 0)
        self.root_slot = used.index(0) if 0 in used else None
        self.pt_slot = np.array([slot[j] for j in self.pt_joint], dtype=int)
        self.b_slot_a = np.array([slot[j] for j in self.b_ja], dtype=int)
        self.b_slot_c = np.array([slot[j] for j in self.b_jc], dtype=int)
        self.wheel_slot = slot[sm.wheel_centre.joint]
        self.spin_local = np.asarray(sm.spin_axis, float)
        self.wheel_mask = self.desc[:, sm.wheel_centre.joint].copy()
        self.m = 3 * self.n_closures + 1
        # Constraint incidence: phi = M^T p_flat (- target), phi_q = M^T J_p_flat, and the
        # constraint forces on the points are M lam (closures +-lam, drive lam e_z).
        npts = len(points)
        inc = np.zeros((3 * npts, self.m))
        for c in range(self.n_closures):
            for ax in range(3):
                inc[3 * self.closure_a[c] + ax, 3 * c + ax] = 1.0
                inc[3 * self.closure_b[c] + ax, 3 * c + ax] = -1.0
        inc[3 * self.wheel + 2, self.m - 1] = 1.0
        self.incidence = inc
        self.incidence_t = inc.T.copy()
        # bushings whose frame A is on the fixed root: its placement is constant
        self.b_root = bool(self.nb) and bool(np.all(self.b_ja == 0))
        # constant arrays in the shapes the assembly uses
        self.pt_col = self.pt_local[:, :, None]
        self.pt_mask3 = self.pt_mask[:, None, :]
        self.pt_mask_t = self.pt_mask.T.copy()
        self.b_mask_c3 = self.b_mask_c[:, None, :]
        self.b_mask_a3 = self.b_mask_a[:, None, :]
        self.b_mask_dt = (self.b_mask_c - self.b_mask_a).T.copy()
        self.b_tc_col = self.b_tc[:, :, None]
        self.b_ta_col = self.b_ta[:, :, None]
        self.wheel_mask_col = self.wheel_mask[:, None]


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


def _kinematics(kernel: Kernel, model: pin.Model, data: pin.Data, q: np.ndarray, jac: bool):
    q = q.reshape(-1, q.shape[-1])
    n, nv = q.shape[0], model.nv
    jw = np.empty((n, 6, nv)) if jac else None
    hom = np.empty((n, len(kernel.used), 4, 4))
    if kernel.root_slot is not None:  # the root is fixed
        hom[:, kernel.root_slot] = _EYE4
    omi = data.oMi
    moving = kernel.moving_slots
    for b in range(n):
        if jac:  # pin gives (6,) for a single coordinate
            jw[b] = np.reshape(pin.computeJointJacobians(model, data, q[b]), (6, nv))
        else:
            pin.forwardKinematics(model, data, q[b])
        hb = hom[b]
        for i, j in moving:
            hb[i] = omi[j].homogeneous
    return jw, hom[:, :, :3, :3], hom[:, :, :3, 3]


def _points(K: Kernel, jw, rot, tr):
    s = K.pt_slot
    p = (rot.take(s, axis=-3) @ K.pt_col)[..., 0] + tr.take(s, axis=-2)  # (..., Np, 3)
    jp = (jw[..., None, :3, :] - _cross_cols(p, jw[..., None, 3:, :])) * K.pt_mask3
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
    sa, sb = K.spring_a, K.spring_b
    if sa.size:  # springs: force F n on seat b, -F n on seat a
        d = p.take(sb, axis=-2) - p.take(sa, axis=-2)
        length = np.sqrt((d * d).sum(axis=-1))  # (..., ns)
        n = d / length[..., None]
        force = K.spring_k * (K.spring_l0 - length)
        fb = force[..., None] * n
        he[..., sb, :] += fb
        he[..., sa, :] -= fb
    couple = None
    if loads is not None:
        he[..., K.contact, :] += loads[..., 0, :3]
        he[..., K.wheel, :] += loads[..., 1, :3]
        couple = loads[..., 0, 3:] + loads[..., 1, 3:]  # (..., 3)
    q_forces = (he.reshape(lead + (1, 3 * npt)) @ jp_flat)[..., 0, :]
    if couple is not None:
        q_forces = q_forces + (couple[..., None, :] @ jo)[..., 0, :] * K.wheel_mask
    residual = (lam[..., None, :] @ phi_q)[..., 0, :] - q_forces
    nb = K.nb
    aux = {"points": p, "point_jacobians": jp}
    if nb:
        kt, kr = (K.b_kt, K.b_kr) if rates is None else rates
        rc_j = rot.take(K.b_slot_c, axis=-3)
        if K.b_root:
            o_ra, o_ta = K.b_ra, K.b_ta
        else:
            ra_j = rot.take(K.b_slot_a, axis=-3)
            o_ra = ra_j @ K.b_ra
            o_ta = (ra_j @ K.b_ta_col)[..., 0] + tr.take(K.b_slot_a, axis=-2)
        o_rc = rc_j @ K.b_rc
        o_tc = (rc_j @ K.b_tc_col)[..., 0] + tr.take(K.b_slot_c, axis=-2)
        o_ra_t = o_ra.swapaxes(-1, -2)
        r_rel = o_ra_t @ o_rc
        p_rel = (o_ra_t @ (o_tc - o_ta)[..., None])[..., 0]
        rr = r_rel.reshape(lead + (nb, 9))
        theta = 0.5 * (rr.take(_TH_P, axis=-1) - rr.take(_TH_M, axis=-1))
        r_t = r_rel.swapaxes(-1, -2)
        f_c = (r_t @ (kt * p_rel)[..., None])[..., 0]
        y = kr * theta
        tr_r = rr[..., 0] + rr[..., 4] + rr[..., 8]
        tau_c = 0.5 * (tr_r[..., None] * y - (r_rel @ y[..., None])[..., 0])  # G^T y
        f_w = (o_rc @ f_c[..., None])[..., 0]
        m_w = (o_rc @ tau_c[..., None])[..., 0] + _cross(o_tc, f_w)
        wb = np.concatenate([f_w, m_w], axis=-1)  # (..., nb, 6) world wrench
        jw1 = jw[..., None, :, :]
        jc6 = jw1 * K.b_mask_c3
        jrel = jc6 if K.b_root else jc6 - jw1 * K.b_mask_a3
        rb = (wb.reshape(lead + (1, 6 * nb)) @ jrel.reshape(lead + (6 * nb, nv)))[..., 0, :]
        residual += rb
        q_forces -= rb
        g = 0.5 * (tr_r[..., None, None] * _I3 - r_t)
        aux.update(
            bushing_jrel=jrel,
            bushing_r_rel=r_rel,
            bushing_p_rel=p_rel,
            bushing_theta=theta,
            bushing_g=g,
            bushing_o_rc=o_rc,
            bushing_o_tc=o_tc,
        )
    if not tangent:
        return Assembly(residual, q_forces, phi, phi_q, None, aux)

    # --- tangent -------------------------------------------------------------------
    # all point forces entering R (constraint forces minus element forces)
    h = (lam @ K.incidence_t).reshape(lead + (npt, 3)) - he
    # wrenches per joint (world, about the origin) for the motion of the twists
    wsub = K.pt_mask_t @ np.concatenate([h, _cross(p, h)], axis=-1)  # (..., nv, 6)
    if couple is not None:
        wsub[..., 3:] -= K.wheel_mask_col * couple[..., None, :]
    if nb:
        wsub += K.b_mask_dt @ wb
    jw_t = jw.swapaxes(-1, -2)  # (..., nv, 6)
    fk, mk = wsub[..., :3], wsub[..., 3:]
    # rows [yv, x] against [J_v; J_w]: x = v_k x f + w_k x m, yv = w_k x f
    vf_wf = _cross(jw_t.reshape(lead + (nv, 2, 3)), fk[..., None, :])  # (..., nv, 2, 3)
    x = vf_wf[..., 0, :] + _cross(jw_t[..., 3:], mk)
    k = (np.concatenate([vf_wf[..., 1, :], x], axis=-1) @ jw) * K.anc_t
    # moment arm of point forces: -w_i^T [h]x J_p
    om_p = jw[..., None, 3:, :] * K.pt_mask3
    hj = _cross_cols(h, jp).reshape(lead + (3 * npt, nv))
    k -= om_p.reshape(lead + (3 * npt, nv)).swapaxes(-1, -2) @ hj
    if sa.size:
        nn = n[..., :, None] * n[..., None, :]
        ks = -K.spring_k[:, None, None] * nn + (force / length)[..., None, None] * (_I3 - nn)
        dj = jp.take(sb, axis=-3) - jp.take(sa, axis=-3)
        k -= _sandwich(dj, ks, dj)
    if nb:
        dt_ = np.result_type(p, kt, kr)  # complex when differentiated by the complex step
        # K_rel: d(w in C)/d(relative motion in C)
        krel = np.zeros(lead + (nb, 6, 6), dtype=dt_)
        krel[..., :3, :3] = r_t @ (kt[..., :, None] * r_rel)
        krel[..., :3, 3:] = skew_batch(f_c)
        krel[..., 3:, 3:] = g.swapaxes(-1, -2) @ (kr[..., :, None] * g) + 0.5 * (
            r_rel @ skew_batch(y) - 2.0 * y[..., :, None] * theta[..., None, :]
        )
        # world: K_w = Ad*(oMc) K_rel Ad(oMc)^-1, Ad(M)^-1 = Ad*(M)^T
        adf = np.zeros(lead + (nb, 6, 6), dtype=dt_)
        adf[..., :3, :3] = o_rc
        adf[..., 3:, 3:] = o_rc
        adf[..., 3:, :3] = skew_batch(o_tc) @ o_rc
        kw = adf @ krel @ adf.swapaxes(-1, -2)
        # rotation of the wrench with frame C: A(W) J_c, A(W) nu = nu x* W
        sf, sm_w = skew_batch(f_w), skew_batch(m_w)
        if K.b_root:  # J_c = J_rel: one sandwich with K_w + A(W)
            kw[..., :3, 3:] -= sf
            kw[..., 3:, :3] -= sf
            kw[..., 3:, 3:] -= sm_w
            k += _sandwich(jrel, kw, jrel)
        else:
            aw = np.zeros(lead + (nb, 6, 6), dtype=dt_)
            aw[..., :3, 3:] = -sf
            aw[..., 3:, :3] = -sf
            aw[..., 3:, 3:] = -sm_w
            k += _sandwich(jrel, kw, jrel) + _sandwich(jrel, aw, jc6)
    return Assembly(residual, q_forces, phi, phi_q, k, aux)


def stiffness_rhs_batch(aux: dict) -> np.ndarray:
    """dR/dk (..., nb, 6, nv) for each bushing's six rates (along x, y, z, then about x, y, z
    of frame A), from the intermediates of :func:`assemble` (leading axis B) or of a
    slice of it: ``R = J_rel^T W`` with ``W = Ad*(oMc) w`` and ``w`` linear in
    the rates."""
    r_rel, p_rel = aux["bushing_r_rel"], aux["bushing_p_rel"]
    o_rc, o_tc = aux["bushing_o_rc"], aux["bushing_o_tc"]
    o_rc_t = np.swapaxes(o_rc, -1, -2)
    df = (r_rel * p_rel[..., None]) @ o_rc_t
    dt = (aux["bushing_g"] * aux["bushing_theta"][..., None]) @ o_rc_t
    dw = np.zeros(r_rel.shape[:-2] + (6, 6), dtype=np.result_type(df, dt))  # complex step
    dw[..., :3, :3] = df
    dw[..., :3, 3:] = _cross(o_tc[..., None, :], df)
    dw[..., 3:, 3:] = dt
    return dw @ aux["bushing_jrel"]
