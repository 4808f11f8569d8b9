"""Design of experiments over the hardpoint variables of a design problem (as Adams Insight).

Methods:

* ``lhs``: a Latin hypercube of ``samples`` runs inside the variables' bounds (scipy's
  ``qmc.LatinHypercube``, seeded); every run re-solves the moved suspension directly (no
  response surface).
* ``factorial``: the full factorial with ``samples`` levels per variable (>= 2; at most
  :data:`MAX_RUNS` runs).
* ``gradient``: no sampling: the exact gradients at the design point (eq. 15 for the
  objective and the targets, central differences of the exact first-order sensitivities for
  the reliability's log-variance), ranked by ``|gradient| x (upper - lower)``: the
  linearized change over the bounds, comparable with the sampled main effects.

Responses of every run: the objective, each target's RMS deviation, and each constrained
characteristic's minimum MVFO reliability over the travel at the file's tolerances. Main
effects: least squares of each response on the variables coded to ``[-1, 1]``; the effect of
a variable is the change of the response from its lower to its upper bound (twice the
coefficient; for a two-level factorial exactly the classic main effect), with its share of
the sum of the absolute effects and the fit's R^2. A factorial also gives the mean response
at each level of each variable. Runs go through the execution layer
(:func:`macpherson.execution.parallel.run_chunks`) in fixed chunks: the results depend on the
seed only, not on the number of workers. A run whose suspension does not assemble is kept
with ``failed = True`` and left out of the effects.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtri
from scipy.stats import qmc

from macpherson.analysis.design import DesignSetup
from macpherson.description.design_problem import DesignProblem
from macpherson.exceptions import AssemblyError, ModelError
from macpherson.execution.parallel import run_chunks
from reliability.results import freeze_fields

__all__ = ["METHODS", "MAX_RUNS", "CHUNK", "DoeResult", "run_doe", "doe_samples"]

METHODS = ("lhs", "factorial", "gradient")
#: Largest number of runs of a factorial.
MAX_RUNS = 4096
#: Runs per chunk of the execution layer (fixed: results do not depend on the workers).
CHUNK = 4


@dataclass(frozen=True)
class DoeResult:
    """Result of :func:`run_doe`.

    Attributes:
        method, seed: As given.
        variables: Design variables (``"<hardpoint>.<axis>"``).
        responses: Response names.
        moves_mm: (n_runs, n_variables) runs [mm] (one row, zeros, for ``gradient``).
        values: (n_runs, n_responses) responses (NaN for a failed run).
        failed: (n_runs,) the run's suspension did not assemble.
        effects: (n_variables, n_responses) main effects (``gradient``: gradient x range).
        share: (n_variables, n_responses) percent of the sum of absolute effects.
        r2: (n_responses,) R^2 of the linear main-effects fit (NaN for ``gradient``).
        level_means: factorial only: (n_variables, n_levels, n_responses) mean responses.
        best: Index of the best feasible run (lowest objective with every reliability at
            target), or -1.
    """

    method: str
    seed: int
    variables: tuple[str, ...]
    responses: tuple[str, ...]
    moves_mm: np.ndarray
    values: np.ndarray
    failed: np.ndarray
    effects: np.ndarray
    share: np.ndarray
    r2: np.ndarray
    level_means: np.ndarray | None = field(default=None, repr=False)
    best: int = -1

    def __post_init__(self) -> None:
        freeze_fields(self)

    def ranking(self, response: int = 0) -> list[tuple[str, float, float]]:
        """Variables by decreasing absolute effect on a response: (name, effect, share %)."""
        order = np.argsort(-np.abs(self.effects[:, response]), kind="stable")
        return [
            (self.variables[i], float(self.effects[i, response]), float(self.share[i, response]))
            for i in order
        ]


def doe_samples(problem: DesignProblem, method: str, samples: int, seed: int) -> np.ndarray:
    """The runs (n, n_variables) [mm] of a sampled method."""
    lo, hi = np.asarray(problem.lower_mm), np.asarray(problem.upper_mm)
    n = len(problem.variables)
    if method == "lhs":
        u = qmc.LatinHypercube(d=n, rng=np.random.default_rng(seed)).random(samples)
        return lo + u * (hi - lo)
    if method == "factorial":
        if samples < 2:
            raise ModelError(f"factorial: --samples {samples} levels per variable (valid: >= 2)")
        if samples**n > MAX_RUNS:
            raise ModelError(
                f"factorial: {samples} levels ^ {n} variables = {samples**n} runs "
                f"(valid: <= {MAX_RUNS}; use fewer levels or --method lhs)"
            )
        levels = np.linspace(0.0, 1.0, samples)
        u = np.array(list(itertools.product(levels, repeat=n)))
        return lo + u * (hi - lo)
    raise ModelError(f"method = {method!r} (valid: {', '.join(METHODS)})")


def _responses(setup: DesignSetup) -> tuple[str, ...]:
    tg = [f"rms {t.characteristic} #{k + 1}" for k, t in enumerate(setup.problem.targets)]
    return ("objective", *tg, *(f"min_reliability {n}" for n in setup.names))


def _context(problem: DesignProblem) -> DesignSetup:
    return DesignSetup(problem)


def _run_chunk(setup: DesignSetup, rows: np.ndarray) -> list[np.ndarray | None]:
    out: list[np.ndarray | None] = []
    for h in rows:
        z = setup.z0()
        z[: setup.n_var] = h
        try:
            p = setup.point(z)
        except AssemblyError:
            out.append(None)
            continue
        out.append(
            np.array(
                [p.objective, *p.targets.values(), *(v[0] for v in p.min_reliability.values())]
            )
        )
        setup.clear_cache()  # one evaluation per run: keep the worker's memory flat
    return out


def run_doe(
    problem: DesignProblem,
    *,
    method: str = "lhs",
    samples: int = 32,
    seed: int = 0,
    workers: int | None = 1,
    scheduler: str | None = None,
    executor: str = "auto",
) -> DoeResult:
    """Run the DOE (module docstring); ``workers``, ``scheduler``, ``executor`` as
    :func:`~macpherson.execution.parallel.run_chunks` (the results do not depend on them)."""
    if method not in METHODS:
        raise ModelError(f"method = {method!r} (valid: {', '.join(METHODS)})")
    setup = DesignSetup(problem)
    names = _responses(setup)
    half = 0.5 * (np.asarray(problem.upper_mm) - np.asarray(problem.lower_mm))
    if method == "gradient":
        return _gradient(setup, names, half, seed)
    if samples < 2:
        raise ModelError(f"--samples {samples} (valid: >= 2)")
    runs = doe_samples(problem, method, samples, seed)
    chunks = [(runs[i : i + CHUNK],) for i in range(0, len(runs), CHUNK)]
    parts = run_chunks(
        _run_chunk,
        chunks,
        initializer=_context,
        initargs=(problem,),
        workers=workers,
        scheduler=scheduler,
        executor=executor,
    )
    flat = [v for part in parts for v in part]
    failed = np.array([v is None for v in flat])
    values = np.array([np.full(len(names), np.nan) if v is None else v for v in flat])
    ok = ~failed
    lo = np.asarray(problem.lower_mm)
    coded = 2.0 * (runs - lo) / (2.0 * half) - 1.0
    effects = np.full((len(problem.variables), len(names)), np.nan)
    r2 = np.full(len(names), np.nan)
    if ok.sum() > len(problem.variables) + 1:
        a = np.column_stack([np.ones(ok.sum()), coded[ok]])
        coef, *_ = np.linalg.lstsq(a, values[ok], rcond=None)
        effects = 2.0 * coef[1:]
        resid = values[ok] - a @ coef
        ss = np.sum((values[ok] - values[ok].mean(axis=0)) ** 2, axis=0)
        r2 = np.where(ss > 0, 1.0 - np.sum(resid**2, axis=0) / np.where(ss > 0, ss, 1.0), 1.0)
    level_means = None
    if method == "factorial":
        level_means = np.full((len(problem.variables), samples, len(names)), np.nan)
        lv = np.rint((coded + 1.0) / 2.0 * (samples - 1)).astype(int)
        for j in range(len(problem.variables)):
            for k in range(samples):
                sel = ok & (lv[:, j] == k)
                if sel.any():
                    level_means[j, k] = values[sel].mean(axis=0)
    rel = values[:, len(names) - len(setup.names) :]
    feasible = ok & np.all(rel >= problem.reliability_target, axis=1)
    best = int(np.flatnonzero(feasible)[np.argmin(values[feasible, 0])]) if feasible.any() else -1
    return DoeResult(
        method,
        seed,
        problem.variables,
        names,
        runs,
        values,
        failed,
        effects,
        _share(effects),
        r2,
        level_means,
        best,
    )


def _share(effects: np.ndarray) -> np.ndarray:
    tot = np.nansum(np.abs(effects), axis=0)
    return 100.0 * np.abs(effects) / np.where(tot > 0, tot, 1.0)


def _gradient(setup: DesignSetup, names, half: np.ndarray, seed: int) -> DoeResult:
    """Local ranking at the design point: exact objective/target gradients; the reliability
    responses by the gradient of their minimum's log-variance (second order: central
    differences of the exact first-order sensitivities), converted to d R_min."""
    z = setup.z0()
    p = setup.point(z)
    f, gf, _ = setup.objective(z)
    grads = [gf[: setup.n_var]]
    h = z[: setup.n_var]
    ev = setup.evaluate(h)
    grid = setup.problem.travel_mm
    for k, t in enumerate(setup.problem.targets):
        cv, gv = setup.target_curve(ev, k)
        d = cv - t.reference()
        if t.kind == "band":
            d = np.maximum(cv - t.data[1], 0.0) + np.minimum(cv - t.data[0], 0.0)
        rms = np.sqrt(np.mean(d * d))
        grads.append(np.mean(d[:, None] * gv, axis=0) / max(rms, 1e-300))
    g_all, jac = setup.constraints(z)
    r_all = setup.reliability(h, setup.T0)
    for i, _n in enumerate(setup.names):
        pidx = int(np.argmin(r_all[i]))
        row = i * grid.size + pidx
        # R = 1 - 2 Phi(-beta) with beta the (equivalent) index, b / sigma for MVFO; the
        # constraint is g = 2 log(beta / beta_t) (MVFO: log sigma*^2 - log sigma^2), so
        # dR = 2 phi(beta) d beta = phi(beta) beta * d g
        beta = -float(ndtri(0.5 * (1.0 - r_all[i, pidx])))
        phi = np.exp(-0.5 * beta * beta) / np.sqrt(2 * np.pi)
        grads.append(phi * beta * jac[row, : setup.n_var])
    grad = np.array(grads).T  # (n_var, n_responses)
    effects = grad * (2.0 * half)[:, None]  # the linearized change over the bounds
    values = np.array(
        [[p.objective, *p.targets.values(), *(v[0] for v in p.min_reliability.values())]]
    )
    return DoeResult(
        "gradient",
        seed,
        setup.problem.variables,
        names,
        np.zeros((1, setup.n_var)),
        values,
        np.array([False]),
        effects,
        _share(effects),
        np.full(len(names), np.nan),
        None,
        -1,
    )
