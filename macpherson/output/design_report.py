"""Outputs of ``macpherson design``: the result as JSON-ready data, and the report folder
(``report.md``, ``design.json``, ``fig_curves.png``, ``fig_reliability.png``,
``fig_history.png``, ``viewer.html``): curves before/after with the target bands, reliability
before/after, the hardpoint moves and the tolerances, and the optimal design in the offline
3-D viewer with the initial geometry as a translucent ghost (node
``suspension/geometry_ghosts/initial``)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from macpherson.analysis.design import DesignPoint, DesignResult  # noqa: E402
from macpherson.characteristics.features import CHARACTERISTICS  # noqa: E402
from macpherson.output.io import write_json, write_text_atomic  # noqa: E402

__all__ = [
    "DESIGN_ARTEFACTS",
    "INITIAL_GHOST",
    "design_summary",
    "point_summary",
    "write_design_report",
    "write_design_viewer",
]

#: Files of a design report folder.
DESIGN_ARTEFACTS = (
    "report.md",
    "design.json",
    "fig_curves.png",
    "fig_reliability.png",
    "fig_history.png",
    "viewer.html",
)
#: Name of the initial geometry's ghost in ``viewer.html``.
INITIAL_GHOST = "initial"


def point_summary(p: DesignPoint, *, variables, tolerances: bool) -> dict:
    """One design as JSON-ready data (mm, deg, the characteristics' units)."""
    out = {
        "objective": p.objective,
        "targets_rms": dict(p.targets),
        "min_reliability": {
            n: {"value": v, "travel_mm": x} for n, (v, x) in p.min_reliability.items()
        },
        "moves_mm": {k: float(m) for k, m in zip(variables, p.moves_mm, strict=True)},
        "hardpoints_mm": {k: list(v) for k, v in p.hardpoints_mm.items()},
        "cost": p.cost,
        "curves": {
            CHARACTERISTICS[n].key: [float(v) for v in vals] for n, vals in p.curves.items()
        },
    }
    if p.rack_reliability:  # [[rack_reliability]] tables: MVFO minima over rack travel
        out["min_rack_reliability"] = {
            k: {"value": v, "rack_mm": x} for k, (v, x) in p.rack_reliability.items()
        }
    if p.rack_curves:  # steer-range targets, at their rack positions
        out["rack_curves"] = {k: [float(v) for v in vals] for k, vals in p.rack_curves.items()}
    if tolerances:
        out["tolerances"] = dict(p.tolerances)
    return out


def design_summary(r: DesignResult) -> dict:
    """The ``--json`` document: ``initial``, ``optimal``, ``history`` and the status."""
    pr = r.problem
    kw = {"variables": pr.variables, "tolerances": pr.optimize_tolerances}
    return {
        "problem": pr.path,
        "status": r.status,
        "message": r.message,
        "binding_constraint": r.binding or None,
        "variables": list(pr.variables),
        "reliability_target": pr.reliability_target,
        "cost_cap": r.cost_cap,
        "second_order": r.second_order,
        "notes": list(r.notes),
        "travel_mm": [float(x) for x in pr.travel_mm],
        "initial": point_summary(r.initial, **kw),
        "optimal": point_summary(r.optimal, **kw),
        "history": [dict(h) for h in r.history],
        "timings_s": dict(r.timings),
    }


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _fig_curves(r: DesignResult) -> bytes:
    pr = r.problem
    targets = tuple(t for t in pr.targets if t.axis == "travel")
    rack = [(k, t) for k, t in enumerate(pr.targets) if t.axis == "rack"]
    names = list(dict.fromkeys([t.characteristic for t in targets] + list(r.initial.curves)))
    n = len(names) + len(rack)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
    x = pr.travel_mm
    zero = int(np.argmin(np.abs(x)))
    for ax, (k, t) in zip(axes[0][len(names) :], rack, strict=True):  # steer-range targets
        key = f"{t.characteristic} #{k + 1}"
        for p, style, label in ((r.initial, "--", "initial"), (r.optimal, "-", "optimal")):
            ax.plot(t.travel_mm, p.rack_curves[key], style, label=label)
        if t.kind == "band":
            ax.fill_between(t.travel_mm, t.data[0], t.data[1], alpha=0.15, color="tab:green")
        else:
            ax.plot(t.travel_mm, t.reference(), ":", color="tab:green", label="target")
        ax.set_xlabel(f"rack travel [mm] (wheel travel {t.wheel_travel_mm:+g} mm)")
        ax.set_ylabel(f"{t.characteristic}{' change' if t.change else ''} [{t.unit}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax, name in zip(axes[0][: len(names)], names, strict=True):
        ch = CHARACTERISTICS[name]
        rel = any(t.change for t in targets if t.characteristic == name)
        for p, style, label in ((r.initial, "--", "initial"), (r.optimal, "-", "optimal")):
            y = np.asarray(p.curves[name])
            ax.plot(x, y - y[zero] if rel else y, style, label=label)
        for t in targets:
            if t.characteristic != name:
                continue
            if t.kind == "band":
                ax.fill_between(
                    t.travel_mm,
                    t.data[0],
                    t.data[1],
                    alpha=0.15,
                    color="tab:green",
                    label="target band",
                )
            else:
                ax.plot(t.travel_mm, t.reference(), ":", color="tab:green", label="target")
        ax.set_xlabel("wheel travel [mm]")
        ax.set_ylabel(f"{name}{' change' if rel else ''} [{ch.unit}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Characteristics before and after the geometry optimization")
    fig.tight_layout()
    return _png(fig)


def _fig_reliability(r: DesignResult) -> bytes:
    pr = r.problem
    names = list(r.initial.reliability)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        for p, style, label in ((r.initial, "--o", "initial"), (r.optimal, "-o", "optimal")):
            ppm = np.maximum(1e6 * (1.0 - np.asarray(p.reliability[name])), 1e-3)
            ax.semilogy(pr.travel_mm, ppm, style, ms=3, label=label)
        ax.axhline(
            1e6 * (1 - pr.reliability_target),
            color="tab:red",
            lw=1,
            label=f"target {pr.reliability_target}",
        )
        ax.set_xlabel("wheel travel [mm]")
        ax.set_ylabel(f"{name}: ppm outside the band (MVFO)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _png(fig)


def _fig_history(r: DesignResult) -> bytes:
    fig, ax = plt.subplots(figsize=(5, 3.4))
    it = [h["iteration"] for h in r.history]
    ax.semilogy(it, [max(h["objective"], 1e-300) for h in r.history], "-o", ms=3)
    ax.set_xlabel("SLSQP iteration")
    ax.set_ylabel("objective")
    ax.grid(alpha=0.3, which="both")
    return _png(fig)


def _md_table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _markdown(r: DesignResult) -> str:
    pr = r.problem
    moved = {c.hardpoint for c in pr.coordinates}
    rows = []
    for hp in sorted(moved):
        a, b = r.initial.hardpoints_mm[hp], r.optimal.hardpoints_mm[hp]
        rows.append(
            [hp]
            + [f"{x:.3f}" for x in a]
            + [f"{x:.3f}" for x in b]
            + [f"{y - x:+.3f}" for x, y in zip(a, b, strict=True)]
        )
    moves = _md_table(["hardpoint", "x0", "y0", "z0", "x", "y", "z", "dx", "dy", "dz"], rows)
    pts = (r.initial, r.optimal)
    rel_rows = [
        [
            n,
            f"{r.initial.min_reliability[n][0]:.6f} at {r.initial.min_reliability[n][1]:+g} mm",
            f"{r.optimal.min_reliability[n][0]:.6f} at {r.optimal.min_reliability[n][1]:+g} mm",
        ]
        for n in r.initial.min_reliability
    ] + [
        [f"{k} (rack, MVFO)"]
        + [f"{v:.6f} at rack {x:+g} mm" for v, x in (p.rack_reliability[k] for p in pts)]
        for k in r.initial.rack_reliability
    ]
    tgt_rows = [
        [k, f"{v:.6g}", f"{r.optimal.targets[k]:.6g}"] for k, v in r.initial.targets.items()
    ]
    parts = [
        f"# Geometry design: {pr.path}",
        "",
        f"Status: **{r.status}**. {r.message}",
        "",
        f"Objective: {r.initial.objective:.6g} (initial) -> {r.optimal.objective:.6g} (optimal).",
        "",
        "## Targets (RMS deviation, the characteristic's unit)",
        "",
        _md_table(["target", "initial", "optimal"], tgt_rows) if tgt_rows else "(none)",
        "",
        f"## Minimum reliability over the travel (target {pr.reliability_target}; "
        + ", ".join(f"{n}: {pr.method_of(n).upper()}" for n in r.initial.min_reliability)
        + ")",
        "",
        _md_table(["characteristic", "initial", "optimal"], rel_rows),
        "",
        "## Hardpoint moves (mm, vehicle frame: x rearward, y outboard, z up)",
        "",
        moves,
        "",
    ]
    if pr.optimize_tolerances:
        tol_rows = [
            [k, f"{v:.4g}", f"{r.optimal.tolerances[k]:.4g}"]
            for k, v in r.initial.tolerances.items()
        ]
        parts += [
            f"## Tolerances (file units; cost {r.initial.cost:.4f} -> {r.optimal.cost:.4f}, "
            f"cap {r.cost_cap:.4f})",
            "",
            _md_table(["variable", "initial", "optimal"], tol_rows),
            "",
        ]
    how = (
        "second-order design sensitivities by direct differentiation of eq. 15"
        if r.second_order == "exact"
        else "central differences of the exact first-order sensitivities"
    )
    parts += [
        f"Gradients: objective exact (eq. 15); reliability constraints with respect to the "
        f"hardpoints from {how} (docs/geometry-design.md)."
        + "".join(f" Note: {n}." for n in r.notes),
        "",
        "![curves](fig_curves.png)",
        "",
        "![reliability](fig_reliability.png)",
        "",
        "![history](fig_history.png)",
        "",
        "3-D view: [viewer.html](viewer.html) (offline): the optimal design over the travel, "
        "the initial geometry as a translucent ghost.",
        "",
    ]
    return "\n".join(parts)


def write_design_report(r: DesignResult, out_dir: str | Path) -> list[Path]:
    """Write the report folder (each file atomically); returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = {
        "fig_curves.png": _fig_curves(r),
        "fig_reliability.png": _fig_reliability(r),
        "fig_history.png": _fig_history(r),
    }
    text = _markdown(r)
    written = [write_json(out / "design.json", design_summary(r))]
    written += [write_text_atomic(out / k, v) for k, v in figs.items()]
    written.append(write_design_viewer(r, out / "viewer.html"))
    written.append(write_text_atomic(out / "report.md", text))
    return written


def write_design_viewer(r: DesignResult, path: str | Path) -> Path:
    """The offline 3-D viewer page of the optimal design swept over the problem's travel
    (its mode), with the initial geometry as a translucent ghost moving over the same
    travel (:mod:`macpherson.viewer.geometry_ghost`); written whole or not at all."""
    from macpherson.analysis.design import design_spec
    from macpherson.model.model import build_model
    from macpherson.solve.sweep import sweep
    from macpherson.viewer import export_html

    travel = np.asarray(r.problem.travel_mm) * 1e-3
    models = {}
    for key, p in (("initial", r.initial), ("optimal", r.optimal)):
        spec, _ = design_spec(r.problem, p)
        sm = build_model(spec, mode=r.problem.mode)
        models[key] = (sm, sweep(sm, travel))
    sm, res = models["optimal"]
    return export_html(
        path,
        sm,
        res,
        geometry_ghosts={INITIAL_GHOST: models["initial"]},
        title=f"{sm.spec.name}: optimal design ({r.status}) with the initial geometry as a "
        "translucent ghost",
    )
