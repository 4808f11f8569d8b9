"""Elasto-kinematic suspension analysis on Pinocchio, with exact design sensitivities.

Typical use::

    import macpherson as mp
    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    model = mp.build_model(spec)                 # compliant mode
    result = mp.sweep(model, mp.travel_grid("-80:90:1"))
    result.values["toe"]                         # [rad], toe-in positive
"""

import sys as _sys

try:
    from macpherson.analysis.reliability import (
        PointEstimate,
        TravelReliability,
        form_at,
        monte_carlo_at,
        mvfo_over_travel,
    )
    from macpherson.analysis.study import StudyOptions, StudyResult, run_study
    from macpherson.characteristics.registry import CHARACTERISTICS, Characteristic
    from macpherson.description.parameter_site import ParameterSite
    from macpherson.description.spec import SuspensionSpec
    from macpherson.description.tolerances import ToleranceSpec, load_tolerances
    from macpherson.description.urdf_format import load_spec, parse_spec
    from macpherson.exceptions import (
        AssemblyError,
        EquilibriumConvergenceError,
        ExecutionError,
        FormatError,
        ModelError,
        OutputPathError,
        OutputValueError,
        SingularConfigurationError,
        SuspensionError,
        ToleranceFileError,
        ViewerError,
    )
    from macpherson.exceptions import (
        ConvergenceError as ConvergenceError,  # alias of EquilibriumConvergenceError (old name)
    )
    from macpherson.model.model import SuspensionData, SuspensionModel, build_model
    from macpherson.resources import bundled, bundled_names
    from macpherson.sensitivity.direct import (
        SensitivityResult,
        build_sensitivity_model,
        sensitivity_sweep,
    )
    from macpherson.solve.equilibrium import Equilibrium, evaluate, solve_equilibrium
    from macpherson.solve.sweep import SweepResult, sweep, travel_grid
except (KeyboardInterrupt, ImportError) as _exc:
    # Ctrl-C while the libraries load (about a second; a C extension interrupted while it
    # loads reports an ImportError caused by the KeyboardInterrupt). Run as the command line
    # (``macpherson ...`` or ``python -m macpherson``, whose argv[0] is "-m" while the package
    # is imported), that is the error contract's one line and status 130, not a traceback;
    # imported by a script, the interrupt is the script's.
    _chain, _interrupted = _exc, False
    while _chain is not None and not _interrupted:
        _interrupted = isinstance(_chain, KeyboardInterrupt)
        _chain = _chain.__cause__ or _chain.__context__
    if _interrupted and (
        _sys.argv[:1] == ["-m"] or _sys.argv[0].rsplit("/", 1)[-1] == "macpherson"
    ):
        import os as _os

        print("macpherson: interrupted", file=_sys.stderr, flush=True)
        # nothing is running or written yet; a plain SystemExit may still end as a death by
        # SIGINT (an extension interrupted while it loads marks the interrupt as unhandled)
        _os._exit(130)
    raise

__version__ = "0.1.0"

__all__ = [
    # description -> model -> sweep -> sensitivities -> reliability -> study
    "bundled",
    "bundled_names",
    "load_spec",
    "parse_spec",
    "SuspensionSpec",
    "build_model",
    "ParameterSite",
    "SuspensionData",
    "SuspensionModel",
    "travel_grid",
    "sweep",
    "SweepResult",
    "Equilibrium",
    "evaluate",
    "solve_equilibrium",
    "CHARACTERISTICS",
    "Characteristic",
    "load_tolerances",
    "ToleranceSpec",
    "build_sensitivity_model",
    "sensitivity_sweep",
    "SensitivityResult",
    "mvfo_over_travel",
    "monte_carlo_at",
    "form_at",
    "TravelReliability",
    "PointEstimate",
    "run_study",
    "StudyOptions",
    "StudyResult",
    # exceptions
    "SuspensionError",
    "FormatError",
    "ModelError",
    "ToleranceFileError",
    "AssemblyError",
    "EquilibriumConvergenceError",
    "SingularConfigurationError",
    "ExecutionError",
    "ViewerError",
    "OutputPathError",
    "OutputValueError",
]
