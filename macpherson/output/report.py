"""The study's report: figures (PNG), tables, ``report.md``, a self-contained ``report.html``,
the numbers as JSON and CSV, and the static 3-D viewer. The folder is one consistent set: it is
written into a temporary folder beside the target, which then takes the target's place, so an
interrupted run leaves the previous set or the new one, never a mixture (:func:`write_report`)."""

from __future__ import annotations

import base64
import html
import io
import json
import os
import secrets
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from macpherson.analysis.study import StudyResult, allocation_warnings  # noqa: E402
from macpherson.characteristics.registry import CHARACTERISTICS, column_key  # noqa: E402
from macpherson.exceptions import ModelError, OutputPathError  # noqa: E402
from macpherson.output import paper  # noqa: E402
from macpherson.output.io import (  # noqa: E402
    check_output_dir,
    sigint_deferred,
    write_csv,
    write_json,
    write_text_atomic,
)

__all__ = [
    "write_report",
    "check_report_dir",
    "table4",
    "table5",
    "ARTEFACTS",
    "TOLERANCE_FILES",
    "formulation",
    "optimal_tolerance_text",
]

LIMITED = ("toe", "camber", "caster")
FORMULATIONS = {"paper": "paper formulation (eq. 32-34)", "min_cost": "minimum cost"}
#: The same formulations named without the paper, for a study of another suspension.
OWN_FORMULATIONS = {
    "paper": "maximum reliability under a cost cap (eq. 32-34)",
    "min_cost": "minimum cost",
}
#: The optimized tolerances as tolerance files (the tolerance file's layout), per optimum.
TOLERANCE_FILES = {
    "min_cost": "optimal_min_cost.tolerances.toml",
    "paper": "optimal_paper.tolerances.toml",
}
#: Files the report folder always holds.
ARTEFACTS = (
    "report.html",
    "report.md",
    "study.json",
    "sweep.csv",
    "reliability.csv",
    "tolerances.csv",
    "fig_characteristics.png",
    "fig_reliability.png",
    "fig_history.png",
    "fig_importance.png",
    "fig_histograms.png",
    "viewer.html",
    *TOLERANCE_FILES.values(),
)


def _paper(r: StudyResult) -> bool:
    """Whether the study is on the paper's own files (``compare_with_paper = true``): only
    then are the paper's values, its figure and table numbers and "ours"/"paper" shown."""
    return bool(r.tolerances.paper_reference)


def formulation(r: StudyResult, key: str) -> str:
    """The name of the optimization ``key`` (``"paper"``, ``"min_cost"``) in this report."""
    return (FORMULATIONS if _paper(r) else OWN_FORMULATIONS)[key]


def _ref(r: StudyResult, text: str) -> str:
    """`` (paper Figs. 4-6)``-like references, for the paper's own files only."""
    return f" ({text})" if _paper(r) else ""


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _fig_characteristics(r: StudyResult) -> bytes:
    names = [n for n in LIMITED if any(lim.characteristic == n for lim in r.tolerances.limits)]
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    mm = r.sensitivity.travel * 1e3
    for ax, name in zip(axes[0], names, strict=True):
        ch = CHARACTERISTICS[name]
        y = r.sweeps["compliant"].values[name] * ch.factor
        band = r.tolerances.limit(name).band * ch.factor
        ax.fill_between(
            mm,
            y - band,
            y + band,
            color="tab:blue",
            alpha=0.15,
            label=f"limit band +-{band:g} {ch.unit}",
        )
        ax.plot(mm, y, color="tab:blue", label="compliant (nominal)")
        ax.plot(
            mm,
            r.sweeps["kinematic"].values[name] * ch.factor,
            "--",
            color="tab:gray",
            label="kinematic",
        )
        sd = r.initial[name].std * ch.factor
        ax.plot(mm, y + 3 * sd, ":", color="tab:red", lw=1, label="nominal +-3 sigma (MVFO)")
        ax.plot(mm, y - 3 * sd, ":", color="tab:red", lw=1)
        ax.set_xlabel("wheel travel [mm]")
        ax.set_ylabel(f"{name} [{ch.unit}] ({ch.sign})")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(
        "Characteristics over the travel with their limit bands" + _ref(r, "paper Figs. 4-6")
    )
    fig.tight_layout()
    return _png(fig)


#: ppm below which the reliability figure draws a value on its floor (log axis; 0 ppm, a
#: Monte Carlo run without a sample outside, has no place on it).
PPM_FLOOR = 1e-3


def _fig_reliability(r: StudyResult) -> bytes:
    """ppm outside the band, ``1e6 (1 - R)``, over the travel on a log axis, with the
    target's ``1e6 (1 - target)`` line (paper Figs. 7-12 drawn as a quality engineer reads
    them: whether an optimum clears the target is the distance below the line)."""
    names = list(r.initial)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    mm = r.sensitivity.travel * 1e3
    styles = {
        "initial": ("tab:red", "initial"),
        "paper": ("tab:green", formulation(r, "paper")),
        "min_cost": ("tab:blue", formulation(r, "min_cost")),
    }
    for ax, name in zip(axes[0], names, strict=True):
        curves = [("initial", r.initial[name], r.initial_mc.get(name, []))]
        curves += [(k, o.mvfo[name], o.mc.get(name, [])) for k, o in r.optima.items()]
        for key, tr, mc in curves:
            color, label = styles[key]
            ax.plot(mm, np.maximum(tr.ppm, PPM_FLOOR), color=color, label=f"{label} (MVFO)")
            for e in mc:
                lo, hi = (max(c, PPM_FLOOR) for c in e.ppm_ci)
                if e.ppm <= 0.0:  # no sample outside: only the upper bound is informative
                    ax.plot([e.travel * 1e3], [hi], "v", color=color, ms=5)
                    continue
                v = max(e.ppm, PPM_FLOOR)
                ax.errorbar(
                    [e.travel * 1e3],
                    [v],
                    yerr=[[v - lo], [hi - v]],
                    fmt="o",
                    color=color,
                    ms=4,
                    capsize=3,
                )
        if r.tolerances.paper_reference and name in paper.MIN_RELIABILITY:
            v, s = paper.MIN_RELIABILITY[name]
            ax.plot([s], [1e6 * (1 - v)], "kx", ms=8, label="paper, initial minimum")
        ax.axhline(
            1e6 * (1 - r.options.target),
            color="k",
            lw=0.8,
            ls="--",
            label=f"target ({1e6 * (1 - r.options.target):.4g} ppm)",
        )
        ax.set_yscale("log")
        ax.set_xlabel("wheel travel [mm]")
        ax.set_ylabel(f"ppm {name} outside its band")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle(
        "ppm outside the band, 1e6 (1 - R), over the travel, initial and optimal"
        + _ref(r, "paper Figs. 7-12")
        + "\ndots: nonlinear Monte Carlo with 95 % CI (v: none outside, the upper bound)"
        + f"; floor {PPM_FLOOR:g} ppm"
    )
    fig.tight_layout()
    return _png(fig)


QUALITY_HEAD = [
    "characteristic",
    "design",
    "worst position [mm]",
    "R (MVFO)",
    "ppm (MVFO)",
    "Cpk (MVFO)",
    "ppm (Monte Carlo, 95 % CI)",
]


QUALITY_NOTE = (
    "ppm: parts per million outside the band, 1e6 (1 - R); MVFO's from the two tails of the "
    "first-order normal characteristic; Cpk = min(U - mu, mu - L) / (3 sigma) of the same "
    "first-order distribution. The Monte Carlo column is the nonlinear estimate at that "
    "position, where one was sampled (a sample that does not assemble counts as outside)."
)


def _ppm_text(v: float) -> str:
    return f"{v:.0f}" if v >= 10 else f"{v:.3g}"


def quality_rows(r: StudyResult) -> list[list[str]]:
    """ppm and Cpk at each characteristic's worst position, initial and optimal designs
    (first order; the Monte Carlo estimate where one was sampled at that position)."""
    rows = []
    for name in r.initial:
        designs = [("initial", r.initial[name], r.initial_mc.get(name, []))]
        designs += [
            (formulation(r, k), o.mvfo[name], o.mc.get(name, [])) for k, o in r.optima.items()
        ]
        for label, tr, mc in designs:
            i = tr.min_index
            at = [e for e in mc if abs(e.travel - tr.min_travel) < 1e-9 and e.ci is not None]
            mc_text = (
                f"{_ppm_text(at[0].ppm)} [{_ppm_text(at[0].ppm_ci[0])}, "
                f"{_ppm_text(at[0].ppm_ci[1])}]"
                if at
                else ""
            )
            rows.append(
                [
                    name,
                    label,
                    f"{tr.min_travel * 1e3:+.0f}",
                    f"{tr.min_value:.4f}",
                    _ppm_text(float(tr.ppm[i])),
                    f"{float(tr.cpk[i]):.3f}",
                    mc_text,
                ]
            )
    return rows


SOBOL_HEAD = [
    "characteristic",
    "position [mm]",
    "variable",
    "MVFO variance share",
    "Sobol first-order (95 % CI)",
    "Sobol total (95 % CI)",
]

SOBOL_NOTE = (
    "Sobol indices of the initial design on the nonlinear model at each characteristic's "
    "worst position (first order: Saltelli 2010, total: Jansen; bootstrap intervals), beside "
    "the local MVFO variance shares; where they differ the characteristic is nonlinear in the "
    "tolerances over their range. The variables with the largest total index are listed."
)


def sobol_rows(r: StudyResult, top: int = 8) -> list[list[str]]:
    """The ``top`` variables by total Sobol index of each characteristic, with the MVFO
    variance share at the same position."""
    rows = []
    for name, so in r.sobol.items():
        tr = r.initial[name]
        share = dict(zip(r.tolerances.names, tr.importance[tr.min_index], strict=True))
        for v in sorted(so.total, key=lambda k: -so.total[k])[:top]:
            f, t = so.first_ci[v], so.total_ci[v]
            rows.append(
                [
                    name,
                    f"{so.travel * 1e3:+.0f}",
                    v,
                    f"{share[v]:.3f}" if v in share else "",
                    f"{so.first[v]:.3f} [{f[0]:.3f}, {f[1]:.3f}]",
                    f"{so.total[v]:.3f} [{t[0]:.3f}, {t[1]:.3f}]",
                ]
            )
    return rows


def _sobol_summary(so) -> dict:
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


def _fig_history(r: StudyResult) -> bytes:
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, key in zip(axes, ("paper", "min_cost"), strict=True):
        h = r.optima[key].allocation.history
        it = [x.iteration for x in h]
        obj = [x.objective for x in h]
        if key == "paper":
            ax.semilogy(it, np.maximum(obj, 1e-16), "o-", ms=3)
            ax.set_ylabel("performance index I(x), eq. 33")
        else:
            ax.plot(it, obj, "o-", ms=3)
            ax.set_ylabel("cost = sum w/T (file units)")
        ax.set_xlabel("iteration")
        ax.set_title(formulation(r, key), fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle("Optimization history" + _ref(r, "paper Fig. 13"))
    return _png(fig)


def _fig_importance(r: StudyResult, top: int = 10) -> bytes:
    names = list(r.initial)
    fig, axes = plt.subplots(1, len(names), figsize=(4.6 * len(names), 3.8), squeeze=False)
    var = r.tolerances.names
    for ax, name in zip(axes[0], names, strict=True):
        tr = r.initial[name]
        share = tr.importance[tr.min_index]
        order = np.argsort(share)[-top:]
        ax.barh([var[i] for i in order], share[order] * 100, color="tab:orange")
        ax.set_xlabel("share of variance at the minimum [%]")
        ax.set_title(f"{name} at {tr.min_travel * 1e3:+.0f} mm", fontsize=9)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(alpha=0.3, axis="x")
    fig.suptitle("Tolerance importance (MVFO variance shares, initial design)")
    fig.tight_layout()
    return _png(fig)


def _fig_histograms(r: StudyResult) -> bytes:
    """Histogram of each sampled characteristic at its worst position (initial design, file
    units) with the band limits, the nominal and the sampled ppm outside in the title."""
    s = r.initial_samples
    names = [n for n in r.initial if s is not None and n in s.names]
    fig, axes = plt.subplots(
        1, max(1, len(names)), figsize=(4.2 * max(1, len(names)), 3.4), squeeze=False
    )
    if not names:
        axes[0][0].text(0.5, 0.5, "no Monte Carlo samples", ha="center", va="center")
        axes[0][0].set_axis_off()
    for ax, name in zip(axes[0], names, strict=False):
        tr = r.initial[name]
        j = int(np.argmin(np.abs(np.asarray(s.positions) - tr.min_travel)))
        ch = CHARACTERISTICS.get(name)
        f, unit = (ch.factor, ch.unit) if ch is not None else (1.0, "SI")
        y = s.values(name, j)
        ok = np.isfinite(y)
        lo, up = s.limits[name][0][j] * f, s.limits[name][1][j] * f
        nominal = float(tr.nominal[tr.min_index]) * f
        ax.hist(y[ok] * f, bins=40, color="tab:gray", alpha=0.8)
        ax.axvline(lo, color="tab:red", lw=1.2, label="band limits")
        ax.axvline(up, color="tab:red", lw=1.2)
        ax.axvline(nominal, color="k", lw=1.0, ls="--", label="nominal")
        est = [e for e in r.initial_mc.get(name, []) if abs(e.travel - s.positions[j]) < 1e-9]
        ppm = _ppm_text(est[0].ppm) if est else "?"
        failed = int(np.count_nonzero(~ok))
        ax.set_title(
            f"{name} at {s.positions[j] * 1e3:+.0f} mm: {ppm} ppm outside"
            + (f" ({failed} not assembled)" if failed else ""),
            fontsize=9,
        )
        ax.set_xlabel(f"{name} [{unit}]")
        ax.set_ylabel("samples")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="best")
    n = s.n_samples if s is not None else 0
    fig.suptitle(
        f"Sampled characteristics at the worst position, initial design ({n} nonlinear "
        "Monte Carlo samples)"
    )
    fig.tight_layout()
    return _png(fig)


def table4(r: StudyResult) -> list[list[str]]:
    """Rows: quantity, ours initial, ours optimal (paper formulation), ours min-cost, paper
    initial, paper optimal."""
    p, m = r.optima["paper"].allocation, r.optima["min_cost"].allocation
    rows = [
        [
            "Cost (sum 1/T, file units)",
            f"{p.cost_initial:.3f}",
            f"{p.cost_optimal:.3f} ({(p.cost_optimal / p.cost_initial - 1) * 100:+.1f} %)",
            f"{m.cost_optimal:.3f} ({(m.cost_optimal / m.cost_initial - 1) * 100:+.1f} %)",
            f"{paper.TABLE4['cost'][0]}",
            f"{paper.TABLE4['cost'][1]} (-11.5 %)",
        ]
    ]
    for k, name in enumerate(p.response_names):
        pi, po = paper.TABLE4.get(name, ("", ""))
        rows.append(
            [
                f"Minimum reliability, {name}",
                f"{p.min_reliability_initial[k]:.4f}",
                f"{p.min_reliability_optimal[k]:.4f}",
                f"{m.min_reliability_optimal[k]:.4f}",
                f"{pi}",
                f"{po}",
            ]
        )
    return rows if r.tolerances.paper_reference else [row[:4] for row in rows]


def table5(r: StudyResult) -> list[list[str]]:
    """Rows: variable, unit, initial, optimal (paper formulation), optimal (min cost), change
    marks, paper initial, paper optimal."""
    p, m = r.optima["paper"].allocation, r.optima["min_cost"].allocation
    rows = []
    for i, v in enumerate(r.tolerances.variables):
        pi, po = paper.TABLE5.get(v.name, (None, None))

        def mark(new: float, old: float) -> str:
            return "tighter" if new < 0.995 * old else "looser" if new > 1.005 * old else "same"

        rows.append(
            [
                v.name,
                v.unit,
                f"{v.tolerance:g}",
                f"{p.T_opt[i]:.4g}",
                mark(p.T_opt[i], v.tolerance),
                f"{m.T_opt[i]:.4g}",
                mark(m.T_opt[i], v.tolerance),
                "" if pi is None else f"{pi:g}",
                "" if po is None else f"{po:g}",
                "" if po is None else mark(po, pi),
            ]
        )
    return rows if r.tolerances.paper_reference else [row[:7] for row in rows]


T4_HEAD = [
    "",
    "ours: initial",
    "ours: optimal (paper form.)",
    "ours: optimal (min cost)",
    "paper: initial",
    "paper: optimal",
]
T5_HEAD = [
    "variable",
    "unit",
    "initial",
    "optimal (paper form.)",
    "",
    "optimal (min cost)",
    "",
    "paper initial",
    "paper optimal",
    "paper change",
]


def _paper_cost(r: StudyResult) -> str:
    if not r.tolerances.paper_reference:
        return ""
    return " (the paper's own costs cannot be reproduced from the units of its Table 3)"


KC_HEAD = ["characteristic", "value", "unit", "sign convention"]


def _kc_rows(r: StudyResult) -> list[list[str]]:
    return [[name, f"{value:.4g}", unit, sign] for name, value, unit, sign in r.kc]


#: Table heads of a study on another suspension: no "ours", no paper columns.
OWN_T4_HEAD = ["", "initial", "optimal (max. reliability, cost cap)", "optimal (min cost)"]
OWN_T5_HEAD = [
    "variable",
    "unit",
    "initial",
    "optimal (max. reliability, cost cap)",
    "",
    "optimal (min cost)",
    "",
]


def t4_head(r: StudyResult) -> list[str]:
    return T4_HEAD if _paper(r) else OWN_T4_HEAD


def t5_head(r: StudyResult) -> list[str]:
    return T5_HEAD if _paper(r) else OWN_T5_HEAD


def table_title(r: StudyResult, number: int) -> str:
    """``"Table 4: cost and minimum reliability"`` (the paper's numbers only for its files)."""
    what = {4: "cost and minimum reliability", 5: "tolerances"}[number]
    return f"Table {number}: {what}" if _paper(r) else what[0].upper() + what[1:]


def _md_table(head: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(out)


def _html_table(head: list[str], rows: list[list[str]]) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join(
        "<tr>"
        + "".join(f'<td class="{html.escape(c)}">{html.escape(c)}</td>' for c in row)
        + "</tr>"
        for row in rows
    )
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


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


def _summary(r: StudyResult) -> dict:
    out: dict = {
        "suspension": r.spec.path,
        "tolerances": r.tolerances.path,
        "travel_mm": (r.sensitivity.travel * 1e3).tolist(),
        "target": r.options.target,
        "cost_cap_ratio": r.options.cost_cap_ratio,
        "timings_s": r.timings,
        "variables": r.tolerances.names,
        "warnings": _warnings(r),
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
            d["sobol"] = {**_sobol_summary(r.sobol[name]), "seed": r.options.seed}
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


def check_report_dir(out_dir: str | Path) -> Path:
    """Check, without touching anything, that ``out_dir`` can take a report: a new folder, or
    an existing one that holds nothing but report files (:data:`ARTEFACTS`), since the folder
    is replaced whole. Also refused: the current folder or one that contains it (it would be
    swapped away under the shell), and everything :func:`macpherson.output.io.check_output_dir`
    refuses.

    Returns:
        The folder that will be replaced, every symbolic link resolved.

    Raises:
        OutputPathError: the folder cannot take the report; the message says why.
    """
    target = check_output_dir(out_dir)
    if target.is_dir():
        cwd = Path.cwd().resolve()
        if cwd == target or target in cwd.parents:
            raise OutputPathError(
                "is the current folder or contains it; the report replaces its folder "
                "whole: name a folder beside it, e.g. --out ../study",
                path=str(out_dir),
            )
        foreign = sorted(p.name for p in target.iterdir() if p.name not in ARTEFACTS)
        if foreign:
            shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
            raise OutputPathError(
                f"holds {len(foreign)} file(s) the report does not write ({shown}); the "
                "report replaces its folder whole: choose another folder or empty this one",
                path=str(out_dir),
            )
    return target


def _swap_in(new: Path, target: Path) -> None:
    """Put the folder ``new`` in the place of ``target`` (renamed away, then removed)."""
    with sigint_deferred():  # not cut between the two renames
        if not target.exists():
            os.rename(new, target)
            return
        old = target.with_name(f".{target.name}.old-{secrets.token_hex(4)}")
        os.rename(target, old)
        try:
            os.rename(new, target)
        except BaseException:
            os.rename(old, target)
            raise
        shutil.rmtree(old, ignore_errors=True)


def write_report(r: StudyResult, out_dir: str | Path, *, viewer: bool = True) -> list[Path]:
    """Write every artefact of the study into ``out_dir``, replacing the folder whole.

    The files are written into a temporary folder beside ``out_dir`` (``.<name>.*.new``), which
    then takes its place: the previous folder is renamed away and removed. An interruption
    (an exception, ``KeyboardInterrupt``) leaves the previous folder as it was and no
    temporary folder. A symbolic link ``out_dir`` is kept: its target folder is replaced.
    Nothing outside ``out_dir`` is left behind.

    Args:
        r: The study.
        out_dir: Report folder (made, or replaced; see :func:`check_report_dir`).
        viewer: Also write the static 3-D viewer ``viewer.html``.

    Returns:
        The paths written, under ``out_dir`` as given.

    Raises:
        OutputPathError: ``out_dir`` cannot take the report (:func:`check_report_dir`), or a
            file cannot be written.
    """
    target = check_report_dir(out_dir)
    umask = os.umask(0)
    os.umask(umask)
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o777 & ~umask
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".new", dir=target.parent))
    except OSError as exc:
        raise OutputPathError(
            f"cannot make a folder beside it ({exc.strerror or exc})", path=str(out_dir)
        ) from None
    try:
        written = _write_set(r, tmp, viewer=viewer)
        os.chmod(tmp, mode)  # mkdtemp makes 0700
        _swap_in(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [Path(out_dir) / p.name for p in written]


def _write_set(r: StudyResult, out: Path, *, viewer: bool) -> list[Path]:
    """Write every artefact of the study into the (new, empty) folder ``out``."""
    written = []
    figs = {
        "fig_characteristics.png": _fig_characteristics(r),
        "fig_reliability.png": _fig_reliability(r),
        "fig_history.png": _fig_history(r),
        "fig_importance.png": _fig_importance(r),
        "fig_histograms.png": _fig_histograms(r),
    }
    for name, data in figs.items():
        written.append(write_text_atomic(out / name, data))
    written.append(write_json(out / "study.json", _summary(r)))
    sw = r.sweeps["compliant"]
    cols = [c for c in CHARACTERISTICS if c in sw.values]
    written.append(
        write_csv(
            out / "sweep.csv",
            ["travel_mm"]
            + [column_key(c) for c in cols]
            + [column_key(c, prefix="kinematic_") for c in cols],
            (
                [float(sw.travel[i] * 1e3)]
                + [float(sw.values[c][i] * CHARACTERISTICS[c].factor) for c in cols]
                + [
                    float(r.sweeps["kinematic"].values[c][i] * CHARACTERISTICS[c].factor)
                    for c in cols
                ]
                for i in range(sw.travel.size)
            ),
        )
    )
    head = ["travel_mm"]
    series = []
    for name in r.initial:
        head += [f"{name}_initial", f"{name}_paper_optimum", f"{name}_min_cost_optimum"]
        series += [
            r.initial[name].reliability,
            r.optima["paper"].mvfo[name].reliability,
            r.optima["min_cost"].mvfo[name].reliability,
        ]
    written.append(
        write_csv(
            out / "reliability.csv",
            head,
            (
                [float(sw.travel[i] * 1e3)] + [float(s[i]) for s in series]
                for i in range(sw.travel.size)
            ),
        )
    )
    written.append(write_csv(out / "tolerances.csv", t5_head(r), table5(r)))
    for key, name in TOLERANCE_FILES.items():
        written.append(write_text_atomic(out / name, optimal_tolerance_text(r, key)))
    if viewer:
        written.append(_write_viewer(r, out / "viewer.html"))
    t4, t5 = table4(r), table5(r)
    md = _markdown(r, t4, t5)
    written.append(write_text_atomic(out / "report.md", md))
    written.append(write_text_atomic(out / "report.html", _html(r, t4, t5, figs)))
    return written


#: Ghost deviations are drawn magnified by this factor (tolerance effects are sub-mm).
GHOST_SCALE = 10.0


def _write_viewer(r: StudyResult, path: Path) -> Path:
    """The static viewer of the compliant sweep with a tolerance envelope: ghost wheels at
    +-3 sigma of toe and camber (their MVFO most probable designs), deviations x10."""
    from macpherson.sensitivity.direct import build_sensitivity_model
    from macpherson.sensitivity.perturbed import design_sweep, envelope_designs
    from macpherson.viewer.viewer import export_html

    sm = build_sensitivity_model(r.spec, r.tolerances, mode="compliant")
    travel = r.sensitivity.travel
    ghosts = {
        label: design_sweep(sm, r.tolerances, travel, x)
        for label, x in envelope_designs(r.sensitivity).items()
    }
    nominal = r.sweeps["compliant"]
    return export_html(
        path,
        sm,
        nominal,
        ghosts=ghosts,
        ghost_scale=GHOST_SCALE,
        title=f"{r.spec.name}: compliant sweep with +-3 sigma toe/camber "
        f"ghosts (deviations x{GHOST_SCALE:g})",
    )


def _warnings(r: StudyResult) -> list[str]:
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


def _findings(r: StudyResult) -> list[str]:
    lines = [f"Warning: {w}." for w in _warnings(r)]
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


def _markdown(r: StudyResult, t4, t5) -> str:
    p, m = r.optima["paper"].allocation, r.optima["min_cost"].allocation
    parts = [
        f"# Reliability-based tolerance study: {r.spec.name}",
        "",
        f"Suspension `{r.spec.path}`, tolerances `{r.tolerances.path}`, "
        f"{r.sensitivity.travel.size} travel positions "
        f"({r.sensitivity.travel[0] * 1e3:+.0f} to {r.sensitivity.travel[-1] * 1e3:+.0f} mm), "
        f"target reliability {r.options.target} (sigma = T/{r.tolerances.sigma_rule:g}). "
        "Vehicle axes x rearward, y outboard, z up; toe-in, camber top-out, caster "
        "top-rearward positive. Limits are bands about the nominal curves, absolute angles.",
        "",
        "## Findings",
        "",
        *[f"- {line}" for line in _findings(r)],
        f"- {formulation(r, 'paper').capitalize()}: cost {p.cost_initial:.3f} -> "
        f"{p.cost_optimal:.3f} "
        f"(cap {p.cost_cap:.3f} = {r.options.cost_cap_ratio:.4f} of the initial cost), "
        f"I = {p.objective_optimal:.3g}; success: {p.success}.",
        f"- Minimum cost: {m.cost_initial:.3f} -> {m.cost_optimal:.3f} with every "
        f"reliability >= {r.options.target} at every position; success: {m.success}.",
        "",
        f"## {table_title(r, 4)}",
        "",
        _md_table(t4_head(r), t4),
        "",
        (
            "The paper's costs (775.34, 685.78) cannot be reproduced from the units of its "
            "Table 3 (sum of 1/T in those units is about 42.2); ours are in the tolerance file's "
            "units and the paper's cap is applied as a ratio of the initial cost."
            if r.tolerances.paper_reference
            else "Cost is the sum of weight/tolerance in the tolerance file's units; the cost "
            f"cap of the reliability maximization is {r.options.cost_cap_ratio:g} times the "
            "initial cost."
        ),
        "",
        f"## {table_title(r, 5)}",
        "",
        _md_table(t5_head(r), t5),
        "",
        "## ppm and Cpk at the worst position",
        "",
        _md_table(QUALITY_HEAD, quality_rows(r)),
        "",
        QUALITY_NOTE,
        "",
        *(
            [
                "## Sobol indices at the worst position",
                "",
                _md_table(SOBOL_HEAD, sobol_rows(r)),
                "",
                SOBOL_NOTE,
                "",
            ]
            if r.sobol
            else []
        ),
        "## K&C summary at the design position",
        "",
        _md_table(KC_HEAD, _kc_rows(r)),
        "",
        "## Figures",
        "",
        "![characteristics](fig_characteristics.png)",
        "![reliability](fig_reliability.png)",
        "![history](fig_history.png)",
        "![importance](fig_importance.png)",
        "![histograms](fig_histograms.png)",
        "",
        "3-D viewer of the travel sweep: [viewer.html](viewer.html) (offline).",
        "",
        "Optimized tolerances as tolerance files (use them with --tolerances): "
        + ", ".join(f"[{f}]({f}) ({formulation(r, k)})" for k, f in TOLERANCE_FILES.items())
        + ".",
        "",
        "Timings [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in r.timings.items()),
        "",
    ]
    return "\n".join(parts)


def _tolerance_links(r: StudyResult) -> str:
    return ", ".join(
        f'<a href="{f}">{f}</a> ({html.escape(formulation(r, k))})'
        for k, f in TOLERANCE_FILES.items()
    )


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")  # pragma: no cover - tomllib gives no other


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def optimal_tolerance_text(r: StudyResult, key: str) -> str:
    """The study's tolerance file with every ``tolerance`` replaced by the optimum ``key``'s
    (``"paper"``, ``"min_cost"``): the same suspension, nominals, limits and options, so it
    is read back (``--tolerances``) to the optimum's tolerances exactly."""
    data = r.tolerance_data
    if not data:
        raise ModelError("the study holds no tolerance file to write the optimum into")
    t_opt = r.optima[key].allocation.T_opt
    variables = data.get("variable", [])
    if len(variables) != len(t_opt):  # pragma: no cover - the study read this very file
        raise ModelError("the tolerance file and the optimum disagree on the variables")
    lines = [
        f"# Optimal tolerances ({formulation(r, key)}) of the study of {r.spec.name},",
        f"# written by macpherson study from {r.tolerances.path}; target reliability "
        f"{r.options.target}. Layout: docs/tolerances.md.",
        "",
    ]
    tables = {k: v for k, v in data.items() if isinstance(v, Mapping)}
    lines += [
        f"{_toml_key(k)} = {_toml_value(v)}"
        for k, v in data.items()
        if k != "variable" and k not in tables
    ]
    for name, table in tables.items():
        lines += ["", f"[{_toml_key(name)}]"]
        lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()]
    for v, t in zip(variables, t_opt, strict=True):
        entry = dict(v)
        entry["tolerance"] = float(t)
        lines += ["", "[[variable]]"]
        lines += [f"{_toml_key(k)} = {_toml_value(x)}" for k, x in entry.items()]
    return "\n".join(lines) + "\n"


def _html_sobol(r: StudyResult) -> str:
    if not r.sobol:
        return ""
    return (
        f"<h2>Sobol indices at the worst position</h2>{_html_table(SOBOL_HEAD, sobol_rows(r))}"
        f"\n<p>{html.escape(SOBOL_NOTE)}</p>\n"
    )


def _html(r: StudyResult, t4, t5, figs: dict[str, bytes]) -> str:
    imgs = "".join(
        f'<figure><img alt="{k}" src="data:image/png;base64,'
        f'{base64.b64encode(v).decode()}"/></figure>'
        for k, v in figs.items()
    )
    p, m = r.optima["paper"].allocation, r.optima["min_cost"].allocation
    findings = "".join(f"<li>{html.escape(x)}</li>" for x in _findings(r))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>Tolerance study: {html.escape(r.spec.name)}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 1400px; }}
table {{ border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }}
th, td {{ border: 1px solid #bbb; padding: 3px 8px; text-align: right; }}
th {{ background: #eee; }} td:first-child {{ text-align: left; }}
td.tighter {{ background: #fde2e2; }} td.looser {{ background: #e2f3e2; }}
img {{ max-width: 100%; }}
</style></head><body>
<h1>Reliability-based tolerance study: {html.escape(r.spec.name)}</h1>
<p>Suspension <code>{html.escape(r.spec.path)}</code>, tolerances
<code>{html.escape(r.tolerances.path)}</code>, {r.sensitivity.travel.size} travel positions,
target reliability {r.options.target} (sigma = T/{r.tolerances.sigma_rule:g}). Axes: x rearward,
y outboard, z up; toe-in, camber top-out, caster top-rearward positive.
<a href="viewer.html">Open the 3-D viewer of the sweep</a> (offline).</p>
<h2>Findings</h2><ul>{findings}
<li>{html.escape(formulation(r, "paper").capitalize())}: cost {p.cost_initial:.3f} &rarr;
{p.cost_optimal:.3f} (cap
{p.cost_cap:.3f}), I = {p.objective_optimal:.3g}.</li>
<li>Minimum cost: {m.cost_initial:.3f} &rarr; {m.cost_optimal:.3f}, every reliability &ge;
{r.options.target} at every position.</li></ul>
<h2>{table_title(r, 4)}</h2>{_html_table(t4_head(r), t4)}
<p>Cost is the sum of weight/tolerance in the tolerance file's units; the cost cap of the
{html.escape(formulation(r, "paper"))} is {r.options.cost_cap_ratio:.4g} times the initial
cost{_paper_cost(r)}.</p>
<p>Optimized tolerances as tolerance files: {_tolerance_links(r)}.</p>
<h2>{table_title(r, 5)} (red: tighter, green: looser)</h2>{_html_table(t5_head(r), t5)}
<h2>ppm and Cpk at the worst position</h2>{_html_table(QUALITY_HEAD, quality_rows(r))}
<p>{html.escape(QUALITY_NOTE)}</p>
{_html_sobol(r)}<h2>K&amp;C summary at the design position</h2>{_html_table(KC_HEAD, _kc_rows(r))}
<h2>Figures</h2>{imgs}
</body></html>
"""
