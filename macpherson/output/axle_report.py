"""The axle section of the study report (``macpherson study --axle``): its table (the
axle's Table 4: reliability of the axle specifications with the initial tolerances), its
figure and its JSON file."""

from __future__ import annotations

import html

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from macpherson.axle.study import MODES, AxleStudy, axle_table  # noqa: E402
from macpherson.axle.tolerances import AXLE_LIMITS  # noqa: E402
from macpherson.output.plots import PANEL_SIZE, figure_bytes  # noqa: E402
from macpherson.output.result_panels import PPM_FLOOR, TRAVEL_LABEL  # noqa: E402
from macpherson.output.tables import html_table, md_table  # noqa: E402

__all__ = ["AXLE_FIGURE", "AXLE_JSON", "AXLE_TITLE", "axle_html", "axle_markdown", "fig_axle"]

#: Files of the axle section in the report folder.
AXLE_FIGURE = "fig_axle.png"
AXLE_JSON = "axle.json"
#: The section's table title.
AXLE_TITLE = "Axle specifications: reliability with the initial tolerances (MVFO)"
_DEG = 180.0 / np.pi
_STYLE = {"compliant": "-", "kinematic": "--"}
_COLOUR = {"compliant": "tab:blue", "kinematic": "tab:orange"}


def fig_axle(st: AxleStudy) -> bytes:
    """The axle characteristics over parallel travel (and roll steer over the roll angle)
    with their bands about each mode's nominal curve (top), and the ppm outside each band,
    ``1e6 (1 - R)``, per mode (bottom)."""
    names = [n for n in AXLE_LIMITS if n in st.reliability[MODES[0]]]
    w, h = PANEL_SIZE
    fig, axes = plt.subplots(2, len(names), figsize=(w * len(names), 2 * h), squeeze=False)
    for j, name in enumerate(names):
        unit, f, event = AXLE_LIMITS[name]
        top, bottom = axes[0][j], axes[1][j]
        for mode in MODES:
            t = st.reliability[mode][name]
            x = t.travel * (_DEG if event == "roll" else 1e3)
            c = _COLOUR[mode]
            top.plot(x, t.nominal * f, _STYLE[mode], color=c, label=f"{mode}, nominal")
            top.fill_between(
                x, (t.nominal - t.band) * f, (t.nominal + t.band) * f, color=c, alpha=0.12
            )
            bottom.plot(x, np.maximum(t.ppm, PPM_FLOOR), _STYLE[mode], color=c, label=mode)
        xlabel = "body roll [deg] (right side down +)" if event == "roll" else TRAVEL_LABEL
        for ax in (top, bottom):
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3, which="both")
        sign = {
            "total_toe": "left + right, toe-in +",
            "cross_camber": "left - right",
            "cross_caster": "left - right",
            "roll_steer": "d(mean steer)/d(roll), to the left +",
        }[name]
        top.set_title(f"{name} ({sign}); band +-{t.band * f:.3g} {unit}", fontsize=8)
        top.set_ylabel(f"{name} [{unit}]")
        bottom.set_yscale("log")
        bottom.set_ylabel("ppm outside the band")
        top.legend(fontsize=7, loc="best")
    fig.subplots_adjust(wspace=0.35, hspace=0.35)
    fig.suptitle(
        f"Axle specifications of {st.spec.name}: nominal curves and bands (top), ppm outside "
        "the band with the initial tolerances, MVFO (bottom)",
        fontsize=9,
    )
    data = figure_bytes(fig, "png")
    plt.close(fig)
    return data


def _intro(st: AxleStudy) -> str:
    rho = st.tolerances.side_correlation
    return (
        f"Axle `{st.spec.path}` ({'with' if st.bar else 'without'} its anti-roll bar): the "
        f"corner tolerances on each side, {'independent' if rho == 0 else f'correlated {rho:g}'}"
        " between the sides; bands of the tolerance file's [axle_limits] about the nominal "
        "curves (total toe, cross camber, cross caster over parallel travel; roll steer over "
        "the roll event). Exact axle sensitivities (both corners and the bar), MVFO."
    )


def axle_markdown(st: AxleStudy) -> str:
    """The section in Markdown (table and figure)."""
    head, rows = axle_table(st)
    return "\n".join(
        [
            f"## {AXLE_TITLE}",
            "",
            _intro(st),
            "",
            md_table(head, rows),
            "",
            f"![axle]({AXLE_FIGURE})",
            "",
            f"The curves and reliabilities: [{AXLE_JSON}]({AXLE_JSON}).",
            "",
        ]
    )


def axle_html(st: AxleStudy) -> str:
    """The section in HTML (table; the figure is among the report's figures)."""
    head, rows = axle_table(st)
    return (
        f"<h2>{html.escape(AXLE_TITLE)}</h2><p>{html.escape(_intro(st))}</p>"
        f"{html_table(head, rows)}<p>The curves and reliabilities: "
        f'<a href="{AXLE_JSON}">{AXLE_JSON}</a>.</p>\n'
    )
