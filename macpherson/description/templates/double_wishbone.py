"""Double wishbone (short-long arm): lower and upper A-arms on two bushings each, upright on
the lower ball joint BL and closed to the upper arm by ball joint BU, tie rod T-H on a locked
rack, coil-over S0 (body) - S1 on the lower arm (default) or the upper arm.

Kinematic mode: each arm turns about its bush axis (a revolute at the front bush, the rear
bush adds nothing).
"""

from __future__ import annotations

import numpy as np

from macpherson.description.hardpoints import HardpointTable
from macpherson.description.templates.base import (
    Point,
    Template,
    ball_block,
    bump_stop_blocks,
    bushing_block,
    bushing_rpy,
    frames_block,
    hardpoint_lines,
    header,
    rack_and_tie_rod,
    spring_free_length,
    wheel_element,
)
from macpherson.description.templates.xml import (
    COLOURS,
    INERTIAL,
    TINY,
    bar,
    cylinder,
    fmt,
    num,
    sphere,
)

__all__ = ["TEMPLATE", "build"]

POINTS = (
    Point("LF", "chassis", "lower arm, front bush (revolute axis LF-LR in kinematic mode)"),
    Point("LR", "chassis", "lower arm, rear bush"),
    Point("UF", "chassis", "upper arm, front bush (revolute axis UF-UR in kinematic mode)"),
    Point("UR", "chassis", "upper arm, rear bush"),
    Point("T", "chassis", "tie rod inner joint (rack end)"),
    Point("BL", "upright", "lower ball joint (upright on the lower arm)"),
    Point("BU", "upright", "upper ball joint (upright on the upper arm)"),
    Point("H", "upright", "tie rod outer ball joint"),
    Point("wheel.centre", "upright", "wheel centre E"),
    Point("spring.upper", "chassis", "coil-over top mount S0"),
    Point("spring.lower", "arm", "coil-over lower eye S1 (on the arm named by spring.on)"),
)


def build(table: HardpointTable) -> str:
    """URDF text of a double wishbone from ``table`` (project frame, SI)."""
    LF, LR, UF, UR, BL, BU, T, H = (
        table.point(k) for k in ("LF", "LR", "UF", "UR", "BL", "BU", "T", "H")
    )
    E, S0, S1 = table.wheel.centre, table.spring.upper, table.spring.lower
    on = table.spring.on or "lower_arm"
    origin_on = LF if on == "lower_arm" else UF
    grey, blue, cyan, red, dark = (COLOURS[k] for k in ("grey", "blue", "cyan", "red", "dark"))
    side = "right" if table.side > 0 else "left"
    out: list[str] = []
    w = out.append
    w(
        header(
            table,
            f"Double wishbone suspension, {side} wheel.",
            "How to write such a file: docs/writing-a-suspension-urdf.md.",
        )
    )
    w(f'<robot name="{table.name or "double_wishbone"}" xmlns:sus="urn:rbdo-suspension:urdf:1">\n')
    w('  <link name="chassis">\n')
    for pt, r in ((LF, 0.012), (LR, 0.012), (UF, 0.011), (UR, 0.011), (S0, 0.02)):
        w(sphere(r, dark, pt))
    w("  </link>\n\n")
    w("  <!-- Lower A-arm: hangs from the chassis on bushings LF and LR. -->\n")
    w('  <link name="lower_arm">\n' + INERTIAL)
    w(bar(LF, BL, LF, 0.013, blue) + bar(LR, BL, LF, 0.013, blue) + bar(LF, LR, LF, 0.010, blue))
    w("  </link>\n")
    w('  <joint name="lower_arm_mount" type="floating">\n')
    w(
        f'    <parent link="chassis"/><child link="lower_arm"/><origin xyz="{fmt(LF)}" '
        'rpy="0 0 0"/>\n'
    )
    w("  </joint>\n\n")
    w("  <!-- Upper A-arm: hangs from the chassis on bushings UF and UR. -->\n")
    w('  <link name="upper_arm">\n' + INERTIAL)
    w(bar(UF, BU, UF, 0.011, cyan) + bar(UR, BU, UF, 0.011, cyan) + bar(UF, UR, UF, 0.009, cyan))
    w(sphere(0.014, red, BU - UF))
    w("  </link>\n")
    w('  <joint name="upper_arm_mount" type="floating">\n')
    w(
        f'    <parent link="chassis"/><child link="upper_arm"/><origin xyz="{fmt(UF)}" '
        'rpy="0 0 0"/>\n'
    )
    w("  </joint>\n\n")
    w("  <!-- Upright (knuckle with the hub and the wheel): ball joint BL on the lower arm. -->\n")
    w('  <link name="upright">\n' + INERTIAL)
    w(bar(BL, BU, BL, 0.022, grey) + bar(BL, H, BL, 0.011, grey) + bar(BL, E, BL, 0.016, grey))
    w(sphere(0.016, red, np.zeros(3)))
    w("  </link>\n")
    w('  <joint name="BL" type="floating">\n')
    w(
        f'    <parent link="lower_arm"/><child link="upright"/><origin xyz="{fmt(BL - LF)}" '
        'rpy="0 0 0"/>\n'
    )
    w('    <sus:joint_type value="spherical"/>\n')
    w("  </joint>\n\n")
    w("  <!-- Wheel: fixed to the upright at the wheel centre E; spin axis along the link's")
    w(" y. -->\n")
    w('  <link name="wheel">\n' + TINY)
    w(cylinder(table.wheel.tyre_radius, table.wheel.width, COLOURS["tyre"], rpy=(np.pi / 2, 0, 0)))
    w("  </link>\n")
    w('  <joint name="wheel_mount" type="fixed">\n')
    w(
        f'    <parent link="upright"/><child link="wheel"/><origin xyz="{fmt(E - BL)}" '
        'rpy="0 0 0"/>\n'
    )
    w("  </joint>\n\n")
    w(
        rack_and_tie_rod(
            table,
            "upright",
            sphere(0.012, dark, np.zeros(3)),
            lambda t, h: bar(t, h, t, 0.009, red),
        )
    )
    w("  <!-- ===== Extension elements (docs/writing-a-suspension-urdf.md) ===== -->\n")
    w("  <!-- Frames: a named placement on a link (link-local xyz/rpy). Bushing frames have z")
    w(" along\n       the bushing axis: front -> rear bush of each arm. -->\n")
    rpy = {k: bushing_rpy(table, k, LR - LF) for k in ("LF", "LR")}
    rpy |= {k: bushing_rpy(table, k, UR - UF) for k in ("UF", "UR")}
    w(
        frames_block(
            [
                ("LF_chassis", "chassis", LF, rpy["LF"]),
                ("LF_arm", "lower_arm", LF - LF, rpy["LF"]),
                ("LR_chassis", "chassis", LR, rpy["LR"]),
                ("LR_arm", "lower_arm", LR - LF, rpy["LR"]),
                ("UF_chassis", "chassis", UF, rpy["UF"]),
                ("UF_arm", "upper_arm", UF - UF, rpy["UF"]),
                ("UR_chassis", "chassis", UR, rpy["UR"]),
                ("UR_arm", "upper_arm", UR - UF, rpy["UR"]),
            ]
        )
    )
    w("\n")
    w("  <!-- Bushings. Kinematic mode: each arm turns about its bush axis (revolute at the\n")
    w("       front bush, about frame z); the rear bush adds nothing (type none). -->\n")
    for name in ("LF", "LR", "UF", "UR"):
        front = name.endswith("F")
        w(
            bushing_block(
                table,
                name,
                f"{name}_chassis",
                f"{name}_arm",
                "revolute" if front else "none",
                ' axis="0 0 1"' if front else "",
            )
        )
    w("\n  <!-- Loop closures: upper ball joint BU (housing in the upper arm) and tie-rod outer\n")
    w("       ball joint H (housing in the tie-rod end). -->\n")
    w(ball_block("BU", "upright", "upper_arm", BU - BL, BU - UF))
    w(ball_block("H", "upright", "tie_rod", H - BL, H - T))
    w("\n  <!-- No sus:kinematic_lock needed: the universal joint T already removes the tie")
    w(" rod's\n       spin about its own axis, and nothing else can move idly. -->\n\n")
    w("  <!-- The steering input: held at its value in every mode; steering events set it. -->\n")
    w('  <sus:rack joint="rack"/>\n\n')
    arm = on.replace("_", " ")
    w(f"  <!-- Coil-over: top mount S0 on the body (seat A), lower eye S1 on the {arm} (seat")
    w(" B).\n")
    free = spring_free_length(table)
    if table.spring.preload is not None:
        w(
            f"       free_length gives {table.spring.preload:g} N of preload at the design seat "
            "distance. -->\n"
        )
    else:
        dist = float(np.linalg.norm(S0 - S1))
        w(
            f"       free_length: {table.spring.rate * (free - dist):.6g} N of preload at the "
            "design seat distance. -->\n"
        )
    w(
        f'  <sus:coil_spring name="spring" stiffness="{num(table.spring.rate)}" '
        f'free_length="{num(free)}">\n'
    )
    w(f'    <sus:seat_A link="chassis" xyz="{fmt(S0)}"/>\n')
    w(f'    <sus:seat_B link="{on}" xyz="{fmt(S1 - origin_on)}"/>\n')
    w("  </sus:coil_spring>\n\n")
    w(bump_stop_blocks(table, {"lower_arm": LF, "upper_arm": UF}, "lower_arm"))
    w("  <!-- Wheel: centre = origin of link wheel, spin axis in that link, tyre radius. -->\n")
    w(wheel_element(table))
    w("  <!-- Steer (kingpin) axis: lower ball joint BL to upper ball joint BU, both on the")
    w(" upright. -->\n")
    w("  <sus:steer_axis>\n")
    w('    <sus:lower link="upright" xyz="0 0 0"/>\n')
    w(f'    <sus:upper link="upright" xyz="{fmt(BU - BL)}"/>\n')
    w("  </sus:steer_axis>\n\n")
    w("  <!-- Hardpoints (for reports and the viewer). -->\n")
    w(
        hardpoint_lines(
            [
                ("LF", "chassis", LF),
                ("LR", "chassis", LR),
                ("UF", "chassis", UF),
                ("UR", "chassis", UR),
                ("T", "rack", np.zeros(3)),
                ("S0", "chassis", S0),
                ("S1", on, S1 - origin_on),
                ("BL", "upright", np.zeros(3)),
                ("BU", "upright", BU - BL),
                ("H", "upright", H - BL),
                ("E", "upright", E - BL),
            ]
        )
    )
    w("</robot>\n")
    return "".join(out)


TEMPLATE = Template(
    name="double_wishbone",
    summary="double wishbone (two A-arms on two bushes each, coil-over on the lower or upper "
    "arm, tie rod on a rack)",
    points=POINTS,
    bushings=("LF", "LR", "UF", "UR"),
    spring_on=("lower_arm", "upper_arm"),
    kingpin=("BL", "BU"),
    steering=True,
    build=build,
)
