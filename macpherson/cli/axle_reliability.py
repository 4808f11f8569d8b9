"""``macpherson reliability --axle [AXLE]``: reliability of the axle's alignment
specifications: total toe, cross camber, cross caster over parallel travel (``--travel``),
roll steer over the roll event (``--roll``).

MVFO at every position from the exact axle sensitivities (both corners and the anti-roll
bar, :mod:`macpherson.axle.sensitivity`, :mod:`macpherson.axle.roll_sensitivity`), both
sides' tolerances one random vector
(independent, or correlated by ``--side-correlation`` / the axle file's
``side_correlation``), and the first-order model's whole-travel reliability; the JSON has
the corner command's layout per characteristic.
"""

from __future__ import annotations

import argparse
import math

from macpherson.exceptions import AssemblyError, ConvergenceError, ModelError
from macpherson.output.io import write_json

__all__ = [
    "add_axle_reliability_args",
    "cmd_axle_reliability",
    "refuse_axle_options",
    "run_axle_reliability",
]

_DEG = 180.0 / math.pi
#: FORM is not run where MVFO's reliability index exceeds this (R = 1 to double precision;
#: the design point would lie far outside any assembling design).
_BETA_SKIP = 8.0


def add_axle_reliability_args(p: argparse.ArgumentParser) -> None:
    """The axle options of ``macpherson reliability``: ``--axle [AXLE]``, ``--no-arb``,
    ``--side-correlation RHO``."""
    from macpherson.cli.args import finite_float
    from macpherson.cli.axle import degree_grid

    g = p.add_argument_group("axle (with --axle)")
    g.add_argument(
        "--axle",
        nargs="?",
        const="",
        default=None,
        metavar="AXLE",
        help="reliability of the axle specifications (total toe, cross camber, cross caster; "
        "[axle_limits] of the tolerance file) of an axle file (default: the bundled "
        "macpherson.axle.toml); MVFO",
    )
    g.add_argument("--no-arb", action="store_true", help="with --axle: remove the anti-roll bar")
    g.add_argument(
        "--roll",
        type=degree_grid,
        default=None,
        metavar="FROM:TO:STEP",
        help="with --axle: roll angles [deg] of the roll event for roll steer (default -3:3:0.5)",
    )
    g.add_argument(
        "--side-correlation",
        type=finite_float,
        default=None,
        metavar="RHO",
        help="with --axle: correlation of each tolerance with its mirror image on the other "
        "side, in [0, 1) (default: the axle file's side_correlation, else 0: independent)",
    )


def _refuse_corner_options(args: argparse.Namespace) -> None:
    if args.urdf is not None:
        raise ModelError(
            f"--axle and a suspension ({args.urdf}) exclude each other: the axle file names "
            "its corners"
        )
    if args.method not in ("mvfo", "form", "mc"):
        raise ModelError(
            f"--axle: --method {args.method} is not available at axle level (valid: mvfo, form, mc)"
        )
    for flag, val in (
        ("--relative", args.relative),
        ("--positions", args.positions),
        ("--samples-out", getattr(args, "samples_out", None)),
    ):
        if val:
            raise ModelError(f"--axle: {flag} applies to a corner only")


def refuse_axle_options(args: argparse.Namespace) -> None:
    """Refuse the axle-only options without ``--axle`` (:class:`ModelError`)."""
    for flag, val in (
        ("--no-arb", args.no_arb),
        ("--side-correlation", args.side_correlation),
        ("--roll", args.roll),
    ):
        if val is not None and val is not False:
            raise ModelError(f"{flag} needs --axle")


def run_axle_reliability(args: argparse.Namespace) -> dict:
    """Run the axle reliability of ``args``; returns the JSON-ready dictionary.

    Raises:
        ModelError: an option that does not apply to an axle; ToleranceFileError,
            FormatError: as the axle and tolerance files are read.
    """
    import numpy as np

    from macpherson.axle.description import load_axle
    from macpherson.axle.reliability import axle_mvfo, axle_whole_travel_linear
    from macpherson.axle.roll_sensitivity import roll_steer_sensitivity
    from macpherson.axle.sensitivity import axle_sensitivity_sweep, build_axle_sensitivity_model
    from macpherson.axle.tolerances import AXLE_LIMITS, load_axle_tolerances, select_axle_variables
    from macpherson.characteristics.registry import unit_key

    _refuse_corner_options(args)
    spec = load_axle(args.axle or None)
    atol = load_axle_tolerances(spec, args.tolerances, side_correlation=args.side_correlation)
    atol.require_axle_limits()
    atol = select_axle_variables(atol, only=args.only, exclude=args.exclude)
    mode = "kinematic" if args.kinematic else "compliant"
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=not args.no_arb)
    limited = {lim.characteristic for lim in atol.axle_limits}
    sweeps = []
    if limited - {"roll_steer"}:
        sweeps.append(axle_sensitivity_sweep(am, atol, args.travel))
    roll = np.radians(np.arange(-3.0, 3.0 + 1e-9, 0.5)) if args.roll is None else args.roll
    if "roll_steer" in limited:
        sweeps.append(roll_steer_sensitivity(am, atol, roll))
    out: dict = {
        "kind": "axle",
        "axle": spec.path,
        "tolerances": atol.path,
        "mode": mode,
        "anti_roll_bar": am.has_bar,
        "side_correlation": atol.side_correlation,
        "relative": False,
        "travel_mm": (args.travel * 1e3).tolist(),
        "roll_deg": (roll * _DEG).tolist(),
        "methods": ["mvfo"],
        "variables": list(atol.names),
    }
    limits: dict = {}
    for sens in sweeps:
        tr = axle_mvfo(sens)
        whole = axle_whole_travel_linear(sens, tr, seed=args.seed)
        at, af = ("roll_deg", _DEG) if sens.event == "roll" else ("travel_mm", 1e3)
        for name, t in tr.items():
            unit, f, _ = AXLE_LIMITS[name]
            u = unit_key(unit)
            imp = {
                atol.variables[i].name: float(t.importance[t.min_index, i])
                for i in range(len(atol.variables))
            }
            out[name] = {
                "event": sens.event,
                f"band_{u}": t.band * f,
                at: (t.travel * af).tolist(),
                f"nominal_{u}": (t.nominal * f).tolist(),
                "reliability_mvfo": t.reliability.tolist(),
                "ppm_mvfo": t.ppm.tolist(),
                "cpk_mvfo": t.cpk.tolist(),
                "min_mvfo": {
                    "value": t.min_value,
                    "ppm": float(t.ppm[t.min_index]),
                    "cpk": float(t.cpk[t.min_index]),
                    at: t.min_travel * af,
                },
                f"std_mvfo_{u}": (t.std * f).tolist(),
                "importance_mvfo": imp,
            }
            e = whole[name]
            out[name]["whole_travel_linear"] = {
                "value": e.reliability,
                "ci": list(e.ci),
                "ppm": e.ppm,
                "ppm_ci": list(e.ppm_ci),
                "samples": e.n_samples,
            }
            limits[name] = t
    if args.method == "mc":
        out["methods"] = ["mc", "mvfo"]
        _monte_carlo(out, args, spec, atol, mode, not args.no_arb, limits)
    if args.method == "form":
        out["methods"] = ["form", "mvfo"]
        _form(out, am, atol, limits)
    return out


def _form(out: dict, am, atol, tr: dict) -> None:
    """FORM on the full nonlinear axle at each parallel-travel characteristic's worst MVFO
    position (roll steer: not available)."""
    from macpherson.analysis.position_reliability import form_at
    from macpherson.axle.position_model import NAMES, AxlePositionModel

    models: dict[float, AxlePositionModel] = {}
    for name, t in tr.items():
        if name not in NAMES:
            continue
        s = float(t.travel[t.min_index])
        pm = models.setdefault(s, AxlePositionModel(am, atol, s))
        nom = float(t.nominal[t.min_index])
        beta = min(float(t.beta_lower[t.min_index]), float(t.beta_upper[t.min_index]))
        if beta > _BETA_SKIP:  # the design point would be thousands of sigma out: no tail
            entry = {"travel_mm": s * 1e3, "value": 1.0, "ppm": 0.0, "converged": True}
            entry.update(calls=0, note=f"not run: MVFO beta {beta:.3g} > {_BETA_SKIP:g}")
            out[name]["reliability_form"] = out[name]["min_form"] = entry
            continue
        try:
            e = form_at(pm, name, nom - t.band, nom + t.band)[0]
        except (AssemblyError, ConvergenceError) as exc:  # a design point out of reach
            entry = {"travel_mm": s * 1e3, "value": None, "ppm": None, "converged": False}
            entry["error"] = str(exc)
            out[name]["reliability_form"] = out[name]["min_form"] = entry
            continue
        entry = {
            "travel_mm": s * 1e3,
            "value": e.reliability,
            "ppm": e.ppm,
            "converged": e.converged,
            "calls": e.n_samples,
        }
        out[name]["reliability_form"] = entry
        out[name]["min_form"] = entry
        out[name]["importance_form"] = {
            atol.variables[i].name: float(e.importance[i]) for i in range(len(atol.variables))
        }


def _monte_carlo(out: dict, args, spec, atol, mode: str, bar: bool, tr: dict) -> None:
    """Monte Carlo on the full nonlinear axle at each characteristic's worst MVFO point."""
    from macpherson.axle.monte_carlo import axle_monte_carlo_at
    from macpherson.axle.tolerances import AXLE_LIMITS
    from macpherson.cli.args import sampling_from_args

    limits = {}
    for name, t in tr.items():
        i = t.min_index
        limits[name] = ([float(t.travel[i])], t.nominal[[i]] - t.band, t.nominal[[i]] + t.band)
    mc = axle_monte_carlo_at(
        spec,
        atol,
        limits,
        mode=mode,
        bar=bar,
        options=sampling_from_args(args, n_samples=args.samples, seed=args.seed),
    )
    for name, ests in mc.items():
        at, af = ("roll_deg", _DEG) if AXLE_LIMITS[name][2] == "roll" else ("travel_mm", 1e3)
        e = ests[0]
        entry = {
            at: e.travel * af,
            "value": e.reliability,
            "ppm": e.ppm,
            "ci": list(e.ci),
            "ppm_ci": list(e.ppm_ci),
            "samples": e.n_samples,
            "failed_samples": e.failed_samples,
            "design": args.design,
        }
        out[name]["reliability_mc"] = entry
        out[name]["min_mc"] = entry


def cmd_axle_reliability(args: argparse.Namespace) -> int:
    """The command with ``--axle``: run, write ``--json``, print the summary."""
    from macpherson.axle.tolerances import AXLE_LIMITS
    from macpherson.characteristics.registry import unit_key

    out = run_axle_reliability(args)
    if args.json is not None:
        write_json(args.json, out)
    print(
        f"# axle reliability over {len(out['travel_mm'])} positions (parallel travel) and "
        f"{len(out['roll_deg'])} roll angles (roll steer), "
        f"{out['mode']} mode, {'with' if out['anti_roll_bar'] else 'without'} anti-roll bar, "
        f"side correlation {out['side_correlation']:g}; methods: {', '.join(out['methods'])}"
    )
    for name, (unit, _, _) in AXLE_LIMITS.items():
        if name not in out:
            continue
        d = out[name]
        m = d["min_mvfo"]
        w = d["whole_travel_linear"]
        where = f"{m['roll_deg']:+.1f} deg roll" if "roll_deg" in m else f"{m['travel_mm']:+.0f} mm"
        print(
            f"{name:>13}: band +-{d['band_' + unit_key(unit)]:.3g} {unit}; MVFO min "
            f"{m['value']:.4f} at {where}; whole range (first-order model, {w['samples']} "
            f"samples) {w['value']:.4f}"
        )
        if "min_form" in d:
            c = d["min_form"]
            if c["value"] is None:
                text = f"n/a ({c['error']})"
            else:
                flag = "" if c["converged"] else " (NOT converged)"
                text = f"{c['value']:.4f}{flag} ({c['calls']} limit-state calls)"
            print(f"               FORM on the nonlinear axle at the MVFO minimum: {text}")
        if "min_mc" in d:
            c = d["min_mc"]
            flag = f" ({c['failed_samples']} did not assemble)" if c["failed_samples"] else ""
            print(
                f"               nonlinear Monte Carlo ({c['samples']} samples) at the MVFO "
                f"minimum: {c['value']:.4f} [{c['ci'][0]:.4f}, {c['ci'][1]:.4f}]{flag}"
            )
        top = sorted(d["importance_mvfo"].items(), key=lambda kv: -kv[1])[:3]
        print(
            "               top tolerances at the minimum: "
            + ", ".join(f"{k} {v:.1%}" for k, v in top)
        )
    if args.json is not None:
        print(f"# wrote {args.json}")
    return 0
