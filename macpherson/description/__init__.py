"""Stage 1, description: what the user writes (URDF with ``sus:`` extensions, hardpoint tables
and templates, Chrono::Vehicle JSON, tolerance files) read into frozen specs."""

from macpherson.description.hardpoints import HardpointTable, load_hardpoints, parse_hardpoints
from macpherson.description.sanity import HardpointWarning
from macpherson.description.templates import TEMPLATES, build_urdf, get_template

__all__ = [
    "HardpointTable",
    "HardpointWarning",
    "TEMPLATES",
    "build_urdf",
    "get_template",
    "load_hardpoints",
    "parse_hardpoints",
]
