"""Sweep animation of the scene, and the tolerance-envelope ghost wheels.

Driven by the configurations of a :class:`~macpherson.solve.sweep.SweepResult`: one animation
frame per travel position, frame ``i`` showing position ``i``. Ghosts (e.g. the +-3 sigma
variants, or Monte Carlo samples, swept over the same travel grid) are drawn as coloured,
semi-transparent tyre outlines under ``suspension/ghosts/<name>``, moving with their wheel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation

from macpherson.exceptions import ViewerError
from macpherson.model.model import SuspensionModel
from macpherson.solve.sweep import SweepResult
from macpherson.viewer.geometry_ghost import (
    GeometryGhost,
    build_geometry_ghosts,
    geometry_ghost_transforms,
)
from macpherson.viewer.scene import ROOT, build_scene, frame_transforms, node_path, safe_name

__all__ = [
    "GhostInput",
    "GHOST_COLOURS",
    "check_fps",
    "check_sweep",
    "ghost_transforms",
    "configuration_transforms",
    "sweep_transforms",
    "animate_transforms",
    "animate_sweep",
    "show_sweep",
]

#: A ghost (tolerance-envelope) configuration set: a sweep or an (n, nq) array of
#: configurations of the nominal model, or either of them paired with the model they belong to
#: (needed when that model differs in structure, e.g. has parameter joints).
GhostInput = SweepResult | np.ndarray | tuple[SuspensionModel, SweepResult | np.ndarray]

#: Colours of the ghosts, in the order they are given (cycled).
GHOST_COLOURS = (0xE53935, 0x1E88E5, 0x43A047, 0xFB8C00, 0x8E24AA, 0x00897B)


def check_fps(fps: float) -> float:
    """Validated playback rate.

    Args:
        fps: Frames (travel positions) per second.

    Returns:
        ``fps`` as a float.

    Raises:
        ViewerError: not a positive finite number.
    """
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise ViewerError(f"fps = {fps} must be a positive number of frames per second")
    return fps


def check_sweep(model: SuspensionModel, result: SweepResult) -> int:
    """Check that ``result`` is a non-empty sweep of ``model``.

    Args:
        model: The suspension.
        result: Its sweep.

    Returns:
        The number of travel positions.

    Raises:
        ViewerError: an empty sweep, or configurations of another model (or mode).
    """
    q = np.asarray(result.q)
    n = int(np.asarray(result.travel).size)
    if n == 0 or q.ndim != 2 or q.shape[0] == 0:
        raise ViewerError("the sweep has no travel positions: nothing to animate")
    if q.shape != (n, model.model.nq):
        raise ViewerError(
            f"the sweep's configurations have shape {q.shape}, expected ({n}, "
            f"{model.model.nq}) for {n} positions of this model ({model.mode} mode)"
        )
    return n


def _ghost_sets(
    model: SuspensionModel, result: SweepResult, ghosts: Mapping[str, GhostInput] | None
) -> list[tuple[str, SuspensionModel, np.ndarray]]:
    """Validated (name, model, q (n, nq)) of each ghost."""
    out = []
    n = result.travel.size
    used: set[str] = set()
    for name, g in (ghosts or {}).items():
        gm, g = g if isinstance(g, tuple) else (model, g)
        if isinstance(g, SweepResult):
            if g.travel.shape != result.travel.shape or not np.allclose(
                g.travel, result.travel, rtol=0.0, atol=1e-9
            ):
                raise ViewerError(
                    f"ghost '{name}': its sweep has other travel positions than the nominal "
                    f"one ({g.travel.size} vs {n}); sweep it over the same grid"
                )
            q = np.asarray(g.q, float)
        else:
            q = np.asarray(g, float)
        if q.shape != (n, gm.model.nq):
            raise ViewerError(
                f"ghost '{name}': configurations of shape {q.shape}, expected ({n}, "
                f"{gm.model.nq}) (one per travel position of the nominal sweep)"
            )
        if safe_name(name) in used:
            raise ViewerError(f"ghost '{name}': two ghosts have the same name")
        used.add(safe_name(name))
        out.append((str(name), gm, q))
    return out


def _wheel_placement(model: SuspensionModel, data, q: np.ndarray) -> pin.SE3:
    pin.forwardKinematics(model.model, data, np.asarray(q, float))
    j, m = model.link_frames[model.spec.wheel.link]
    return data.oMi[j] * m


def ghost_transforms(
    model: SuspensionModel,
    result: SweepResult,
    ghosts: Mapping[str, GhostInput],
    *,
    scale: float = 1.0,
) -> dict[str, np.ndarray]:
    """Transforms (n, 4, 4) of the ghost wheels over the sweep: node
    ``suspension/ghosts/<name>`` is the wheel link frame of that ghost at position ``i``.

    Args:
        model: The nominal suspension.
        result: The nominal sweep.
        ghosts: Name -> configurations (:data:`GhostInput`), one per travel position.
        scale: Magnification of each ghost's deviation from the nominal wheel (the relative
            placement ``M`` becomes ``exp(scale * log(M))``); 1 draws it true to size.

    Raises:
        ViewerError: a ghost on another travel grid, of the wrong shape, or a bad ``scale``.
    """
    scale = float(scale)
    if not (math.isfinite(scale) and scale > 0):
        raise ViewerError(f"ghost scale = {scale} must be a positive number")
    data = model.model.createData()
    nominal = [_wheel_placement(model, data, q) for q in result.q]
    out = {}
    for name, gm, qs in _ghost_sets(model, result, ghosts):
        gd = gm.model.createData()
        mats = []
        for nom, q in zip(nominal, qs, strict=True):
            g = _wheel_placement(gm, gd, q)
            if scale != 1.0:
                g = nom * pin.exp6(scale * pin.log6(nom.actInv(g)))
            mats.append(g.homogeneous)
        out[node_path("ghosts", safe_name(name))] = np.stack(mats)
    return out


def _tyre_cage(model: SuspensionModel) -> np.ndarray:
    """Line segments (3, 2k) of a tyre outline in the wheel link frame: both sidewall circles
    of the tyre radius and the tread lines joining them."""
    _, m = model.link_frames[model.spec.wheel.link]
    spin = m.rotation.T @ model.spin_axis  # in the wheel link frame; centre = its origin
    width = 0.2
    for v in model.spec.link(model.spec.wheel.link).visuals:
        if v.kind == "cylinder":
            width = float(v.size[1])
            break
    a = np.cross(spin, [0.0, 0.0, 1.0] if abs(spin[2]) < 0.9 else [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(spin, a)
    phi = np.linspace(0.0, 2.0 * np.pi, 49)
    ring = model.tyre_radius * (np.outer(np.cos(phi), a) + np.outer(np.sin(phi), b))
    segs = []
    for side in (-0.5, 0.5):
        pts = ring + side * width * spin
        segs += [pts[:-1], pts[1:]]
    starts = np.concatenate([segs[0], segs[2], ring[:-1:4] - 0.5 * width * spin])
    ends = np.concatenate([segs[1], segs[3], ring[:-1:4] + 0.5 * width * spin])
    return np.stack([starts, ends], axis=1).reshape(-1, 3).T


def _build_ghosts(vis, model: SuspensionModel, names: list[str]) -> None:
    cage = mg.PointsGeometry(_tyre_cage(model).astype(np.float32))
    opacity = float(np.clip(3.0 / max(len(names), 1), 0.15, 0.9))
    for k, name in enumerate(names):
        colour = GHOST_COLOURS[k % len(GHOST_COLOURS)]
        mat = mg.LineBasicMaterial(color=colour, opacity=opacity, transparent=True)
        vis[ROOT]["ghosts"][safe_name(name)].set_object(mg.LineSegments(cage, mat))


def _decompose(m: np.ndarray) -> tuple[list, list, list]:
    """Position, quaternion (x, y, z, w) and scale of ``m = T R S``."""
    scale = np.linalg.norm(m[:3, :3], axis=0)
    r = m[:3, :3] / np.where(scale > 0, scale, 1.0)
    quat = pin.Quaternion(r).normalized()
    return m[:3, 3].tolist(), [quat.x, quat.y, quat.z, quat.w], scale.tolist()


def configuration_transforms(
    model: SuspensionModel, qs: np.ndarray, *, root: str = ROOT
) -> dict[str, np.ndarray]:
    """:func:`frame_transforms` over configurations ``qs`` (n, nq): node path -> (n, 4, 4),
    row ``i`` at ``qs[i]`` (nodes under ``root``)."""
    data = model.model.createData()
    frames = [frame_transforms(model, data, q, root=root) for q in qs]
    return {p: np.stack([f[p] for f in frames]) for p in frames[0]}


def sweep_transforms(model: SuspensionModel, result: SweepResult) -> dict[str, np.ndarray]:
    """:func:`frame_transforms` over a sweep: node path -> (n, 4, 4), row ``i`` at
    ``result.q[i]``."""
    return configuration_transforms(model, result.q)


def animate_transforms(
    vis: meshcat.Visualizer, moving: Mapping[str, np.ndarray], *, fps: float = 30.0
) -> Animation:
    """Animate nodes of a scene: node path -> transforms (n, 4, 4), frame ``i`` (time
    ``i / fps``) showing row ``i`` of each.

    Each moving node gets a position and a quaternion track (and a scale track where its length
    changes: spring, axes); nodes that do not move are only placed. The animation is loaded
    paused (``vis.set_animation(anim, play=False)``) and the scene shows frame 0.

    Args:
        vis: The visualizer the nodes were drawn in.
        moving: Node path -> transforms (n, 4, 4), the same ``n`` for all.
        fps: Frames per second of playback.

    Returns:
        The meshcat animation that was sent.

    Raises:
        ViewerError: a bad ``fps``.
    """
    fps = check_fps(fps)
    anim = Animation(default_framerate=fps)
    for path, mats in moving.items():
        vis[path].set_transform(mats[0])
        if np.allclose(mats, mats[0], rtol=0.0, atol=1e-12):
            continue  # fixed to the chassis
        decomposed = [_decompose(m) for m in mats]
        scaled = any(not np.allclose(s, 1.0, rtol=0.0, atol=1e-12) for _, _, s in decomposed)
        prev = None
        for i, (pos, quat, scale) in enumerate(decomposed):
            if prev is not None and np.dot(prev, quat) < 0.0:
                quat = [-c for c in quat]  # keep the sign continuous for interpolation
            prev = quat
            frame = anim.at_frame(vis, i)[path]
            frame.set_property("position", "vector3", pos)
            frame.set_property("quaternion", "quaternion", quat)
            if scaled:
                frame.set_property("scale", "vector3", scale)
    vis.set_animation(anim, play=False)
    return anim


def animate_sweep(
    vis: meshcat.Visualizer,
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    geometry_ghosts: Mapping[str, GeometryGhost] | None = None,
) -> Animation:
    """Animate the scene of :func:`build_scene` over a sweep: frame ``i`` is travel position
    ``i`` (time ``i / fps``), for every node that moves.

    Each moving node gets a position and a quaternion track (and a scale track where its length
    changes: spring, axes); nodes that do not move are only placed. The animation is loaded
    paused (``vis.set_animation(anim, play=False)``) and the scene shows frame 0.

    Args:
        vis: The visualizer.
        model: The suspension the sweep was made with.
        result: The sweep.
        fps: Frames (travel positions) per second of playback.
        ghosts: Tolerance envelope: name -> configurations (:data:`GhostInput`: e.g. the sweeps
            of the +-3 sigma variants, or of Monte Carlo samples, over the same travel grid),
            each drawn as a coloured, semi-transparent tyre outline moving with the wheel.
        ghost_scale: Magnification of the ghosts' deviations from the nominal wheel (see
            :func:`ghost_transforms`); 1 is true to size.
        geometry_ghosts: Other geometries drawn translucent, name -> (model, sweep over the
            same travel positions) (:mod:`macpherson.viewer.geometry_ghost`), e.g. the
            initial design beside the optimal one.

    Returns:
        The meshcat animation that was sent.

    Raises:
        ViewerError: an empty sweep, a sweep of another model, a ghost on another travel grid or
            of the wrong size, a bad ``fps``.
    """
    fps = check_fps(fps)
    check_sweep(model, result)
    moving = sweep_transforms(model, result)
    if ghosts:
        ghost_mats = ghost_transforms(model, result, ghosts, scale=ghost_scale)
        _build_ghosts(vis, model, list(ghosts))
        moving.update(ghost_mats)
    if geometry_ghosts:
        moving.update(geometry_ghost_transforms(result, geometry_ghosts))
        build_geometry_ghosts(vis, geometry_ghosts)
    return animate_transforms(vis, moving, fps=fps)


def show_sweep(
    vis: meshcat.Visualizer,
    model: SuspensionModel,
    result: SweepResult,
    *,
    fps: float = 30.0,
    ghosts: Mapping[str, GhostInput] | None = None,
    ghost_scale: float = 1.0,
    labels: bool = True,
    geometry_ghosts: Mapping[str, GeometryGhost] | None = None,
) -> Animation:
    """:func:`build_scene` then :func:`animate_sweep` (arguments as there)."""
    fps = check_fps(fps)
    check_sweep(model, result)
    ghost_transforms(model, result, ghosts or {}, scale=ghost_scale)  # fail before drawing
    geometry_ghost_transforms(result, geometry_ghosts or {})
    build_scene(vis, model, labels=labels)
    return animate_sweep(
        vis,
        model,
        result,
        fps=fps,
        ghosts=ghosts,
        ghost_scale=ghost_scale,
        geometry_ghosts=geometry_ghosts,
    )
