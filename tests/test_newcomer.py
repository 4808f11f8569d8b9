"""The newcomer's path (issue 14, items 2, 7, 8): bundled suspensions by name, hardpoint
tables in place of a URDF for every command, tolerance files from the study, the paper's
labels only for the paper's files, ranges without '=', progress bars, units, help texts,
the batch and view exit statuses, and the "Describe your suspension" guide run as written."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from macpherson.description.load import (
    beside,
    bundled_suspensions,
    load_suspension,
    load_suspension_tolerances,
    resolve,
)
from macpherson.description.tolerances import load_tolerances
from macpherson.description.urdf_format import load_spec
from macpherson.exceptions import FormatError, ToleranceFileError
from macpherson.resources import bundled

from .conftest import URDF_DIR

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
FAST = "--travel=-80:90:85"


def _cli(*argv: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "macpherson", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=ENV,
        timeout=timeout,
    )


def _one_error_line(proc: subprocess.CompletedProcess) -> str:
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


def _table_without_template(tmp_path: Path) -> Path:
    text = (URDF_DIR / "double_wishbone.hardpoints.toml").read_text()
    text = re.sub(r'(?m)^template = "double_wishbone"\n', "", text)
    out = tmp_path / "dw.hardpoints.toml"
    out.write_text(text)
    return out


# --------------------------------------------------------------------------- resolution


def test_bundled_names_resolve_from_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert {"macpherson", "double_wishbone", "five_link"} <= set(bundled_suspensions())
    assert resolve("double_wishbone").name == "double_wishbone.urdf"
    assert resolve("macpherson").name == "macpherson.urdf"
    assert resolve("five_link").name == "five_link.hardpoints.toml"
    assert resolve("macpherson.hardpoints").name == "macpherson.hardpoints.toml"
    assert resolve("macpherson.variants.csv", what="variants table", suffixes=(".csv",)).is_file()
    local = tmp_path / "double_wishbone"  # an existing path wins over a bundled name
    local.write_text("x")
    assert resolve("double_wishbone") == Path("double_wishbone")
    (tmp_path / "macpherson").mkdir()  # a folder (the checkout's package) hides no name
    assert resolve("macpherson").name == "macpherson.urdf"
    with pytest.raises(FormatError, match="is a folder, not a file, and no bundled"):
        resolve(tmp_path)


def test_unknown_name_is_one_line_listing_the_bundled_ones():
    with pytest.raises(
        FormatError,
        match=r"nosuch: no such file, and no bundled suspension.*"
        r"double_wishbone, five_link, macpherson",
    ):
        load_suspension("nosuch")
    with pytest.raises(FormatError, match=r"no bundled variants table.*macpherson\.variants"):
        resolve("nosuch.csv", what="variants table", suffixes=(".csv",))


def test_a_path_into_a_folder_is_not_looked_up_among_the_bundled_files(tmp_path):
    with pytest.raises(FormatError, match="no such file"):
        resolve(tmp_path / "macpherson.urdf")


# --------------------------------------------------------------------------- tables


def test_table_builds_the_same_suspension_as_its_urdf():
    """The shipped Table-1 table regenerates the bundled URDF byte for byte: the spec built
    in memory is the bundled one (only its path differs)."""
    from dataclasses import replace

    susp = load_suspension(URDF_DIR / "macpherson.hardpoints.toml")
    ref = load_spec(URDF_DIR / "macpherson.urdf")
    assert susp.table is not None and susp.template == "macpherson"
    assert susp.spec.path.endswith("macpherson.hardpoints.toml")
    assert replace(susp.spec, path=ref.path) == ref


def test_template_named_on_the_command_line(tmp_path):
    table = _table_without_template(tmp_path)
    with pytest.raises(FormatError, match="no template given and the table names none"):
        load_suspension(table)
    susp = load_suspension(table, template="double_wishbone")
    assert susp.template == "double_wishbone"
    with pytest.raises(FormatError, match=r"template = 'double_wishbone' in the table, but"):
        load_suspension(URDF_DIR / "double_wishbone.hardpoints.toml", template="macpherson")
    with pytest.raises(FormatError, match="applies to a hardpoint table"):
        load_suspension(URDF_DIR / "macpherson.urdf", template="macpherson")


def test_tolerance_file_given_as_the_suspension_is_refused():
    with pytest.raises(FormatError, match="is a tolerance file, not a suspension"):
        load_suspension(URDF_DIR / "macpherson.tolerances.toml")


def test_tolerances_beside_the_table_or_from_its_section(tmp_path):
    assert beside("a/x.hardpoints.toml", ".tolerances.toml") == Path("a/x.tolerances.toml")
    assert beside("a/x.urdf", ".tolerances.toml") == Path("a/x.tolerances.toml")
    assert beside("a/x.toml", ".vehicle.toml") == Path("a/x.vehicle.toml")
    # beside: the bundled table finds the bundled tolerance file
    susp = load_suspension("macpherson.hardpoints")
    tol = load_suspension_tolerances(susp)
    assert tol.path.endswith("macpherson.tolerances.toml")
    # alone: generated in memory from [tolerances], with the nominals of the built geometry
    alone = tmp_path / "strut.hardpoints.toml"
    shutil.copy(URDF_DIR / "macpherson.hardpoints.toml", alone)
    mem = load_suspension_tolerances(load_suspension(alone))
    assert mem.path == f"{alone} [tolerances]"
    assert not any(p.name.endswith(".tolerances.toml") for p in tmp_path.iterdir())
    assert mem.names == tol.names
    assert np.allclose([v.nominal for v in mem.variables], [v.nominal for v in tol.variables])
    assert [v.tolerance for v in mem.variables] == [v.tolerance for v in tol.variables]
    # no file and no section
    with pytest.raises(
        ToleranceFileError,
        match=r"no tolerance file beside the suspension and "
        r"no \[tolerances\] section",
    ):
        load_suspension_tolerances(load_suspension("five_link"))


# --------------------------------------------------------------------------- every command


def test_every_analysis_command_takes_a_table_or_a_bundled_name(tmp_path):
    table = tmp_path / "strut.hardpoints.toml"
    shutil.copy(URDF_DIR / "macpherson.hardpoints.toml", table)  # tolerances from its section
    dw = _table_without_template(tmp_path)
    (tmp_path / "v.csv").write_text("variant,B.x\nstrut,\n")
    runs = [
        ["sweep", str(table), FAST],
        ["sweep", "five_link", FAST, "--kinematic"],
        ["sweep", str(dw), "--template", "double_wishbone", FAST],
        ["sensitivity", str(table), FAST, "--top", "2"],
        ["reliability", str(table), FAST],
        ["steer", str(table), "--rack", "-10:10:10"],
        ["load", "double_wishbone", "--lateral", "-1:1:1"],
        ["compliance", str(table)],
        ["view", str(table), FAST, "--html", str(tmp_path / "v.html")],
        ["batch", str(tmp_path / "v.csv"), "--base", str(table), FAST, "--no-progress"]
        + ["--workers", "1", "--out", str(tmp_path / "b.csv")],
    ]
    for argv in runs:
        proc = _cli(*argv, cwd=tmp_path)
        assert proc.returncode == 0, (argv, proc.stderr)
        assert "Traceback" not in proc.stderr
    assert (tmp_path / "v.html").is_file() and (tmp_path / "b.csv").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["strut.hardpoints.toml", "dw.hardpoints.toml", "v.csv", "v.html", "b.csv"]
    )  # nothing written but the named outputs


def test_table_and_urdf_give_the_same_numbers(tmp_path):
    out = {}
    for key, src in (("urdf", "macpherson"), ("table", "macpherson.hardpoints.toml")):
        proc = _cli("sensitivity", src, FAST, "--json", str(tmp_path / f"{key}.json"), cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        out[key] = (tmp_path / f"{key}.json").read_text()
    assert out["urdf"] == out["table"]


def test_input_errors_of_the_new_paths_are_one_line_exit_2(tmp_path):
    dw = _table_without_template(tmp_path)
    cases = [
        (["sweep", "nosuch"], r"nosuch: no such file, and no bundled suspension of that name"),
        (["sweep", str(dw)], r"no template given and the table names none"),
        (["sweep", "macpherson", "--template", "macpherson"], r"applies to a hardpoint table"),
        (["sensitivity", "five_link"], r"no tolerance file beside the suspension"),
        (["batch", "nosuch.csv"], r"no bundled variants table of that name"),
        (["sweep", "--travel", "-80:90"], r"'-80:90' is not FROM:TO:STEP"),
    ]
    for argv, regex in cases:
        proc = _cli(*argv, cwd=tmp_path)
        assert proc.returncode == 2, (argv, proc.stderr)
        line = proc.stderr.strip().splitlines()[-1]
        assert "Traceback" not in proc.stderr
        assert re.search(regex, line), (argv, proc.stderr)


def test_monte_carlo_workers_get_a_table_built_in_memory(tmp_path):
    """Two worker processes rebuild nothing from files: a table-built suspension's Monte Carlo
    runs, equals the URDF's, and no progress bar is drawn on a non-terminal stderr."""
    table = tmp_path / "strut.hardpoints.toml"
    shutil.copy(URDF_DIR / "macpherson.hardpoints.toml", table)
    res = {}
    for key, src in (("table", str(table)), ("urdf", "macpherson")):
        argv = ["reliability", src, FAST, "--method", "mc", "--samples", "40"]
        argv += ["--whole-samples", "4", "--workers", "2", "--json", str(tmp_path / f"{key}.j")]
        proc = _cli(*argv, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        assert "chunk" not in proc.stderr and "\r" not in proc.stderr, proc.stderr
        res[key] = (tmp_path / f"{key}.j").read_text()
    a, b = (re.sub(r'"mc_solves_per_second": [0-9.e+-]+', "", res[k]) for k in ("table", "urdf"))
    assert a == b


# --------------------------------------------------------------------------- ranges, units, help


def test_ranges_without_equals_sign():
    from macpherson.cli.main import build_parser, join_negative_values

    p = build_parser()
    assert join_negative_values(["sweep", "--travel", "-80:90:5"], p) == [
        "sweep",
        "--travel=-80:90:5",
    ]
    assert join_negative_values(["load", "--lateral", "-2:2:1", "--at", "-10"], p) == [
        "load",
        "--lateral=-2:2:1",
        "--at=-10",
    ]
    # a flag takes no value: the next word stays a word; after "--" nothing changes
    assert join_negative_values(["sweep", "--kinematic", "-x"], p) == ["sweep", "--kinematic", "-x"]
    assert join_negative_values(["sweep", "--", "--travel", "-1:1:1"], p) == [
        "sweep",
        "--",
        "--travel",
        "-1:1:1",
    ]
    args = p.parse_args(join_negative_values(["sweep", "--travel", "-80:90:85"], p))
    assert np.allclose(args.travel * 1e3, [-80, 5, 90])


def test_ranges_without_equals_sign_on_the_command_line(tmp_path):
    proc = _cli("sweep", "double_wishbone", "--travel", "-80:90:85", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "3 positions" in proc.stdout
    proc = _cli("steer", "--rack", "-10:10:10", "--at", "-5", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


def test_compound_units_are_parenthesized(tmp_path):
    from macpherson.cli.tables import per

    assert per("deg", "N/mm") == "deg/(N/mm)"
    assert per("deg", "N mm/deg") == "deg/(N mm/deg)"
    assert per("deg", "mm") == "deg/mm"
    assert per("mm", "kN m") == "mm/(kN m)"
    proc = _cli("sensitivity", FAST, "--top", "30", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "deg/(N/mm)" in proc.stdout and "deg/(N mm/deg)" in proc.stdout
    assert not re.search(r"deg/N/mm|deg/N mm", proc.stdout)
    proc = _cli("load", "--aligning", "-0.1:0.1:0.1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "deg/(kN m)" in proc.stdout and "mm/(kN m)" in proc.stdout


def _helps(parser) -> list[str]:
    import argparse

    out = [parser.format_help()]
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            out += [_helps(sub)[0] for sub in a.choices.values()]
    return out


def test_help_is_self_contained():
    """The docs/ folder is not installed: no help points into it, nor to a URL; the main
    help summarizes the start, the suspension argument and the exit statuses."""
    from macpherson.cli.main import build_parser

    helps = _helps(build_parser())
    assert len(helps) > 10
    for text in helps:
        assert "docs/" not in text.replace("the docs/ folder of the", ""), text
        assert "http" not in text, text
    main = helps[0]
    for needle in ("double_wishbone", "hardpoint table", "--template", "exit status", "130"):
        assert needle in main
    proc = subprocess.run(
        [sys.executable, "-m", "macpherson", "--help"], capture_output=True, text=True, env=ENV
    )
    assert proc.returncode == 0 and "getting started" in proc.stdout


# --------------------------------------------------------------------------- batch


def test_bundled_variants_table_runs_by_name(tmp_path):
    proc = _cli(
        "batch", "macpherson.variants.csv", FAST, "--workers", "1", "--no-progress", cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    rows = (tmp_path / "batch.csv").read_text().splitlines()
    shipped = bundled("macpherson.variants.csv").read_text().splitlines()
    names = [r.split(",")[0] for r in shipped if r and not r.startswith("#")][1:]
    assert len(names) >= 4
    assert [r.split(",")[0] for r in rows[1:]] == names
    assert all(r.rstrip().endswith(",") for r in rows[1:])  # the error column is empty


def test_batch_with_a_failed_variant_exits_3(tmp_path):
    # Table 1's vehicle x of B written as a link-frame offset: out of reach
    (tmp_path / "v.csv").write_text("variant,joint:B.x\nok,\nfar,975.4\n")
    proc = _cli(
        "batch", "v.csv", FAST, "--workers", "1", "--no-progress", "--out", "o.csv", cwd=tmp_path
    )
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "1 variant(s) failed: see the error column" in proc.stdout
    rows = {r.split(",")[0]: r for r in (tmp_path / "o.csv").read_text().splitlines()[1:]}
    assert rows["ok"].endswith(",") and not rows["far"].endswith(",")


# --------------------------------------------------------------------------- study


@pytest.fixture(scope="module")
def dw_study(tmp_path_factory):
    """A small study on the bundled double wishbone (not the paper's suspension)."""
    from macpherson.analysis.study import StudyOptions, run_study
    from macpherson.output.report import write_report

    opts = StudyOptions(
        travel=np.arange(-80, 91, 85) * 1e-3,
        mc_samples=40,
        whole_samples=0,
        workers=1,
        progress=False,
    )
    res = run_study("double_wishbone", None, options=opts)
    out = tmp_path_factory.mktemp("dw") / "study"
    write_report(res, out, viewer=False)
    return res, out


def test_study_writes_the_optimal_tolerances_back(dw_study):
    from macpherson.output.report import TOLERANCE_FILES

    res, out = dw_study
    for key, name in TOLERANCE_FILES.items():
        path = out / name
        tol = load_tolerances(path, res.spec)
        assert [v.tolerance for v in tol.variables] == list(res.optima[key].allocation.T_opt)
        assert tol.names == res.tolerances.names
        assert [v.nominal for v in tol.variables] == [v.nominal for v in res.tolerances.variables]
        assert tol.limits == res.tolerances.limits
        tomllib.loads(path.read_text())


def test_a_study_on_another_suspension_shows_nothing_of_the_paper(dw_study):
    res, out = dw_study
    assert not res.tolerances.paper_reference
    assert res.options.cost_cap_ratio == 1.0  # not the paper's 690/775.34
    for name in ("report.md", "report.html", "tolerances.csv"):
        text = (out / name).read_text().lower().replace("optimal_paper.tolerances", "")
        assert "paper" not in text, (name, re.findall(r".{40}paper.{40}", text)[:3])
        assert "ours" not in text, name


def test_the_paper_study_keeps_its_comparison():
    from macpherson.analysis.study import PAPER_COST_CAP_RATIO
    from macpherson.output.report import formulation, t4_head

    class R:  # the parts of a StudyResult the labels read
        tolerances = load_tolerances(
            URDF_DIR / "macpherson.tolerances.toml", load_spec(URDF_DIR / "macpherson.urdf")
        )

    assert R.tolerances.paper_reference
    assert "paper: initial" in t4_head(R) and "ours: initial" in t4_head(R)
    assert formulation(R, "paper") == "paper formulation (eq. 32-34)"
    assert PAPER_COST_CAP_RATIO == pytest.approx(690 / 775.34)


def test_study_command_accepts_a_table(tmp_path):
    table = tmp_path / "strut.hardpoints.toml"
    shutil.copy(URDF_DIR / "macpherson.hardpoints.toml", table)
    proc = _cli(
        "study",
        str(table),
        FAST,
        "--samples",
        "20",
        "--whole-samples",
        "0",
        "--workers",
        "1",
        "--no-viewer",
        "--quiet",
        "--out",
        str(tmp_path / "s"),
        cwd=tmp_path,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "s" / "optimal_min_cost.tolerances.toml").is_file()
    report = (tmp_path / "s" / "report.md").read_text()
    assert "paper: initial" in report  # its [tolerances] say compare_with_paper = true


# --------------------------------------------------------------------------- the guide

GUIDE = ROOT / "docs" / "describe-your-suspension.md"


def _guide_blocks() -> list[str]:
    """The ``bash`` blocks of parts 1 and 2 of the guide (part 3, the URDF format, runs
    from a checkout)."""
    text = GUIDE.read_text().split("\n## 3.")[0]
    return re.findall(r"```bash\n(.*?)```", text, flags=re.S)


def test_guide_shell_blocks_run_as_written(tmp_path):
    blocks = _guide_blocks()
    assert len(blocks) >= 6
    commands = "\n".join(blocks)
    for needle in ("macpherson sweep my_car.hardpoints.toml", "macpherson study", "import-chrono"):
        assert needle in commands
    shutil.copy(ROOT / "tests" / "data" / "chrono" / "MacPhersonStrut.json", tmp_path)
    env = {**ENV, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for block in blocks:
        proc = subprocess.run(
            ["bash", "-e", "-c", block],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=env,
            timeout=600,
        )
        assert proc.returncode == 0, (block, proc.stderr)
        assert "Traceback" not in proc.stderr
    for name in ("my_car.urdf", "my_car.html", "strut.urdf", "strut.hardpoints.toml"):
        assert (tmp_path / name).is_file(), name
    assert (tmp_path / "my_car_study" / "optimal_paper.tolerances.toml").is_file()


def test_old_guide_name_points_to_the_new_one():
    stub = (ROOT / "docs" / "writing-a-suspension-urdf.md").read_text()
    assert "describe-your-suspension.md" in stub and len(stub.splitlines()) < 10
    readme = (ROOT / "README.md").read_text()
    assert "docs/describe-your-suspension.md" in readme
    assert "writing-a-suspension-urdf" not in readme


def test_a_tables_build_warnings_are_one_line_each_on_stderr(tmp_path):
    src = ROOT / "tests" / "data" / "chrono" / "SemiTrailingArm.json"
    proc = _cli(
        "import-chrono", str(src), "-o", "s.urdf", "--hardpoints-out", "s.toml", cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    proc = _cli("sweep", "s.toml", "--travel", "-20:20:20", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines and all(ln.startswith("macpherson sweep: warning: s.toml") for ln in lines)
    assert not any("placeholder" in ln for ln in lines)  # no steer axis needed (issue 14)
