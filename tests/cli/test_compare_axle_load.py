"""``macpherson compare --event load`` of axles: the table's rows at every load case equal
each axle's own ``macpherson axle --event load --json`` values, the overlays are written, and
every error path is exit 2 with one line."""

from __future__ import annotations

import csv
import json
import re

import pytest

from macpherson.cli.main import main
from macpherson.output.result_panels import read_result, result_plot

AXLES = ("macpherson", "double_wishbone")
ONLY = ["toe", "total_toe", "bar_torque"]


@pytest.fixture(scope="module")
def loads(tmp_path_factory):
    """``macpherson axle --event load --lateral=-1:1:1 --json`` of both bundled axles."""
    d = tmp_path_factory.mktemp("axle_loads")
    out = {}
    for name in AXLES:
        out[name] = d / f"{name}_load.json"
        argv = ["axle", f"{name}.axle.toml", "--event", "load", "--lateral=-1:1:1"]
        assert main([*argv, "--json", str(out[name])]) == 0
    return out


def _one_line_error(capsys, match: str) -> None:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("macpherson compare: error: "), err
    assert re.search(match, err), err


def _csv_rows(path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))[1:]


def _expected(data: dict, level: float) -> list[float]:
    i = data["load_N"].index(level)
    return [
        data["left"]["toe_deg"][i],
        data["right"]["toe_deg"][i],
        data["total_toe_deg"][i],
        data["bar_torque_Nm"][i],
    ]


@pytest.mark.parametrize("from_files", [False, True])
def test_compare_axle_load_rows_equal_each_axles_own_json(loads, from_files, tmp_path, capsys):
    """A row per side and per axle key at each load case (-1 kN, +1 kN; not the 0 level),
    equal to each axle's own load event, computed by compare or read from the files."""
    out = tmp_path / "cmp"
    if from_files:  # the event and the load kind from the files
        argv = ["compare", *(str(loads[n]) for n in AXLES)]
    else:
        argv = ["compare", *(f"{n}.axle.toml" for n in AXLES), "--event", "load"]
        argv.append("--lateral=-1:1:1")
    assert main([*argv, "--only", ",".join(ONLY), "--out", str(out)]) == 0
    assert "2 designs, axle" in capsys.readouterr().out
    assert {p.name for p in out.iterdir()} == {
        "compare.html",
        "compare.csv",
        "toe_deg.png",
        "total_toe_deg.png",
        "bar_torque_Nm.png",
    }
    page = (out / "compare.html").read_text()
    assert "At the load cases (lateral load -1 kN, +1 kN on each wheel)" in page
    assert "lateral load on both wheels" in page
    rows = _csv_rows(out / "compare.csv")
    names = ["toe (left)", "toe (right)", "total toe", "bar_torque"]
    assert [r[0] for r in rows] == [f"{n} at {c}" for c in ("-1 kN", "+1 kN") for n in names]
    ref, dw = (json.loads(loads[n].read_text()) for n in AXLES)
    for k, level in enumerate((-1000.0, 1000.0)):
        for r, a, b in zip(
            rows[4 * k : 4 * k + 4], _expected(ref, level), _expected(dw, level), strict=True
        ):
            assert float(r[2]) == pytest.approx(a, rel=1e-9, abs=1e-12)
            assert float(r[3]) == pytest.approx(b, rel=1e-9, abs=1e-12)
            assert float(r[4]) == pytest.approx(b - a, rel=1e-8, abs=1e-9)
    # the load moves the wheels (the rows are not the design's): toe changes with the load
    assert float(rows[0][2]) != pytest.approx(float(rows[4][2]), abs=1e-3)


def test_axle_load_result_plots_against_its_load(loads):
    rp = result_plot(read_result(loads["macpherson"]), path="m.json")
    assert rp.xlabel == "lateral load on each wheel [N] (ISO: + to the left)"
    assert rp.title == "Axle: lateral load on both wheels (compliant mode)"


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["{m}", "{d}", "--event", "load"], r"--event load needs exactly one of --lateral"),
        (
            ["{m}", "{d}", "--event", "load", "--lateral=1:1:1", "--vertical=1:1:1"],
            r"needs exactly one of .* \(got 2\)",
        ),
        (["{m}", "{d}", "--event", "load", "--lateral=0:0:1"], r"--lateral: no load level other"),
        (["{m}", "{d}", "--event", "roll", "--lateral=1:1:1"], r"--lateral is an option of the"),
        (["macpherson", "macpherson", "--event", "load"], r"corners \(suspensions\) take"),
        (["{mj}", "{vert}"], r"is an axle vertical load event, .* a lateral one: compare"),
        (["{mj}", "{levels}"], r"has the load levels \[-2000.0, 2000.0\] N, .* same levels"),
        (["{mj}", "{zero}"], r"has no load level other than 0"),
        (["{mj}", "{held}"], r"holds the wheels at 12.0 mm travel, .* at 0.0 mm: compare"),
    ],
)
def test_compare_axle_load_errors_exit_2_one_line(loads, argv, match, tmp_path, capsys):
    mj = json.loads(loads["macpherson"].read_text())
    (tmp_path / "in").mkdir()
    files = {
        "vert": dict(mj, load="vertical"),
        "levels": dict(mj, load_N=[-2000.0, 0.0, 2000.0]),
        "zero": dict(mj, load_N=[0.0, 0.0, 0.0]),
        "held": dict(mj, held_travel_mm=12.0),
    }
    for k, v in files.items():
        (tmp_path / "in" / f"{k}.json").write_text(json.dumps(v))
    subs = {"{m}": "macpherson.axle.toml", "{d}": "double_wishbone.axle.toml"}
    subs["{mj}"] = str(loads["macpherson"])
    subs |= {f"{{{k}}}": str(tmp_path / "in" / f"{k}.json") for k in files}
    argv = [subs.get(a, a) for a in argv]
    assert main(["compare", *argv, "--out", str(tmp_path / "c")]) == 2
    _one_line_error(capsys, match)
    assert [p.name for p in tmp_path.iterdir()] == ["in"]
