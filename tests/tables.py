"""Hardpoint tables the tests build URDFs from (tests only)."""

from __future__ import annotations

__all__ = ["semi_trailing_arm_table"]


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
