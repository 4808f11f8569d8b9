"""Bump and rebound stops (``sus:bump_stop``): a one-sided, nonlinear axial element between two
points (e.g. the strut's top mount and a point on the damper tube: the damper's compression).

The stop touches when the points' distance ``L`` reaches the contact length ``Lc``: a bump
stop when ``L`` falls below it (deflection ``d = Lc - L``, it pushes the points apart), a
rebound stop when ``L`` exceeds it (``d = L - Lc``, it pulls them together). ``Lc`` is the
design distance minus (bump) or plus (rebound) the ``clearance``, fixed when the file is read
(a design variable that moves a point changes the clearance, not the stop).

The force-deflection curve is given as points (deflection [mm], force [N]) from ``(0, 0)``,
and interpolated by a monotone piecewise cubic (PCHIP: Fritsch-Butland slopes) with zero slope
at contact and the last segment's slope at the last point, extrapolated linearly beyond it:
``F`` is C1 everywhere (zero with zero slope up to contact), which Newton needs.

URDF::

    <sus:bump_stop name="jounce" type="bump" clearance="0.1">
      <sus:end_A link="strut_top" xyz="0 0 0"/>
      <sus:end_B link="strut" xyz="0 0 0.2"/>
      <sus:curve deflection_mm="0 5 10 20" force_N="0 300 1500 8000"/>
    </sus:bump_stop>
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from macpherson.elements.base import Attachment, BuildContext
from macpherson.elements.line import LineElementKind, read_ends
from macpherson.exceptions import FormatError

__all__ = [
    "BumpStopSpec",
    "BumpStopModel",
    "BumpStops",
    "STOP_TYPES",
    "check_stop_type",
    "check_curve",
    "curve_table",
    "curve",
]

STOP_TYPES = ("bump", "rebound")
_MM = 1e-3


def check_stop_type(stop: object, *, path: str, element: str) -> None:
    """Check a stop's ``type`` (one of :data:`STOP_TYPES`), as every reader of stops does.

    Args:
        stop: The type as written.
        path: File (for the message).
        element: The stop as the file names it (e.g. ``"sus:bump_stop 'jounce'"``).

    Raises:
        FormatError: one line naming the file, the stop, the value and the valid types.
    """
    if stop not in STOP_TYPES:
        raise FormatError(
            f"type = {stop!r} (valid: {', '.join(STOP_TYPES)})", path=path, element=element
        )


def _numbers(v) -> str:
    return "[" + ", ".join(f"{float(x):.12g}" for x in v) + "]"


def check_curve(deflection_mm, force_n, *, path: str, element: str) -> None:
    """Check a stop's force-deflection curve, as every reader of stops does: at least two
    points, from (0 mm, 0 N), deflections strictly increasing, forces never decreasing and
    the last above 0 N.

    Args:
        deflection_mm: Curve deflections [mm].
        force_n: Curve forces [N].
        path: File (for the message).
        element: The stop as the file names it (e.g. ``"bump_stops.jounce"``).

    Raises:
        FormatError: one line naming the file, the stop, the values and what is valid.
    """
    d, f = tuple(float(x) for x in deflection_mm), tuple(float(x) for x in force_n)
    curve_txt = f"deflection_mm = {_numbers(d)} and force_N = {_numbers(f)}"
    if len(d) < 2 or len(f) != len(d) or d[0] != 0.0 or f[0] != 0.0:
        raise FormatError(
            f"{curve_txt} must be two lists of the same length (at least 2) starting at 0 mm, 0 N",
            path=path,
            element=element,
        )
    if not all(b > a for a, b in zip(d, d[1:], strict=False)):
        raise FormatError(
            f"deflection_mm = {_numbers(d)} must increase strictly (valid: 0 < d1 < d2 < ... mm)",
            path=path,
            element=element,
        )
    if not all(b >= a for a, b in zip(f, f[1:], strict=False)) or not f[-1] > 0.0:
        raise FormatError(
            f"force_N = {_numbers(f)} must not decrease and must end above 0 N "
            "(valid: 0 <= f1 <= f2 <= ... N, the last > 0 N)",
            path=path,
            element=element,
        )


@dataclass(frozen=True)
class BumpStopSpec:
    """A stop as the description gives it (SI): ends on links ``link_a``/``link_b`` at
    link-local points [m], ``stop`` ``"bump"`` or ``"rebound"``, ``contact_length`` [m] (the
    ends' distance at contact), curve ``deflection`` [m] and ``force`` [N] (from 0, 0)."""

    name: str
    stop: str
    link_a: str
    point_a: tuple[float, float, float]
    link_b: str
    point_b: tuple[float, float, float]
    contact_length: float
    deflection: tuple[float, ...]
    force: tuple[float, ...]
    kind: str = "bump_stop"


@dataclass(frozen=True)
class BumpStopModel:
    """One stop in the model: ends ``a``, ``b``, ``sign`` +1 bump / -1 rebound, and the
    curve's knots (deflection [m], force [N])."""

    name: str
    a: Attachment
    b: Attachment
    sign: float
    contact_length: float
    deflection: tuple[float, ...]
    force: tuple[float, ...]


def _slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Knot slopes: 0 at contact, Fritsch-Butland weighted harmonic means inside (0 where
    the curve is flat on either side), the last secant at the last knot."""
    h = np.diff(x)
    s = np.diff(y) / h
    m = np.zeros(x.size)
    for k in range(1, x.size - 1):
        if s[k - 1] > 0.0 and s[k] > 0.0:
            w1, w2 = 2.0 * h[k] + h[k - 1], h[k] + 2.0 * h[k - 1]
            m[k] = (w1 + w2) / (w1 / s[k - 1] + w2 / s[k])
    m[-1] = s[-1]
    return m


def curve_table(deflection, force) -> np.ndarray:
    """Polynomial pieces (n + 2, 5) of the curve: rows ``[origin, a0, a1, a2, a3]`` with
    ``F = a0 + a1 s + a2 s^2 + a3 s^3``, ``s = d - origin``: before contact (zero), each
    knot interval, the linear extension beyond the last knot."""
    x, y = np.asarray(deflection, float), np.asarray(force, float)
    m = _slopes(x, y)
    rows = [[0.0, 0.0, 0.0, 0.0, 0.0]]
    for k in range(x.size - 1):
        h = x[k + 1] - x[k]
        s = (y[k + 1] - y[k]) / h
        rows.append(
            [
                x[k],
                y[k],
                m[k],
                (3.0 * s - 2.0 * m[k] - m[k + 1]) / h,
                (m[k] + m[k + 1] - 2.0 * s) / h**2,
            ]
        )
    rows.append([x[-1], y[-1], m[-1], 0.0, 0.0])
    return np.array(rows)


def _evaluate(knots: np.ndarray, table: np.ndarray, d: np.ndarray):
    """F and dF/dd at deflections ``d`` (..., n) for n curves: ``knots`` (n, K) padded with
    +inf, ``table`` (n, K + 1, 5) padded."""
    j = (d.real[..., None] >= knots).sum(axis=-1)  # (..., n): 0 before contact
    c = table[np.arange(table.shape[0]), j]  # (..., n, 5)
    s = d - c[..., 0]
    a1, a2, a3 = c[..., 2], c[..., 3], c[..., 4]
    f = c[..., 1] + s * (a1 + s * (a2 + s * a3))
    df = a1 + s * (2.0 * a2 + 3.0 * s * a3)
    return f, df


def curve(stop: BumpStopModel, deflection) -> tuple[np.ndarray, np.ndarray]:
    """Force [N] and stiffness [N/m] of one stop's curve at deflections [m] (any shape)."""
    d = np.asarray(deflection)
    table = curve_table(stop.deflection, stop.force)
    f, df = _evaluate(np.array([stop.deflection]), table[None], d.reshape(-1, 1))
    return f.reshape(d.shape), df.reshape(d.shape)


class BumpStops(LineElementKind):
    """Every bump and rebound stop of a model (batched)."""

    kind = "bump_stop"
    tag = "bump_stop"
    shape = "segment"
    group = "bump_stops"
    #: Attributes of the ``sus:`` elements this kind reads, and its children.
    attributes = {
        "bump_stop": ("name", "type", "clearance"),
        "end_A": ("link", "xyz"),
        "end_B": ("link", "xyz"),
        "curve": ("deflection_mm", "force_N"),
    }
    children = {"bump_stop": ("end_A", "end_B", "curve")}

    def __init__(self, instances: tuple, kernel, point) -> None:
        super().__init__(instances, kernel, point)
        st = self.instances
        width = max((len(s.deflection) for s in st), default=1)
        self.sign = np.array([s.sign for s in st])
        self.lc = np.array([s.contact_length for s in st])
        self.knots = np.full((self.n, width), np.inf)
        self.table = np.zeros((self.n, width + 1, 5))
        for i, s in enumerate(st):
            t = curve_table(s.deflection, s.force)
            self.knots[i, : len(s.deflection)] = s.deflection
            self.table[i, : t.shape[0]] = t
            self.table[i, t.shape[0] :] = t[-1]

    @classmethod
    def targets(cls, spec) -> set[str]:
        return {f"bump_stop:{s.name}:{e}" for s in cls.specs(spec) for e in "AB"}

    @classmethod
    def build(cls, ctx: BuildContext) -> tuple[BumpStopModel, ...]:
        att = ctx.attach
        return tuple(
            BumpStopModel(
                s.name,
                att(s.link_a, s.point_a, target=f"bump_stop:{s.name}:A"),
                att(s.link_b, s.point_b, target=f"bump_stop:{s.name}:B"),
                1.0 if s.stop == "bump" else -1.0,
                s.contact_length,
                s.deflection,
                s.force,
            )
            for s in cls.specs(ctx.spec)
        )

    def axial(self, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = self.sign * (self.lc - length)
        f, df = _evaluate(self.knots, self.table, d)
        return self.sign * f, -df

    @classmethod
    def read(cls, rd, el, ctx) -> BumpStopSpec:
        """A ``<sus:bump_stop>`` (``rd``: the format's reader; ``ctx``: its link and
        design-position look-ups, :class:`macpherson.description.urdf_format.ReadContext`).

        Raises:
            FormatError: unknown type, negative clearance, a curve that does not start at
                (0, 0), deflections not increasing, forces decreasing or all zero, ends on one
                link, ends less than ``ctx.min_length`` apart, a bump stop whose clearance is
                not shorter than the ends' distance.
        """
        name = rd.attr(el, "name", "<sus:bump_stop>")
        element = f"sus:bump_stop '{name}'"
        stop = el.get("type", "bump")
        check_stop_type(stop, path=rd.path, element=element)
        clearance = rd.number(el, "clearance", element, unit="m")
        if not clearance >= 0.0:
            raise rd.fail(f"clearance = {clearance!r} m must be >= 0 m", element)
        ends = read_ends(rd, ctx, el, element, ("end_A", "end_B"), "ends", "stop")
        c = rd.child(el, ctx.ns + "curve", element)
        raw_d = rd.attr(c, "deflection_mm", element)
        raw_f = rd.attr(c, "force_N", element)
        n = len(raw_d.split())
        d_mm = rd.floats(raw_d, n, "sus:curve deflection_mm", element)
        f_n = rd.floats(raw_f, n, "sus:curve force_N", element)
        check_curve(d_mm, f_n, path=rd.path, element=element)
        length = math.dist(ctx.point(*ends[0]), ctx.point(*ends[1]))
        if not length >= ctx.min_length:
            raise rd.fail(
                f"the ends are {length * 1e3:.4g} mm apart at the design position: a stop needs "
                f"them at least {ctx.min_length * 1e3:g} mm apart (line of action)",
                element,
            )
        if stop == "bump" and not clearance < length:
            raise rd.fail(
                f"clearance = {clearance!r} m must be below the ends' design distance "
                f"{length:.6g} m (valid: [0, {length:.6g}) m)",
                element,
            )
        contact = length - clearance if stop == "bump" else length + clearance
        return BumpStopSpec(
            name,
            stop,
            ends[0][0],
            ends[0][1],
            ends[1][0],
            ends[1][1],
            contact,
            tuple(v * _MM for v in d_mm),
            tuple(f_n),
        )
