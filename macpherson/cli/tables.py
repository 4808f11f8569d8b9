"""Plain-text tables of the commands (engineering units in the headers), and the tables of
``macpherson reliability``'s results (its JSON-ready dictionary: ppm and Cpk per method, Sobol
indices beside the MVFO variance shares)."""

from __future__ import annotations

import sys

__all__ = [
    "per",
    "print_table",
    "ppm_text",
    "print_quality_table",
    "print_sobol_table",
    "print_axle_reliability",
]


def per(unit: str, denominator: str) -> str:
    """``unit`` per ``denominator``, unambiguous: a compound denominator is parenthesized
    (``deg/(N/mm)``, ``deg/(N mm/deg)``, ``mm/mm``)."""
    if any(c in denominator for c in "/ *"):
        denominator = f"({denominator})"
    return f"{unit}/{denominator}"


def print_table(head: list[str], rows: list[list[str]], *, file=None) -> None:
    """Print ``rows`` of strings under ``head``, each column left-aligned to its widest cell.

    Args:
        head: Column headers.
        rows: Rows of cells (strings), as many as ``head``.
        file: Where to print (default ``sys.stdout``).
    """
    file = sys.stdout if file is None else file
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)), file=file)
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)), file=file)


def print_sobol_table(out: dict, *, top: int = 8) -> None:
    """Sobol indices beside the MVFO variance shares at each characteristic's worst position
    (the ``top`` variables by total index)."""
    for name in ("toe", "camber", "caster"):
        d = out.get(name, {})
        if "sobol_first" not in d:
            continue
        first, total, ci = d["sobol_first"], d["sobol_total"], d["sobol_ci"]
        print(
            f"# {name}: Sobol indices at {d['sobol']['travel_mm']:+.0f} mm "
            f"({d['sobol']['base_samples']} base samples, {d['sobol']['evaluations']} solves; "
            f"{ci['confidence']:.0%} intervals) beside the MVFO variance shares"
        )
        keys = sorted(total, key=lambda k: -total[k])[:top]
        print_table(
            ["variable", "MVFO share", "Sobol first", "first CI", "Sobol total", "total CI"],
            [
                [
                    k,
                    f"{d['importance_mvfo'][k]:.3f}",
                    f"{first[k]:.3f}",
                    f"{ci['first'][k][0]:.3f} .. {ci['first'][k][1]:.3f}",
                    f"{total[k]:.3f}",
                    f"{ci['total'][k][0]:.3f} .. {ci['total'][k][1]:.3f}",
                ]
                for k in keys
            ],
        )


def ppm_text(v: float | None) -> str:
    """ppm as a quality engineer reads it: whole ppm, significant digits below 10."""
    if v is None:
        return "n/a"
    return f"{v:.0f}" if v >= 10 else f"{v:.3g}"


def print_quality_table(out: dict) -> None:
    """ppm outside the band (and Cpk) at each method's worst position, one row per
    characteristic and method."""
    rows = []
    for name in ("toe", "camber", "caster"):
        if name not in out:
            continue
        d = out[name]
        m = d["min_mvfo"]
        rows.append(
            [
                name,
                "MVFO",
                f"{m['travel_mm']:+.0f}",
                f"{m['value']:.4f}",
                ppm_text(m["ppm"]),
                "",
                f"{m['cpk']:.3f}",
            ]
        )
        for key in ("form", "sorm", "is", "mc"):
            if f"min_{key}" not in d:
                continue
            m = d[f"min_{key}"]
            ci = m.get("ppm_ci")
            val = "n/a" if m["value"] is None else f"{m['value']:.4f}"
            rows.append(
                [
                    name,
                    key.upper(),
                    f"{m['travel_mm']:+.0f}",
                    val,
                    ppm_text(m["ppm"]),
                    f"{ppm_text(ci[0])} .. {ppm_text(ci[1])}" if ci else "",
                    f"{m['cpk']:.3f}" if "cpk" in m else "",
                ]
            )
    print("# ppm outside the band at each method's worst position")
    print_table(["characteristic", "method", "travel [mm]", "R", "ppm", "ppm 95% CI", "Cpk"], rows)


def print_axle_reliability(out: dict, *, wrote: str | None = None) -> None:
    """The summary of ``macpherson reliability --axle``'s dictionary: per axle
    characteristic its band, MVFO minimum, whole-range value, FORM and Monte Carlo at the
    minimum, and the top tolerances (``wrote``: the JSON file written, named last)."""
    from macpherson.axle.tolerances import AXLE_LIMITS
    from macpherson.characteristics.registry import unit_key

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
            flag = ""
            if c.get("retried_samples"):
                flag = (
                    f" ({c['retried_samples']} retried by continuation from the nominal design,"
                    f" {c['failed_samples']} of them did not assemble even so: outside)"
                )
            elif c["failed_samples"]:
                flag = f" ({c['failed_samples']} did not assemble)"
            print(
                f"               nonlinear Monte Carlo ({c['samples']} samples) at the MVFO "
                f"minimum: {c['value']:.4f} [{c['ci'][0]:.4f}, {c['ci'][1]:.4f}]{flag}"
            )
        top = sorted(d["importance_mvfo"].items(), key=lambda kv: -kv[1])[:3]
        print(
            "               top tolerances at the minimum: "
            + ", ".join(f"{k} {v:.1%}" for k, v in top)
        )
    if wrote is not None:
        print(f"# wrote {wrote}")
