"""Design comparison: names, design-position values and differences, the folder written whole,
and one-line errors."""

from __future__ import annotations

import csv
import html
import re

import numpy as np
import pytest

import macpherson as mp
from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.events.steering import steering_sweep
from macpherson.exceptions import FormatError, OutputPathError
from macpherson.output import compare

TABLE = names(view="table")


@pytest.fixture(scope="module")
def results(strut_spec):
    grid = mp.travel_grid("-40:40:40")
    other = mp.load_spec(mp.bundled("double_wishbone.urdf"))
    return {
        "strut": mp.sweep(mp.build_model(strut_spec), grid).to_dict(),
        "dw": mp.sweep(mp.build_model(other), grid).to_dict(),
    }


def test_design_names_are_stems_deduplicated():
    got = compare.design_names(
        ["a/x.urdf", "b/x.urdf", "my.hardpoints.toml", "macpherson", "r.json", "x"]
    )
    assert got == ["x", "x-2", "my", "macpherson", "r", "x-3"]


def test_values_and_differences_are_the_sweeps_design_values(results):
    c = compare.compare_results(results)
    assert c.keys == tuple(CHARACTERISTICS[n].key for n in TABLE)
    with pytest.raises(TypeError):
        c.values["strut"]["toe_deg"] = 0.0  # frozen deeply
    head, rows = compare.comparison_table(c, text=False)
    assert head == ["characteristic", "unit", "strut", "dw", "dw - strut", "sign"]
    for row, key in zip(rows, c.keys, strict=True):
        ch = CHARACTERISTICS[row[0]]
        a, b = results["strut"]["design"][key], results["dw"]["design"][key]
        assert (row[1], row[-1]) == (ch.unit, ch.sign)
        assert row[2:5] == [a, b, b - a]


def test_steering_values_at_rack_zero(strut_spec):
    sm = mp.build_model(strut_spec)
    st = steering_sweep(sm, np.array([-0.01, 0.0, 0.01])).to_dict()
    v = compare.design_values(st)
    assert "rack_mm" not in v and "steering_ratio_mm_per_deg" not in v
    assert v["steer_deg"] == pytest.approx(0.0, abs=1e-12)
    assert v["toe_deg"] == st["toe_deg"][1]
    no_zero = st | {"rack_mm": [-10.0, 5.0, 10.0]}
    with pytest.raises(FormatError, match=r"has no rack 0 position"):
        compare.design_values(no_zero, path="s.json")


def test_comparison_errors_in_one_line(results):
    with pytest.raises(FormatError, match=r"at least two designs, got 1"):
        compare.compare_results({"strut": results["strut"]})
    load = {"kind": "lateral", "slopes": {}, "load_kN": [0.0], "toe_deg": [0.0]}
    with pytest.raises(
        FormatError, match=r"^l: is a load result; a comparison takes sweep, steer or axle"
    ):
        compare.compare_results({"strut": results["strut"], "l": load})
    steer = {"rack_mm": [0.0], "steer_deg": [0.0]}
    with pytest.raises(FormatError, match=r"^s: is a steer result, strut a sweep one"):
        compare.compare_results({"strut": results["strut"], "s": steer})
    with pytest.raises(FormatError, match=r"did you mean 'camber'"):
        compare.compare_results(results, only=["cambre"])


def _html_rows(text: str) -> list[list[str]]:
    body = text.split("<tbody>")[1].split("</tbody>")[0]
    rows = [re.findall(r">([^<]*)</td>", tr) for tr in body.split("</tr>") if "<td" in tr]
    return [[html.unescape(c) for c in row] for row in rows]


def test_folder_holds_the_figures_table_and_page(results, tmp_path):
    c = compare.compare_results(results, only=["toe", "camber", "wheel_rate"])
    out = tmp_path / "cmp"
    written = compare.write_comparison(c, out, note="a note.")
    expected = {"compare.html", "compare.csv", "toe_deg.png", "camber_deg.png"}
    expected |= {"wheel_rate_N_per_mm.png"}
    assert {p.name for p in written} == expected == {p.name for p in out.iterdir()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp"]  # nothing beside it
    page = (out / "compare.html").read_text()
    assert "data:image/png;base64," in page and "http" not in page.split("<body>")[1]
    rows = _html_rows(page)
    assert [r[0] for r in rows] == ["toe", "camber", "wheel_rate"]
    for r in rows:
        key = CHARACTERISTICS[r[0]].key
        a, b = results["strut"]["design"][key], results["dw"]["design"][key]
        assert r[1] == CHARACTERISTICS[r[0]].unit
        assert float(r[2]) == pytest.approx(a, rel=1e-5)
        assert float(r[3]) == pytest.approx(b, rel=1e-5)
        assert float(r[4]) == pytest.approx(b - a, rel=1e-5, abs=1e-9)
    with open(out / "compare.csv", newline="") as fh:
        table = list(csv.reader(fh))
    assert table[0][:5] == ["characteristic", "unit", "strut", "dw", "dw - strut"]
    assert float(table[2][4]) == pytest.approx(
        results["dw"]["design"]["camber_deg"] - results["strut"]["design"]["camber_deg"],
        rel=1e-9,
    )
    for p in (out / "toe_deg.png",):
        assert p.read_bytes().startswith(b"\x89PNG")


def test_folder_replaced_whole_and_foreign_files_refused(results, tmp_path):
    out = tmp_path / "cmp"
    compare.write_comparison(compare.compare_results(results, only=["toe", "camber"]), out)
    compare.write_comparison(compare.compare_results(results, only=["toe"]), out)
    assert sorted(p.name for p in out.iterdir()) == ["compare.csv", "compare.html", "toe_deg.png"]
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputPathError, match=r"holds 1 file\(s\) the comparison does not write"):
        compare.check_compare_dir(out)
    with pytest.raises(OutputPathError, match=r"the comparison does not write \(notes.txt\)"):
        compare.write_comparison(compare.compare_results(results, only=["toe"]), out)
    assert (out / "toe_deg.png").exists() and (out / "notes.txt").read_text() == "mine"
