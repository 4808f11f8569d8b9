"""Wheel-centre compliance matrix of the K&C rig (body fixed) from the exact equilibrium
tangent, and its exact design sensitivities."""

from __future__ import annotations

import numpy as np

from macpherson.characteristics.features import COMPLEX_STEP
from macpherson.events.rig import design_batch, reference_equilibrium
from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.sensitivity.direct import design_inputs
from macpherson.solve.assembly import assemble
from macpherson.solve.equilibrium import evaluate
from macpherson.solve.newton import kkt_matrix

__all__ = ["compliance_matrix", "compliance_sensitivities"]


def compliance_matrix(
    sm: SuspensionModel,
    *,
    travel: float = 0.0,
    hold_height: bool = False,
    data: SuspensionData | None = None,
    q_start: np.ndarray | None = None,
    rates: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Wheel-centre compliance (6 x 6): ``[dx, dy, dz, rx, ry, rz]`` per unit
    ``[Fx, Fy, Fz, Mx, My, Mz]`` at the wheel centre, vehicle axes, SI (m/N, rad/N, m/(N m),
    rad/(N m)), from the exact equilibrium tangent (no finite differences). The body is fixed;
    with ``hold_height`` the wheel-centre height is held (vertical row and column zero),
    otherwise the wheel moves against the spring (vertical compliance = 1 / wheel rate).
    ``q_start``/``rates``: a perturbed design (as for :func:`~macpherson.solve.sweep.sweep`)."""
    sd = sm.create_data() if data is None else data
    eq, _ = reference_equilibrium(sm, sd, travel, q=q_start, rates=rates)
    ev = evaluate(sm, sd, eq.q, eq.lam, 0.0, rates=rates)
    kkt = kkt_matrix(sm, ev.tangent[None], ev.phi_q[None])[0]
    if not hold_height:
        kkt = kkt[:-1, :-1]
    a = sm.active
    jw = np.reshape(sd.data.J, (6, sm.nv))
    mask = sm.kernel.wheel_mask
    centre = sd.data.oMi[sm.wheel_centre.joint].act(sm.wheel_centre.point)
    jv = (jw[:3] - np.cross(centre, jw[3:].T).T) * mask[None, :]  # wheel-centre velocity
    jr = jw[3:] * mask[None, :]  # angular velocity
    g = np.vstack([jv, jr])  # (6, nv): generalized force of a unit wrench is g^T e
    rhs = np.zeros((kkt.shape[0], 6))
    rhs[: a.size] = g[:, a].T
    sol = np.linalg.solve(kkt, rhs)
    return g[:, a] @ sol[: a.size]


def compliance_sensitivities(
    sm: SuspensionModel, tol, *, travel: float = 0.0, hold_height: bool = False
) -> np.ndarray:
    """Exact design sensitivities of the compliance matrix, (n_components, 6, 6) SI per SI:
    the complex step through the batched assembly (Jacobians, placements, multipliers and
    rates moved along the solution's own design derivative, eq. 15), the reduced Newton
    matrix and the wheel-centre Jacobian, then the complex solve ``G K^-1 G^T``."""
    kern = sm.kernel
    a = sm.active
    na = a.size
    _, _, jw, rot, tr, lam, _, sol = design_batch(sm, tol, travel)

    def compliance(jw_, rot_, tr_, kkt_):
        kkt_ = kkt_ if hold_height else kkt_[:-1, :-1]
        centre = rot_[kern.wheel_slot] @ kern.pt_local[kern.wheel] + tr_[kern.wheel_slot]
        mask = kern.wheel_mask[None, :]
        jv = (jw_[:3] - np.cross(centre, jw_[3:].T).T) * mask
        g = np.vstack([jv, jw_[3:] * mask])[:, a]
        rhs = np.zeros((kkt_.shape[0], 6), dtype=g.dtype)
        rhs[:na] = g.T
        return g @ np.linalg.solve(kkt_, rhs)[:na]

    out = np.zeros((len(tol.components), 6, 6))
    for c in range(len(tol.components)):
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, c)
        asm = assemble(kern, jwc, rotc, trc, lamc, np.zeros(1), rates=rates)
        kkt_c = kkt_matrix(sm, asm.tangent, asm.phi_q)[0]
        out[c] = np.imag(compliance(jwc[0], rotc[0], trc[0], kkt_c)) / COMPLEX_STEP
    return out
