"""Hardpoint and tolerance tables the tests build from (tests only)."""

from __future__ import annotations

from collections.abc import Iterable

import macpherson as mp
from macpherson.description.hardpoint_binding import hardpoint_position

__all__ = ["add_hardpoint_variables", "semi_trailing_arm_table"]


def semi_trailing_arm_table() -> dict:
    """A semi-trailing arm's hardpoint table as read from TOML (project frame, mm, N/mm): a
    fresh dictionary each call, for the test to edit."""
    return {
        "template": "semi_trailing_arm",
        "frame": "project",
        "hardpoints": {"PO": [-500, 900, 0], "PI": [-420, 600, -50], "A": [0, 900, 0]},
        "wheel": {"centre": [0, 1100, 0], "tyre_radius": 300},
        "spring": {
            "rate": 35,
            "free_length": 420,
            "upper": [-300, 800, 400],
            "lower": [-300, 800, 0],
        },
        "bushings": {
            k: {"radial": 1e4, "axial": 1e4, "conical": 100, "torsional": 10} for k in ("PO", "PI")
        },
    }


def add_hardpoint_variables(
    data: dict, spec: mp.SuspensionSpec, points: Iterable[tuple[str, str]]
) -> dict:
    """Append to the tolerance table ``data`` (as read from TOML) one position variable
    ``hp_{name}_{component}`` per ``(name, component)`` of ``points``: the hardpoint's
    coordinate in ``spec`` as nominal [mm], tolerance 0.5 mm. Returns ``data``."""
    for n, c in points:
        data["variable"].append(
            {
                "name": f"hp_{n}_{c}",
                "kind": "position",
                "element": f"hardpoint:{n}",
                "component": c,
                "unit": "mm",
                "nominal": float(hardpoint_position(spec, n)["xyz".index(c)] * 1e3),
                "tolerance": 0.5,
            }
        )
    return data
