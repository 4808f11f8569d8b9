"""The paper's whole chain on one suspension: the product's main job.

sweep (both modes) -> exact sensitivities -> reliability of the initial design (MVFO, checked
by FORM and by Monte Carlo on the full nonlinear model) -> tolerance optimization (the paper's
formulation, eq. 32-34, and the standard minimum-cost one) -> reliability of each optimum
(MVFO and nonlinear Monte Carlo). :mod:`macpherson.output.report` writes the report.
"""

from __future__ import annotations

import copy
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

import reliability as rel
from macpherson.analysis import reliability as ra
from macpherson.analysis.sampling import SamplingOptions
from macpherson.description.load import Suspension
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerances import ToleranceSpec, parse_tolerances
from macpherson.exceptions import ModelError
from macpherson.execution.parallel import executor_session
from macpherson.output import paper
from macpherson.sensitivity.direct import (
    SensitivityResult,
    build_sensitivity_model,
    sensitivity_sweep,
)
from macpherson.sensitivity.perturbed import PositionModel
from macpherson.solve.sweep import SweepResult, sweep
from reliability.results import freeze_fields

__all__ = [
    "StudyOptions",
    "StudyResult",
    "Optimum",
    "run_study",
    "allocation_problem",
    "allocation_sigma_rules",
]


@dataclass(frozen=True)
class StudyOptions:
    """Options of :func:`run_study` (SI travel; tolerances in file units).

    Attributes:
        travel: Positions [m].
        target: Target reliability (the paper's 0.997).
        cost_cap_ratio: Paper formulation's cost cap relative to the initial cost; ``None``
            (default): the paper's 690 / 775.34 for the paper's own files (tolerance file
            with ``compare_with_paper = true``), else 1 (the most reliable allocation that
            costs no more than the initial one). :func:`run_study` stores the value used.
        bound_factors: Default bounds of each tolerance, as factors of its initial value,
            where the tolerance file gives no ``tolerance_min``/``tolerance_max``.
        mc_samples: Nonlinear Monte Carlo samples per checked position.
        whole_samples: Nonlinear whole-travel Monte Carlo sweeps (0 to skip).
        seed: Seed of every Monte Carlo run.
        workers: Local processes (``None``: all cores).
        scheduler: Dask scheduler address (``tcp://HOST:PORT``) for the Monte Carlo checks.
        progress: Print progress.
        strict: Stop at a Monte Carlo sample that does not assemble (default: count it as
            outside, :func:`macpherson.analysis.reliability.monte_carlo_at`).
        sobol_samples: Base samples of the Sobol indices at each limited characteristic's
            worst position (:func:`macpherson.analysis.global_sensitivity.sobol_at`,
            ``(variables + 2)
            x sobol_samples`` solves per position); 0 (default): not computed.
        mc_design, mc_replicates: Sampling design of the Monte Carlo checks (``"random"``,
            ``"lhs"``, ``"sobol"``) and its replicates
            (:class:`~macpherson.analysis.sampling.SamplingOptions`).
    """

    travel: np.ndarray = field(default_factory=lambda: np.arange(-80, 91, 1) * 1e-3)
    target: float = paper.TARGET
    cost_cap_ratio: float | None = None
    bound_factors: tuple[float, float] = (0.1, 10.0)
    mc_samples: int = 2000
    whole_samples: int = 200
    seed: int = 0
    workers: int | None = None
    scheduler: str | None = None
    progress: bool = True
    strict: bool = False
    sobol_samples: int = 0
    mc_design: str = "random"
    mc_replicates: int = 16

    def sampling(self, *, n_samples: int, seed: int, where: dict) -> SamplingOptions:
        """The :class:`~macpherson.analysis.sampling.SamplingOptions` of one Monte Carlo
        check (``where``: the executor keywords of the study's session)."""
        return SamplingOptions(
            n_samples=n_samples,
            seed=seed,
            design=self.mc_design,
            replicates=self.mc_replicates,
            progress=self.progress,
            strict=self.strict,
            **where,
        )


@dataclass(frozen=True)
class Optimum:
    """One optimization and the reliability of its result.

    Attributes:
        allocation: The optimizer's result (tolerances in file units).
        mvfo: MVFO reliability over the travel at the optimal tolerances.
        mc: Nonlinear Monte Carlo at the MVFO minima of the optimum.
        samples: That Monte Carlo run's samples (``None`` where there is none).
    """

    allocation: rel.AllocationResult
    mvfo: dict[str, ra.TravelReliability]
    mc: dict[str, list[ra.PointEstimate]]
    samples: ra.MonteCarloSamples | None = None

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


@dataclass(frozen=True)
class StudyResult:
    spec: SuspensionSpec
    tolerances: ToleranceSpec
    options: StudyOptions
    sweeps: dict[str, SweepResult]
    sensitivity: SensitivityResult
    initial: dict[str, ra.TravelReliability]
    initial_form: dict[str, list[ra.PointEstimate]]
    initial_mc: dict[str, list[ra.PointEstimate]]
    initial_whole: dict[str, ra.PointEstimate]
    initial_whole_linear: dict[str, ra.PointEstimate]
    optima: dict[str, Optimum]
    timings: dict[str, float]
    kc: list = field(default_factory=list)
    #: The decoded tolerance file (what the report writes the optima into).
    tolerance_data: dict = field(default_factory=dict)
    #: The samples of the initial design's Monte Carlo check at the MVFO minima (the report's
    #: histograms); ``None`` where no characteristic is evaluated by Monte Carlo.
    initial_samples: ra.MonteCarloSamples | None = None
    #: Sobol indices of the initial design at each limited characteristic's worst position
    #: (``options.sobol_samples > 0``), name -> :class:`~macpherson.analysis.global_sensitivity.
    #: SobolAtPosition`.
    sobol: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        freeze_fields(self)  # deeply frozen: read-only arrays and mappings


def allocation_problem(sens: SensitivityResult, options: StudyOptions) -> rel.AllocationProblem:
    """The tolerance-allocation problem of a sensitivity sweep: responses = the limited
    characteristics, positions = the travel, gradients per component, bands about the
    nominal curves, tolerances in the file's units, and the components' linear correlation
    of a ``[correlation]`` (:func:`~macpherson.analysis.reliability.first_order_moments`; the
    allocation scales the standard deviations, the correlation stays)."""
    tol = sens.tolerances
    names = tuple(lim.characteristic for lim in tol.limits)
    if not names:
        raise ModelError(f"{tol.path}: no [limits]: nothing to optimize for")
    grads = np.stack([sens.gradient[n] for n in names])
    mean = np.stack([sens.sweep.values[n] for n in names])
    band = np.array([tol.limit(n).band for n in names])[:, None]
    t0 = np.array([v.tolerance for v in tol.variables])
    lo_f, hi_f = options.bound_factors
    t_min = np.array(
        [
            v.tolerance_min if v.tolerance_min is not None else lo_f * v.tolerance
            for v in tol.variables
        ]
    )
    t_max = []
    for v in tol.variables:
        if v.tolerance_max is not None:
            t_max.append(v.tolerance_max)
        elif v.kinematic:
            t_max.append(hi_f * v.tolerance)
        else:  # a rate's tolerance stays below half its nominal value (sigma <= 1/6 of it)
            t_max.append(max(v.tolerance, min(hi_f * v.tolerance, 0.5 * abs(v.nominal))))
    t_max = np.array(t_max)
    return rel.AllocationProblem(
        gradients=grads,
        mean=mean,
        lower=mean - band,
        upper=mean + band,
        component_variable=np.array([c.variable for c in tol.components]),
        tolerances=t0,
        t_min=t_min,
        t_max=t_max,
        factor=np.array([v.factor for v in tol.variables]),
        weights=np.array([v.cost_weight for v in tol.variables]),
        sigma_rule=allocation_sigma_rules(tol),
        variable_names=tuple(tol.names),
        response_names=names,
        correlation=ra.first_order_moments(tol)[1],
    )


def allocation_sigma_rules(tol: ToleranceSpec) -> float | np.ndarray:
    """``k_v = T_v f_v / sigma_v`` of every variable for the allocation (``sigma = T f / k``),
    with ``sigma_v`` the standard deviation of the variable's components as the MVFO of the
    travel takes it (:func:`~macpherson.analysis.reliability.first_order_moments`): the
    variable's own ``sigma_rule`` and ``cpk`` (else the file's) and its distribution (a
    truncated normal's std is below its parent's sigma, a uniform ball's is ``T / sqrt(5)``
    per axis). The allocation scales each ``sigma_v`` with ``T_v`` at this ratio, taken at
    the file's tolerances (exact where the distribution scales with ``T``; a truncated
    normal's explicit ``low``/``high`` do not). The file's ``sigma_rule`` (a float) when
    every ``k_v`` is it (to 1e-12)."""
    std = ra.first_order_moments(tol)[0]
    first = [v.components[0] for v in tol.variables]
    k = np.array([v.tolerance * v.factor for v in tol.variables]) / std[first]
    if np.allclose(k, tol.sigma_rule, rtol=1e-12, atol=0.0):
        return tol.sigma_rule
    return k


def allocation_warnings(tol: ToleranceSpec) -> list[str]:
    """What the tolerance optimization cannot honour in the tolerance file. A
    ``[correlation]`` is honoured (the allocation's variance is ``g^T D R D g`` with the
    components' linear correlation ``R``, :func:`allocation_problem`), and so are each
    variable's sigma rule, capability and distribution (:func:`allocation_sigma_rules`),
    except a truncated normal's explicit ``low``/``high``: they do not move with the
    tolerance, so the std's ratio to it holds at the file's tolerance only, and bounds off
    the centre shift the mean, which the allocation does not."""
    return [
        f"{tol.path}: variable '{v.name}': truncated_normal with its own low/high: the "
        "allocation scales its std with the tolerance at the file's ratio and keeps its mean "
        "at the nominal"
        for v in tol.variables
        if v.distribution == "truncated_normal" and (v.low is not None or v.high is not None)
    ]


def _say(options: StudyOptions, msg: str) -> None:
    if options.progress:
        print(msg, flush=True)


def _check(
    urdf,
    tol_path,
    sens: SensitivityResult,
    tr: dict[str, ra.TravelReliability],
    options: StudyOptions,
    tolerances: np.ndarray | None,
    seed: int,
    where: dict,
    *,
    return_samples: bool = False,
):
    """Nonlinear Monte Carlo at the MVFO minima; with ``return_samples`` also the samples
    (``(estimates, samples)``, :func:`macpherson.analysis.reliability.monte_carlo_at`)."""
    travel = sens.travel
    pos = sorted({t.min_travel for t in tr.values()})
    idx = [int(np.argmin(np.abs(travel - p))) for p in pos]
    limits = {
        n: (tr[n].nominal[idx] - tr[n].band, tr[n].nominal[idx] + tr[n].band)
        for n in ra.nonlinear_names(tr)
    }
    return ra.monte_carlo_at(
        urdf,
        tol_path,
        [float(travel[i]) for i in idx],
        limits,
        options=options.sampling(n_samples=options.mc_samples, seed=seed, where=where),
        mode=sens.sweep.mode,
        tolerances=tolerances,
        guesses=[(sens.sweep.q[i], sens.sweep.lam[i]) for i in idx],
        return_samples=return_samples,
    )


def _sobol(sm, tol, sens: SensitivityResult, tr: dict, options: StudyOptions, where: dict) -> dict:
    """Sobol indices of each limited characteristic at its worst MVFO position (those sharing
    a position share the samples), seeded by ``options.seed``."""
    from macpherson.analysis.global_sensitivity import sobol_at

    at: dict[int, list[str]] = {}
    for name in ra.nonlinear_names(tr):
        at.setdefault(tr[name].min_index, []).append(name)
    out = {}
    for i, names in sorted(at.items()):
        pm = PositionModel(
            sm, tol, float(sens.travel[i]), q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i]
        )
        out.update(sobol_at(pm, names, n=int(options.sobol_samples), seed=options.seed, **where))
    return {n: out[n] for n in tr if n in out}


def vehicle_beside(urdf: str | Path) -> Path | None:
    """``<stem>.vehicle.toml`` beside a suspension file (URDF or hardpoint table), if there
    is one."""
    from macpherson.description.load import beside

    guess = beside(urdf, ".vehicle.toml")
    return guess if guess.is_file() else None


#: The paper formulation's cost cap for the paper's own files (690 / 775.34).
PAPER_COST_CAP_RATIO = paper.COST_CAP[0] / paper.COST_CAP[1]


def run_study(
    suspension: str | Path | Suspension | None,
    tolerances: str | Path | ToleranceSpec | None,
    *,
    options: StudyOptions | None = None,
    vehicle: str | Path | None = None,
    template: str | None = None,
) -> StudyResult:
    """Run the whole study (see the module docstring).

    The input files are read and the executor is settled first: with ``options.scheduler``
    the Dask scheduler is connected to (one client for the whole study) before any
    computation, so an unreachable one fails at once.

    Args:
        suspension: A URDF, hardpoint table or bundled name
            (:func:`macpherson.description.load.load_suspension`, with ``template``), or one
            already read.
        tolerances: Tolerance file or parsed tolerances (default: beside the suspension
            file, or a table's ``[tolerances]`` section).
        vehicle: Vehicle parameter file for the K&C summary (default: ``<stem>.vehicle.toml``
            beside the suspension file, else generic values).
    """
    from macpherson.description.load import load_suspension, suspension_tolerance_data

    options = StudyOptions() if options is None else options
    if int(options.sobol_samples) != options.sobol_samples or options.sobol_samples < 0:
        raise ModelError(
            f"sobol_samples = {options.sobol_samples!r}: must be a whole number >= 0 "
            "(0: no Sobol indices)"
        )
    options.sampling(n_samples=options.mc_samples, seed=options.seed, where={})  # checked now
    susp = (
        suspension
        if isinstance(suspension, Suspension)
        else load_suspension(suspension, template=template)
    )
    spec = susp.spec
    if isinstance(tolerances, ToleranceSpec):
        tol = tolerances
        data = suspension_tolerance_data(susp, tol.path)[0] if Path(tol.path).is_file() else {}
    else:
        data, label = suspension_tolerance_data(susp, tolerances)
        tol = parse_tolerances(copy.deepcopy(data), spec, path=label)
    tol.require_limits()
    if options.sobol_samples and not tol.is_independent:
        raise ModelError(
            f"{tol.path}: [correlation] with sobol_samples = {options.sobol_samples}: Sobol "
            "indices need independent variables (set sobol_samples = 0, or drop the "
            "correlation)"
        )
    if options.cost_cap_ratio is None:
        cap = PAPER_COST_CAP_RATIO if tol.paper_reference else 1.0
        options = replace(options, cost_cap_ratio=cap)
    with executor_session(workers=options.workers, scheduler=options.scheduler) as where:
        return _study(susp, tol, data, options, vehicle, where)


def _study(
    susp: Suspension,
    tol: ToleranceSpec,
    data: dict,
    options: StudyOptions,
    vehicle: str | Path | None,
    where: dict,
) -> StudyResult:
    """The study's stages, Monte Carlo runs on ``where`` (:func:`executor_session`)."""
    timings: dict[str, float] = {}
    t = time.perf_counter()
    spec = susp.spec
    urdf = spec  # the Monte Carlo workers get the parsed spec and tolerances, not files
    travel = np.asarray(options.travel, float)
    _say(options, f"[1/7] sweeps over {travel.size} positions (compliant, kinematic)")
    sweeps = {}
    models = {}
    for mode in ("compliant", "kinematic"):
        models[mode] = build_sensitivity_model(spec, tol, mode=mode)
        sweeps[mode] = sweep(models[mode], travel)
    timings["sweeps"] = time.perf_counter() - t

    t = time.perf_counter()
    _say(
        options,
        f"[2/7] exact sensitivities to {len(tol.variables)} variables "
        f"({len(tol.components)} components)",
    )
    sm = models["compliant"]
    sens = sensitivity_sweep(sm, tol, travel, travel_derivatives=ra.needs_travel_derivatives(tol))
    timings["sensitivities"] = time.perf_counter() - t

    t = time.perf_counter()
    _say(options, "[3/7] reliability of the initial design: MVFO, FORM, nonlinear Monte Carlo")
    initial = ra.mvfo_over_travel(sens)
    form = {}
    for name in ra.nonlinear_names(initial):
        tr = initial[name]
        i = tr.min_index
        pm = PositionModel(
            sm, tol, float(travel[i]), q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i]
        )
        form[name] = ra.form_at(pm, name, tr.nominal[i] - tr.band, tr.nominal[i] + tr.band)
    mc, samples = {}, None
    if ra.nonlinear_names(initial):
        mc, samples = _check(
            urdf, tol, sens, initial, options, None, options.seed, where, return_samples=True
        )
    whole_lin = ra.whole_travel_linear(sens, initial, seed=options.seed)
    whole = {}
    if options.whole_samples:
        grid = travel[:: max(1, travel.size // 35)]
        limits = {
            n: (
                np.interp(grid, travel, initial[n].nominal) - initial[n].band,
                np.interp(grid, travel, initial[n].nominal) + initial[n].band,
            )
            for n in ra.nonlinear_names(initial)
        }
        whole = ra.whole_travel_monte_carlo(
            urdf,
            tol,
            grid,
            limits,
            options=options.sampling(
                n_samples=options.whole_samples, seed=options.seed + 1, where=where
            ),
        )
    timings["reliability"] = time.perf_counter() - t
    sobol = {}
    if options.sobol_samples:
        t = time.perf_counter()
        _say(options, f"      Sobol indices ({options.sobol_samples} base samples)")
        sobol = _sobol(sm, tol, sens, initial, options, where)
        timings["sobol"] = time.perf_counter() - t

    t = time.perf_counter()
    _say(options, "[4/7] tolerance optimization: paper formulation (eq. 32-34) and minimum cost")
    for w in allocation_warnings(tol):
        print(f"warning: {w}", file=sys.stderr, flush=True)
    problem = allocation_problem(sens, options)
    allocs = {
        "paper": rel.allocate_target_matching(
            problem, target=options.target, cost_cap_ratio=options.cost_cap_ratio
        ),
        "min_cost": rel.allocate_min_cost(problem, target=options.target),
    }
    timings["optimization"] = time.perf_counter() - t

    t = time.perf_counter()
    _say(options, "[5/7] verification of the optima: MVFO and nonlinear Monte Carlo")
    optima = {}
    for k, (key, a) in enumerate(allocs.items()):
        tr_opt = ra.mvfo_over_travel(sens, tolerances=a.T_opt)
        mc_opt, samples_opt = {}, None
        if ra.nonlinear_names(tr_opt):
            mc_opt, samples_opt = _check(
                urdf,
                tol,
                sens,
                tr_opt,
                options,
                a.T_opt,
                options.seed + 10 + k,
                where,
                return_samples=True,
            )
        optima[key] = Optimum(a, tr_opt, mc_opt, samples_opt)
    timings["verification"] = time.perf_counter() - t

    t = time.perf_counter()
    _say(options, "[6/7] K&C summary: loads, steering, compliance, instant-screw geometry")
    from macpherson.description.vehicle import load_vehicle
    from macpherson.events.summary import kc_summary

    veh = load_vehicle(vehicle if vehicle is not None else vehicle_beside(susp.path))
    kc_sweep = sweep(models["compliant"], [0.0], vehicle=veh)
    kc = kc_summary(models["compliant"], kc_sweep, vehicle=veh)
    timings["kc"] = time.perf_counter() - t
    return StudyResult(
        spec,
        tol,
        options,
        sweeps,
        sens,
        initial,
        form,
        mc,
        whole,
        whole_lin,
        optima,
        timings,
        kc,
        data,
        samples,
        sobol,
    )
