"""How the suspension's Monte Carlo runs draw and count their samples: one options object, the
sampling designs, the chunk plan and an honest confidence interval for each design.

:class:`SamplingOptions` holds what every Monte Carlo function of the suspension takes (sample
count, seed, design, chunking, where the chunks run, interruption and failure handling); it
is validated on construction with one-line errors and passed whole to
:func:`~macpherson.analysis.reliability.monte_carlo_at`,
:func:`~macpherson.analysis.reliability.whole_travel_monte_carlo`, the study and the command
line.

Designs (``design=``):

* ``"random"`` (default): independent draws; the chunks are seeded by
  :func:`macpherson.execution.parallel.chunk_seeds` (as before: bit-identical results) and the
  interval of the reliability is the exact binomial (Clopper-Pearson) one;
* ``"lhs"`` (Latin hypercube) and ``"sobol"`` (scrambled Sobol' sequence), from
  :func:`reliability.designs.standard_normal_design` in the standard normal space of the
  tolerance file's random vector (its marginals and copula then map the points). Points of one
  design are not independent, so the binomial interval does not apply: the budget
  ``n_samples`` is split into ``replicates`` independent randomizations (replicate ``r`` seeded
  by child ``r`` of ``SeedSequence(seed)``; for Sobol' each replicate has the largest power of
  2 that fits, so fewer samples may be used than asked: ``n_samples`` of the estimate says how
  many), each replicate's fraction inside the band is an unbiased estimate, and the interval is
  the Student interval of their mean, ``m +- t_{R-1} s / sqrt(R)`` (randomized QMC, Owen 1997;
  L'Ecuyer & Lemieux 2002). With fewer than :data:`MIN_FAILURES` samples outside, the spread of
  the replicates says nothing (often zero), and the interval is widened to the Clopper-Pearson
  interval of the pooled counts (``details["ci_method"]`` says which was used).

A replicate is cut into chunks of at most ``chunk`` samples; every chunk regenerates its
replicate's design (cheap beside the equilibrium solves) and keeps its rows, so results depend
on the seed, the design and the chunk size only, never on the workers or the executor. A run
interrupted with ``on_interrupt="partial"`` keeps the replicates whose chunks all completed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import reliability as rel
from macpherson.exceptions import ModelError
from macpherson.execution.parallel import chunk_seeds
from reliability.sampling_options import OPTION_RULES

__all__ = [
    "DESIGNS",
    "MIN_FAILURES",
    "SamplingOptions",
    "sampling_options",
    "DesignChunk",
    "SamplingPlan",
    "draw",
    "binomial_reliability_interval",
]

#: Generic options (:class:`reliability.SamplingOptions`) by name: the defaults of the options
#: these share with them.
_GENERIC = {f.name: f for f in dataclasses.fields(rel.SamplingOptions)}
#: ``design`` name -> :mod:`reliability.designs` name: the generic designs, crude Monte Carlo
#: (``"mc"``) called ``"random"`` here (independent draws, seeded per chunk).
_RELIABILITY_DESIGN = {("random" if d == "mc" else d): d for d in rel.DESIGNS}
#: Sampling designs of the suspension's Monte Carlo runs.
DESIGNS = tuple(_RELIABILITY_DESIGN)
#: Below this many samples outside the band (pooled over the replicates), the replicated
#: interval of an LHS or Sobol' run is widened to the Clopper-Pearson one of the pooled counts.
MIN_FAILURES = 10
#: Option -> its rule (:data:`reliability.sampling_options.OPTION_RULES`): the shared options
#: by their names, the sample count and chunk as the generic budget and batch size, ``strict``
#: a flag like ``progress``.
_RULES = {
    **{k: OPTION_RULES[k] for k in ("seed", "replicates", "confidence", "progress")},
    "n_samples": OPTION_RULES["max_samples"],
    "chunk": OPTION_RULES["batch_size"],
    "strict": OPTION_RULES["progress"],
}


def _check(name: str, value) -> None:
    """Refuse ``value`` of option ``name`` unless its rule accepts it (``None`` is the
    function's default for ``n_samples`` and ``chunk``)."""
    rule = _RULES[name]
    if (value is None and name in ("n_samples", "chunk")) or rule.accepts(value):
        return
    valid = {
        "whole": f"a whole number >= {rule.low}",
        "level": "a number in (0, 1)",
        "flag": "True or False",
    }[rule.kind]
    raise ModelError(f"{name} = {value!r}: must be {valid}")


@dataclass(frozen=True, kw_only=True)
class SamplingOptions:
    """Options of a Monte Carlo run on the suspension (keyword-only, validated on
    construction).

    Attributes:
        n_samples: Samples (each re-solves the equilibrium); ``None``: the function's default
            (2000 at positions, 500 whole sweeps).
        seed: Seed (>= 0) of the ``SeedSequence``; results depend on it, ``design`` and
            ``chunk`` only.
        design: ``"random"``, ``"lhs"`` or ``"sobol"`` (module docstring).
        replicates: Independent randomizations of an ``"lhs"``/``"sobol"`` design (>= 2; the
            interval is the Student one over them).
        chunk: Samples per task; ``None``: the function's default (250 at positions, 25
            sweeps).
        confidence: Level of the interval, in (0, 1).
        workers: Local processes (``None``: all cores).
        scheduler: Dask scheduler address ``tcp://HOST:PORT``.
        executor: ``"auto"``, ``"serial"``, ``"processes"``, ``"dask"`` or a Dask client
            (:func:`macpherson.execution.parallel.run_chunks`).
        on_interrupt: ``"raise"`` or ``"partial"`` (return what completed).
        progress: Progress bar.
        strict: Stop at the first sample that does not assemble instead of counting it as
            outside the specification.

    ``seed``, ``design``, ``replicates``, ``confidence`` and ``progress`` are the generic
    options' (:class:`reliability.SamplingOptions`): their rules
    (:data:`reliability.sampling_options.OPTION_RULES`) and defaults, but for ``seed``
    (required here: 0, not None) and the crude design's name (``"random"`` for ``"mc"``);
    ``n_samples`` and ``chunk`` follow the rules of the generic ``max_samples`` and
    ``batch_size``. The sampling options are checked here; ``workers``, ``scheduler``,
    ``executor`` and ``on_interrupt`` by :func:`~macpherson.execution.parallel.run_chunks`
    before any chunk runs (its :class:`~macpherson.exceptions.ExecutionError`).

    Raises:
        ModelError: one line naming the option, its value and what is valid.
    """

    n_samples: int | None = None
    seed: int = 0
    design: str = DESIGNS[rel.DESIGNS.index(_GENERIC["design"].default)]
    replicates: int = _GENERIC["replicates"].default
    chunk: int | None = None
    confidence: float = _GENERIC["confidence"].default
    workers: int | None = None
    scheduler: str | None = None
    executor: str | object = "auto"
    on_interrupt: str = "raise"
    progress: bool = _GENERIC["progress"].default
    strict: bool = False

    def __post_init__(self) -> None:
        for name in ("n_samples", "seed", "replicates", "chunk"):
            _check(name, getattr(self, name))
        if self.design not in DESIGNS:
            raise ModelError(f"design = {self.design!r}: must be one of {', '.join(DESIGNS)}")
        for name in ("confidence", "progress", "strict"):
            _check(name, getattr(self, name))
        if self.design == "sobol" and self.n_samples is not None:
            if self.n_samples < self.replicates:
                raise ModelError(
                    f"n_samples = {self.n_samples} with design 'sobol': needs at least one "
                    f"sample per replicate ({self.replicates})"
                )

    @property
    def where(self) -> dict:
        """The executor keywords of :func:`macpherson.execution.parallel.run_chunks`."""
        return {"workers": self.workers, "scheduler": self.scheduler, "executor": self.executor}

    def resolved(self, *, n_samples: int, chunk: int) -> SamplingOptions:
        """These options with the function's defaults for ``n_samples`` and ``chunk``."""
        return dataclasses.replace(
            self,
            n_samples=n_samples if self.n_samples is None else self.n_samples,
            chunk=chunk if self.chunk is None else self.chunk,
        )


_FIELDS = tuple(f.name for f in dataclasses.fields(SamplingOptions))


def sampling_options(options: SamplingOptions | None = None, **overrides) -> SamplingOptions:
    """``options`` (default ``SamplingOptions()``) with the keyword ``overrides`` (the
    functions' keyword options, e.g. ``n_samples=400, seed=1``).

    Raises:
        ModelError: an unknown option (one line, the valid ones named), or an invalid value.
    """
    for k in overrides:
        if k not in _FIELDS:
            raise ModelError(f"unknown sampling option {k!r} (valid: {', '.join(_FIELDS)})")
    if options is not None and not isinstance(options, SamplingOptions):
        raise ModelError(f"options = {options!r}: must be a SamplingOptions")
    base = SamplingOptions() if options is None else options
    return dataclasses.replace(base, **overrides) if overrides else base


@dataclass(frozen=True)
class DesignChunk:
    """One chunk of a replicated LHS / Sobol' design: rows ``start .. start + n`` of replicate
    ``replicate``'s ``size`` points, drawn from ``seed``.

    Attributes:
        design: ``"lhs"`` or ``"sobol"``; seed: the replicate's ``SeedSequence``;
        replicate: its index; size: points in the replicate; start: first row of the chunk;
        first: index of the chunk's first sample in the run; index: the chunk's index.
    """

    design: str
    seed: np.random.SeedSequence
    replicate: int
    size: int
    start: int
    first: int
    index: int

    @property
    def entropy(self) -> int:
        """The replicate's seed entropy (a failed sample's log line)."""
        return int(self.seed.entropy)

    @property
    def spawn_key(self) -> tuple[int, ...]:
        """The replicate's spawn key."""
        return tuple(self.seed.spawn_key)


def draw(rv: rel.RandomVector, where, n: int) -> np.ndarray:
    """The ``n`` physical points of a chunk: independent draws from the chunk's
    ``SeedSequence`` (``"random"``: ``rv.sample(n, default_rng(seed))``, as before), or the
    chunk's rows of its replicate's design (a :class:`DesignChunk`) mapped by ``rv.to_x``."""
    if not isinstance(where, DesignChunk):
        return rv.sample(n, np.random.default_rng(where))
    # a fresh copy of the replicate's SeedSequence: the QMC engines spawn children from it,
    # which would change what the next chunk of the same replicate draws
    seed = np.random.SeedSequence(where.seed.entropy, spawn_key=where.seed.spawn_key)
    u = rel.standard_normal_design(
        where.size, rv.dim, design=_RELIABILITY_DESIGN[where.design], rng=seed
    )
    return rv.to_x(u[where.start : where.start + n])


def binomial_reliability_interval(n_inside: int, n: int, confidence: float) -> tuple[float, float]:
    """Clopper-Pearson interval of the reliability from ``n_inside`` of ``n`` independent
    samples."""
    lo, hi = rel.binomial_interval(n - n_inside, n, confidence=confidence, method="clopper-pearson")
    return 1.0 - float(hi), 1.0 - float(lo)


@dataclass(frozen=True)
class SamplingPlan:
    """The chunks of a run and how to turn its samples into an estimate.

    Attributes:
        options: The resolved :class:`SamplingOptions`.
        chunks: ``(seed or DesignChunk, size)`` per chunk, in chunk order.
        per_replicate: Points per replicate (``"lhs"``/``"sobol"``), else 0.
    """

    options: SamplingOptions
    chunks: tuple[tuple[object, int], ...]
    per_replicate: int = 0

    @classmethod
    def build(cls, options: SamplingOptions) -> SamplingPlan:
        """The plan of resolved ``options`` (``n_samples`` and ``chunk`` set)."""
        n, chunk = int(options.n_samples), int(options.chunk)
        if options.design == "random":
            return cls(options, tuple(chunk_seeds(options.seed, n, chunk)))
        r = int(options.replicates)
        m = n // r
        if options.design == "sobol":
            m = 1 << (m.bit_length() - 1) if m >= 1 else 0
        if m < 1:
            raise ModelError(
                f"n_samples = {n} gives no sample to each of the {r} replicates of design "
                f"{options.design!r} (needs n_samples >= replicates)"
            )
        chunks, first = [], 0
        for k, child in enumerate(np.random.SeedSequence(options.seed).spawn(r)):
            for start in range(0, m, chunk):
                size = min(chunk, m - start)
                dc = DesignChunk(options.design, child, k, m, start, first, len(chunks))
                chunks.append((dc, size))
                first += size
        return cls(options, tuple(chunks), m)

    @property
    def n_samples(self) -> int:
        """Samples the plan draws (below ``n_samples`` asked for a Sobol' design)."""
        return sum(n for _, n in self.chunks)

    def rows_kept(self, indices: Sequence[int]) -> np.ndarray:
        """Of the rows of the completed chunks ``indices`` (in chunk order), those that
        count: all of them (``"random"``), or those of the replicates whose chunks all
        completed (a design)."""
        sizes = [self.chunks[i][1] for i in indices]
        if self.options.design == "random":
            return np.ones(sum(sizes), bool)
        done = {}
        for i in indices:
            k = self.chunks[i][0].replicate
            done[k] = done.get(k, 0) + self.chunks[i][1]
        full = {k for k, c in done.items() if c == self.per_replicate}
        rows = [
            np.full(s, self.chunks[i][0].replicate in full)
            for i, s in zip(indices, sizes, strict=True)
        ]
        return np.concatenate(rows)

    def replicate_of_rows(self, indices: Sequence[int]) -> np.ndarray:
        """Replicate index of every row of the completed chunks ``indices``."""
        return np.concatenate(
            [np.full(self.chunks[i][1], self.chunks[i][0].replicate) for i in indices]
        )

    def estimate(
        self, inside: np.ndarray, replicate: np.ndarray | None = None
    ) -> tuple[float, tuple[float, float], dict]:
        """Reliability, its interval and the interval's details from the kept rows' ``inside``
        flags (and, for a design, their replicate indices).

        Raises:
            KeyboardInterrupt: a design run interrupted before two replicates completed
                (nothing honest to report).
        """
        conf = self.options.confidence
        n, n_in = int(inside.size), int(np.count_nonzero(inside))
        if self.options.design == "random":
            return n_in / n, binomial_reliability_interval(n_in, n, conf), {}
        reps = np.unique(replicate)
        if reps.size < 2:
            raise KeyboardInterrupt
        fractions = np.array([inside[replicate == k].mean() for k in reps])
        est = rel.replicated_estimate(
            fractions,
            n_per_replicate=self.per_replicate,
            design=self.options.design,
            confidence=conf,
        )
        lo, hi = max(0.0, est.ci_low), min(1.0, est.ci_high)
        used = "student-t over replicates"
        if n - n_in < MIN_FAILURES:
            cp_lo, cp_hi = binomial_reliability_interval(n_in, n, conf)
            lo, hi = min(lo, cp_lo), max(hi, cp_hi)
            used += f" widened to clopper-pearson (fewer than {MIN_FAILURES} samples outside)"
        details = {
            "design": self.options.design,
            "replicates": int(reps.size),
            "per_replicate": self.per_replicate,
            "std_error": est.std_error,
            "ci_method": used,
        }
        return est.mean, (lo, hi), details

    def mean_estimate(
        self, values: np.ndarray, replicate: np.ndarray | None = None
    ) -> tuple[float, tuple[float, float]]:
        """Mean of a sampled characteristic (the samples that assembled, NaN skipped) and its
        interval: Student over the samples (``"random"``) or over the replicates' means (a
        design), at the options' confidence. NaN where too few samples assembled."""
        conf = self.options.confidence
        if self.options.design == "random":
            y = values[np.isfinite(values)]
            if y.size < 2:
                return float("nan"), (float("nan"), float("nan"))
            reps, n = y, 1
        else:
            means = [np.nanmean(values[replicate == k]) for k in np.unique(replicate)]
            reps, n = np.array([m for m in means if np.isfinite(m)]), self.per_replicate
            if reps.size < 2:
                return float("nan"), (float("nan"), float("nan"))
        est = rel.replicated_estimate(
            reps, n_per_replicate=n, design=self.options.design, confidence=conf
        )
        return est.mean, (est.ci_low, est.ci_high)
