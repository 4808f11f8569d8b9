"""The result panels and the plotting helper: every result kind recognized by its keys,
labels from the registry and the event modules, overlays, and one-line errors for what is not
a result."""

from __future__ import annotations

import json

import numpy as np
import pytest

import macpherson as mp
from macpherson.axle.events import AXLE_KEYS, AXLE_SIGNS
from macpherson.characteristics.registry import (
    CHARACTERISTICS,
    Characteristic,
    names,
    registered,
)
from macpherson.events.steering import STEERING_QUANTITIES, steering_sweep
from macpherson.exceptions import FormatError
from macpherson.output import plots, result_panels

TABLE = names(view="table")


@pytest.fixture(scope="module")
def strut_model(strut_spec):
    return mp.build_model(strut_spec, mode="compliant")


@pytest.fixture(scope="module")
def sweeps(strut_model, strut_spec):
    grid = mp.travel_grid("-40:40:20")
    kin = mp.sweep(mp.build_model(strut_spec, mode="kinematic"), grid)
    return {"compliant": mp.sweep(strut_model, grid), "kinematic": kin}


@pytest.fixture(scope="module")
def steer_dict(strut_model):
    return steering_sweep(strut_model, np.array([-0.01, 0.0, 0.01])).to_dict()


def _axle(n: int = 5) -> dict:
    roll = np.linspace(-2.0, 2.0, n)
    return {
        "kind": "axle",
        "event": "roll",
        "mode": "kinematic",
        "abscissa": "roll_deg",
        "roll_deg": roll.tolist(),
        "left": {"toe_deg": (0.1 * roll).tolist(), "camber_deg": (-0.5 * roll).tolist()},
        "right": {"toe_deg": (-0.1 * roll).tolist(), "camber_deg": (0.5 * roll).tolist()},
        "total_toe_deg": [0.0] * n,
        "cross_camber_deg": (-roll).tolist(),
        "roll_stiffness_Nm_per_deg": [900.0] * n,
        "warnings": [],
    }


def _reliability() -> dict:
    return {
        "mode": "compliant",
        "relative": False,
        "travel_mm": [-40.0, 0.0, 40.0],
        "methods": ["form", "mvfo"],
        "variables": ["a"],
        "toe": {
            "band_deg": 0.2,
            "reliability_mvfo": [0.9, 0.99, 1.0],
            "ppm_mvfo": [1e5, 1e4, 0.0],
            "reliability_form": {"travel_mm": [-40.0], "value": [0.9], "ppm": [1.2e5]},
        },
    }


def _load() -> dict:
    return {
        "kind": "lateral",
        "travel_mm": 0.0,
        "slopes": {},
        "load_kN": [-1.0, 0.0, 1.0],
        "toe_deg": [0.1, 0.0, -0.1],
        "centre_dy_mm": [0.3, 0.0, -0.3],
    }


def test_every_kind_is_recognized_by_its_keys(sweeps, steer_dict):
    found = [
        result_panels.result_kind(d)
        for d in (sweeps["compliant"].to_dict(), steer_dict, _load(), _reliability(), _axle())
    ]
    assert found == ["sweep", "steer", "load", "reliability", "axle"]


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"foo": 1}, r"<data>: is not a result of macpherson sweep.*\(keys: foo\)"),
        ({}, r"is not a result .*an empty object"),
        ([1, 2], r"is not a result .*a JSON list, not an object"),
        ({"kind": "axle", "left": {}}, r"is not a result"),
    ],
)
def test_unknown_data_is_refused_in_one_line(data, match):
    with pytest.raises(FormatError, match=match):
        result_panels.result_kind(data)


def test_sweep_panels_carry_the_registry_unit_and_sign(sweeps):
    d = sweeps["compliant"].to_dict()
    rp = result_panels.result_plot(d)
    assert rp.default == TABLE and rp.xlabel == "wheel travel [mm]"
    toe = next(p for p in rp.panels if p.name == "toe")
    assert toe.ylabel == f"toe [deg] ({CHARACTERISTICS['toe'].sign})"
    np.testing.assert_allclose(toe.curves[0].y, np.degrees(sweeps["compliant"].values["toe"]))
    fig = plots.plot_result(d)
    assert len([ax for ax in fig.axes if ax.axison]) == len(TABLE)


def test_labels_are_read_from_the_registry_not_retyped():
    ch = Characteristic(
        "zz_probe", "N/mm", 1e-3, "a sign phrase only here", "wheel", "equilibrium", "f", "g"
    )
    with registered(ch):
        assert result_panels.key_label("zz_probe_N_per_mm") == (
            "zz_probe",
            "zz_probe [N/mm] (a sign phrase only here)",
        )
        assert result_panels.key_label("cross_zz_probe_N_per_mm")[1] == (
            "cross zz_probe [N/mm] (a sign phrase only here; left - right)"
        )
    unit, sign = STEERING_QUANTITIES["steer"]
    assert result_panels.key_label("steer_deg") == ("steer", f"steer [{unit}] ({sign})")
    assert result_panels.key_label("roll_stiffness_Nm_per_deg") == (
        "roll_stiffness",
        f"roll_stiffness [Nm/deg] ({AXLE_SIGNS['roll_stiffness_Nm_per_deg']})",
    )
    assert result_panels.key_label("zz_unknown_mm") == ("zz_unknown", "zz_unknown [mm]")


def test_every_axle_key_has_a_sign_in_its_label():
    """Every axle key gets its sign: a registered characteristic's key and total_/cross_
    from the characteristic, the others from the axle module's AXLE_SIGNS (none left with
    a unit only)."""
    registered = {ch.key: ch for ch in CHARACTERISTICS.values()}
    for key in AXLE_KEYS:
        if key in registered:
            assert result_panels.key_label(key)[1].endswith(f"({registered[key].sign})"), key
        elif key.startswith(("total_", "cross_")):
            assert "; left " in result_panels.key_label(key)[1], key
        else:
            assert key in AXLE_SIGNS, key
            assert result_panels.key_label(key)[1].endswith(f"({AXLE_SIGNS[key]})"), key
    assert set(AXLE_SIGNS) <= set(AXLE_KEYS)
    assert result_panels.key_label("ackermann_percent")[1].startswith("ackermann [%] (")


def test_steer_plot_against_rack_travel(steer_dict):
    rp = result_panels.result_plot(steer_dict)
    assert rp.xlabel.startswith("rack [mm]")
    assert [p.key for p in rp.panels][:2] == ["steer_deg", "toe_deg"]
    fig = plots.plot_result(steer_dict, only=["steer", "toe_deg"])
    assert len([ax for ax in fig.axes if ax.axison]) == 2
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_xdata(), [-10.0, 0.0, 10.0])


def test_load_plot_against_the_load_with_its_iso_sign():
    rp = result_panels.result_plot(_load())
    assert rp.xlabel == "lateral load [kN] (ISO: + to the left)"
    assert [p.name for p in rp.panels] == ["toe", "centre_dy"]
    assert "outboard positive" in rp.panels[1].ylabel


def test_reliability_plot_is_ppm_on_a_log_axis_with_the_nonlinear_points():
    fig = plots.plot_result(_reliability())
    (ax,) = [a for a in fig.axes if a.axison]
    assert ax.get_yscale() == "log" and "+-0.2 deg" in ax.get_ylabel()
    mvfo, form = ax.get_lines()
    np.testing.assert_allclose(mvfo.get_ydata(), [1e5, 1e4, result_panels.PPM_FLOOR])
    assert form.get_linestyle() == "None" and form.get_xdata()[0] == -40.0


def test_axle_left_and_right_on_one_panel_axle_keys_in_their_own():
    data = _axle()
    rp = result_panels.result_plot(data)
    assert rp.xlabel == "body roll angle [deg]"
    assert rp.default == ("toe", "camber", "total_toe", "cross_camber", "roll_stiffness")
    fig = plots.plot_result(data)
    axes = [ax for ax in fig.axes if ax.axison]
    assert len(axes) == 5
    left, right = axes[0].get_lines()
    assert (left.get_label(), right.get_label()) == ("left", "right")
    np.testing.assert_allclose(right.get_ydata(), data["right"]["toe_deg"])
    assert "(top outward positive; left - right)" in axes[3].get_ylabel().replace("\n", " ")


def test_axle_with_an_unknown_abscissa_is_refused():
    data = _axle() | {"abscissa": "speed_kph"}
    with pytest.raises(FormatError, match=r"abscissa 'speed_kph' is not one of travel_mm"):
        result_panels.result_plot(data)


def test_a_series_of_the_wrong_length_is_refused():
    data = _axle()
    data["left"]["toe_deg"] = [0.0, 1.0, 2.0, 3.0, 4.0]
    data["right"]["toe_deg"] = [0.0, 1.0]
    with pytest.raises(FormatError, match=r"'right.toe_deg' has 2 values, its abscissa 5"):
        result_panels.result_plot(data)
    bad = _reliability()
    bad["toe"]["ppm_mvfo"] = [1.0]
    with pytest.raises(FormatError, match=r"'toe.ppm_mvfo' has 1 values, its abscissa 3"):
        result_panels.result_plot(bad)


def test_only_unknown_name_suggests_the_nearest(sweeps):
    with pytest.raises(FormatError, match=r"only: no characteristic 'tow'.*did you mean 'toe'"):
        plots.plot_result(sweeps["compliant"].to_dict(), only=["tow"])


def test_read_result_errors_name_the_file(tmp_path):
    with pytest.raises(FormatError, match=r"missing.json: cannot be read"):
        result_panels.read_result(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(FormatError, match=r"bad.json: is not JSON \(.*line 1"):
        result_panels.read_result(bad)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"hello": [1]}))
    with pytest.raises(FormatError, match=r"other.json: is not a result of macpherson"):
        result_panels.read_result(other)


def test_plot_sweeps_overlays_one_figure_per_characteristic(sweeps):
    figs = plots.plot_sweeps(sweeps)
    assert list(figs) == [CHARACTERISTICS[n].key for n in TABLE]
    (ax,) = figs["camber_deg"].axes
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == ["compliant", "kinematic"]
    for ln, res in zip(lines, sweeps.values(), strict=True):
        np.testing.assert_allclose(ln.get_ydata(), np.degrees(res.values["camber"]))
    assert ax.get_ylabel().startswith("camber [deg]")


def test_plot_results_refuses_mixed_kinds(sweeps):
    with pytest.raises(FormatError, match=r"results of different kinds \(axle, sweep\)"):
        plots.plot_results({"a": sweeps["compliant"].to_dict(), "b": _axle()})
    with pytest.raises(FormatError, match=r"no result given"):
        plots.plot_results({})


def test_figure_bytes_png_and_svg():
    fig = plots.plot_result(_axle(), only=["toe"])
    png, svg = plots.figure_bytes(fig), plots.figure_bytes(fig, "svg")
    assert png.startswith(b"\x89PNG") and len(png) > 1000
    assert b"<svg" in svg and svg == plots.figure_bytes(fig, "svg")  # no date inside
