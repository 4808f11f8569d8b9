"""Monte Carlo on the full nonlinear axle: every sample draws both sides' tolerances (the
axle's random vector, with the side correlation) and re-solves both corners with the bar,
at travel positions of parallel travel (total toe, cross camber, cross caster) and at roll
angles of the roll event (roll steer: the sample's own design state, half tracks and axle
load, the heave found by Newton, :func:`~macpherson.axle.events.event_states`).

Drawn and run as the corner's Monte Carlo (:mod:`macpherson.analysis.monte_carlo`): chunks
seeded by ``SeedSequence`` (:class:`~macpherson.analysis.sampling.SamplingPlan`: independent
samples, or replicated LHS / Sobol' designs with their intervals) and run by
:func:`~macpherson.execution.parallel.run_chunks` (serial, local processes or Dask): the
results depend on the seed and the chunk size, never on the workers. At a travel position
each sample starts from the nominal axle state there with its own parameter coordinates
(:class:`~macpherson.axle.solve.AxleSolver` with ``designs``). A sample whose axle does not
assemble or whose bar torque does not converge from there is retried by continuation from the
nominal design, as the corner's (:func:`~macpherson.analysis.sample_solve.continuation`: the
designs ``x0 + t (x - x0)``, ``t`` in
:data:`~macpherson.analysis.sample_solve.CONTINUATION`, each axle solve started from the
previous one's state; for the roll event the sample's design state is reached so and the
roll event run from it). Each estimate counts the samples retried (``retried_samples``) and
those that failed even so (``failed_samples``, among them): these count as outside the
specification. Whether a sample is retried depends on the sample only, never on the workers.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from macpherson import conventions as cv
from macpherson.analysis.estimates import PointEstimate
from macpherson.analysis.sample_solve import continuation
from macpherson.analysis.sampling import SamplingOptions, SamplingPlan, draw, sampling_options
from macpherson.axle.description import AxleSpec
from macpherson.axle.events import axle_values, event_states
from macpherson.axle.sensitivity import build_axle_sensitivity_model
from macpherson.axle.solve import AxleSolver, AxleState
from macpherson.axle.tolerances import AXLE_LIMITS, AxleToleranceSpec
from macpherson.characteristics.features import feature_context, features, geometric_values
from macpherson.exceptions import AssemblyError, ConvergenceError, ModelError
from macpherson.execution.parallel import run_chunks
from macpherson.sensitivity.perturbed import DesignMap

__all__ = ["axle_context", "axle_mc_chunk", "axle_monte_carlo_at", "axle_state_values"]

_PARALLEL = tuple(n for n, v in AXLE_LIMITS.items() if v[2] == "parallel")


def axle_context(
    spec: AxleSpec,
    atol: AxleToleranceSpec,
    mode: str,
    bar: bool,
    positions: tuple[float, ...],
    roll: tuple[float, ...],
) -> dict:
    """A worker's context: the axle with the parameter sites, each side's design map and
    the nominal states at the travel positions (and at travel 0 with roll angles)."""
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    maps = tuple(
        DesignMap.build(sm, t) for sm, t in zip(am.corners, (atol.left, atol.right), strict=True)
    )
    nominal = []
    if positions:
        _, _, nominal = event_states(AxleSolver(am), "parallel", np.array(positions))
    nominal0 = AxleSolver(am).solve(0.0, 0.0) if roll else None  # the roll's retries' start
    ctxs = tuple(feature_context(sm, sm.create_data()) for sm in am.corners)
    return {
        "am": am,
        "atol": atol,
        "maps": maps,
        "nominal": nominal,
        "nominal0": nominal0,
        "positions": positions,
        "roll": roll,
        "features": ctxs,
    }


def axle_state_values(am, st: AxleState, contexts) -> dict[str, float]:
    """Total toe, cross camber and cross caster [rad] at an axle state (``contexts``: each
    corner's :func:`~macpherson.characteristics.features.feature_context`)."""
    side = []
    for sm, cs, fc in zip(am.corners, st.corners, contexts, strict=True):
        v = geometric_values(features(sm, sm.create_data(), cs.eq.q), fc)
        side.append({k: float(v[k]) for k in ("toe", "camber", "caster") if k in v})
    lv, rv = side
    return {
        "total_toe": float(cv.total_toe(lv["toe"], rv["toe"])),
        "cross_camber": float(cv.cross(lv["camber"], rv["camber"])),
        "cross_caster": float(cv.cross(lv.get("caster", np.nan), rv.get("caster", np.nan))),
    }


def _designs(ctx: dict, x: np.ndarray) -> tuple:
    """Both corners' perturbed designs of the axle components ``x`` [SI]."""
    am, maps, nl = ctx["am"], ctx["maps"], ctx["atol"].n_left
    return maps[0].apply(am.left.q0, x[:nl]), maps[1].apply(am.right.q0, x[nl:])


def _solve_at(ctx: dict, x: np.ndarray, x0: np.ndarray, s: float, nominal: AxleState):
    """The sample ``x``'s axle state at parallel travel ``s`` [m]: from the nominal state
    there, else by continuation from the nominal design (:func:`continuation`).

    Returns:
        ``(state, retried)``.

    Raises:
        AssemblyError, ConvergenceError: it fails even by continuation."""

    def step(xt: np.ndarray, last: AxleState | None) -> AxleState:
        solver = AxleSolver(ctx["am"], designs=_designs(ctx, xt))
        solver.last = nominal if last is None else last
        return solver.solve(s, s)

    try:
        return step(x, None), False
    except (AssemblyError, ConvergenceError):
        return continuation(x0, x, step), True


def _roll_states(ctx: dict, x: np.ndarray, x0: np.ndarray, roll: np.ndarray):
    """The sample ``x``'s roll event (:func:`~macpherson.axle.events.event_states`): from
    its design configuration, else from its design state reached by continuation from the
    nominal design.

    Returns:
        ``(half tracks, states, retried)``.

    Raises:
        AssemblyError, ConvergenceError: it fails even so."""
    solver = AxleSolver(ctx["am"], designs=_designs(ctx, x))
    try:
        _, half, states = event_states(solver, "roll", roll)
        return half, states, False
    except (AssemblyError, ConvergenceError):
        design, _ = _solve_at(ctx, x, x0, 0.0, ctx["nominal0"])
        solver.last = design
        _, half, states = event_states(solver, "roll", roll, design=design)
        return half, states, True


def axle_mc_chunk(ctx: dict, seed, n: int, names: tuple[str, ...], tolerances) -> tuple:
    """One chunk: ``(inputs (n, d), values (n, n_points, n_names), failed (n, n_points),
    retried (n, n_points))`` with the travel positions first, then the roll angles (NaN
    where a name does not belong to the point's event or the sample failed; ``retried``:
    the first solve failed and continuation from the nominal design was tried, ``failed``:
    that failed too)."""
    am, atol, maps = ctx["am"], ctx["atol"], ctx["maps"]
    x0 = np.concatenate([m.nominal for m in maps])
    rv = atol.random_vector(tolerances, nominal=x0)
    x = draw(rv, seed, n)
    pos, roll = ctx["positions"], ctx["roll"]
    vals = np.full((n, len(pos) + len(roll), len(names)), np.nan)
    failed = np.zeros((n, len(pos) + len(roll)), bool)
    retried = np.zeros_like(failed)
    for i in range(n):
        for j, s in enumerate(pos):
            try:
                st, retried[i, j] = _solve_at(ctx, x[i], x0, s, ctx["nominal"][j])
            except (AssemblyError, ConvergenceError):
                failed[i, j] = retried[i, j] = True
                continue
            v = axle_state_values(am, st, ctx["features"])
            for k, name in enumerate(names):
                if name in v:
                    vals[i, j, k] = v[name]
        if roll:
            k = names.index("roll_steer") if "roll_steer" in names else None
            try:
                half, states, retried[i, len(pos) :] = _roll_states(ctx, x[i], x0, np.array(roll))
            except (AssemblyError, ConvergenceError):
                failed[i, len(pos) :] = retried[i, len(pos) :] = True
                continue
            for j, st in enumerate(states):
                if k is not None:
                    vals[i, len(pos) + j, k] = axle_values(am, st, half)[0][
                        "roll_steer_deg_per_deg"
                    ]
    return x, vals, failed, retried


def axle_monte_carlo_at(
    spec: AxleSpec,
    atol: AxleToleranceSpec,
    limits: dict[str, tuple[Sequence[float], np.ndarray, np.ndarray]],
    *,
    mode: str = "compliant",
    bar: bool = True,
    options: SamplingOptions | None = None,
    tolerances: np.ndarray | None = None,
    **sampling,
) -> dict[str, list[PointEstimate]]:
    """Monte Carlo of the axle specifications on the full nonlinear axle.

    Args:
        spec, atol: The axle and both sides' tolerances.
        limits: name -> ``(points, lower, upper)``: the travel positions [m] (total toe,
            cross camber, cross caster) or roll angles [rad] (roll steer) and the band's
            bounds there [SI] (absolute).
        mode, bar: The axle's mode and whether it keeps its bar.
        options, **sampling: As :func:`macpherson.analysis.monte_carlo.monte_carlo_at`
            (default 2000 samples in chunks of 50).
        tolerances: Tolerances in file units, per axle variable (default: the file's).

    Returns:
        name -> one :class:`PointEstimate` per point (``travel``: the position [m] or the
        roll angle [rad]; ``retried_samples``: samples retried by continuation from the
        nominal design; ``failed_samples``: those that did not assemble even so, counted
        outside).

    Raises:
        ModelError: an unknown characteristic, or an invalid sampling option.
    """
    for name in limits:
        if name not in AXLE_LIMITS:
            raise ModelError(f"no axle characteristic '{name}' (valid: {', '.join(AXLE_LIMITS)})")
    opts = sampling_options(options, **sampling).resolved(n_samples=2000, chunk=50)
    plan = SamplingPlan.build(opts)
    names = tuple(limits)
    pos = sorted({float(p) for n in names if n in _PARALLEL for p in limits[n][0]})
    roll = sorted({float(p) for n in names if n == "roll_steer" for p in limits[n][0]})
    parts = run_chunks(
        axle_mc_chunk,
        [(s, n, names, tolerances) for s, n in plan.chunks],
        initializer=axle_context,
        initargs=(spec, atol, mode, bar, tuple(pos), tuple(roll)),
        **opts.where,
        progress=opts.progress,
        desc="axle Monte Carlo",
        on_interrupt=opts.on_interrupt,
    )
    if not parts:
        raise KeyboardInterrupt
    vals = np.concatenate([p[1] for p in parts], axis=0)
    failed = np.concatenate([p[2] for p in parts], axis=0)
    retried = np.concatenate([p[3] for p in parts], axis=0)
    keep = plan.rows_kept(parts.indices)
    vals, failed, retried = vals[keep], failed[keep], retried[keep]
    replicate = plan.replicate_of_rows(parts.indices)[keep] if plan.per_replicate else None
    out: dict[str, list[PointEstimate]] = {}
    for k, name in enumerate(names):
        points, lo, up = limits[name]
        grid = pos if name in _PARALLEL else roll
        ests = []
        for p, lo_p, up_p in zip(points, np.asarray(lo), np.asarray(up), strict=True):
            j = grid.index(float(p)) + (0 if name in _PARALLEL else len(pos))
            v = vals[:, j, k]
            inside = (v > lo_p) & (v < up_p)  # NaN (failed): outside
            r, ci, how = plan.estimate(inside, replicate)
            ok = v[np.isfinite(v)]
            ests.append(
                PointEstimate(
                    name,
                    "mc",
                    float(p),
                    r,
                    ci,
                    int(inside.size),
                    details={
                        **how,
                        "mean": float(ok.mean()) if ok.size else float("nan"),
                        "std": float(ok.std()) if ok.size else float("nan"),
                    },
                    failed_samples=int(failed[:, j].sum()),
                    retried_samples=int(retried[:, j].sum()),
                )
            )
        out[name] = ests
    return out
