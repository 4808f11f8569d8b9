"""Bundled suspension files (``urdf/`` in the source tree, ``macpherson.data`` when installed)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["bundled", "bundled_names", "DEFAULT_URDF"]

DEFAULT_URDF = "macpherson.urdf"


def _root() -> Path:
    return Path(str(resources.files("macpherson.data")))


def bundled(name: str = DEFAULT_URDF) -> Path:
    """Path of a bundled file (e.g. ``"macpherson.urdf"``, ``"macpherson.tolerances.toml"``)."""
    path = _root() / name
    if not path.is_file():
        raise FileNotFoundError(
            f"no bundled file '{name}' in {_root()} (have: {', '.join(bundled_names())})"
        )
    return path


def bundled_names() -> list[str]:
    """Names of the bundled suspension, tolerance and example variant (CSV) files."""
    return sorted(p.name for p in _root().iterdir() if p.suffix in (".urdf", ".toml", ".csv"))
