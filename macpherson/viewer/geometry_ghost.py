"""Geometry ghosts: another geometry of the suspension (e.g. the initial design of a
``macpherson design`` run) drawn translucent beside the one shown, moving over its own sweep.

Nodes (relative to the visualizer, under :data:`~macpherson.viewer.scene.ROOT`)::

    suspension/geometry_ghosts/<name>/links/<link>        link frame (children <i>: visuals)
    suspension/geometry_ghosts/<name>/hardpoints/<point>  hardpoint (translation only)

The ghost's sweep must have the travel positions of the one shown (frame ``i`` is position
``i`` for both).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from macpherson.exceptions import ViewerError
from macpherson.model.model import SuspensionModel
from macpherson.solve.sweep import SweepResult
from macpherson.viewer.scene import ROOT, frame_transforms, node_path, safe_name
from macpherson.viewer.shapes import hardpoint_sphere, visual_object

__all__ = [
    "GEOMETRY_GHOST_OPACITY",
    "GeometryGhost",
    "geometry_ghost_paths",
    "geometry_ghost_transforms",
    "build_geometry_ghosts",
]

#: A geometry ghost: its model and its sweep over the shown sweep's travel positions.
GeometryGhost = tuple[SuspensionModel, SweepResult]
#: Opacity of a geometry ghost's links and hardpoints.
GEOMETRY_GHOST_OPACITY = 0.3


def _root(name: str) -> str:
    return node_path("geometry_ghosts", safe_name(name))


def _own(path: str, name: str) -> str | None:
    """The ghost's node for a node of :func:`frame_transforms` (links and hardpoints)."""
    for group in ("links", "hardpoints"):
        prefix = node_path(group) + "/"
        if path.startswith(prefix):
            return f"{_root(name)}/{group}/{path[len(prefix) :]}"
    return None


def geometry_ghost_paths(ghosts: Mapping[str, GeometryGhost]) -> list[str]:
    """The moving nodes of the ghosts (their links and hardpoints), in drawing order."""
    out = []
    for name, (gm, _) in ghosts.items():
        out += [p for p in map(lambda q: _own(q, name), frame_transforms(gm, None, gm.q0)) if p]
    return out


def geometry_ghost_transforms(
    result: SweepResult, ghosts: Mapping[str, GeometryGhost]
) -> dict[str, np.ndarray]:
    """Transforms (n, 4, 4) of every ghost node over the sweep ``result`` is shown with.

    Raises:
        ViewerError: a ghost that is not a (model, sweep) pair, or whose sweep has other
            travel positions than ``result``.
    """
    out: dict[str, np.ndarray] = {}
    for name, g in ghosts.items():
        if not (isinstance(g, tuple) and len(g) == 2 and isinstance(g[1], SweepResult)):
            raise ViewerError(f"geometry ghost '{name}': expected (model, sweep), got {g!r:.60}")
        gm, gr = g
        travel = np.asarray(result.travel)
        if gr.travel.shape != travel.shape or not np.allclose(gr.travel, travel, atol=1e-12):
            raise ViewerError(
                f"geometry ghost '{name}': its sweep has other travel positions than the one shown"
            )
        data = gm.model.createData()
        frames = [frame_transforms(gm, data, q) for q in gr.q]
        for path in frames[0]:
            own = _own(path, name)
            if own is not None:
                out[own] = np.stack([f[path] for f in frames])
    return out


def build_geometry_ghosts(vis, ghosts: Mapping[str, GeometryGhost]) -> None:
    """Draw every ghost's link visuals and hardpoints translucent
    (:data:`GEOMETRY_GHOST_OPACITY`), placed by :func:`geometry_ghost_transforms`."""
    for name, (gm, _) in ghosts.items():
        root = vis[ROOT]["geometry_ghosts"][safe_name(name)]
        for link in gm.spec.links:
            node = root["links"][safe_name(link.name)]
            for i, visual in enumerate(link.visuals):
                geom, mat, t = visual_object(visual, opacity=GEOMETRY_GHOST_OPACITY)
                node[str(i)].set_object(geom, mat)
                node[str(i)].set_transform(t)
        sphere, mat = hardpoint_sphere(opacity=GEOMETRY_GHOST_OPACITY)
        for hp in gm.spec.hardpoints:
            root["hardpoints"][safe_name(hp.name)]["point"].set_object(sphere, mat)
