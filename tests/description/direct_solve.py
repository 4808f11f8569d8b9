"""An independent kinematic solution of the MacPherson strut and the double wishbone: the
closure equations written directly on the hardpoints (no URDF, no Pinocchio), solved with
scipy.optimize.fsolve at each wheel-centre height, giving the knuckle rotation and from it
toe and camber. The tests compare the toolkit's kinematic sweeps with it."""

from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve
from scipy.spatial.transform import Rotation

from tests.fd import central_columns


def _unit(v):
    return v / np.linalg.norm(v)


def _about(p, a, u, theta):
    """Point p turned by theta about the axis through a along unit u."""
    return a + Rotation.from_rotvec(theta * u).apply(p - a)


def _perp(u):
    e1 = _unit(np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0]))
    return e1, np.cross(u, e1)


def _toe_camber(spin, side):
    toe = np.arctan(-spin[0] / (side * spin[1]))  # toe-in positive
    camber = np.arctan(-spin[2] / np.hypot(spin[0], spin[1]))  # top outward positive
    return np.degrees(toe), np.degrees(camber)


def _jacobian(residual, h=1e-7):
    """Central differences with a fixed step (fsolve's own step scales with |x|, useless at
    a design solution of ~1e-17)."""

    def jac(x, t):
        return central_columns(lambda y: residual(y, t), x, h)

    return jac


def _sweep(residual, n_unknowns, pose, travel, spin0, side):
    """Continuation from the design outwards in both directions."""
    travel = np.asarray(travel, float)
    out = np.full((travel.size, 2), np.nan)
    order = np.argsort(np.abs(travel), kind="stable")
    x_pos = x_neg = np.zeros(n_unknowns)
    for i in order:
        x0 = x_pos if travel[i] >= 0 else x_neg
        # MINPACK's first trust region is 100 |x0| unless x0 == 0: snap round-off to zero
        x0 = np.where(np.abs(x0) < 1e-12, 0.0, x0)
        x, _, ier, msg = fsolve(
            residual,
            x0,
            args=(travel[i],),
            fprime=_jacobian(residual),
            xtol=1e-13,
            full_output=True,
        )
        # "no good progress" at the round-off floor is fine: the residual decides
        assert np.max(np.abs(residual(x, travel[i]))) < 1e-12, msg
        if travel[i] >= 0:
            x_pos = x
        if travel[i] <= 0:
            x_neg = x
        out[i] = _toe_camber(pose(x).apply(spin0), side)
    return out[:, 0], out[:, 1]


def macpherson(P: dict, travel, side: int = 1, spin0=None):
    """Toe and camber [deg] over ``travel`` [m] of a strut with points P (project frame, m):
    A, G (arm axis), B (ball), C (top mount), D (strut point on the knuckle), T, H, E."""
    A, G, B0, C, D0, T, H0, E0 = (np.asarray(P[k], float) for k in "AGBCDTHE")
    spin0 = np.array([0.0, side, 0.0]) if spin0 is None else np.asarray(spin0)
    u_arm = _unit(G - A)
    u0 = _unit(C - D0)
    e1, e2 = _perp(u0)
    L = np.linalg.norm(H0 - T)

    def pose(x):
        return Rotation.from_rotvec(x[1:4])

    def knuckle(x, p0):
        B = _about(B0, A, u_arm, x[0])
        return B + pose(x).apply(p0 - B0)

    def residual(x, t):
        R = pose(x)
        d = C - knuckle(x, D0)
        return [
            d @ R.apply(e1),
            d @ R.apply(e2),
            np.linalg.norm(knuckle(x, H0) - T) - L,
            knuckle(x, E0)[2] - E0[2] - t,
        ]

    return _sweep(residual, 4, pose, travel, spin0, side)


def double_wishbone(P: dict, travel, side: int = 1, spin0=None):
    """Toe and camber [deg] over ``travel`` [m] of a double wishbone with points P (project
    frame, m): LF, LR, UF, UR, BL, BU, T, H, E."""
    LF, LR, UF, UR, BL0, BU0, T, H0, E0 = (
        np.asarray(P[k], float) for k in ("LF", "LR", "UF", "UR", "BL", "BU", "T", "H", "E")
    )
    spin0 = np.array([0.0, side, 0.0]) if spin0 is None else np.asarray(spin0)
    ul, uu = _unit(LR - LF), _unit(UR - UF)
    L = np.linalg.norm(H0 - T)

    def pose(x):
        return Rotation.from_rotvec(x[2:5])

    def upright(x, p0):
        BL = _about(BL0, LF, ul, x[0])
        return BL + pose(x).apply(p0 - BL0)

    def residual(x, t):
        gap = upright(x, BU0) - _about(BU0, UF, uu, x[1])
        return [
            *gap,
            np.linalg.norm(upright(x, H0) - T) - L,
            upright(x, E0)[2] - E0[2] - t,
        ]

    return _sweep(residual, 5, pose, travel, spin0, side)


def five_link(P: dict, travel, side: int = 1, spin0=None):
    """Toe and camber [deg] over ``travel`` [m] of an upright held by five rods of fixed
    length (body point ``<r>C`` to upright point ``<r>U``; the tie rod T-H)."""
    spin0 = np.array([0.0, side, 0.0]) if spin0 is None else np.asarray(spin0)
    rods = [(P[f"{r}C"], P[f"{r}U"]) for r in ("L1", "L2", "U1", "U2")] + [(P["T"], P["H"])]
    rods = [(np.asarray(c, float), np.asarray(u, float)) for c, u in rods]
    E0 = np.asarray(P["E"], float)
    lengths = [np.linalg.norm(u - c) for c, u in rods]

    def pose(x):
        return Rotation.from_rotvec(x[3:6])

    def moved(x, p0):  # the upright turns about the wheel centre and translates
        return E0 + x[:3] + pose(x).apply(p0 - E0)

    def residual(x, t):
        r = [np.linalg.norm(moved(x, u) - c) - n for (c, u), n in zip(rods, lengths, strict=True)]
        return [*r, moved(x, E0)[2] - E0[2] - t]

    return _sweep(residual, 6, pose, travel, spin0, side)


def semi_trailing_arm(P: dict, travel, side: int = 1, spin0=None):
    """Toe and camber [deg] over ``travel`` [m] of a wheel carried by an arm turning about
    the axis PO-PI."""
    spin0 = np.array([0.0, side, 0.0]) if spin0 is None else np.asarray(spin0)
    PO, PI, E0 = (np.asarray(P[k], float) for k in ("PO", "PI", "E"))
    u = _unit(PI - PO)

    def pose(x):
        return Rotation.from_rotvec(x[0] * u)

    def residual(x, t):
        return [_about(E0, PO, u, x[0])[2] - E0[2] - t]

    return _sweep(residual, 1, pose, travel, spin0, side)
