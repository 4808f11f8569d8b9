"""Shared fixtures: every URDF in urdf/ is built once per session, in both modes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import macpherson as mp

URDF_DIR = Path(__file__).resolve().parents[1] / "urdf"
URDFS = sorted(URDF_DIR.glob("*.urdf"))


@pytest.fixture(scope="session", params=URDFS, ids=[p.stem for p in URDFS])
def spec(request) -> mp.SuspensionSpec:
    return mp.load_spec(request.param)


@pytest.fixture(scope="session")
def strut_spec() -> mp.SuspensionSpec:
    return mp.load_spec(URDF_DIR / "macpherson.urdf")


@pytest.fixture(scope="session", params=["compliant", "kinematic"])
def model(request, spec) -> mp.SuspensionModel:
    return mp.build_model(spec, mode=request.param)


@pytest.fixture(scope="session")
def strut_sweeps(strut_spec) -> dict[str, mp.SweepResult]:
    grid = mp.travel_grid("-80:90:10")
    return {m: mp.sweep(mp.build_model(strut_spec, mode=m), grid) for m in mp.model.model.MODES}


@pytest.fixture(scope="module")
def coarse_strut_study() -> mp.StudyResult:
    """The bundled strut's study at three travel positions (-80, 5, 90 mm), 20 Monte Carlo
    samples, no whole-range estimate, one worker: a study result for the report's tests."""
    from macpherson.analysis.study import StudyOptions, run_study

    opts = StudyOptions(
        travel=np.arange(-80, 91, 85) * 1e-3,
        mc_samples=20,
        whole_samples=0,
        workers=1,
        progress=False,
    )
    return run_study(
        URDF_DIR / "macpherson.urdf", URDF_DIR / "macpherson.tolerances.toml", options=opts
    )


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
