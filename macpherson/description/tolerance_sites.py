"""Design-variable mapping: which model parameters a tolerance file's variable moves.

A variable names a URDF element and a *kind* (paper Table 2; the table of kinds is in
:mod:`macpherson.description.tolerances`). :func:`variable_components` checks the element and
the variable's nominal value against the suspension and returns the variable's independent
random :class:`~macpherson.description.tolerance_model.Component` s: for a kinematic kind each
with the :class:`~macpherson.model.model.ParameterSite` (a prismatic or revolute parameter
joint at a joint, a closure side, or every entity a hardpoint binds) it is modelled by; for a
bushing stiffness the bushing and the stiffness entries it scales.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from macpherson.description.hardpoint_binding import bind_hardpoint
from macpherson.description.keys import nearest
from macpherson.description.parameter_site import ParameterSite
from macpherson.description.spec import SuspensionSpec
from macpherson.description.tolerance_model import BUSHING_AXES, UNITS, Component
from macpherson.exceptions import ModelError

__all__ = ["AXES", "variable_components"]

#: Vehicle or link axis name -> index.
AXES = {"x": 0, "y": 1, "z": 2}


def _tup(v) -> tuple[float, float, float]:
    return tuple(float(x) for x in v)


def _perpendicular(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``u`` to a right-handed orthonormal basis (e1 close to
    the x or y axis)."""
    u = u / np.linalg.norm(u)
    ref = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ u) * u
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def variable_components(
    spec: SuspensionSpec,
    *,
    name: str,
    kind: str,
    element: str,
    unit: str,
    nominal: float,
    component: str | None,
    index: int,
    fail,
) -> list[Component]:
    """The random components of one variable, its element and nominal checked.

    Args:
        spec: The suspension.
        name: The variable's name.
        kind: Its kind (a key of :data:`~macpherson.description.tolerance_model.KINDS`; its
            unit already checked).
        element: The element it acts on (joint, ``closure:A|B``, ``hardpoint:<name>``,
            bushing).
        unit: Its engineering unit.
        nominal: Its nominal value [unit]: must agree with the suspension file (to 0.005 mm
            for lengths, the paper's rounding).
        component: Axis ``x``/``y``/``z`` of a ``position`` variable (else ``None``).
        index: The variable's index in the tolerance specification.
        fail: ``fail(message, variable) -> ToleranceFileError`` naming the file.

    Returns:
        As many components as the kind has (:data:`~macpherson.description.tolerance_model.KINDS`).

    Raises:
        ToleranceFileError: an unknown element or one of the wrong type, a nominal value
            that disagrees with the suspension, a bushing whose axes differ in stiffness.
    """
    joints = {j.name: j for j in spec.joints}
    closures = {c.name: c for c in spec.closures}
    bushings = {b.name: b for b in spec.bushings}
    f = UNITS[unit]
    vi = index
    comps: list[Component] = []

    def closure_side(el: str) -> tuple[str, str, tuple, str]:
        cname, _, side = el.partition(":")
        if cname not in closures or side not in ("A", "B"):
            raise fail(
                f"element = '{el}' is not '<ball_constraint>:A' or ':B' (closures: "
                f"{', '.join(closures) or 'none'})",
                name,
            )
        c = closures[cname]
        return (
            cname,
            side,
            (c.p_ap if side == "A" else c.p_bq),
            (c.body_a if side == "A" else c.body_b),
        )

    def joint_of(el: str, types: tuple[str, ...] | None = None):
        if el not in joints:
            raise fail(f"element = '{el}' is not a joint (joints: {', '.join(joints)})", name)
        j = joints[el]
        if types and j.type not in types:
            raise fail(f"joint '{el}' is {j.type}; kind '{kind}' needs {'/'.join(types)}", name)
        return j

    def check_nominal(model_value: float) -> None:
        # the paper prints lengths to 0.01 mm: accept its rounding, nothing coarser
        slack = 0.005 if unit == "mm" else 0.0
        if abs(model_value - nominal) > 1e-6 * max(1.0, abs(nominal)) + slack:
            raise fail(
                f"nominal = {nominal} {unit} but the suspension file has {model_value:.6g} {unit}",
                name,
            )

    if kind == "length":
        cname, side, p, _ = closure_side(element)
        p = np.asarray(p, float)
        check_nominal(float(np.linalg.norm(p)) / f)
        comps.append(
            Component(
                vi,
                name,
                ParameterSite(
                    name, f"closure:{cname}:{side}", "prismatic", _tup(p / np.linalg.norm(p))
                ),
            )
        )
    elif kind == "position" and element.startswith("hardpoint:"):
        comp = component
        if comp not in AXES:
            raise fail(f"component = {comp!r} must be 'x', 'y' or 'z'", name)
        hname = element[len("hardpoint:") :]
        have = [h.name for h in spec.hardpoints]
        if hname not in have:
            raise fail(
                f"element = '{element}': no sus:hardpoint '{hname}'{nearest(hname, have)} "
                f"(hardpoints: {', '.join(have) or 'none'})",
                name,
            )
        try:
            binding = bind_hardpoint(spec, hname)
        except ModelError as exc:
            raise fail(f"element = '{element}': {exc}", name) from None
        check_nominal(binding.point[AXES[comp]] / f)
        axis = np.zeros(3)
        axis[AXES[comp]] = 1.0
        sites = binding.sites(name, axis)
        comps.append(Component(vi, name, sites[0], extra_sites=sites[1:]))
    elif kind == "position":
        comp = component
        if comp not in AXES:
            raise fail(f"component = {comp!r} must be 'x', 'y' or 'z'", name)
        j = joint_of(element)
        check_nominal(j.xyz[AXES[comp]] / f)
        axis = np.zeros(3)
        axis[AXES[comp]] = 1.0
        comps.append(
            Component(vi, name, ParameterSite(name, f"joint:{element}", "prismatic", _tup(axis)))
        )
    elif kind == "ball_clearance":
        check_nominal(0.0)
        target = (
            f"closure:{closure_side(element)[0]}:{element[-1]}"
            if ":" in element
            else f"joint:{joint_of(element).name}"
        )
        for ax, i in AXES.items():
            e = np.zeros(3)
            e[i] = 1.0
            comps.append(
                Component(
                    vi,
                    f"{name}[{ax}]",
                    ParameterSite(f"{name}[{ax}]", target, "prismatic", _tup(e)),
                )
            )
    elif kind in ("cylindrical_radial_clearance", "cylindrical_conical_clearance"):
        check_nominal(0.0)
        j = joint_of(element, ("prismatic",))
        u = pin.rpy.rpyToMatrix(*j.rpy) @ np.asarray(j.axis)  # in the parent link frame
        e1, e2 = _perpendicular(u)
        ptype = "prismatic" if kind == "cylindrical_radial_clearance" else "revolute"
        for tag, e in (("1", e1), ("2", e2)):
            comps.append(
                Component(
                    vi,
                    f"{name}[{tag}]",
                    ParameterSite(f"{name}[{tag}]", f"joint:{element}", ptype, _tup(e)),
                )
            )
    else:
        if element not in bushings:
            raise fail(
                f"element = '{element}' is not a bushing (bushings: "
                f"{', '.join(bushings) or 'none'})",
                name,
            )
        trans, axes = BUSHING_AXES[kind]
        b = bushings[element]
        k = b.force_stiffness if trans else b.torque_stiffness
        vals = {round(k[a] / f, 6) for a in axes}
        if len(vals) != 1:
            raise fail(
                f"bushing '{element}' has different stiffness on the axes {axes} "
                f"({[k[a] / f for a in axes]} {unit}): one variable cannot scale "
                "them together",
                name,
            )
        check_nominal(k[axes[0]] / f)
        comps.append(Component(vi, name, None, element, trans, axes))
    return comps
