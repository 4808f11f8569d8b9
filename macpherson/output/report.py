"""The study's report folder: the figures (:mod:`~macpherson.output.figures`), the tables
(:mod:`~macpherson.output.tables`) in ``report.md`` and a self-contained ``report.html``, the
numbers as JSON (:mod:`~macpherson.output.summary`) and CSV, the optimized tolerance files
(:mod:`~macpherson.output.tolerance_files`) and the static 3-D viewer. The folder is one
consistent set: it is written into a temporary folder beside the target, which then takes the
target's place, so an interrupted run leaves the previous set or the new one, never a mixture
(:func:`write_report`)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from macpherson.analysis.study import StudyResult
from macpherson.axle.study import axle_summary
from macpherson.characteristics.registry import CHARACTERISTICS, column_key
from macpherson.output.axle_report import (
    AXLE_FIGURE,
    AXLE_JSON,
    axle_html,
    axle_markdown,
    fig_axle,
)
from macpherson.output.figures import figures
from macpherson.output.io import (
    check_replaced_dir,
    write_csv,
    write_dir_whole,
    write_json,
    write_text_atomic,
)
from macpherson.output.summary import findings, study_summary
from macpherson.output.tables import (
    KC_HEAD,
    QUALITY_HEAD,
    QUALITY_NOTE,
    SOBOL_HEAD,
    SOBOL_NOTE,
    formulation,
    html_table,
    kc_rows,
    md_table,
    paper_cost_note,
    quality_rows,
    sobol_rows,
    t4_head,
    t5_head,
    table4,
    table5,
    table_title,
)
from macpherson.output.tolerance_files import TOLERANCE_FILES, optimal_tolerance_text

__all__ = [
    "write_report",
    "check_report_dir",
    "ARTEFACTS",
    "AXLE_ARTEFACTS",
    "GHOST_SCALE",
    # the tables and tolerance files the report is made of, by their usual names here
    "table4",
    "table5",
    "t4_head",
    "t5_head",
    "table_title",
    "formulation",
    "TOLERANCE_FILES",
    "optimal_tolerance_text",
]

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
#: Files of the axle section (``write_report(..., axle=...)``).
AXLE_ARTEFACTS = (AXLE_JSON, AXLE_FIGURE)


def check_report_dir(out_dir: str | Path) -> Path:
    """Check, without touching anything, that ``out_dir`` can take a report: a new folder, or
    an existing one that holds nothing but report files (:data:`ARTEFACTS`), since the folder
    is replaced whole (:func:`macpherson.output.io.check_replaced_dir`).

    Returns:
        The folder that will be replaced, every symbolic link resolved.

    Raises:
        OutputPathError: the folder cannot take the report; the message says why.
    """
    return check_replaced_dir(out_dir, ARTEFACTS.__contains__, what="report")


def write_report(
    r: StudyResult, out_dir: str | Path, *, viewer: bool = True, axle=None
) -> list[Path]:
    """Write every artefact of the study into ``out_dir``, replacing the folder whole.

    The files are written into a temporary folder beside ``out_dir`` (``.<name>.*.new``), which
    then takes its place (:func:`macpherson.output.io.write_dir_whole`): an interruption leaves
    the previous folder as it was and no temporary folder; a symbolic link ``out_dir`` is
    kept. Nothing outside ``out_dir`` is left behind.

    Args:
        r: The study.
        out_dir: Report folder (made, or replaced; see :func:`check_report_dir`).
        viewer: Also write the static 3-D viewer ``viewer.html``.
        axle: An :class:`~macpherson.axle.study.AxleStudy`: the report gets its axle section
            (:mod:`macpherson.output.axle_report`: a table, ``fig_axle.png``, ``axle.json``).

    Returns:
        The paths written, under ``out_dir`` as given.

    Raises:
        OutputPathError: ``out_dir`` cannot take the report (:func:`check_report_dir`), or a
            file cannot be written.
    """
    return write_dir_whole(
        out_dir,
        lambda tmp: _write_set(r, tmp, viewer=viewer, axle=axle),
        (*ARTEFACTS, *AXLE_ARTEFACTS).__contains__,
        what="report",
    )


def _write_set(r: StudyResult, out: Path, *, viewer: bool, axle=None) -> list[Path]:
    """Write every artefact of the study into the (new, empty) folder ``out``."""
    written = []
    figs = figures(r)
    extra_md = extra_html = ""
    if axle is not None:
        figs[AXLE_FIGURE] = fig_axle(axle)
        written.append(write_json(out / AXLE_JSON, axle_summary(axle)))
        extra_md, extra_html = axle_markdown(axle), axle_html(axle)
    for name, data in figs.items():
        written.append(write_text_atomic(out / name, data))
    written.append(write_json(out / "study.json", study_summary(r)))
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
    if extra_md:  # the axle section, before the figures
        md = md.replace("## Figures\n", extra_md + "\n## Figures\n", 1)
    written.append(write_text_atomic(out / "report.md", md))
    page = _html(r, t4, t5, figs)
    if extra_html:
        page = page.replace("<h2>Figures</h2>", extra_html + "<h2>Figures</h2>", 1)
    written.append(write_text_atomic(out / "report.html", page))
    return written


#: Ghost deviations are drawn magnified by this factor (tolerance effects are sub-mm).
GHOST_SCALE = 10.0


def _write_viewer(r: StudyResult, path: Path) -> Path:
    """The static viewer of the compliant sweep with a tolerance envelope: ghost wheels at
    +-3 sigma of toe and camber (their MVFO most probable designs), deviations x10."""
    from macpherson.sensitivity.direct import build_sensitivity_model
    from macpherson.sensitivity.perturbed import design_sweep, envelope_designs
    from macpherson.viewer import export_html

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
        *[f"- {line}" for line in findings(r)],
        f"- {formulation(r, 'paper').capitalize()}: cost {p.cost_initial:.3f} -> "
        f"{p.cost_optimal:.3f} "
        f"(cap {p.cost_cap:.3f} = {r.options.cost_cap_ratio:.4f} of the initial cost), "
        f"I = {p.objective_optimal:.3g}; success: {p.success}.",
        f"- Minimum cost: {m.cost_initial:.3f} -> {m.cost_optimal:.3f} with every "
        f"reliability >= {r.options.target} at every position; success: {m.success}.",
        "",
        f"## {table_title(r, 4)}",
        "",
        md_table(t4_head(r), t4),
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
        md_table(t5_head(r), t5),
        "",
        "## ppm and Cpk at the worst position",
        "",
        md_table(QUALITY_HEAD, quality_rows(r)),
        "",
        QUALITY_NOTE,
        "",
        *(
            [
                "## Sobol indices at the worst position",
                "",
                md_table(SOBOL_HEAD, sobol_rows(r)),
                "",
                SOBOL_NOTE,
                "",
            ]
            if r.sobol
            else []
        ),
        "## K&C summary at the design position",
        "",
        md_table(KC_HEAD, kc_rows(r)),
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


def _html_sobol(r: StudyResult) -> str:
    if not r.sobol:
        return ""
    return (
        f"<h2>Sobol indices at the worst position</h2>{html_table(SOBOL_HEAD, sobol_rows(r))}"
        f"\n<p>{html.escape(SOBOL_NOTE)}</p>\n"
    )


def _html(r: StudyResult, t4, t5, figs: dict[str, bytes]) -> str:
    imgs = "".join(
        f'<figure><img alt="{k}" src="data:image/png;base64,'
        f'{base64.b64encode(v).decode()}"/></figure>'
        for k, v in figs.items()
    )
    p, m = r.optima["paper"].allocation, r.optima["min_cost"].allocation
    found = "".join(f"<li>{html.escape(x)}</li>" for x in findings(r))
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
<h2>Findings</h2><ul>{found}
<li>{html.escape(formulation(r, "paper").capitalize())}: cost {p.cost_initial:.3f} &rarr;
{p.cost_optimal:.3f} (cap
{p.cost_cap:.3f}), I = {p.objective_optimal:.3g}.</li>
<li>Minimum cost: {m.cost_initial:.3f} &rarr; {m.cost_optimal:.3f}, every reliability &ge;
{r.options.target} at every position.</li></ul>
<h2>{table_title(r, 4)}</h2>{html_table(t4_head(r), t4)}
<p>Cost is the sum of weight/tolerance in the tolerance file's units; the cost cap of the
{html.escape(formulation(r, "paper"))} is {r.options.cost_cap_ratio:.4g} times the initial
cost{paper_cost_note(r)}.</p>
<p>Optimized tolerances as tolerance files: {_tolerance_links(r)}.</p>
<h2>{table_title(r, 5)} (red: tighter, green: looser)</h2>{html_table(t5_head(r), t5)}
<h2>ppm and Cpk at the worst position</h2>{html_table(QUALITY_HEAD, quality_rows(r))}
<p>{html.escape(QUALITY_NOTE)}</p>
{_html_sobol(r)}<h2>K&amp;C summary at the design position</h2>{html_table(KC_HEAD, kc_rows(r))}
<h2>Figures</h2>{imgs}
</body></html>
"""
