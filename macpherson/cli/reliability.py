"""``macpherson reliability``: reliability of toe, camber, caster over the travel.

MVFO at every position (the paper's method); FORM/SORM, Monte Carlo and importance sampling on
the full nonlinear model at the positions of MVFO's minima (and any ``--positions``); the
reliability over the whole travel at once. Prints the paper's values beside ours.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from macpherson.analysis import reliability as ra
from macpherson.analysis.global_sensitivity import sobol_at
from macpherson.analysis.quality import sampled_capability, write_samples
from macpherson.characteristics.registry import CHARACTERISTICS, unit_key
from macpherson.cli.args import (
    add_design_args,
    add_model_args,
    add_output,
    add_quiet_arg,
    add_seed_arg,
    add_strict_arg,
    add_tolerance_arg,
    add_workers_args,
    load_suspension_args,
    name_list,
    positive_int,
    sampling_from_args,
)
from macpherson.cli.axle_options import (
    add_axle_reliability_args,
    refuse_axle_options,
    refuse_corner_options,
)
from macpherson.cli.tables import print_axle_reliability, print_quality_table, print_sobol_table
from macpherson.description.tolerances import ToleranceSpec, nearest
from macpherson.exceptions import ModelError, ToleranceFileError
from macpherson.output.io import write_json
from macpherson.sensitivity.direct import sensitivity_sweep
from macpherson.sensitivity.perturbed import PositionModel

__all__ = [
    "add_reliability_parser",
    "run_reliability",
    "check_positions",
    "select_variables",
    "load_reliability_model",
    "METHODS",
]

METHODS = ("mvfo", "form", "sorm", "mc", "is", "sobol", "all")


def _positions(text: str) -> list[float]:
    try:
        mm = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        mm = []
    if not mm or not all(np.isfinite(mm)):
        raise argparse.ArgumentTypeError(f"positions '{text}' is not a comma list of mm")
    return [v * 1e-3 for v in mm]


def select_variables(
    tol: ToleranceSpec,
    *,
    only: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
) -> ToleranceSpec:
    """``tol`` restricted to the variables ``only`` (or without ``exclude``): the others stay
    at nominal (:meth:`~macpherson.description.tolerances.ToleranceSpec.select`).

    Raises:
        ToleranceFileError: an unknown name (one line, the nearest name suggested), or no
            variable left.
    """
    for flag, names in (("--only", only), ("--exclude", exclude)):
        for n in names or ():
            if n not in tol.names:
                raise ToleranceFileError(
                    f"{flag}: no variable '{n}'{nearest(n, tol.names)} "
                    f"(variables: {', '.join(tol.names)})",
                    path=tol.path,
                )
    if only:
        tol = tol.select(only)
    if exclude:
        if set(exclude) >= set(tol.names):
            raise ToleranceFileError(
                "--exclude leaves no variable (keep at least one)", path=tol.path
            )
        tol = tol.exclude(exclude)
    return tol


def load_reliability_model(args: argparse.Namespace):
    """The sensitivity model and tolerances of the command: the suspension and its tolerance
    file, restricted by ``--only`` / ``--exclude`` before the model is built."""
    from macpherson.description.load import load_suspension_tolerances
    from macpherson.sensitivity.direct import build_sensitivity_model

    susp = load_suspension_args(args)
    tol = select_variables(
        load_suspension_tolerances(susp, args.tolerances),
        only=getattr(args, "only", None),
        exclude=getattr(args, "exclude", None),
    )
    mode = "kinematic" if args.kinematic else "compliant"
    return build_sensitivity_model(susp.spec, tol, mode=mode), tol


def check_positions(positions: list[float] | None, travel: np.ndarray) -> list[int]:
    """Indices in ``travel`` of the requested extra ``positions`` [m].

    Raises:
        ModelError: a position outside the travel range, or between its grid positions (the
            nonlinear methods start from the sweep's equilibria, so they run on the grid).
    """
    idx = []
    lo, hi = float(travel.min()), float(travel.max())
    step = f", step {abs(travel[1] - travel[0]) * 1e3:g} mm" if travel.size > 1 else ""
    span = f"the travel grid {lo * 1e3:+g}..{hi * 1e3:+g} mm{step}"
    for p in positions or []:
        if not lo - 1e-9 <= p <= hi + 1e-9:
            raise ModelError(f"--positions {p * 1e3:g} mm is outside {span}")
        i = int(np.argmin(np.abs(travel - p)))
        if abs(travel[i] - p) > 1e-9:
            raise ModelError(
                f"--positions {p * 1e3:g} mm is not on {span} (nearest: "
                f"{travel[i] * 1e3:+g} mm): choose a grid position or change --travel"
            )
        idx.append(i)
    return idx


def add_reliability_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("reliability", help="reliability of toe/camber/caster over the travel")
    add_model_args(p)
    add_tolerance_arg(p)
    sel = p.add_mutually_exclusive_group()
    sel.add_argument(
        "--only",
        type=name_list,
        default=None,
        metavar="NAME,NAME",
        help="vary only these tolerance variables (the others stay at nominal; with --axle: "
        "left.NAME, right.NAME, or NAME for both sides)",
    )
    sel.add_argument(
        "--exclude",
        type=name_list,
        default=None,
        metavar="NAME,NAME",
        help="hold these tolerance variables at nominal (vary all others; names as --only)",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="mvfo",
        help="mvfo (default), form, sorm, mc, is, sobol, or all (= mvfo, form, sorm, mc, is; "
        "sobol is left out of all: it costs (variables + 2) x --samples solves per position)",
    )
    p.add_argument(
        "--samples",
        type=positive_int,
        default=2000,
        metavar="N",
        help="Monte Carlo / importance samples per position, Sobol base samples (default 2000)",
    )
    p.add_argument(
        "--whole-samples",
        type=positive_int,
        default=400,
        metavar="N",
        help="nonlinear whole-travel Monte Carlo sweeps (with mc/all; default 400)",
    )
    add_seed_arg(p)
    add_design_args(p)
    add_workers_args(p, what="Monte Carlo and Sobol indices")
    p.add_argument(
        "--positions",
        type=_positions,
        default=None,
        metavar="MM,MM,...",
        help="extra positions [mm] for the nonlinear methods",
    )
    p.add_argument(
        "--relative",
        action="store_true",
        help="bands about the curve relative to the design position (as after a "
        "wheel alignment); default: absolute angles, as the paper",
    )
    add_output(p, "--json", help="write the results as JSON (per method and position)")
    add_output(
        p,
        "--samples-out",
        help="write the Monte Carlo samples (inputs and characteristics, file units) as "
        "FILE.csv or FILE.parquet (pyarrow); with --method mc or all",
    )
    add_axle_reliability_args(p)
    add_quiet_arg(p)
    add_strict_arg(p)
    p.set_defaults(func=_cmd_reliability)
    return p


def _num(v: float) -> float | None:
    """JSON has no NaN: a method that produced no number gives null."""
    return None if not np.isfinite(v) else float(v)


def _entry(ests: list[ra.PointEstimate]) -> tuple[dict, dict]:
    d = {
        "travel_mm": [e.travel * 1e3 for e in ests],
        "value": [_num(e.reliability) for e in ests],
        "converged": [e.converged for e in ests],
    }
    d["ppm"] = [_num(e.ppm) for e in ests]
    if any(e.ci is not None for e in ests):
        d["ci"] = [list(e.ci) if e.ci else None for e in ests]
        d["ppm_ci"] = [list(e.ppm_ci) if e.ci else None for e in ests]
    if any(e.method == "mc" for e in ests):
        d["failed_samples"] = [e.failed_samples for e in ests]
    i = ests.index(ests_min(ests))
    m = {
        "value": _num(ests[i].reliability),
        "ppm": _num(ests[i].ppm),
        "travel_mm": ests[i].travel * 1e3,
        "converged": ests[i].converged,
    }
    if ests[i].ci is not None:
        m["ci"] = list(ests[i].ci)
        m["ppm_ci"] = list(ests[i].ppm_ci)
    if ests[i].method == "mc":
        m["failed_samples"] = ests[i].failed_samples
    return d, m


def check_samples_out(args: argparse.Namespace) -> None:
    """``--samples-out`` needs a Monte Carlo run and a ``.csv`` or ``.parquet`` name (and
    pyarrow for Parquet): refused before anything is computed.

    Raises:
        ModelError: one line naming the option, the value and what is valid.
    """
    path = getattr(args, "samples_out", None)
    if path is None:
        return
    if args.method not in ("mc", "all"):
        raise ModelError(
            f"--samples-out {path}: the samples are Monte Carlo's; use --method mc or all "
            f"(not {args.method})"
        )
    suffix = Path(path).suffix.lower()
    if suffix not in (".csv", ".parquet", ".pq"):
        raise ModelError(
            f"--samples-out {path}: the file name must end in .csv or .parquet "
            f"(not '{suffix or 'no suffix'}')"
        )
    if suffix != ".csv":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise ModelError(
                f"--samples-out {path}: Parquet needs pyarrow (pip install pyarrow); "
                "or write a .csv"
            ) from None


def run_reliability(args: argparse.Namespace, *, sm=None, tol=None, sens=None) -> dict:
    """Run the requested methods; returns the JSON-ready dictionary."""
    return _run(args, sm=sm, tol=tol, sens=sens)[0]


def _run(args: argparse.Namespace, *, sm=None, tol=None, sens=None):
    """:func:`run_reliability` and the Monte Carlo samples (``None`` without ``mc``)."""
    check_positions(args.positions, args.travel)
    check_samples_out(args)
    samples = None
    if sm is None:
        sm, tol = load_reliability_model(args)
    tol.require_limits()
    travel = args.travel
    if sens is None:
        sens = sensitivity_sweep(
            sm, tol, travel, travel_derivatives=ra.needs_travel_derivatives(tol)
        )
    design = sensitivity_sweep(sm, tol, [0.0]) if args.relative else None
    tr = ra.mvfo_over_travel(sens, relative=args.relative, design_sensitivity=design)
    methods = {"mvfo"} | ({"form", "sorm", "mc", "is"} if args.method == "all" else {args.method})
    out: dict = {
        "mode": sens.sweep.mode,
        "relative": bool(args.relative),
        "travel_mm": (travel * 1e3).tolist(),
        "methods": sorted(methods),
        "variables": list(tol.names),
    }
    for name, t in tr.items():
        ch = CHARACTERISTICS[name]
        names = [v.name for v in tol.variables]
        out[name] = t.mvfo_dict(names, factor=ch.factor, unit=unit_key(ch.unit))
        selected = getattr(args, "only", None) or getattr(args, "exclude", None)
        if (
            name in ra.PAPER_MIN_RELIABILITY
            and not args.relative
            and tol.paper_reference
            and not selected  # the paper varies every tolerance
        ):
            v, s = ra.PAPER_MIN_RELIABILITY[name]
            out[name]["paper_min"] = {"value": v, "travel_mm": s}
    nonlinear = methods & {"form", "sorm", "mc", "is"}
    if nonlinear:
        pos = sorted({t.min_travel for t in tr.values()} | set(args.positions or []))
        idx = [int(np.argmin(np.abs(travel - p))) for p in pos]
        pos = [float(travel[i]) for i in idx]
        if args.relative:
            raise ModelError("the nonlinear methods use absolute bands; drop --relative")
        limits = {
            n: (tr[n].nominal[idx] - tr[n].band, tr[n].nominal[idx] + tr[n].band)
            for n in ra.nonlinear_names(tr)
        }
        out["nonlinear_positions_mm"] = [p * 1e3 for p in pos]
        if methods & {"form", "sorm", "is"}:
            pms = [
                PositionModel(sm, tol, p, q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i])
                for p, i in zip(pos, idx, strict=True)
            ]
            for name in ra.nonlinear_names(tr):
                lo, up = limits[name]
                form_e, sorm_e, is_e = [], [], []
                for j, pm in enumerate(pms):
                    res = ra.form_at(pm, name, lo[j], up[j], with_sorm="sorm" in methods)
                    form_e.append(res[0])
                    if "sorm" in methods:
                        sorm_e.append(res[1])
                    if "is" in methods:
                        is_e.append(
                            ra.importance_sampling_at(
                                pm, name, lo[j], up[j], n_samples=args.samples, seed=args.seed
                            )
                        )
                for key, ests in (("form", form_e), ("sorm", sorm_e), ("is", is_e)):
                    if ests:
                        d, m = _entry(ests)
                        out[name][f"reliability_{key}"] = d
                        out[name][f"min_{key}"] = m
                worst = min(form_e, key=lambda e: e.reliability)
                out[name]["importance_form"] = {
                    tol.variables[i].name: float(worst.importance[i])
                    for i in range(len(tol.variables))
                }
        if "mc" in methods:
            t0 = time.perf_counter()
            mc, samples = ra.monte_carlo_at(
                sm.spec,  # parsed: a suspension built from a hardpoint table has no file
                tol,
                pos,
                limits,
                options=sampling_from_args(args, n_samples=args.samples, seed=args.seed),
                mode=sm.mode,
                guesses=[(sens.sweep.q[i], sens.sweep.lam[i]) for i in idx],
                return_samples=True,
            )
            dt = time.perf_counter() - t0
            used = next(iter(mc.values()))[0].n_samples if mc else args.samples
            out["mc_solves_per_second"] = used * len(pos) / dt
            cap = _sampled_capability(samples)
            for name, ests in mc.items():
                d, m = _entry(ests)
                d.update(_design_entry(ests[0]))
                ch = CHARACTERISTICS[name]
                d["mean_" + ch.unit] = [_num(e.details["mean"] * ch.factor) for e in ests]
                d["mean_ci_" + ch.unit] = [
                    [_num(v * ch.factor) for v in e.details["mean_ci"]] for e in ests
                ]
                out[name]["reliability_mc"] = d
                out[name]["min_mc"] = m
                if name in cap:
                    rows = cap[name]
                    out[name]["cpk_mc"] = [_num(r.cpk) for r in rows]
                    out[name]["cpk_mc_ci"] = [
                        [_num(r.capability.cpk_low), _num(r.capability.cpk_high)] for r in rows
                    ]
                    j = [e.travel for e in ests].index(ests_min(ests).travel)
                    m["cpk"] = _num(rows[j].cpk)
            grid = travel[:: max(1, travel.size // 35)]
            names = ra.nonlinear_names(tr)
            full = {n: np.interp(grid, travel, tr[n].nominal) for n in names}
            wl = {n: (full[n] - tr[n].band, full[n] + tr[n].band) for n in names}
            whole = ra.whole_travel_monte_carlo(
                sm.spec,  # parsed: a suspension built from a hardpoint table has no file
                tol,
                grid,
                wl,
                options=sampling_from_args(args, n_samples=args.whole_samples, seed=args.seed + 1),
                mode=sm.mode,
            )
            for name, e in whole.items():
                out[name]["whole_travel_mc"] = {
                    **e.sampled_dict(),
                    "failed_samples": e.failed_samples,
                    "grid_mm": (grid * 1e3).tolist(),
                    **_design_entry(e),
                }
    if "sobol" in methods:
        _sobol(out, tr, sm, tol, sens, args)
    if not args.relative:
        for name, e in ra.whole_travel_linear(sens, tr, seed=args.seed).items():
            out[name]["whole_travel_linear"] = e.sampled_dict()
    return out, samples


def _design_entry(e: ra.PointEstimate) -> dict:
    """The sampling design of a Monte Carlo estimate and how its interval was made."""
    if "design" not in e.details:
        return {"design": "random", "ci_method": "clopper-pearson"}
    return {
        "design": e.details["design"],
        "replicates": e.details["replicates"],
        "per_replicate": e.details["per_replicate"],
        "ci_method": e.details["ci_method"],
    }


def _design_label(entry: dict) -> str:
    """`` (lhs, 16 x 125)`` for a Monte Carlo entry with a design, else empty."""
    if entry.get("design", "random") == "random":
        return ""
    return f" ({entry['design']}, {entry['replicates']} x {entry['per_replicate']})"


def ests_min(ests: list[ra.PointEstimate]) -> ra.PointEstimate:
    """The estimate with the lowest reliability (as ``min_<method>``; no number: last)."""
    return min(ests, key=lambda e: e.reliability if np.isfinite(e.reliability) else np.inf)


def _sampled_capability(samples) -> dict:
    """Sampled Cp/Cpk (``quality.sampled_capability``); none where fewer than two samples
    assembled."""
    try:
        return sampled_capability(samples)
    except ModelError:
        return {}


def _sobol(out: dict, tr: dict, sm, tol: ToleranceSpec, sens, args: argparse.Namespace) -> None:
    """First-order and total Sobol indices of each limited characteristic at its worst MVFO
    position (characteristics sharing a position share the samples)."""
    at: dict[int, list[str]] = {}
    for name in ra.nonlinear_names(tr):
        at.setdefault(tr[name].min_index, []).append(name)
    for i, names in sorted(at.items()):
        pm = PositionModel(
            sm, tol, float(args.travel[i]), q_guess=sens.sweep.q[i], lam_guess=sens.sweep.lam[i]
        )
        res = sobol_at(
            pm,
            names,
            n=args.samples,
            seed=args.seed,
            workers=args.workers,
            scheduler=getattr(args, "scheduler", None),
        )
        for name, r in res.items():
            out[name]["sobol_first"] = dict(r.first)
            out[name]["sobol_total"] = dict(r.total)
            out[name]["sobol_ci"] = {
                "first": {k: list(v) for k, v in r.first_ci.items()},
                "total": {k: list(v) for k, v in r.total_ci.items()},
                "confidence": r.confidence,
            }
            out[name]["sobol"] = {
                "travel_mm": r.travel * 1e3,
                "base_samples": r.n_base,
                "evaluations": r.n_evaluations,
                "design": r.design,
                "seed": args.seed,
            }


def _cmd_reliability(args: argparse.Namespace) -> int:
    if args.axle is not None:
        return _cmd_axle(args)
    refuse_axle_options(args)
    out, samples = _run(args)
    if getattr(args, "samples_out", None) is not None:  # files first
        write_samples(args.samples_out, samples)
    if args.json is not None:
        write_json(args.json, out)
    print(
        f"# reliability over {len(out['travel_mm'])} positions, {out['mode']} mode, "
        f"{'relative' if out['relative'] else 'absolute'} bands; methods: "
        f"{', '.join(out['methods'])}"
    )
    for name in ("toe", "camber", "caster"):
        if name not in out:
            continue
        d = out[name]
        unit = CHARACTERISTICS[name].unit
        line = (
            f"{name:>7}: band +-{d['band_' + unit_key(unit)]:.3g} {unit}; MVFO min "
            f"{d['min_mvfo']['value']:.4f} at {d['min_mvfo']['travel_mm']:+.0f} mm"
        )
        for key in ("form", "sorm", "is", "mc"):
            if f"min_{key}" in d:
                m = d[f"min_{key}"]
                ci = f" [{m['ci'][0]:.4f}, {m['ci'][1]:.4f}]" if "ci" in m else ""
                val = "n/a" if m["value"] is None else f"{m['value']:.4f}"
                flag = "" if m.get("converged", True) else " (NOT converged)"
                if m.get("failed_samples"):
                    flag += f" ({m['failed_samples']} samples did not assemble: outside)"
                how = _design_label(d.get(f"reliability_{key}", {}))
                line += f"; {key.upper()}{how} {val}{ci}{flag} at {m['travel_mm']:+.0f} mm"
        if "paper_min" in d:
            line += (
                f"   (paper: {d['paper_min']['value']:.3f} at "
                f"{d['paper_min']['travel_mm']:+.0f} mm)"
            )
        print(line)
        if "whole_travel_mc" in d:
            w = d["whole_travel_mc"]
            print(
                f"         whole travel (nonlinear MC{_design_label(w)}, {w['samples']} sweeps): "
                f"{w['value']:.4f} [{w['ci'][0]:.4f}, {w['ci'][1]:.4f}]"
                + (
                    f" ({w['failed_samples']} sweeps did not assemble: outside)"
                    if w.get("failed_samples")
                    else ""
                )
            )
        if "whole_travel_linear" in d:
            w = d["whole_travel_linear"]
            print(
                f"         whole travel (first-order model, {w['samples']} samples): "
                f"{w['value']:.4f}"
            )
        top = sorted(d["importance_mvfo"].items(), key=lambda kv: -kv[1])[:3]
        print(
            "         top tolerances at the minimum: " + ", ".join(f"{k} {v:.1%}" for k, v in top)
        )
    print_quality_table(out)
    print_sobol_table(out)
    if "mc_solves_per_second" in out:
        print(f"# Monte Carlo: {out['mc_solves_per_second']:.0f} equilibrium solves per second")
    for f in (getattr(args, "samples_out", None), args.json):
        if f is not None:
            print(f"# wrote {f}")
    return 0


def _cmd_axle(args: argparse.Namespace) -> int:
    """``reliability --axle``: the axle specifications (:mod:`macpherson.axle.reliability`)."""
    from macpherson.axle.description import load_axle
    from macpherson.axle.reliability import axle_reliability_summary
    from macpherson.axle.tolerances import load_axle_tolerances, select_axle_variables

    refuse_corner_options(args)
    spec = load_axle(args.axle or None)
    atol = load_axle_tolerances(spec, args.tolerances, side_correlation=args.side_correlation)
    atol = select_axle_variables(atol, only=args.only, exclude=args.exclude)
    mc = args.method == "mc"
    sampling = sampling_from_args(args, n_samples=args.samples, seed=args.seed) if mc else None
    mode = "kinematic" if args.kinematic else "compliant"
    kw = {"mode": mode, "bar": not args.no_arb, "roll": args.roll, "seed": args.seed}
    out = axle_reliability_summary(
        spec, atol, args.travel, method=args.method, sampling=sampling, **kw
    )
    if args.json is not None:
        write_json(args.json, out)
    print_axle_reliability(out, wrote=args.json)
    return 0
