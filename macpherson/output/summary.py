"""What the study found, as data: its warnings, its findings (one sentence each) and the
``study.json`` summary of every number of the report."""

from __future__ import annotations

import numpy as np

from macpherson.analysis.study import StudyResult, allocation_warnings
from macpherson.exceptions import ModelError
from macpherson.output import paper

__all__ = ["report_warnings", "findings", "quality_summary", "sobol_summary", "study_summary"]


def report_warnings(r: StudyResult) -> list[str]:
    """The sweeps' physical-check warnings and the Monte Carlo samples that did not
    assemble (counted as outside the specification)."""
    out = [f"{mode} sweep: {w}" for mode, sw in r.sweeps.items() for w in sw.warnings]
    tol = getattr(r, "tolerances", None)  # (a bare namespace in the warnings' tests)
    out += allocation_warnings(tol) if tol is not None else []
    runs = [("initial design", r.initial_mc, r.initial_whole)]
    runs += [(f"{k} optimum", o.mc, {}) for k, o in r.optima.items()]
    for label, mc, whole in runs:
        for name, ests in mc.items():
            for e in ests:
                if e.failed_samples:
                    out.append(
                        f"{label}, {name}: {e.failed_samples} of {e.n_samples} Monte Carlo "
                        f"samples at {e.travel * 1e3:+.0f} mm did not assemble (counted as "
                        "outside the specification)"
                    )
        for name, e in whole.items():
            if e.failed_samples:
                out.append(
                    f"{label}, {name}: {e.failed_samples} of {e.n_samples} whole-travel sweeps "
                    "did not assemble (counted as outside the specification)"
                )
    return out


def findings(r: StudyResult) -> list[str]:
    """The report's findings, one sentence each: its warnings, then each characteristic's
    minimum reliability (MVFO, Monte Carlo, the paper's) and dominant tolerances."""
    lines = [f"Warning: {w}." for w in report_warnings(r)]
    for name, tr in r.initial.items():
        top = np.argsort(-tr.importance[tr.min_index])[:3]
        tops = ", ".join(
            f"{r.tolerances.names[i]} ({tr.importance[tr.min_index][i]:.0%})" for i in top
        )
        mc = min(r.initial_mc.get(name, []), key=lambda e: e.reliability, default=None)
        mc_txt = (
            f"; nonlinear Monte Carlo {mc.reliability:.4f} [{mc.ci[0]:.4f}, "
            f"{mc.ci[1]:.4f}] at {mc.travel * 1e3:+.0f} mm"
            if mc
            else ""
        )
        pap = paper.MIN_RELIABILITY.get(name) if r.tolerances.paper_reference else None
        pap_txt = f" (paper: {pap[0]:.3f} at {pap[1]:+.0f} mm)" if pap else ""
        lines.append(
            f"{name}: minimum MVFO reliability {tr.min_value:.4f} at "
            f"{tr.min_travel * 1e3:+.0f} mm{pap_txt}{mc_txt}; dominant tolerances: "
            f"{tops}."
        )
    return lines


def quality_summary(tr, samples) -> dict:
    """ppm and Cpk of one characteristic at its worst position (study.json): first order
    (MVFO) and, where the Monte Carlo check sampled that position, from the samples (ppm with
    its 95 % Clopper-Pearson interval, failed samples outside; Cp/Cpk of the samples that
    assembled with their chi-square / Bissell intervals)."""
    from macpherson.analysis.quality import sampled_capability

    i = tr.min_index
    out: dict = {
        "travel_mm": tr.min_travel * 1e3,
        "first_order": {
            "ppm": float(tr.ppm[i]),
            "cp": float(tr.cp[i]),
            "cpk": float(tr.cpk[i]),
        },
        "sampled": None,
    }
    if samples is None or tr.name not in samples.names:
        return out
    j = int(np.argmin(np.abs(np.asarray(samples.positions) - tr.min_travel)))
    if abs(samples.positions[j] - tr.min_travel) > 1e-9:
        return out
    try:
        q = sampled_capability(samples)[tr.name][j]
    except ModelError:  # too few samples assembled for a capability
        return out
    c = q.capability
    out["sampled"] = {
        "ppm": q.ppm,
        "ppm_ci": [q.ppm_low, q.ppm_high],
        "cp": c.cp,
        "cp_ci": [c.cp_low, c.cp_high],
        "cpk": c.cpk,
        "cpk_ci": [c.cpk_low, c.cpk_high],
        "samples": q.n_samples,
        "failed_samples": q.failed_samples,
    }
    return out


def sobol_summary(so) -> dict:
    """The Sobol indices of one characteristic as JSON-ready data (study.json)."""
    return {
        "travel_mm": so.travel * 1e3,
        "first": dict(so.first),
        "total": dict(so.total),
        "first_ci": {k: list(v) for k, v in so.first_ci.items()},
        "total_ci": {k: list(v) for k, v in so.total_ci.items()},
        "confidence": so.confidence,
        "base_samples": so.n_base,
        "evaluations": so.n_evaluations,
        "design": so.design,
    }


def study_summary(r: StudyResult) -> dict:
    """Every number of the report as JSON-ready data: the contents of ``study.json``."""
    out: dict = {
        "suspension": r.spec.path,
        "tolerances": r.tolerances.path,
        "travel_mm": (r.sensitivity.travel * 1e3).tolist(),
        "target": r.options.target,
        "cost_cap_ratio": r.options.cost_cap_ratio,
        "timings_s": r.timings,
        "variables": r.tolerances.names,
        "warnings": report_warnings(r),
    }
    for name, tr in r.initial.items():
        d = {
            "reliability_mvfo": tr.reliability.tolist(),
            "min_mvfo": {"value": tr.min_value, "travel_mm": tr.min_travel * 1e3},
            "min_form": [
                {"value": e.reliability, "travel_mm": e.travel * 1e3, "converged": e.converged}
                for e in r.initial_form.get(name, [])
            ],
            "mc": [
                {
                    "value": e.reliability,
                    "ci": list(e.ci),
                    "travel_mm": e.travel * 1e3,
                    "samples": e.n_samples,
                    "failed_samples": e.failed_samples,
                }
                for e in r.initial_mc.get(name, [])
            ],
            "importance_mvfo": dict(
                zip(r.tolerances.names, tr.importance[tr.min_index].tolist(), strict=True)
            ),
            "quality": quality_summary(tr, r.initial_samples),
        }
        if name in r.sobol:
            d["sobol"] = {**sobol_summary(r.sobol[name]), "seed": r.options.seed}
        if name in r.initial_whole:
            e = r.initial_whole[name]
            d["whole_travel_mc"] = {
                "value": e.reliability,
                "ci": list(e.ci),
                "samples": e.n_samples,
                "failed_samples": e.failed_samples,
            }
        if name in r.initial_whole_linear:
            e = r.initial_whole_linear[name]
            d["whole_travel_linear"] = {"value": e.reliability, "samples": e.n_samples}
        if r.tolerances.paper_reference and name in paper.MIN_RELIABILITY:
            v, s = paper.MIN_RELIABILITY[name]
            d["paper_min"] = {"value": v, "travel_mm": s}
        out[name] = d
    for key, o in r.optima.items():
        a = o.allocation
        out[f"optimum_{key}"] = {
            "success": a.success,
            "message": a.message,
            "cost_initial": a.cost_initial,
            "cost_optimal": a.cost_optimal,
            "cost_cap": a.cost_cap,
            "tolerances": dict(zip(r.tolerances.names, a.T_opt.tolist(), strict=True)),
            "min_reliability_mvfo": dict(
                zip(a.response_names, a.min_reliability_optimal.tolist(), strict=True)
            ),
            "mc": {
                n: [
                    {
                        "value": e.reliability,
                        "ci": list(e.ci),
                        "travel_mm": e.travel * 1e3,
                        "failed_samples": e.failed_samples,
                    }
                    for e in ests
                ]
                for n, ests in o.mc.items()
            },
            "quality": {n: quality_summary(tr, o.samples) for n, tr in o.mvfo.items()},
            "history": [
                {
                    "iteration": h.iteration,
                    "objective": h.objective,
                    "cost": h.cost,
                    "min_reliability": h.min_reliability.tolist(),
                }
                for h in a.history
            ],
        }
    out["kc_summary"] = [
        {"characteristic": n, "value": v, "unit": u, "sign": sg} for n, v, u, sg in r.kc
    ]
    return out
