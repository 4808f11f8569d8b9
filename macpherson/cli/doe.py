"""``macpherson doe``: design of experiments over a design problem's hardpoint variables.

::

    macpherson doe PROBLEM.toml [--method lhs|factorial|gradient] [--samples N] [--seed S]
                   [--workers W] [--scheduler ADDRESS] [--json FILE] [--csv FILE]

Prints the main-effects table (the response change from each variable's lower to its upper
bound, its share, the fit's R^2) and the ranking on the objective
(:mod:`macpherson.analysis.doe`).
"""

from __future__ import annotations

import argparse

from macpherson.cli.args import add_output, add_seed_arg, add_workers_args, positive_int

__all__ = ["add_doe_parser"]


def add_doe_parser(subparsers) -> None:
    """Add ``doe`` to ``subparsers``."""
    p = subparsers.add_parser(
        "doe",
        help="DOE over the design variables: main effects and gradient ranking",
        description="Latin hypercube, full factorial or local gradient screening of a design "
        "problem's hardpoint variables; every run re-solves the moved suspension (no response "
        "surface). Seeded; results independent of --workers.",
    )
    p.add_argument("source", metavar="PROBLEM.toml", help="design problem file (TOML)")
    p.add_argument("--method", choices=("lhs", "factorial", "gradient"), default="lhs")
    p.add_argument(
        "--samples",
        type=positive_int,
        default=32,
        metavar="N",
        help="runs (lhs) or levels per variable (factorial); default 32",
    )
    add_seed_arg(p)
    add_workers_args(p, what="the DOE runs")
    add_output(p, "--json", default=None, help="runs, effects and ranking (JSON)")
    add_output(p, "--csv", default=None, help="the runs and their responses (CSV)")
    p.set_defaults(func=_cmd_doe)


def _cmd_doe(args: argparse.Namespace) -> int:
    import numpy as np

    from macpherson.analysis.doe import run_doe
    from macpherson.description.design_problem import read_design_problem
    from macpherson.output.io import write_csv, write_json

    problem = read_design_problem(args.source)
    r = run_doe(
        problem,
        method=args.method,
        samples=args.samples,
        seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
    )

    def num(v):
        return None if not np.isfinite(v) else float(v)

    if args.json:
        write_json(
            args.json,
            {
                "problem": problem.path,
                "method": r.method,
                "seed": r.seed,
                "variables": list(r.variables),
                "responses": list(r.responses),
                "runs": [
                    {
                        "moves_mm": dict(zip(r.variables, map(float, m), strict=True)),
                        "values": dict(zip(r.responses, map(num, v), strict=True)),
                        "failed": bool(f),
                    }
                    for m, v, f in zip(r.moves_mm, r.values, r.failed, strict=True)
                ],
                "main_effects": {
                    var: {
                        resp: {"effect": num(r.effects[i, k]), "share_percent": num(r.share[i, k])}
                        for k, resp in enumerate(r.responses)
                    }
                    for i, var in enumerate(r.variables)
                },
                "r2": dict(zip(r.responses, map(num, r.r2), strict=True)),
                "ranking_objective": [
                    {"variable": n, "effect": e, "share_percent": s} for n, e, s in r.ranking(0)
                ],
                "best_run": r.best if r.best >= 0 else None,
            },
        )
    if args.csv:
        write_csv(
            args.csv,
            [f"{v}_mm" for v in r.variables] + list(r.responses) + ["failed"],
            [
                [*map(float, m), *map(num, v), bool(f)]
                for m, v, f in zip(r.moves_mm, r.values, r.failed, strict=True)
            ],
        )
    print(
        f"{r.method}: {len(r.values)} run(s), {int(r.failed.sum())} failed; main effects "
        "(response change from the lower to the upper bound):"
    )
    w = max(12, *(len(x) for x in r.responses))
    print("variable".ljust(10) + "".join(x.rjust(w + 2) for x in r.responses))
    for i, var in enumerate(r.variables):
        print(
            var.ljust(10)
            + "".join(
                f"{r.effects[i, k]:+.4g} ({r.share[i, k]:.0f}%)".rjust(w + 2)
                for k in range(len(r.responses))
            )
        )
    if np.isfinite(r.r2).any():
        print("R^2".ljust(10) + "".join(f"{x:.3f}".rjust(w + 2) for x in r.r2))
    print("ranking on the objective: " + ", ".join(f"{n} ({s:.0f}%)" for n, _, s in r.ranking(0)))
    if r.best >= 0:
        mv = ", ".join(
            f"{n} {m:+.2f}" for n, m in zip(r.variables, r.moves_mm[r.best], strict=True)
        )
        print(f"best feasible run #{r.best}: objective {r.values[r.best, 0]:.6g} ({mv} mm)")
    return 0
