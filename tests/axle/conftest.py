"""Shared fixtures of the axle tests: the bundled axle, loaded once.

``spec`` here overrides the suite's ``spec`` (every bundled corner URDF) for tests/axle.
"""

from __future__ import annotations

import pytest

from macpherson.axle.description import AxleSpec, load_axle


@pytest.fixture(scope="session")
def spec() -> AxleSpec:
    """The bundled ``macpherson.axle.toml``."""
    return load_axle()
