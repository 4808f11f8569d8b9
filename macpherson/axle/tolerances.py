"""The axle's tolerance model: the corner tolerance file applied to each side, the sides'
random variables (independent, or correlated through a left/right coefficient), and the
limit bands of the axle's alignment specifications.

* **Variables.** The corner file is read against each corner (the left one with the
  lateral nominals mirrored about the vehicle centre plane ``y = c``, as the mirrored
  description has it: a ``position`` along ``y`` has its nominal ``y -> 2c - y`` in the
  vehicle frame, negated in a moving link's frame). Every variable and component appears
  twice, named ``left.<name>`` and ``right.<name>`` (:data:`SIDES`), left first: the axle's
  component vector is the left corner's components, then the right corner's. Each side keeps
  its own ``[correlation]`` groups and pairs.
* **Side correlation** ``rho`` (axle file ``side_correlation``, CLI ``--side-correlation``;
  ``[0, 1)``, default 0: the sides independent): the normal-score correlation of each
  component with its mirror image on the other side (parts from one batch, one fixture).
  The mirror image of a component is the same component of the other corner with its
  direction mirrored about ``y = 0``: a left component whose site moves opposite to the
  mirrored right one (a lateral offset ``y``, a clearance's ``[y]``, a tilt about ``x`` or
  ``z``) is correlated with ``-rho`` in the models' own coordinates (:func:`mirror_signs`),
  so that ``rho > 0`` means "the same deviation, mirrored". Components of vector
  distributions (``uniform_ball``, ``rayleigh``) stay independent (a Gaussian copula does
  not couple them).
* **Axle limits** ``[axle_limits]`` of the tolerance file: two-sided bands about the nominal
  curve of ``total_toe``, ``cross_camber``, ``cross_caster`` (deg, over parallel travel) and
  ``roll_steer`` (deg/deg, over the roll event) (:data:`AXLE_LIMITS`); required for axle
  reliability (no default: the specification belongs to the vehicle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

import reliability as rel
from macpherson.axle.description import AxleSpec
from macpherson.description.keys import is_number, nearest, refuse_unknown_keys
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerance_statistics import correlation_matrix
from macpherson.description.tolerances import (
    ToleranceSpec,
    parse_tolerances,
    read_tolerance_data,
)
from macpherson.exceptions import ToleranceFileError
from macpherson.model.model import build_model

__all__ = [
    "AXLE_LIMITS",
    "SIDES",
    "AxleLimit",
    "AxleToleranceSpec",
    "axle_tolerances",
    "load_axle_tolerances",
    "mirror_signs",
    "parse_axle_limits",
    "select_axle_variables",
]

#: The two sides, in the order of the axle's component vector; names are ``<side>.<name>``.
SIDES = ("left", "right")
_DEG = math.pi / 180.0
#: Axle characteristics with a limit band: name -> (file unit, factor from SI to it, event).
AXLE_LIMITS = {
    "total_toe": ("deg", 1.0 / _DEG, "parallel"),
    "cross_camber": ("deg", 1.0 / _DEG, "parallel"),
    "cross_caster": ("deg", 1.0 / _DEG, "parallel"),
    "roll_steer": ("deg/deg", 1.0, "roll"),
}
_VECTOR = ("uniform_ball", "rayleigh")


@dataclass(frozen=True)
class AxleLimit:
    """Two-sided band ``+- band`` [SI: rad, rad/rad for roll steer] about the nominal curve
    of an axle characteristic (:data:`AXLE_LIMITS`)."""

    characteristic: str
    band: float
    unit: str

    @property
    def band_file(self) -> float:
        """The band in :attr:`unit`."""
        return self.band * AXLE_LIMITS[self.characteristic][1]


@dataclass(frozen=True)
class AxleToleranceSpec(ToleranceSpec):
    """Both sides' tolerances as one tolerance model (a :class:`ToleranceSpec` whose
    variables and components are the left corner's then the right corner's, prefixed
    ``left.``/``right.``), with the side correlation in its random vector.

    Attributes:
        left, right: Each corner's tolerances (read against that corner; unprefixed names).
        side_correlation: Normal-score correlation of each component with its mirror image.
        mirror: ``(component name, +1 or -1)`` pairs (unprefixed names): the sign of that
            correlation in the models' coordinates (:func:`mirror_signs`).
        axle_limits: The ``[axle_limits]`` bands.
    """

    left: ToleranceSpec | None = None
    right: ToleranceSpec | None = None
    side_correlation: float = 0.0
    mirror: tuple[tuple[str, float], ...] | None = field(default=None, repr=False)
    axle_limits: tuple[AxleLimit, ...] = ()

    @property
    def is_independent(self) -> bool:
        """No correlation on either side and none between the sides."""
        return self.side_correlation == 0.0 and not (self.groups or self.pairs)

    @property
    def n_left(self) -> int:
        """Number of the left corner's components (the first ones)."""
        return len(self.left.components)

    def axle_limit(self, name: str) -> AxleLimit:
        """The band of axle characteristic ``name``.

        Raises:
            ToleranceFileError: the file has no band for it.
        """
        for lim in self.axle_limits:
            if lim.characteristic == name:
                return lim
        have = ", ".join(lim.characteristic for lim in self.axle_limits) or "none"
        raise ToleranceFileError(
            f"[axle_limits] has no band for {name} (has: {have})", path=self.path
        )

    def require_axle_limits(self) -> None:
        """Refuse a file without ``[axle_limits]`` (axle reliability needs them).

        Raises:
            ToleranceFileError: one line naming the file and the keys expected.
        """
        if not self.axle_limits:
            raise ToleranceFileError(
                "no [axle_limits] table: axle reliability needs a band per axle "
                "characteristic, e.g. [axle_limits] total_toe = { band = 0.3, unit = "
                f'"deg" }} (valid: {", ".join(AXLE_LIMITS)}; docs/kc-events.md)',
                path=self.path,
            )

    def correlation_matrix(self) -> np.ndarray:
        """Normal-score correlation of the components: each side's groups and pairs, and
        ``rho * mirror`` between each component and its counterpart (zero for the
        components of vector distributions)."""
        r = correlation_matrix(self)
        rho = self.side_correlation
        if rho:
            sign = dict(self.mirror)
            right = {c.name: j for j, c in enumerate(self.right.components)}
            nl = self.n_left
            for i, c in enumerate(self.left.components):
                v = self.left.variables[c.variable]
                if v.distribution in _VECTOR or c.name not in right:
                    continue
                j = nl + right[c.name]
                r[i, j] = r[j, i] = rho * sign[c.name]
        return r

    def random_vector(
        self, tolerances: np.ndarray | None = None, *, nominal: np.ndarray | None = None
    ) -> rel.RandomVector:
        """Both sides' components as one :class:`reliability.RandomVector` [SI] with the
        sides' correlation (as :meth:`ToleranceSpec.random_vector`)."""
        rv = super().random_vector(tolerances, nominal=nominal)
        if self.is_independent:
            return rv
        return rel.RandomVector(rv.variables, rv.names, self.correlation_matrix())


def _prefixed(tol: ToleranceSpec, side: str, v0: int, c0: int):
    variables = tuple(
        replace(
            v,
            name=f"{side}.{v.name}",
            label=f"{side} {v.label}",
            components=tuple(c0 + k for k in v.components),
        )
        for v in tol.variables
    )
    comps = tuple(
        replace(c, variable=v0 + c.variable, name=f"{side}.{c.name}") for c in tol.components
    )
    groups = tuple(
        replace(g, name=f"{side}.{g.name}", variables=tuple(f"{side}.{n}" for n in g.variables))
        for g in tol.groups
    )
    pairs = tuple(
        replace(p, variables=tuple(f"{side}.{n}" for n in p.variables)) for p in tol.pairs
    )
    return variables, comps, groups, pairs


def axle_tolerances(
    left: ToleranceSpec,
    right: ToleranceSpec,
    *,
    side_correlation: float = 0.0,
    mirror: np.ndarray | None = None,
    axle_limits: tuple[AxleLimit, ...] = (),
    path: str | None = None,
) -> AxleToleranceSpec:
    """Both corners' tolerances as one :class:`AxleToleranceSpec` (``mirror``: as
    :func:`mirror_signs` returns them; the side correlation couples the components of the
    same name).

    Raises:
        ToleranceFileError: ``side_correlation``
            outside ``[0, 1)``, no ``mirror`` signs with a correlation, or a joint
            correlation that is not positive definite.
    """
    where = path or right.path
    if not is_number(side_correlation) or not 0.0 <= side_correlation < 1.0:
        raise ToleranceFileError(
            f"side_correlation = {side_correlation!r} must be a number in [0, 1)", path=where
        )
    if side_correlation and mirror is None:
        raise ToleranceFileError("a side correlation needs the mirror signs", path=where)
    lv, lc, lg, lp = _prefixed(left, "left", 0, 0)
    rv, rc, rg, rp = _prefixed(right, "right", len(lv), len(lc))
    out = AxleToleranceSpec(
        where,
        lv + rv,
        lc + rc,
        (),
        right.sigma_rule,
        False,
        right.cpk,
        lg + rg,
        lp + rp,
        left=left,
        right=right,
        side_correlation=float(side_correlation),
        mirror=None if mirror is None else tuple(mirror),
        axle_limits=tuple(axle_limits),
    )
    if not out.is_independent:
        try:
            rel.GaussianCopula(out.correlation_matrix(), out.component_names)
        except rel.InputError as exc:
            raise ToleranceFileError(
                f"side_correlation = {side_correlation}: the joint correlation of both sides "
                f"is not valid ({exc}); lower it or the file's [correlation]",
                path=where,
            ) from None
    return out


def parse_axle_limits(data: dict, *, path: str) -> tuple[AxleLimit, ...]:
    """The ``[axle_limits]`` table of a decoded tolerance file (empty without one).

    Raises:
        ToleranceFileError: one line naming the file, the key, the value and the valid range.
    """

    def fail(msg: str) -> ToleranceFileError:
        return ToleranceFileError(msg, path=path)

    raw = data.get("axle_limits")
    if raw is None:
        return ()
    if not isinstance(raw, dict):
        raise fail('[axle_limits] must be a table, e.g. total_toe = { band = 0.3, unit = "deg" }')
    out = []
    for name, lim in raw.items():
        if name not in AXLE_LIMITS:
            raise fail(
                f"[axle_limits] names unknown axle characteristic '{name}'"
                f"{nearest(name, AXLE_LIMITS)} (valid: {', '.join(AXLE_LIMITS)})"
            )
        unit, factor, _ = AXLE_LIMITS[name]
        if not isinstance(lim, dict) or "band" not in lim:
            raise fail(f'[axle_limits] {name} needs {{ band = ..., unit = "{unit}" }}')
        refuse_unknown_keys(lim, ("band", "unit"), f"[axle_limits] {name}", fail)
        band = lim["band"]
        if not is_number(band) or not band > 0:
            raise fail(
                f"[axle_limits] {name}: band = {band!r} must be positive (valid: a finite "
                f"number > 0 {unit})"
            )
        got = lim.get("unit", unit)
        if got != unit:
            raise fail(f"[axle_limits] {name}: unit = {got!r}, expected '{unit}'")
        out.append(AxleLimit(name, float(band) / factor, unit))
    return tuple(out)


def _mirror_mm(v: float, offset: float) -> float:
    """A lateral coordinate [mm] mirrored: ``offset - v`` (``offset`` 2c), ``-v`` at c = 0."""
    return offset - v if offset else -v


def _mirrored_data(data: dict, right: SuspensionSpec, centreline_y: float) -> dict:
    """The tolerance file as the left (mirrored) corner reads it: lateral positions'
    nominals (and truncation bounds) mirrored about the centre plane ``y = c``: ``2c - y``
    for a coordinate in the vehicle frame (a ``hardpoint:``, a joint from the root link of
    the ``right`` corner), ``-y`` in a moving link's frame."""
    out = dict(data)
    rows = []
    parents = {j.name: j.parent for j in right.joints}
    for rv in data.get("variable", []) or []:
        if isinstance(rv, dict) and rv.get("kind") == "position" and rv.get("component") == "y":
            rv = dict(rv)
            el = rv.get("element")
            in_vehicle = isinstance(el, str) and (
                el.startswith("hardpoint:") or parents.get(el) == right.root
            )
            # in mm, a position's only unit (the reader refuses another one)
            off = 2e3 * centreline_y if in_vehicle and centreline_y else 0.0
            for key in ("nominal",):
                if is_number(rv.get(key)):
                    rv[key] = _mirror_mm(rv[key], off)
            lo, hi = rv.get("low"), rv.get("high")
            if lo is not None or hi is not None:
                rv.pop("low", None)
                rv.pop("high", None)
                if is_number(hi):
                    rv["low"] = _mirror_mm(hi, off)
                if is_number(lo):
                    rv["high"] = _mirror_mm(lo, off)
        rows.append(rv)
    if "variable" in data:
        out["variable"] = rows
    return out


def mirror_signs(
    spec: AxleSpec, left: ToleranceSpec, right: ToleranceSpec
) -> tuple[tuple[str, float], ...]:
    """Per component ``(name, sign)``: +1 when the left site moves as the mirror image of
    the right one (world directions at design compared through ``y -> -y``; a rotation's axis is a
    pseudovector, mirrored with the opposite sign), else -1; +1 for stiffness components."""
    dirs = []
    for cs, tol in ((spec.left, left), (spec.right, right)):
        sm = build_model(cs, mode="kinematic", parameter_sites=tol.parameter_sites)
        data = sm.model.createData()
        jac = np.reshape(pin.computeJointJacobians(sm.model, data, sm.q0), (6, sm.nv))
        side = []
        for c in tol.components:
            if c.site is None:
                side.append(None)
                continue
            jm = sm.model.joints[sm.model.getJointId("param:" + c.site.name)]
            col = jac[:, jm.idx_v]
            side.append((col[:3], 1.0) if c.site.kind == "prismatic" else (col[3:], -1.0))
        dirs.append(side)
    m = np.array([1.0, -1.0, 1.0])
    out = []
    for c, dl, dr in zip(left.components, *dirs, strict=True):
        sign = 1.0 if dl is None or float(dl[0] @ (dl[1] * m * dr[0])) >= 0.0 else -1.0
        out.append((c.name, sign))
    return tuple(out)


def load_axle_tolerances(
    spec: AxleSpec,
    path: str | Path | None = None,
    *,
    side_correlation: float | None = None,
) -> AxleToleranceSpec:
    """Read the corner tolerance file for both sides of an axle (see the module docstring).

    Args:
        spec: The axle.
        path: The tolerance file (default: the one the axle file names).
        side_correlation: Left/right correlation (default: the axle file's).

    Raises:
        ToleranceFileError: no tolerance file, an invalid one for either corner (the side
            named), an invalid ``[axle_limits]`` or side correlation.
    """
    if path is None:
        path = spec.tolerances
    if path is None:
        raise ToleranceFileError(
            'the axle file names no tolerance file: add tolerances = "FILE" or give '
            "--tolerances FILE",
            path=spec.path,
        )
    where = str(path)
    data = read_tolerance_data(Path(path))
    tols = []
    left_data = _mirrored_data(data, spec.right, spec.vehicle.centreline_y)
    for side, cs, d in (("left", spec.left, left_data), ("right", spec.right, data)):
        try:
            tols.append(parse_tolerances(d, cs, path=where))
        except ToleranceFileError as exc:  # the same line, the side named after the file
            detail = str(exc)[len(exc.path) + 2 :]
            raise ToleranceFileError(f"{side} corner: {detail}", path=exc.path) from None
    rho = spec.side_correlation if side_correlation is None else side_correlation
    if not is_number(rho) or not 0.0 <= rho < 1.0:
        raise ToleranceFileError(
            f"side_correlation = {rho!r} must be a number in [0, 1)", path=where
        )
    mirror = mirror_signs(spec, *tols) if rho else None
    return axle_tolerances(
        tols[0],
        tols[1],
        side_correlation=rho,
        mirror=mirror,
        axle_limits=parse_axle_limits(data, path=where),
        path=where,
    )


def select_axle_variables(
    atol: AxleToleranceSpec,
    *,
    only: tuple[str, ...] | None = None,
    exclude: tuple[str, ...] | None = None,
) -> AxleToleranceSpec:
    """``atol`` restricted to the variables ``only`` (or without ``exclude``): names are
    ``left.<var>``, ``right.<var>`` or a bare ``<var>`` (both sides); the others stay at
    nominal.

    Raises:
        ToleranceFileError: an unknown name (the nearest suggested), or no variable left
            (on either side: a side needs at least one variable).
    """
    names = atol.names
    bare = atol.right.names

    def expand(flag: str, given) -> set[str]:
        out = set()
        for n in given or ():
            if n in bare:
                out |= {f"left.{n}", f"right.{n}"}
            elif n in names:
                out.add(n)
            else:
                raise ToleranceFileError(
                    f"{flag}: no variable '{n}'{nearest(n, names + bare)} (valid: "
                    f"left.<name>, right.<name>, or <name> for both sides, of: "
                    f"{', '.join(bare)})",
                    path=atol.path,
                )
        return out

    keep = expand("--only", only) if only else set(names)
    keep -= expand("--exclude", exclude)
    if keep == set(names):
        return atol
    sides = []
    for side, tol in (("left", atol.left), ("right", atol.right)):
        mine = [v.name for v in tol.variables if f"{side}.{v.name}" in keep]
        if not mine:
            raise ToleranceFileError(
                f"--only/--exclude leaves no variable on the {side} side (keep at least one "
                "per side)",
                path=atol.path,
            )
        sides.append(tol.select(mine))
    return axle_tolerances(
        sides[0],
        sides[1],
        side_correlation=atol.side_correlation,
        mirror=atol.mirror,
        axle_limits=atol.axle_limits,
        path=atol.path,
    )
