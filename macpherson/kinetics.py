"""Vectorized assembly of the equilibrium residual, constraint Jacobian and exact tangent.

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

The whole evaluation is a few dozen numpy calls on stacked arrays (points, bushings): Python
overhead, not Pinocchio, is the cost here (docs/architecture.md, performance).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["Kernel", "skew_batch"]

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_I3 = np.eye(3)


_SKEW = (-_EPS).transpose(2, 0, 1).reshape(3, 9)  # v @ _SKEW = vec(skew(v))
_TH_P, _TH_M = np.array([7, 2, 3]), np.array([5, 6, 1])  # vee(R - R^T) from the flat R


def skew_batch(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices of the rows of ``v`` (n, 3) -> (n, 3, 3)."""
    return (v @ _SKEW).reshape(-1, 3, 3)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (faster than np.cross for small n)."""
    return ((a @ _SKEW).reshape(-1, 3, 3) @ b[:, :, None])[:, :, 0]


def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product (n, 3, 3) x (n, 3) -> (n, 3)."""
    return (m @ v[:, :, None])[:, :, 0]


def _mtv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched transposed matrix-vector product m^T v."""
    return (v[:, None, :] @ m)[:, 0, :]


def _sandwich(a: np.ndarray, m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """sum_n a[n]^T m[n] b[n] for a (n, r, k), m (n, r, s), b (n, s, l) -> (k, l)."""
    n, r, k = a.shape
    return a.reshape(n * r, k).T @ (m @ b).reshape(n * r, b.shape[2])


class Kernel:
    """Precomputed index structure of a :class:`~macpherson.model.SuspensionModel`.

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

    # ------------------------------------------------------------------------------------
    def placements(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (n_used, 3, 3) and translations (n_used, 3) of the used joints."""
        omi = data.oMi
        hom = np.array([omi[j].homogeneous for j in self.used])
        return hom[:, :3, :3], hom[:, :3, 3]

    def points(self, rot: np.ndarray, tr: np.ndarray) -> np.ndarray:
        """World positions (Np, 3) of the kernel's points."""
        s = self.pt_slot
        return _mv(rot[s], self.pt_local) + tr[s]

    def point_jacobians(self, jw: np.ndarray, p: np.ndarray) -> np.ndarray:
        """World velocity Jacobians (Np, 3, nv) of points ``p`` (Np, 3)."""
        n = p.shape[0]
        sw = (skew_batch(p).reshape(3 * n, 3) @ jw[3:]).reshape(n, 3, -1)
        return (jw[None, :3] - sw) * self.pt_mask[:, None, :]

    # ------------------------------------------------------------------------------------
    def evaluate(
        self,
        data: pin.Data,
        lam: np.ndarray,
        z_target: float,
        *,
        tangent: bool,
        rates: tuple[np.ndarray, np.ndarray] | None = None,
        loads: np.ndarray | None = None,
    ):
        """Residual, element forces, constraint residual and Jacobian, tangent.

        ``pin.computeJointJacobians`` must have been called at the configuration.

        Args:
            loads: Optional external loads on the wheel, (2, 6) world ``[force; couple]``:
                row 0 at the contact patch (a point fixed in the wheel at its design
                position), row 1 at the wheel centre [N, N m].
        """
        jw = data.J  # (6, nv) WORLD
        rot, tr = self.placements(data)
        p = self.points(rot, tr)
        jp = self.point_jacobians(jw, p)
        nv = self.nv
        jp_flat = jp.reshape(-1, nv)

        # constraints: phi = M^T p, phi_q = M^T J_p; their forces M lam enter R with a plus
        phi = self.incidence_t @ p.ravel()
        phi[-1] -= z_target
        phi_q = self.incidence_t @ jp_flat
        he = np.zeros_like(p)  # element point forces (for Q)
        # springs: force F n on seat b, -F n on seat a
        sa, sb = self.spring_a, self.spring_b
        if sa.size:
            d = p[sb] - p[sa]
            length = np.sqrt(np.einsum("ij,ij->i", d, d))
            n = d / length[:, None]
            force = self.spring_k * (self.spring_l0 - length)
            fb = force[:, None] * n
            he[sb] += fb
            he[sa] -= fb
        couple = None
        if loads is not None:
            he[self.contact] += loads[0, :3]
            he[self.wheel] += loads[1, :3]
            couple = loads[0, 3:] + loads[1, 3:]
        q_forces = he.ravel() @ jp_flat
        if couple is not None:
            q_forces += couple @ (jw[3:] * self.wheel_mask[None, :])
        residual = lam @ phi_q - q_forces

        # bushings
        nb = self.nb
        if nb:
            kt, kr = (self.b_kt, self.b_kr) if rates is None else rates
            rc_j = rot[self.b_slot_c]
            if self.b_root:
                o_ra, o_ta = self.b_ra, self.b_ta
            else:
                ra_j = rot[self.b_slot_a]
                o_ra = ra_j @ self.b_ra
                o_ta = _mv(ra_j, self.b_ta) + tr[self.b_slot_a]
            o_rc = rc_j @ self.b_rc
            o_tc = _mv(rc_j, self.b_tc) + tr[self.b_slot_c]
            r_rel = np.swapaxes(o_ra, 1, 2) @ o_rc
            p_rel = _mtv(o_ra, o_tc - o_ta)
            rr = r_rel.reshape(nb, 9)
            theta = 0.5 * (rr[:, _TH_P] - rr[:, _TH_M])
            f_c = _mtv(r_rel, kt * p_rel)
            y = kr * theta
            tr_r = rr[:, 0] + rr[:, 4] + rr[:, 8]
            tau_c = 0.5 * (tr_r[:, None] * y - _mv(r_rel, y))  # G^T y
            f_w = _mv(o_rc, f_c)
            m_w = _mv(o_rc, tau_c) + _cross(o_tc, f_w)
            wb = np.concatenate([f_w, m_w], axis=1)  # (nb, 6) world wrench
            jc6 = jw[None] * self.b_mask_c[:, None, :]
            jrel = jc6 if self.b_root else jc6 - jw[None] * self.b_mask_a[:, None, :]
            rb = wb.ravel() @ jrel.reshape(-1, nv)
            residual += rb
            q_forces -= rb

        aux = {"points": p, "point_jacobians": jp}
        if nb:
            g = 0.5 * (tr_r[:, None, None] * _I3 - np.swapaxes(r_rel, 1, 2))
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
            return residual, q_forces, phi, phi_q, None, aux

        # --- tangent -------------------------------------------------------------------
        # all point forces entering R (constraint forces minus element forces)
        h = (self.incidence @ lam).reshape(-1, 3) - he
        # wrenches per joint (world, about the origin) for the motion of the twists
        wsub = self.pt_mask.T @ np.concatenate([h, _cross(p, h)], axis=1)  # (nv, 6)
        if couple is not None:
            wsub[:, 3:] -= self.wheel_mask[:, None] * couple[None, :]
        if nb:
            wsub += (self.b_mask_c - self.b_mask_a).T @ wb
        vk, wk = jw[:3].T, jw[3:].T
        x = _cross(vk, wsub[:, :3]) + _cross(wk, wsub[:, 3:])
        yv = _cross(wk, wsub[:, :3])
        k = (x @ jw[3:] + yv @ jw[:3]) * self.anc_t
        # moment arm of point forces: -w_i^T [h]x J_p
        om_p = jw[None, 3:] * self.pt_mask[:, None, :]
        k -= _sandwich(om_p, skew_batch(h), jp)
        if sa.size:
            nn = np.einsum("ni,nj->nij", n, n)
            ks = -self.spring_k[:, None, None] * nn + (force / length)[:, None, None] * (_I3 - nn)
            dj = jp[sb] - jp[sa]
            k -= _sandwich(dj, ks, dj)
        if nb:
            # K_rel: d(w in C)/d(relative motion in C)
            krel = np.zeros((nb, 6, 6))
            r_t = np.swapaxes(r_rel, 1, 2)
            krel[:, :3, :3] = r_t @ (kt[:, :, None] * r_rel)
            krel[:, :3, 3:] = skew_batch(f_c)
            krel[:, 3:, 3:] = np.swapaxes(g, 1, 2) @ (kr[:, :, None] * g) + 0.5 * (
                r_rel @ skew_batch(y) - 2.0 * np.einsum("ni,nj->nij", y, theta)
            )
            # world: K_w = Ad*(oMc) K_rel Ad(oMc)^-1
            adf = np.zeros((nb, 6, 6))
            adf[:, :3, :3] = o_rc
            adf[:, 3:, 3:] = o_rc
            adf[:, 3:, :3] = skew_batch(o_tc) @ o_rc
            kw = adf @ krel @ np.swapaxes(adf, 1, 2)  # Ad(M)^-1 = Ad*(M)^T
            # rotation of the wrench with frame C: A(W) J_c, A(W) nu = nu x* W
            aw = np.zeros((nb, 6, 6))
            sf, sm_ = skew_batch(f_w), skew_batch(m_w)
            aw[:, :3, 3:] = -sf
            aw[:, 3:, :3] = -sf
            aw[:, 3:, 3:] = -sm_
            if self.b_root:  # J_c = J_rel
                k += _sandwich(jrel, kw + aw, jrel)
            else:
                k += _sandwich(jrel, kw, jrel) + _sandwich(jrel, aw, jc6)
        return residual, q_forces, phi, phi_q, k, aux


def _bcross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (any leading shape)."""
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _bskew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices over the last axis: (..., 3) -> (..., 3, 3)."""
    return (v @ _SKEW).reshape(v.shape[:-1] + (3, 3))


def _bsandwich(a: np.ndarray, m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """sum_n a[:, n]^T m[:, n] b[:, n] for a (B, n, r, k), m (B, n, r, s), b (B, n, s, l)."""
    bsz, n, r, k = a.shape
    return np.swapaxes(a.reshape(bsz, n * r, k), 1, 2) @ (m @ b).reshape(bsz, n * r, -1)


def evaluate_batch(
    kernel: Kernel,
    jw: np.ndarray,
    rot: np.ndarray,
    tr: np.ndarray,
    lam: np.ndarray,
    z_target: np.ndarray,
    *,
    tangent: bool = True,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
):
    """:meth:`Kernel.evaluate` for a batch of B configurations at once (no external loads;
    ``rates``: per-configuration bushing rates, (B, nb, 3) each, or ``None``): the same
    algebra with a leading batch axis, so that the numpy call
    overhead is paid once for all of them (the continuation's batched Newton).

    Args:
        jw: WORLD Jacobians (B, 6, nv); rot, tr: placements of the kernel's used joints
            (B, n_used, 3, 3) and (B, n_used, 3); lam: (B, m); z_target: (B,).

    Returns:
        residual (B, nv), phi (B, m), phi_q (B, m, nv), tangent (B, nv, nv) or None.
    """
    K = kernel
    bsz, _, nv = jw.shape
    s = K.pt_slot
    p = np.einsum("bnij,nj->bni", rot[:, s], K.pt_local) + tr[:, s]  # (B, Np, 3)
    sw = _bskew(p) @ jw[:, None, 3:]  # (B, Np, 3, nv)
    jp = (jw[:, None, :3] - sw) * K.pt_mask[None, :, None, :]
    npt = p.shape[1]
    jp_flat = jp.reshape(bsz, 3 * npt, nv)
    phi = p.reshape(bsz, -1) @ K.incidence
    phi[:, -1] -= z_target
    phi_q = K.incidence_t @ jp_flat  # (B, m, nv)
    he = np.zeros_like(p)
    sa, sb = K.spring_a, K.spring_b
    if sa.size:
        d = p[:, sb] - p[:, sa]
        length = np.sqrt(np.sum(d * d, axis=-1))  # (B, ns)
        n = d / length[..., None]
        force = K.spring_k * (K.spring_l0 - length)
        fb = force[..., None] * n
        he[:, sb] += fb
        he[:, sa] -= fb
    q_forces = (he.reshape(bsz, 1, -1) @ jp_flat)[:, 0]
    residual = (lam[:, None, :] @ phi_q)[:, 0] - q_forces
    nb = K.nb
    if nb:
        kt, kr = (K.b_kt, K.b_kr) if rates is None else rates
        rc_j = rot[:, K.b_slot_c]
        if K.b_root:
            o_ra = np.broadcast_to(K.b_ra, (bsz, nb, 3, 3))
            o_ta = np.broadcast_to(K.b_ta, (bsz, nb, 3))
        else:
            ra_j = rot[:, K.b_slot_a]
            o_ra = ra_j @ K.b_ra
            o_ta = np.einsum("bnij,nj->bni", ra_j, K.b_ta) + tr[:, K.b_slot_a]
        o_rc = rc_j @ K.b_rc
        o_tc = np.einsum("bnij,nj->bni", rc_j, K.b_tc) + tr[:, K.b_slot_c]
        r_rel = np.swapaxes(o_ra, -1, -2) @ o_rc
        p_rel = np.einsum("bnji,bnj->bni", o_ra, o_tc - o_ta)
        rr = r_rel.reshape(bsz, nb, 9)
        theta = 0.5 * (rr[..., _TH_P] - rr[..., _TH_M])
        f_c = np.einsum("bnji,bnj->bni", r_rel, kt * p_rel)
        y = kr * theta
        tr_r = rr[..., 0] + rr[..., 4] + rr[..., 8]
        tau_c = 0.5 * (tr_r[..., None] * y - np.einsum("bnij,bnj->bni", r_rel, y))
        f_w = np.einsum("bnij,bnj->bni", o_rc, f_c)
        m_w = np.einsum("bnij,bnj->bni", o_rc, tau_c) + _bcross(o_tc, f_w)
        wb = np.concatenate([f_w, m_w], axis=-1)  # (B, nb, 6)
        jc6 = jw[:, None] * K.b_mask_c[None, :, None, :]
        jrel = jc6 if K.b_root else jc6 - jw[:, None] * K.b_mask_a[None, :, None, :]
        rb = (wb.reshape(bsz, 1, -1) @ jrel.reshape(bsz, 6 * nb, nv))[:, 0]
        residual += rb
    aux = {"points": p, "point_jacobians": jp}
    if nb:
        aux.update(
            bushing_jrel=jrel,
            bushing_r_rel=r_rel,
            bushing_p_rel=p_rel,
            bushing_theta=theta,
            bushing_o_rc=o_rc,
            bushing_o_tc=o_tc,
            bushing_g=0.5 * (tr_r[..., None, None] * _I3 - np.swapaxes(r_rel, -1, -2)),
        )
    if not tangent:
        return residual, phi, phi_q, None, aux
    h = (lam @ K.incidence.T).reshape(bsz, npt, 3) - he
    wsub = K.pt_mask.T @ np.concatenate([h, _bcross(p, h)], axis=-1)  # (B, nv, 6)
    if nb:
        wsub += (K.b_mask_c - K.b_mask_a).T @ wb
    vk, wk = np.swapaxes(jw[:, :3], 1, 2), np.swapaxes(jw[:, 3:], 1, 2)  # (B, nv, 3)
    x = _bcross(vk, wsub[..., :3]) + _bcross(wk, wsub[..., 3:])
    yv = _bcross(wk, wsub[..., :3])
    k = (x @ jw[:, 3:] + yv @ jw[:, :3]) * K.anc_t
    om_p = jw[:, None, 3:] * K.pt_mask[None, :, None, :]
    k -= _bsandwich(om_p, _bskew(h), jp)
    if sa.size:
        nn = n[..., :, None] * n[..., None, :]
        ks = -K.spring_k[:, None, None] * nn + (force / length)[..., None, None] * (_I3 - nn)
        dj = jp[:, sb] - jp[:, sa]
        k -= _bsandwich(dj, ks, dj)
    if nb:
        g = 0.5 * (tr_r[..., None, None] * _I3 - np.swapaxes(r_rel, -1, -2))
        dt_ = np.result_type(p, kt, kr)  # complex when differentiated by the complex step
        krel = np.zeros((bsz, nb, 6, 6), dtype=dt_)
        krel[..., :3, :3] = np.swapaxes(r_rel, -1, -2) @ (kt[..., :, None] * r_rel)
        krel[..., :3, 3:] = _bskew(f_c)
        krel[..., 3:, 3:] = np.swapaxes(g, -1, -2) @ (kr[..., :, None] * g) + 0.5 * (
            r_rel @ _bskew(y) - 2.0 * y[..., :, None] * theta[..., None, :]
        )
        adf = np.zeros((bsz, nb, 6, 6), dtype=dt_)
        adf[..., :3, :3] = o_rc
        adf[..., 3:, 3:] = o_rc
        adf[..., 3:, :3] = _bskew(o_tc) @ o_rc
        kw = adf @ krel @ np.swapaxes(adf, -1, -2)
        aw = np.zeros((bsz, nb, 6, 6), dtype=dt_)
        sf = _bskew(f_w)
        aw[..., :3, 3:] = -sf
        aw[..., 3:, :3] = -sf
        aw[..., 3:, 3:] = -_bskew(m_w)
        if K.b_root:
            k += _bsandwich(jrel, kw + aw, jrel)
        else:
            k += _bsandwich(jrel, kw, jrel) + _bsandwich(jrel, aw, jc6)
    return residual, phi, phi_q, k, aux


def stiffness_rhs_batch(aux: dict) -> np.ndarray:
    """dR/dk (..., nb, 6, nv) for each bushing's six rates (along x, y, z, then about x, y, z
    of frame A), from the intermediates of :meth:`Kernel.evaluate` (leading axes none) or
    :func:`evaluate_batch` (B): ``R = J_rel^T W`` with ``W = Ad*(oMc) w`` and ``w`` linear in
    the rates."""
    r_rel, p_rel = aux["bushing_r_rel"], aux["bushing_p_rel"]
    o_rc, o_tc = aux["bushing_o_rc"], aux["bushing_o_tc"]
    o_rc_t = np.swapaxes(o_rc, -1, -2)
    df = (r_rel * p_rel[..., None]) @ o_rc_t
    dt = (aux["bushing_g"] * aux["bushing_theta"][..., None]) @ o_rc_t
    dw = np.zeros(r_rel.shape[:-2] + (6, 6))
    dw[..., :3, :3] = df
    dw[..., :3, 3:] = _bcross(o_tc[..., None, :], df)
    dw[..., 3:, 3:] = dt
    return dw @ aux["bushing_jrel"]
