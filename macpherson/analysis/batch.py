"""Design-variant studies: the reliability of many variants of a suspension, one table.

The variants (:mod:`macpherson.analysis.variants`: a folder of URDF files or a CSV table of
hardpoint overrides) are read first.

Per variant (one task each, on :mod:`macpherson.execution.parallel`): sweep with exact
sensitivities,
MVFO reliability of every limited characteristic over the travel (its minimum and where), the
design toe/camber/caster/KPI; optionally (``optimize``) the minimum-cost tolerance allocation
and (``nonlinear``) Monte Carlo on the full nonlinear model at the MVFO minima, its chunks
spread over the workers with the seeds of :func:`macpherson.execution.parallel.chunk_seeds` (every
variant gets the same seed: common random numbers, so variants compare with less noise). The
variants travel to the workers as parsed specifications: the workers need the package, not
the files. A variant whose solve fails gets its error in the table; the others go on.

A folder variant gets every check of ``macpherson sweep``: its loops must close at the
file's geometry (an open loop is an error row naming the closure and the gap), and the
physical checks of :mod:`macpherson.solve.physical_checks` go to the ``warnings`` column. A CSV
variant of hardpoint overrides gets the closure check too; one with a link-frame override
may move one side of a closure (``H:A.z``): that opens the loop at the file's geometry on
purpose, and the equilibrium re-closes it (as for tolerance perturbations), so it is built
without the closure check. A variant name (CSV cell or file stem) with
a control or other non-printable character is refused: it would reach the terminal and the
CSV table.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import reliability as rel
from macpherson.analysis import reliability as ra
from macpherson.analysis.monte_carlo import ChunkValues, monte_carlo_chunk, sampled_std
from macpherson.analysis.sampling import binomial_reliability_interval
from macpherson.analysis.variants import (
    MAX_MOVE,
    Variant,
    apply_overrides,
    check_variant_name,
    link_frame_overrides,
    load_variants,
    variants_from_csv,
    variants_from_folder,
)
from macpherson.description.tolerances import parse_tolerances
from macpherson.exceptions import ModelError, SuspensionError
from macpherson.execution.parallel import chunk_seeds, executor_session, run_chunks
from macpherson.output import paper
from macpherson.output.io import write_csv
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel
from reliability.results import freeze_fields

__all__ = [
    "DESIGN_COLUMNS",
    "PLAUSIBLE_DESIGN",
    "BatchOptions",
    "VariantSummary",
    "BatchResult",
    "design_warnings",
    "run_batch",
    "write_batch_csv",
    "format_batch_table",
    # the variants (macpherson.analysis.variants)
    "Variant",
    "apply_overrides",
    "link_frame_overrides",
    "variants_from_folder",
    "variants_from_csv",
    "load_variants",
]

#: Design-position characteristics of the summary table.
DESIGN_COLUMNS = ("toe", "camber", "caster", "kpi")
#: Plausible design-position values [deg] of a road-vehicle suspension: a variant outside
#: them is computed, with a warning in its row (most likely a misplaced hardpoint, a value in
#: another frame or unit).
PLAUSIBLE_DESIGN = {
    "toe": (-5.0, 5.0),
    "camber": (-10.0, 10.0),
    "caster": (-10.0, 20.0),
    "kpi": (-5.0, 25.0),
}
_MM = 1e-3
_MODEL_CACHE = 4


@dataclass(frozen=True)
class BatchOptions:
    """Options of :func:`run_batch` (SI travel).

    Attributes:
        travel: Positions [m].
        mode: ``"compliant"`` or ``"kinematic"``.
        nonlinear: Also Monte Carlo on the full nonlinear model at each variant's MVFO minima.
        mc_samples: Samples per variant (each re-solves the equilibrium at every checked
            position).
        chunk: Samples per task.
        optimize: Also the minimum-cost tolerance allocation (its cost beside the initial).
        target: Target reliability of the allocation.
        seed: Seed of every variant's Monte Carlo.
        workers, scheduler, executor: Where the tasks run
            (:func:`macpherson.execution.parallel.run_chunks`).
        progress: Progress bars.
        max_move: A CSV hardpoint override moving its point further than this [m] gets a
            warning in its row (:func:`macpherson.analysis.variants.override_warnings`).
    """

    travel: np.ndarray = field(default_factory=lambda: np.arange(-80, 91, 1) * 1e-3)
    mode: str = "compliant"
    nonlinear: bool = False
    mc_samples: int = 2000
    chunk: int = 250
    optimize: bool = False
    target: float = paper.TARGET
    seed: int = 0
    workers: int | None = None
    scheduler: str | None = None
    executor: Any = "auto"
    progress: bool = False
    max_move: float = MAX_MOVE


@dataclass(frozen=True)
class VariantSummary:
    """One row of the summary table (SI values).

    Attributes:
        name, source: The variant.
        design: Toe, camber, caster, KPI at the design position [rad].
        mvfo: Limited characteristic -> (minimum MVFO reliability, its travel [m]).
        mc: Limited characteristic -> nonlinear Monte Carlo at that travel (``nonlinear``).
        cost_initial, cost_min_cost: Tolerance cost of the file's tolerances and of the
            minimum-cost allocation (``optimize``); min_cost_success: the allocation's flag.
        error: Why the variant has no (or incomplete) results, else ``None``.
        warnings: The sweep's physical-check warnings
            (:func:`macpherson.solve.physical_checks.check_sweep`).
    """

    name: str
    source: str
    design: dict[str, float] = field(default_factory=dict)
    mvfo: dict[str, tuple[float, float]] = field(default_factory=dict)
    mc: dict[str, ra.PointEstimate] = field(default_factory=dict)
    cost_initial: float | None = None
    cost_min_cost: float | None = None
    min_cost_success: bool | None = None
    error: str | None = None
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


@dataclass(frozen=True)
class BatchResult:
    """The summary of a batch.

    Attributes:
        variants: One summary per variant, in input order.
        characteristics: Limited characteristics over all variants (table columns).
        options: The options.
        timings: Seconds per stage (``mvfo``, ``nonlinear``).
    """

    variants: tuple[VariantSummary, ...]
    characteristics: tuple[str, ...]
    options: BatchOptions
    timings: dict[str, float]

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings

    @property
    def failed(self) -> tuple[VariantSummary, ...]:
        """The variants with an error."""
        return tuple(v for v in self.variants if v.error)

    def table(self) -> tuple[list[str], list[list]]:
        """Header and rows of the CSV table: angles in deg, travel in mm."""
        head = ["variant", "source"] + [f"{n}_deg" for n in DESIGN_COLUMNS]
        for c in self.characteristics:
            head += [f"{c}_R_min_mvfo", f"{c}_at_mm"]
        if self.options.nonlinear:
            for c in self.characteristics:
                head += [f"{c}_R_mc", f"{c}_R_mc_ci_low", f"{c}_R_mc_ci_high"]
            head += ["mc_samples", "mc_failed_samples"]
        if self.options.optimize:
            head += ["cost_initial", "cost_min_cost", "min_cost_success"]
        head += ["warnings", "error"]
        rows = []
        for v in self.variants:
            row: list = [v.name, v.source]
            row += [_deg(v.design.get(n)) for n in DESIGN_COLUMNS]
            for c in self.characteristics:
                r, s = v.mvfo.get(c, (None, None))
                row += [r, None if s is None else s / _MM]
            if self.options.nonlinear:
                for c in self.characteristics:
                    e = v.mc.get(c)
                    row += [None, None, None] if e is None else [e.reliability, *e.ci]
                row.append(next((e.n_samples for e in v.mc.values()), None))
                row.append(max((e.failed_samples for e in v.mc.values()), default=None))
            if self.options.optimize:
                ok = v.min_cost_success
                row += [v.cost_initial, v.cost_min_cost, None if ok is None else str(ok).lower()]
            row += ["; ".join(v.warnings), v.error or ""]
            rows.append(["" if x is None else x for x in row])
        return head, rows


def design_warnings(design: dict[str, float]) -> tuple[str, ...]:
    """Warnings for design-position characteristics outside :data:`PLAUSIBLE_DESIGN`.

    Args:
        design: Characteristic -> design value [rad] (those of :data:`PLAUSIBLE_DESIGN` that
            it holds are checked).

    Returns:
        One warning per characteristic outside its range, with its value and the range [deg].
    """
    out = []
    for name, (lo, hi) in PLAUSIBLE_DESIGN.items():
        if name in design and not lo <= math.degrees(design[name]) <= hi:
            out.append(
                f"design {name} {math.degrees(design[name]):+.2f} deg is outside the plausible "
                f"{lo:+g}..{hi:+g} deg: check the hardpoints (frame, unit, link-frame values)"
            )
    return tuple(out)


def _deg(v: float | None) -> float | None:
    return None if v is None else math.degrees(v)


# ---------------------------------------------------------------------------------------
# Tasks (module level: they run in worker processes)


def _variant_context(travel: tuple[float, ...], mode: str, optimize: bool, target: float):
    return {"travel": np.asarray(travel, float), "mode": mode, "opt": optimize, "target": target}


def _variant_job(ctx: dict, index: int, variant: Variant) -> dict:
    """MVFO of one variant (and its allocation): what the table and the nonlinear stage need."""
    try:
        tol = variant.tolerances()
        # folder variants: the closure check of ``macpherson sweep``; CSV override variants
        # may leave a closure open at the file's geometry on purpose (see Variant)
        sm = build_sensitivity_model(
            variant.spec, tol, mode=ctx["mode"], require_closed=variant.require_closed
        )
        sens = sensitivity_sweep(sm, tol, ctx["travel"])
        tr = ra.mvfo_over_travel(sens)
        design = {n: float(sens.sweep.design[n]) for n in DESIGN_COLUMNS}
        out: dict = {
            "warnings": variant.warnings + design_warnings(design) + tuple(sens.sweep.warnings),
            "design": design,
            "mvfo": {n: (t.min_value, t.min_travel) for n, t in tr.items()},
        }
        pos = sorted({t.min_index for t in tr.values()})
        out["check"] = {
            "positions": tuple(float(sens.travel[i]) for i in pos),
            "guesses": tuple((sens.sweep.q[i], sens.sweep.lam[i]) for i in pos),
            "limits": {
                n: (t.nominal[pos] - t.band, t.nominal[pos] + t.band) for n, t in tr.items()
            },
            "at": {n: pos.index(t.min_index) for n, t in tr.items()},
        }
        if ctx["opt"]:
            from macpherson.analysis.study import StudyOptions, allocation_problem

            problem = allocation_problem(sens, StudyOptions(travel=ctx["travel"]))
            a = rel.allocate_min_cost(problem, target=ctx["target"])
            out["cost"] = (float(a.cost_initial), float(a.cost_optimal), bool(a.success))
        return out
    except (SuspensionError, rel.ReliabilityError) as exc:
        return {"error": f"{type(exc).__name__}: {exc}", "warnings": variant.warnings}


def _mc_context(jobs: tuple, chunk: int = 0) -> dict:
    return {"jobs": jobs, "models": OrderedDict(), "chunk": chunk}


def _variant_mc(ctx: dict, job: int, seed: np.random.SeedSequence, n: int) -> ChunkValues | str:
    """(n, n_positions, n_names) characteristic values of one variant's samples (NaN for a
    sample that does not assemble, :func:`macpherson.analysis.reliability.monte_carlo_at`),
    or the error."""
    spec, data, tol_path, mode, positions, guesses, names, closed = ctx["jobs"][job]
    models = ctx["models"]
    try:
        if job not in models:
            tol = parse_tolerances(data, spec, path=tol_path)
            sm = build_sensitivity_model(spec, tol, mode=mode, require_closed=closed)
            pms = [
                PositionModel(sm, tol, s, q_guess=q, lam_guess=lam)
                for s, (q, lam) in zip(positions, guesses, strict=True)
            ]
            models[job] = {"tol": tol, "pms": pms, "chunk": ctx["chunk"]}
            while len(models) > _MODEL_CACHE:
                models.popitem(last=False)
        models.move_to_end(job)
        return monte_carlo_chunk(models[job], seed, n, names, None)
    except SuspensionError as exc:
        return f"{type(exc).__name__}: {exc}"


# ---------------------------------------------------------------------------------------


def run_batch(
    variants: Sequence[Variant] | str | Path,
    options: BatchOptions | None = None,
    *,
    base: str | Path | None = None,
    tolerances: str | Path | None = None,
    template: str | None = None,
) -> BatchResult:
    """Run every variant (see the module docstring) and collect the summary.

    Args:
        variants: The variants, or a folder / CSV table to read them from
            (:func:`load_variants`, with ``base`` and ``tolerances``).
        options: Options (default :class:`BatchOptions`).

    Raises:
        ModelError: bad options or inputs. ExecutionError: the execution layer failed.
    """
    options = BatchOptions() if options is None else options
    if isinstance(variants, str | Path):
        variants = load_variants(
            variants,
            base=base,
            tolerances=tolerances,
            template=template,
            max_move=options.max_move,
        )
    variants = list(variants)
    if not variants:
        raise ModelError("no variants to run")
    names = [v.name for v in variants]
    for v in variants:
        check_variant_name(v.name, v.source or "variant")
    if len(set(names)) != len(names):
        raise ModelError(f"duplicate variant names in {names}")
    if options.mode not in ("compliant", "kinematic"):
        raise ModelError(f"mode = {options.mode!r} is not 'compliant' or 'kinematic'")
    if options.nonlinear and (options.mc_samples < 1 or options.chunk < 1):
        raise ModelError(
            f"mc_samples = {options.mc_samples} and chunk = {options.chunk} must be positive"
        )
    travel = np.asarray(options.travel, float)
    timings = {}
    mc: dict[int, dict[str, ra.PointEstimate] | str] = {}
    with executor_session(
        workers=options.workers, scheduler=options.scheduler, executor=options.executor
    ) as where:
        t = time.perf_counter()
        jobs = run_chunks(
            _variant_job,
            [(i, v) for i, v in enumerate(variants)],
            initializer=_variant_context,
            initargs=(tuple(travel), options.mode, options.optimize, options.target),
            progress=options.progress,
            desc="variants",
            **where,
        )
        timings["mvfo"] = time.perf_counter() - t
        if options.nonlinear:
            t = time.perf_counter()
            mc = _nonlinear(variants, jobs, options, where)
            timings["nonlinear"] = time.perf_counter() - t
    chars: list[str] = []
    rows = []
    for i, (v, job) in enumerate(zip(variants, jobs, strict=True)):
        if "error" in job:
            rows.append(
                VariantSummary(v.name, v.source, error=job["error"], warnings=job["warnings"])
            )
            continue
        chars += [c for c in job["mvfo"] if c not in chars]
        cost = job.get("cost", (None, None, None))
        est = mc.get(i, {})
        rows.append(
            VariantSummary(
                v.name,
                v.source,
                job["design"],
                job["mvfo"],
                est if isinstance(est, dict) else {},
                *cost,
                error=None if isinstance(est, dict) else f"nonlinear check: {est}",
                warnings=job.get("warnings", ()),
            )
        )
    return BatchResult(tuple(rows), tuple(chars), options, timings)


def _nonlinear(variants, jobs, options: BatchOptions, where: dict) -> dict:
    """Monte Carlo at each variant's MVFO minima, all variants' chunks in one run."""
    payload, owner = [], []
    for i, (v, job) in enumerate(zip(variants, jobs, strict=True)):
        if "error" in job or not job["mvfo"]:
            continue
        chk = job["check"]
        names = tuple(job["mvfo"])
        payload.append(
            (
                v.spec,
                v.tolerance_data,
                v.tolerance_path,
                options.mode,
                chk["positions"],
                chk["guesses"],
                names,
                v.require_closed,
            )
        )
        owner.append(i)
    seeds = chunk_seeds(options.seed, options.mc_samples, options.chunk)
    chunks = [(j, s, n) for j in range(len(payload)) for s, n in seeds]
    if not chunks:
        return {}
    parts = run_chunks(
        _variant_mc,
        chunks,
        initializer=_mc_context,
        initargs=(tuple(payload), options.chunk),
        progress=options.progress,
        desc="nonlinear checks",
        **where,
    )
    out: dict = {}
    per = len(seeds)
    for j, i in enumerate(owner):
        got = parts[j * per : (j + 1) * per]
        err = next((g for g in got if isinstance(g, str)), None)
        if err is not None:
            out[i] = err
            continue
        for g in got:
            for f in g.failures:
                ra.log.warning(
                    "variant '%s': %s; counted as outside", variants[i].name, f.message()
                )
        vals = np.concatenate([g.values for g in got], axis=0)
        if vals.shape[0] != options.mc_samples:
            out[i] = f"{vals.shape[0]} samples for {options.mc_samples}"
            continue
        chk = jobs[i]["check"]
        ests = {}
        for k, name in enumerate(payload[j][6]):
            p = chk["at"][name]
            lo, up = chk["limits"][name]
            x = vals[:, p, k]
            n_in = int(np.sum((x > lo[p]) & (x < up[p])))
            n = vals.shape[0]
            ests[name] = ra.PointEstimate(
                name,
                "mc",
                chk["positions"][p],
                n_in / n,
                binomial_reliability_interval(n_in, n, 0.95),
                n,
                details={"std": sampled_std(x)},
                failed_samples=int(np.isnan(x).sum()),
            )
        out[i] = ests
    return out


def write_batch_csv(result: BatchResult, path: str | Path) -> Path:
    """Write the summary table as CSV (written whole or not at all)."""
    head, rows = result.table()
    return write_csv(path, head, rows)


def format_batch_table(result: BatchResult) -> str:
    """The summary as a text table: design angles [deg], MVFO minima (and nonlinear Monte
    Carlo with its 95 % interval) per limited characteristic, costs, physical-check
    warnings, errors (those two columns only when a variant has one)."""
    head = ["variant"] + [f"{n} [deg]" for n in DESIGN_COLUMNS]
    head += [f"R_min {c} @ [mm]" for c in result.characteristics]
    opt = result.options
    if opt.nonlinear:
        head += [f"R_mc {c} [95% CI]" for c in result.characteristics]
    if opt.optimize:
        head += ["cost initial", "cost min-cost"]
    head += ["warnings", "error"]
    rows = []
    for v in result.variants:
        r = [v.name] + [
            f"{math.degrees(v.design[n]):+.4f}" if n in v.design else "" for n in DESIGN_COLUMNS
        ]
        for c in result.characteristics:
            m = v.mvfo.get(c)
            r.append("" if m is None else f"{m[0]:.4f} @ {m[1] / _MM:+.0f}")
        if opt.nonlinear:
            for c in result.characteristics:
                e = v.mc.get(c)
                r.append("" if e is None else f"{e.reliability:.4f} [{e.ci[0]:.4f}, {e.ci[1]:.4f}]")
        if opt.optimize:
            for x in (v.cost_initial, v.cost_min_cost):
                r.append("" if x is None else f"{x:.2f}")
            if v.min_cost_success is False:
                r[-1] += " (not converged)"
        r += ["; ".join(v.warnings), v.error or ""]
        rows.append(r)
    used = [any(v.warnings for v in result.variants), any(v.error for v in result.variants)]
    for col in [c for c, u in zip((-2, -1), used, strict=True) if not u]:
        head.pop(col)
        for r in rows:
            r.pop(col)
    widths = [
        max(len(h), *(len(x) for x in col))
        for h, col in zip(head, zip(*rows, strict=True), strict=True)
    ]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(x.ljust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(line.rstrip() for line in lines)
