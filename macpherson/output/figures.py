"""The study's figures, as PNG bytes (matplotlib, Agg backend): the characteristics with their
limit bands, ppm outside the band over the travel, the optimization history, the tolerance
importance, and histograms of the sampled characteristics. :func:`figures` gives them all, by
file name."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from macpherson.analysis.study import StudyResult  # noqa: E402
from macpherson.characteristics.registry import CHARACTERISTICS  # noqa: E402
from macpherson.output import paper  # noqa: E402
from macpherson.output.plots import PANEL_SIZE, figure_bytes  # noqa: E402
from macpherson.output.result_panels import (  # noqa: E402
    PPM_FLOOR,
    TRAVEL_LABEL,
    characteristic_label,
)
from macpherson.output.tables import LIMITED, formulation, paper_ref, ppm_text  # noqa: E402

__all__ = [
    "PPM_FLOOR",
    "png_bytes",
    "fig_characteristics",
    "fig_reliability",
    "fig_history",
    "fig_importance",
    "fig_histograms",
    "figures",
]


_WIDTH = PANEL_SIZE[0]  # [inch] a panel


def png_bytes(fig) -> bytes:
    """The PNG bytes of a matplotlib figure (:func:`~macpherson.output.plots.figure_bytes`),
    which is then closed."""
    data = figure_bytes(fig, "png")
    plt.close(fig)
    return data


def fig_characteristics(r: StudyResult) -> bytes:
    """The limited characteristics over the travel with their limit bands, the kinematic
    curves and the nominal +-3 sigma (MVFO) lines."""
    names = [n for n in LIMITED if any(lim.characteristic == n for lim in r.tolerances.limits)]
    fig, axes = plt.subplots(1, len(names), figsize=(_WIDTH * len(names), 3.6), squeeze=False)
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
        ax.set_xlabel(TRAVEL_LABEL)
        ax.set_ylabel(characteristic_label(name))
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(
        "Characteristics over the travel with their limit bands" + paper_ref(r, "paper Figs. 4-6")
    )
    fig.tight_layout()
    return png_bytes(fig)


def fig_reliability(r: StudyResult) -> bytes:
    """ppm outside the band, ``1e6 (1 - R)``, over the travel on a log axis, with the
    target's ``1e6 (1 - target)`` line (paper Figs. 7-12 drawn as a quality engineer reads
    them: whether an optimum clears the target is the distance below the line)."""
    names = list(r.initial)
    fig, axes = plt.subplots(1, len(names), figsize=(_WIDTH * len(names), 3.6), squeeze=False)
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
        ax.set_xlabel(TRAVEL_LABEL)
        ax.set_ylabel(f"ppm {name} outside its band")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle(
        "ppm outside the band, 1e6 (1 - R), over the travel, initial and optimal"
        + paper_ref(r, "paper Figs. 7-12")
        + "\ndots: nonlinear Monte Carlo with 95 % CI (v: none outside, the upper bound)"
        + f"; floor {PPM_FLOOR:g} ppm"
    )
    fig.tight_layout()
    return png_bytes(fig)


def fig_history(r: StudyResult) -> bytes:
    """The objective of both optimizations over their iterations."""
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
    fig.suptitle("Optimization history" + paper_ref(r, "paper Fig. 13"))
    return png_bytes(fig)


def fig_importance(r: StudyResult, *, top: int = 10) -> bytes:
    """The ``top`` tolerances by MVFO variance share at each characteristic's minimum."""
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
    return png_bytes(fig)


def fig_histograms(r: StudyResult) -> bytes:
    """Histogram of each sampled characteristic at its worst position (initial design, file
    units) with the band limits, the nominal and the sampled ppm outside in the title."""
    s = r.initial_samples
    names = [n for n in r.initial if s is not None and n in s.names]
    fig, axes = plt.subplots(
        1, max(1, len(names)), figsize=(_WIDTH * max(1, len(names)), 3.4), squeeze=False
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
        ppm = ppm_text(est[0].ppm) if est else "?"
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
    return png_bytes(fig)


def figures(r: StudyResult) -> dict[str, bytes]:
    """Every figure of the report: file name -> PNG bytes, in the report's order."""
    return {
        "fig_characteristics.png": fig_characteristics(r),
        "fig_reliability.png": fig_reliability(r),
        "fig_history.png": fig_history(r),
        "fig_importance.png": fig_importance(r),
        "fig_histograms.png": fig_histograms(r),
    }
