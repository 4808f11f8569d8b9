"""Elasto-kinematic suspension analysis on Pinocchio, with exact design sensitivities.

Typical use::

    import macpherson as mp
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    model = mp.build_model(spec)                 # compliant mode
    result = mp.sweep(model, mp.travel_grid("-80:90:1"))
    result.values["toe"]                         # [rad], toe-in positive
"""

from .characteristics import CHARACTERISTICS, Characteristic
from .equilibrium import Equilibrium, evaluate, solve_equilibrium
from .exceptions import (
    AssemblyError,
    ConvergenceError,
    ExecutionError,
    FormatError,
    ModelError,
    SingularConfigurationError,
    SuspensionError,
    ToleranceFileError,
    ViewerError,
)
from .format import load_spec, parse_spec
from .model import ParameterSite, SuspensionData, SuspensionModel, build_model
from .resources import bundled, bundled_names
from .spec import SuspensionSpec
from .sweep import SweepResult, sweep, travel_grid

__version__ = "0.1.0"

__all__ = [
    "CHARACTERISTICS",
    "Characteristic",
    "Equilibrium",
    "evaluate",
    "solve_equilibrium",
    "AssemblyError",
    "ConvergenceError",
    "ExecutionError",
    "FormatError",
    "ModelError",
    "SingularConfigurationError",
    "SuspensionError",
    "ToleranceFileError",
    "ViewerError",
    "load_spec",
    "parse_spec",
    "ParameterSite",
    "SuspensionData",
    "SuspensionModel",
    "build_model",
    "bundled",
    "bundled_names",
    "SuspensionSpec",
    "SweepResult",
    "sweep",
    "travel_grid",
]
