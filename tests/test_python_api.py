"""docs/python-api.md: its worked example runs as written (every ``python`` block, in order,
in one namespace), and the API calls it documents behave as it says."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from macpherson.exceptions import ToleranceFileError

DOC = Path(__file__).resolve().parents[1] / "docs" / "python-api.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


@pytest.fixture(scope="module")
def doc_namespace():
    ns: dict = {"__name__": "python_api_doc"}
    for code in _blocks():
        exec(compile(code, str(DOC), "exec"), ns)
    return ns


def test_doc_has_the_worked_example():
    assert len(_blocks()) >= 5


def test_doc_example_runs_and_agrees(doc_namespace, capsys):
    ns = doc_namespace
    tol, arm, toe, e, q, form, sobol = (
        ns[k] for k in ("tol", "arm", "toe", "e", "q", "form", "sobol")
    )
    assert arm.names == ["tie_rod_length", "lower_arm_Fx", "lower_arm_Fy", "lower_arm_Fz"]
    assert arm.variable("tie_rod_length").tolerance == 0.2
    assert tol.variable("tie_rod_length").tolerance == 0.5
    assert e.ci[0] - 0.01 <= toe.min_value <= e.ci[1] + 0.01
    assert q.ppm == pytest.approx(e.ppm)
    assert form.reliability == pytest.approx(toe.min_value, abs=0.01)
    share = toe.importance[toe.min_index]
    first = np.array([sobol.first[n] for n in arm.names])
    assert np.max(np.abs(first - share)) < 0.08
    assert ns["header"].startswith("sample,tie_rod_length [mm]")


def test_with_tolerance_refusals(doc_namespace):
    tol = doc_namespace["tol"]
    with pytest.raises(ToleranceFileError, match=r"no variable 'tie_rod_lenght' \(did you mean"):
        tol.with_tolerance("tie_rod_lenght", 0.2)
    with pytest.raises(ToleranceFileError, match=r"tie_rod_length.*tolerance = 0 mm must be"):
        tol.with_tolerance("tie_rod_length", 0)
    with pytest.raises(ToleranceFileError, match=r"no variable 'bush_A_radia' \(did you mean"):
        tol.exclude(["bush_A_radial", "bush_A_radia"])
    with pytest.raises(ToleranceFileError, match=r"no variable selected"):
        tol.select([])


def test_selected_spec_mvfo_equals_the_full_one_restricted(doc_namespace):
    """Selecting variables keeps their variances: the selection's first-order variance is
    the full file's minus the dropped variables' contributions."""
    import macpherson as mp
    from macpherson.analysis import reliability as ra

    spec, tol = doc_namespace["spec"], doc_namespace["tol"]
    grid = mp.travel_grid("-80:90:85")
    full = ra.travel_reliability(spec, tol, grid)["toe"]
    keep = ["tie_rod_length", "lower_arm_Fy", "ball_B_clearance"]
    part = ra.travel_reliability(spec, tol.select(keep), grid)["toe"]
    idx = [tol.names.index(n) for n in keep]
    var = full.std**2 * full.importance[:, idx].sum(axis=1)
    assert part.std == pytest.approx(np.sqrt(var), rel=1e-9)


def test_to_dataframe(doc_namespace):
    pd = pytest.importorskip("pandas")
    ns = doc_namespace
    df = ns["toe"].to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == ns["toe"].travel.size
    assert list(df.columns)[:2] == ["travel [mm]", "nominal [deg]"]
    from macpherson.analysis import reliability as ra

    est = ra.estimates_dataframe(ns["est"])
    assert est["ppm"].iloc[0] == pytest.approx(ns["e"].ppm)
    assert ns["samples"].to_dataframe().shape == (400, 1 + 4 + 1)
    assert set(ns["sobol"].to_dataframe()["variable"]) == set(ns["arm"].names)


def test_to_dataframe_without_pandas_is_one_line(doc_namespace, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"^to_dataframe\(\) needs pandas: pip install pandas$"):
        doc_namespace["toe"].to_dataframe()


def test_plot_helpers_of_the_doc(doc_namespace):
    ns = doc_namespace
    from macpherson.characteristics.registry import CHARACTERISTICS, names

    assert [ax.get_ylabel() for ax in ns["fig"].axes if ax.axison] == [
        f"toe [deg] ({CHARACTERISTICS['toe'].sign})",
        f"camber [deg] ({CHARACTERISTICS['camber'].sign})",
    ]
    assert list(ns["figs"]) == [CHARACTERISTICS[n].key for n in names(view="table")]
    lines = ns["figs"]["toe_deg"].axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["compliant", "kinematic"]
    np.testing.assert_allclose(lines[1].get_ydata(), np.degrees(ns["kinematic"].values["toe"]))
    assert ns["png"].startswith(b"\x89PNG")
