"""``macpherson design``: hardpoint optimization to target curves under reliability constraints.

::

    macpherson design PROBLEM.toml [--out DIR] [--json FILE] [--max-iter N]
                      [--second-order exact|central] [--step-mm H] [--quiet]

Exit status: 0 an optimal design (or a feasible one where SLSQP stopped early: a warning on
stderr), 3 no feasible design (one line naming the binding constraint; the outputs are
written, with ``status = "infeasible"``), 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys

from macpherson.cli.args import add_output, add_quiet_arg, positive_float, positive_int

__all__ = ["INFEASIBLE_STATUS", "add_design_parser"]

#: Exit status of a design problem with no feasible design.
INFEASIBLE_STATUS = 3


def add_design_parser(subparsers) -> None:
    """Add ``design`` to ``subparsers``."""
    p = subparsers.add_parser(
        "design",
        help="optimize hardpoints to target curves under reliability constraints",
        description="Move hardpoints (vehicle frame, mm) within bounds so that characteristics "
        "hit their targets, subject to MVFO reliability >= target at every position under the "
        "tolerance file, packaging, and optionally co-optimized tolerances under a cost cap "
        "(the geometry-design guide of the documentation). Exit 3: no feasible design.",
    )
    p.add_argument("source", metavar="PROBLEM.toml", help="design problem file (TOML)")
    add_output(p, "--out", kind="dir", default=None, help="report folder")
    add_output(p, "--json", default=None, help="result JSON (initial, optimal, history)")
    p.add_argument(
        "--max-iter",
        type=positive_int,
        default=60,
        metavar="N",
        help="SLSQP iterations (default 60)",
    )
    p.add_argument(
        "--second-order",
        choices=("exact", "central"),
        default="exact",
        help="second-order design sensitivities: direct differentiation of eq. 15 (default) "
        "or central differences of the exact first-order ones",
    )
    p.add_argument(
        "--step-mm",
        type=positive_float,
        default=None,
        metavar="H",
        help="step of --second-order central [mm] (default 0.05)",
    )
    add_quiet_arg(p)
    p.set_defaults(func=_cmd_design)


def _cmd_design(args: argparse.Namespace) -> int:
    from macpherson.analysis.design import DesignOptions, run_design
    from macpherson.description.design_problem import read_design_problem
    from macpherson.output.design_report import design_summary, write_design_report
    from macpherson.output.io import write_json
    from macpherson.sensitivity.second_order import DEFAULT_STEP_MM

    problem = read_design_problem(args.source)
    options = DesignOptions(
        second_order=args.second_order,
        step_mm=DEFAULT_STEP_MM if args.step_mm is None else args.step_mm,
        max_iter=args.max_iter,
        progress=not args.quiet,
    )
    r = run_design(problem, options=options)
    if args.json:
        write_json(args.json, design_summary(r))
    if args.out:
        write_design_report(r, args.out)
    for p, label in ((r.initial, "initial"), (r.optimal, "optimal")):
        rel = ", ".join(f"{n} {v:.5f} at {x:+g} mm" for n, (v, x) in p.min_reliability.items())
        rel += "".join(
            f", {k} {v:.5f} at rack {x:+g} mm" for k, (v, x) in p.rack_reliability.items()
        )
        print(f"{label}: objective {p.objective:.6g}; min reliability: {rel}; cost {p.cost:.4f}")
    print(f"status: {r.status}: {r.message}")
    if r.status == "infeasible":
        print(f"macpherson design: infeasible: {r.binding}", file=sys.stderr)
        return INFEASIBLE_STATUS
    if r.status == "not_converged":
        print(f"macpherson design: warning: {r.message}", file=sys.stderr)
    return 0
