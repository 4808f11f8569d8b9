"""The study's tables (rows of strings, engineering units) and their Markdown and HTML forms:
the paper's Tables 4 and 5 (cost and minimum reliability, tolerances), ppm and Cpk at the worst
position, Sobol indices, and the K&C summary. The paper's values, numbers and "ours"/"paper"
labels appear only for the paper's own files (:func:`compares_with_paper`)."""

from __future__ import annotations

import html

from macpherson.analysis.study import StudyResult
from macpherson.output import paper

__all__ = [
    "LIMITED",
    "FORMULATIONS",
    "OWN_FORMULATIONS",
    "compares_with_paper",
    "formulation",
    "paper_ref",
    "ppm_text",
    "QUALITY_HEAD",
    "QUALITY_NOTE",
    "quality_rows",
    "SOBOL_HEAD",
    "SOBOL_NOTE",
    "sobol_rows",
    "table4",
    "table5",
    "T4_HEAD",
    "T5_HEAD",
    "OWN_T4_HEAD",
    "OWN_T5_HEAD",
    "t4_head",
    "t5_head",
    "table_title",
    "paper_cost_note",
    "KC_HEAD",
    "kc_rows",
    "md_table",
    "html_table",
]

#: Characteristics with limit bands in the figures.
LIMITED = ("toe", "camber", "caster")
FORMULATIONS = {"paper": "paper formulation (eq. 32-34)", "min_cost": "minimum cost"}


#: The same formulations named without the paper, for a study of another suspension.
OWN_FORMULATIONS = {
    "paper": "maximum reliability under a cost cap (eq. 32-34)",
    "min_cost": "minimum cost",
}


def compares_with_paper(r: StudyResult) -> bool:
    """Whether the study is on the paper's own files (``compare_with_paper = true``): only
    then are the paper's values, its figure and table numbers and "ours"/"paper" shown."""
    return bool(r.tolerances.paper_reference)


def formulation(r: StudyResult, key: str) -> str:
    """The name of the optimization ``key`` (``"paper"``, ``"min_cost"``) in this report."""
    return (FORMULATIONS if compares_with_paper(r) else OWN_FORMULATIONS)[key]


def paper_ref(r: StudyResult, text: str) -> str:
    """`` (paper Figs. 4-6)``-like references, for the paper's own files only."""
    return f" ({text})" if compares_with_paper(r) else ""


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


def ppm_text(v: float) -> str:
    """A ppm value as text: no decimals from 10 ppm, three significant digits below."""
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
                f"{ppm_text(at[0].ppm)} [{ppm_text(at[0].ppm_ci[0])}, {ppm_text(at[0].ppm_ci[1])}]"
                if at
                else ""
            )
            rows.append(
                [
                    name,
                    label,
                    f"{tr.min_travel * 1e3:+.0f}",
                    f"{tr.min_value:.4f}",
                    ppm_text(float(tr.ppm[i])),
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


def sobol_rows(r: StudyResult, *, top: int = 8) -> list[list[str]]:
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
    """Column heads of :func:`table4` (with the paper's columns only for its own files)."""
    return T4_HEAD if compares_with_paper(r) else OWN_T4_HEAD


def t5_head(r: StudyResult) -> list[str]:
    """Column heads of :func:`table5` (with the paper's columns only for its own files)."""
    return T5_HEAD if compares_with_paper(r) else OWN_T5_HEAD


def table_title(r: StudyResult, number: int) -> str:
    """``"Table 4: cost and minimum reliability"`` (the paper's numbers only for its files)."""
    what = {4: "cost and minimum reliability", 5: "tolerances"}[number]
    return f"Table {number}: {what}" if compares_with_paper(r) else what[0].upper() + what[1:]


def paper_cost_note(r: StudyResult) -> str:
    """The note that the paper's own costs cannot be reproduced (its files only; else "")."""
    if not r.tolerances.paper_reference:
        return ""
    return " (the paper's own costs cannot be reproduced from the units of its Table 3)"


KC_HEAD = ["characteristic", "value", "unit", "sign convention"]


def kc_rows(r: StudyResult) -> list[list[str]]:
    """Rows of the K&C summary at the design position (:data:`KC_HEAD`)."""
    return [[name, f"{value:.4g}", unit, sign] for name, value, unit, sign in r.kc]


def md_table(head: list[str], rows: list[list[str]]) -> str:
    """A Markdown table of ``rows`` (strings) under ``head``."""
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(out)


def html_table(head: list[str], rows: list[list[str]]) -> str:
    """An HTML table of ``rows`` (strings, escaped) under ``head``; each cell's class is its
    text (``tighter``/``looser`` cells are coloured by the report's style)."""
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join(
        "<tr>"
        + "".join(f'<td class="{html.escape(c)}">{html.escape(c)}</td>' for c in row)
        + "</tr>"
        for row in rows
    )
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"
