"""Browser viewer: a meshcat scene of a suspension, animated over a wheel-travel sweep.

Modules, one concept each:

* :mod:`~macpherson.viewer.shapes`: the meshcat shapes and placements scenes are made of;
* :mod:`~macpherson.viewer.scene`: what to draw of a suspension and where (:func:`build_scene`,
  :func:`display`, :func:`frame_transforms`, :func:`node_paths`);
* :mod:`~macpherson.viewer.animation`: the sweep animation and the tolerance-envelope ghosts
  (:func:`animate_sweep`, :func:`show_sweep`, :func:`sweep_transforms`,
  :func:`ghost_transforms`);
* :mod:`~macpherson.viewer.static_html`: one self-contained HTML file replaying the sweep offline
  (:func:`export_html`, :func:`static_html`, :class:`SceneRecorder`; the page is
  ``template.html``);
* :mod:`~macpherson.viewer.axle_scene`: the whole axle (both corners, body, shared rack,
  anti-roll bar) animated over an axle event (:func:`build_axle_scene`,
  :func:`show_axle_event`, :func:`event_transforms`);
* :mod:`~macpherson.viewer.axle_page`: its offline HTML page (:func:`export_axle_html`,
  :func:`axle_html`);
* :mod:`~macpherson.viewer.server`: meshcat's server on 127.0.0.1 in a subprocess
  (:func:`serve` until Ctrl-C, :class:`LiveViewer` as a context manager;
  ``python -m macpherson.viewer.server`` is the subprocess).

The names below are loaded on first use: ``import macpherson.viewer`` does not import meshcat,
and ``python -m macpherson.viewer.server`` is not imported twice (once by this package, once as
``__main__``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = [
    "ROOT",
    "BACKGROUND",
    "node_paths",
    "frame_transforms",
    "build_scene",
    "display",
    "GhostInput",
    "sweep_transforms",
    "ghost_transforms",
    "animate_sweep",
    "show_sweep",
    "SceneRecorder",
    "static_html",
    "export_html",
    "build_axle_scene",
    "event_transforms",
    "show_axle_event",
    "axle_html",
    "export_axle_html",
    "LOOPBACK",
    "LiveViewer",
    "serve",
]

#: Module of each public name (in the order of ``__all__``).
_MODULES = {
    "scene": ("ROOT", "BACKGROUND", "node_paths", "frame_transforms", "build_scene", "display"),
    "animation": (
        "GhostInput",
        "sweep_transforms",
        "ghost_transforms",
        "animate_sweep",
        "show_sweep",
    ),
    "static_html": ("SceneRecorder", "static_html", "export_html"),
    "axle_scene": ("build_axle_scene", "event_transforms", "show_axle_event"),
    "axle_page": ("axle_html", "export_axle_html"),
    "server": ("LOOPBACK", "LiveViewer", "serve"),
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from macpherson.viewer.animation import (
        GhostInput,
        animate_sweep,
        ghost_transforms,
        show_sweep,
        sweep_transforms,
    )
    from macpherson.viewer.axle_page import axle_html, export_axle_html
    from macpherson.viewer.axle_scene import build_axle_scene, event_transforms, show_axle_event
    from macpherson.viewer.scene import (
        BACKGROUND,
        ROOT,
        build_scene,
        display,
        frame_transforms,
        node_paths,
    )
    from macpherson.viewer.server import LOOPBACK, LiveViewer, serve
    from macpherson.viewer.static_html import SceneRecorder, export_html, static_html


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'macpherson.viewer' has no attribute '{name}'")
    value = getattr(importlib.import_module(f"macpherson.viewer.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
