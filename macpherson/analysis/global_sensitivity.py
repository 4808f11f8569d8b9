"""Global sensitivity of the characteristics at a travel position: Sobol indices on the
nonlinear model.

:func:`sobol_at` estimates first-order (Saltelli 2010) and total (Jansen) Sobol indices of
characteristics at one position with :func:`reliability.sobol_indices`, every point a full
equilibrium solve of the perturbed design (:meth:`~macpherson.sensitivity.perturbed.PositionModel.
values_batch`, batched Newton). Inputs are grouped by tolerance variable (a clearance's
components together: its index is that of the vector, ``Var(E[c | X_clearance]) / Var(c)``,
which for an additive model is the sum over its components), or per component with
``per="component"``. All points are drawn before being solved in chunks, each point's solve
does not depend on the others in its chunk, so the indices do not depend on ``batch_size`` or
the executor; the seed fixes them (:func:`reliability.sobol_indices` centres the outputs, so
a toe angle of tenths of a degree spread by hundredths is estimated as well as its spread
alone). Sobol indices need
independent groups: a tolerance file whose ``[correlation]`` couples two variables is
refused unless they are put in one group (``groups=``).

On a nearly linear model (the bundled strut, tolerance-sized perturbations) the first-order
indices equal the MVFO variance shares (``TravelReliability.importance``); where they
differ, the characteristic is nonlinear in the tolerances over their range.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

import reliability as rel
from macpherson.analysis.sample_solve import continued_values, model_context
from macpherson.exceptions import AssemblyError, ModelError
from macpherson.execution.parallel import run_chunks
from macpherson.sensitivity.perturbed import PositionModel

__all__ = ["SobolAtPosition", "sobol_at", "PositionCharacteristics", "chunk_map"]


@dataclass(frozen=True)
class SobolAtPosition:
    """Sobol indices of one characteristic at one position.

    Attributes:
        name: Characteristic; travel: position [m].
        first, total: group (variable) -> index.
        first_ci, total_ci: group -> bootstrap percentile interval (``confidence``).
        variance: Sampled variance of the characteristic [SI^2]; mean [SI].
        n_base: Rows of each base sample; n_evaluations: equilibrium solves.
    """

    name: str
    travel: float
    first: Mapping[str, float] = field(repr=False)
    total: Mapping[str, float] = field(repr=False)
    first_ci: Mapping[str, tuple[float, float]] = field(repr=False)
    total_ci: Mapping[str, tuple[float, float]] = field(repr=False)
    mean: float
    variance: float
    n_base: int
    n_evaluations: int
    confidence: float
    design: str

    def to_dataframe(self):
        """A ``pandas.DataFrame``, one row per group: first, total and their intervals."""
        from macpherson.analysis.quality import dataframe

        g = list(self.first)
        return dataframe(
            {
                "variable": g,
                "first": [self.first[k] for k in g],
                "first_low": [self.first_ci[k][0] for k in g],
                "first_high": [self.first_ci[k][1] for k in g],
                "total": [self.total[k] for k in g],
                "total_low": [self.total_ci[k][0] for k in g],
                "total_high": [self.total_ci[k][1] for k in g],
            }
        )


class PositionCharacteristics:
    """Batched characteristics ``names`` of designs at one position, as
    ``f(x) -> (m, len(names))`` [SI] (:func:`reliability.sobol_indices` centres them).

    A chunk with a sample that does not assemble is redone one by one (continuation from
    nominal, :func:`macpherson.analysis.sample_solve.continued_values`); a sample that still
    fails stops the estimate (a Sobol index cannot count it as outside).

    Picklable: a copy sent to a worker process carries the model's sources (parsed spec and
    tolerances, mode, position and nominal solution) and rebuilds its position model there
    once (:func:`macpherson.analysis.sample_solve.model_context`).
    """

    def __init__(self, pm: PositionModel, names: tuple[str, ...]):
        self.pm, self.names = pm, tuple(names)
        nom = pm.nominal
        self.source = (
            pm.sm.spec,
            pm.tol,
            pm.sm.mode,
            (pm.travel,),
            ((np.array(nom.q), np.array(nom.lam)),),
        )

    def __getstate__(self) -> dict:
        return {"names": self.names, "source": self.source, "pm": None}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.pm is None:
            self.pm = model_context(*self.source)["pms"][0]
        pm, names = self.pm, self.names
        try:
            v = pm.values_batch(x)
            return np.stack([v[k] for k in names], axis=1)
        except AssemblyError:
            pass
        out = np.empty((x.shape[0], len(names)))
        for i, xi in enumerate(x):
            try:
                try:
                    vi = pm.values(xi)
                except AssemblyError:
                    vi = continued_values(pm, xi)
            except AssemblyError as exc:
                raise AssemblyError(
                    f"a Sobol sample does not assemble at travel {pm.travel * 1e3:+.1f} mm "
                    f"({exc}); the indices need every sample: reduce the tolerances or use "
                    "Monte Carlo, which counts it as outside"
                ) from None
            out[i] = [vi[k] for k in names]
        return out


def _own_function(fn):
    """A worker's context: the function it evaluates (shipped once per worker)."""
    return fn


def _apply(fn, chunk: np.ndarray) -> np.ndarray:
    """One chunk of points on a worker."""
    return fn(chunk)


def chunk_map(*, workers: int | None, scheduler: str | None = None, executor="auto"):
    """A ``map``-like callable for :func:`reliability.sobol_indices` that evaluates the chunks
    with :func:`macpherson.execution.parallel.run_chunks` (local processes or Dask, results
    in chunk order); the evaluated function is sent once to each worker, not per chunk."""

    def map_fn(fn, chunks):
        return list(
            run_chunks(
                _apply,
                [(c,) for c in chunks],
                initializer=_own_function,
                initargs=(fn,),
                workers=workers,
                scheduler=scheduler,
                executor=executor,
                desc="Sobol indices",
            )
        )

    return map_fn


def sobol_at(
    pm: PositionModel,
    names: Sequence[str],
    *,
    n: int = 1024,
    seed: int = 0,
    per: str = "variable",
    groups: Mapping[str, Sequence[str]] | None = None,
    design: str = "mc",
    n_bootstrap: int = 200,
    confidence: float = 0.95,
    batch_size: int = 256,
    tolerances: np.ndarray | None = None,
    workers: int | None = 1,
    scheduler: str | None = None,
    executor: str | object = "auto",
    map_fn=None,
) -> dict[str, SobolAtPosition]:
    """First-order and total Sobol indices of characteristics at ``pm``'s position.

    Args:
        pm: Position model (the full nonlinear model at one travel position).
        names: Characteristics (e.g. ``("toe", "camber")``).
        n: Rows of each base sample (a power of 2 for ``design="sobol"``); the cost is
            ``(G + 2) n`` solves for ``G`` groups.
        seed: Seed (indices depend on it only, not on ``batch_size`` or ``map_fn``).
        per: ``"variable"`` (default; one group per tolerance variable) or ``"component"``.
        groups: Explicit ``{label: [component names]}`` instead (e.g. correlated variables
            together).
        design: ``"mc"`` or ``"sobol"`` (scrambled Sobol' base samples, see
            :func:`reliability.sobol_indices`).
        n_bootstrap, confidence: Bootstrap percentile intervals.
        batch_size: Designs per batched solve.
        tolerances: Tolerances in file units (default: the file's).
        workers, scheduler, executor: Where the chunks of ``batch_size`` designs are solved
            (:func:`macpherson.execution.parallel.run_chunks`; default one worker, this
            process; ``workers=None``: every local core). The indices do not depend on them
            (bit-identical for the same ``batch_size``).
        map_fn: Instead, any ``map``-like callable for the chunks (e.g. an executor's
            ``map``; the model is picklable).

    Returns:
        name -> :class:`SobolAtPosition`.

    Raises:
        ModelError: unknown characteristic or ``per``.
        reliability.InputError: a copula coupling two groups.
    """
    tol = pm.tol
    names = tuple(names)
    nominal = pm.values(pm.x0)
    for k in names:
        if k not in nominal:
            raise ModelError(
                f"no characteristic '{k}' at a position (valid: {', '.join(sorted(nominal))})"
            )
    if groups is None:
        if per == "variable":
            groups = {v.name: [tol.components[c].name for c in v.components] for v in tol.variables}
        elif per == "component":
            groups = {c.name: [c.name] for c in tol.components}
        else:
            raise ModelError(f"per = {per!r} must be 'variable' or 'component'")
    rv = tol.random_vector(tolerances, nominal=pm.map.nominal)
    res = rel.sobol_indices(
        PositionCharacteristics(pm, names),
        rv,
        n=n,
        rng=np.random.SeedSequence(seed),
        groups=groups,
        design=design,
        n_bootstrap=n_bootstrap,
        confidence=confidence,
        batch_size=batch_size,
        map_fn=map_fn
        if map_fn is not None
        else chunk_map(workers=workers, scheduler=scheduler, executor=executor),
        outputs=names,
    )
    out = {}
    for r, name in enumerate(names):
        g = res.groups
        out[name] = SobolAtPosition(
            name,
            pm.travel,
            dict(zip(g, map(float, res.first[r]), strict=True)),
            dict(zip(g, map(float, res.total[r]), strict=True)),
            {
                k: (float(a), float(b))
                for k, a, b in zip(g, res.first_low[r], res.first_high[r], strict=True)
            },
            {
                k: (float(a), float(b))
                for k, a, b in zip(g, res.total_low[r], res.total_high[r], strict=True)
            },
            float(res.mean[r]),
            float(res.variance[r]),
            res.n_base,
            res.n_evaluations,
            res.confidence,
            res.design,
        )
    return out
