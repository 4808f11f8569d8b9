"""Write ``urdf/double_wishbone.urdf`` from ``urdf/double_wishbone.hardpoints.toml``: the bundled double wishbone's hardpoint table.

A thin wrapper over the installed template (the same as ``macpherson build double_wishbone
urdf/double_wishbone.hardpoints.toml -o urdf/double_wishbone.urdf``). Edit the hardpoint table, then run
``python tools/make_double_wishbone_urdf.py``. Format of the table: docs/hardpoint-tables.md.
"""

from __future__ import annotations

from pathlib import Path

from macpherson.description import build_urdf, load_hardpoints
from macpherson.output.io import write_text_atomic

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "urdf" / "double_wishbone.hardpoints.toml"
URDF = ROOT / "urdf" / "double_wishbone.urdf"


def build() -> str:
    """The URDF text of the bundled table."""
    return build_urdf(load_hardpoints(TABLE))


def main() -> None:
    write_text_atomic(URDF, build())
    print(f"wrote {URDF}")


if __name__ == "__main__":
    main()
