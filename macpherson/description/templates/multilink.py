"""Five-link (multi-link) suspension: the upright held by five rods with a universal joint on
the body (the rod cannot spin about itself) and a ball joint on the upright. Two lower rods
L1, L2, two upper rods U1, U2, and the toe / tie rod T-H (on a locked rack when the table has
a ``[rack]``, else fixed to the body: a rear axle's toe link). One degree of freedom per
corner (plus the rack). The upright hangs from rod L1 on its ball joint; the other four rods
close loops. The spring (or coil-over) acts from the body to the upright.

The joints are ideal (no bushings): compliant mode differs from kinematic mode only by the
spring. The design steer axis is the virtual kingpin: from the point where the lower rods'
lines come closest to the point where the upper rods' lines do, fixed in the upright at
design (over travel and steer the instantaneous axis differs: issue 14, item 5).
"""

from __future__ import annotations

import numpy as np

from macpherson.description.hardpoints import HardpointTable
from macpherson.description.templates import base, xml
from macpherson.exceptions import FormatError

__all__ = ["TEMPLATE", "build", "virtual_point"]

RODS = ("L1", "L2", "U1", "U2")

POINTS = (
    *(base.Point(f"{r}C", "chassis", f"rod {r}, body end (universal joint)") for r in RODS),
    base.Point("T", "chassis", "toe / tie rod, body end (universal joint; on the rack if [rack])"),
    base.Point("L1U", "upright", "rod L1, upright end: the upright's ball joint"),
    *(base.Point(f"{r}U", "upright", f"rod {r}, upright end (ball joint)") for r in RODS[1:]),
    base.Point("H", "upright", "toe / tie rod, upright end (ball joint)"),
    *base.section_points(
        "upright",
        "upright",
        lower="spring lower seat S1 (on the upright or the rod named by spring.on)",
    ),
)


def virtual_point(p1, q1, p2, q2, *, path: str, what: str) -> np.ndarray:
    """Midpoint of the shortest segment between the lines p1-q1 and p2-q2 [m].

    Raises:
        FormatError: the lines are parallel (no virtual kingpin point).
    """
    d1, d2, w = q1 - p1, q2 - p2, p1 - p2
    a, b, c = d1 @ d1, d1 @ d2, d2 @ d2
    den = a * c - b * b
    if den < 1e-12 * a * c:
        raise FormatError(
            f"rods {what} are parallel: they define no virtual kingpin point",
            path=path,
            element="hardpoints",
        )
    t = (b * (d2 @ w) - c * (d1 @ w)) / den
    s = (a * (d2 @ w) - b * (d1 @ w)) / den
    return 0.5 * ((p1 + t * d1) + (p2 + s * d2))


def _rod(table: HardpointTable, name: str, parent: str, c, u, origin) -> str:
    """Universal joint at body point ``c`` (placed relative to the parent link's ``origin``)
    and the rod link (origin at ``c``) reaching to ``u``; the joint's axes are the table's
    ``[universal.NAME]`` or, by default, perpendicular to the rod (vertical-ish first)."""
    if name in table.universals:
        u1, u2 = table.universals[name]
        d = (u - c) / np.linalg.norm(u - c)
        n = np.cross(u1, u2)
        if abs(d @ n) < 0.05 * np.linalg.norm(n):
            raise FormatError(
                f"the rod {name} lies (nearly) in the plane of its universal joint's axes: "
                "it could spin about them without moving the upright",
                path=table.path,
                element=f"universal.{name}",
            )
    else:
        u1, u2 = xml.universal_axes(c, u)
    return (
        f'  <link name="{name}_cross">\n' + xml.TINY + "  </link>\n"
        f'  <joint name="{name}_1" type="revolute">\n'
        f'    <parent link="{parent}"/><child link="{name}_cross"/>'
        f'<origin xyz="{xml.fmt(c - origin)}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{xml.fmt(u1)}"/><limit lower="-1.5" upper="1.5" effort="{xml.BIG:g}" '
        'velocity="1"/>\n'
        "  </joint>\n"
        f'  <link name="{name}">\n'
        + xml.INERTIAL
        + xml.bar(c, u, c, 0.010, xml.COLOURS["blue"])
        + "  </link>\n"
        f'  <joint name="{name}_2" type="revolute">\n'
        f'    <parent link="{name}_cross"/><child link="{name}"/><origin xyz="0 0 0" '
        'rpy="0 0 0"/>\n'
        f'    <axis xyz="{xml.fmt(u2)}"/><limit lower="-1.5" upper="1.5" effort="{xml.BIG:g}" '
        'velocity="1"/>\n'
        "  </joint>\n"
    )


def build(table: HardpointTable) -> str:
    """URDF text of a five-link suspension from ``table`` (project frame, SI)."""
    P = {k: table.point(k) for k in table.points}
    E, S0, S1 = table.wheel.centre, table.spring.upper, table.spring.lower
    T, H, B = P["T"], P["H"], P["L1U"]  # B: the upright's origin
    lower = virtual_point(P["L1C"], P["L1U"], P["L2C"], P["L2U"], path=table.path, what="L1, L2")
    upper = virtual_point(P["U1C"], P["U1U"], P["U2C"], P["U2U"], path=table.path, what="U1, U2")
    out = [
        base.header(
            table,
            "Five-link suspension",
            "Extension elements (namespace sus) are described in docs/urdf-format.md.",
        )
    ]
    w = out.append
    w(f'<robot name="{table.name or "five_link"}" xmlns:sus="urn:rbdo-suspension:urdf:1">\n')
    w('  <link name="chassis">\n')
    for r in RODS:
        w(xml.sphere(0.012, xml.COLOURS["dark"], P[f"{r}C"]))
    w("  </link>\n\n")
    w("  <!-- Rods: a universal joint on the body (no spin about the rod), a ball joint on the\n")
    w("       upright. The upright hangs from rod L1 on its ball joint L1U. -->\n")
    for r in RODS:
        w(_rod(table, r, "chassis", P[f"{r}C"], P[f"{r}U"], np.zeros(3)))
    w("\n  <!-- Upright (with the hub and the wheel): ball joint L1U on rod L1. -->\n")
    w('  <link name="upright">\n' + xml.INERTIAL)
    for k in ("L2U", "U1U", "U2U", "H"):
        w(xml.bar(B, P[k], B, 0.016, xml.COLOURS["grey"]))
    w(
        xml.bar(B, E, B, 0.016, xml.COLOURS["grey"])
        + xml.sphere(0.016, xml.COLOURS["red"], np.zeros(3))
    )
    w("  </link>\n")
    w(base.floating_joint("L1U", "L1", "upright", B - P["L1C"], spherical=True))
    w(base.wheel_link(table, "upright", B))
    rack = table.rack
    if rack is not None:
        w("  <!-- Steering rack: a slide of the tie-rod inner point T, locked (declared by\n")
        w("       sus:rack) unless a steering event drives it. -->\n")
        w('  <link name="rack">\n' + xml.TINY + "  </link>\n")
        w('  <joint name="rack" type="prismatic">\n')
        w(
            f'    <parent link="chassis"/><child link="rack"/><origin xyz="{xml.fmt(T)}" '
            'rpy="0 0 0"/>\n'
        )
        w(
            f'    <axis xyz="{xml.fmt(rack.axis)}"/><limit lower="{-rack.travel:g}" '
            f'upper="{rack.travel:g}" effort="{xml.BIG:g}" velocity="1"/>\n'
        )
        w("  </joint>\n")
        w(_rod(table, "T", "rack", T, H, T))
    else:
        w("  <!-- Toe link: universal joint T on the body, ball joint H on the upright. -->\n")
        w(_rod(table, "T", "chassis", T, H, np.zeros(3)))
    w("\n  <!-- ===== Extension elements (docs/urdf-format.md) ===== -->\n")
    w("  <!-- Loop closures: the upright ends of rods L2, U1, U2 and of the toe rod. -->\n")
    for r in ("L2", "U1", "U2"):
        w(base.ball_block(f"{r}U", "upright", r, P[f"{r}U"] - B, P[f"{r}U"] - P[f"{r}C"]))
    w(base.ball_block("H", "upright", "T", H - B, H - T))
    if rack is not None:
        w("\n  <!-- The steering input: held at its value in every mode. -->\n")
        w('  <sus:rack joint="rack"/>\n')
    w(
        "\n  <!-- Coil spring: upper seat S0 on the body, lower seat S1 on the upright or a"
        " rod. -->\n"
    )
    on = table.spring.on or "upright"
    seat_origin = B if on == "upright" else P[f"{on}C"]
    w(base.coil_spring_element(table, S0, on, S1 - seat_origin))
    w(base.bump_stop_blocks(table, {"upright": B, **{r: P[f"{r}C"] for r in RODS}}, "upright"))
    w(base.wheel_element(table))
    w("  <!-- Steer axis: the design virtual kingpin, from the lower rods' closest-approach")
    w(" point\n       to the upper rods', fixed in the upright. -->\n")
    w(base.steer_axis_element("upright", lower - B, "upright", upper - B))
    hp = [(f"{r}C", "chassis", P[f"{r}C"]) for r in RODS]
    hp += [("T", "rack" if rack is not None else "chassis", np.zeros(3) if rack is not None else T)]
    hp += [("S0", "chassis", S0)]
    hp += [(k, "upright", P[k] - B) for k in ("L1U", "L2U", "U1U", "U2U", "H")]
    hp += [("E", "upright", E - B), ("S1", on, S1 - seat_origin)]
    w(base.hardpoints_footer(hp))
    return "".join(out)


TEMPLATE = base.Template(
    name="multilink",
    summary="five-link (four rods and a toe / tie rod, ideal joints; [rack] optional)",
    points=POINTS,
    bushings=(),
    spring_on=("upright", *RODS),
    kingpin=None,
    steering=None,
    build=build,
    universals=(*RODS, "T"),
)
