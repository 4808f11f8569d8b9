"""Rotational deflection measures of a bushing: ``theta(R)`` of frame C relative to frame A,
its Jacobian ``G`` (``d theta = G omega`` for a rotation ``R' = R [omega]x`` of C in its own
axes) and the derivative of the torque map ``H(y) = d(G^T y)/d omega`` at fixed ``y`` (the
part of the tangent that is not ``G^T K G``). Batched over leading axes (..., n, 3, 3), real
or complex (complex-step sensitivities: every formula is analytic in the entries of R).

* ``"skew"`` (default): ``theta = vee(R - R^T)/2``, the axial vector of the skew part (the
  rotation vector to third order, exact at zero, no small-angle singularity);
  ``G = (tr(R) I - R^T)/2``.
* ``"vector"``: the exact rotation vector ``theta = log3(R)``; ``G = Jr^-1(theta) =
  I + [theta]/2 + c(phi) [theta]^2`` with ``c = 1/phi^2 - (1 + cos phi)/(2 phi sin phi)``
  (series below :data:`SMALL_ANGLE`, where the closed forms cancel; Pinocchio's ``Hlog3`` is
  NaN at zero and inaccurate below 1e-3 rad).
* ``"rpy"``: roll-pitch-yaw ``(r, p, y)`` with ``R = Rz(y) Ry(p) Rx(r)`` (Drake's
  ``LinearBushingRollPitchYaw``: torques about the gimbal axes); valid below 90 deg of pitch.
"""

from __future__ import annotations

import numpy as np

from macpherson.elements.base import skew_batch as skew3

__all__ = ["MEASURES", "DEFAULT_MEASURE", "SMALL_ANGLE", "rotation_measure"]

MEASURES = ("skew", "vector", "rpy")
DEFAULT_MEASURE = "skew"
#: Below this angle [rad] the rotation vector's coefficients are taken from their series.
SMALL_ANGLE = 0.1

_I3 = np.eye(3)
_TH_P, _TH_M = np.array([7, 2, 3]), np.array([5, 6, 1])  # vee(R - R^T) from the flat R


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(axis=-1)


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., :, None] * b[..., None, :]


def rotation_measure(measure: str, r_rel: np.ndarray):
    """``(theta, G, torque, hessian)`` of a measure at relative rotations ``r_rel``
    (..., n, 3, 3): ``theta`` (..., n, 3), ``G`` (..., n, 3, 3), ``torque(y) = G^T y`` and
    ``hessian(y) = d(G^T y)/d omega`` (..., n, 3, 3) for torque-space vectors ``y``."""
    return _MEASURES[measure](r_rel)


def _skew(r_rel):
    rr = r_rel.reshape(r_rel.shape[:-2] + (9,))
    theta = 0.5 * (rr.take(_TH_P, axis=-1) - rr.take(_TH_M, axis=-1))
    tr_r = rr[..., 0] + rr[..., 4] + rr[..., 8]
    g = 0.5 * (tr_r[..., None, None] * _I3 - r_rel.swapaxes(-1, -2))

    def torque(y):
        return 0.5 * (tr_r[..., None] * y - (r_rel @ y[..., None])[..., 0])

    def hessian(y):
        return 0.5 * (r_rel @ skew3(y) - 2.0 * _outer(y, theta))

    return theta, g, torque, hessian


def _angle(r_rel):
    """Rotation angle phi, sin phi and cos phi (analytic; phi in [0, pi))."""
    rr = r_rel.reshape(r_rel.shape[:-2] + (9,))
    v = 0.5 * (rr.take(_TH_P, axis=-1) - rr.take(_TH_M, axis=-1))  # sin(phi) * axis
    c = 0.5 * (rr[..., 0] + rr[..., 4] + rr[..., 8] - 1.0)
    s2 = _dot(v, v)
    s = np.sqrt(np.where(s2.real > 0.0, s2, 1.0)) * (s2.real > 0.0)
    upright = np.abs(c.real) >= np.abs(s.real)
    phi = np.where(
        upright,
        np.arctan(s / np.where(upright, c, 1.0)) + np.pi * (c.real < 0.0),
        0.5 * np.pi - np.arctan(c / np.where(upright, 1.0, s)),
    )
    return v, phi, s, c


def _vector(r_rel):
    v, phi, s, c = _angle(r_rel)
    small = np.abs(phi.real) < SMALL_ANGLE
    p2 = phi * phi
    safe_phi = np.where(small, 1.0, phi)
    safe_s = np.where(small, 1.0, s)
    tiny = np.abs(phi.real) < 1e-4  # phi / sin(phi) has no cancellation above
    ratio = np.where(tiny, 1.0 + p2 / 6.0, phi / np.where(tiny, 1.0, s))
    theta = ratio[..., None] * v
    # c(phi) = 1/phi^2 - (1 + cos)/(2 phi sin) and gamma = c'(phi)/phi
    cf = np.where(
        small,
        1.0 / 12.0 + p2 / 720.0 + p2 * p2 / 30240.0 + p2**3 / 1209600.0,
        1.0 / safe_phi**2 - (1.0 + c) / (2.0 * safe_phi * safe_s),
    )
    one_m_c = np.where(small, 1.0, 1.0 - c)
    gamma = np.where(
        small,
        1.0 / 360.0 + p2 / 7560.0 + p2 * p2 / 201600.0 + p2**3 / 5987520.0,
        (
            -2.0 / safe_phi**3
            + 1.0 / (2.0 * safe_phi * one_m_c)
            + (1.0 + c) / (2.0 * safe_phi**2 * safe_s)
        )
        / safe_phi,
    )
    sk = skew3(theta)
    g = _I3 + 0.5 * sk + cf[..., None, None] * (sk @ sk)

    def torque(y):
        return (g.swapaxes(-1, -2) @ y[..., None])[..., 0]

    def hessian(y):
        ty = _dot(theta, y)
        d = (
            0.5 * skew3(y)
            + cf[..., None, None]
            * (ty[..., None, None] * _I3 + _outer(theta, y) - 2.0 * _outer(y, theta))
            + gamma[..., None, None]
            * _outer(theta * ty[..., None] - y * _dot(theta, theta)[..., None], theta)
        )
        return d @ g

    return theta, g, torque, hessian


def _rpy(r_rel):
    r20, r21, r22 = r_rel[..., 2, 0], r_rel[..., 2, 1], r_rel[..., 2, 2]
    r00, r10 = r_rel[..., 0, 0], r_rel[..., 1, 0]
    if np.iscomplexobj(r_rel):  # analytic forms (|roll|, |yaw| < 90 deg)
        roll, yaw = np.arctan(r21 / r22), np.arctan(r10 / r00)
    else:
        roll, yaw = np.arctan2(r21, r22), np.arctan2(r10, r00)
    pitch = np.arcsin(-r20)
    theta = np.stack([roll, pitch, yaw], axis=-1)
    sr, cr = np.sin(roll), np.cos(roll)
    sp, cp = np.sin(pitch), np.cos(pitch)
    tp = sp / cp
    zero, one = np.zeros_like(sr), np.ones_like(sr)
    g = np.stack(
        [
            np.stack([one, sr * tp, cr * tp], axis=-1),
            np.stack([zero, cr, -sr], axis=-1),
            np.stack([zero, sr / cp, cr / cp], axis=-1),
        ],
        axis=-2,
    )

    def torque(y):
        return (g.swapaxes(-1, -2) @ y[..., None])[..., 0]

    def hessian(y):
        y0, y1, y2 = y[..., 0], y[..., 1], y[..., 2]
        a1 = sr * tp * y0 + cr * y1 + sr / cp * y2  # (G^T y)_1
        a2 = cr * tp * y0 - sr * y1 + cr / cp * y2  # (G^T y)_2
        sec2 = 1.0 / (cp * cp)
        d = np.zeros(y.shape + (3,), dtype=np.result_type(y, g))
        d[..., 1, 0] = a2
        d[..., 1, 1] = sr * sec2 * (y0 + sp * y2)
        d[..., 2, 0] = -a1
        d[..., 2, 1] = cr * sec2 * (y0 + sp * y2)
        return d @ g

    return theta, g, torque, hessian


_MEASURES = {"skew": _skew, "vector": _vector, "rpy": _rpy}
