"""The design problem file reader: one-line errors naming the file, the key, the value and
the valid range."""

from __future__ import annotations

import pytest

from macpherson.cli.main import main
from macpherson.description.design_problem import parse_design_problem, read_design_problem
from macpherson.exceptions import FormatError
from tests.analysis.design_cases import dw_problem


def bad(**changes):
    data = dw_problem()
    for k, v in changes.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    return data


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (bad(suspension=None), r"p\.toml, top level: missing 'suspension'"),
        (bad(mdoe="kinematic"), r"unknown key 'mdoe' \(did you mean 'mode'\?\)"),
        (bad(mode="rigid"), r"mode = 'rigid' \(valid: 'compliant' or 'kinematic'\)"),
        (bad(variable=[]), r"\[\[variable\]\]: no design variables"),
        (
            bad(variable=[{"hardpoint": "UF", "min_mm": 5.0, "max_mm": 15.0}]),
            r"\[\[variable\]\] #1: min_mm = 5.0, max_mm = 15.0: need min_mm <= 0 <= max_mm",
        ),
        (
            bad(variable=[{"hardpoint": "UF", "components": ["w"], "min_mm": -1, "max_mm": 1}]),
            r"components = \['w'\] \(valid: a list of 'x', 'y', 'z'\)",
        ),
        (
            bad(target=[{"characteristic": "camber_gian", "value": 1.0, "at_mm": 0.0}]),
            r"characteristic = 'camber_gian' \(did you mean 'camber_gain'\?\)",
        ),
        (
            bad(target=[{"characteristic": "camber", "value": 1.0, "at_mm": 3.0}]),
            r"at_mm = 3.0 is not a \[travel\] position \(valid: -50 .. 50",
        ),
        (
            bad(target=[{"characteristic": "camber", "value": 1.0, "band": [0, 1], "at_mm": 0}]),
            r"give exactly one of value, curve, band",
        ),
        (
            bad(target=[{"characteristic": "camber", "value": 1.0, "over_mm": [-90, 0]}]),
            r"over_mm = \[-90, 0\] is outside \[travel\] \(-50 .. 50 mm\)",
        ),
        (
            bad(target=[{"characteristic": "toe", "value": 0.0, "at_mm": 0.0, "weight": -1}]),
            r"'weight': weight = -1 \(valid: a finite number > 0\)",
        ),
        (
            bad(reliability={"target": 0.997, "over_rack_mm": [-40.0, 40.0]}),
            r"p\.toml, \[reliability\] 'over_rack_mm': \[reliability\] holds at the \[travel\] "
            r"wheel positions: reliability constraints over rack travel go in a "
            r"\[\[rack_reliability\]\] table",
        ),
        (
            bad(reliability={"rack_step_mm": 10.0}),
            r"\[reliability\] 'rack_step_mm': \[reliability\] holds at the \[travel\]",
        ),
        (
            bad(reliability={"target": 1.5}),
            r"\[reliability\] 'target': target = 1.5 \(valid: 0 < target < 1\)",
        ),
        (
            bad(link=[{"hardpoint": "UR", "component": "z", "follows": "UF.x"}]),
            r"follows = 'UF.x' \(valid: UF.z\)",
        ),
        (
            bad(tolerances_optimization={"optimize": True, "cost_cap": -3}),
            r"cost_cap = -3 \(valid: 'min_cost' or a number > 0\)",
        ),
        (
            bad(travel={"from_mm": -50.0, "to_mm": 50.0, "step_mm": 7.0}),
            r"step_mm = 7.0 must divide to_mm - from_mm",
        ),
    ],
)
def test_refusals(data, message):
    with pytest.raises(FormatError, match=message):
        parse_design_problem(data, path="p.toml")


def test_unreadable_and_nottoml(tmp_path):
    p = tmp_path / "p.toml"
    p.write_bytes(b'suspension = "caf\xe9"\n')
    with pytest.raises(FormatError, match=r"p\.toml: .*UTF-8"):
        read_design_problem(p)
    p.write_text("suspension = \n", encoding="utf-8")
    with pytest.raises(FormatError, match=r"p\.toml: not valid TOML"):
        read_design_problem(p)


def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text(
        'suspension = "double_wishbone"\n[[variable]]\nhardpoint = "NOPE"\n'
        'min_mm = -1.0\nmax_mm = 1.0\n[[target]]\ncharacteristic = "toe"\n'
        "value = 0.0\nat_mm = 0.0\n",
        encoding="utf-8",
    )
    assert main(["design", str(p), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "NOPE" in err[0] and err[0].startswith("macpherson design: error:")
    assert main(["doe", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "NOPE" in err[0]
