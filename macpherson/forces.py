"""Force elements as joint-local wrenches, with their exact derivatives.

Conventions: a wrench is ``[force; moment]`` (6,) expressed in a body frame, moment about
that frame's origin (Pinocchio's ``Force``). A body motion is ``[v; omega]`` in the body frame
(Pinocchio ``LOCAL``). For every element we return the wrench on each body it touches and the
derivative of that wrench with respect to the generalized velocity (tangent) coordinates,
``dw/dv`` (6 x nv), *with the body's own frame moving*: together with Pinocchio's
``computeStaticTorqueDerivatives`` (which holds the wrench fixed in the joint frame) this gives
the exact tangent of the generalized forces.

Bushing model (energy-based, hence a symmetric tangent at equilibrium): frame C relative to
frame A, ``M = oMa^-1 oMc = (R, p)``; deflections ``p`` (translation, in A) and
``theta = vee(R - R^T)/2`` (axial vector of the skew part of R: the rotation vector to third
order, exact at zero and free of the log map's small-angle singularity); energy
``E = (p^T Kt p + theta^T Kr theta)/2``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = [
    "skew",
    "force_action",
    "motion_action",
    "point_jacobian",
    "point_force_wrench",
    "point_force_rotation_derivative",
    "bushing_wrench",
]

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    return -_EPS @ v


def vee_skew(r: np.ndarray) -> np.ndarray:
    """``vee((R - R^T)/2)``."""
    return 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])


def force_action(m: pin.SE3) -> np.ndarray:
    """6x6 matrix taking a wrench from frame b to frame a for ``m = aMb``."""
    r, p = m.rotation, m.translation
    out = np.zeros((6, 6))
    out[:3, :3] = r
    out[3:, 3:] = r
    out[3:, :3] = skew(p) @ r
    return out


def motion_action(m: pin.SE3) -> np.ndarray:
    """6x6 matrix taking a motion from frame b to frame a for ``m = aMb``."""
    r, p = m.rotation, m.translation
    out = np.zeros((6, 6))
    out[:3, :3] = r
    out[3:, 3:] = r
    out[:3, 3:] = skew(p) @ r
    return out


def point_jacobian(o_m_j: pin.SE3, j_local: np.ndarray, p_local: np.ndarray) -> np.ndarray:
    """World (vehicle-axes) velocity Jacobian (3 x nv) of a point fixed in a joint frame."""
    return o_m_j.rotation @ (j_local[:3] - skew(p_local) @ j_local[3:])


def point_force_wrench(o_m_j: pin.SE3, p_local: np.ndarray, f_world: np.ndarray) -> np.ndarray:
    """Joint-local wrench of a world force applied at a point fixed in the joint frame."""
    f = o_m_j.rotation.T @ f_world
    return np.concatenate([f, np.cross(p_local, f)])


def point_force_rotation_derivative(
    o_m_j: pin.SE3, j_local: np.ndarray, p_local: np.ndarray, f_world: np.ndarray
) -> np.ndarray:
    """d(joint-local wrench)/dv (6 x nv) of a force held fixed in the world while the joint
    frame rotates (the force's local components turn the other way)."""
    f = o_m_j.rotation.T @ f_world
    df = skew(f) @ j_local[3:]
    return np.vstack([df, skew(p_local) @ df])


def bushing_wrench(
    o_m_a: pin.SE3, o_m_c: pin.SE3, kt: np.ndarray, kr: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, pin.SE3]:
    """Elastic wrench of a bushing and its stiffness in relative-motion coordinates.

    Args:
        o_m_a: World placement of bushing frame A.
        o_m_c: World placement of bushing frame C.
        kt: Translational stiffness along A's axes [N/m].
        kr: Rotational stiffness about A's axes [N m/rad].

    Returns:
        ``(w, k_rel, k_a, a_m_c)``: ``w`` (6,) is the energy gradient with respect to the
        motion of C relative to A in C's frame (the wrench *on C* is ``-w`` in frame C, the
        wrench on A is ``a_m_c.act(w)`` in frame A); ``k_rel = dw/dnu`` (6x6) and
        ``k_a = d(a_m_c.act(w))/dnu`` expressed in A (6x6), for a relative motion ``nu`` of C
        in its own frame.
    """
    a_m_c = o_m_a.actInv(o_m_c)
    r, p = a_m_c.rotation, a_m_c.translation
    theta = vee_skew(r)
    f_c = r.T @ (kt * p)
    y = kr * theta
    g = 0.5 * (np.trace(r) * np.eye(3) - r.T)  # d theta / d omega
    tau_c = g.T @ y
    w = np.concatenate([f_c, tau_c])
    k_rel = np.zeros((6, 6))
    k_rel[:3, :3] = r.T @ (kt[:, None] * r)
    k_rel[:3, 3:] = skew(f_c)
    k_rel[3:, 3:] = g.T @ (kr[:, None] * g) + 0.5 * (r @ skew(y) - 2.0 * np.outer(y, theta))
    a_w = np.zeros((6, 6))  # d(nu x* w)/d nu
    a_w[:3, 3:] = -skew(f_c)
    a_w[3:, :3] = -skew(f_c)
    a_w[3:, 3:] = -skew(tau_c)
    k_a = force_action(a_m_c) @ (k_rel + a_w)
    return w, k_rel, k_a, a_m_c
