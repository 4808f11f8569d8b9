"""Reliability of the axle's alignment specifications: MVFO (paper section 4, eq. 26-31)
from the exact axle sensitivities (:mod:`macpherson.axle.sensitivity` over parallel travel,
:mod:`macpherson.axle.roll_sensitivity` over the roll event) with both sides' tolerances as
one random vector (:class:`~macpherson.axle.tolerances.AxleToleranceSpec`: independent
sides, or correlated through ``side_correlation``), and the first-order model's
whole-range reliability.

Each axle characteristic with an ``[axle_limits]`` band (``total_toe``, ``cross_camber``,
``cross_caster`` over parallel travel; ``roll_steer`` over the roll event, its
:class:`TravelReliability` ``travel`` then the roll angles [rad]) must stay inside
``nominal +- band`` about its nominal curve, as the corner's toe, camber and caster do
(:func:`~macpherson.analysis.travel_reliability.mvfo_curves`, the same interval event and
the same first-order moments: the copula's linear correlation, the distributions' standard
deviations).
"""

from __future__ import annotations

import numpy as np

from macpherson.analysis.estimates import PointEstimate
from macpherson.analysis.position_reliability import form_at
from macpherson.analysis.sampling import SamplingOptions
from macpherson.analysis.travel_reliability import (
    TravelReliability,
    mvfo_curves,
    whole_travel_linear,
)
from macpherson.axle.description import AxleSpec
from macpherson.axle.monte_carlo import axle_monte_carlo_at
from macpherson.axle.position_model import NAMES, AxlePositionModel
from macpherson.axle.roll_model import AxleRollModel
from macpherson.axle.roll_sensitivity import roll_steer_sensitivity
from macpherson.axle.sensitivity import (
    AxleSensitivity,
    axle_sensitivity_sweep,
    build_axle_sensitivity_model,
)
from macpherson.axle.tolerances import AXLE_LIMITS, AxleToleranceSpec
from macpherson.characteristics.registry import unit_key
from macpherson.exceptions import AssemblyError, ConvergenceError, ModelError

__all__ = [
    "axle_mvfo",
    "axle_reliability_summary",
    "axle_travel_reliability",
    "axle_whole_travel_linear",
]

_DEG = 180.0 / np.pi
#: FORM is not run where MVFO's reliability index exceeds this (R = 1 to double precision;
#: the design point would lie far outside any assembling design).
_BETA_SKIP = 8.0


def axle_mvfo(
    sens: AxleSensitivity, *, tolerances: np.ndarray | None = None
) -> dict[str, TravelReliability]:
    """MVFO reliability of every axle characteristic with a band that ``sens`` has (the
    characteristics of its event), at every position.

    Args:
        sens: Axle sensitivity sweep (parallel travel) or roll-steer sensitivities (roll).
        tolerances: Tolerances in file units, per axle variable (default: the file's).

    Raises:
        ToleranceFileError: the tolerance file has no ``[axle_limits]``.
    """
    atol = sens.tolerances
    atol.require_axle_limits()
    curves = {
        lim.characteristic: (
            lim.band,
            sens.values[lim.characteristic],
            sens.gradient[lim.characteristic],
        )
        for lim in atol.axle_limits
        if lim.characteristic in sens.gradient
    }
    return mvfo_curves(atol, curves, sens.travel, tolerances=tolerances)


def axle_whole_travel_linear(
    sens: AxleSensitivity,
    tr: dict[str, TravelReliability],
    *,
    n_samples: int = 200_000,
    seed: int = 0,
) -> dict[str, PointEstimate]:
    """P(inside the band at every position) under the first-order model of the axle
    characteristics (:func:`~macpherson.analysis.travel_reliability.whole_travel_linear`
    with both sides' random vector)."""
    return whole_travel_linear(sens, tr, n_samples=n_samples, seed=seed)  # type: ignore[arg-type]


def axle_travel_reliability(
    spec: AxleSpec,
    atol: AxleToleranceSpec,
    travel: np.ndarray,
    *,
    mode: str = "compliant",
    bar: bool = True,
    roll: np.ndarray | None = None,
) -> tuple[list[AxleSensitivity], dict[str, TravelReliability]]:
    """MVFO reliability of the axle specifications from in-memory objects: builds the axle
    with each side's parameter sites, sweeps the sensitivities over parallel travel
    ``travel`` [m] (and over the roll event at ``roll`` [rad] when the file limits
    ``roll_steer``; default -3..3 deg in 0.5 deg steps) and applies :func:`axle_mvfo`.

    Returns:
        The sensitivities (parallel travel, then the roll event if limited) and the
        reliability per limited characteristic.

    Raises:
        ToleranceFileError: the tolerances have no ``[axle_limits]``.
    """
    atol.require_axle_limits()
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    sens = [axle_sensitivity_sweep(am, atol, np.asarray(travel, float))]
    if any(lim.characteristic == "roll_steer" for lim in atol.axle_limits):
        grid = np.radians(np.arange(-3.0, 3.0 + 1e-9, 0.5)) if roll is None else roll
        sens.append(roll_steer_sensitivity(am, atol, np.asarray(grid, float)))
    out: dict[str, TravelReliability] = {}
    for s in sens:
        out.update(axle_mvfo(s))
    return sens, out


def axle_reliability_summary(
    spec: AxleSpec,
    atol: AxleToleranceSpec,
    travel: np.ndarray,
    *,
    mode: str = "compliant",
    bar: bool = True,
    roll: np.ndarray | None = None,
    method: str = "mvfo",
    seed: int = 0,
    sampling: SamplingOptions | None = None,
) -> dict:
    """The axle specifications' reliability as the JSON of ``macpherson reliability
    --axle`` (docs/kc-events.md): MVFO over parallel travel ``travel`` [m] and over the roll
    event ``roll`` [rad] (default -3..3 deg by 0.5) for roll steer, the first-order model's
    whole-range reliability (``seed``), and with ``method`` ``"form"`` FORM, ``"mc"`` Monte
    Carlo (``sampling``) on the full nonlinear axle at each characteristic's MVFO minimum.

    Raises:
        ModelError: an unknown method; ToleranceFileError: no ``[axle_limits]``.
    """
    if method not in ("mvfo", "form", "mc"):
        raise ModelError(
            f"method {method!r} is not available at axle level (valid: mvfo, form, mc)"
        )
    atol.require_axle_limits()
    am = build_axle_sensitivity_model(spec, atol, mode=mode, bar=bar)
    limited = {lim.characteristic for lim in atol.axle_limits}
    sweeps = []
    if limited - {"roll_steer"}:
        sweeps.append(axle_sensitivity_sweep(am, atol, travel))
    roll = np.radians(np.arange(-3.0, 3.0 + 1e-9, 0.5)) if roll is None else roll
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
        "travel_mm": (np.asarray(travel) * 1e3).tolist(),
        "roll_deg": (roll * _DEG).tolist(),
        "methods": ["mvfo"],
        "variables": list(atol.names),
    }
    limits: dict = {}
    for sens in sweeps:
        tr = axle_mvfo(sens)
        whole = axle_whole_travel_linear(sens, tr, seed=seed)
        at, af = ("roll_deg", _DEG) if sens.event == "roll" else ("travel_mm", 1e3)
        for name, t in tr.items():
            unit, f, _ = AXLE_LIMITS[name]
            u = unit_key(unit)
            names = [v.name for v in atol.variables]
            out[name] = {
                "event": sens.event,
                at: (t.travel * af).tolist(),
                f"nominal_{u}": (t.nominal * f).tolist(),
            } | t.mvfo_dict(names, factor=f, unit=u, at=at, at_factor=af)
            out[name]["whole_travel_linear"] = whole[name].sampled_dict()
            limits[name] = t
    if method == "mc":
        out["methods"] = ["mc", "mvfo"]
        _monte_carlo(out, spec, atol, mode, bar, limits, sampling)
    if method == "form":
        out["methods"] = ["form", "mvfo"]
        _form(out, am, atol, limits)
    return out


def _monte_carlo(out: dict, spec, atol, mode: str, bar: bool, tr: dict, sampling) -> None:
    """Monte Carlo on the full nonlinear axle at each characteristic's worst MVFO point."""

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
        options=sampling,
    )
    for name, ests in mc.items():
        at, af = ("roll_deg", _DEG) if AXLE_LIMITS[name][2] == "roll" else ("travel_mm", 1e3)
        e = ests[0]
        entry = {
            at: e.travel * af,
            **e.sampled_dict(),
            "failed_samples": e.failed_samples,
            "design": "random" if sampling is None else sampling.design,
        }
        out[name]["reliability_mc"] = entry
        out[name]["min_mc"] = entry


def _form(out: dict, am, atol, tr: dict) -> None:
    """FORM on the full nonlinear axle at each characteristic's worst MVFO point: the
    parallel-travel position (:class:`~macpherson.axle.position_model.AxlePositionModel`)
    or, for roll steer, the roll angle (:class:`~macpherson.axle.roll_model.AxleRollModel`:
    each iterate's own roll event)."""

    models: dict[float, AxlePositionModel] = {}
    for name, t in tr.items():
        s = float(t.travel[t.min_index])
        at, af = ("travel_mm", 1e3) if name in NAMES else ("roll_deg", _DEG)
        nom = float(t.nominal[t.min_index])
        beta = min(float(t.beta_lower[t.min_index]), float(t.beta_upper[t.min_index]))
        if beta > _BETA_SKIP:  # the design point would be thousands of sigma out: no tail
            entry = {at: s * af, "value": 1.0, "ppm": 0.0, "converged": True}
            entry.update(calls=0, note=f"not run: MVFO beta {beta:.3g} > {_BETA_SKIP:g}")
            out[name]["reliability_form"] = out[name]["min_form"] = entry
            continue
        try:
            if name in NAMES:
                if s not in models:
                    models[s] = AxlePositionModel(am, atol, s)
                pm = models[s]
            else:
                pm = AxleRollModel(am, atol, s)
            e = form_at(pm, name, nom - t.band, nom + t.band)[0]
        except (AssemblyError, ConvergenceError) as exc:  # a design point out of reach
            entry = {at: s * af, "value": None, "ppm": None, "converged": False}
            entry["error"] = str(exc)
            out[name]["reliability_form"] = out[name]["min_form"] = entry
            continue
        entry = {
            at: s * af,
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
