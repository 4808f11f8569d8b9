"""Static HTML export: one self-contained page replaying a sweep offline.

:class:`SceneRecorder` records meshcat's drawing commands instead of sending them;
:func:`static_html` fills the page template (``template.html``, package data of
:mod:`macpherson.viewer`) with meshcat's JavaScript bundle and those commands; :func:`export_html`
writes it whole or not at all.
"""

from __future__ import annotations

import base64
import html
import json
import os
import string
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

import meshcat
import numpy as np
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.exceptions import OutputPathError, ViewerError
from macpherson.model.model import SuspensionModel
from macpherson.output.io import write_text_atomic
from macpherson.solve.sweep import SweepResult
from macpherson.viewer.animation import GHOST_COLOURS, GhostInput, show_sweep
from macpherson.viewer.geometry_ghost import GeometryGhost

__all__ = ["OVERLAY", "SceneRecorder", "page_html", "write_page", "static_html", "export_html"]

#: Characteristics shown in the static HTML's overlay, in that order.
OVERLAY = names(view="viewer")  # the registry's viewer overlay


class SceneRecorder:
    """A meshcat window that records the drawing commands instead of sending them.

    It keeps them as meshcat's server does (the last object, transform and properties of each
    path, and the last animation), so ``meshcat.Visualizer(window=SceneRecorder())`` builds a
    scene with no server; :meth:`commands` returns them packed (msgpack), in the order a
    viewer must replay them: the tree depth-first, then the animation.
    """

    def __init__(self):
        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.paths: list[str] = []  # every path that received an object, in order

    def send(self, command) -> None:
        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_animation":
            self.animation = packed
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
            self.paths.append(data["path"])
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "delete":  # pragma: no cover - not used by this module
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:  # pragma: no cover
            raise ViewerError(f"meshcat command '{kind}' cannot be recorded")

    def commands(self) -> list[bytes]:
        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def close(self) -> None:
        pass


def _meshcat_js() -> str:
    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:  # pragma: no cover - a broken meshcat install
        raise ViewerError(f"meshcat's viewer bundle {path} cannot be read: {exc}") from None


def _template() -> string.Template:
    """The page template (``$name`` placeholders: title, title_html, n, last, legend,
    meshcat_js, data)."""
    try:
        text = resources.files("macpherson.viewer").joinpath("template.html").read_text("utf-8")
    except OSError as exc:  # pragma: no cover - a broken install
        raise ViewerError(f"the viewer's page template cannot be read: {exc}") from None
    return string.Template(text)


def _overlay_values(result: SweepResult) -> list:
    rows = []
    for name in OVERLAY:
        if name in result.values:
            ch = CHARACTERISTICS[name]
            digits = 3 if ch.unit == "deg" else 1
            vals = np.asarray(result.values[name], float) * ch.factor
            rows.append([name, ch.unit, [round(float(v), 6) for v in vals], digits])
    return rows


def static_html(
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    title: str | None = None,
    geometry_ghosts: Mapping[str, GeometryGhost] | None = None,
) -> str:
    """Self-contained HTML page replaying the sweep (see :func:`export_html`)."""
    rec = SceneRecorder()
    vis = meshcat.Visualizer(window=rec)
    show_sweep(
        vis,
        model,
        result,
        fps=fps,
        ghosts=ghosts,
        ghost_scale=ghost_scale,
        geometry_ghosts=geometry_ghosts,
    )
    n = int(result.travel.size)
    title = title or (
        f"{model.spec.name}: {result.mode} sweep, {result.travel[0] * 1e3:+.0f} to "
        f"{result.travel[-1] * 1e3:+.0f} mm ({n} positions)"
    )
    travel_mm = [round(float(t) * 1e3, 6) for t in result.travel]
    legend = " ".join(
        f'<span style="color:#{GHOST_COLOURS[k % len(GHOST_COLOURS)]:06x}">&#9679;</span>'
        f" {html.escape(str(name))}"
        for k, name in enumerate(ghosts or {})
    )
    if legend and ghost_scale != 1.0:
        legend += f" (deviations &times;{ghost_scale:g})"
    if geometry_ghosts:
        legend += (" " if legend else "") + " ".join(
            f"{html.escape(str(name))} (translucent)" for name in geometry_ghosts
        )
    return page_html(
        rec,
        fps=fps,
        title=title,
        abscissa=("travel", "mm", travel_mm, 2),
        values=_overlay_values(result),
        legend=("ghosts: " + legend) if legend else "",
        extra={"travel_mm": travel_mm},
    )


def page_html(
    rec: SceneRecorder,
    *,
    fps: float,
    title: str,
    abscissa: tuple[str, str, list[float], int],
    values: list,
    legend: str = "",
    extra: Mapping[str, object] | None = None,
) -> str:
    """The self-contained page (``template.html``) of a recorded, animated scene.

    Args:
        rec: The recorder the scene and its animation were drawn into.
        fps: Frames per second of playback.
        title: Page title (plain text).
        abscissa: The frame's label, unit, value per frame and digits shown (the overlay's
            first row, e.g. ``("travel", "mm", [...], 2)``).
        values: Further overlay rows ``[name, unit, values per frame, digits]``.
        legend: HTML shown under the overlay's table (already escaped).
        extra: More entries of the page's embedded data (JSON values).

    Returns:
        The page.
    """
    n = len(abscissa[2])
    data = {
        "n_frames": n,
        "fps": float(fps),
        "abscissa": list(abscissa),
        "values": values,
        **dict(extra or {}),
        "commands": [base64.b64encode(c).decode("ascii") for c in rec.commands()],
    }
    # JSON inside a <script> element: no "</" may appear in it
    text = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    return _template().substitute(
        title=html.escape(title),
        title_html=html.escape(title),
        n=n,
        last=n - 1,
        legend=legend,
        meshcat_js=_meshcat_js(),
        data=text,
    )


def write_page(path: str | os.PathLike, text: str) -> Path:
    """Write a viewer page whole or not at all.

    Raises:
        ViewerError: the file cannot be written (a directory, a parent that is a file...).
    """
    path = Path(path)
    if path.is_dir():
        raise ViewerError(f"cannot write the viewer page to {path}: it is a directory")
    try:
        return write_text_atomic(path, text)
    except (OSError, OutputPathError) as exc:
        raise ViewerError(f"cannot write the viewer page to {path}: {exc}") from None


def export_html(
    path: str | os.PathLike,
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    title: str | None = None,
    geometry_ghosts: Mapping[str, GeometryGhost] | None = None,
) -> Path:
    """Write one HTML file that replays the sweep in a browser, offline.

    The file holds meshcat's JavaScript bundle and every drawing command (msgpack, base64) in
    the page itself, replayed synchronously in order when it loads; nothing is fetched. An
    overlay shows the travel and the toe, camber, caster, KPI, spring length and wheel load of
    the frame shown, with a slider and a play button. It is written whole or not at all.

    Args:
        path: Output file.
        model, result, fps, ghosts, ghost_scale: As :func:`animate_sweep`.
        title: Page title (default: model name, mode and travel range).
        geometry_ghosts: Other geometries drawn translucent (see :func:`animate_sweep`).

    Returns:
        The path written.

    Raises:
        ViewerError: bad arguments (see :func:`animate_sweep`), or the file cannot be written
            (a directory, a parent that is a file...).
    """
    text = static_html(
        model,
        result,
        fps=fps,
        ghosts=ghosts,
        ghost_scale=ghost_scale,
        title=title,
        geometry_ghosts=geometry_ghosts,
    )
    return write_page(path, text)
