"""The optimization problem of the geometry design (:mod:`macpherson.analysis.design`): the
design problem read and checked once, and in the decision variables ``z = [h, x]`` its
objective, its constraints (reliability: MVFO here, FORM in
:mod:`macpherson.analysis.design_form`; cost cap; packaging) and their exact gradients. Every
design point's geometry is rebuilt, re-solved and differentiated by
:class:`~macpherson.analysis.design_geometry.DesignGeometry`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import ndtr, ndtri

import reliability as rel
from macpherson.analysis.design_form import FormConstraints
from macpherson.analysis.design_geometry import DesignEvaluation, DesignGeometry
from macpherson.analysis.design_point import DesignPoint, design_point
from macpherson.analysis.design_rack import rack_rows
from macpherson.analysis.design_targets import target_curve
from macpherson.analysis.study import StudyOptions, allocation_problem
from macpherson.analysis.travel_reliability import first_order_moments
from macpherson.description.design_problem import DesignProblem
from macpherson.description.hardpoint_binding import bind_hardpoint, hardpoint_position
from macpherson.description.load import load_suspension, suspension_tolerance_data
from macpherson.description.tolerances import parse_tolerances
from macpherson.exceptions import ModelError
from macpherson.sensitivity.direct import DERIVED, SensitivityResult
from macpherson.sensitivity.second_order import DEFAULT_STEP_MM

__all__ = ["SECOND_ORDER", "DesignPoint", "DesignSetup"]

_MM = 1e-3
#: Second-order methods: direct differentiation of eq. 15, central differences of it.
SECOND_ORDER = ("exact", "central")


class DesignSetup(DesignGeometry):
    """The design problem read and checked once: suspension, tolerance data, the limited
    characteristics, the tolerance bounds and cost model, the link matrix. Evaluations are
    cached by design point."""

    def __init__(
        self, problem: DesignProblem, *, step_mm: float = DEFAULT_STEP_MM, method: str = "exact"
    ) -> None:
        self.problem = problem
        self.step_mm = float(step_mm)
        self.method = method
        susp = load_suspension(problem.suspension)
        self.spec = susp.spec
        self.data, self.label = suspension_tolerance_data(susp, problem.tolerances)
        self.tol0 = parse_tolerances(copy.deepcopy(self.data), self.spec, path=self.label)
        have = [lim.characteristic for lim in self.tol0.limits]
        names = problem.reliability_names or tuple(have)
        missing = [n for n in names if n not in have]
        if missing or not names:
            raise ModelError(
                f"{problem.path}: [reliability] characteristics {missing or '(none)'} have no "
                f"band in {self.label} [limits] (limited: {', '.join(have) or 'none'})"
            )
        if any(n in DERIVED for n in names):
            raise ModelError(
                f"{problem.path}: reliability of {[n for n in names if n in DERIVED]}: the "
                "design constraints take characteristics of the configuration (toe, camber...)"
            )
        self.names = tuple(names)
        tol = self.tol0
        # MVFO's second moments of the components: standard deviations (each variable's
        # distribution, sigma rule and capability) and linear correlation (the copula's);
        # a mean offset (a truncation off-centre) would move the band's centre: refused
        std, self.corr, shift = first_order_moments(tol)
        if shift is not None:
            i = int(np.argmax(np.abs(shift)))
            raise ModelError(
                f"{self.label}: {tol.variables[tol.components[i].variable].name}'s mean is "
                "off its nominal (a truncation off-centre): the design constraints take "
                "tolerances centred on the nominal"
            )
        self.std0 = std
        self.non_normal = tuple(v.name for v in tol.variables if v.distribution != "normal")
        for c in problem.coordinates:
            try:
                bind_hardpoint(self.spec, c.hardpoint)
            except ModelError as exc:
                raise ModelError(f"{problem.path}: {c.key}: {exc}") from None
        for hp in problem.hardpoints:
            hardpoint_position(self.spec, hp)  # ModelError naming the hardpoints
        if method not in SECOND_ORDER:
            raise ModelError(f"second_order = {method!r} (valid: {', '.join(SECOND_ORDER)})")
        self.notes: list[str] = []
        # rotation tolerances at a moved joint: the exact second order adds the move of their
        # axis (DesignGeometry.rotation_turns); elsewhere (none of the file kinds) central
        revolute = {x.target for x in tol.parameter_sites if x.kind == "revolute"}
        self.rotation_joints: tuple[str, ...] = ()
        for c in problem.coordinates:
            hit = revolute & {t for t, _ in bind_hardpoint(self.spec, c.hardpoint).targets}
            joints = sorted(t[6:] for t in hit if t.startswith("joint:"))
            self.rotation_joints += tuple(j for j in joints if j not in self.rotation_joints)
            other = sorted(t for t in hit if not t.startswith("joint:"))
            if method == "exact" and other:
                self.method = "central"
                self.notes.append(
                    f"{c.key} moves {other[0]}, where a tolerance is a rotation about an axis "
                    "through the moved point: second order by central differences"
                )
        self.L = problem.link_matrix()
        self.travel = problem.travel_mm * _MM
        self.target_names = tuple(
            dict.fromkeys(t.characteristic for t in problem.targets if t.axis == "travel")
        )
        self.derived = any(n in DERIVED for n in self.target_names)
        self.n_tc = len(tol.components)
        self.T0 = np.array([v.tolerance for v in tol.variables])
        self.weights = np.array([v.cost_weight for v in tol.variables])
        self.cm = tol.component_matrix()
        self.comp_var = np.array([c.variable for c in tol.components])
        self.comp_factor = self.std0 / self.T0[self.comp_var]  # std_c = T_v(c) * comp_factor
        self.band = np.array([tol.limit(n).band for n in self.names])
        self.sigma_star = self.band / ndtri(0.5 * (1.0 + problem.reliability_target))
        # reliability over rack travel ([[rack_reliability]]): MVFO rows (table, name, rack)
        self.rack = rack_rows(problem, self.names, tol, self.label)
        self.rack_tables, self.rack_rows = self.rack.tables, self.rack.rows
        self.rack_sigma_star = self.rack.band / ndtri(0.5 * (1.0 + problem.reliability_target))
        if self.rack_rows and self.form_rows_requested(problem):
            self.notes.append(
                "[[rack_reliability]]: MVFO over rack travel (FORM constraints hold at the "
                "[travel] positions)"
            )
        self._cache: dict[bytes, DesignEvaluation] = {}
        self._cache2: dict[bytes, np.ndarray] = {}
        ap = self.allocation(np.zeros(len(problem.variables)))
        self.t_min, self.t_max = np.asarray(ap.t_min), np.asarray(ap.t_max)
        self.cost_cap: float | None = None
        if problem.optimize_tolerances:
            if problem.cost_cap == "min_cost":
                res = rel.allocate_min_cost(ap, target=problem.reliability_target)
                self.cost_cap = float(res.cost_optimal)
            else:
                self.cost_cap = float(problem.cost_cap)
        self.form_rows = [i for i, n in enumerate(self.names) if problem.method_of(n) == "form"]
        unknown = [n for n, _ in problem.reliability_method_of if n not in self.names]
        if unknown:
            raise ModelError(
                f"{problem.path}: [reliability] method.{unknown[0]}: not a constrained "
                f"characteristic (constrained: {', '.join(self.names)})"
            )
        mvfo_rows = [i for i in range(len(self.names)) if i not in self.form_rows]
        if self.non_normal and mvfo_rows:
            self.notes.append(
                f"{self.label}: {', '.join(self.non_normal)} not normal: the MVFO constraints "
                "take their standard deviations (a second-moment method: the response is "
                'taken as normal; method = "form" uses the distributions)'
            )
        self.form = FormConstraints(self, self.form_rows) if self.form_rows else None

    def allocation(self, h: np.ndarray) -> rel.AllocationProblem:
        """The tolerance-allocation problem (the study's) of the geometry ``h``."""
        ev = self.evaluate(h)
        tol = replace(self.tol0, limits=tuple(self.tol0.limit(n) for n in self.names))
        sw = _FakeSweep(self.travel, {n: ev.values[n] for n in self.names})
        sens = SensitivityResult(sw, tol, {n: ev.a[n] for n in self.names})
        return allocation_problem(sens, StudyOptions(target=self.problem.reliability_target))

    # -- the optimization problem in z = [h, x] -----------------------------------------------

    @property
    def n_var(self) -> int:
        return len(self.problem.variables)

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.asarray(z, float)
        h = z[: self.n_var]
        if not self.problem.optimize_tolerances:
            return h, self.T0.copy()
        return h, self.T0 * np.exp(z[self.n_var :])

    def z0(self) -> np.ndarray:
        n = self.n_var + (len(self.T0) if self.problem.optimize_tolerances else 0)
        return np.zeros(n)

    def bounds(self) -> list[tuple[float, float]]:
        b = list(zip(self.problem.lower_mm, self.problem.upper_mm, strict=True))
        if self.problem.optimize_tolerances:
            b += list(zip(np.log(self.t_min / self.T0), np.log(self.t_max / self.T0), strict=True))
        return [(float(lo), float(hi)) for lo, hi in b]

    def objective(self, z: np.ndarray) -> tuple[float, np.ndarray, dict[str, float]]:
        """``f(z)``, its exact gradient and the RMS deviation of each target."""
        h, T = self.split(z)
        ev = self.evaluate(h)
        f, grad, rms = 0.0, np.zeros(z.size), {}
        for k, t in enumerate(self.problem.targets):
            cv, gv = self.target_curve(ev, k)
            if t.kind == "band":
                d = np.maximum(cv - t.data[1], 0.0) + np.minimum(cv - t.data[0], 0.0)
            else:
                d = cv - t.reference()
            f += t.weight * float(np.mean(d * d))
            grad[: self.n_var] += t.weight * 2.0 * np.mean(d[:, None] * gv, axis=0)
            rms[f"{t.characteristic} #{k + 1}"] = float(np.sqrt(np.mean(d * d)))
        if not self.problem.targets:  # tolerance cost only
            cost = float(np.sum(self.weights / T))
            f = cost
            if self.problem.optimize_tolerances:
                grad[self.n_var :] = -self.weights / T
        return f, grad, rms

    def target_curve(self, ev: DesignEvaluation, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Target ``k``'s characteristic at its positions [unit] and its gradient [per mm]
        (:func:`~macpherson.analysis.design_targets.target_curve`)."""
        t = self.problem.targets[k]
        if t.axis == "rack":
            v, g = ev.rack[k]
        else:
            v, g = ev.values[t.characteristic], ev.g[t.characteristic]
        return target_curve(t, v, g, self.problem.travel_mm)

    def variance(self, h: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MVFO ``sigma^2[r, p] = b^T R b`` [SI^2] (``b_c = a_c std_c``, ``R`` the
        components' linear correlation, identity if independent) and each component's
        contribution ``b_c (R b)_c`` (n_r, n_p, n_c), which sum to it."""
        ev = self.evaluate(h)
        b = np.stack([ev.a[n] for n in self.names]) * (T[self.comp_var] * self.comp_factor)
        rb = b if self.corr is None else b @ self.corr
        terms = b * rb
        return terms.sum(axis=-1), terms

    @staticmethod
    def form_rows_requested(problem: DesignProblem) -> bool:
        """Whether any characteristic's constraints are by FORM."""
        return problem.reliability_method == "form" or any(
            m == "form" for _, m in problem.reliability_method_of
        )

    def rack_variance(self, h: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`variance` of the rows over rack travel: (n_rr,), (n_rr, n_c)."""
        ev = self.evaluate(h)
        b = ev.rack_a * (T[self.comp_var] * self.comp_factor)
        rb = b if self.corr is None else b @ self.corr
        terms = b * rb
        return terms.sum(axis=-1), terms

    def rack_reliability(self, h: np.ndarray, T: np.ndarray) -> np.ndarray:
        """MVFO reliability (n_rr,) of the rows over rack travel (``rack_rows`` order)."""
        var, _ = self.rack_variance(h, T)
        return 1.0 - 2.0 * ndtr(-self.rack.band / np.sqrt(var))

    def reliability(self, h: np.ndarray, T: np.ndarray) -> np.ndarray:
        """``R[r, p]``: MVFO ``1 - 2 Phi(-b / sigma)`` (band about the nominal curve), FORM
        (both tails on the full model) for the characteristics with ``method = "form"``."""
        var, _ = self.variance(h, T)
        r = 1.0 - 2.0 * ndtr(-self.band[:, None] / np.sqrt(var))
        if self.form is not None:
            r[self.form_rows] = self.form.reliability(h, T)
        return r

    def constraint_names(self) -> list[str]:
        out = [
            f"reliability of '{n}' at {x:+g} mm" for n in self.names for x in self.problem.travel_mm
        ]
        out += [
            f"reliability of '{n}' at rack {x:+g} mm (wheel travel {t:+g} mm)"
            for _, n, x, t in self.rack_rows
        ]
        if self.problem.optimize_tolerances:
            out.append("tolerance cost cap")
        for b in self.problem.boxes:
            for i, ax in enumerate("xyz"):
                out += [
                    f"box of {b.hardpoint}.{ax} >= {b.min_mm[i]:g} mm",
                    f"box of {b.hardpoint}.{ax} <= {b.max_mm[i]:g} mm",
                ]
        out += [f"distance {m.a}-{m.b} >= {m.min_mm:g} mm" for m in self.problem.min_lengths]
        return out

    def constraints(self, z: np.ndarray, *, jacobian: bool = True):
        """Constraint values ``g(z) >= 0`` (:meth:`constraint_names` order) and their
        Jacobian (n_constraints, n_z)."""
        h, T = self.split(z)
        var, terms = self.variance(h, T)
        nr, npos = var.shape
        g = [(2.0 * np.log(self.sigma_star)[:, None] - np.log(var)).ravel()]
        jac = []
        if jacobian:
            da = self.second_order(h)  # (n_var, n_r, n_p, n_c)
            ev = self.evaluate(h)
            sc = T[self.comp_var] * self.comp_factor
            b = np.stack([ev.a[n] for n in self.names]) * sc
            rb = b if self.corr is None else b @ self.corr
            dvar = 2.0 * np.einsum("rpc,jrpc->rpj", rb * sc, da)
            j_rel = np.zeros((nr * npos, z.size))
            j_rel[:, : self.n_var] = -(dvar / var[..., None]).reshape(nr * npos, -1)
            if self.problem.optimize_tolerances:
                share = terms @ self.cm.T  # (n_r, n_p, n_v)
                j_rel[:, self.n_var :] = -2.0 * (share / var[..., None]).reshape(nr * npos, -1)
        if self.form is not None:  # the FORM rows replace the MVFO ones
            rows = (np.array(self.form_rows)[:, None] * npos + np.arange(npos)).ravel()
            out = self.form.constraints(h, T, jacobian=jacobian)
            g[0][rows] = out[0] if jacobian else out
            if jacobian:
                j_rel[rows, : self.n_var] = out[1]
                if self.problem.optimize_tolerances:
                    j_rel[rows, self.n_var :] = out[2]
        if jacobian:
            jac.append(j_rel)
        if self.rack_rows:  # MVFO over rack travel, the same form
            rvar, rterms = self.rack_variance(h, T)
            g.append(2.0 * np.log(self.rack_sigma_star) - np.log(rvar))
            if jacobian:
                da = self.rack_second_order(h)  # (n_var, n_rr, n_c)
                sc = T[self.comp_var] * self.comp_factor
                b = self.evaluate(h).rack_a * sc
                rb = b if self.corr is None else b @ self.corr
                dvar = 2.0 * np.einsum("rc,jrc->rj", rb * sc, da)
                j_rack = np.zeros((len(self.rack_rows), z.size))
                j_rack[:, : self.n_var] = -dvar / rvar[:, None]
                if self.problem.optimize_tolerances:
                    j_rack[:, self.n_var :] = -2.0 * (rterms @ self.cm.T) / rvar[:, None]
                jac.append(j_rack)
        if self.problem.optimize_tolerances:
            cost = float(np.sum(self.weights / T))
            g.append(np.array([math.log(self.cost_cap) - math.log(cost)]))
            if jacobian:
                row = np.zeros((1, z.size))
                row[0, self.n_var :] = self.weights / T / cost
                jac.append(row)
        pos = self.positions(h)
        dpos = self.position_jacobian()
        for b in self.problem.boxes:
            for i in range(3):
                p, dp = pos[b.hardpoint][i], dpos[b.hardpoint][i]
                g.append(np.array([p - b.min_mm[i], b.max_mm[i] - p]))
                if jacobian:
                    rows = np.zeros((2, z.size))
                    rows[0, : self.n_var], rows[1, : self.n_var] = dp, -dp
                    jac.append(rows)
        for m in self.problem.min_lengths:
            d = pos[m.a] - pos[m.b]
            dist = float(np.linalg.norm(d))
            g.append(np.array([dist - m.min_mm]))
            if jacobian:
                row = np.zeros((1, z.size))
                row[0, : self.n_var] = (d / dist) @ (dpos[m.a] - dpos[m.b])
                jac.append(row)
        g = np.concatenate(g)
        return (g, np.vstack(jac)) if jacobian else g

    def point(self, z: np.ndarray) -> DesignPoint:
        """The evaluated design at ``z`` (:func:`~macpherson.analysis.design_point.
        design_point`)."""
        return design_point(self, z)

    def rack_minima(self, h: np.ndarray, T: np.ndarray) -> dict[str, tuple[float, float]]:
        """:meth:`RackRows.minima <macpherson.analysis.design_rack.RackRows.minima>` of the
        MVFO reliability over rack travel at ``(h, T)``."""
        return self.rack.minima(self.rack_reliability(h, T)) if self.rack_rows else {}


@dataclass(frozen=True)
class _FakeSweep:
    """What :func:`~macpherson.analysis.study.allocation_problem` reads of a sweep."""

    travel: np.ndarray
    values: dict
