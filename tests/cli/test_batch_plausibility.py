"""A batch override that is most likely a link-frame value written in a vehicle-frame column
(``B.x=-33.6`` on the bundled strut: B moves by 1 m, caster 58 deg) does not pass silently: a
warning in the variant's row and on stderr (issue #14)."""

from __future__ import annotations

import math
import re

import pytest

from macpherson.analysis.batch import BatchOptions, design_warnings, run_batch
from macpherson.analysis.variants import MAX_MOVE, load_variants, override_warnings
from macpherson.cli.main import main
from macpherson.description.load import load_suspension
from macpherson.exceptions import ModelError

FAST = ["--travel=-40:40:40", "--kinematic", "--workers", "1", "--quiet"]
MOVE = r"hardpoint B moves 1009\.0 mm from the base's \(975\.4, 693\.3, -26\.0\) mm"


@pytest.fixture
def table(tmp_path):
    path = tmp_path / "v.csv"
    path.write_text("variant,B.x\nok,980.4\nold_link_frame,-33.6\n")
    return path


def test_a_far_move_warns_in_the_variant(table):
    ok, bad = load_variants(table)
    assert ok.warnings == ()
    (w,) = bad.warnings
    assert re.search(MOVE, w) and "more than 100 mm" in w
    assert "joint:<joint>.<x|y|z>" in w  # says where link-frame values go
    assert load_variants(table, max_move=1.1)[1].warnings == ()  # the threshold is settable


def test_the_bundled_variants_table_moves_nothing_implausibly():
    assert MAX_MOVE == pytest.approx(0.1)
    assert all(v.warnings == () for v in load_variants("macpherson.variants.csv"))


def test_max_move_must_be_positive():
    spec = load_suspension(None).spec
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ModelError, match=r"max_move = .* m must be a positive number"):
            override_warnings(spec, {"B.x": 980.4}, max_move=bad)


def test_a_design_outside_the_plausible_ranges_warns():
    assert design_warnings({"toe": 0.0, "caster": math.radians(7.0)}) == ()
    (w,) = design_warnings({"caster": math.radians(58.6), "kpi": math.radians(12.7)})
    assert w.startswith("design caster +58.60 deg is outside the plausible -10..+20 deg")


def test_the_row_carries_both_warnings(table):
    opts = BatchOptions(travel=[-0.04, 0.0, 0.04], mode="kinematic", workers=1)
    ok, bad = run_batch(table, opts).variants
    assert ok.warnings == () and ok.error is None
    assert len(bad.warnings) == 2 and bad.error is None
    assert re.search(MOVE, bad.warnings[0])
    assert bad.warnings[1].startswith("design caster +58.60 deg")
    assert math.degrees(bad.design["caster"]) == pytest.approx(58.6, abs=0.05)


def test_cli_warns_on_stderr_and_in_the_csv(table, tmp_path, capsys):
    out = tmp_path / "o.csv"
    assert main(["batch", str(table), *FAST, "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2, err
    assert err[0].startswith("macpherson batch: warning: variant 'old_link_frame': hardpoint B")
    assert err[1].startswith("macpherson batch: warning: variant 'old_link_frame': design caster")
    assert "hardpoint B moves 1009.0 mm" in out.read_text()
    assert main(["batch", str(table), *FAST, "--out", str(out), "--max-move", "2000"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "design caster" in err[0]


def test_cli_refuses_a_bad_max_move(table, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["batch", str(table), "--max-move", "0"])
    assert exc.value.code == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "argument --max-move: '0' must be a positive number, > 0" in line
