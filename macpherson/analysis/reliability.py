"""Reliability of the wheel-alignment specifications over the travel (paper section 4).

Each characteristic with a limit in the tolerance file must stay inside ``nominal +- band``
(eq. 20-25): the band is about the nominal curve of the characteristic, as absolute angles by
default (the paper's reading) or relative to the design position (as after a wheel alignment
that resets static values). Methods:

* MVFO at every position (eq. 26-31) from the exact sensitivities (cheap, the paper's method);
* FORM (and SORM) on the full nonlinear model at chosen positions, with exact gradients at
  every iterate (direct differentiation at the perturbed design);
* Monte Carlo on the full nonlinear model at chosen positions (every sample re-solves the
  equilibrium) with a confidence interval, in parallel over local cores;
* the reliability that a characteristic stays in its band over the **whole** travel at once
  (a series system over positions), by Monte Carlo over whole sweeps (nonlinear) and over
  the first-order model.

A Monte Carlo sample whose equilibrium fails (a tolerance combination so far from nominal
that the chord iteration from the nominal solution diverges) is retried by continuation: the
designs ``x0 + t (x - x0)`` for ``t`` in :data:`CONTINUATION`, each started from the previous
one's solution with full Newton steps. A sample that still fails does not assemble: it counts
as outside the specification (the conservative reading), each estimate reports how many of
its samples failed (``failed_samples``), and one log line (logger ``macpherson``) names the
sample's index, its chunk's seed and its largest standardized variables. With ``strict`` the
run stops at the first such sample instead, saying that it is a sample, not the nominal
design. Chunks and their seeds do not depend on the workers, so neither do the failures.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.special import ndtr

import reliability as rel
from macpherson.analysis.sampling import (
    DesignChunk,
    SamplingOptions,
    SamplingPlan,
    binomial_reliability_interval,
    draw,
    sampling_options,
)
from macpherson.characteristics.features import CHARACTERISTICS
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import ToleranceSpec, load_tolerances
from macpherson.description.urdf_format import load_spec
from macpherson.exceptions import AssemblyError, ExecutionError, ModelError
from macpherson.execution.parallel import run_chunks
from macpherson.output.paper import MIN_RELIABILITY
from macpherson.sensitivity.direct import (
    SensitivityResult,
    build_sensitivity_model,
    sensitivity_sweep,
)
from macpherson.sensitivity.perturbed import DesignMap, PositionModel
from macpherson.solve.sweep import sweep
from reliability.results import freeze_fields

__all__ = [
    "PAPER_MIN_RELIABILITY",
    "TravelReliability",
    "PointEstimate",
    "FailedSample",
    "MonteCarloSamples",
    "CONTINUATION",
    "mvfo_over_travel",
    "form_at",
    "monte_carlo_at",
    "importance_sampling_at",
    "first_order_moments",
    "limit_state_at",
    "whole_travel_linear",
    "whole_travel_monte_carlo",
    "model_source",
    "model_context",
    "continued_values",
]

#: The paper's minimum reliabilities (see :mod:`macpherson.output.paper`).
PAPER_MIN_RELIABILITY = MIN_RELIABILITY
#: Continuation steps ``t`` from the nominal design toward a sample that fails to assemble.
CONTINUATION = (0.25, 0.5, 0.75, 1.0)
#: Standardized variables named in the log line of a failed sample.
_N_LARGEST = 3

log = logging.getLogger("macpherson")


@dataclass(frozen=True)
class TravelReliability:
    """MVFO reliability of one characteristic over the travel.

    Attributes:
        name: Characteristic; band: half-width [SI]; relative: band about the curve relative
            to the design position.
        travel: [m] (n,); nominal: the nominal curve [SI]; std: first-order std [SI].
        reliability: P(inside the band) per position (eq. 29-31).
        beta_lower, beta_upper: Reliability indices of the two tails.
        min_index: Position of the minimum reliability.
        importance: (n, n_variables) variance share of each variable per position.
    """

    name: str
    band: float
    relative: bool
    travel: np.ndarray
    nominal: np.ndarray
    std: np.ndarray
    reliability: np.ndarray
    beta_lower: np.ndarray
    beta_upper: np.ndarray
    importance: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    @property
    def min_index(self) -> int:
        return int(np.argmin(self.reliability))

    @property
    def min_value(self) -> float:
        return float(self.reliability[self.min_index])

    @property
    def min_travel(self) -> float:
        return float(self.travel[self.min_index])

    @property
    def ppm(self) -> np.ndarray:
        """First-order parts per million outside the band per position (normal
        characteristic of the first-order mean and std; from the tails, accurate far out)."""
        return 1e6 * (ndtr(-self.beta_lower) + ndtr(-self.beta_upper))

    @property
    def cp(self) -> np.ndarray:
        """First-order ``Cp = (U - L) / (6 sigma)`` per position."""
        return 2.0 * self.band / (6.0 * self.std)

    @property
    def cpk(self) -> np.ndarray:
        """First-order ``Cpk = min(U - mu, mu - L) / (3 sigma)`` per position (equal to
        ``Cp`` unless a truncation off-centre shifts the first-order mean)."""
        return np.minimum(self.beta_lower, self.beta_upper) / 3.0

    def to_dataframe(self):
        """A ``pandas.DataFrame``, one row per position (travel in mm, values and std in the
        characteristic's file unit, reliability, ppm, Cp, Cpk).

        Raises:
            ImportError: pandas is not installed (one line).
        """
        from macpherson.analysis.quality import dataframe

        f = CHARACTERISTICS[self.name].factor if self.name in CHARACTERISTICS else 1.0
        unit = CHARACTERISTICS[self.name].unit if self.name in CHARACTERISTICS else "SI"
        return dataframe(
            {
                "travel [mm]": self.travel * 1e3,
                f"nominal [{unit}]": self.nominal * f,
                f"std [{unit}]": self.std * f,
                "reliability": self.reliability,
                "ppm": self.ppm,
                "cp": self.cp,
                "cpk": self.cpk,
            }
        )


def needs_travel_derivatives(tol: ToleranceSpec) -> bool:
    """Whether a tolerance file limits a quantity built on the travel derivative."""
    from macpherson.sensitivity.direct import DERIVED

    return any(lim.characteristic in DERIVED for lim in tol.limits)


def nonlinear_names(tr: dict) -> list[str]:
    """Limited characteristics the nonlinear methods (Monte Carlo, FORM) evaluate: those of
    the configuration itself (not of its travel derivative)."""
    from macpherson.sensitivity.direct import SENSITIVITY_CHARACTERISTICS

    return [n for n in tr if n in SENSITIVITY_CHARACTERISTICS]


def _relative_parts(sens: SensitivityResult, name: str, sens0: SensitivityResult | None):
    vals = sens.sweep.values[name]
    grad = sens.gradient[name]
    if sens0 is None:
        return vals, grad
    return vals - sens0.sweep.values[name][0], grad - sens0.gradient[name][0][None, :]


def mvfo_over_travel(
    sens: SensitivityResult,
    *,
    relative: bool = False,
    tolerances: np.ndarray | None = None,
    design_sensitivity: SensitivityResult | None = None,
) -> dict[str, TravelReliability]:
    """MVFO reliability of every limited characteristic at every position.

    Args:
        sens: Sensitivity sweep.
        relative: Band about the curve relative to the design position (needs the
            sensitivities at travel 0: ``design_sensitivity``, computed if not given).
        tolerances: Tolerances in file units (default: the file's).
    """
    tol = sens.tolerances
    if relative and design_sensitivity is None:
        raise ModelError("relative=True needs design_sensitivity (a sensitivity sweep at travel 0)")
    sig, corr, shift = first_order_moments(tol, tolerances)
    cm = tol.component_matrix()
    out = {}
    for lim in tol.limits:
        if lim.characteristic not in sens.gradient:
            raise ModelError(
                f"no sensitivities for limited characteristic '{lim.characteristic}' (a "
                "quantity of the travel derivative needs sensitivity_sweep(..., "
                "travel_derivatives=True))"
            )
        mean, grad = _relative_parts(
            sens, lim.characteristic, design_sensitivity if relative else None
        )
        mu = mean if shift is None else mean + grad @ shift
        r = rel.mvfo_two_sided_from_gradient(
            mu, grad, sig, lower=mean - lim.band, upper=mean + lim.band, correlation=corr
        )
        c = grad * sig[None, :]
        contrib = (c * (c if corr is None else c @ corr)) @ cm.T  # c_i (R c)_i per variable
        share = contrib / np.maximum(contrib.sum(axis=1, keepdims=True), 1e-300)
        out[lim.characteristic] = TravelReliability(
            lim.characteristic,
            lim.band,
            relative,
            sens.travel,
            mean,
            np.asarray(r.std),
            np.asarray(r.reliability),
            np.asarray(r.beta_lower),
            np.asarray(r.beta_upper),
            share,
        )
    return out


def first_order_moments(
    tol: ToleranceSpec, tolerances: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Moments of the components for the first-order model ``c = c0 + a . (x - x0)``:
    standard deviations [SI], linear correlation (``None`` if independent) and the mean
    offset ``E[x] - x0`` [SI] (``None`` if zero, e.g. a truncation off-centre). The moments are
    those of each variable's distribution (a truncated normal's std is below its parent's
    sigma, a uniform ball's ``radius / sqrt(5)`` per axis) and the copula's linear
    correlation (the normal-score rho for normal marginals, Nataf's otherwise): the
    first-order variance is ``a^T Sigma a``."""
    rv = tol.random_vector(tolerances)
    if rv.is_independent and all(type(v) is rel.Normal for v in rv.variables):
        return tol.sigma(tolerances), None, None
    cov = rv.covariance
    std = np.sqrt(np.diag(cov))
    corr = cov / np.outer(std, std)
    np.fill_diagonal(corr, 1.0)
    shift = rv.mean - tol.nominal_values()
    return (
        std,
        None if np.array_equal(corr, np.eye(corr.shape[0])) else corr,
        None if not np.any(shift) else shift,
    )


@dataclass(frozen=True)
class PointEstimate:
    """A reliability estimate of one characteristic at one position (or over the travel).

    Attributes:
        method: ``"form"``, ``"sorm"``, ``"mc"``, ``"is"``, ``"mc-whole-travel"``,
            ``"linear-whole-travel"``.
        travel: [m] (``nan`` for whole-travel estimates).
        reliability: Estimate of P(inside the band).
        ci: Confidence interval of the reliability (sampling methods), else ``None``.
        n_samples: Samples or limit-state calls.
        converged: The method's own convergence flag.
        importance: alpha^2 per variable (FORM), else ``None``.
        failed_samples: Samples (of ``n_samples``) whose equilibrium failed even by
            continuation: counted as outside the specification (sampling methods).
    """

    name: str
    method: str
    travel: float
    reliability: float
    ci: tuple[float, float] | None = None
    n_samples: int = 0
    converged: bool = True
    importance: np.ndarray | None = None
    details: dict = field(default_factory=dict, repr=False)
    failed_samples: int = 0

    @property
    def ppm(self) -> float:
        """Parts per million outside the band, ``1e6 (1 - R)``."""
        return 1e6 * (1.0 - self.reliability)

    @property
    def ppm_ci(self) -> tuple[float, float] | None:
        """Confidence interval of :attr:`ppm` (sampling methods), else ``None``."""
        if self.ci is None:
            return None
        return 1e6 * (1.0 - self.ci[1]), 1e6 * (1.0 - self.ci[0])

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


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


def continued_values(pm: PositionModel, x: np.ndarray) -> dict[str, float]:
    """Characteristics [SI] of design ``x`` (components [SI]) at ``pm``'s position by
    continuation from the nominal design (:data:`CONTINUATION`), for a design whose Newton
    from the nominal solution fails.

    Raises:
        AssemblyError: it fails even so."""
    x0 = pm.x0
    start = None
    for t in CONTINUATION[:-1]:
        xt = x0 + t * (x - x0)
        eq, _ = pm.solve(xt, start=start)
        start = (xt, eq)
    return pm.values(x, start=start)


# ---------------------------------------------------------------------------------------
# Worker context (one per process): model + position models, built once.


def model_source(
    x: str | Path | SuspensionSpec | ToleranceSpec,
) -> str | SuspensionSpec | ToleranceSpec:
    """A worker's model source (an ``initargs`` item of :func:`model_context`): a parsed spec
    or tolerance set as it is (a suspension built from a hardpoint table has no file), a path
    as text."""
    return x if isinstance(x, SuspensionSpec | ToleranceSpec) else str(x)


def model_context(
    urdf: str | SuspensionSpec,
    tolerances: str | ToleranceSpec,
    mode: str,
    positions: tuple[float, ...],
    guesses: tuple | None,
    chunk: int = 0,
    strict: bool = False,
) -> dict:
    """A worker's context (:func:`~macpherson.execution.parallel.run_chunks` initializer):
    the sensitivity model ``"sm"``, the tolerances ``"tol"``, a
    :class:`~macpherson.sensitivity.perturbed.PositionModel` per position (``"pms"``,
    started from ``guesses``, nominal ``(q, lam)`` per position, if given), and the run's
    ``"chunk"`` size and ``"strict"`` flag.

    Args:
        urdf, tolerances: :func:`model_source` items; positions: [m]."""
    spec = urdf if isinstance(urdf, SuspensionSpec) else load_spec(urdf)
    tol = tolerances if isinstance(tolerances, ToleranceSpec) else load_tolerances(tolerances, spec)
    sm = build_sensitivity_model(spec, tol, mode=mode)
    pms = []
    for i, s in enumerate(positions):
        qg, lg = guesses[i] if guesses is not None else (None, None)
        pms.append(PositionModel(sm, tol, s, q_guess=qg, lam_guess=lg))
    return {"sm": sm, "tol": tol, "pms": pms, "chunk": chunk, "strict": strict}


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
    the nominal design (:data:`CONTINUATION`)."""
    pm = ctx.get("pm0")
    if pm is None:
        pm = ctx["pm0"] = PositionModel(ctx["sm"], ctx["tol"], 0.0)
    x0 = pm.x0
    start = None
    for t in CONTINUATION:
        xt = x0 + t * (x - x0)
        eq, rates = pm.solve(xt, start=start)
        start = (xt, eq)
    return start[1].q, rates


def _std(x: np.ndarray) -> float:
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
                {"std": _std(vals[:, j, k]), **_mean(plan, vals[:, j, k], replicate), **partial},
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


def whole_travel_linear(
    sens: SensitivityResult,
    tr: dict[str, TravelReliability],
    *,
    n_samples: int = 200_000,
    seed: int = 0,
    tolerances: np.ndarray | None = None,
    confidence: float = 0.95,
    batch: int = 20_000,
) -> dict[str, PointEstimate]:
    """P(inside the band at every position) under the first-order model
    ``c(s) = nominal(s) + a(s) . (x - x0)``, by Monte Carlo (cheap: a matrix product)."""
    tol = sens.tolerances
    sig = tol.sigma(tolerances)
    rv = tol.random_vector(tolerances)
    plain = rv.is_independent and all(type(v) is rel.Normal for v in rv.variables)
    x0 = tol.nominal_values()
    rng = np.random.default_rng(seed)
    out = {}
    for name, t in tr.items():
        grad = sens.gradient[name] if not t.relative else None
        if grad is None:
            continue
        n_in = 0
        for start in range(0, n_samples, batch):
            m = min(batch, n_samples - start)
            if plain:  # independent normals (the paper's): as before, bit for bit
                z = rng.standard_normal((m, sig.size)) * sig[None, :]
            else:  # the file's distributions and copula
                z = rv.sample(m, rng) - x0[None, :]
            dev = z @ grad.T  # (m, n_positions)
            n_in += int(np.sum(np.all(np.abs(dev) < t.band, axis=1)))
        out[name] = PointEstimate(
            name,
            "linear-whole-travel",
            float("nan"),
            n_in / n_samples,
            binomial_reliability_interval(n_in, n_samples, confidence),
            n_samples,
        )
    return out


def form_at(
    pm: PositionModel,
    name: str,
    lower: float,
    upper: float,
    *,
    tolerances: np.ndarray | None = None,
    with_sorm: bool = False,
    form_tol: float = 1e-6,
) -> list[PointEstimate]:
    """FORM (and optionally SORM) of ``lower < c(x) < upper`` at one position, both tails,
    on the full nonlinear model with exact gradients."""
    tol = pm.tol
    rv = tol.random_vector(tolerances, nominal=pm.map.nominal)

    def value(x):
        return pm.values(x)[name]

    def grad(x):
        return pm.values_and_gradients(x)[1][name]

    ls = rel.LimitState(value, grad, name=name)
    # the limit state comes from a Newton solve converged to ~1e-12 relative: ask FORM for
    # 1e-6 on the design-point change and |g| rather than its default 1e-8
    res = rel.form_two_sided(
        ls, rv, lower=lower, upper=upper, form_options={"on_failure": "warn", "tol": form_tol}
    )
    cm = tol.component_matrix()
    tails = [t for t in (res.lower, res.upper)]
    imp_tail = max(tails, key=lambda t: t.pf)  # the dominant tail's importance
    importance = cm @ np.asarray(imp_tail.importance)
    out = [
        PointEstimate(
            name,
            "form",
            pm.travel,
            float(res.reliability),
            n_samples=int(sum(t.n_calls for t in tails)),
            converged=bool(all(t.converged for t in tails)),
            importance=importance,
            details={"beta_lower": float(res.lower.beta), "beta_upper": float(res.upper.beta)},
        )
    ]
    if with_sorm and not out[0].converged:
        out.append(
            PointEstimate(
                name,
                "sorm",
                pm.travel,
                float("nan"),
                converged=False,
                details={"reason": "FORM did not converge"},
            )
        )
    elif with_sorm:
        pf = 0.0
        for t, sign in ((res.lower, 1.0), (res.upper, -1.0)):
            bound = lower if sign > 0 else upper
            tail = rel.LimitState(
                lambda x, b=bound, s=sign: s * (value(x) - b),
                lambda x, s=sign: s * grad(x),
                name=f"{name} tail",
            )
            pf += float(rel.sorm(tail, rv, form_result=t).pf_tvedt)
        out.append(PointEstimate(name, "sorm", pm.travel, 1.0 - pf, converged=out[0].converged))
    return out


def tolerance_importance(
    tr: TravelReliability, tol: ToleranceSpec, top: int = 3
) -> list[tuple[str, float]]:
    """The ``top`` variables by variance share at the position of minimum reliability."""
    share = tr.importance[tr.min_index]
    order = np.argsort(-share)[:top]
    return [(tol.variables[i].name, float(share[i])) for i in order]


__all__ += ["tolerance_importance", "CHARACTERISTICS", "sensitivity_sweep"]


def limit_state_at(
    pm: PositionModel, name: str, bound: float, *, side: str = "upper"
) -> rel.LimitState:
    """The limit state of one tail of ``name``'s band at ``pm``'s position, on the full
    nonlinear model with its exact gradient: ``g(x) = bound - c(x)`` for the ``"upper"``
    side, ``c(x) - bound`` for the ``"lower"`` one (failure ``g <= 0``; x over the
    components [SI]). Export it with
    ``reliability.openturns_interop.to_openturns_function(ls, len(pm.tol.components))``."""
    if side not in ("upper", "lower"):
        raise ModelError(f"side = {side!r} must be 'upper' or 'lower'")
    sign = -1.0 if side == "upper" else 1.0
    return rel.LimitState(
        lambda x: sign * (pm.values(x)[name] - bound),
        lambda x: sign * pm.values_and_gradients(x)[1][name],
        name=f"{name} {side}",
    )


def importance_sampling_at(
    pm: PositionModel,
    name: str,
    lower: float,
    upper: float,
    *,
    n_samples: int = 2000,
    seed: int = 0,
    tolerances: np.ndarray | None = None,
    target_cov: float = 0.05,
) -> PointEstimate:
    """Importance sampling of both tails of ``lower < c(x) < upper`` around their FORM design
    points, in the standard space of the tolerance file's random vector (its distributions
    and copula), on the full nonlinear model.

    Returns:
        A :class:`PointEstimate` (method ``"is"``) with a normal 95 % interval.
    """
    rv = pm.tol.random_vector(tolerances, nominal=pm.map.nominal)
    pf, var, calls = 0.0, 0.0, 0
    for side, bound in (("lower", lower), ("upper", upper)):
        ls = limit_state_at(pm, name, bound, side=side)
        fr = rel.form(ls, rv, on_failure="warn", tol=1e-6)
        r = rel.importance_sampling(
            ls,
            rv,
            rng=np.random.default_rng(seed),
            design_point_u=fr.u_star,
            target_cov=target_cov,
            max_samples=n_samples,
            batch_size=min(n_samples, 500),
        )
        pf += r.pf
        var += (r.cov * r.pf) ** 2
        calls += r.n_samples
    half = 1.96 * np.sqrt(var)
    return PointEstimate(
        name,
        "is",
        pm.travel,
        1.0 - pf,
        (max(0.0, 1.0 - pf - half), min(1.0, 1.0 - pf + half)),
        calls,
    )


def travel_reliability(
    spec: SuspensionSpec,
    tol: ToleranceSpec,
    travel: np.ndarray,
    *,
    mode: str = "compliant",
    relative: bool = False,
    tolerances: np.ndarray | None = None,
) -> dict[str, TravelReliability]:
    """MVFO reliability over the travel from in-memory objects: builds the model with the
    tolerance file's parameter sites, sweeps the sensitivities and applies
    :func:`mvfo_over_travel` (``travel`` [m], e.g. ``macpherson.travel_grid("-80:90:5")``).

    Raises:
        ToleranceFileError: the tolerances have no ``[limits]``.
    """
    tol.require_limits()
    sm = build_sensitivity_model(spec, tol, mode=mode)
    sens = sensitivity_sweep(
        sm, tol, np.asarray(travel, float), travel_derivatives=needs_travel_derivatives(tol)
    )
    design = sensitivity_sweep(sm, tol, np.zeros(1)) if relative else None
    return mvfo_over_travel(
        sens, relative=relative, tolerances=tolerances, design_sensitivity=design
    )


def band_limits(
    tr: Mapping[str, TravelReliability], positions: Sequence[float]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``name -> (lower, upper)`` [SI] at ``positions`` [m] for :func:`monte_carlo_at`: each
    characteristic's band about its nominal curve (interpolated linearly between the sweep's
    positions; absolute bands)."""
    pos = np.asarray(positions, float)
    out = {}
    for name, t in tr.items():
        if t.relative:
            raise ModelError(f"{name}: band_limits needs absolute bands (relative=False)")
        nom = np.interp(pos, t.travel, t.nominal)
        out[name] = (nom - t.band, nom + t.band)
    return out


def estimates_dataframe(estimates: Mapping[str, Sequence[PointEstimate]]):
    """Point estimates (``monte_carlo_at``, ``form_at``...) as a ``pandas.DataFrame``: one
    row per characteristic and position (travel in mm, reliability, ppm and their
    intervals)."""
    from macpherson.analysis.quality import dataframe

    rows = [e for ests in estimates.values() for e in ests]
    ci = [e.ci or (np.nan, np.nan) for e in rows]
    pci = [e.ppm_ci or (np.nan, np.nan) for e in rows]
    return dataframe(
        {
            "characteristic": [e.name for e in rows],
            "method": [e.method for e in rows],
            "travel [mm]": [e.travel * 1e3 for e in rows],
            "reliability": [e.reliability for e in rows],
            "reliability_low": [c[0] for c in ci],
            "reliability_high": [c[1] for c in ci],
            "ppm": [e.ppm for e in rows],
            "ppm_low": [c[0] for c in pci],
            "ppm_high": [c[1] for c in pci],
            "n_samples": [e.n_samples for e in rows],
            "failed_samples": [e.failed_samples for e in rows],
        }
    )


__all__ += ["travel_reliability", "band_limits", "estimates_dataframe"]


def openturns_function_at(pm: PositionModel, name: str, bound: float, *, side: str = "upper"):
    """:func:`limit_state_at` as an ``openturns.Function`` of the components [SI] with the
    exact gradient (needs ``openturns``)."""
    from reliability.openturns_interop import to_openturns_function

    return to_openturns_function(limit_state_at(pm, name, bound, side=side), len(pm.tol.components))


def openturns_event_at(
    pm: PositionModel,
    name: str,
    bound: float,
    *,
    side: str = "upper",
    tolerances: np.ndarray | None = None,
):
    """The tail ``g <= 0`` of :func:`limit_state_at` as an ``openturns.ThresholdEvent`` on the
    tolerance file's distribution (marginals and normal copula), for OpenTURNS' own
    algorithms (FORM, subset simulation, directional sampling...). Clearance vectors with
    ``uniform_ball``/``rayleigh`` have no OpenTURNS counterpart and are refused."""
    from reliability.openturns_interop import to_openturns_event

    rv = pm.tol.random_vector(tolerances, nominal=pm.map.nominal)
    return to_openturns_event(limit_state_at(pm, name, bound, side=side), rv)


__all__ += ["openturns_function_at", "openturns_event_at"]
