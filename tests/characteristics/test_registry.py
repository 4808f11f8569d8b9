"""The characteristic registry: one definition per characteristic, every list and key derived
from it; a characteristic added in one place appears in the sweep, its files and its
sensitivities."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import macpherson as mp
from macpherson.characteristics.features import CENTRE, feature_names
from macpherson.characteristics.registry import (
    CHARACTERISTICS,
    KINDS,
    SOURCES,
    VIEWS,
    Characteristic,
    column_key,
    names,
    register,
    registered,
    unit_key,
)
from macpherson.characteristics.screw import screw_keys, vehicle_keys
from macpherson.cli.main import main
from macpherson.sensitivity.direct import DERIVED, sensitivity_sweep

from ..conftest import URDF_DIR


def _wheel_centre_dz() -> Characteristic:
    """A throwaway characteristic: the wheel-centre height above design, which must equal the
    imposed travel at every position (an independent check of its value)."""
    return Characteristic(
        "wheel_centre_dz_test",
        "mm",
        1e3,
        "upward positive",
        "wheel",
        "features",
        "wheel-centre z minus its design value",
        "complex step on the features",
        lambda x, ctx: x[..., CENTRE][..., 2] - ctx.centre0[2],
        order=85,
    )


def test_every_characteristic_is_complete():
    assert list(CHARACTERISTICS)[:2] == ["toe", "camber"]  # report order
    for name, ch in CHARACTERISTICS.items():
        assert ch.name == name and ch.kind in KINDS and ch.source in SOURCES, name
        assert ch.unit and ch.factor > 0 and ch.sign and ch.formula and ch.gradient, name
        assert ch.views <= VIEWS.keys(), name
        assert (ch.value is None) == (ch.source == "equilibrium"), name
    keys = [column_key(n) for n in CHARACTERISTICS]
    assert len(set(keys)) == len(keys)


def test_keys_are_built_one_way():
    # the three builders of old disagreed for '%': one function now (docs/conventions.md)
    assert column_key("anti_dive") == "anti_dive_percent" == CHARACTERISTICS["anti_dive"].key
    assert column_key("wheel_rate") == "wheel_rate_N_per_mm"
    assert column_key("roll_camber", prefix="kinematic_") == "kinematic_roll_camber_deg_per_deg"
    assert column_key("toe", prefix="std_") == "std_toe_deg"
    assert unit_key("N mm/deg") == "N_mm_per_deg"


def test_lists_are_derived_from_the_registry():
    assert feature_names() == names(source="features")
    assert DERIVED == ("wheel_rate",) + screw_keys()
    assert vehicle_keys() == ("anti_dive", "anti_lift", "anti_squat", "ride_rate")
    assert names(view="steer") == ("toe", "camber", "caster", "kpi", "scrub_radius", "trail")


def test_registration_errors():
    with pytest.raises(ValueError, match="'toe' is already registered"):
        register(CHARACTERISTICS["toe"])
    with pytest.raises(ValueError, match="kind 'tyre' not in"):
        Characteristic("x", "mm", 1e3, "+", "tyre", "features", "f", "g", lambda x, c: x)
    with pytest.raises(ValueError, match="a value function is needed exactly when"):
        Characteristic("x", "mm", 1e3, "+", "wheel", "features", "f", "g")
    with pytest.raises(ValueError, match="views .* not in"):
        Characteristic("x", "N", 1.0, "+", "load", "equilibrium", "f", "g", views={"plot"})


def test_a_registered_characteristic_appears_everywhere(tmp_path):
    """One registration: the sweep's values and design, its JSON and CSV keys and the exact
    sensitivities carry it; outside the block it is gone again."""
    spec = mp.load_spec(URDF_DIR / "macpherson.urdf")
    tol = mp.load_tolerances(URDF_DIR / "macpherson.tolerances.toml", spec)
    travel = np.array([-0.03, 0.0, 0.02, 0.05])
    name = "wheel_centre_dz_test"
    csv_path, json_path = tmp_path / "s.csv", tmp_path / "s.json"
    with registered(_wheel_centre_dz()):
        assert (
            list(CHARACTERISTICS).index(name) == list(CHARACTERISTICS).index("wheel_centre_dy") + 1
        )
        sm = mp.build_model(spec)
        res = mp.sweep(sm, travel)
        assert np.allclose(res.values[name], travel, atol=1e-9)  # the imposed travel
        assert res.design[name] == pytest.approx(0.0, abs=1e-9)
        assert res.to_dict()["wheel_centre_dz_test_mm"] == pytest.approx(travel * 1e3, abs=1e-6)
        argv = ["sweep", "--travel=-20:20:10", "--csv", str(csv_path), "--json", str(json_path)]
        assert main(argv) == 0
        sens = sensitivity_sweep(mp.build_sensitivity_model(spec, tol), tol, travel)
        # the height is imposed: no design variable moves it
        assert np.max(np.abs(sens.gradient[name])) < 1e-9
        assert np.max(np.abs(sens.gradient["toe"])) > 1e-3  # (while toe's do)
    with csv_path.open() as f:
        head = next(csv.reader(f))
    assert "wheel_centre_dz_test_mm" in head
    assert head.index("wheel_centre_dz_test_mm") == head.index("wheel_centre_dy_mm") + 1
    assert "wheel_centre_dz_test_mm" in json.loads(json_path.read_text())
    # not left registered
    assert name not in CHARACTERISTICS
    assert name not in mp.sweep(sm, [0.0]).values


def test_every_characteristic_is_in_the_conventions_doc():
    """docs/conventions.md's table lists every registered characteristic with its unit and
    sign (names, signs and standards are stated there and in the registry)."""
    text = (URDF_DIR.parent / "docs" / "conventions.md").read_text()
    for name, ch in CHARACTERISTICS.items():
        row = [ln for ln in text.splitlines() if ln.startswith(f"| `{name}` |")]
        assert row, name
        assert f"| {ch.unit} |" in row[0] and ch.sign in row[0], name
