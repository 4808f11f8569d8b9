"""Chrono::Vehicle JSON suspension templates -> hardpoint table -> URDF.

Chrono's suspension files (``data/vehicle/**/suspension/*.json`` in projectchrono/chrono)
give the hardpoints of the **left** corner in the suspension's reference frame: x forward,
y left, z up, metres (ISO 8855 axes); Chrono mirrors them (y -> -y) for the right corner.
Which point is which joint follows Chrono's C++ templates
(``src/chrono_vehicle/wheeled_vehicle/suspension/Ch<Template>.cpp``):

* ``MacPhersonStrut``: the control arm turns about the line through its two chassis points
  (revolute) and carries the upright on a spherical joint at ``Location Upright``; the strut
  is a cylindrical joint along the spring line at the spring's upright point, with a
  universal joint to the chassis at the spring's chassis point; the tie rod is a distance
  constraint between its two points; the spindle (wheel centre) is the spindle's ``COM``.
  -> template ``macpherson``: A/G = arm front/back, B = arm upright point, C = S0 = spring
  chassis point, D = S1 = spring upright point, T/H = tie rod chassis/upright points.
* ``DoubleWishbone``: both arms turn about their chassis lines and carry the upright on
  spherical joints; tie rod as above; the spring acts between the chassis and the lower arm
  (``Location Arm``). -> template ``double_wishbone`` (LF/LR, UF/UR, BL, BU, T, H, S0, S1 on
  the lower arm).
* ``MultiLink``: an upper A-arm (revolute about its chassis line, spherical on the upright),
  a lateral link and a trailing link (each a universal joint on the chassis, with the axes
  given in the file, and a spherical joint on the upright), the tie rod as above, the spring
  from the chassis to the trailing link (``Location Link``). -> template ``multilink``: the
  A-arm as the two rods U1, U2 (front, back) meeting at its ball joint (the same motion of
  the upright), L1 = lateral link (carrying the upright), L2 = trailing link with the spring,
  T/H = tie rod; no rack (Chrono's file does not say whether the corner steers: the tie rod's
  inner point is on the body).
* ``SemiTrailingArm``: the arm turns about the line through its two chassis points
  (``Location Chassis Outer``/``Inner``) and carries the spindle (``Location Spindle``); the
  spring acts from the chassis to the arm. -> template ``semi_trailing_arm`` (PO, PI, A).

Chrono's ideal joints become stiff bushings (:data:`IDEAL_BUSHING`), so the compliant mode is
close to the kinematic one; an arm's ``Bushing Data`` (Chrono's bushing-type revolute joint)
becomes the rates of the arm's two chassis bushings (:data:`ARM_BUSHINGS`). What a
quasi-static kinematic model has no use for (masses, inertias, radii, the damper, the axle
inertia, bushing damping) is listed in the import's notes, never dropped silently; anything
else unknown is refused.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from macpherson.description.hardpoints import (
    Bushing,
    HardpointTable,
    Rack,
    SpringTable,
    WheelTable,
    to_project,
)
from macpherson.exceptions import FormatError

__all__ = ["ARM_BUSHINGS", "ChronoImport", "IDEAL_BUSHING", "TEMPLATE_OF", "load_chrono"]

#: Chrono template -> this project's template.
TEMPLATE_OF = {
    "MacPhersonStrut": "macpherson",
    "DoubleWishbone": "double_wishbone",
    "MultiLink": "multilink",
    "SemiTrailingArm": "semi_trailing_arm",
}

_DEG = math.pi / 180.0
#: Rates standing for Chrono's ideal joints: stiff translation (1e5 N/mm), nearly free
#: rotation (10 N mm/deg), as (force [N/m], torque [N m/rad]).
IDEAL_BUSHING = ((1e8, 1e8, 1e8), (10e-3 / _DEG, 10e-3 / _DEG, 10e-3 / _DEG))

# Keys with no role in a quasi-static kinematic model: reported as notes.
_UNUSED = {
    "Mass",
    "COM",
    "Inertia",
    "Moments of Inertia",
    "Products of Inertia",
    "Radius",
    "Width",
    "Bushing Data",
    "Location CM",
}


# Top-level keys with no role here (inertia bookkeeping).
_UNUSED_TOP = {"Vehicle-Frame Inertia"}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class ChronoImport:
    """A Chrono suspension file turned into a hardpoint table.

    Attributes:
        table: The hardpoint table (project frame, SI, the requested side).
        template: This project's template for it.
        chrono_template: Chrono's template name.
        notes: What was not used, or assumed, one line each.
    """

    table: HardpointTable
    template: str
    chrono_template: str
    notes: tuple[str, ...]


class _Json:
    def __init__(self, path: str, data: dict):
        self.path, self.data = path, data
        self.used: set[tuple[str, ...]] = set()
        self.notes: list[str] = []

    def fail(self, key: str, msg: str) -> FormatError:
        return FormatError(msg, path=self.path, element=key)

    def section(self, name: str) -> dict:
        s = self.data.get(name)
        if not isinstance(s, dict):
            raise self.fail(f'"{name}"', f'missing section "{name}" (Chrono template file)')
        return s

    def number(self, sec: str, key: str, *, default=None) -> float:
        s = self.section(sec) if sec else self.data
        v = s.get(key, default)
        name = f'"{sec}"."{key}"' if sec else f'"{key}"'
        if v is None:
            raise self.fail(name, f'missing "{key}"')
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(name, f"{v!r} is not a finite number")
        self.used.add((sec, key))
        return float(v)

    def point(self, sec: str, key: str, *, direction: bool = False) -> np.ndarray:
        v = self.section(sec).get(key)
        name = f'"{sec}"."{key}"'
        if v is None:
            raise self.fail(name, f'missing (the point "{key}" of section "{sec}")')
        ok = isinstance(v, list) and len(v) == 3
        if not ok or not all(isinstance(x, int | float) and math.isfinite(x) for x in v):
            raise self.fail(name, f"{v!r} must be [x, y, z] in metres")
        if not direction and max(abs(x) for x in v) > 10.0:
            raise self.fail(name, f"{v!r}: beyond 10 m, it looks like mm (Chrono files are in m)")
        self.used.add((sec, key))
        return to_project(v, "iso8855")  # Chrono: x forward, y left, z up -> project axes

    def unused_report(self) -> None:
        skipped = []
        for sec, val in self.data.items():
            if sec in ("Name", "Type", "Template"):
                continue
            if sec in _UNUSED_TOP:
                skipped.append(sec)
                continue
            if isinstance(val, dict):
                for k in val:
                    if (sec, k) in self.used:
                        continue
                    if k in _UNUSED or sec in ("Shock", "Axle", "Strut"):
                        skipped.append(f"{sec}.{k}")
                    else:
                        raise self.fail(
                            f'"{sec}"."{k}"',
                            "not understood by the importer (refused, not ignored)",
                        )
            elif ("", sec) not in self.used:
                raise self.fail(f'"{sec}"', "not understood by the importer (refused, not ignored)")
        if skipped:
            self.notes.append("not used by the quasi-static kinematic model: " + ", ".join(skipped))


def _spring(js: _Json, lower_key: str) -> SpringTable:
    s = js.section("Spring")
    upper, lower = js.point("Spring", "Location Chassis"), js.point("Spring", lower_key)
    free = js.number("Spring", "Free Length")
    preload = js.number("Spring", "Preload", default=0.0) if "Preload" in s else 0.0
    # Chrono's spring force, compression positive: preload - f(length - free), f(x) = k x
    # for "Spring Coefficient"; here: rate * (free_length - length).
    if "Spring Coefficient" in s:
        rate = js.number("Spring", "Spring Coefficient")
        free_length = free + preload / rate if rate > 0 else free
    elif "Curve Data" in s:
        curve = np.asarray(s["Curve Data"], float)
        if curve.ndim != 2 or curve.shape[1] != 2 or len(curve) < 2:
            raise js.fail('"Spring"."Curve Data"', "must be [[deformation, force], ...]")
        js.used.add(("Spring", "Curve Data"))
        # the linear spring tangent to the curve at the design length (same force and rate)
        length = float(np.linalg.norm(upper - lower))
        d, h = length - free, 1e-4
        f0, fp, fm = (float(np.interp(d + e, curve[:, 0], curve[:, 1])) for e in (0, h, -h))
        rate = (fp - fm) / (2 * h)
        free_length = length + (preload - f0) / rate if rate > 0 else free
        js.notes.append(
            f"nonlinear spring curve replaced by its tangent at the design length: "
            f"{rate * 1e-3:.6g} N/mm, {preload - f0:.6g} N at design"
        )
    else:
        raise js.fail('"Spring"', 'needs "Spring Coefficient" or "Curve Data"')
    for k in ("Minimum Length", "Maximum Length"):
        if k in s:
            js.used.add(("Spring", k))
            js.notes.append(f"Spring.{k} (a bump/rebound stop) is not modelled")
    if not rate > 0:
        raise js.fail('"Spring"', f"rate {rate!r} N/m must be positive")
    return SpringTable(rate=rate, upper=upper, lower=lower, free_length=free_length)


#: Which pair of this project's bushings stands for the chassis joint of each Chrono arm.
ARM_BUSHINGS = {
    "MacPhersonStrut": {"Control Arm": ("A", "G")},
    "DoubleWishbone": {"Lower Control Arm": ("LF", "LR"), "Upper Control Arm": ("UF", "UR")},
    "SemiTrailingArm": {"Trailing Arm": ("PO", "PI")},
}


def _bushing_value(js: _Json, sec: str, data: dict, key: str, *, dof: bool = False) -> float:
    where = f'"{sec}"."Bushing Data".' + ('"DOF".' if dof else "") + f'"{key}"'
    v = data.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise js.fail(where, f"{v!r} is not a finite number (Chrono bushing data)")
    if not (v >= 0.0 if dof else v > 0.0):
        raise js.fail(where, f"{v!r} must be {'>= 0' if dof else '> 0'} (N/m or N m/rad)")
    return float(v)


def _arm_bushings(js: _Json, sec: str, front: np.ndarray, back: np.ndarray) -> Bushing | None:
    """Rates of each of the two bushings (at the arm's front and back chassis points, z along
    the arm axis) that stand for Chrono's one revolute bushing at their midpoint
    (``ChVehicleJoint`` REVOLUTE with ``ChVehicleBushingData``: ``Stiffness Linear`` in every
    direction, ``Stiffness Rotational`` about the axes across the arm axis, the ``DOF``
    rotational stiffness about it), or None when the section has no ``Bushing Data``.

    The pair matches Chrono's translational stiffness exactly (half each) and its torsional
    one (half each, at least the ideal joint's 10 N mm/deg); across the axis the pair's own
    lever arm gives ``K_lin d^2 / 4`` (d: the points' distance), so each bushing takes
    ``(K_rot - K_lin d^2/4)/2`` when that is positive, else the ideal joint's rate, and the
    notes say how much stiffer than Chrono's the pair is there."""
    data = js.section(sec).get("Bushing Data")
    if data is None:
        return None
    if not isinstance(data, dict) or not isinstance(data.get("DOF", {}), dict):
        raise js.fail(f'"{sec}"."Bushing Data"', "must be an object (Chrono bushing data)")
    k_lin = _bushing_value(js, sec, data, "Stiffness Linear")
    k_rot = _bushing_value(js, sec, data, "Stiffness Rotational")
    dof = data.get("DOF", {})
    k_dof = _bushing_value(js, sec, dof, "Stiffness Rotational", dof=True) if dof else 0.0
    known = {"Stiffness Linear", "Damping Linear", "Stiffness Rotational", "Damping Rotational"}
    for key in set(data) - known - {"DOF"}:
        raise js.fail(f'"{sec}"."Bushing Data"."{key}"', "not understood by the importer")
    for key in set(dof) - known:
        raise js.fail(f'"{sec}"."Bushing Data"."DOF"."{key}"', "not understood by the importer")
    js.used.add((sec, "Bushing Data"))
    tiny = IDEAL_BUSHING[1][0]
    lever = k_lin * float(np.sum((front - back) ** 2)) / 4.0
    conical = max((k_rot - lever) / 2.0, tiny)
    torsional = max(k_dof / 2.0, tiny)
    pair = 2.0 * conical + lever
    js.notes.append(
        f"{sec}: Chrono bushing data as two bushings of {k_lin / 2e3:.6g} N/mm (each, all "
        f"directions) and {torsional * 1e3 * _DEG:.6g} N mm/deg torsional; across the arm "
        f"axis the pair gives {pair * 1e3 * _DEG:.6g} N mm/deg against Chrono's "
        f"{k_rot * 1e3 * _DEG:.6g} (its lever arm); damping not used (quasi-static)"
    )
    return Bushing((k_lin / 2.0,) * 3, (conical, conical, torsional))


def load_chrono(
    path: str | Path, *, side: str = "right", tyre_radius: float | None = None
) -> ChronoImport:
    """Read a Chrono::Vehicle suspension JSON file as a hardpoint table.

    Args:
        path: The JSON file.
        side: ``"right"`` (default: Chrono's left corner mirrored) or ``"left"``.
        tyre_radius: Loaded tyre radius [m]; Chrono's suspension files carry none, so the
            default 0.3 m is assumed and said in the notes.

    Raises:
        FormatError: unreadable file, not a suspension template, an unsupported template,
            a missing or malformed point, or a key the importer does not understand.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FormatError(f"cannot read file ({exc.strerror})", path=str(p)) from None
    except json.JSONDecodeError as exc:
        raise FormatError(f"not valid JSON ({exc})", path=str(p)) from None
    if side not in ("right", "left"):
        raise FormatError(f"side = {side!r} must be 'right' or 'left'", path=str(p), element="side")
    if not isinstance(data, dict) or data.get("Type") != "Suspension":
        raise FormatError('not a Chrono suspension file ("Type": "Suspension")', path=str(p))
    kind = data.get("Template")
    if kind not in TEMPLATE_OF:
        raise FormatError(
            f'"Template" = {kind!r} is not supported (supported: {", ".join(TEMPLATE_OF)})',
            path=str(p),
            element='"Template"',
        )
    js = _Json(str(p), data)
    camber = js.number("", "Camber Angle (deg)", default=0.0) * _DEG
    toe = js.number("", "Toe Angle (deg)", default=0.0) * _DEG
    centre = js.point("Spindle", "COM")
    # Chrono's left spindle: Rz(-toe) Rx(-camber) about its y axis (outboard = +y, ISO)
    spin_iso = np.array(
        [math.cos(camber) * math.sin(toe), math.cos(camber) * math.cos(toe), -math.sin(camber)]
    )
    universals: dict = {}
    if kind == "MacPhersonStrut":
        arm, tie = "Control Arm", "Tierod"
        pts = {
            "A": js.point(arm, "Location Chassis Front"),
            "G": js.point(arm, "Location Chassis Back"),
            "B": js.point(arm, "Location Upright"),
            "C": js.point("Spring", "Location Chassis"),
            "D": js.point("Spring", "Location Upright"),
            "T": js.point(tie, "Location Chassis"),
            "H": js.point(tie, "Location Upright"),
        }
        spring = _spring(js, "Location Upright")
        bushings = ("A", "G", "C")
        js.notes.append(
            "strut axis along the spring points, as Chrono's ChMacPhersonStrut (the Shock "
            "section's points are not used)"
        )
    elif kind == "DoubleWishbone":
        up, lo, tie = "Upper Control Arm", "Lower Control Arm", "Tierod"
        pts = {
            "LF": js.point(lo, "Location Chassis Front"),
            "LR": js.point(lo, "Location Chassis Back"),
            "UF": js.point(up, "Location Chassis Front"),
            "UR": js.point(up, "Location Chassis Back"),
            "BL": js.point(lo, "Location Upright"),
            "BU": js.point(up, "Location Upright"),
            "T": js.point(tie, "Location Chassis"),
            "H": js.point(tie, "Location Upright"),
        }
        spring = _spring(js, "Location Arm")
        spring = SpringTable(**{**spring.__dict__, "on": "lower_arm"})
        bushings = ("LF", "LR", "UF", "UR")
    elif kind == "SemiTrailingArm":
        ta = "Trailing Arm"
        pts = {
            "PO": js.point(ta, "Location Chassis Outer"),
            "PI": js.point(ta, "Location Chassis Inner"),
            "A": js.point(ta, "Location Spindle"),
        }
        spring = _spring(js, "Location Arm")
        bushings = ("PO", "PI")
    else:
        ua, lat, tl = "Upper Arm", "Lateral", "Trailing Link"
        pts = {
            "L1C": js.point(lat, "Location Chassis"),
            "L1U": js.point(lat, "Location Upright"),
            "L2C": js.point(tl, "Location Chassis"),
            "L2U": js.point(tl, "Location Upright"),
            "U1C": js.point(ua, "Location Chassis Front"),
            "U1U": js.point(ua, "Location Upright"),
            "U2C": js.point(ua, "Location Chassis Back"),
            "U2U": js.point(ua, "Location Upright"),
            "T": js.point("Tierod", "Location Chassis"),
            "H": js.point("Tierod", "Location Upright"),
        }
        spring = _spring(js, "Location Link")
        spring = SpringTable(**{**spring.__dict__, "on": "L2"})
        bushings = ()
        for rod, sec in (("L1", lat), ("L2", tl)):
            if "Universal Joint Axis Chassis" in js.section(sec):
                universals[rod] = (
                    _unit(js.point(sec, "Universal Joint Axis Chassis", direction=True)),
                    _unit(js.point(sec, "Universal Joint Axis Link", direction=True)),
                )
        js.notes.append(
            "upper A-arm as two rods meeting at its ball joint; no rack: the tie rod's inner "
            "point is on the body (a rear corner)"
        )
    rates = {k: Bushing(*IDEAL_BUSHING) for k in bushings}
    for sec, (front, back) in ARM_BUSHINGS.get(kind, {}).items():
        pair = _arm_bushings(js, sec, pts[front], pts[back])
        if pair is not None:
            rates[front] = rates[back] = pair
    js.unused_report()
    if tyre_radius is None:
        tyre_radius = 0.3
        js.notes.append(
            "tyre radius 300 mm assumed (Chrono suspension files carry none; set --tyre-radius)"
        )
    ideal = [k for k in bushings if rates[k] == Bushing(*IDEAL_BUSHING)]
    if ideal:
        js.notes.append(
            f"ideal joints as stiff bushings ({', '.join(ideal)}): 1e5 N/mm, 10 N mm/deg "
            "(compliant mode ~ kinematic)"
        )
    rel = str(p)
    table = HardpointTable(
        path=rel,
        points=MappingProxyType(pts),
        wheel=WheelTable(
            centre=centre,
            tyre_radius=float(tyre_radius),
            spin_axis=to_project(spin_iso, "iso8855"),
        ),
        spring=spring,
        bushings=MappingProxyType(rates),
        rack=None
        if kind in ("MultiLink", "SemiTrailingArm")
        else Rack(axis=np.array([0.0, -1.0, 0.0])),  # mirrored: +y for the right corner
        universals=MappingProxyType(universals),
        side=-1,  # Chrono's files describe the left corner
        template=TEMPLATE_OF[kind],
        name=str(data.get("Name", kind)).replace(" ", "_"),
        title=f"{data.get('Name', kind)} (Chrono::Vehicle {kind}), left wheel.",  # the file's
        generated_by=f"macpherson import-chrono from {p.name}",
        source_frame="iso8855",
        unit="m",
    )
    if side == "right":
        table = table.mirrored()
    return ChronoImport(table, TEMPLATE_OF[kind], kind, tuple(js.notes))
