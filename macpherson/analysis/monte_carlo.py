"""Monte Carlo on the full nonlinear model: at travel positions (every sample re-solves
the equilibrium there) and over the whole travel (every sample a whole sweep, a series system
over the positions), in chunks over local processes or a Dask cluster
(:func:`macpherson.execution.parallel.run_chunks`), drawn as
:mod:`macpherson.analysis.sampling` says (independent samples, or replicated LHS / Sobol'
designs, with the interval each allows).

A Monte Carlo sample whose equilibrium fails (a tolerance combination so far from nominal
that the chord iteration from the nominal solution diverges) is retried by continuation
(:func:`macpherson.analysis.sample_solve.continued_values`). A sample that still fails does
not assemble: it counts as outside the specification (the conservative reading), each
estimate reports how many of its samples failed (``failed_samples``), and one log line
(logger ``macpherson``) names the sample's index, its chunk's seed and its largest
standardized variables. With ``strict`` the run stops at the first such sample instead,
saying that it is a sample, not the nominal design. Chunks and their seeds do not depend on
the workers, so neither do the failures.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import reliability as rel
from macpherson.analysis.estimates import PointEstimate
from macpherson.analysis.sample_solve import (
    continuation,
    continued_values,
    model_context,
    model_source,
)
from macpherson.analysis.sampling import (
    DesignChunk,
    SamplingOptions,
    SamplingPlan,
    draw,
    sampling_options,
)
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import ToleranceSpec
from macpherson.exceptions import AssemblyError, ExecutionError
from macpherson.execution.parallel import run_chunks
from macpherson.sensitivity.perturbed import DesignMap, PositionModel
from macpherson.solve.sweep import sweep
from reliability.results import freeze_fields

__all__ = [
    "FailedSample",
    "MonteCarloSamples",
    "monte_carlo_at",
    "whole_travel_monte_carlo",
    "monte_carlo_chunk",
    "ChunkValues",
    "sampled_std",
]

#: Standardized variables named in the log line of a failed sample.
_N_LARGEST = 3


log = logging.getLogger("macpherson")


@dataclass(frozen=True)
class FailedSample:
    """A Monte Carlo sample whose equilibrium failed, even by continuation.

    Attributes:
        index: Sample index in the run (chunk order).
        chunk: Its chunk; entropy, spawn_key: the chunk's ``SeedSequence`` (the sample is row
            ``index - first index of the chunk`` of that chunk's draw).
        travel: Position where it failed [m].
        largest: The largest standardized variables ``(name, u)`` (u-space, by |u|).
        error: The solver's message.
    """

    index: int
    chunk: int
    entropy: int
    spawn_key: tuple[int, ...]
    travel: float
    largest: tuple[tuple[str, float], ...]
    error: str

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    def message(self) -> str:
        """The log line."""
        big = ", ".join(f"{n} {u:+.2f}" for n, u in self.largest)
        return (
            f"Monte Carlo sample {self.index} (chunk {self.chunk}, SeedSequence entropy "
            f"{self.entropy} spawn_key {self.spawn_key}) does not assemble at travel "
            f"{self.travel * 1e3:+.1f} mm ({self.error}); largest standardized variables: "
            f"{big}"
        )


@dataclass(frozen=True)
class _Chunk:
    """What a Monte Carlo chunk returns: its values (NaN for failed samples) and failures."""

    values: np.ndarray
    failures: tuple[FailedSample, ...] = ()
    inputs: np.ndarray | None = None


def _failure(
    ctx: dict,
    rv: rel.RandomVector,
    x: np.ndarray,
    row: int,
    seed: np.random.SeedSequence | DesignChunk,
    travel: float,
    exc: Exception,
) -> FailedSample:
    """The record of row ``row`` of the chunk drawn from ``seed``: every chunk before the
    k-th is full (:func:`~macpherson.execution.parallel.chunk_seeds`), so it starts at
    ``k chunk``; a design's chunk knows its first sample."""
    u = rv.to_u(x[None, :])[0]
    order = np.argsort(-np.abs(u))[:_N_LARGEST]
    key = tuple(int(k) for k in seed.spawn_key)
    if isinstance(seed, DesignChunk):  # row ``start + row`` of its replicate's design
        k, index = seed.index, seed.first + row
    else:
        k = key[-1] if key else 0
        index = k * int(ctx.get("chunk", 0)) + row
    return FailedSample(
        index,
        k,
        int(seed.entropy),
        key,
        float(travel),
        tuple((rv.names[k], float(u[k])) for k in order),
        str(exc),
    )


def _strict_error(f: FailedSample) -> AssemblyError:
    return AssemblyError(
        f"{f.message()}: a Monte Carlo sample, not the nominal design (which assembles); "
        "without --strict it counts as outside the specification"
    )


def _mc_chunk(
    ctx, seed: np.random.SeedSequence, n: int, names: tuple[str, ...], tolerances
) -> _Chunk:
    """(n, n_positions, n_names) characteristic values of n samples; a sample that fails
    even by continuation gets NaN there (``ctx["strict"]``: raises instead)."""
    pms = ctx["pms"]
    rv = ctx["tol"].random_vector(tolerances, nominal=pms[0].map.nominal)
    x = draw(rv, seed, n)
    out = np.empty((n, len(pms), len(names)))
    failures = []
    for j, pm in enumerate(pms):  # every sample of the chunk at once (batched Newton)
        try:
            v = pm.values_batch(x)
            out[:, j] = np.stack([v[k] for k in names], axis=1)
            continue
        except AssemblyError:
            pass
        for i in range(n):  # one sample failed: one by one, by continuation if needed
            try:
                try:
                    vi = pm.values(x[i])
                except AssemblyError:
                    vi = continued_values(pm, x[i])
                out[i, j] = [vi[k] for k in names]
            except AssemblyError as exc:
                f = _failure(ctx, rv, x[i], i, seed, pm.travel, exc)
                if ctx.get("strict", False):
                    raise _strict_error(f) from None
                failures.append(f)
                out[i, j] = np.nan
    return _Chunk(out, tuple(failures), x)


def _sweep_chunk(
    ctx,
    seed: np.random.SeedSequence,
    n: int,
    names: tuple[str, ...],
    tolerances,
    travel: np.ndarray,
) -> _Chunk:
    """(n, n_travel, n_names) characteristic values over whole sweeps of n samples; a sample
    whose sweep fails even from a design position reached by continuation gets NaN."""
    sm, tol = ctx["sm"], ctx["tol"]
    dmap = DesignMap.build(sm, tol)
    rv = tol.random_vector(tolerances, nominal=dmap.nominal)
    x = draw(rv, seed, n)
    out = np.empty((n, travel.size, len(names)))
    failures = []
    for i in range(n):
        try:
            try:
                q, rates = dmap.apply(sm.q0, x[i])
                res = sweep(sm, travel, q_start=q, rates=rates, checks=False)
            except AssemblyError:
                q, rates = _continued_design(ctx, dmap, x[i])
                res = sweep(sm, travel, q_start=q, rates=rates, checks=False)
            out[i] = np.stack([res.values[k] for k in names], axis=1)
        except AssemblyError as exc:
            at = exc.travel if exc.travel is not None else 0.0
            f = _failure(ctx, rv, x[i], i, seed, at, exc)
            if ctx.get("strict", False):
                raise _strict_error(f) from None
            failures.append(f)
            out[i] = np.nan
    return _Chunk(out, tuple(failures), x)


def _continued_design(ctx, dmap: DesignMap, x: np.ndarray):
    """Design configuration (and bushing rates) of ``x`` at travel 0, by continuation from
    the nominal design (:data:`~macpherson.analysis.sample_solve.CONTINUATION`)."""
    pm = ctx.get("pm0")
    if pm is None:
        pm = ctx["pm0"] = PositionModel(ctx["sm"], ctx["tol"], 0.0)

    def step(xt: np.ndarray, start: tuple | None) -> tuple:
        eq, rates = pm.solve(xt, start=None if start is None else start[:2])
        return xt, eq, rates

    _, eq, rates = continuation(pm.x0, x, step)
    return eq.q, rates


def sampled_std(x: np.ndarray) -> float:
    """Standard deviation of the samples that assembled (NaN when none did)."""
    ok = x[np.isfinite(x)]
    return float(np.std(ok)) if ok.size else float("nan")


def _mean(plan: SamplingPlan, values: np.ndarray, replicate: np.ndarray | None) -> dict:
    """``{"mean": ..., "mean_ci": (low, high)}`` of a sampled characteristic [SI]
    (:meth:`~macpherson.analysis.sampling.SamplingPlan.mean_estimate`)."""
    m, ci = plan.mean_estimate(values, replicate)
    return {"mean": m, "mean_ci": ci}


def _completed(parts, plan: SamplingPlan) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """The samples that count of the completed chunks (all of them, or for a design those of
    its complete replicates), their inputs, their replicate indices, and the partial-run
    details (``{}`` for a complete run); an interrupted run with no completed chunk re-raises.
    Each failed sample is logged once."""
    n = sum(plan.chunks[i][1] for i in parts.indices)
    if not parts:
        raise KeyboardInterrupt
    for p in parts:
        for f in p.failures:
            log.warning("%s; counted as outside the specification", f.message())
    vals = np.concatenate([p.values for p in parts], axis=0)
    inputs = np.concatenate([p.inputs for p in parts], axis=0)
    if vals.shape[0] != n:
        raise ExecutionError(f"{vals.shape[0]} samples returned for {n} asked")
    keep = plan.rows_kept(parts.indices)
    replicate = plan.replicate_of_rows(parts.indices)[keep] if plan.per_replicate else None
    if not parts.interrupted:
        return vals, inputs, replicate, {}
    partial = {"partial": True, "chunks": (len(parts), parts.n_chunks)}
    return vals[keep], inputs[keep], replicate, partial


def _point_estimate(
    plan: SamplingPlan,
    name: str,
    method: str,
    travel: float,
    inside: np.ndarray,
    replicate: np.ndarray | None,
    failed: int,
    details: dict,
) -> PointEstimate:
    """The estimate of P(inside) from the kept samples' flags, with the design's interval."""
    r, ci, how = plan.estimate(inside, replicate)
    return PointEstimate(
        name,
        method,
        travel,
        r,
        ci,
        int(inside.size),
        details={**details, **how},
        failed_samples=failed,
    )


def monte_carlo_at(
    urdf: str | Path | SuspensionSpec,
    tolerances_path: str | Path | ToleranceSpec,
    positions: Sequence[float],
    limits: dict[str, tuple[np.ndarray, np.ndarray]],
    *,
    options: SamplingOptions | None = None,
    mode: str = "compliant",
    tolerances: np.ndarray | None = None,
    guesses: Sequence | None = None,
    return_samples: bool = False,
    **sampling,
) -> dict[str, list[PointEstimate]] | tuple[dict[str, list[PointEstimate]], MonteCarloSamples]:
    """Monte Carlo on the full nonlinear model at given positions.

    Args:
        urdf, tolerances_path: Files (workers rebuild the model from them), or the
            in-memory :class:`~macpherson.description.spec.SuspensionSpec` and
            :class:`~macpherson.description.tolerances.ToleranceSpec` (sent to the workers).
        positions: Travel positions [m].
        limits: name -> (lower, upper) arrays over ``positions`` [SI] (absolute bands).
        options: :class:`~macpherson.analysis.sampling.SamplingOptions` (default: 2000
            samples, chunks of 250, design ``"random"``, seed 0).
        **sampling: Any :class:`~macpherson.analysis.sampling.SamplingOptions` field as a
            keyword, overriding ``options``: ``n_samples`` (each re-solves the equilibrium at
            every position), ``seed`` (results do not depend on the workers or the executor),
            ``design`` (``"random"``, ``"lhs"``, ``"sobol"``) and ``replicates``, ``chunk``
            (samples per task), ``confidence``, ``workers``, ``scheduler`` and ``executor``
            (:func:`macpherson.execution.parallel.run_chunks`), ``on_interrupt``
            (``"partial"``: a ``KeyboardInterrupt`` returns the estimates of the chunks
            completed by then, ``details["partial"]`` True), ``progress``, ``strict`` (stop at
            the first sample that does not assemble, ``AssemblyError`` naming it, instead of
            counting it as outside the specification).
        tolerances: Tolerances in file units (default: the file's).
        guesses: Optional nominal (q, lam) per position (e.g. from a sweep).
        return_samples: Also return the samples (:class:`MonteCarloSamples`: the inputs and
            the characteristics of every sample), as ``(estimates, samples)``.

    Raises:
        ModelError: an unknown or invalid sampling option (one line).
    """
    opts = sampling_options(options, **sampling).resolved(n_samples=2000, chunk=250)
    plan = SamplingPlan.build(opts)
    names = tuple(limits)
    g = tuple(guesses) if guesses is not None else None
    parts = run_chunks(
        _mc_chunk,
        [(s, n, names, tolerances) for s, n in plan.chunks],
        initializer=model_context,
        initargs=(
            model_source(urdf),
            model_source(tolerances_path),
            mode,
            tuple(map(float, positions)),
            g,
            opts.chunk,
            opts.strict,
        ),
        **opts.where,
        progress=opts.progress,
        desc="Monte Carlo",
        on_interrupt=opts.on_interrupt,
    )
    vals, inputs, replicate, partial = _completed(parts, plan)
    out: dict[str, list[PointEstimate]] = {}
    for k, name in enumerate(names):
        lo, up = limits[name]
        inside = (vals[:, :, k] > lo[None, :]) & (vals[:, :, k] < up[None, :])
        out[name] = [
            _point_estimate(
                plan,
                name,
                "mc",
                float(s),
                inside[:, j],
                replicate,
                int(np.isnan(vals[:, j, k]).sum()),
                {
                    "std": sampled_std(vals[:, j, k]),
                    **_mean(plan, vals[:, j, k], replicate),
                    **partial,
                },
            )
            for j, s in enumerate(positions)
        ]
    if not return_samples:
        return out
    tol = (
        tolerances_path
        if isinstance(tolerances_path, ToleranceSpec)
        else model_context(model_source(urdf), model_source(tolerances_path), mode, (), None)["tol"]
    )
    return out, MonteCarloSamples(
        tuple(map(float, positions)),
        names,
        tol.component_names,
        tuple(
            (tol.variables[c.variable].unit, tol.variables[c.variable].factor)
            for c in tol.components
        ),
        inputs,
        vals,
        {n: (np.asarray(limits[n][0], float), np.asarray(limits[n][1], float)) for n in names},
        int(opts.seed),
        opts.design,
    )


@dataclass(frozen=True)
class MonteCarloSamples:
    """The samples of a Monte Carlo run at positions (from ``monte_carlo_at(...,
    return_samples=True)``).

    Attributes:
        positions: Travel positions [m]; names: characteristics; components: input names;
            component_units: (file unit, SI per file unit) of each input.
        inputs: (n, n_components) sampled designs [SI: offsets in m/rad, rates in N/m,
            N m/rad].
        outputs: (n, n_positions, n_names) characteristic values [SI]; NaN where a sample
            did not assemble.
        limits: name -> (lower, upper) over the positions [SI].
        seed: The run's seed.
        design: The run's sampling design (``"random"``: independent samples; ``"lhs"``,
            ``"sobol"``: replicated designs, whose samples are not independent).
    """

    positions: tuple[float, ...]
    names: tuple[str, ...]
    components: tuple[str, ...]
    component_units: tuple[tuple[str, float], ...]
    inputs: np.ndarray = field(repr=False)
    outputs: np.ndarray = field(repr=False)
    limits: dict = field(repr=False)
    seed: int = 0
    design: str = "random"

    def __post_init__(self) -> None:
        for a in (self.inputs, self.outputs, *(v for lu in self.limits.values() for v in lu)):
            a.flags.writeable = False

    @property
    def n_samples(self) -> int:
        return int(self.inputs.shape[0])

    def values(self, name: str, position: int = 0) -> np.ndarray:
        """Samples of characteristic ``name`` at position index ``position`` [SI]."""
        return self.outputs[:, position, self.names.index(name)]

    def to_dataframe(self):
        """The samples as a ``pandas.DataFrame`` in file units
        (:func:`macpherson.analysis.quality.sample_columns`)."""
        from macpherson.analysis.quality import dataframe, sample_columns

        return dataframe(sample_columns(self))


def whole_travel_monte_carlo(
    urdf: str | Path | SuspensionSpec,
    tolerances_path: str | Path | ToleranceSpec,
    travel: np.ndarray,
    limits: dict[str, tuple[np.ndarray, np.ndarray]],
    *,
    options: SamplingOptions | None = None,
    mode: str = "compliant",
    tolerances: np.ndarray | None = None,
    **sampling,
) -> dict[str, PointEstimate]:
    """P(every position of ``travel`` inside its band), each sample a whole nonlinear sweep.

    ``options`` and ``**sampling`` as for :func:`monte_carlo_at` (default: 500 sweeps, chunks
    of 25); a sample whose sweep fails anywhere counts as outside.

    Raises:
        ModelError: an unknown or invalid sampling option (one line).
    """
    opts = sampling_options(options, **sampling).resolved(n_samples=500, chunk=25)
    plan = SamplingPlan.build(opts)
    names = tuple(limits)
    tr = np.asarray(travel)
    parts = run_chunks(
        _sweep_chunk,
        [(s, n, names, tolerances, tr) for s, n in plan.chunks],
        initializer=model_context,
        initargs=(
            model_source(urdf),
            model_source(tolerances_path),
            mode,
            (),
            None,
            opts.chunk,
            opts.strict,
        ),
        **opts.where,
        progress=opts.progress,
        desc="whole-travel Monte Carlo",
        on_interrupt=opts.on_interrupt,
    )
    vals, _, replicate, partial = _completed(parts, plan)
    out = {}
    for k, name in enumerate(names):
        lo, up = limits[name]
        ok = np.all((vals[:, :, k] > lo[None, :]) & (vals[:, :, k] < up[None, :]), axis=1)
        failed = int(np.any(np.isnan(vals[:, :, k]), axis=1).sum())
        out[name] = _point_estimate(
            plan, name, "mc-whole-travel", float("nan"), ok, replicate, failed, dict(partial)
        )
    return out


#: What a chunk returns: ``values`` (n, n_positions, n_names) [SI], NaN where a sample did
#: not assemble; ``failures`` (:class:`FailedSample`); ``inputs`` (n, n_components) [SI].
ChunkValues = _Chunk


def monte_carlo_chunk(
    ctx: dict, seed: np.random.SeedSequence, n: int, names: tuple[str, ...], tolerances
) -> ChunkValues:
    """One chunk of :func:`monte_carlo_at` for a runner of its own (the batch's variants):
    the ``(n, n_positions, n_names)`` characteristic values [SI] of ``n`` samples drawn from
    ``seed`` at the position models of ``ctx`` (:func:`~macpherson.analysis.sample_solve.
    model_context`), NaN for a sample that does not assemble, with its failures and inputs
    (``.values``, ``.failures``, ``.inputs``)."""
    return _mc_chunk(ctx, seed, n, names, tolerances)
