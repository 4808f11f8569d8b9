"""Exceptions and warnings raised by the :mod:`reliability` package.

Every error raised on purpose by the package derives from :class:`ReliabilityError`, so callers
can catch the whole family with one ``except`` clause, or a precise subclass when they care.
The errors about what the caller passed in (:class:`InputError` for an argument,
:class:`LimitStateError` for a user function returning a bad value) also derive from
:class:`ValueError`. :class:`ConvergenceError` is this package's own (an iterative method
that did not converge); it is unrelated to ``macpherson``'s
``EquilibriumConvergenceError`` (the package knows nothing of suspensions).
"""

from __future__ import annotations

__all__ = [
    "ConvergenceError",
    "ConvergenceWarning",
    "InputError",
    "LimitStateError",
    "ReliabilityError",
]


class ReliabilityError(Exception):
    """Base class of every error raised on purpose by :mod:`reliability`."""


class InputError(ReliabilityError, ValueError):
    """An argument is invalid (wrong shape, non-finite, out of its domain, ...).

    The message always names the offending argument or random variable and its value.
    """


class LimitStateError(ReliabilityError, ValueError):
    """A user-supplied limit-state (or response) function misbehaved.

    Raised when ``g(x)`` or its gradient returns NaN/inf or an array of the wrong shape. The
    message names the limit state and the point ``x`` at which it happened.
    """


class ConvergenceError(ReliabilityError):
    """An iterative method did not converge.

    Attributes:
        method: Name of the method, e.g. ``"FORM (iHL-RF)"``.
        iterations: Number of iterations performed before giving up.
        residual: Last value of the convergence measure (method specific, documented by the
            method; for FORM it is ``max(step criterion, |g| criterion)`` relative to ``tol``).
    """

    def __init__(self, message: str, *, method: str, iterations: int, residual: float) -> None:
        super().__init__(message)
        self.method = method
        self.iterations = iterations
        self.residual = residual


class ConvergenceWarning(UserWarning):
    """Warning emitted when a method returns a result flagged ``converged=False``."""
