"""LimitState: analytic vs finite-difference gradients, counting, batches and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reliability import InputError, LimitState, LimitStateError, as_limit_state
from reliability import usecases as uc
from tests.fd import central_columns

POINTS = np.array([[1.3, -0.4], [-2.0, 0.7], [0.1, 2.5]])


@pytest.mark.parametrize("case", [uc.r_minus_s, uc.rp22, uc.cubic])
def test_analytic_gradient_matches_finite_differences(case) -> None:
    ls, rv, _ = case()
    fd = LimitState(ls.g_func, name="fd")
    for u in POINTS:
        x = rv.to_x(u)
        np.testing.assert_allclose(fd.gradient(x), ls.gradient(x), rtol=1e-7, atol=1e-7)


def test_four_branch_gradient_is_active_branch_gradient() -> None:
    ls, rv, _ = uc.four_branch()
    fd = LimitState(ls.g_func, name="fd")
    for x in ([1.0, 0.5], [-1.0, -0.5], [3.0, -2.0], [-2.0, 3.0]):  # each branch active once
        np.testing.assert_allclose(fd.gradient(np.array(x)), ls.gradient(x), rtol=1e-7, atol=1e-8)


def test_analytic_hessians_match_finite_differences() -> None:
    for case in (uc.rp22, uc.cubic, uc.four_branch):
        ls, _, _ = case()
        x = np.array([0.8, -0.3])
        h = 1e-5
        fd = central_columns(ls.gradient, x, h)
        np.testing.assert_allclose(ls.hessian(x), fd, rtol=1e-6, atol=1e-8)


def test_relative_and_absolute_steps() -> None:
    ls = LimitState(lambda x: float(np.exp(x[0]) * x[1]), fd_step=1e-4, fd_relative=True)
    x = np.array([1.0e3 / 1e3, 200.0])
    np.testing.assert_allclose(ls.fd_step_vector(x), [1e-4, 2e-2])
    ab = LimitState(ls.g_func, fd_step=1e-4, fd_relative=False)
    np.testing.assert_allclose(ab.fd_step_vector(x), [1e-4, 1e-4])
    exact = np.array([math.e * 200.0, math.e])
    np.testing.assert_allclose(ls.gradient(x), exact, rtol=1e-7)
    np.testing.assert_allclose(ab.gradient(x), exact, rtol=1e-7)


def test_call_counting() -> None:
    ls = LimitState(lambda x: float(x @ x) - 1.0)
    ls(np.zeros(3))
    assert (ls.n_calls, ls.n_grad_calls) == (1, 0)
    ls.gradient(np.ones(3))  # central differences: 2 d evaluations
    assert (ls.n_calls, ls.n_grad_calls) == (7, 1)
    ls.batch(np.ones((5, 3)))
    assert ls.n_calls == 12
    ls.reset_counters()
    assert (ls.n_calls, ls.n_grad_calls) == (0, 0)
    an = LimitState(lambda x: float(x @ x), lambda x: 2 * x)
    an.gradient(np.ones(2))
    assert (an.n_calls, an.n_grad_calls) == (0, 1)
    assert an.has_gradient and not ls.has_gradient


def test_batch_default_loop_equals_vectorized_and_g_from_batch() -> None:
    ls, rv, _ = uc.rp22()
    X = rv.sample(50, 3)
    looped = LimitState(ls.g_func)
    np.testing.assert_allclose(looped.batch(X), ls.batch(X), rtol=1e-14)
    only_batch = LimitState(None, g_batch=ls.batch_func)
    assert only_batch(X[0]) == pytest.approx(ls(X[0]), rel=1e-14)


def test_affine_carries_gradient_and_counts_separately() -> None:
    ls, _, _ = uc.cubic()
    up = ls.affine(100.0, -1.0)
    x = np.array([1.0, 2.0])
    assert up(x) == pytest.approx(100.0 - ls(x))
    np.testing.assert_allclose(up.gradient(x), -ls.gradient(x))
    np.testing.assert_allclose(up.batch(x[None]), [100.0 - ls(x)])
    np.testing.assert_allclose(up.hessian(x), -ls.hessian(x))
    assert up.n_calls == 2 and ls.n_calls == 2


def test_nan_from_g_raises_with_point() -> None:
    ls = LimitState(lambda x: math.nan if x[0] > 1 else 1.0, name="beam")
    with pytest.raises(LimitStateError, match=r"limit state 'beam' returned nan at x=array\(\[2\."):
        ls(np.array([2.0, 0.0]))
    with pytest.raises(
        LimitStateError, match=r"'beam' returned nan .*\(1 non-finite values out of 2\)"
    ):
        ls.batch(np.array([[0.0, 0.0], [3.0, 0.0]]))
    bad_grad = LimitState(lambda x: 1.0, lambda x: np.array([np.inf, 0.0]), name="beam")
    with pytest.raises(LimitStateError, match=r"gradient of limit state 'beam' is not finite"):
        bad_grad.gradient(np.zeros(2))


@pytest.mark.parametrize(
    ("factory", "error", "match"),
    [
        (lambda: LimitState(None), InputError, r"give g or g_batch"),
        (lambda: LimitState(3.0), InputError, r"g must be callable, got 3\.0"),  # type: ignore[arg-type]
        (lambda: LimitState(lambda x: 0.0, grad=1), InputError, r"grad must be callable, got 1"),
        (
            lambda: LimitState(lambda x: 0.0, fd_step=0.0),
            InputError,
            r"fd_step must be > 0, got fd_step=0\.0",
        ),
        (
            lambda: LimitState(lambda x: 0.0, name="q")(np.zeros((2, 2))),
            InputError,
            r"'q': x must be 1-D",
        ),
        (
            lambda: LimitState(lambda x: 0.0).batch(np.zeros(3)),
            InputError,
            r"X must be 2-D, got shape \(3,\)",
        ),
        (
            lambda: LimitState(lambda x: x, name="v")(np.zeros(2)),
            LimitStateError,
            r"'v' must return a scalar",
        ),
        (
            lambda: LimitState(None, g_batch=lambda X: np.zeros(3), name="b").batch(
                np.zeros((2, 1))
            ),
            LimitStateError,
            r"g_batch of limit state 'b' returned shape \(3,\), expected \(2,\)",
        ),
        (
            lambda: LimitState(lambda x: 0.0, lambda x: np.zeros(3), name="s").gradient(
                np.zeros(2)
            ),
            LimitStateError,
            r"gradient of limit state 's' has shape \(3,\), expected \(2,\)",
        ),
        (
            lambda: LimitState(lambda x: 0.0, name="h").hessian(np.zeros(2)),
            InputError,
            r"'h' has no analytic hessian",
        ),
        (
            lambda: as_limit_state(5),
            InputError,
            r"expected a LimitState or a callable g\(x\), got 5",
        ),
    ],
)
def test_limit_state_input_errors(factory, error, match: str) -> None:
    with pytest.raises(error, match=match):
        factory()
