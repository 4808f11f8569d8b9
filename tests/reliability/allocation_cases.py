"""Shared tolerance-allocation test problems."""

from __future__ import annotations

import math

import numpy as np

from reliability import AllocationProblem

TARGET = 0.997
CV = np.array([0, 0, 0, 1, 1, 1, 2, 3, 4, 4])  # 5 variables, 10 components
FACTOR = np.array([1e-3, 1e-3, math.pi / 180.0, 1.0, 0.5])


def make_problem(seed: int = 0, n_p: int = 5, **overrides) -> AllocationProblem:
    """3 responses x n_p positions, 5 variables with 3, 3, 1, 1, 2 components."""
    rng = np.random.default_rng(seed)
    n_r = 3
    a = rng.normal(size=(n_r, n_p, CV.size)) * np.linspace(0.5, 1.5, n_p)[None, :, None]
    a /= FACTOR[CV]  # gradients per gradient unit: T f has unit "1"
    mean = rng.normal(scale=0.1, size=(n_r, n_p))
    kwargs = dict(
        gradients=a,
        mean=mean,
        lower=np.full((n_r, n_p), -1.0),
        upper=np.full((n_r, n_p), 1.2),
        component_variable=CV,
        tolerances=np.full(5, 0.3),
        t_min=np.full(5, 0.01),
        t_max=np.full(5, 5.0),
        factor=FACTOR,
        weights=[1.0, 2.0, 1.0, 0.5, 1.0],
        variable_names=("ball", "bush", "angle", "len", "pair"),
        response_names=("toe", "camber", "caster"),
    )
    kwargs.update(overrides)
    return AllocationProblem(**kwargs)
