"""``macpherson sensitivity``: exact design sensitivities over the travel and the ranking of
the tolerances by their share of each characteristic's first-order variance."""

from __future__ import annotations

import argparse

import numpy as np

from macpherson.characteristics.registry import CHARACTERISTICS, column_key, names
from macpherson.cli.args import (
    add_model_args,
    add_output,
    add_tolerance_arg,
    load_sensitivity_model,
    positive_int,
)
from macpherson.cli.tables import per
from macpherson.output.io import write_json

__all__ = ["add_sensitivity_parser", "SENSITIVITY_REPORT"]

#: Characteristics reported by ``macpherson sensitivity``.
SENSITIVITY_REPORT = names(view="report")


def add_sensitivity_parser(sub) -> argparse.ArgumentParser:
    """Add the ``sensitivity`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("sensitivity", help="exact design sensitivities and tolerance ranking")
    add_model_args(p)
    add_tolerance_arg(p)
    add_output(p, "--json", help="write sensitivities as JSON (gradients, std)")
    p.add_argument(
        "--top",
        type=positive_int,
        default=8,
        metavar="N",
        help="variables listed per characteristic (default 8)",
    )
    p.set_defaults(func=_cmd_sensitivity)
    return p


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    from macpherson.sensitivity.direct import sensitivity_sweep

    sm, tol = load_sensitivity_model(args)
    res = sensitivity_sweep(sm, tol, args.travel)
    travel_mm = res.travel * 1e3
    report = [n for n in SENSITIVITY_REPORT if n in res.gradient]  # no steer axis: none
    if args.json is not None:  # files first
        out: dict = {
            "mode": res.sweep.mode,
            "travel_mm": travel_mm.tolist(),
            "variables": tol.names,
            "variable_units": [v.unit for v in tol.variables],
            "components": [c.name for c in tol.components],
        }
        for name in report:
            ch = CHARACTERISTICS[name]
            out[column_key(name)] = (res.sweep.values[name] * ch.factor).tolist()
            out[f"d_{name}"] = res.variable_gradient(name).tolist()
            out[f"d_{name}_components"] = res.gradient_file_units(name).tolist()
            out[column_key(name, prefix="std_")] = (res.std(name) * ch.factor).tolist()
        write_json(args.json, out)
    print(
        f"# {sm.spec.name}: {len(tol.variables)} design variables ({len(tol.components)} "
        f"random components) from {tol.path}; {res.sweep.mode} mode; sigma = T/"
        f"{tol.sigma_rule:g}"
    )
    for name in report:
        ch = CHARACTERISTICS[name]
        contrib = res.contributions(name)
        total = contrib.sum(axis=1)
        i = int(np.argmax(total))
        grad = res.variable_gradient(name)[i]
        std = np.sqrt(total[i]) * ch.factor
        print(
            f"\n{name}: worst position {travel_mm[i]:+.1f} mm, value "
            f"{res.sweep.values[name][i] * ch.factor:.4f} {ch.unit}, first-order std "
            f"{std:.4g} {ch.unit}"
        )
        print(f"  {'rank':>4} {'variable':<26} {'tolerance':>16} {'sensitivity':>22} {'share':>7}")
        order = np.argsort(-contrib[i])
        for rank, k in enumerate(order[: args.top], 1):
            v = tol.variables[k]
            share = contrib[i, k] / total[i] if total[i] > 0 else 0.0
            sens = f"{grad[k]:+.4g} {per(ch.unit, v.unit)}"
            print(
                f"  {rank:>4} {v.name:<26} {v.tolerance:>9.4g} {v.unit:<6} {sens:>22} {share:>6.1%}"
            )
    if args.json is not None:
        print(f"\n# wrote {args.json}")
    return 0
