"""Sampling designs and replicated randomized estimates: Monte Carlo, Latin hypercube, Sobol'.

A design draws ``n`` points of the independent standard normal space ``u`` (``d`` coordinates):

* ``"mc"``: independent ``N(0, I)`` draws;
* ``"lhs"``: a Latin hypercube (:class:`scipy.stats.qmc.LatinHypercube`, one point per stratum of
  every coordinate, random inside the stratum) mapped by ``Phi^-1``;
* ``"sobol"``: a scrambled Sobol' sequence (:class:`scipy.stats.qmc.Sobol`, Owen-type
  scrambling with a random digital shift) mapped by ``Phi^-1``; ``n`` must be a power of 2
  (the balance properties of the net hold only then).

Points of LHS and QMC designs are not independent, so the binomial interval of crude Monte
Carlo does not apply. :func:`replicated_mean` therefore runs ``R`` independent randomizations
(replicates), each an unbiased estimate ``m_r`` of ``E[h(X)]``, and reports
``m = mean(m_r)`` with the standard error ``s / sqrt(R)`` of the replicates and the Student
interval ``m +- t_{R-1, 1-a/2} s / sqrt(R)`` (randomized QMC, Owen 1997; L'Ecuyer & Lemieux
2002). Replicate ``r`` is seeded by child ``r`` of a :class:`numpy.random.SeedSequence`, and the
points of a replicate are drawn whole before being evaluated in chunks, so the result depends
neither on ``batch_size`` nor on the order in which replicates are evaluated.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats
from scipy.special import ndtri
from scipy.stats import qmc

from .exceptions import InputError
from .random_vector import RandomVector
from .results import FrozenResult
from .variables import RngLike

__all__ = [
    "DESIGNS",
    "MapFn",
    "ReplicatedEstimate",
    "as_seed_sequence",
    "check_design",
    "evaluate_in_chunks",
    "replicated_estimate",
    "replicated_mean",
    "standard_normal_design",
]

DESIGNS = ("mc", "lhs", "sobol")
"""Names of the sampling designs."""

MapFn = Callable[[Callable[[Any], Any], Iterable[Any]], Iterable[Any]]
"""A ``map``-like callable, e.g. the built-in ``map`` or ``concurrent.futures.Executor.map``."""


def as_seed_sequence(rng: RngLike) -> np.random.SeedSequence:
    """A :class:`numpy.random.SeedSequence` from a seed, a SeedSequence or a Generator.

    A Generator is consumed (4 words are drawn from it) to seed the sequence.

    Raises:
        InputError: If ``rng`` is None or of another type.
    """
    if isinstance(rng, np.random.SeedSequence):
        return rng
    if isinstance(rng, np.random.Generator):
        return np.random.SeedSequence(rng.integers(0, 2**63, size=4).tolist())
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0:
        return np.random.SeedSequence(int(rng))
    raise InputError(
        f"rng must be a non-negative integer seed, a SeedSequence or a numpy Generator "
        f"(for reproducibility), got rng={rng!r}"
    )


def _qmc_engine(kind: type, d: int, gen: np.random.Generator) -> qmc.QMCEngine:
    try:
        return kind(d, scramble=True, rng=gen)
    except TypeError:  # scipy < 1.15 names it seed
        return kind(d, scramble=True, seed=gen)


def standard_normal_design(n: int, d: int, *, design: str, rng: RngLike) -> NDArray[np.float64]:
    """``n`` points of ``N(0, I_d)`` from a design (one randomization), shape ``(n, d)``.

    Args:
        n: Number of points (a power of 2 for ``"sobol"``).
        d: Dimension.
        design: ``"mc"``, ``"lhs"`` or ``"sobol"``.
        rng: Seed, SeedSequence or Generator of this randomization.

    Raises:
        InputError: On an unknown design, ``n < 1`` or a Sobol' ``n`` not a power of 2.
    """
    check_design(design)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"design {design!r}: n must be an integer >= 1, got n={n!r}")
    gen = np.random.default_rng(as_seed_sequence(rng))
    if design == "mc":
        return gen.standard_normal((int(n), d))
    if design == "sobol" and int(n) & (int(n) - 1):
        raise InputError(f"design 'sobol': n must be a power of 2, got n={n}")
    engine = _qmc_engine(qmc.Sobol if design == "sobol" else qmc.LatinHypercube, d, gen)
    uniforms = engine.random(int(n))
    # scrambled points are never exactly 0 or 1, but guard against the open-interval edge
    return ndtri(np.clip(uniforms, 1e-300, 1.0 - 2.0**-53))


def check_design(design: str) -> None:
    """Raise :class:`~reliability.InputError` unless ``design`` is one of :data:`DESIGNS`."""
    if design not in DESIGNS:
        raise InputError(f"design must be one of {DESIGNS}, got design={design!r}")


@dataclass(frozen=True, eq=False)
class ReplicatedEstimate(FrozenResult):
    """Mean of ``R`` independent randomized estimates with its Student confidence interval.

    Attributes:
        mean: ``mean(m_r)``, the estimate of ``E[h(X)]``.
        std_error: ``s / sqrt(R)`` with ``s`` the sample standard deviation of the ``m_r``.
        ci_low: Lower end of ``mean -+ t_{R-1} std_error``.
        ci_high: Upper end.
        confidence: Level of the interval.
        replicates: The ``R`` replicate estimates ``m_r``.
        n_per_replicate: Points per replicate.
        design: Sampling design.
    """

    mean: float
    std_error: float
    ci_low: float
    ci_high: float
    confidence: float
    replicates: NDArray[np.float64]
    n_per_replicate: int
    design: str

    @property
    def n_samples(self) -> int:
        """Total number of evaluated points ``R n``."""
        return int(self.replicates.size * self.n_per_replicate)


def evaluate_in_chunks(
    fn: Callable[[NDArray[np.float64]], ArrayLike],
    points: NDArray[np.float64],
    batch_size: int,
    *,
    map_fn: MapFn | None = None,
) -> NDArray[np.float64]:
    """``fn`` on consecutive row chunks of ``points``, concatenated in order.

    The chunks are evaluated by ``map_fn`` (default the built-in ``map``; e.g. an executor's
    ``map``); since the points exist before and the outputs are assembled in order, the result
    depends neither on ``batch_size`` nor on the executor.

    Raises:
        InputError: If ``batch_size`` is not an integer >= 1.
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, (int, np.integer)):
        raise InputError(f"batch_size must be an integer >= 1, got batch_size={batch_size!r}")
    if batch_size < 1:
        raise InputError(f"batch_size must be an integer >= 1, got batch_size={batch_size!r}")
    chunks = [points[i : i + batch_size] for i in range(0, points.shape[0], int(batch_size))]
    parts = [np.asarray(p, dtype=float) for p in (map_fn or map)(fn, chunks)]
    return np.concatenate(parts, axis=0)


def replicated_mean(
    h: Callable[[NDArray[np.float64]], ArrayLike],
    variables: RandomVector,
    *,
    n: int,
    replicates: int = 16,
    design: str = "sobol",
    rng: RngLike,
    confidence: float = 0.95,
    batch_size: int = 10**4,
) -> ReplicatedEstimate:
    """Estimate ``E[h(X)]`` by ``replicates`` independent randomizations of a design.

    Args:
        h: Batched function ``h(X) -> (n,)`` of physical points ``X`` of shape ``(n, d)``
            (e.g. a failure indicator).
        variables: The random vector (with its copula, if any).
        n: Points per replicate (a power of 2 for ``"sobol"``).
        replicates: Number ``R >= 2`` of independent randomizations.
        design: ``"mc"``, ``"lhs"`` or ``"sobol"``.
        rng: Seed, SeedSequence or Generator; replicate ``r`` uses its child ``r``.
        confidence: Level of the Student interval.
        batch_size: Rows per call of ``h`` (does not change the result).

    Raises:
        InputError: On invalid options or an ``h`` returning the wrong shape.
    """
    check_design(design)
    if isinstance(replicates, bool) or not isinstance(replicates, (int, np.integer)):
        raise InputError(f"replicates must be an integer >= 2, got replicates={replicates!r}")
    if replicates < 2:
        raise InputError(f"replicates must be an integer >= 2, got replicates={replicates!r}")
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise InputError(f"confidence must be in (0, 1), got confidence={confidence!r}")
    children = as_seed_sequence(rng).spawn(int(replicates))
    estimates = np.empty(int(replicates))
    for r, child in enumerate(children):
        u = standard_normal_design(n, variables.dim, design=design, rng=child)
        values = evaluate_in_chunks(lambda U: h(variables.to_x(U)), u, batch_size)
        if values.shape != (int(n),):
            raise InputError(f"h(X) must return shape ({n},), got shape {values.shape}")
        estimates[r] = float(values.mean())
    return replicated_estimate(
        estimates, n_per_replicate=int(n), design=design, confidence=confidence
    )


def replicated_estimate(
    estimates: ArrayLike, *, n_per_replicate: int, design: str, confidence: float = 0.95
) -> ReplicatedEstimate:
    """The mean of ``R`` independent replicate estimates ``m_r`` with its Student interval
    ``mean +- t_{R-1, 1-a/2} s / sqrt(R)`` (the replicates' sample standard deviation ``s``),
    e.g. of replicates evaluated elsewhere (in chunks on workers).

    Raises:
        InputError: fewer than 2 finite estimates, or ``confidence`` outside (0, 1).
    """
    m = np.array(estimates, dtype=float).ravel()
    if m.size < 2 or not np.all(np.isfinite(m)):
        raise InputError(f"need at least 2 finite replicate estimates, got {m.tolist()!r}")
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise InputError(f"confidence must be in (0, 1), got confidence={confidence!r}")
    mean = float(m.mean())
    se = float(m.std(ddof=1) / math.sqrt(m.size))
    half = float(stats.t.ppf(0.5 + confidence / 2.0, m.size - 1)) * se
    return ReplicatedEstimate(
        mean=mean,
        std_error=se,
        ci_low=mean - half,
        ci_high=mean + half,
        confidence=float(confidence),
        replicates=m,
        n_per_replicate=int(n_per_replicate),
        design=design,
    )
