"""``macpherson plot`` and ``macpherson compare`` end to end on the bundled strut (coarse
grids): the files written (and nothing else), the panel counts, the comparison table's values,
and every error path as exit 2 with one line."""

from __future__ import annotations

import html
import json
import re

import pytest

from macpherson.characteristics.registry import CHARACTERISTICS, names
from macpherson.cli.main import main

TABLE = names(view="table")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Result files of the commands that write them (coarse grids)."""
    d = tmp_path_factory.mktemp("results")
    runs = {
        "sweep": ["sweep", "--travel=-40:40:20"],
        "steer": ["steer", "--rack=-10:10:10"],
        "load": ["load", "--lateral=-1:1:1"],
        "reliability": ["reliability", "--travel=-40:40:40"],
    }
    out = {}
    for kind, argv in runs.items():
        path = d / f"{kind}.json"
        assert main([*argv, "--json", str(path)]) == 0
        out[kind] = path
    axle = json.loads(out["sweep"].read_text())
    n = len(axle["travel_mm"])
    side = {k: v for k, v in axle.items() if k in {c.key for c in CHARACTERISTICS.values()}}
    out["axle"] = d / "axle.json"
    out["axle"].write_text(
        json.dumps(
            {
                "kind": "axle",
                "event": "parallel",
                "mode": "compliant",
                "abscissa": "travel_mm",
                "travel_mm": axle["travel_mm"],
                "left": side,
                "right": side,
                "total_toe_deg": [2 * v for v in side["toe_deg"]],
                "cross_camber_deg": [0.0] * n,
                "roll_stiffness_Nm_per_deg": [800.0] * n,
                "warnings": [],
            }
        )
    )
    return out


def _one_line_error(capsys, command: str, match: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"macpherson {command}: error: "), err
    assert re.search(match, err), err
    return err


@pytest.mark.parametrize(
    ("kind", "panels"),
    [
        ("sweep", len(TABLE)),
        ("steer", 11),
        ("load", 6),
        ("reliability", 3),
        ("axle", len(TABLE) + 3),
    ],
)
def test_plot_writes_one_figure_of_every_kind(results, kind, panels, tmp_path, capsys):
    _plot_one(results, kind, panels, ".png", tmp_path, capsys)


@pytest.mark.parametrize(("kind", "panels"), [("steer", 11), ("axle", len(TABLE) + 3)])
def test_plot_svg(results, kind, panels, tmp_path, capsys):
    _plot_one(results, kind, panels, ".svg", tmp_path, capsys)


def _plot_one(results, kind: str, panels: int, suffix: str, tmp_path, capsys) -> None:
    fig = tmp_path / f"fig{suffix}"
    assert main(["plot", str(results[kind]), "-o", str(fig)]) == 0
    out = capsys.readouterr().out
    assert f"{kind} result, {panels} panels" in out
    data = fig.read_bytes()
    assert len(data) > 1000
    assert data.startswith(b"\x89PNG") if suffix == ".png" else b"<svg" in data
    assert [p.name for p in tmp_path.iterdir()] == [fig.name]  # nothing else written


def test_plot_only(results, tmp_path, capsys):
    fig = tmp_path / "f.png"
    assert main(["plot", str(results["axle"]), "-o", str(fig), "--only", "toe,cross_camber"]) == 0
    assert "2 panels" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["-o", "{tmp}/f.pdf"], r"-o .*f\.pdf: the figure's name must end in \.png or \.svg"),
        (["-o", "{tmp}/f"], r"must end in \.png or \.svg \(not 'no suffix'\)"),
        (["-o", "{tmp}/f.png", "--only", "tow"], r"only: no characteristic 'tow'.*'toe'"),
        (["-o", "{tmp}/f.png", "--only", "toe,,camber"], r"is not a comma list of names"),
    ],
)
def test_plot_errors_exit_2_one_line(results, argv, match, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        status = main(["plot", str(results["sweep"]), *argv])
    except SystemExit as exc:  # argparse's one-line error
        status = exc.code
    assert status == 2
    _one_line_error(capsys, "plot", match)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ('{"hello": [1, 2]}', r"x\.json: is not a result of macpherson sweep, steer"),
        ("{not json", r"x\.json: is not JSON"),
        ("[1, 2]", r"x\.json: is not a result .*a JSON list"),
        (None, r"x\.json: cannot be read"),
    ],
)
def test_plot_refuses_what_is_not_a_result(content, match, tmp_path, capsys):
    src = tmp_path / "x.json"
    if content is not None:
        src.write_text(content)
    assert main(["plot", str(src), "-o", str(tmp_path / "f.png")]) == 2
    _one_line_error(capsys, "plot", match)
    assert not (tmp_path / "f.png").exists()


def _html_rows(text: str) -> list[list[str]]:
    body = text.split("<tbody>")[1].split("</tbody>")[0]
    rows = [re.findall(r">([^<]*)</td>", tr) for tr in body.split("</tr>") if "<td" in tr]
    return [[html.unescape(c) for c in row] for row in rows]


def test_compare_suspensions_and_a_result_file(results, tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "macpherson", "double_wishbone", str(results["sweep"]), "--out", str(out)]
    assert main([*argv, "--travel=-40:40:20"]) == 0
    stdout = capsys.readouterr().out
    assert "3 designs, sweep; differences to macpherson" in stdout
    keys = [CHARACTERISTICS[n].key for n in TABLE]
    assert {p.name for p in out.iterdir()} == {"compare.html", "compare.csv"} | {
        f"{k}.png" for k in keys
    }
    assert [p.name for p in tmp_path.iterdir()] == ["cmp"]
    dw = tmp_path / "dw.json"
    assert main(["sweep", "double_wishbone", "--travel=-40:40:20", "--json", str(dw)]) == 0
    ref = json.loads(results["sweep"].read_text())["design"]
    other = json.loads(dw.read_text())["design"]
    rows = _html_rows((out / "compare.html").read_text())
    assert [r[0] for r in rows] == list(TABLE)
    for r, key in zip(rows, keys, strict=True):
        # head: characteristic, unit, macpherson, double_wishbone, diff, sweep, diff, sign
        assert r[1] == CHARACTERISTICS[r[0]].unit and r[-1] == CHARACTERISTICS[r[0]].sign
        assert float(r[2]) == pytest.approx(ref[key], rel=1e-5)
        assert float(r[3]) == pytest.approx(other[key], rel=1e-5)
        assert float(r[4]) == pytest.approx(other[key] - ref[key], rel=1e-5, abs=1e-9)
        assert float(r[5]) == pytest.approx(ref[key], rel=1e-5)  # the file: the same sweep
        assert float(r[6]) == 0.0


def test_compare_steering(results, tmp_path, capsys):
    out = tmp_path / "st"
    argv = ["compare", str(results["steer"]), "macpherson", "--event", "steer"]
    assert main([*argv, "--rack=-10:10:10", "--only", "steer,toe", "--out", str(out)]) == 0
    assert "2 designs, steer" in capsys.readouterr().out
    assert {p.name for p in out.iterdir()} == {
        "compare.html",
        "compare.csv",
        "steer_deg.png",
        "toe_deg.png",
    }
    rows = _html_rows((out / "compare.html").read_text())
    assert [r[0] for r in rows] == ["steer", "toe"]
    assert float(rows[1][4]) == 0.0  # the file is the same steering sweep


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["macpherson"], r"needs at least two designs, got 1"),
        (["macpherson", "{load}"], r"load\.json: is a load result; a comparison takes sweep"),
        (["macpherson", "{steer}", "--event", "sweep"], r"steer\.json: is a steer result, ma"),
        (["{steer}", "{steer}", "--event", "sweep"], r"--event sweep: the result files are"),
        (["macpherson", "macpherson", "--event", "steer", "--rack=5:10:5"], r"must include 0"),
        (["macpherson", "macpherson", "--only", "cambr"], r"did you mean 'camber'"),
        (["macpherson", "nosuch.urdf"], r"nosuch"),
        (["macpherson", "{tmp}/x.json"], r"x\.json: cannot be read"),
    ],
)
def test_compare_errors_exit_2_one_line(results, argv, match, tmp_path, capsys):
    argv = [
        a.replace("{load}", str(results["load"]))
        .replace("{steer}", str(results["steer"]))
        .replace("{tmp}", str(tmp_path))
        for a in argv
    ]
    status = main(["compare", *argv, "--travel=0:20:20", "--out", str(tmp_path / "cmp")])
    assert status == 2
    _one_line_error(capsys, "compare", match)
    assert list(tmp_path.iterdir()) == []


def test_compare_refuses_a_folder_with_other_files(tmp_path, capsys):
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    argv = ["compare", "macpherson", "macpherson", "--travel=0:20:20", "--out", str(out)]
    assert main(argv) == 2
    _one_line_error(capsys, "compare", r"--out .*cmp: holds 1 file\(s\) the comparison does not")
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


@pytest.fixture(scope="module")
def axle_rolls(tmp_path_factory):
    """``macpherson axle --event roll --json`` of both bundled axles (kinematic, 3 angles)."""
    d = tmp_path_factory.mktemp("axles")
    out = {}
    for name in ("macpherson", "double_wishbone"):
        out[name] = d / f"{name}_roll.json"
        argv = ["axle", f"{name}.axle.toml", "--event", "roll", "--roll=-2:2:2", "--kinematic"]
        assert main([*argv, "--json", str(out[name])]) == 0
    return out


def test_compare_axles_one_row_per_side_and_axle_key(axle_rolls, tmp_path, capsys):
    """Axle files and an axle result: each side's characteristics and the axle keys at roll
    0, equal to the events' own JSON (the bundled strut's axle against the double wishbone's,
    run by compare, and the double wishbone's file)."""
    out = tmp_path / "ax"
    argv = ["compare", "macpherson.axle.toml", "double_wishbone.axle.toml"]
    argv += [str(axle_rolls["double_wishbone"]), "--event", "roll", "--roll=-2:2:2"]
    assert (
        main([*argv, "--kinematic", "--only", "toe,total_toe,roll_steer", "--out", str(out)]) == 0
    )
    assert "3 designs, axle; differences to macpherson" in capsys.readouterr().out
    assert {p.name for p in out.iterdir()} == {
        "compare.html",
        "compare.csv",
        "toe_deg.png",
        "total_toe_deg.png",
        "roll_steer_deg_per_deg.png",
    }
    page = (out / "compare.html").read_text()
    assert "At the design position (body roll 0 deg)" in page
    rows = _html_rows(page)
    assert [r[0] for r in rows] == ["toe (left)", "toe (right)", "total toe", "roll_steer"]
    ref = json.loads(axle_rolls["macpherson"].read_text())
    dw = json.loads(axle_rolls["double_wishbone"].read_text())
    i = ref["roll_deg"].index(0.0)
    want = [ref[s]["toe_deg"][i] for s in ("left", "right")]
    want += [ref["total_toe_deg"][i], ref["roll_steer_deg_per_deg"][i]]
    other = [dw[s]["toe_deg"][i] for s in ("left", "right")]
    other += [dw["total_toe_deg"][i], dw["roll_steer_deg_per_deg"][i]]
    for r, a, b in zip(rows, want, other, strict=True):
        # head: characteristic, unit, macpherson, dw, diff, dw file, diff, sign
        assert float(r[2]) == pytest.approx(a, rel=1e-5, abs=1e-9)
        assert float(r[3]) == pytest.approx(b, rel=1e-5, abs=1e-9)
        assert float(r[4]) == pytest.approx(b - a, rel=1e-4, abs=1e-8)
        assert float(r[5]) == pytest.approx(b, rel=1e-5, abs=1e-9)
    assert rows[2][1] == "deg" and "left + right" in rows[2][-1]


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["macpherson", "macpherson.axle.toml"], r"one kind: macpherson\.axle\.toml is an axle"),
        (["macpherson.axle.toml", "{sweep}"], r"one kind: .*\.toml is an axle, .*sweep\.json a"),
        (["macpherson.axle.toml", "macpherson.axle.toml", "--event", "sweep"], r"axles take"),
        (["macpherson", "macpherson", "--event", "roll"], r"corners \(suspensions\) take"),
        (["{mp}", "{dwp}"], r"is an axle parallel event, .* a roll one: compare results of one"),
        (["{mp}", "{mp}", "--event", "parallel"], r"--event parallel: the result files are roll"),
        (["{mp}", "{nozero}"], r"has no roll_deg = 0 position"),
    ],
)
def test_compare_axle_errors_exit_2_one_line(results, axle_rolls, argv, match, tmp_path, capsys):
    mp = json.loads(axle_rolls["macpherson"].read_text())
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "macpherson_roll.json").write_text(json.dumps(mp))
    par = dict(mp, event="parallel", abscissa="travel_mm", travel_mm=mp["roll_deg"])
    (tmp_path / "in" / "dwp.json").write_text(json.dumps(par))
    nozero = dict(mp, roll_deg=[v + 1.0 for v in mp["roll_deg"]])
    (tmp_path / "in" / "nozero.json").write_text(json.dumps(nozero))
    argv = [
        a.replace("{mp}", str(tmp_path / "in" / "macpherson_roll.json"))
        .replace("{sweep}", str(results["sweep"]))
        .replace("{dwp}", str(tmp_path / "in" / "dwp.json"))
        .replace("{nozero}", str(tmp_path / "in" / "nozero.json"))
        for a in argv
    ]
    status = main(
        ["compare", *argv, "--kinematic", "--travel=0:20:20", "--out", str(tmp_path / "c")]
    )
    assert status == 2
    _one_line_error(capsys, "compare", match)
    assert [p.name for p in tmp_path.iterdir()] == ["in"]
