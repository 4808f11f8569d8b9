"""The bushing's default deflection measure and elastic energy, written plainly for one
bushing: the reference :mod:`macpherson.elements.bushing` (batched, every measure of
:mod:`macpherson.elements.bushing_rotation`) is tested against.

Bushing model (energy-based, hence a symmetric tangent at equilibrium): frame C relative to
frame A, ``M = oMa^-1 oMc = (R, p)``; deflections ``p`` (translation, in A) and
``theta = vee(R - R^T)/2`` (axial vector of the skew part of R: the rotation vector to third
order, exact at zero and free of the log map's small-angle singularity); energy
``E = (p^T Kt p + theta^T Kr theta)/2``. Its wrench and stiffness are assembled, batched, by
:class:`macpherson.elements.bushing.Bushings` inside :func:`macpherson.solve.assembly.assemble`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["skew", "vee_skew", "bushing_energy"]

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    return -_EPS @ v


def vee_skew(r: np.ndarray) -> np.ndarray:
    """``vee((R - R^T)/2)``."""
    return 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])


def bushing_energy(o_m_a: pin.SE3, o_m_c: pin.SE3, kt: np.ndarray, kr: np.ndarray) -> float:
    """Elastic energy [J] of a bushing with frames A and C at world placements ``o_m_a``,
    ``o_m_c``, translational rates ``kt`` [N/m] and rotational rates ``kr`` [N m/rad] about
    A's axes."""
    m = o_m_a.actInv(o_m_c)
    th = vee_skew(m.rotation)
    return float(0.5 * (m.translation @ (kt * m.translation) + th @ (kr * th)))
