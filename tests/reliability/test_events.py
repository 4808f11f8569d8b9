"""IntervalEvent: tails, failure indicator, the limit-state event, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reliability import (
    InputError,
    IntervalEvent,
    LimitState,
    as_event,
    form,
    importance_sampling,
    monte_carlo,
    mvfo,
    sorm,
)


def test_tails_and_indicator(r_minus_s) -> None:
    ls, rv, _ = r_minus_s
    ev = IntervalEvent(ls, lower=3.0, upper=8.0)
    assert ev.sides == ("lower", "upper") and ev.is_two_sided
    assert (ev.lower, ev.upper) == (3.0, 8.0) and ev.response is ls
    x = np.array([6.0, 1.0])  # Y = 5
    assert ev.limit_state("lower")(x) == 2.0 and ev.limit_state("upper")(x) == 3.0
    assert ev.limit_state("lower") is ev.limit_state("lower")  # counters accumulate
    np.testing.assert_array_equal(ev.limit_state("upper").gradient(x), [-1.0, 1.0])
    y = np.array([2.0, 3.0, 5.0, 8.0, 9.0])
    np.testing.assert_array_equal(ev.is_failure(y), [True, True, False, True, True])
    np.testing.assert_array_equal(ev.is_inside(y), ~ev.is_failure(y))
    X = np.array([[6.0, 1.0], [9.0, 0.0], [2.0, 0.0]])
    np.testing.assert_array_equal(ev.failure_batch(X), [False, True, True])
    up = IntervalEvent(ls, upper=8.0)
    assert up.sides == ("upper",) and up.lower == -math.inf and not up.is_two_sided
    np.testing.assert_array_equal(up.is_failure(y), [False, False, False, True, True])
    assert "lower=3" in repr(ev) and "upper=8" in repr(ev)


def test_a_limit_state_is_the_event_g_le_0(r_minus_s) -> None:
    ls, rv, _ = r_minus_s
    ev = as_event(ls)
    assert ev.sides == ("lower",) and ev.lower == 0.0 and ev.limit_state("lower") is ls
    assert as_event(ev) is ev
    wrapped = as_event(lambda x: x[0] - x[1], name="margin")
    assert wrapped.response.name == "margin" and wrapped.limit_state("lower")(np.ones(2)) == 0.0
    # every method takes the event and counts the calls on the user's limit state
    ls.reset_counters()
    res = form(ev, rv)
    assert ls.n_calls == res.n_calls > 0


def test_every_method_accepts_the_same_event(r_minus_s) -> None:
    # one event object, five methods: R - S in (3, 8) is linear and Gaussian, so MVFO, FORM
    # and SORM are exact and the sampling intervals cover the exact value
    ls, rv, _ = r_minus_s
    ev = IntervalEvent(ls, lower=3.0, upper=8.0)
    s = math.sqrt(2.0)
    exact = float(0.5 * math.erfc(2.0 / s / math.sqrt(2)) + 0.5 * math.erfc(3.0 / s / math.sqrt(2)))
    assert mvfo(ev, rv).pf == pytest.approx(exact, rel=1e-12)
    assert form(ev, rv).pf == pytest.approx(exact, rel=1e-9)
    assert sorm(ev, rv).pf_tvedt == pytest.approx(exact, rel=1e-9)
    mc = monte_carlo(ev, rv, rng=1, target_cov=0.02)
    assert mc.ci_low <= exact <= mc.ci_high
    for design in ("lhs", "sobol"):
        d = monte_carlo(ev, rv, rng=2, design=design, max_samples=2**17)
        assert d.ci_low <= exact <= d.ci_high
    is_ = importance_sampling(ev, rv, rng=3, target_cov=0.02)
    assert is_.ci_low <= exact <= is_.ci_high


def test_zero_bound_keeps_the_response(r_minus_s) -> None:
    ls = r_minus_s.limit_state
    assert IntervalEvent(ls, lower=0.0).limit_state("lower") is ls
    shifted = IntervalEvent(ls, lower=1.0).limit_state("lower")
    assert shifted is not ls and shifted(np.array([3.0, 1.0])) == 1.0
    assert isinstance(IntervalEvent(lambda x: x[0], upper=1.0).response, LimitState)


def test_interval_event_input_errors(r_minus_s) -> None:
    ls = r_minus_s.limit_state
    with pytest.raises(InputError, match=r"'R - S': need lower < upper, got 2\.0, 1\.0"):
        IntervalEvent(ls, lower=2.0, upper=1.0)
    with pytest.raises(InputError, match=r"give a finite lower and/or upper bound, got lower=-inf"):
        IntervalEvent(ls, lower=-math.inf, upper=math.inf)
    with pytest.raises(InputError, match=r"give a finite lower and/or upper bound"):
        IntervalEvent(ls)
    with pytest.raises(InputError, match=r"upper must not be NaN, got upper=nan"):
        IntervalEvent(ls, upper=math.nan)
    with pytest.raises(InputError, match=r"lower must be a number, got lower='a'"):
        IntervalEvent(ls, lower="a")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"no 'upper' tail, have \('lower',\)"):
        IntervalEvent(ls, lower=0.0).limit_state("upper")
