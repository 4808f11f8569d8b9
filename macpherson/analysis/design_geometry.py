"""The geometry side of the geometry design (:mod:`macpherson.analysis.design`): a design
point's suspension rebuilt with the hardpoints moved and re-solved over the travel, its values
and exact first-order sensitivities (eq. 15, the design variables as extra position
components), the second-order design sensitivities (direct differentiation of eq. 15 or
central differences, :mod:`macpherson.sensitivity.second_order`) with the turn of a length
tolerance's direction, and the hardpoints' vehicle-frame positions.

:class:`DesignGeometry` is the base of :class:`~macpherson.analysis.design_setup.DesignSetup`,
which reads the problem and sets the attributes used here (``problem``, ``spec``, ``data``,
``label``, ``tol0``, ``names``, ``target_names``, ``derived``, ``L``, ``travel``, ``n_tc``,
``method``, ``step_mm``, ``form``, ``_cache``, ``_cache2``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from macpherson.analysis.design_rack import rack_reliability_sweeps
from macpherson.analysis.design_targets import rack_sweeps
from macpherson.analysis.variants import apply_overrides
from macpherson.description.hardpoint_binding import (
    bind_hardpoint,
    design_placements,
    hardpoint_position,
)
from macpherson.description.tolerances import parse_tolerances
from macpherson.exceptions import AssemblyError
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep
from macpherson.sensitivity.second_order import central_second_order, exact_second_order

__all__ = ["DesignEvaluation", "DesignGeometry"]

_MM = 1e-3


@dataclass
class DesignEvaluation:
    """One design geometry solved over the travel (:meth:`DesignGeometry.evaluate`): values
    [SI] over the positions, sensitivities ``a`` to the tolerance components [SI/SI] and ``g``
    to the design variables [SI/mm], and for a design evaluation its model and the steer-range
    targets' rack curves."""

    values: dict[str, np.ndarray]  # SI over the positions
    a: dict[str, np.ndarray]  # (n_p, n_tc) SI per SI, tolerance components
    g: dict[str, np.ndarray]  # (n_p, n_var) SI per mm of the design variables
    #: design evaluations: (spec, sm, tol, sweep, coordinate columns, length helpers, gradients)
    model: tuple = ()
    #: steer-range targets: target index -> (values over its rack positions, gradients)
    rack: dict = field(default_factory=dict)
    #: joint with a rotation tolerance at a moved point -> first of its 3 helper components
    rotation: dict = field(default_factory=dict)
    #: reliability over rack travel, per [[rack_reliability]] table: (values by name
    #: (n_rack,), sensitivities by name (n_rack, all components), steered q, lam)
    rack_rel: list = field(default_factory=list)
    #: their rows (table, name, rack position) stacked: values (n_rr,), a (n_rr, n_tc)
    rack_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rack_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))


class DesignGeometry:
    """Rebuilds, re-solves and differentiates the design geometries of a
    :class:`~macpherson.analysis.design_setup.DesignSetup` (module docstring)."""

    def geometry(self, h: np.ndarray):
        """The suspension and tolerance data with the design variables moved by ``h`` [mm]."""
        moves = self.L @ np.asarray(h, float)
        over = {
            f"{c.hardpoint}.{c.axis}+=": float(m)
            for c, m in zip(self.problem.coordinates, moves, strict=True)
            if m != 0.0
        }
        return apply_overrides(self.spec, self.data, over, where=self.problem.path)

    def _solve(self, h: np.ndarray, design: bool) -> DesignEvaluation:
        try:
            return self._solve_at(h, design)
        except AssemblyError as exc:  # say which design did not assemble
            moves = ", ".join(
                f"{v} {m:+.4g}" for v, m in zip(self.problem.variables, h, strict=True)
            )
            raise type(exc)(
                f"{self.problem.path}: the design with moves ({moves}) mm: {exc}"
            ) from None

    def _solve_at(self, h: np.ndarray, design: bool) -> DesignEvaluation:
        spec, data = self.geometry(h)
        data = copy.deepcopy(data)
        cols = []
        if design:
            have = {
                (v.get("element"), v.get("component")): i
                for i, v in enumerate(data["variable"])
                if v.get("kind") == "position"
            }
            for c in self.problem.coordinates:
                key = (f"hardpoint:{c.hardpoint}", c.axis)
                if key in have:
                    cols.append(("var", have[key]))
                    continue
                p = hardpoint_position(spec, c.hardpoint)["xyz".index(c.axis)] / _MM
                data["variable"].append(
                    dict(
                        name=f"design:{c.key}",
                        kind="position",
                        element=key[0],
                        component=c.axis,
                        unit="mm",
                        nominal=float(p),
                        tolerance=1.0,
                    )
                )
                cols.append(("new", len(data["variable"]) - 1))
            aux = self._length_helpers(data)
            rot = self._rotation_helpers(data, spec)
        tol = parse_tolerances(data, spec, path=self.label)
        sm = build_sensitivity_model(spec, tol, mode=self.problem.mode)
        sens = sensitivity_sweep(sm, tol, self.travel, travel_derivatives=design and self.derived)
        names = set(self.names) | (set(self.target_names) if design else set())
        ev = DesignEvaluation({}, {}, {})
        idx = [tol.variables[i].components[0] for _, i in cols]
        for n in names:
            ev.values[n] = np.asarray(sens.sweep.values[n])
            grad = sens.gradient[n]
            ev.a[n] = grad[:, : self.n_tc]
            if design:
                ev.g[n] = grad[:, idx] * _MM @ self.L
        if design:
            helpers = {k: list(tol.variables[v[0]].components) for k, v in aux.items()}
            full = {n: sens.gradient[n] for n in self.names}
            ev.model = (spec, sm, tol, sens.sweep, np.array(idx, int), helpers, full)
            ev.rotation = {j: tol.variables[v].components[0] for j, v in rot.items()}
            ev.rack = rack_sweeps(
                sm, tol, self.problem.targets, np.array(idx, int), self.L, where=self.problem.path
            )
        if self.problem.rack_reliability:
            ev.rack_rel = rack_reliability_sweeps(
                sm, tol, self.rack_tables, where=self.problem.path
            )
            ev.rack_values = np.concatenate(
                [
                    vals[n]
                    for (vals, _, _, _), (names, _, _) in zip(
                        ev.rack_rel, self.rack_tables, strict=True
                    )
                    for n in names
                ]
            )
            ev.rack_a = np.concatenate(
                [
                    sens[n][:, : self.n_tc]
                    for (_, sens, _, _), (names, _, _) in zip(
                        ev.rack_rel, self.rack_tables, strict=True
                    )
                    for n in names
                ]
            )
        return ev

    def _length_helpers(self, data: dict) -> dict[int, list[int]]:
        """For every ``length`` variable, the index of a ``ball_clearance`` variable on the
        same closure side (the file's, else one added to ``data``): its components are the
        sensitivities to the closure point's motion along its link's axes, which carry the
        change of the length's direction when the point moves in its link
        (:meth:`_exact_second_order`)."""
        out: dict[int, list[int]] = {}
        rows = data["variable"]
        for i, v in enumerate(rows[: len(self.tol0.variables)]):
            if v.get("kind") != "length":
                continue
            el = v.get("element")
            hit = [
                k
                for k, w in enumerate(rows)
                if w.get("kind") == "ball_clearance" and w.get("element") == el
            ]
            if not hit:
                rows.append(
                    dict(
                        name=f"design-helper:{v['name']}",
                        kind="ball_clearance",
                        element=el,
                        unit="mm",
                        nominal=0.0,
                        tolerance=1.0,
                    )
                )
                hit = [len(rows) - 1]
            out[i] = hit
        return out

    def clear_cache(self) -> None:
        """Forget the cached evaluations."""
        self._cache.clear()
        self._cache2.clear()
        if self.form is not None:
            self.form.clear_cache()

    def evaluate(self, h: np.ndarray) -> DesignEvaluation:
        """Values and exact first-order sensitivities at ``h`` (cached)."""
        key = np.asarray(h, float).tobytes()
        if key not in self._cache:
            self._cache[key] = self._solve(np.asarray(h, float), True)
        return self._cache[key]

    def second_order(self, h: np.ndarray) -> np.ndarray:
        """``da[r, p, c] / dh_j`` (n_var, n_r, n_p, n_tc) per mm: by direct differentiation
        (``method = "exact"``, :func:`~macpherson.sensitivity.second_order.exact_second_order`)
        or central differences of the exact first-order sensitivities (``"central"``)."""
        key = np.asarray(h, float).tobytes()
        if key not in self._cache2 and self.method == "exact":
            ev = self.evaluate(np.asarray(h, float))
            _, _, _, sw, _, _, full = ev.model
            self._cache2[key] = self._exact_second_order(ev, sw.q, sw.lam, self.names, full)
        if key not in self._cache2:
            d = central_second_order(
                lambda x: {n: a for n, a in self._solve(x, False).a.items()},
                np.asarray(h, float),
                np.eye(len(h)),
                step=self.step_mm,
            )
            self._cache2[key] = np.stack([d[n] for n in self.names], axis=1)
        return self._cache2[key]

    def rack_second_order(self, h: np.ndarray) -> np.ndarray:
        """``d rack_a[row, c] / dh_j`` (n_var, n_rr, n_tc) per mm of the reliability rows over
        rack travel (:meth:`second_order` at the steered equilibria)."""
        key = np.asarray(h, float).tobytes() + b"rack"
        if key not in self._cache2 and self.method == "exact":
            ev = self.evaluate(np.asarray(h, float))
            parts = []
            for (_, sens, q, lam), (names, _, _) in zip(ev.rack_rel, self.rack_tables, strict=True):
                d = self._exact_second_order(ev, q, lam, names, sens)  # (n_var, n_r, n_rack, c)
                parts.append(d.reshape(d.shape[0], -1, d.shape[-1]))
            self._cache2[key] = np.concatenate(parts, axis=1)
        if key not in self._cache2:
            d = central_second_order(
                lambda x: {"rack": self._solve(x, False).rack_a},
                np.asarray(h, float),
                np.eye(len(h)),
                step=self.step_mm,
            )
            self._cache2[key] = d["rack"]
        return self._cache2[key]

    def _exact_second_order(
        self,
        ev: DesignEvaluation,
        q: np.ndarray,
        lam: np.ndarray,
        names: tuple[str, ...],
        full: dict[str, np.ndarray],
    ) -> np.ndarray:
        """Direct differentiation of eq. 15 at the equilibria ``q``, ``lam`` of the design
        model of ``ev`` (its wheel-travel sweep or a steering event) with the length turns and
        rotation-axis moves added, ``full`` the characteristics' sensitivities to every
        component there. Returns (n_var, len(names), n, n_tc) per mm."""
        from macpherson.characteristics.features import feature_context

        _, sm, tol, _, cols, _, _ = ev.model
        sd = sm.create_data()
        ctx = feature_context(sm, sd)
        d = exact_second_order(
            sm, sd, q, lam, tol, ctx, names, np.arange(self.n_tc), cols
        )  # (n_coordinates, n_r, n_p, n_tc) per m, at fixed tolerance-site definitions
        for ci, hv, du in self.length_turns(ev):
            for k in np.flatnonzero(np.any(du, axis=1)):
                for r, n in enumerate(names):
                    d[k, r, :, ci] += full[n][:, hv] @ du[k]
        for hv, dirs, revs in self.rotation_turns(ev):
            for ci, omega, before in revs:
                w = np.cross(omega, dirs) * before[:, None]  # (n_coordinates, 3)
                for r, n in enumerate(names):
                    d[:, r, :, ci] -= np.einsum("pa,ka->kp", full[n][:, hv], w)
        return np.einsum("krpc,kj->jrpc", d, self.L) * _MM

    def length_turns(self, ev: DesignEvaluation) -> list[tuple[int, list[int], np.ndarray]]:
        """The turn of every length tolerance's direction under the design moves: a length
        moves its closure point along ``u = p / |p|`` in its link, ``a_len = u . a_e`` with
        ``a_e`` the sensitivities along the link's axes there (the ``ball_clearance`` helper
        components); a design move of the point in its link turns ``u``:
        ``du = (I - u u^T) dp / |p|``.

        Returns:
            Per length: (its component index, the helper's component indices, ``du``
            (n_coordinates, 3) [1/m per m of each moved coordinate]).
        """
        spec, _, tol, _, _, helpers, _ = ev.model
        world = design_placements(spec)
        out = []
        for vi, hv in helpers.items():
            var = tol.variables[vi]
            cname, _, side = var.element.partition(":")
            c = next(x for x in spec.closures if x.name == cname)
            link, p = (c.body_a, c.p_ap) if side == "A" else (c.body_b, c.p_bq)
            p = np.asarray(p, float)
            u = p / np.linalg.norm(p)
            rt = world[link].rotation.T
            du = np.zeros((len(self.problem.coordinates), 3))
            for k, co in enumerate(self.problem.coordinates):
                e = np.zeros(3)
                e["xyz".index(co.axis)] = 1.0
                dp = np.zeros(3)
                for t, _ in bind_hardpoint(spec, co.hardpoint).targets:
                    if t == f"closure:{cname}:{side}":
                        dp += rt @ e
                    elif t.startswith("child:") and spec.joint(t[6:]).child == link:
                        dp -= rt @ e
                du[k] = (dp - u * (u @ dp)) / np.linalg.norm(p)
            out.append((var.components[0], hv, du))
        return out

    def _rotation_helpers(self, data: dict, spec) -> dict[str, int]:
        """For every joint in ``rotation_joints`` (a rotation tolerance at a moved point), three
        ``position`` variables of the joint (its parent frame's x, y, z) added to ``data``:
        translations after every parameter site there, whose sensitivities carry the move of
        the rotation's axis (:meth:`rotation_turns`). Returns joint -> the x variable's index."""
        rows = data["variable"]
        out: dict[str, int] = {}
        for j in self.rotation_joints:
            out[j] = len(rows)
            for i, ax in enumerate("xyz"):
                rows.append(
                    dict(
                        name=f"design-helper:{j}.{ax}",
                        kind="position",
                        element=j,
                        component=ax,
                        unit="mm",
                        nominal=float(spec.joint(j).xyz[i] / _MM),
                        tolerance=1.0,
                    )
                )
        return out

    def rotation_turns(self, ev: DesignEvaluation) -> list[tuple[list[int], np.ndarray, list]]:
        """The move of every rotation tolerance's axis under the design moves. A rotation
        tolerance at joint ``J`` is a revolute parameter joint ``R`` at J's origin; a design
        move ``d`` of that point inserted after it turns the moved point about the old axis
        (``R T(d)``) where the rebuilt geometry turns about the moved one (``T(d) R``):
        ``R T(e d) = T(e (R d - d)) T(e d) R``, so the parameter model is the rebuilt one with
        a translation ``e R_all^T (R_pre d - d)`` after every site at J (``R_pre``: the
        rotations before the move's site, ``R_all``: all at J; the helper components of
        :meth:`_rotation_helpers`), and ``dc/de`` (rebuilt) ``= dc/de`` (model) ``- a_v .
        R_all^T (R_pre d - d)``. At zero rotation its derivative in the rotation ``theta_c``
        is ``-a_v . (omega_c x d)`` for the rotations before the move.

        Returns:
            Per joint: (the 3 helper component indices, ``d`` (n_coordinates, 3) the moves'
            directions in J's parent frame [m per m], the rotations ``(component index,
            omega (3,) in the parent frame, (n_coordinates,) 1.0 where the rotation comes
            before the coordinate's site else 0.0)`` in chain order).
        """
        spec, _, tol, _, cols, _, _ = ev.model
        world = design_placements(spec)
        sites = list(tol.parameter_sites)
        out = []
        for j, c0 in ev.rotation.items():
            target = f"joint:{j}"
            rt = world[spec.joint(j).parent].rotation.T
            dirs = np.zeros((len(self.problem.coordinates), 3))
            at = np.full(len(self.problem.coordinates), -1)
            for k, col in enumerate(cols):
                comp = tol.components[int(col)]
                for site in (comp.site, *comp.extra_sites):
                    if site is not None and site.target == target:
                        axis = np.asarray(site.axis, float)
                        dirs[k] = rt @ axis if site.frame == "vehicle" else axis
                        at[k] = sites.index(site)
            revs = []
            for ci, comp in enumerate(tol.components[: self.n_tc]):
                site = comp.site
                if site is not None and site.kind == "revolute" and site.target == target:
                    before = ((at >= 0) & (at > sites.index(site))).astype(float)
                    revs.append((ci, np.asarray(site.axis, float), before))
            out.append(([c0, c0 + 1, c0 + 2], dirs, revs))
        return out

    def positions(self, h: np.ndarray) -> dict[str, np.ndarray]:
        """Vehicle-frame positions [mm] of the problem's hardpoints at ``h`` (the moves are
        vehicle-frame translations: base position + move)."""
        moves = self.L @ np.asarray(h, float)
        out = {hp: hardpoint_position(self.spec, hp) / _MM for hp in self.problem.hardpoints}
        for c, m in zip(self.problem.coordinates, moves, strict=True):
            out.setdefault(c.hardpoint, hardpoint_position(self.spec, c.hardpoint) / _MM)
            out[c.hardpoint] = out[c.hardpoint].copy()
            out[c.hardpoint]["xyz".index(c.axis)] += m
        return out

    def position_jacobian(self) -> dict[str, np.ndarray]:
        """d position [mm] / d h [mm]: (3, n_var) per hardpoint."""
        out = {hp: np.zeros((3, self.n_var)) for hp in self.problem.hardpoints}
        for i, c in enumerate(self.problem.coordinates):
            out.setdefault(c.hardpoint, np.zeros((3, self.n_var)))
            out[c.hardpoint]["xyz".index(c.axis)] += self.L[i]
        return out
