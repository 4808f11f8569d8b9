"""Write ``urdf/macpherson.urdf`` from ``urdf/macpherson.hardpoints.toml``: the paper's Table 1 (the MacPherson strut).

A thin wrapper over the installed template (the same as ``macpherson build macpherson
urdf/macpherson.hardpoints.toml -o urdf/macpherson.urdf``). Edit the hardpoint table, then run
``python tools/make_macpherson_urdf.py``. Format of the table: docs/hardpoint-tables.md.
"""

from __future__ import annotations

from pathlib import Path

from macpherson.description import build_urdf, load_hardpoints
from macpherson.output.io import write_text_atomic

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "urdf" / "macpherson.hardpoints.toml"
URDF = ROOT / "urdf" / "macpherson.urdf"


def build() -> str:
    """The URDF text of the bundled table."""
    return build_urdf(load_hardpoints(TABLE))


def main() -> None:
    write_text_atomic(URDF, build())
    print(f"wrote {URDF}")


if __name__ == "__main__":
    main()
