"""``macpherson steer``, ``macpherson load`` and ``macpherson compliance``: K&C rig events.

Units at this interface: mm, deg, N, kN, kN m; ISO 8855 load and steer signs (x forward,
y left, z up; steer positive to the left). See :mod:`macpherson.events`.
"""

from __future__ import annotations

import argparse

import numpy as np

from macpherson.characteristics.registry import CHARACTERISTICS, column_key, names
from macpherson.cli.args import (
    add_output,
    add_suspension_arg,
    finite_float,
    load_model,
    print_warnings,
)
from macpherson.cli.tables import per
from macpherson.description.vehicle import Vehicle, load_vehicle
from macpherson.events.compliance import compliance_matrix
from macpherson.events.loads import LOAD_KINDS, LOAD_SIGNS, load_sweep
from macpherson.events.steering import steering_sweep
from macpherson.output.io import write_csv, write_json
from macpherson.solve.sweep import sweep, travel_grid

__all__ = ["add_events_parser"]

_DEG = 180.0 / np.pi
_STEER_COLUMNS = names(view="steer")  # registry views


def _range(text: str) -> np.ndarray:
    try:
        return travel_grid(text) * 1e3  # FROM:TO:STEP in the option's own unit
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace(" in mm", "")) from None


def _common(p: argparse.ArgumentParser) -> None:
    add_suspension_arg(p)
    p.add_argument("--kinematic", action="store_true", help="kinematic mode")
    p.add_argument(
        "--at",
        type=finite_float,
        default=0.0,
        metavar="MM",
        help="wheel travel at which the wheel-centre height is held [mm]",
    )
    add_output(p, "--json", help="write the results as JSON")
    add_output(p, "--csv", help="write the table as CSV")


def add_events_parser(sub) -> None:
    p = sub.add_parser("steer", help="steering sweep: steer angle, ratio, Ackermann")
    _common(p)
    p.add_argument(
        "--rack",
        type=_range,
        default=_range("-40:40:5"),
        metavar="FROM:TO:STEP",
        help="rack travel [mm] (default -40:40:5; symmetric for Ackermann)",
    )
    p.add_argument("--vehicle", metavar="FILE", help="vehicle parameters (TOML): wheelbase")
    p.set_defaults(func=_cmd_steer)

    p = sub.add_parser("load", help="static load sweep at the contact patch (K&C rig)")
    _common(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--lateral",
        type=_range,
        metavar="FROM:TO:STEP",
        help=f"lateral force [kN] ({LOAD_SIGNS['lateral']})",
    )
    g.add_argument(
        "--longitudinal",
        type=_range,
        metavar="FROM:TO:STEP",
        help=f"longitudinal force [kN] ({LOAD_SIGNS['longitudinal']})",
    )
    g.add_argument(
        "--aligning",
        type=_range,
        metavar="FROM:TO:STEP",
        help=f"aligning torque [kN m] ({LOAD_SIGNS['aligning']})",
    )
    g.add_argument(
        "--vertical",
        type=_range,
        metavar="FROM:TO:STEP",
        help=f"vertical force [kN] ({LOAD_SIGNS['vertical']})",
    )
    p.set_defaults(func=_cmd_load)

    p = sub.add_parser("compliance", help="6x6 wheel-centre compliance matrix")
    _common(p)
    p.add_argument(
        "--hold-height",
        action="store_true",
        help="hold the wheel-centre height (default: against the spring)",
    )
    p.set_defaults(func=_cmd_compliance)


def _model(args):
    sm = load_model(args)
    # the held travel itself: what no real suspension reaches (joint limits, spring solid,
    # lift-off, snap-through), checked along a sweep from the design to it, on stderr
    at = args.at * 1e-3
    grid = np.linspace(0.0, at, max(2, int(np.ceil(abs(at) / 0.01)) + 1)) if at else [0.0]
    print_warnings(args.command, sweep(sm, grid).warnings)
    return sm


def _cmd_steer(args: argparse.Namespace) -> int:
    sm = _model(args)
    vehicle = load_vehicle(args.vehicle) if args.vehicle else Vehicle()
    st = steering_sweep(sm, args.rack * 1e-3, travel=args.at * 1e-3, vehicle=vehicle)
    print(
        f"# {sm.spec.name}: steering at {args.at:+.1f} mm travel; steer positive to the "
        f"left (ISO); steering ratio {st.ratio * 1e3 / _DEG:.4f} mm of rack per deg"
    )
    heads = (
        ["rack_mm", "steer_deg"]
        + [column_key(c) for c in _STEER_COLUMNS]
        + ["inner_deg", "ideal_inner_deg", "ackermann_error_deg", "ackermann_percent"]
    )
    rows = []
    for i in range(st.rack.size):
        row = [st.rack[i] * 1e3, st.steer[i] * _DEG]
        row += [st.values[c][i] * CHARACTERISTICS[c].factor for c in _STEER_COLUMNS]
        row += [
            st.inner[i] * _DEG,
            st.ideal_inner[i] * _DEG,
            st.ackermann_error[i] * _DEG,
            st.ackermann_percent[i],
        ]
        rows.append([float(v) for v in row])
    note = (
        f"# track {st.track * 1e3:.1f} mm (contact patches), wheelbase "
        f"{st.wheelbase * 1e3:.0f} mm ({vehicle.path})"
    )
    _files(args, heads, rows, st.to_dict(), note)
    return 0


def _cmd_load(args: argparse.Namespace) -> int:
    kind = next(k for k in LOAD_KINDS if getattr(args, k) is not None)
    levels = getattr(args, kind) * 1e3  # kN -> N, kN m -> N m
    sm = _model(args)
    ls = load_sweep(sm, kind, levels, travel=args.at * 1e-3)
    unit = "kN m" if kind == "aligning" else "kN"
    slope_unit = "kNm" if kind == "aligning" else "kN"
    print(
        f"# {sm.spec.name}: {kind} load at {args.at:+.1f} mm travel (wheel-centre height "
        f"held); ISO signs"
    )
    print(
        f"# toe {ls.slopes['toe'] * _DEG * 1e3:+.4f} {per('deg', unit)}, camber "
        f"{ls.slopes['camber'] * _DEG * 1e3:+.4f} {per('deg', unit)}, wheel centre x "
        f"{ls.slopes['centre_x'] * 1e6:+.4f} y {ls.slopes['centre_y'] * 1e6:+.4f} "
        f"{per('mm', unit)} (vehicle axes)"
    )
    heads = [
        f"load_{unit.replace(' ', '')}",
        "toe_deg",
        "camber_deg",
        "centre_dx_mm",
        "centre_dy_mm",
        "centre_dz_mm",
        "wheel_load_N",
    ]
    c0 = ls.centre[int(np.argmin(np.abs(ls.load)))]
    rows = [
        [
            float(ls.load[i] * 1e-3),
            float(ls.values["toe"][i] * _DEG),
            float(ls.values["camber"][i] * _DEG),
        ]
        + [float(v) for v in (ls.centre[i] - c0) * 1e3]
        + [float(ls.values["wheel_load"][i])]
        for i in range(ls.load.size)
    ]
    out = {
        "kind": kind,
        "travel_mm": args.at,
        "slopes": {
            f"toe_deg_per_{slope_unit}": ls.slopes["toe"] * _DEG * 1e3,
            f"camber_deg_per_{slope_unit}": ls.slopes["camber"] * _DEG * 1e3,
            f"centre_x_mm_per_{slope_unit}": ls.slopes["centre_x"] * 1e6,
            f"centre_y_mm_per_{slope_unit}": ls.slopes["centre_y"] * 1e6,
            f"centre_z_mm_per_{slope_unit}": ls.slopes["centre_z"] * 1e6,
        },
    }
    for k, h in enumerate(heads):
        out[h] = [r[k] for r in rows]
    _files(args, heads, rows, out)
    return 0


COMPLIANCE_LABELS = ("x", "y", "z", "rx", "ry", "rz")


def compliance_engineering(c: np.ndarray) -> np.ndarray:
    """SI compliance -> mm/kN, mm/(kN m), deg/kN, deg/(kN m)."""
    f = np.ones((6, 6))
    f[:3, :3] = 1e6  # m/N -> mm/kN
    f[:3, 3:] = 1e6  # m/(N m) -> mm/kNm
    f[3:, :3] = _DEG * 1e3
    f[3:, 3:] = _DEG * 1e3
    return c * f


def _cmd_compliance(args: argparse.Namespace) -> int:
    sm = _model(args)
    c = compliance_engineering(
        compliance_matrix(sm, travel=args.at * 1e-3, hold_height=args.hold_height)
    )
    print(
        f"# {sm.spec.name}: wheel-centre compliance at {args.at:+.1f} mm travel, vehicle axes "
        f"(x rearward, y outboard, z up); rows: dx dy dz [mm] rx ry rz [deg]; columns: "
        f"Fx Fy Fz [kN] Mx My Mz [kN m]"
    )
    heads = ["response"] + ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]
    rows = [[COMPLIANCE_LABELS[i]] + [float(v) for v in c[i]] for i in range(6)]
    out = {
        "travel_mm": args.at,
        "hold_height": args.hold_height,
        "rows": list(COMPLIANCE_LABELS),
        "columns": heads[1:],
        "units": "mm/kN, mm/(kN m), deg/kN, deg/(kN m)",
        "matrix": c.tolist(),
        "diagonal": np.diag(c).tolist(),
    }
    _files(args, heads, rows, out)
    return 0


def _table(heads: list[str], rows: list[list]) -> None:
    w = [max(len(h), 10) for h in heads]
    print(" ".join(h.rjust(x) for h, x in zip(heads, w, strict=True)))
    for r in rows:
        print(
            " ".join(
                (f"{v:{x}.4f}" if isinstance(v, float) else str(v).rjust(x))
                for v, x in zip(r, w, strict=True)
            )
        )


def _files(args, heads, rows, out, note: str | None = None) -> None:
    """Write the requested files, then print the table (files first: a reader that stops
    early, ``| head``, must not cost them)."""
    wrote = []
    if args.json is not None:
        wrote.append(write_json(args.json, out))
    if args.csv is not None:
        wrote.append(
            write_csv(
                args.csv,
                heads,
                (
                    [v if not isinstance(v, float) or np.isfinite(v) else "" for v in r]
                    for r in rows
                ),
            )
        )
    _table(heads, rows)
    if note:
        print(note)
    for path in wrote:
        print(f"# wrote {path}")
