"""Limit-state functions ``g(x)`` with gradients, call counting and batch evaluation.

Convention: ``g(x) > 0`` is safe and ``g(x) <= 0`` is failure (the surface ``g = 0`` is counted
as failure; it has probability zero for continuous variables). The same wrapper also serves for a
plain response ``Y(x)`` of an :class:`~reliability.IntervalEvent` (``lower < Y < upper``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InputError, LimitStateError

__all__ = ["LimitState", "LimitStateLike", "as_limit_state"]

ScalarFn = Callable[[NDArray[np.float64]], float]
VectorFn = Callable[[NDArray[np.float64]], ArrayLike]


class LimitState:
    """A scalar function of the physical variables with its gradient.

    Args:
        g: ``g(x) -> float`` for a point ``x`` of shape ``(d,)``. May be ``None`` when
            ``g_batch`` is given (``g`` is then ``g_batch`` on one row).
        grad: Optional analytic gradient ``grad(x) -> (d,)``. Without it, central finite
            differences are used: ``dg/dx_i = (g(x + h_i e_i) - g(x - h_i e_i)) / (2 h_i)``.
        g_batch: Optional vectorized evaluation ``g_batch(X) -> (n,)`` for ``X`` of shape
            ``(n, d)``, used by the sampling methods. Defaults to a loop over the rows.
        hessian: Optional analytic Hessian ``hessian(x) -> (d, d)`` in x-space, used by SORM.
        name: Name used in messages.
        fd_step: Finite-difference step.
        fd_relative: If True the step is ``h_i = fd_step * max(|x_i|, 1)``, else ``fd_step``.

    Attributes:
        n_calls: Number of points at which ``g`` was evaluated (single, batch and finite
            difference evaluations alike).
        n_grad_calls: Number of gradient requests (analytic or finite-difference).

    Raises:
        InputError: If ``g``/``g_batch`` are both missing or not callable, or ``fd_step <= 0``.
    """

    def __init__(
        self,
        g: ScalarFn | None,
        grad: VectorFn | None = None,
        *,
        g_batch: VectorFn | None = None,
        hessian: VectorFn | None = None,
        name: str = "g",
        fd_step: float = 1e-6,
        fd_relative: bool = True,
    ) -> None:
        if g is None and g_batch is None:
            raise InputError(f"LimitState {name!r}: give g or g_batch, got g=None, g_batch=None")
        for key, fn in (("g", g), ("grad", grad), ("g_batch", g_batch), ("hessian", hessian)):
            if fn is not None and not callable(fn):
                raise InputError(f"LimitState {name!r}: {key} must be callable, got {fn!r}")
        if not (isinstance(fd_step, (int, float)) and np.isfinite(fd_step) and fd_step > 0):
            raise InputError(f"LimitState {name!r}: fd_step must be > 0, got fd_step={fd_step!r}")
        self.g_func = g
        self.grad_func = grad
        self.batch_func = g_batch
        self.hessian_func = hessian
        self.name = name
        self.fd_step = float(fd_step)
        self.fd_relative = bool(fd_relative)
        self.n_calls = 0
        self.n_grad_calls = 0

    def __repr__(self) -> str:
        return (
            f"LimitState(name={self.name!r}, analytic_gradient={self.has_gradient}, "
            f"n_calls={self.n_calls}, n_grad_calls={self.n_grad_calls})"
        )

    @property
    def has_gradient(self) -> bool:
        """True if an analytic gradient was given."""
        return self.grad_func is not None

    @property
    def has_hessian(self) -> bool:
        """True if an analytic Hessian was given."""
        return self.hessian_func is not None

    def reset_counters(self) -> None:
        """Set ``n_calls`` and ``n_grad_calls`` back to zero."""
        self.n_calls = 0
        self.n_grad_calls = 0

    def _raw_g(self, x: NDArray[np.float64]) -> float:
        if self.g_func is not None:
            value = self.g_func(x)
        else:
            value = np.asarray(self.batch_func(x[None, :]), dtype=float).reshape(-1)[0]  # type: ignore[misc]
        try:
            return float(value)
        except (TypeError, ValueError):
            raise LimitStateError(
                f"limit state {self.name!r} must return a scalar, got {value!r} at x={x!r}"
            ) from None

    def __call__(self, x: ArrayLike) -> float:
        """Evaluate ``g`` at one point ``x`` (shape ``(d,)``).

        Raises:
            LimitStateError: If ``g`` returns NaN/inf or a non-scalar.
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 1:
            raise InputError(f"limit state {self.name!r}: x must be 1-D, got shape {x.shape}")
        value = self._raw_g(x)
        self.n_calls += 1
        if not np.isfinite(value):
            raise LimitStateError(f"limit state {self.name!r} returned {value} at x={x!r}")
        return value

    def gradient(self, x: ArrayLike) -> NDArray[np.float64]:
        """Gradient ``dg/dx`` at ``x``: analytic if given, else central finite differences.

        Raises:
            LimitStateError: If the gradient has the wrong shape or non-finite entries.
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 1:
            raise InputError(f"limit state {self.name!r}: x must be 1-D, got shape {x.shape}")
        self.n_grad_calls += 1
        if self.grad_func is not None:
            grad = np.asarray(self.grad_func(x), dtype=float)
            if grad.shape != x.shape:
                raise LimitStateError(
                    f"gradient of limit state {self.name!r} has shape {grad.shape}, "
                    f"expected {x.shape}, at x={x!r}"
                )
        else:
            grad = self.fd_gradient(x)
        if not np.all(np.isfinite(grad)):
            raise LimitStateError(
                f"gradient of limit state {self.name!r} is not finite ({grad!r}) at x={x!r}"
            )
        return grad

    def fd_step_vector(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Finite-difference steps ``h_i`` used at ``x``."""
        if self.fd_relative:
            return self.fd_step * np.maximum(np.abs(x), 1.0)
        return np.full(x.shape, self.fd_step)

    def fd_gradient(self, x: ArrayLike) -> NDArray[np.float64]:
        """Central finite-difference gradient at ``x`` (``2 d`` evaluations of ``g``)."""
        x = np.asarray(x, dtype=float)
        h = self.fd_step_vector(x)
        steps = np.diag(h)
        points = np.concatenate([x + steps, x - steps])
        values = self.batch(points)
        d = x.size
        return (values[:d] - values[d:]) / (2.0 * h)

    def batch(self, X: ArrayLike) -> NDArray[np.float64]:
        """Evaluate ``g`` on the rows of ``X`` (shape ``(n, d)``), returning shape ``(n,)``.

        Uses ``g_batch`` if given, else a loop over the rows.

        Raises:
            LimitStateError: If the output has the wrong shape or contains NaN/inf.
        """
        X = np.asarray(X, dtype=float)
        if X.ndim != 2:
            raise InputError(f"limit state {self.name!r}: X must be 2-D, got shape {X.shape}")
        n = X.shape[0]
        if self.batch_func is not None:
            values = np.asarray(self.batch_func(X), dtype=float)
            if values.shape != (n,):
                values = values.reshape(-1) if values.size == n else values
            if values.shape != (n,):
                raise LimitStateError(
                    f"g_batch of limit state {self.name!r} returned shape {values.shape}, "
                    f"expected ({n},)"
                )
        else:
            values = np.fromiter((self._raw_g(row) for row in X), dtype=float, count=n)
        self.n_calls += n
        bad = ~np.isfinite(values)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise LimitStateError(
                f"limit state {self.name!r} returned {values[i]} at x={X[i]!r} "
                f"({int(bad.sum())} non-finite values out of {n})"
            )
        return values

    def hessian(self, x: ArrayLike) -> NDArray[np.float64]:
        """Analytic Hessian ``d2g/dx2`` at ``x``, shape ``(d, d)``.

        Raises:
            InputError: If no analytic Hessian was given.
        """
        if self.hessian_func is None:
            raise InputError(f"limit state {self.name!r} has no analytic hessian")
        x = np.asarray(x, dtype=float)
        hess = np.asarray(self.hessian_func(x), dtype=float)
        if hess.shape != (x.size, x.size) or not np.all(np.isfinite(hess)):
            raise LimitStateError(
                f"hessian of limit state {self.name!r} must be finite of shape "
                f"({x.size}, {x.size}), got {hess!r} at x={x!r}"
            )
        return hess

    def affine(self, offset: float, scale: float, *, name: str | None = None) -> LimitState:
        """New limit state ``offset + scale * self(x)``, with its own call counters.

        Used to turn a response ``Y`` into the limit states ``upper - Y`` and ``Y - lower`` of
        an :class:`~reliability.IntervalEvent`.
        Analytic gradient, Hessian and batch functions carry over.
        """
        offset, scale = float(offset), float(scale)
        g0, grad0, batch0, hess0 = self.g_func, self.grad_func, self.batch_func, self.hessian_func
        g = None if g0 is None else (lambda x: offset + scale * float(g0(x)))
        grad = None if grad0 is None else (lambda x: scale * np.asarray(grad0(x), dtype=float))
        batch = (
            None
            if batch0 is None
            else (lambda X: offset + scale * np.asarray(batch0(X), dtype=float))
        )
        hess = None if hess0 is None else (lambda x: scale * np.asarray(hess0(x), dtype=float))
        return LimitState(
            g,
            grad,
            g_batch=batch,
            hessian=hess,
            name=name or f"{offset:g} + {scale:g} * {self.name}",
            fd_step=self.fd_step,
            fd_relative=self.fd_relative,
        )


LimitStateLike = LimitState | ScalarFn
"""A :class:`LimitState` or a plain callable ``g(x) -> float`` (wrapped on the fly)."""


def as_limit_state(obj: LimitStateLike, *, name: str = "g") -> LimitState:
    """Return ``obj`` if it is a :class:`LimitState`, else wrap the callable ``obj``.

    Raises:
        InputError: If ``obj`` is neither.
    """
    if isinstance(obj, LimitState):
        return obj
    if callable(obj):
        return LimitState(obj, name=name)
    raise InputError(f"expected a LimitState or a callable g(x), got {obj!r}")
