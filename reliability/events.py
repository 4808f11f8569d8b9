"""Events: a scalar function of the random vector leaving an interval.

One event object serves every method (:func:`~reliability.mvfo`, :func:`~reliability.form`,
:func:`~reliability.sorm`, :func:`~reliability.monte_carlo`,
:func:`~reliability.importance_sampling`, with any sampling design), as an OpenTURNS event
serves every algorithm; the options live on the method.

:class:`IntervalEvent` ``(Y, lower, upper)`` is the *failure* event ``Y(X) <= lower`` or
``Y(X) >= upper``: the response must stay inside the open interval ``(lower, upper)``. A
one-sided event has one infinite bound. A limit state ``g`` (``g > 0`` safe) is the event
``IntervalEvent(g, lower=0)``, and every method accepts a plain limit state (or a callable) as
that event (:func:`as_event`).

Each finite bound is a *tail* with its own limit state, ``g_lower = Y - lower`` and
``g_upper = upper - Y`` (both ``> 0`` inside). The two tails of a two-sided event are
**disjoint** (``lower < upper``), so ``P(fail) = P(Y <= lower) + P(Y >= upper)`` exactly: the
methods that work tail by tail (MVFO, FORM, SORM, importance sampling) add the two tail
probabilities; no series-system bound is needed because the union is disjoint (for FORM and
SORM the sum is that of the tail approximations; the linearized tails of a strongly curved
response could overlap, which the sum then counts twice, a conservative error of the
approximation, not of the union). Sampling counts both tails on the same samples.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InputError
from .limit_state import LimitState, LimitStateLike, as_limit_state

__all__ = ["SIDES", "EventLike", "IntervalEvent", "as_event"]

SIDES = ("lower", "upper")
"""Names of the tails of an interval, in the order the methods report them."""


def _bound(name: str, value: float | None, default: float) -> float:
    if value is None:
        return default
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"IntervalEvent: {name} must be a number, got {name}={value!r}") from None
    if math.isnan(out):
        raise InputError(f"IntervalEvent: {name} must not be NaN, got {name}={value!r}")
    return out


class IntervalEvent:
    """Failure event ``Y(X) <= lower or Y(X) >= upper`` of a scalar response ``Y``.

    Args:
        function: ``Y(x)`` as a :class:`~reliability.LimitState` (gradient, Hessian and batch
            evaluation carry over to the tails) or a callable.
        lower: Lower bound of the safe interval; ``None`` or ``-inf`` for none.
        upper: Upper bound of the safe interval; ``None`` or ``+inf`` for none.
        name: Name of the response in messages (default the limit state's, or ``"Y"``).

    Attributes:
        response: ``Y`` as a :class:`~reliability.LimitState`.
        lower: Lower bound (``-inf`` if none).
        upper: Upper bound (``+inf`` if none).

    Raises:
        InputError: If a bound is NaN or not a number, ``lower >= upper``, or no bound is
            finite (such an event never happens).
    """

    __slots__ = ("_lower", "_response", "_tails", "_upper")

    def __init__(
        self,
        function: LimitStateLike,
        *,
        lower: float | None = None,
        upper: float | None = None,
        name: str | None = None,
    ) -> None:
        response = as_limit_state(function, name=name or "Y")
        lo = _bound("lower", lower, -math.inf)
        up = _bound("upper", upper, math.inf)
        if not lo < up:
            raise InputError(f"IntervalEvent {response.name!r}: need lower < upper, got {lo}, {up}")
        if math.isinf(lo) and math.isinf(up):
            raise InputError(
                f"IntervalEvent {response.name!r}: give a finite lower and/or upper bound, got "
                f"lower={lo}, upper={up} (the response never leaves the interval)"
            )
        tails: dict[str, LimitState] = {}
        if math.isfinite(lo):
            # the limit-state event g <= 0 is evaluated on g itself (its own call counters)
            name_lo = f"{response.name} - {lo:g}"
            tails["lower"] = response if lo == 0.0 else response.affine(-lo, 1.0, name=name_lo)
        if math.isfinite(up):
            tails["upper"] = response.affine(up, -1.0, name=f"{up:g} - {response.name}")
        self._response, self._lower, self._upper, self._tails = response, lo, up, tails

    @property
    def response(self) -> LimitState:
        """The response ``Y``."""
        return self._response

    @property
    def lower(self) -> float:
        """Lower bound of the safe interval (``-inf`` if none)."""
        return self._lower

    @property
    def upper(self) -> float:
        """Upper bound of the safe interval (``+inf`` if none)."""
        return self._upper

    @property
    def sides(self) -> tuple[str, ...]:
        """The tails with a finite bound, ``("lower",)``, ``("upper",)`` or both."""
        return tuple(self._tails)

    @property
    def is_two_sided(self) -> bool:
        """Both bounds are finite."""
        return len(self._tails) == 2

    def __repr__(self) -> str:
        return (
            f"IntervalEvent({self._response.name!r}, lower={self._lower:g}, upper={self._upper:g})"
        )

    def limit_state(self, side: str) -> LimitState:
        """The limit state of one tail, ``> 0`` inside: ``Y - lower`` or ``upper - Y``.

        The same object on every call (its call counters accumulate); for ``lower = 0`` the
        lower tail is the response itself.

        Raises:
            InputError: If ``side`` is not one of :attr:`sides`.
        """
        if side not in self._tails:
            raise InputError(
                f"IntervalEvent {self._response.name!r}: no {side!r} tail, have {self.sides}"
            )
        return self._tails[side]

    def limit_states(self) -> tuple[LimitState, ...]:
        """The limit states of :attr:`sides`, in that order."""
        return tuple(self._tails.values())

    def is_failure(self, values: ArrayLike) -> NDArray[np.bool_]:
        """``Y <= lower or Y >= upper`` for response values ``Y`` (any shape)."""
        y = np.asarray(values, dtype=float)
        if "lower" not in self._tails:
            return y >= self._upper
        if "upper" not in self._tails:
            return y <= self._lower
        return (y <= self._lower) | (y >= self._upper)

    def is_inside(self, values: ArrayLike) -> NDArray[np.bool_]:
        """``lower < Y < upper`` for response values ``Y`` (the complement of failure)."""
        return ~self.is_failure(values)

    def failure_batch(self, X: ArrayLike) -> NDArray[np.bool_]:
        """:meth:`is_failure` of ``Y`` on the rows of ``X`` (shape ``(n, d)``), shape ``(n,)``."""
        return self.is_failure(self._response.batch(X))


EventLike = IntervalEvent | LimitStateLike
"""An :class:`IntervalEvent`, or a limit state ``g`` (failure ``g <= 0``) or callable."""


def as_event(obj: EventLike, *, name: str = "g") -> IntervalEvent:
    """``obj`` if it is an :class:`IntervalEvent`, else the event ``g <= 0`` of the limit state.

    Raises:
        InputError: If ``obj`` is neither an event, a limit state nor a callable.
    """
    if isinstance(obj, IntervalEvent):
        return obj
    return IntervalEvent(as_limit_state(obj, name=name), lower=0.0)
