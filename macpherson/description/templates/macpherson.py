"""MacPherson strut (the paper's offset strut): lower arm on bushings A and G, knuckle on
ball joint B, strut as a cylindrical joint D on the knuckle with the top mount C (a bushing)
on the body, tie rod T-H on a locked rack, coil spring S0 (body) - S1 (strut tube).

Kinematic mode: A is a revolute about the A-G axis, G adds nothing, C is a spherical joint;
the damper rod's idle spin about its own axis is locked.
"""

from __future__ import annotations

import numpy as np

from macpherson.description.hardpoints import HardpointTable
from macpherson.description.templates import base, xml

__all__ = ["TEMPLATE", "build"]

POINTS = (
    base.Point("A", "chassis", "lower arm, front bush (revolute axis A-G in kinematic mode)"),
    base.Point("G", "chassis", "lower arm, rear bush"),
    base.Point("C", "chassis", "strut top mount (bushing; spherical in kinematic mode)"),
    base.Point("T", "chassis", "tie rod inner joint (rack end)"),
    base.Point("B", "knuckle", "lower ball joint (knuckle on the lower arm)"),
    base.Point("D", "knuckle", "strut cylindrical joint on the knuckle (strut axis D->C)"),
    base.Point("H", "knuckle", "tie rod outer ball joint"),
    *base.section_points("knuckle", "knuckle", lower="spring lower seat S1 (on the strut tube)"),
)


def build(table: HardpointTable) -> str:
    """URDF text of a MacPherson strut from ``table`` (project frame, SI)."""
    A, B, G, C, D, T, H = (table.point(k) for k in ("A", "B", "G", "C", "D", "T", "H"))
    E, S0, S1 = table.wheel.centre, table.spring.upper, table.spring.lower
    grey, blue, red, green, dark = (
        xml.COLOURS[k] for k in ("grey", "blue", "red", "green", "dark")
    )
    strut = xml.unit(C - D)  # strut axis, pointing up (D -> C)
    out = [
        base.header(
            table,
            "MacPherson strut suspension",
            "Extension elements (namespace sus) are described in docs/urdf-format.md.",
        )
    ]
    w = out.append
    w(f'<robot name="{table.name or "macpherson_strut"}" xmlns:sus="urn:rbdo-suspension:urdf:1">\n')
    w('  <link name="chassis">\n')
    w(xml.sphere(0.012, dark, A) + xml.sphere(0.012, dark, G) + xml.sphere(0.015, dark, C))
    w(xml.sphere(0.012, dark, T))
    w("  </link>\n\n")
    w("  <!-- Lower control arm: hangs from the chassis on bushings A and G. -->\n")
    w('  <link name="lower_arm">\n' + xml.INERTIAL)
    w(xml.bar(A, B, A, 0.012, blue) + xml.bar(G, B, A, 0.012, blue) + xml.bar(A, G, A, 0.010, blue))
    w("  </link>\n")
    w(base.floating_joint("lower_arm_mount", "chassis", "lower_arm", A))
    w("  <!-- Knuckle (with the strut tube and the wheel): ball joint B on the lower arm. -->\n")
    w('  <link name="knuckle">\n' + xml.INERTIAL)
    w(xml.bar(B, D, B, 0.030, grey) + xml.bar(B, H, B, 0.010, grey) + xml.bar(B, E, B, 0.012, grey))
    w(xml.sphere(0.015, red, np.zeros(3)))
    w("  </link>\n")
    w(base.floating_joint("B", "lower_arm", "knuckle", B - A, spherical=True))
    w(base.wheel_link(table, "knuckle", B))
    w("  <!-- Strut: cylindrical joint D between the strut tube (knuckle) and the damper rod\n")
    w("       (strut_upper), as a slide along the strut axis D->C and a spin about it. -->\n")
    w('  <link name="strut_slider">\n' + xml.TINY + "  </link>\n")
    w('  <joint name="D_slide" type="prismatic">\n')
    w(
        f'    <parent link="knuckle"/><child link="strut_slider"/><origin xyz="{xml.fmt(D - B)}" '
        'rpy="0 0 0"/>\n'
    )
    w(
        f'    <axis xyz="{xml.fmt(strut)}"/><limit lower="-0.2" upper="0.2" effort="{xml.BIG:g}" '
        'velocity="1"/>\n'
    )
    w("  </joint>\n")
    w('  <link name="strut_upper">\n' + xml.INERTIAL)
    w(xml.bar(D, C, D, 0.011, green) + xml.sphere(0.03, green, C - D))
    w("  </link>\n")
    w('  <joint name="D_spin" type="continuous">\n')
    w(
        '    <parent link="strut_slider"/><child link="strut_upper"/><origin xyz="0 0 0" '
        'rpy="0 0 0"/>\n'
    )
    w(f'    <axis xyz="{xml.fmt(strut)}"/>\n')
    w("  </joint>\n\n")
    w(base.rack_and_tie_rod(table, "knuckle", "", lambda t, h: xml.bar(t, h, t, 0.009, red)))
    w("  <!-- ===== Extension elements (docs/urdf-format.md) ===== -->\n")
    w("  <!-- Frames: a named placement on a link (link-local xyz/rpy). Bushing frames have z")
    w(" along\n       the bushing axis: A-G for the lower-arm bushes, the strut axis for the top")
    w(" mount. -->\n")
    rpy = {
        k: base.bushing_rpy(table, k, ax) for k, ax in (("A", G - A), ("G", G - A), ("C", strut))
    }
    w(
        base.frames_block(
            base.bushing_frames(
                table,
                rpy,
                {
                    "A": ("lower_arm", A, "A_arm"),
                    "G": ("lower_arm", A, "G_arm"),
                    "C": ("strut_upper", D, "C_strut"),
                },
            )
        )
    )
    w("\n")
    w(base.bushing_block(table, "A", "A_chassis", "A_arm", "revolute", ' axis="0 0 1"'))
    w(base.bushing_block(table, "G", "G_chassis", "G_arm", "none"))
    w(base.bushing_block(table, "C", "C_chassis", "C_strut", "spherical"))
    w("\n  <!-- Loop closure: tie-rod outer ball joint H. -->\n")
    w(base.ball_block("H", "knuckle", "tie_rod", H - B, H - T))
    w("\n")
    w("  <!-- Kinematic mode: a spherical top mount over a cylindrical joint leaves the damper")
    w(" rod\n       free to spin about its own axis without moving anything; lock that idle")
    w(" motion. -->\n")
    w('  <sus:kinematic_lock joint="D_spin"/>\n\n')
    w("  <!-- The steering input: held at its value in every mode; steering events set it. -->\n")
    w('  <sus:rack joint="rack"/>\n\n')
    w("  <!-- Coil spring: upper seat S0 on the body (dual-path top mount: the spring does not\n")
    w("       load bushing C), lower seat S1 on the strut tube (knuckle). -->\n")
    w(base.coil_spring_element(table, S0, "knuckle", S1 - B))
    w(base.bump_stop_blocks(table, {"knuckle": B}, "knuckle"))
    w(base.wheel_element(table))
    w("  <!-- Steer (kingpin) axis: lower ball joint B to the top-mount centre C. -->\n")
    w(base.steer_axis_element("knuckle", np.zeros(3), "strut_upper", C - D))
    w(
        base.hardpoints_footer(
            [
                ("A", "chassis", A),
                ("G", "chassis", G),
                ("C", "chassis", C),
                ("T", "rack", np.zeros(3)),
                ("S0", "chassis", S0),
                ("B", "knuckle", np.zeros(3)),
                ("D", "knuckle", D - B),
                ("H", "knuckle", H - B),
                ("E", "knuckle", E - B),
                ("S1", "knuckle", S1 - B),
            ]
        )
    )
    return "".join(out)


TEMPLATE = base.Template(
    name="macpherson",
    summary="MacPherson strut (offset strut, lower A-arm on two bushes, tie rod on a rack)",
    points=POINTS,
    bushings=("A", "G", "C"),
    spring_on=("knuckle",),
    kingpin=("B", "C"),
    steering=True,
    build=build,
)
