"""Plausibility checks of a hardpoint table against its template (issue 14, item 6).

A table that cannot describe a real corner is refused (:class:`FormatError`); one that is
possible but unusual gets a :class:`HardpointWarning`. The thresholds:

* lengths that look like the wrong unit: every coordinate within 10 mm of the origin in a
  mm file (metres written as mm), or any beyond 10 m (mm written as metres): refused;
* the wheel centre must be outboard of every body point for the declared side, and on that
  side of the centre line (a frame or side mix-up otherwise): refused;
* spring seats closer than 1 mm: refused; a spring in tension at design: warning;
* tyre radius outside 0.1-1.0 m: refused (a unit slip); outside 0.15-0.6 m: warning;
* design caster (from the template's steer-axis points) below -1 deg: warning (an ISO 8855
  table declared as ``frame = "project"`` flips x).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from macpherson.description.hardpoints import HardpointTable, design_free_length
from macpherson.exceptions import FormatError

__all__ = ["HardpointWarning", "check_table", "TYRE_RADIUS_RANGE"]

#: Tyre radii [m] accepted without a warning.
TYRE_RADIUS_RANGE = (0.15, 0.6)
_TYRE_REFUSE = (0.1, 1.0)


class HardpointWarning(UserWarning):
    """A hardpoint table is possible but unusual (the message says what and why)."""


def _mm(v) -> str:
    return "[" + ", ".join(f"{x * 1e3:.1f}" for x in np.asarray(v)) + "] mm"


def check_table(table: HardpointTable, template) -> None:
    """Refuse or warn about implausible geometry (see the module docstring).

    Args:
        table: The table, project frame, SI.
        template: Its :class:`~macpherson.description.templates.base.Template`.

    Raises:
        FormatError: the table cannot describe a real corner.
    """
    path = table.path
    pts = {p.name: table.point(p.name) for p in template.points}
    extent = max(float(np.max(np.abs(p))) for p in pts.values())
    if table.unit == "mm" and extent < 0.01:
        raise FormatError(
            f"all coordinates are within {extent * 1e3:.3g} mm of the origin: they look like "
            'metres in a mm file (write unit = "m" or give mm; valid extent 10 mm - 10 m)',
            path=path,
            element="unit",
        )
    if extent > 10.0:
        worst = max(pts, key=lambda k: float(np.max(np.abs(pts[k]))))
        raise FormatError(
            f"{worst} is {extent:.4g} m from the origin: it looks like mm in a metre file "
            f'(unit = "{table.unit}"; valid extent 10 mm - 10 m)',
            path=path,
            element=f"hardpoints.{worst}" if "." not in worst else worst,
        )
    side, word = table.side, ("right" if table.side > 0 else "left")
    e = table.wheel.centre
    if side * e[1] <= 0:
        raise FormatError(
            f"wheel centre y = {e[1] * 1e3:.1f} mm is not on the {word} of the centre line "
            f"(project frame, frame = '{table.source_frame}'): frame or side mix-up? (valid: "
            f"{'y > 0' if side > 0 else 'y < 0'} in the project frame for side = '{word}')",
            path=path,
            element="wheel.centre",
        )
    for name, p in template.chassis_points(table).items():
        if side * (e[1] - p[1]) <= 0:
            raise FormatError(
                f"wheel centre {_mm(e)} is inboard of body point {name} {_mm(p)} for side = "
                f"'{word}' (project frame): frame or side mix-up? (valid: the wheel centre "
                "outboard of every body point)",
                path=path,
                element="wheel.centre",
            )
    if table.spring is not None:
        gap = float(np.linalg.norm(table.spring.upper - table.spring.lower))
        if gap < 1e-3:
            raise FormatError(
                f"spring seats upper {_mm(table.spring.upper)} and lower "
                f"{_mm(table.spring.lower)} coincide ({gap * 1e3:.3g} mm apart; valid: >= 1 mm)",
                path=path,
                element="spring.lower",
            )
        free = design_free_length(table.spring)
        if free < gap:
            warnings.warn(
                f"{path}, spring: free length {free * 1e3:.1f} mm is shorter than the design "
                f"seat distance {gap * 1e3:.1f} mm: the spring pulls at design "
                f"({table.spring.rate * (free - gap):.0f} N), the wheel load there is negative",
                HardpointWarning,
                stacklevel=2,
            )
    r = table.wheel.tyre_radius
    lo, hi = TYRE_RADIUS_RANGE
    if not _TYRE_REFUSE[0] <= r <= _TYRE_REFUSE[1]:
        raise FormatError(
            f"tyre_radius = {r * 1e3:.6g} mm is not a road tyre's (valid {lo * 1e3:.0f}-"
            f"{hi * 1e3:.0f} mm; refused outside {_TYRE_REFUSE[0] * 1e3:.0f}-"
            f"{_TYRE_REFUSE[1] * 1e3:.0f} mm): a unit slip?",
            path=path,
            element="wheel.tyre_radius",
        )
    if not lo <= r <= hi:
        warnings.warn(
            f"{path}, wheel.tyre_radius: {r * 1e3:.6g} mm is outside the usual "
            f"{lo * 1e3:.0f}-{hi * 1e3:.0f} mm",
            HardpointWarning,
            stacklevel=2,
        )
    if template.kingpin is not None:
        lower, upper = (pts[k] for k in template.kingpin)
        k = upper - lower
        caster = math.degrees(math.atan2(k[0], k[2]))
        if caster < -1.0:
            warnings.warn(
                f"{path}: design caster {caster:.2f} deg (steer axis {template.kingpin[0]}->"
                f"{template.kingpin[1]}) is negative: is x forward (frame = 'iso8855') in a "
                f"file declared frame = '{table.source_frame}'?",
                HardpointWarning,
                stacklevel=2,
            )
