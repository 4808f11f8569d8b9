"""The benchmark problems: published reference values against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, stats

from reliability import usecases as uc


@pytest.fixture(scope="session")
def cases():
    return {
        "r_minus_s": uc.r_minus_s(),
        "rp22": uc.rp22(),
        "cubic": uc.cubic(),
        "four_branch": uc.four_branch(),
        "four_branch_system": uc.four_branch_system(),
    }


def test_r_minus_s_reference(cases) -> None:
    _, rv, ref = cases["r_minus_s"]
    assert ref["beta"] == pytest.approx(3.5355339, rel=1e-7)
    assert ref["pf"] == pytest.approx(2.0348e-4, rel=1e-4)
    assert ref["pf"] == pytest.approx(stats.norm.sf(5.0, 0.0, math.sqrt(2.0)), rel=1e-12)
    assert rv.names == ("R", "S")


def test_rp22_reference_matches_quadrature(cases) -> None:
    _, _, ref = cases["rp22"]
    assert ref["pf_quadrature"] == pytest.approx(4.2073055e-3, rel=1e-7)
    assert ref["pf"] == pytest.approx(ref["pf_quadrature"], rel=1e-4)


def test_four_branch_reference_matches_quadrature(cases) -> None:
    _, _, ref = cases["four_branch"]
    assert ref["pf_quadrature"] == pytest.approx(2.2227951e-3, rel=1e-7)
    assert ref["pf"] == pytest.approx(ref["pf_quadrature"], rel=1e-4)
    other = uc.four_branch(k=6.0).reference
    assert other["pf"] == other["pf_quadrature"] == pytest.approx(4.4573315e-3, rel=1e-7)


def test_cubic_references_by_independent_optimization(cases) -> None:
    ls, rv, ref = cases["cubic"]
    # FORM: minimize |u| on g(T(u)) = 0 with SLSQP, independent of the package's iHL-RF.
    sol = optimize.minimize(
        lambda u: u @ u,
        x0=np.array([-1.0, -1.0]),
        constraints=[{"type": "eq", "fun": lambda u: ls(rv.to_x(u))}],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert math.sqrt(sol.fun) == pytest.approx(ref["beta_form"], abs=1e-3)
    mean = np.array([10.0, 9.9])
    beta_mvfo = (np.sum(mean**3) - 18.0) / (5.0 * np.linalg.norm(3.0 * mean**2))
    assert beta_mvfo == pytest.approx(ref["beta_mvfo"], abs=1e-3)


def test_branches_and_min_agree(cases) -> None:
    ls, rv, _ = cases["four_branch"]
    branches, _, _ = cases["four_branch_system"]
    X = rv.sample(1000, 0)
    np.testing.assert_allclose(ls.batch(X), np.min([b.batch(X) for b in branches], axis=0))
    for x in X[:20]:
        assert ls(x) == pytest.approx(min(b(x) for b in branches))
        np.testing.assert_allclose(ls.batch(x[None]), [ls(x)])
