"""Static HTML export of an axle event: one self-contained page replaying it offline.

The scene is :mod:`macpherson.viewer.axle_scene`'s, recorded by
:class:`~macpherson.viewer.static_html.SceneRecorder` into the single-corner viewer's page
(:func:`~macpherson.viewer.static_html.page_html`): one animation frame per event step, the
overlay showing the step's event value with its unit, both wheels' travel, toe, camber and
load and the axle keys (a load event: the legend names its arrows' load and scale), a slider
and a play button. Nothing is fetched.
"""

from __future__ import annotations

import html
import math
import os
from pathlib import Path

import meshcat

from macpherson.axle.events import AxleEvent
from macpherson.axle.model import AxleModel
from macpherson.viewer.axle_loads import load_label
from macpherson.viewer.axle_scene import SIDES, show_axle_event
from macpherson.viewer.static_html import SceneRecorder, page_html, write_page

__all__ = ["ABSCISSA_LABELS", "OVERLAY_KEYS", "axle_html", "export_axle_html"]

#: The overlay's first row of each abscissa key: (label, unit, digits).
ABSCISSA_LABELS = {
    "travel_mm": ("travel", "mm", 1),
    "roll_deg": ("roll", "deg", 2),
    "rack_travel_mm": ("rack travel", "mm", 1),
    "load_N": ("load", "N", 0),
    "load_Nm": ("load", "N m", 0),
}
#: Per-wheel rows of the overlay: (JSON key of a side, label, unit, digits).
_WHEEL_ROWS = (
    ("toe_deg", "toe", "deg", 3),
    ("camber_deg", "camber", "deg", 3),
    ("wheel_load_N", "wheel load", "N", 0),
)
#: Axle keys of the overlay (those the event has), with their label, unit and digits.
OVERLAY_KEYS = (
    ("total_toe_deg", "total toe", "deg", 3),
    ("cross_camber_deg", "cross camber", "deg", 3),
    ("steer_left_deg", "steer left", "deg", 2),
    ("steer_right_deg", "steer right", "deg", 2),
    ("roll_moment_Nm", "roll moment", "N m", 0),
    ("bar_torque_Nm", "bar torque", "N m", 1),
)


def _finite(values) -> list[float] | None:
    """The row's values, or None when one is missing or not finite (the row is left out)."""
    if any(v is None or not math.isfinite(float(v)) for v in values):
        return None
    return [round(float(v), 6) for v in values]


def _rows(ev: AxleEvent, d: dict, bar: bool) -> list:
    rows = []
    for i, side in enumerate(SIDES):
        rows.append(
            [f"travel {side}", "mm", [round(float(t) * 1e3, 6) for t in ev.travel[:, i]], 1]
        )
    for key, label, unit, digits in _WHEEL_ROWS:
        for side in SIDES:
            vals = _finite(d[side].get(key, [None]))
            if vals is not None:
                rows.append([f"{label} {side}", unit, vals, digits])
    for key, label, unit, digits in OVERLAY_KEYS:
        if key in d and (bar or key != "bar_torque_Nm"):
            vals = _finite(d[key])
            if vals is not None:
                rows.append([label, unit, vals, digits])
    return rows


def axle_html(
    am: AxleModel,
    ev: AxleEvent,
    *,
    fps: float = 5.0,
    title: str | None = None,
    labels: bool = True,
) -> str:
    """Self-contained HTML page replaying the axle event (see :func:`export_axle_html`)."""
    rec = SceneRecorder()
    show_axle_event(meshcat.Visualizer(window=rec), am, ev, fps=fps, labels=labels)
    d = ev.to_dict()
    label, unit, digits = ABSCISSA_LABELS[ev.abscissa]
    x = [round(float(v), 6) for v in d[ev.abscissa]]
    n = len(x)
    bar = "no bar" if not am.has_bar else "with its anti-roll bar"
    title = title or (
        f"{am.spec.name}: {ev.event} event, {ev.mode} mode, {bar}, {label} {x[0]:+g} to "
        f"{x[-1]:+g} {unit} ({n} steps)"
    )
    return page_html(
        rec,
        fps=fps,
        title=title,
        abscissa=(label, unit, x, digits),
        values=_rows(ev, d, am.has_bar),
        legend="body fixed (K&amp;C rig); left = the mirrored corner; toe-in, camber "
        "top-out positive each side; cross = left - right"
        + (f"; arrows: {html.escape(load_label(ev))}" if ev.event == "load" else ""),
        extra={"event": ev.event, "abscissa_key": ev.abscissa},
    )


def export_axle_html(
    path: str | os.PathLike,
    am: AxleModel,
    ev: AxleEvent,
    *,
    fps: float = 5.0,
    title: str | None = None,
    labels: bool = True,
) -> Path:
    """Write one HTML file that replays an axle event in a browser, offline: frame ``i`` is
    step ``i`` of the event; written whole or not at all.

    Args:
        path: Output file.
        am: The axle the event was run on.
        ev: The event (:func:`~macpherson.axle.events.axle_event`).
        fps: Event steps per second of playback.
        title: Page title (default: axle, event, mode, bar and range).
        labels: Draw the hardpoint names.

    Returns:
        The path written.

    Raises:
        ViewerError: an event without configurations or of another axle or mode, a bad
            ``fps``, or the file cannot be written (a directory, a parent that is a file...).
    """
    return write_page(path, axle_html(am, ev, fps=fps, title=title, labels=labels))
