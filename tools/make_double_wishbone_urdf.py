"""Write ``urdf/double_wishbone.urdf`` from ``urdf/double_wishbone.hardpoints.toml``: the bundled double wishbone's hardpoint table.

A thin wrapper over the installed template (by tools/bundled_urdf.py; the same as ``macpherson build double_wishbone
urdf/double_wishbone.hardpoints.toml -o urdf/double_wishbone.urdf``). Edit the hardpoint table, then run
``python tools/make_double_wishbone_urdf.py``. Format of the table: docs/hardpoint-tables.md.
"""

from __future__ import annotations

import runpy
from pathlib import Path

NAME = "double_wishbone"
#: tools/bundled_urdf.py (by path: this file is also loaded by path, outside sys.path)
_TOOL = runpy.run_path(str(Path(__file__).with_name("bundled_urdf.py")))


def build() -> str:
    """The URDF text of the bundled table."""
    return _TOOL["build"](NAME)


if __name__ == "__main__":
    _TOOL["main"](NAME)
