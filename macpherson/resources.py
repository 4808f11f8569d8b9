"""Bundled suspension files (``urdf/`` in the source tree, ``macpherson.data`` when installed)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["bundled", "bundled_dir", "bundled_names", "DEFAULT_URDF"]

DEFAULT_URDF = "macpherson.urdf"


def bundled_dir() -> Path:
    """The folder of the bundled files (``urdf/`` in a source checkout)."""
    return Path(str(resources.files("macpherson.data")))


def bundled(name: str = DEFAULT_URDF) -> Path:
    """Path of a bundled file (e.g. ``"macpherson.urdf"``, ``"macpherson.tolerances.toml"``)."""
    path = bundled_dir() / name
    if not path.is_file():
        raise FileNotFoundError(
            f"no bundled file '{name}' in {bundled_dir()} (have: {', '.join(bundled_names())})"
        )
    return path


def bundled_names() -> list[str]:
    """Names of the bundled suspension, tolerance and example variant (CSV) files."""
    return sorted(p.name for p in bundled_dir().iterdir() if p.suffix in (".urdf", ".toml", ".csv"))
