"""Build or write a bundled URDF, ``urdf/NAME.urdf``, from its table ``urdf/NAME.hardpoints.toml``.

The installed template does it (the same as ``macpherson build TEMPLATE
urdf/NAME.hardpoints.toml -o urdf/NAME.urdf``); ``tools/make_macpherson_urdf.py`` and
``tools/make_double_wishbone_urdf.py`` are this for their suspension. Format of the table:
docs/hardpoint-tables.md.
"""

from __future__ import annotations

from pathlib import Path

from macpherson.description import build_urdf, load_hardpoints
from macpherson.output.io import write_text_atomic

__all__ = ["ROOT", "build", "main"]

ROOT = Path(__file__).resolve().parents[1]


def build(name: str) -> str:
    """The URDF text of the bundled table ``urdf/{name}.hardpoints.toml``."""
    return build_urdf(load_hardpoints(ROOT / "urdf" / f"{name}.hardpoints.toml"))


def main(name: str) -> None:
    """Write ``urdf/{name}.urdf`` (whole or not at all) from its table."""
    urdf = ROOT / "urdf" / f"{name}.urdf"
    write_text_atomic(urdf, build(name))
    print(f"wrote {urdf}")
