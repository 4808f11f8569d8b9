"""Statistics of a tolerance file: distributions, sigma rules and capability, correlations.

The keys (``docs/tolerances.md``, "Distributions and correlations"), validated here for
:func:`macpherson.description.tolerances.parse_tolerances`, and what they mean: the components'
random
vector (:func:`random_vector`, a :class:`reliability.RandomVector` with a Gaussian copula)
that MVFO, FORM/SORM, Monte Carlo, importance sampling and the Sobol indices all use.

* Per variable: ``distribution`` (:data:`DISTRIBUTIONS`, and :data:`VECTOR_DISTRIBUTIONS`
  for a clearance vector), ``sigma_rule`` (a number, ``"3sigma"``, ``"uniform"``) and ``cpk``
  (``T = k Cpk sigma``), ``low``/``high`` for a truncated normal (absolute, file unit;
  default ``nominal -+ T``).
* ``[correlation]``: ``[[correlation.group]]`` (``name``, ``variables``, ``rho`` in [0, 1):
  a common cause, groups add up) and ``[[correlation.pair]]`` (``variables = [a, b]``,
  ``rho`` in (-1, 1)), between single-component variables; the matrix must be positive
  definite.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

import reliability as rel
from macpherson.description.tolerances import is_number, nearest, refuse_unknown_keys

if TYPE_CHECKING:
    from macpherson.description.tolerances import ToleranceSpec, Variable

__all__ = [
    "DISTRIBUTIONS",
    "VECTOR_DISTRIBUTIONS",
    "CorrelationGroup",
    "CorrelationPair",
    "variable_statistics",
    "sigma_rule_factor",
    "capability",
    "parse_correlation",
    "correlation_matrix",
    "random_vector",
    "select",
]

CORRELATION_KEYS = ("group", "pair")
GROUP_KEYS = ("name", "variables", "rho")
PAIR_KEYS = ("variables", "rho")
#: Distributions of every component of a variable (independent, same scale).
DISTRIBUTIONS = ("normal", "truncated_normal", "uniform", "lognormal")
#: Distributions of a clearance vector as a whole (its components together).
VECTOR_DISTRIBUTIONS = ("uniform_ball", "rayleigh")


@dataclass(frozen=True)
class CorrelationGroup:
    """A common cause (``"same fixture"``, ``"same batch"``): every pair of its variables has
    the normal-score correlation ``rho`` (groups add up: ``rho_ij = sum of the groups
    shared``)."""

    name: str
    variables: tuple[str, ...]
    rho: float


@dataclass(frozen=True)
class CorrelationPair:
    """The normal-score correlation ``rho`` of two variables."""

    variables: tuple[str, str]
    rho: float


def variable_statistics(
    rv: dict, kind: str, unit: str, nominal: float, tol: float, fail
) -> tuple[str, float | None, float | None, list[float | None]]:
    """A ``[[variable]]``'s statistics keys, validated: ``(distribution, sigma_rule factor or
    None, cpk or None, [low, high])`` (``fail(message)`` makes the error naming the file and
    the variable)."""
    from macpherson.description.tolerances import KINDS

    ncomp = KINDS[kind][1]
    dist = rv.get("distribution", "normal")
    vector = ncomp > 1 and KINDS[kind][2]
    valid = DISTRIBUTIONS + (VECTOR_DISTRIBUTIONS if vector else ())
    if dist not in valid:
        hint = "" if vector else " (uniform_ball and rayleigh are for clearance vectors)"
        raise fail(
            f"distribution = '{dist}'{nearest(dist, valid)} (valid: {', '.join(valid)})"
            + (hint if dist in VECTOR_DISTRIBUTIONS else "")
        )
    if dist == "lognormal" and KINDS[kind][2]:
        raise fail(
            f"distribution = 'lognormal' is for stiffness (a positive rate); kind '{kind}' "
            "is an offset about 0 (valid: normal, truncated_normal, uniform"
            + (", uniform_ball, rayleigh)" if vector else ")")
        )
    v_rule = None if "sigma_rule" not in rv else sigma_rule_factor(rv["sigma_rule"], fail)
    v_cpk = None if "cpk" not in rv else capability(rv["cpk"], fail)
    if dist == "uniform_ball" and (v_rule is not None or v_cpk is not None):
        raise fail(
            "sigma_rule/cpk do not apply to distribution 'uniform_ball' (its radius is "
            "the tolerance itself)"
        )
    if isinstance(rv.get("sigma_rule"), str) and v_cpk is not None:
        if rv["sigma_rule"].strip().lower() == "uniform":
            raise fail("cpk applies to a sigma rule, not to sigma_rule = 'uniform'")
    trunc = []
    for key in ("low", "high"):
        b = rv.get(key)
        if b is None:
            trunc.append(None)
            continue
        if dist != "truncated_normal":
            raise fail(
                f"{key} = {b!r}: truncation bounds are for distribution = "
                f"'truncated_normal' (this variable is '{dist}')"
            )
        if not is_number(b):
            raise fail(f"{key} = {b!r} is not a finite number (valid: a number, {unit})")
        trunc.append(float(b))
    lo_t = nominal - tol if trunc[0] is None else trunc[0]
    hi_t = nominal + tol if trunc[1] is None else trunc[1]
    if not lo_t < nominal < hi_t:
        raise fail(
            f"truncation [low, high] = [{lo_t}, {hi_t}] {unit} must hold the nominal "
            f"{nominal} {unit} strictly inside (valid: low < nominal < high)"
        )
    if dist == "truncated_normal" and kind.startswith("bushing") and not lo_t > 0:
        raise fail(f"low = {lo_t} {unit}: a stiffness must stay > 0 (valid: low > 0)")
    return dist, v_rule, v_cpk, trunc


def sigma_rule_factor(value, fail) -> float:
    """The factor ``k`` of ``T = k sigma``: a number > 0, or ``"3sigma"``, ``"4.5 sigma"``,
    ``"uniform"`` (``k = sqrt(3)``)."""
    if isinstance(value, str):
        try:
            return rel.sigma_rule(value)
        except rel.InputError:
            pass
        raise fail(
            f"sigma_rule = {value!r} is not a sigma rule (valid: a number > 0, '3sigma', "
            "'4.5 sigma', 'uniform')"
        )
    if not is_number(value) or not value > 0:
        raise fail(
            f"sigma_rule = {value!r} must be a positive number (valid: finite, > 0; "
            "3 for T = 3 sigma)"
        )
    return float(value)


def capability(value, fail) -> float:
    """A process capability ``Cpk`` (> 0; ``T = k Cpk sigma``)."""
    if not is_number(value) or not value > 0:
        raise fail(f"cpk = {value!r} must be a positive number (valid: finite, > 0, e.g. 1.33)")
    return float(value)


def parse_correlation(raw, variables: list[Variable], fail):
    """The ``[correlation]`` table: ``[[correlation.group]]`` (name, variables, rho in
    [0, 1)) and ``[[correlation.pair]]`` (variables = [a, b], rho in (-1, 1))."""
    if raw is None:
        return (), ()
    if not isinstance(raw, dict):
        raise fail(
            "[correlation] must be a table with [[correlation.group]] / [[correlation.pair]]"
        )
    refuse_unknown_keys(raw, CORRELATION_KEYS, "[correlation]", fail)
    by_name = {v.name: v for v in variables}

    def members(where: str, names, n: int | None) -> tuple[str, ...]:
        if not isinstance(names, list) or not all(isinstance(x, str) for x in names):
            raise fail(f"{where}: variables = {names!r} must be a list of variable names")
        if n is not None and len(names) != n:
            raise fail(f"{where}: variables = {names!r} must name exactly {n} variables")
        if len(names) < 2 or len(set(names)) != len(names):
            raise fail(f"{where}: variables = {names!r} must name at least 2 different variables")
        for x in names:
            if x not in by_name:
                raise fail(
                    f"{where}: no variable '{x}'{nearest(x, by_name)} (variables: "
                    f"{', '.join(by_name)})"
                )
            v = by_name[x]
            if len(v.components) != 1:
                raise fail(
                    f"{where}: variable '{x}' ({v.kind}) has {len(v.components)} components; "
                    "a correlation couples single-component variables"
                )
        return tuple(names)

    def rho_of(where: str, t: dict, low: float, closed: bool) -> float:
        rho = t.get("rho")
        ok = is_number(rho) and (low <= rho if closed else low < rho) and rho < 1
        if not ok:
            rng = f"[{low:g}, 1)" if closed else f"({low:g}, 1)"
            raise fail(f"{where}: rho = {rho!r} must be a number in {rng}")
        return float(rho)

    groups, pairs, seen = [], [], set()
    for k, t in enumerate(_table_list(raw.get("group", []), "[[correlation.group]]", fail)):
        refuse_unknown_keys(t, GROUP_KEYS, "[[correlation.group]]", fail)
        gname = t.get("name")
        if not isinstance(gname, str) or not gname:
            raise fail(f'[[correlation.group]] #{k + 1} needs a name (e.g. "same fixture")')
        where = f"[[correlation.group]] '{gname}'"
        if gname in seen:
            raise fail(f"{where}: duplicate group name")
        seen.add(gname)
        m = members(where, t.get("variables"), None)
        groups.append(CorrelationGroup(gname, m, rho_of(where, t, 0.0, True)))
    done = set()
    for k, t in enumerate(_table_list(raw.get("pair", []), "[[correlation.pair]]", fail)):
        refuse_unknown_keys(t, PAIR_KEYS, "[[correlation.pair]]", fail)
        where = f"[[correlation.pair]] #{k + 1}"
        a, b = members(where, t.get("variables"), 2)
        if frozenset((a, b)) in done:
            raise fail(f"{where}: the pair ('{a}', '{b}') is given twice")
        done.add(frozenset((a, b)))
        pairs.append(CorrelationPair((a, b), rho_of(where, t, -1.0, False)))
    return tuple(groups), tuple(pairs)


def _table_list(raw, where: str, fail) -> list[dict]:
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise fail(f"{where} must be an array of tables ([[...]] entries)")
    return raw


def correlation_matrix(tol: ToleranceSpec) -> np.ndarray:
    """Normal-score correlation of the components from the groups and pairs."""
    index = {tol.variables[c.variable].name: j for j, c in enumerate(tol.components)}
    r = np.eye(len(tol.components))
    for g in tol.groups:
        idx = [index[n] for n in g.variables]
        for a in idx:
            for b in idx:
                if a != b:
                    r[a, b] += g.rho
    for p in tol.pairs:
        a, b = (index[n] for n in p.variables)
        r[a, b] += p.rho
        r[b, a] += p.rho
    return r


def random_vector(
    tol: ToleranceSpec, tolerances: np.ndarray | None = None, nominal: np.ndarray | None = None
) -> rel.RandomVector:
    """:meth:`ToleranceSpec.random_vector
    <macpherson.description.tolerances.ToleranceSpec.random_vector>`."""
    sig = tol.sigma(tolerances)
    t = tol._tolerances(tolerances)
    if nominal is None:
        nominal = tol.nominal_values()
    out: list = []
    for i, v in enumerate(tol.variables):
        comps = list(v.components)
        m = [float(nominal[k]) for k in comps]
        name = v.name
        if v.distribution == "uniform_ball":
            out.append(rel.UniformBall(t[i] * v.factor, dim=len(comps), center=tuple(m), name=name))
            continue
        if v.distribution == "rayleigh":
            out.append(
                rel.RayleighVector(float(sig[comps[0]]), dim=len(comps), center=tuple(m), name=name)
            )
            continue
        for k, mk in zip(comps, m, strict=True):
            cname, s = tol.components[k].name, float(sig[k])
            if v.distribution == "uniform":
                half = s * np.sqrt(3.0)
                out.append(rel.Uniform(mk - half, mk + half, name=cname))
            elif v.distribution == "lognormal":
                out.append(rel.LogNormal(mk, s, name=cname))
            elif v.distribution == "truncated_normal":
                lo, hi = v.bounds(t[i])
                out.append(
                    rel.TruncatedNormal(
                        mk,
                        s,
                        mk + (lo - v.nominal) * v.factor,
                        mk + (hi - v.nominal) * v.factor,
                        name=cname,
                    )
                )
            else:
                out.append(rel.Normal(mk, s, name=cname))
    copula = None if tol.is_independent else correlation_matrix(tol)
    return rel.RandomVector(tuple(out), tol.component_names, copula)


def select(tol: ToleranceSpec, names: Iterable[str]) -> ToleranceSpec:
    """:meth:`ToleranceSpec.select <macpherson.description.tolerances.ToleranceSpec.select>`."""
    from macpherson.exceptions import ToleranceFileError

    keep = set(names)
    for n in keep:
        tol.variable(n)
    if not keep:
        raise ToleranceFileError("no variable selected", path=tol.path)
    vars_, comps = [], []
    for v in tol.variables:
        if v.name not in keep:
            continue
        idx = tuple(range(len(comps), len(comps) + len(v.components)))
        comps.extend(replace(tol.components[k], variable=len(vars_)) for k in v.components)
        vars_.append(replace(v, components=idx))
    groups = tuple(
        replace(g, variables=m)
        for g in tol.groups
        if len(m := tuple(n for n in g.variables if n in keep)) > 1
    )
    pairs = tuple(p for p in tol.pairs if set(p.variables) <= keep)
    return replace(tol, variables=tuple(vars_), components=tuple(comps), groups=groups, pairs=pairs)
