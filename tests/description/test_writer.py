"""``table_toml``: a hardpoint table written back as TOML reads back as the same table."""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

from macpherson.description.chrono import load_chrono
from macpherson.description.hardpoints import HardpointTable, load_hardpoints, parse_hardpoints
from macpherson.description.writer import table_toml, toml_key, toml_value

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = sorted((ROOT / "urdf").glob("*.hardpoints.toml"))
CHRONO = sorted((ROOT / "tests" / "data" / "chrono").glob("*.json"))
#: Written in the project frame and mm whatever the source's frame and unit.
NOT_WRITTEN = ("path", "source_frame", "unit")


def assert_same(a, b, where: str = "table") -> None:
    """Deep equality of two tables' values: numbers to 1e-12 (relative, or absolute: m, the
    mm values are written to 9 decimals), everything else exactly."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            if not (isinstance(a, HardpointTable) and f.name in NOT_WRITTEN):
                assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), where
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=where)
    elif isinstance(a, Mapping):
        assert isinstance(b, Mapping) and list(a.keys()) == list(b.keys()), where
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, tuple | list):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-12), where
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


def round_trip(table: HardpointTable) -> HardpointTable:
    return parse_hardpoints(tomllib.loads(table_toml(table)), path="<written>")


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.name)
def test_bundled_tables_round_trip(path):
    table = load_hardpoints(path)
    again = round_trip(table)
    assert_same(table, again)
    assert_same(again, round_trip(again))


def test_bundled_strut_keeps_its_stops_and_tolerances():
    table = load_hardpoints(ROOT / "urdf" / "macpherson.hardpoints.toml")
    assert set(table.stops) == {"jounce_bumper", "rebound_stop"} and table.tolerances
    again = round_trip(table)
    assert set(again.stops) == set(table.stops)
    assert again.tolerances == table.tolerances


@pytest.mark.parametrize("path", CHRONO, ids=lambda p: p.name)
def test_imported_chrono_tables_round_trip(path):
    table = load_chrono(path).table
    assert_same(table, round_trip(table))


def _everything() -> dict:
    """A table with every section the reader reads, in ISO 8855 and metres: coordinate and
    named stop ends, a rebound stop on another link, bushing axes, universal joints, a spin
    axis, a preloaded spring and a tolerance section."""
    d = tomllib.loads((ROOT / "urdf" / "macpherson.hardpoints.toml").read_text())
    d.update(frame="iso8855", unit="m", side="left", name="n", title="t", generated_by="g")
    for k, v in d["hardpoints"].items():
        d["hardpoints"][k] = [-v[0] / 1e3, -v[1] / 1e3, v[2] / 1e3]
    w = d["wheel"]
    w["centre"] = [-w["centre"][0] / 1e3, -w["centre"][1] / 1e3, w["centre"][2] / 1e3]
    w.update(tyre_radius=0.3, width=0.215, spin_axis=[0.01, -1.0, 0.02])
    w.pop("static_toe", None), w.pop("static_camber", None)
    s = d["spring"]
    for k in ("upper", "lower"):
        s[k] = [-s[k][0] / 1e3, -s[k][1] / 1e3, s[k][2] / 1e3]
    s.pop("free_length")
    s.update(preload=5800.0, on="knuckle")
    d["bushings"]["A"]["axis"] = [1.0, 0.1, 0.05]
    d["rack"] = {"axis": [0.0, -1.0, 0.01], "travel": 0.07}
    d["universal"] = {"T": {"chassis": [1.0, 0.0, 0.0], "link": [0.0, 0.0, 1.0]}}
    d["bump_stops"] = {
        "named": {
            "upper": "C",
            "lower": "spring.lower",
            "clearance": 0.05,
            "deflection_mm": [0, 5, 20],
            "force_N": [0, 100.5, 4000],
        },
        "coords": {
            "type": "rebound",
            "upper": [-1.0, -0.551, 0.605],
            "lower": [-0.99, -0.5756, 0.3525],
            "on": "knuckle",
            "clearance": 0.0,
            "deflection_mm": [0.0, 2.5],
            "force_N": [0.0, 10.0],
        },
    }
    d["tolerances"]["compare_with_paper"] = True
    return d


def test_every_section_round_trips():
    table = parse_hardpoints(_everything(), path="all.toml")
    assert table.stops and table.universals and table.spring.preload == 5800.0
    again = round_trip(table)
    assert_same(table, again)
    assert again.stops["coords"].stop == "rebound" and again.stops["named"].upper == "C"
    assert again.tolerances == table.tolerances and again.side == -1
    for name in table.stops:
        for a, b in zip(table.stop_ends(name), again.stop_ends(name), strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_mirrored_table_round_trips():
    table = parse_hardpoints(_everything(), path="all.toml").mirrored()
    assert_same(table, round_trip(table))


def test_toml_value_writes_what_tomllib_reads():
    value = {"a": [1, 2.5, "x"], "b": {"c": True, "d": [{"e": -0.0}]}, "f": 'q"\\'}
    assert tomllib.loads(f"v = {toml_value(value)}")["v"] == value
    assert toml_value(np.float64(1.5)) == "1.5" and toml_key("a b") == '"a b"'
    with pytest.raises(TypeError):
        toml_value(object())
