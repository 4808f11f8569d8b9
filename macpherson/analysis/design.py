"""Geometry design: hardpoint optimization to target curves under reliability constraints.

Decision variables ``z = [h, x]``: the hardpoint moves ``h`` [mm, vehicle frame] of the design
problem's variables (:mod:`macpherson.description.design_problem`) and, when the tolerances
are co-optimized, ``x_v = log(T_v / T0_v)``. Every evaluation rebuilds the suspension with the
hardpoints moved (:func:`macpherson.analysis.batch.apply_overrides`: the file's coordinates
edited, the tolerance nominals following) and re-solves it over the travel.

* Objective ``f = sum_k w_k mean_p d_kp^2``: ``d`` the deviation [the characteristic's unit]
  from the target value/curve (or outside the band) at the target's positions, of the value
  or of its change from 0 mm. Its gradient is exact: eq. 15 with the moved coordinates as
  hardpoint variables (:mod:`macpherson.description.hardpoint_binding`).
* Reliability constraints, one per limited characteristic ``r`` and position ``p`` of the
  wheel travel, in the variance form of the allocation (:mod:`reliability.allocation`):
  ``g_rp = log(sigma*_r^2) - log(sigma_rp^2) >= 0`` with ``sigma_rp^2 = b^T R b``,
  ``b_c = a_rpc std_c`` (MVFO: the components' standard deviations and linear correlation)
  and ``sigma*`` the largest standard deviation with ``R >= target`` (the band is about the
  nominal curve); or FORM on the full nonlinear model (:mod:`macpherson.analysis.design_form`).
  Gradient in ``x``: exact; in ``h``: ``-2 (R b) . (da/dh std) / sigma^2`` with ``da/dh`` the
  second-order design sensitivities (:mod:`macpherson.sensitivity.second_order`: exact by
  direct differentiation of eq. 15, or central differences of the exact first order).
* Cost cap (co-optimization): ``log(cap) - log(Cost(T)) >= 0``, eq. 34's cost; ``"min_cost"``
  is the cost of the minimum-cost allocation (the study's formulation) at the initial geometry
  over the problem's positions. Packaging: boxes (linear), minimum distances (exact).

SLSQP (scipy) solves it. A result that violates a constraint by more than the feasibility
tolerance is ``status = "infeasible"`` with the most violated constraint named.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from macpherson.analysis.design_setup import SECOND_ORDER, DesignPoint, DesignSetup
from macpherson.description.design_problem import DesignProblem
from macpherson.sensitivity.second_order import DEFAULT_STEP_MM
from reliability.results import freeze_fields

__all__ = [
    "SECOND_ORDER",
    "DesignOptions",
    "DesignPoint",
    "DesignResult",
    "DesignSetup",
    "run_design",
    "design_spec",
]


@dataclass(frozen=True)
class DesignOptions:
    """Options of :func:`run_design`.

    Attributes:
        second_order: ``"exact"`` (direct differentiation of eq. 15, with the turn of a
            length tolerance's direction and the move of a rotation tolerance's axis at a
            moved point) or ``"central"`` (central differences of the exact first-order
            sensitivities).
        step_mm: Central-difference step of the second-order sensitivities [mm].
        max_iter: SLSQP iterations.
        ftol: SLSQP's tolerance on the (normalized) objective.
        feasibility_tol: Largest accepted constraint violation (of the normalized
            constraints: log-variance, log-cost, mm).
        progress: Print one line per iteration on stderr.
    """

    second_order: str = "exact"
    step_mm: float = DEFAULT_STEP_MM
    max_iter: int = 60
    ftol: float = 1e-8
    feasibility_tol: float = 1e-6
    progress: bool = False


@dataclass(frozen=True)
class DesignResult:
    """Result of :func:`run_design`: ``status`` is ``"optimal"``, ``"infeasible"`` (with
    ``binding`` naming the most violated constraint) or ``"not_converged"``."""

    problem: DesignProblem
    initial: DesignPoint
    optimal: DesignPoint
    status: str
    message: str
    binding: str
    history: tuple[dict, ...]
    cost_cap: float | None
    timings: dict[str, float]
    second_order: str = "exact"
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        freeze_fields(self)


def run_design(problem: DesignProblem, *, options: DesignOptions | None = None) -> DesignResult:
    """Optimize the geometry (and the tolerances) of a design problem (module docstring)."""

    options = DesignOptions() if options is None else options
    t0 = time.perf_counter()
    setup = DesignSetup(problem, step_mm=options.step_mm, method=options.second_order)
    z0 = setup.z0()
    f0 = max(setup.objective(z0)[0], 1e-12)
    history: list[dict] = []

    def record(z) -> None:
        p = setup.point(z)
        g = setup.constraints(z, jacobian=False)
        history.append(
            dict(
                iteration=len(history),
                objective=p.objective,
                cost=p.cost,
                min_reliability={n: v[0] for n, v in p.min_reliability.items()},
                max_violation=float(max(0.0, -g.min())),
            )
        )
        if options.progress:
            print(
                f"design: iteration {len(history) - 1}: objective {p.objective:.6g}, "
                f"max violation {history[-1]['max_violation']:.2e}",
                file=sys.stderr,
                flush=True,
            )

    record(z0)
    initial = setup.point(z0)
    t_setup = time.perf_counter() - t0
    res = minimize(
        lambda z: tuple(v / f0 if i == 0 else v / f0 for i, v in enumerate(setup.objective(z)[:2])),
        z0,
        jac=True,
        method="SLSQP",
        bounds=setup.bounds(),
        constraints=[
            {
                "type": "ineq",
                "fun": lambda z: setup.constraints(z, jacobian=False),
                "jac": lambda z: setup.constraints(z)[1],
            }
        ],
        options={"maxiter": options.max_iter, "ftol": options.ftol},
        callback=record,
    )
    z = np.clip(res.x, [b[0] for b in setup.bounds()], [b[1] for b in setup.bounds()])
    g = setup.constraints(z, jacobian=False)
    names = setup.constraint_names()
    worst = int(np.argmin(g))
    optimal = setup.point(z)
    binding = ""
    if g[worst] < -options.feasibility_tol:
        status = "infeasible"
        binding = _describe(setup, names[worst], z)
        message = f"no feasible design found: {binding} (SLSQP: {res.message})"
    elif not res.success:
        status = "not_converged"
        message = f"SLSQP stopped: {res.message} (feasible, the objective may not be minimal)"
    else:
        status = "optimal"
        message = f"SLSQP: {res.message} after {res.nit} iterations"
    return DesignResult(
        problem=problem,
        initial=initial,
        optimal=optimal,
        status=status,
        message=message,
        binding=binding,
        history=tuple(history),
        cost_cap=setup.cost_cap,
        timings={"setup": t_setup, "total": time.perf_counter() - t0},
        second_order=setup.method,
        notes=tuple(setup.notes),
    )


def _describe(setup: DesignSetup, name: str, z: np.ndarray) -> str:
    """The violated constraint with its value at ``z``."""
    h, T = setup.split(z)
    if name.startswith("reliability of") and " at rack " in name:
        r = setup.rack_reliability(h, T)
        i = int(np.argmin(r))
        _, n, x, t = setup.rack_rows[i]
        return (
            f"reliability of '{n}' at rack {x:+g} mm (wheel travel {t:+g} mm) is {r[i]:.6f} "
            f"< target {setup.problem.reliability_target}"
        )
    if name.startswith("reliability of"):
        r = setup.reliability(h, T)
        i = int(np.argmin(r.min(axis=1) - setup.problem.reliability_target))
        p = int(np.argmin(r[i]))
        return (
            f"reliability of '{setup.names[i]}' at {setup.problem.travel_mm[p]:+g} mm is "
            f"{r[i, p]:.6f} < target {setup.problem.reliability_target}"
        )
    if name == "tolerance cost cap":
        return f"tolerance cost {np.sum(setup.weights / T):.6g} > cap {setup.cost_cap:.6g}"
    return f"{name} violated"


def design_spec(problem: DesignProblem, point: DesignPoint):
    """The suspension of a design point rebuilt from the problem's files: its moved
    coordinates set to the point's vehicle-frame hardpoint positions [mm]
    (:func:`~macpherson.analysis.variants.apply_overrides`, the tolerance nominals following).

    Returns:
        ``(spec, tolerance data)``.
    """
    from macpherson.analysis.variants import apply_overrides
    from macpherson.description.load import load_suspension, suspension_tolerance_data

    susp = load_suspension(problem.suspension)
    data, _ = suspension_tolerance_data(susp, problem.tolerances)
    over = {
        f"{c.hardpoint}.{c.axis}": float(point.hardpoints_mm[c.hardpoint]["xyz".index(c.axis)])
        for c in problem.coordinates
    }
    return apply_overrides(susp.spec, data, over, where=problem.path)
