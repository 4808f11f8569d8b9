"""Six-axis linear bushing (``sus:linear_bushing``) between frame A on one body and frame C on
another.

Energy-based, hence a symmetric tangent at equilibrium: frame C relative to frame A,
``M = oMa^-1 oMc = (R, p)``; deflections ``p`` (translation, in A) and ``theta(R)`` (the
bushing's rotational deflection measure, :mod:`macpherson.elements.bushing_rotation`:
``"skew"`` by default, ``theta = vee(R - R^T)/2``); energy
``E = (p^T Kt p + theta^T Kr theta)/2``. The wrench on C in C's axes is
``(R^T Kt p, G^T Kr theta)``, mapped to the world with ``Ad*(oMc)``; the tangent is the energy
Hessian in relative-motion coordinates transported to the world, plus the rotation of the
wrench with frame C. The design derivatives are those of the generalized force with respect
to the six rates (:func:`rate_derivatives`). In kinematic mode bushings carry no force (the
builder replaces each by its ``sus:kinematic_joint``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from macpherson.elements.base import (
    Attachment,
    BuildContext,
    ElementKind,
    Primitive,
    cross,
    sandwich,
    skew_batch,
)
from macpherson.elements.bushing_rotation import DEFAULT_MEASURE, MEASURES, rotation_measure

__all__ = ["BushingModel", "BushingData", "Bushings", "rate_derivatives"]


def _along_rows(rate: np.ndarray) -> np.ndarray:
    """Rates (..., 3) repeated along the rows they scale: (..., 3, 3), ``[i, j] = rate[i]``."""
    return np.repeat(rate[..., :, None], 3, axis=-1)


@dataclass(frozen=True)
class BushingModel:
    """One bushing: frames ``a`` (deflections measured in it) and ``c``, rates ``kt`` (3,)
    [N/m] and ``kr`` (3,) [N m/rad] along/about A's axes, rotational measure ``rotation``."""

    name: str
    a: Attachment
    c: Attachment
    kt: np.ndarray
    kr: np.ndarray
    rotation: str = DEFAULT_MEASURE


class BushingData:
    """Per-call data: world wrench ``wrench`` (..., nb, 6) on C (minus on A), relative
    Jacobians, and the kinematics the sensitivities reuse (``aux``)."""

    __slots__ = ("wrench", "generalized", "aux", "jrel", "jc6", "krel_parts")

    def __init__(self, wrench, generalized, aux, jrel, jc6, krel_parts) -> None:
        self.wrench, self.generalized, self.aux = wrench, generalized, aux
        self.jrel, self.jc6, self.krel_parts = jrel, jc6, krel_parts


class Bushings(ElementKind):
    """Every bushing of a model (batched; the measures grouped, one call per measure)."""

    kind = "bushing"
    role = "wrench"
    tag = "linear_bushing"
    spec_field = "bushings"
    attributes = {
        "linear_bushing": ("name", "rotation"),
        "bushing_frameA": ("name",),
        "bushing_frameC": ("name",),
        "bushing_force_stiffness": ("value",),
        "bushing_torque_stiffness": ("value",),
        "kinematic_joint": ("type", "axis"),
    }
    children = {
        "linear_bushing": (
            "bushing_frameA",
            "bushing_frameC",
            "bushing_force_stiffness",
            "bushing_torque_stiffness",
            "kinematic_joint",
        )
    }

    def __init__(self, instances: tuple, kernel, point) -> None:
        super().__init__(instances, kernel, point)
        b = self.instances
        desc = kernel.desc
        self.ja = np.array([x.a.joint for x in b], dtype=int)
        self.jc = np.array([x.c.joint for x in b], dtype=int)
        self.ra = np.array([x.a.placement.rotation for x in b]).reshape(-1, 3, 3)
        self.ta = np.array([x.a.placement.translation for x in b]).reshape(-1, 3)
        self.rc = np.array([x.c.placement.rotation for x in b]).reshape(-1, 3, 3)
        self.tc = np.array([x.c.placement.translation for x in b]).reshape(-1, 3)
        self.kt = np.array([x.kt for x in b], dtype=float).reshape(-1, 3)
        self.kr = np.array([x.kr for x in b], dtype=float).reshape(-1, 3)
        self.kt3, self.kr3 = _along_rows(self.kt), _along_rows(self.kr)
        self._set_masks(desc[:, self.ja].T.copy(), desc[:, self.jc].T.copy())
        self.tc_col = self.tc[:, :, None]
        self.ta_col = self.ta[:, :, None]
        # frame A on the fixed root: its placement is constant
        self.root = bool(self.n) and bool(np.all(self.ja == 0))
        measures = [x.rotation for x in b]
        kinds = sorted(set(measures), key=measures.index)
        self.groups = tuple(
            (m, np.array([i for i, x in enumerate(measures) if x == m], dtype=int)) for m in kinds
        )
        self.uniform = len(self.groups) == 1

    def set_slots(self, slot: dict[int, int]) -> None:
        """Indices of frames A and C's joints in the assembly's used-joint list."""
        self.slot_a = np.array([slot[j] for j in self.ja], dtype=int)
        self.slot_c = np.array([slot[j] for j in self.jc], dtype=int)

    @classmethod
    def specs(cls, spec) -> tuple:
        return tuple(spec.bushings)

    @classmethod
    def build(cls, ctx: BuildContext) -> tuple[BushingModel, ...]:
        if ctx.mode != "compliant":
            return ()
        spec, att = ctx.spec, ctx.attach
        out = []
        for b in spec.bushings:
            fa, fc = spec.frame(b.frame_a), spec.frame(b.frame_c)
            out.append(
                BushingModel(
                    b.name,
                    att(fa.link, fa.xyz, fa.rpy, target="frame:" + fa.name),
                    att(fc.link, fc.xyz, fc.rpy, target="frame:" + fc.name),
                    np.array(b.force_stiffness),
                    np.array(b.torque_stiffness),
                    b.rotation,
                )
            )
        return tuple(out)

    def _measure(self, r_rel):
        if self.uniform:
            return rotation_measure(self.groups[0][0], r_rel)
        parts = [(idx, rotation_measure(m, r_rel.take(idx, axis=-3))) for m, idx in self.groups]
        dt = r_rel.dtype
        theta = np.empty(r_rel.shape[:-1], dtype=dt)
        g = np.empty(r_rel.shape, dtype=dt)
        for idx, (th, gg, _, _) in parts:
            theta[..., idx, :] = th
            g[..., idx, :, :] = gg

        def torque(y):
            out = np.empty(y.shape, dtype=np.result_type(y, dt))
            for idx, (_, _, tq, _) in parts:
                out[..., idx, :] = tq(y.take(idx, axis=-2))
            return out

        def hessian(y):
            out = np.empty(y.shape + (3,), dtype=np.result_type(y, dt))
            for idx, (_, _, _, hs) in parts:
                out[..., idx, :, :] = hs(y.take(idx, axis=-2))
            return out

        return theta, g, torque, hessian

    def _set_masks(self, mask_a: np.ndarray, mask_c: np.ndarray) -> None:
        """(nb, nv) masks: coordinate k moves frame A's (C's) joint."""
        self.mask_a, self.mask_c = mask_a, mask_c
        # (nb, 6, nv), not broadcast over the twist's six rows: the products with a batch's
        # Jacobians then run one numpy inner loop per bushing, not one per row
        self.mask_a3 = np.repeat(mask_a[:, None, :], 6, axis=1)
        self.mask_c3 = np.repeat(mask_c[:, None, :], 6, axis=1)
        #: (nv, nb): coordinate k carries C's wrench minus A's
        self.mask_dt = (mask_c - mask_a).T.copy()

    def restricted(self, columns: np.ndarray) -> Bushings:
        """The bushings over the tangent coordinates ``columns`` (their masks restricted)."""
        k = copy.copy(self)
        k._set_masks(self.mask_a[:, columns], self.mask_c[:, columns])
        return k

    def with_tangent_rows(self, rows: np.ndarray) -> Bushings:
        """The bushings for a tangent over the rows ``rows``: the wrench each row coordinate
        carries (``mask_dt``) restricted to them."""
        k = copy.copy(self)
        k.mask_dt = self.mask_dt[rows]
        return k

    def calc(self, ws) -> BushingData:
        lead, nb, rot, tr, jw = ws.lead, self.n, ws.rot, ws.tr, ws.jw
        rates = ws.overrides.get("bushing")
        kt, kr = (self.kt, self.kr) if rates is None else rates
        rc_j = rot.take(self.slot_c, axis=-3)
        if self.root:
            o_ra, o_ta = self.ra, self.ta
        else:
            ra_j = rot.take(self.slot_a, axis=-3)
            o_ra = ra_j @ self.ra
            o_ta = (ra_j @ self.ta_col)[..., 0] + tr.take(self.slot_a, axis=-2)
        o_rc = rc_j @ self.rc
        o_tc = (rc_j @ self.tc_col)[..., 0] + tr.take(self.slot_c, axis=-2)
        o_ra_t = o_ra.swapaxes(-1, -2)
        r_rel = o_ra_t @ o_rc
        p_rel = (o_ra_t @ (o_tc - o_ta)[..., None])[..., 0]
        theta, g, torque, hessian = self._measure(r_rel)
        r_t = r_rel.swapaxes(-1, -2)
        f_c = (r_t @ (kt * p_rel)[..., None])[..., 0]
        y = kr * theta
        tau_c = torque(y)  # G^T y
        f_w = (o_rc @ f_c[..., None])[..., 0]
        m_w = (o_rc @ tau_c[..., None])[..., 0] + cross(o_tc, f_w)
        wb = np.concatenate([f_w, m_w], axis=-1)  # (..., nb, 6) world wrench
        jw1 = jw[..., None, :, :]
        jc6 = jw1 * self.mask_c3
        jrel = jc6 if self.root else jc6 - jw1 * self.mask_a3
        rb = (wb.reshape(lead + (1, 6 * nb)) @ jrel.reshape(lead + (6 * nb, ws.nv)))[..., 0, :]
        aux = {
            "bushing_jrel": jrel,
            "bushing_r_rel": r_rel,
            "bushing_p_rel": p_rel,
            "bushing_theta": theta,
            "bushing_g": g,
            "bushing_o_rc": o_rc,
            "bushing_o_tc": o_tc,
        }
        parts = (kt, kr, r_rel, r_t, f_c, f_w, m_w, y, g, hessian, o_rc, o_tc, tau_c)
        return BushingData(wb, rb, aux, jrel, jc6, parts)

    def calc_diff(self, ws, data: BushingData, k: np.ndarray) -> None:
        kt, kr, r_rel, r_t, f_c, f_w, m_w, y, g, hessian, o_rc, o_tc, tau_c = data.krel_parts
        lead, nb = ws.lead, self.n
        jrel, jc6 = data.jrel, data.jc6
        dt_ = np.result_type(ws.p, kt, kr)  # complex when differentiated by the complex step
        # K_rel: d(w in C)/d(relative motion in C)
        krel = np.zeros(lead + (nb, 6, 6), dtype=dt_)
        # the rates repeated along the rows they scale (one numpy inner loop per batch, not
        # one per row of three): the model's own once, others (perturbed designs) here
        kt3, kr3 = (self.kt3, self.kr3) if kt is self.kt else (_along_rows(kt), _along_rows(kr))
        krel[..., :3, :3] = r_t @ (kt3 * r_rel)
        kr_rr = g.swapaxes(-1, -2) @ (kr3 * g) + hessian(y)
        # world: K_w = Ad*(oMc) K_rel Ad(oMc)^-1, Ad(M)^-1 = Ad*(M)^T
        adf = np.zeros(lead + (nb, 6, 6), dtype=dt_)
        adf[..., :3, :3] = o_rc
        adf[..., 3:, 3:] = o_rc
        adf[..., 3:, :3] = skew_batch(o_tc) @ o_rc
        # rotation of the wrench with frame C: A(W) J_c, A(W) nu = nu x* W
        if self.root:
            # J_c = J_rel: one sandwich with K_w + A(W) = Ad* (K_rel + A(w_c)) Ad^-1
            # (A(Ad* w) = Ad* A(w) Ad^-1, w_c = (f_c, tau_c) the wrench in C), taken between
            # the relative Jacobian in C's axes, Ad^-1 J_rel = Ad*^T J_rel; the blocks of
            # A(w_c) = [[0, -[f_c]], [-[f_c], -[tau_c]]] cancel K_rel's [f_c] block
            krel[..., 3:, :3] = -skew_batch(f_c)
            krel[..., 3:, 3:] = kr_rr - skew_batch(tau_c)
            jc = adf.swapaxes(-1, -2) @ jrel
            k += sandwich(ws.row_side(jc), krel, jc)
        else:
            krel[..., :3, 3:] = skew_batch(f_c)
            krel[..., 3:, 3:] = kr_rr
            kw = adf @ krel @ adf.swapaxes(-1, -2)
            sf, sm_w = skew_batch(f_w), skew_batch(m_w)
            aw = np.zeros(lead + (nb, 6, 6), dtype=dt_)
            aw[..., :3, 3:] = -sf
            aw[..., 3:, :3] = -sf
            aw[..., 3:, 3:] = -sm_w
            jr = ws.row_side(jrel)
            k += sandwich(jr, kw, jrel) + sandwich(jr, aw, jc6)

    @classmethod
    def read(cls, rd, el, ctx):
        """A ``<sus:linear_bushing>`` as a :class:`macpherson.description.spec.Bushing`.

        Raises:
            FormatError: unknown frames, both frames on one link, a non-positive rate, an
                unknown kinematic joint type or rotation measure, a zero revolute axis.
        """
        from macpherson.description.spec import KINEMATIC_JOINT_TYPES, Bushing

        ns = ctx.ns
        bname = rd.attr(el, "name", "<sus:linear_bushing>")
        element = f"sus:linear_bushing '{bname}'"
        fa = ctx.need_frame(
            rd.attr(rd.child(el, ns + "bushing_frameA", element), "name", element), element
        )
        fc = ctx.need_frame(
            rd.attr(rd.child(el, ns + "bushing_frameC", element), "name", element), element
        )
        link_a = ctx.frames[fa].link
        if link_a == ctx.frames[fc].link:
            raise rd.fail(
                f"frames '{fa}' and '{fc}' are both on link '{link_a}': a bushing joins two "
                "different links",
                element,
            )

        def stiffness(tag: str) -> tuple[float, float, float]:
            vals = rd.floats(
                rd.attr(rd.child(el, ns + tag, element), "value", element),
                3,
                f"sus:{tag}",
                element,
            )
            if not all(v > 0.0 for v in vals):
                raise rd.fail(
                    f"sus:{tag} = {vals} must be positive in every axis (valid: > 0 "
                    f"{'N/m' if 'force' in tag else 'N m/rad'})",
                    element,
                )
            return vals

        kt = stiffness("bushing_force_stiffness")
        kr = stiffness("bushing_torque_stiffness")
        kin = el.find(ns + "kinematic_joint")
        ktype, kaxis = "none", (0.0, 0.0, 1.0)
        if kin is not None:
            ktype = rd.attr(kin, "type", element + " sus:kinematic_joint")
            if ktype not in KINEMATIC_JOINT_TYPES:
                raise rd.fail(
                    f"sus:kinematic_joint type = '{ktype}' (use one of {KINEMATIC_JOINT_TYPES})",
                    element,
                )
            if ktype == "revolute":
                kaxis = rd.unit(
                    rd.floats(kin.get("axis", "0 0 1"), 3, "axis", element), "axis", element
                )
        rotation = el.get("rotation", DEFAULT_MEASURE)
        if rotation not in MEASURES:
            raise rd.fail(
                f"rotation = '{rotation}'{rd.suggest(rotation, MEASURES)} (valid: "
                f"{', '.join(MEASURES)})",
                element,
            )
        return Bushing(bname, fa, fc, kt, kr, ktype, kaxis, rotation)

    def primitives(self) -> tuple[Primitive, ...]:
        return tuple(Primitive("bushings", b.name, "sleeve", (b.a,)) for b in self.instances)


def rate_derivatives(aux: dict) -> np.ndarray:
    """dR/dk (..., nb, 6, nv) for each bushing's six rates (along x, y, z, then about x, y, z
    of frame A), from the intermediates of the assembly (``Assembly.aux``, any leading axes,
    or a slice of them): ``R = J_rel^T W`` with ``W = Ad*(oMc) w`` and ``w`` linear in the
    rates (``dw/dkt_i = R^T e_i p_i``, ``dw/dkr_i = G^T e_i theta_i``)."""
    r_rel, p_rel = aux["bushing_r_rel"], aux["bushing_p_rel"]
    o_rc, o_tc = aux["bushing_o_rc"], aux["bushing_o_tc"]
    o_rc_t = np.swapaxes(o_rc, -1, -2)
    df = (r_rel * p_rel[..., None]) @ o_rc_t
    dt = (aux["bushing_g"] * aux["bushing_theta"][..., None]) @ o_rc_t
    dw = np.zeros(r_rel.shape[:-2] + (6, 6), dtype=np.result_type(df, dt))  # complex step
    dw[..., :3, :3] = df
    dw[..., :3, 3:] = cross(o_tc[..., None, :], df)
    dw[..., 3:, 3:] = dt
    return dw @ aux["bushing_jrel"]
