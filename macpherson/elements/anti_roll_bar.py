"""Anti-roll bar drop link (``arb_link``): the force of a U-bar's arm on one corner.

A U-bar turns about its axis in two body-fixed pivots; on each side an arm of radius ``r``
carries a rigid drop link of length ``L`` to a point ``P`` on the corner (lower arm or strut
housing). The arm end moves on the circle ``A(phi) = C + r (cos phi e1 + sin phi e2)`` about
the bar axis (``C`` on the axis in the arm's plane, ``e1``, ``e2`` orthonormal, perpendicular
to the axis, ``phi = 0`` at the design position). With the link rigid, ``|A(phi) - P| = L``
fixes the arm angle as a closed function of ``P`` (a circle-sphere intersection):

    d = P - C,  K = (r^2 + |d|^2 - L^2) / (2 r),  phi = atan2(d.e2, d.e1) + s acos(K / rho)

with ``rho = |(d.e1, d.e2)|`` and the branch ``s`` = +-1 that gives ``phi = 0`` at design.
Its gradient and Hessian follow from implicit differentiation of
``F(phi, P) = |A(phi) - P|^2 - L^2 = 0`` (``w = A - P``, ``A' = dA/dphi``):

    g = dphi/dP = w / (w . A')
    H = -((A'.A' + w.A'') g g^T - A' g^T - g A'^T + I) / (w . A')

(``g`` is along the link: the link carries an axial force).

In one corner's equilibrium the bar is represented by the torque ``tau`` it applies to the
arm (potential ``tau phi(P)``): the force on ``P`` is ``-tau g`` and its own stiffness
``tau H`` sandwiched between the point's Jacobian. ``tau`` is an input of the assembly
(``overrides["arb_link"]``: one torque per instance [N m], zero when absent, so a corner
without a given torque is exactly the corner without a bar). The axle
(:mod:`macpherson.axle`) closes the loop: ``tau = k_t (phi_L - phi_R)`` (with signs per side),
solved exactly with the corners' tangents.

The entries are not read from a ``sus:`` element: the axle adds them to each corner's
description (:mod:`macpherson.axle.model`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from macpherson.elements.base import I3, BuildContext, ElementKind, Workspace, sandwich

__all__ = ["ArbLinkSpec", "ArbLinkModel", "ArbLinks", "arm_angle", "arm_angle_derivatives"]

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ArbLinkSpec:
    """One side of an anti-roll bar as a corner's description entry (SI, vehicle axes).

    Attributes:
        name: Instance name.
        link: The corner's link carrying the drop link's lower end ``P``.
        point: ``P`` in that link's frame [m].
        centre: Arm circle centre ``C`` on the bar axis [m] (body fixed).
        e1, e2: Orthonormal vectors of the arm's plane (``e1`` towards the design arm end).
        radius: Arm length ``r`` [m].
        length: Drop-link length ``L`` [m].
        branch: ``+1`` or ``-1``, the root of the circle-sphere intersection.
    """

    name: str
    link: str
    point: Vec3
    centre: Vec3
    e1: Vec3
    e2: Vec3
    radius: float
    length: float
    branch: float
    kind: str = "arb_link"


@dataclass(frozen=True)
class ArbLinkModel:
    """One drop link in the model: attachment ``p`` and the arm geometry (as the spec)."""

    name: str
    p: object
    centre: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    radius: float
    length: float
    branch: float


def _atan2(y, x):
    """``atan2`` that keeps the complex step's derivative (the angle's derivative
    ``(x dy - y dx) / (x^2 + y^2)`` in the imaginary part; real inputs as ``np.arctan2``)."""
    if not (np.iscomplexobj(y) or np.iscomplexobj(x)):
        return np.arctan2(y, x)
    xr, yr = np.real(x), np.real(y)
    return np.arctan2(yr, xr) + 1j * (xr * np.imag(y) - yr * np.imag(x)) / (xr**2 + yr**2)


def _geometry(p, centre, e1, e2, radius, length, branch):
    d = p - centre
    d1 = (d * e1).sum(axis=-1)
    d2 = (d * e2).sum(axis=-1)
    big_k = (radius**2 + (d * d).sum(axis=-1) - length**2) / (2.0 * radius)
    rho = np.sqrt(d1 * d1 + d2 * d2)
    with np.errstate(invalid="ignore"):  # the link cannot reach the circle: NaN
        phi = _atan2(d2, d1) + branch * np.arccos(big_k / rho)
    c, s = np.cos(phi)[..., None], np.sin(phi)[..., None]
    r = np.asarray(radius, float)[..., None]
    a = centre + r * (c * e1 + s * e2)
    da = r * (-s * e1 + c * e2)
    return phi, a, da


def arm_angle(
    p: np.ndarray,
    centre: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    radius: np.ndarray | float,
    length: np.ndarray | float,
    branch: np.ndarray | float,
) -> np.ndarray:
    """The arm angle ``phi`` [rad] (...,) of drop-link ends ``p`` (..., 3) [m] (see the
    module docstring; NaN where the link cannot reach the arm circle)."""
    return _geometry(p, centre, e1, e2, radius, length, branch)[0]


def arm_angle_derivatives(
    p: np.ndarray,
    centre: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    radius: np.ndarray | float,
    length: np.ndarray | float,
    branch: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``phi`` (...,) [rad], its gradient ``g`` (..., 3) [rad/m] and Hessian ``H``
    (..., 3, 3) [rad/m^2] with respect to ``p`` (exact, implicit differentiation)."""
    phi, a, da = _geometry(p, centre, e1, e2, radius, length, branch)
    w = a - p
    dda = centre - a
    wd = (w * da).sum(axis=-1)[..., None]
    g = w / wd
    c2 = ((da * da).sum(axis=-1) + (w * dda).sum(axis=-1))[..., None, None]
    gg = g[..., :, None] * g[..., None, :]
    ag = da[..., :, None] * g[..., None, :]
    h = -(c2 * gg - ag - ag.swapaxes(-1, -2) + I3) / wd[..., None]
    return phi, g, h


class ArbLinkData:
    """Per-call data: the torques ``tau`` (n,) and the Hessians ``h`` (..., n, 3, 3)."""

    __slots__ = ("tau", "h")

    def __init__(self, tau, h) -> None:
        self.tau, self.h = tau, h


class ArbLinks(ElementKind):
    """Every drop link of a corner (batched); the torques come from ``overrides``."""

    kind = "arb_link"
    role = "point_force"
    tag = None

    def __init__(self, instances: tuple, kernel, point) -> None:
        super().__init__(instances, kernel, point)
        self.p = np.array([point(s.p) for s in self.instances], dtype=int)
        self.centre = np.array([s.centre for s in self.instances], float)
        self.e1 = np.array([s.e1 for s in self.instances], float)
        self.e2 = np.array([s.e2 for s in self.instances], float)
        self.radius = np.array([s.radius for s in self.instances], float)
        self.length = np.array([s.length for s in self.instances], float)
        self.branch = np.array([s.branch for s in self.instances], float)

    @classmethod
    def build(cls, ctx: BuildContext) -> tuple[ArbLinkModel, ...]:
        return tuple(
            ArbLinkModel(
                s.name,
                ctx.attach(s.link, s.point, target=f"arb_link:{s.name}:P"),
                np.array(s.centre, float),
                np.array(s.e1, float),
                np.array(s.e2, float),
                float(s.radius),
                float(s.length),
                float(s.branch),
            )
            for s in cls.specs(ctx.spec)
        )

    def angles(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``phi``, gradient and Hessian of every instance (see
        :func:`arm_angle_derivatives`) at the assembly's world points ``points``
        (..., Np, 3)."""
        return arm_angle_derivatives(
            points.take(self.p, axis=-2),
            self.centre,
            self.e1,
            self.e2,
            self.radius,
            self.length,
            self.branch,
        )

    def calc(self, ws: Workspace) -> ArbLinkData | None:
        tau = ws.overrides.get(self.kind)
        if tau is None:
            return None
        tau = np.asarray(tau)  # real, or complex for the complex step
        tau = tau.astype(complex if np.iscomplexobj(tau) else float).reshape(self.n)
        _, g, h = self.angles(ws.p)
        ws.he[..., self.p, :] -= tau[:, None] * g
        return ArbLinkData(tau, h)

    def calc_diff(self, ws: Workspace, data: ArbLinkData | None, k: np.ndarray) -> None:
        if data is None:
            return
        jp = ws.jp.take(self.p, axis=-3)  # (..., n, 3, nv)
        k -= sandwich(ws.row_side(jp), -data.tau[:, None, None] * data.h, jp)
