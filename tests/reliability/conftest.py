"""Shared fixtures of the reliability tests: the reference problems of
:mod:`reliability.usecases` and the allocation test problem."""

from __future__ import annotations

import pytest

from reliability import AllocationProblem
from reliability import usecases as uc

from .allocation_cases import make_problem

__all__ = ["cubic", "problem", "r_minus_s", "rp22"]


@pytest.fixture(scope="session")
def r_minus_s() -> uc.UseCase:
    """``R - S`` with normal ``R`` and ``S`` (:func:`reliability.usecases.r_minus_s`)."""
    return uc.r_minus_s()


@pytest.fixture(scope="session")
def rp22() -> uc.UseCase:
    """RP22 of the reliability benchmarks (:func:`reliability.usecases.rp22`)."""
    return uc.rp22()


@pytest.fixture(scope="session")
def cubic() -> uc.UseCase:
    """The cubic limit state (:func:`reliability.usecases.cubic`)."""
    return uc.cubic()


@pytest.fixture(scope="module")
def problem() -> AllocationProblem:
    """The allocation test problem (:func:`tests.reliability.allocation_cases.make_problem`)."""
    return make_problem()
