"""Shared fixtures of the analysis tests."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from macpherson.analysis.study import StudyOptions, StudyResult, run_study

from ..conftest import URDF_DIR

__all__ = ["small_study"]


@pytest.fixture(scope="session")
def small_study(tmp_path_factory) -> Callable[..., tuple[StudyResult, Path]]:
    """``small_study(folder, **options)``: the bundled strut's study on a coarse grid (travel
    -80 to 90 mm by 34 mm, no progress bar) with ``options`` of
    :class:`~macpherson.analysis.study.StudyOptions`, and the folder its report is written in."""
    from macpherson.output.report import write_report

    def run(folder: str, **options) -> tuple[StudyResult, Path]:
        opts = StudyOptions(travel=np.arange(-80, 91, 34) * 1e-3, progress=False, **options)
        res = run_study(
            URDF_DIR / "macpherson.urdf", URDF_DIR / "macpherson.tolerances.toml", options=opts
        )
        out = tmp_path_factory.mktemp(folder)
        write_report(res, out)
        return res, out

    return run
