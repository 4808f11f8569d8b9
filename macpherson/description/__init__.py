"""Suspension descriptions other than a hand-written URDF: hardpoint tables, the installed
templates that turn them into URDF, and the Chrono::Vehicle importer."""

from .hardpoints import HardpointTable, load_hardpoints, parse_hardpoints
from .sanity import HardpointWarning
from .templates import TEMPLATES, build_urdf, get_template

__all__ = [
    "HardpointTable",
    "HardpointWarning",
    "TEMPLATES",
    "build_urdf",
    "get_template",
    "load_hardpoints",
    "parse_hardpoints",
]
