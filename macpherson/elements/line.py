"""Two-point axial force elements (springs, bump and rebound stops): the shared batched
kinematics of a line of action between attachment points A and B.

An axial element carries a force ``f(L)`` along ``n = (p_B - p_A)/L`` (positive pushes the
points apart: ``f n`` on B, ``-f n`` on A). Its own stiffness in the tangent is
``K_s = f'(L) n n^T + f/L (I - n n^T)`` (axial plus geometric), sandwiched between the
relative point Jacobian ``J_B - J_A``; the moment arms and the motion of the twists are the
assembly's (the points' forces enter them).
"""

from __future__ import annotations

import numpy as np

from macpherson.elements.base import I3, ElementKind, Primitive, Workspace, sandwich

__all__ = ["LineData", "LineElementKind", "read_ends"]


class LineData:
    """Per-call data of an axial kind: unit direction ``n`` (..., n, 3), length ``length``
    (...,  n) [m], axial force ``force`` (..., n) [N] and its slope ``slope`` = df/dL
    (..., n) [N/m]."""

    __slots__ = ("n", "length", "force", "slope")

    def __init__(self, n, length, force, slope) -> None:
        self.n, self.length, self.force, self.slope = n, length, force, slope


class LineElementKind(ElementKind):
    """Base of the axial kinds: the instances have attachments ``a`` and ``b``; a subclass
    gives :meth:`axial` (force and slope against the length)."""

    role = "point_force"
    #: Viewer shape and folder of the instances.
    shape = "segment"
    group = "elements"

    def __init__(self, instances: tuple, kernel, point) -> None:
        super().__init__(instances, kernel, point)
        self.a = np.array([point(s.a) for s in self.instances], dtype=int)
        self.b = np.array([point(s.b) for s in self.instances], dtype=int)
        self._incidence = None

    def _signed(self, n_points: int) -> np.ndarray:
        """(n_points, n): +1 at each instance's point B, -1 at its point A (built on first
        use, when every point is registered)."""
        if self._incidence is None or self._incidence.shape[0] != n_points:
            inc = np.zeros((n_points, self.n))
            inc[self.b, np.arange(self.n)] = 1.0
            inc[self.a, np.arange(self.n)] = -1.0
            self._incidence = inc
        return self._incidence

    def axial(self, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axial force [N] (positive pushes apart) and its derivative d f/d L [N/m] at
        lengths (..., n) [m] (real or complex)."""
        raise NotImplementedError

    def calc(self, ws: Workspace) -> LineData:
        p, sa, sb = ws.p, self.a, self.b
        d = p.take(sb, axis=-2) - p.take(sa, axis=-2)
        length = np.sqrt((d * d).sum(axis=-1))  # (..., n)
        n = d / length[..., None]
        force, slope = self.axial(length)
        fb = force[..., None] * n
        he = ws.he
        if he.ndim == 2:  # one configuration: one product (exact: +-1 and zeros)
            he += self._signed(he.shape[0]) @ fb
        else:  # a batch: two scatters are cheaper than the product
            he[..., sb, :] += fb
            he[..., sa, :] -= fb
        return LineData(n, length, force, slope)

    def calc_diff(self, ws: Workspace, data: LineData, k: np.ndarray) -> None:
        n = data.n
        nn = n[..., :, None] * n[..., None, :]
        ks = data.slope[..., None, None] * nn + (data.force / data.length)[..., None, None] * (
            I3 - nn
        )
        jp = ws.jp
        dj = jp.take(self.b, axis=-3) - jp.take(self.a, axis=-3)
        k -= sandwich(ws.row_side(dj), ks, dj)

    def primitives(self) -> tuple[Primitive, ...]:
        return tuple(Primitive(self.group, s.name, self.shape, (s.a, s.b)) for s in self.instances)


def read_ends(rd, ctx, el, element: str, tags: tuple[str, str], word: str, kind: str) -> list:
    """The two ends ``[(link, point [m]), (link, point)]`` of a two-point element's URDF tag
    ``el``: its children ``tags`` (each ``link`` and ``xyz``), on two different links.

    Args:
        rd, ctx: The URDF reader and the build context of ``read``.
        el: The element's tag; ``element`` names it in messages.
        tags: The two children's names (``("seat_A", "seat_B")``).
        word, kind: How messages call the ends and the element (``"seats"``, ``"spring"``).

    Raises:
        FormatError: a missing child or attribute, an unknown link, both ends on one link.
    """
    ends = []
    for tag in tags:
        e = rd.child(el, ctx.ns + tag, element)
        ends.append(
            (
                ctx.need_link(rd.attr(e, "link", element), element),
                rd.point(e.get("xyz", "0 0 0"), f"sus:{tag} xyz", element),
            )
        )
    if ends[0][0] == ends[1][0]:
        raise rd.fail(
            f"both {word} are on link '{ends[0][0]}': a {kind} joins two different links",
            element,
        )
    return ends
