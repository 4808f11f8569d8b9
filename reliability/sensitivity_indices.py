"""Global sensitivity: first-order and total Sobol indices with bootstrap confidence intervals.

For a model ``Y = f(X)`` with *independent* inputs (or independent groups of inputs) the
first-order index of group ``i`` is ``S_i = Var(E[Y | X_i]) / Var(Y)`` and the total index
``ST_i = E[Var(Y | X_~i)] / Var(Y)``. With two independent base samples ``A`` and ``B``
(``n`` rows each) and ``AB_i`` = ``A`` with the columns of group ``i`` taken from ``B``
(Saltelli et al. 2010, "Variance based sensitivity analysis of model output", Table 2):

.. math::

    S_i \\approx \\frac{\\frac1n \\sum_j f(B)_j (f(AB_i)_j - f(A)_j)}{V}, \\qquad
    ST_i \\approx \\frac{\\frac1{2n} \\sum_j (f(A)_j - f(AB_i)_j)^2}{V}
    \\quad \\text{(Jansen 1999)},

with ``V`` the sample variance of ``f(A)`` and ``f(B)`` together; the cost is ``(G + 2) n``
evaluations for ``G`` groups. The outputs are centred first (every ``f`` minus the sample mean
of ``f(A)`` and ``f(B)``): the indices are invariant under a constant shift of ``Y``, but the
first-order estimator's variance grows with ``E[Y]^2`` (its summands hold
``E[Y] (f(AB_i) - f(A))``), so without centring an output of large mean and small spread (an
angle of tenths of a degree spread by hundredths) would have first-order errors of order 1.
Confidence intervals are bootstrap percentile intervals over the ``n`` rows (the same
resampled rows for ``A``, ``B`` and every ``AB_i``).

The base samples are drawn in the independent standard space ``u`` and mapped by
:meth:`~reliability.RandomVector.to_x`; swapping the ``u`` columns of a group swaps exactly
its ``x`` values when the copula does not couple groups. Sobol indices are defined for
independent inputs: a copula correlating two different groups is refused (put correlated
variables in one group, whose index is then that of the group). A random block (e.g. a
clearance ball) is always kept whole in one group.

Reproducibility: the base samples and the bootstrap come from two children of one
:class:`numpy.random.SeedSequence`, all points are drawn before being evaluated in chunks of
``batch_size`` rows (optionally through an executor's ``map``), and the estimators are computed
on the assembled arrays, so the result does not depend on the chunk size or the executor.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .designs import MapFn, as_seed_sequence, evaluate_in_chunks, standard_normal_design
from .exceptions import InputError, LimitStateError
from .random_vector import RandomVector
from .results import FrozenResult
from .variables import RandomBlock, RngLike

__all__ = ["SobolResult", "sobol_indices"]


@dataclass(frozen=True, eq=False)
class SobolResult(FrozenResult):
    """First-order and total Sobol indices of ``k`` outputs for ``G`` input groups.

    Index arrays have shape ``(k, G)`` (outputs along the first axis, groups along the
    second, in the order of ``groups``).

    Attributes:
        first: First-order indices ``S_i`` (Saltelli 2010 estimator).
        total: Total indices ``ST_i`` (Jansen estimator).
        first_low, first_high: Bootstrap percentile interval of ``first``.
        total_low, total_high: Bootstrap percentile interval of ``total``.
        mean: Sample mean of each output, shape ``(k,)``.
        variance: Sample variance ``V`` of each output, shape ``(k,)``.
        groups: Names of the input groups.
        members: Coordinate names of each group.
        outputs: Names of the outputs.
        n_base: Rows ``n`` of each base sample.
        n_evaluations: Model evaluations ``(G + 2) n``.
        n_bootstrap: Bootstrap resamples.
        confidence: Level of the intervals.
        design: Design of the base samples (``"mc"`` or ``"sobol"``).
    """

    first: NDArray[np.float64]
    total: NDArray[np.float64]
    first_low: NDArray[np.float64]
    first_high: NDArray[np.float64]
    total_low: NDArray[np.float64]
    total_high: NDArray[np.float64]
    mean: NDArray[np.float64]
    variance: NDArray[np.float64]
    groups: tuple[str, ...]
    members: tuple[tuple[str, ...], ...]
    outputs: tuple[str, ...]
    n_base: int
    n_evaluations: int
    n_bootstrap: int
    confidence: float
    design: str

    def _row(self, output: str | int) -> int:
        if isinstance(output, str):
            if output not in self.outputs:
                raise InputError(f"SobolResult: no output named {output!r}, have {self.outputs}")
            return self.outputs.index(output)
        return int(output)

    def first_dict(self, output: str | int = 0) -> dict[str, float]:
        """``{group: S_i}`` of one output (by name or position)."""
        return dict(zip(self.groups, map(float, self.first[self._row(output)]), strict=True))

    def total_dict(self, output: str | int = 0) -> dict[str, float]:
        """``{group: ST_i}`` of one output (by name or position)."""
        return dict(zip(self.groups, map(float, self.total[self._row(output)]), strict=True))


def _partition(
    variables: RandomVector, groups: Mapping[str, Sequence[str]] | None
) -> tuple[tuple[str, ...], list[NDArray[np.intp]], list[NDArray[np.intp]]]:
    """Reported group names and columns, and the full partition used for the checks."""
    names = variables.names or ()
    component_of = np.empty(variables.dim, dtype=int)
    for c, sl in enumerate(variables.slices):
        component_of[sl] = c
    if groups is None:
        labels, cols = [], []
        for c, (var, sl) in enumerate(zip(variables.variables, variables.slices, strict=True)):
            if isinstance(var, RandomBlock):
                labels.append(var.name or f"block{c + 1}")
            else:
                labels.append(names[sl.start])
            cols.append(np.arange(sl.start, sl.stop))
    else:
        labels, cols, seen = [], [], {}
        for label, members in groups.items():
            if isinstance(members, str):
                raise InputError(
                    f"sobol_indices: group {label!r} must list variable names, got {members!r}"
                )
            idx = []
            for m in members:
                j = variables.index(m)
                if j in seen:
                    raise InputError(
                        f"sobol_indices: variable {m!r} is in groups {seen[j]!r} and {label!r}"
                    )
                seen[j] = label
                idx.append(j)
            if not idx:
                raise InputError(f"sobol_indices: group {label!r} is empty")
            labels.append(str(label))
            cols.append(np.array(sorted(idx)))
    partition = list(cols)
    covered = np.zeros(variables.dim, dtype=bool)
    for c in cols:
        covered[c] = True
    for sl in variables.slices:  # the rest, component by component (a block stays whole)
        rest = np.flatnonzero(~covered[sl]) + sl.start
        if rest.size:
            partition.append(rest)
    for c, sl in enumerate(variables.slices):
        if sl.stop - sl.start > 1:
            owners = {k for k, p in enumerate(partition) if np.any(component_of[p] == c)}
            if len(owners) > 1:
                raise InputError(
                    f"sobol_indices: the coordinates {names[sl]!r} of a random block are "
                    f"dependent and must be in one group"
                )
    R = variables.copula.correlation  # type: ignore[union-attr]
    owner = np.empty(variables.dim, dtype=int)
    for k, p in enumerate(partition):
        owner[p] = k
    for i in range(variables.dim):
        for j in range(i):
            if R[i, j] != 0.0 and owner[i] != owner[j]:
                raise InputError(
                    f"sobol_indices: Sobol indices assume independent inputs, but {names[j]!r} "
                    f"and {names[i]!r} are correlated (rho={R[i, j]:g}); put them in one group"
                )
    return tuple(labels), cols, partition


def _as_outputs(values: ArrayLike, n: int) -> NDArray[np.float64]:
    out = np.asarray(values, dtype=float)
    if out.ndim == 1:
        out = out[:, None]
    if out.ndim != 2 or out.shape[0] != n:
        raise LimitStateError(f"f(X) must return shape ({n},) or ({n}, k), got {out.shape}")
    bad = ~np.isfinite(out)
    if np.any(bad):
        row = int(np.argwhere(bad)[0][0])
        raise LimitStateError(f"f(X) returned a non-finite value in row {row} of a chunk")
    return out


def _estimate(fa: NDArray, fb: NDArray, fab: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Saltelli-2010 first-order and Jansen total indices and ``V``; arrays (n, k), (G, n, k).

    The outputs are expected centred (see the module docstring)."""
    variance = np.var(np.concatenate([fa, fb]), axis=0, ddof=1)
    safe = np.where(variance > 0.0, variance, np.nan)
    first = np.mean(fb[None] * (fab - fa[None]), axis=1) / safe
    total = 0.5 * np.mean((fa[None] - fab) ** 2, axis=1) / safe
    return first.T, total.T, variance


def _model_on_u(
    f: Callable[[NDArray[np.float64]], ArrayLike],
    variables: RandomVector,
    chunk: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``f`` at the physical points of standard points ``chunk``, as an ``(m, k)`` array."""
    return _as_outputs(f(variables.to_x(chunk)), chunk.shape[0])


def sobol_indices(
    f: Callable[[NDArray[np.float64]], ArrayLike],
    variables: RandomVector,
    *,
    n: int,
    rng: RngLike,
    groups: Mapping[str, Sequence[str]] | None = None,
    design: str = "mc",
    n_bootstrap: int = 200,
    confidence: float = 0.95,
    batch_size: int = 10**4,
    map_fn: MapFn | None = None,
    outputs: Sequence[str] | None = None,
) -> SobolResult:
    """First-order (Saltelli 2010) and total (Jansen) Sobol indices with bootstrap intervals.

    Args:
        f: Batched model ``f(X) -> (m,)`` or ``(m, k)`` for physical points ``X`` ``(m, d)``.
        variables: The inputs; independent, or with a copula only *inside* groups.
        n: Rows of each base sample (a power of 2 for ``design="sobol"``); the model is
            evaluated ``(G + 2) n`` times.
        rng: Seed, SeedSequence or Generator.
        groups: Optional ``{label: [variable names]}``; default one group per scalar variable
            and per random block. Variables in no group are resampled with ``A`` only.
        design: ``"mc"`` (independent base samples) or ``"sobol"`` (the two base samples are
            the two halves of one scrambled Sobol' sequence of dimension ``2d``; the bootstrap
            interval then only indicates the spread).
        n_bootstrap: Bootstrap resamples (>= 0; 0: the intervals are NaN).
        confidence: Level of the percentile intervals.
        batch_size: Rows per model call (the result does not depend on it).
        map_fn: Optional ``map``-like callable (e.g. ``executor.map``) to evaluate the chunks;
            results are assembled in order, so they do not depend on the executor.
        outputs: Optional names of the ``k`` outputs (default ``"y1"``, ``"y2"``, ...).

    Returns:
        :class:`SobolResult`.

    Raises:
        InputError: On invalid options, unknown or repeated group members, a split random
            block, or a copula correlating two groups.
        LimitStateError: If ``f`` returns the wrong shape or non-finite values.
    """
    if design not in ("mc", "sobol"):
        raise InputError(f"sobol_indices: design must be 'mc' or 'sobol', got {design!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise InputError(f"sobol_indices: n must be an integer >= 2, got n={n!r}")
    if isinstance(n_bootstrap, bool) or not isinstance(n_bootstrap, (int, np.integer)):
        raise InputError(f"sobol_indices: n_bootstrap must be an integer >= 0, got {n_bootstrap!r}")
    if n_bootstrap < 0:
        raise InputError(f"sobol_indices: n_bootstrap must be an integer >= 0, got {n_bootstrap}")
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise InputError(f"sobol_indices: confidence must be in (0, 1), got {confidence!r}")
    labels, cols, _ = _partition(variables, groups)
    d, n = variables.dim, int(n)
    ss_sample, ss_boot = as_seed_sequence(rng).spawn(2)
    base = standard_normal_design(n, 2 * d, design=design, rng=ss_sample)
    a, b = base[:, :d], base[:, d:]
    stacked = [a, b]
    for c in cols:
        ab = a.copy()
        ab[:, c] = b[:, c]
        stacked.append(ab)
    points = np.concatenate(stacked)

    # a partial of module-level functions: picklable when f is, so map_fn may ship it to
    # worker processes
    run = functools.partial(_model_on_u, f, variables)
    values = evaluate_in_chunks(run, points, batch_size, map_fn=map_fn)
    k = values.shape[1]
    names_out = tuple(outputs) if outputs is not None else tuple(f"y{i + 1}" for i in range(k))
    if len(names_out) != k:
        raise InputError(f"sobol_indices: {len(names_out)} output names for {k} outputs")
    mean = np.mean(values[: 2 * n], axis=0)
    centred = values - mean  # a constant shift: same indices, far smaller estimator variance
    fa, fb = centred[:n], centred[n : 2 * n]
    fab = centred[2 * n :].reshape(len(cols), n, k)
    first, total, variance = _estimate(fa, fb, fab)
    for i in np.flatnonzero(~(variance > 0.0)):
        warnings.warn(
            f"sobol_indices: output {names_out[i]!r} has zero variance over the sample; its "
            f"indices are undefined (NaN)",
            RuntimeWarning,
            stacklevel=2,
        )
    nan = np.full_like(first, np.nan)
    f_lo, f_hi, t_lo, t_hi = nan, nan.copy(), nan.copy(), nan.copy()
    if n_bootstrap > 0:
        gen = np.random.default_rng(ss_boot)
        boot_first = np.empty((n_bootstrap, *first.shape))
        boot_total = np.empty_like(boot_first)
        for r in range(n_bootstrap):
            idx = gen.integers(0, n, n)
            boot_first[r], boot_total[r], _ = _estimate(fa[idx], fb[idx], fab[:, idx])
        q = [50.0 * (1.0 - confidence), 50.0 * (1.0 + confidence)]
        f_lo, f_hi = np.percentile(boot_first, q, axis=0)
        t_lo, t_hi = np.percentile(boot_total, q, axis=0)
    names = variables.names or ()
    return SobolResult(
        first=first,
        total=total,
        first_low=f_lo,
        first_high=f_hi,
        total_low=t_lo,
        total_high=t_hi,
        mean=mean,
        variance=variance,
        groups=labels,
        members=tuple(tuple(names[j] for j in c) for c in cols),
        outputs=names_out,
        n_base=n,
        n_evaluations=int(points.shape[0]),
        n_bootstrap=int(n_bootstrap),
        confidence=float(confidence),
        design=design,
    )
