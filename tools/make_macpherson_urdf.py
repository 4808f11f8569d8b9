"""Write ``urdf/macpherson.urdf`` from ``urdf/macpherson.hardpoints.toml``: the paper's Table 1 (the MacPherson strut).

A thin wrapper over the installed template (by tools/bundled_urdf.py; the same as ``macpherson build macpherson
urdf/macpherson.hardpoints.toml -o urdf/macpherson.urdf``). Edit the hardpoint table, then run
``python tools/make_macpherson_urdf.py``. Format of the table: docs/hardpoint-tables.md.
"""

from __future__ import annotations

import runpy
from pathlib import Path

NAME = "macpherson"
#: tools/bundled_urdf.py (by path: this file is also loaded by path, outside sys.path)
_TOOL = runpy.run_path(str(Path(__file__).with_name("bundled_urdf.py")))


def build() -> str:
    """The URDF text of the bundled table."""
    return _TOOL["build"](NAME)


if __name__ == "__main__":
    _TOOL["main"](NAME)
