"""Double wishbone (short-long arm): lower and upper A-arms on two bushings each, upright on
the lower ball joint BL and closed to the upper arm by ball joint BU, tie rod T-H on a locked
rack, coil-over S0 (body) - S1 on the lower arm (default) or the upper arm.

Kinematic mode: each arm turns about its bush axis (a revolute at the front bush, the rear
bush adds nothing).
"""

from __future__ import annotations

import numpy as np

from macpherson.description.hardpoints import HardpointTable
from macpherson.description.templates import base, xml

__all__ = ["TEMPLATE", "build"]

POINTS = (
    base.Point("LF", "chassis", "lower arm, front bush (revolute axis LF-LR in kinematic mode)"),
    base.Point("LR", "chassis", "lower arm, rear bush"),
    base.Point("UF", "chassis", "upper arm, front bush (revolute axis UF-UR in kinematic mode)"),
    base.Point("UR", "chassis", "upper arm, rear bush"),
    base.Point("T", "chassis", "tie rod inner joint (rack end)"),
    base.Point("BL", "upright", "lower ball joint (upright on the lower arm)"),
    base.Point("BU", "upright", "upper ball joint (upright on the upper arm)"),
    base.Point("H", "upright", "tie rod outer ball joint"),
    *base.section_points(
        "upright",
        "arm",
        upper="coil-over top mount S0",
        lower="coil-over lower eye S1 (on the arm named by spring.on)",
    ),
)


def _a_arm(
    which: str,
    front: np.ndarray,
    rear: np.ndarray,
    ball: np.ndarray,
    radii: tuple[float, float],
    rgba: str,
    extra: str = "",
) -> str:
    """The ``which`` (lower/upper) A-arm link, its origin at the front bush, on a floating
    joint to the chassis (held by its two bushings); ``radii``: of the bars to the ball joint
    and between the bushes [m]."""
    f, r = ("LF", "LR") if which == "lower" else ("UF", "UR")
    return (
        f"  <!-- {which.capitalize()} A-arm: hangs from the chassis on bushings {f} and {r}. -->\n"
        f'  <link name="{which}_arm">\n'
        + xml.INERTIAL
        + xml.bar(front, ball, front, radii[0], rgba)
        + xml.bar(rear, ball, front, radii[0], rgba)
        + xml.bar(front, rear, front, radii[1], rgba)
        + extra
        + "  </link>\n"
        + base.floating_joint(f"{which}_arm_mount", "chassis", f"{which}_arm", front)
    )


def build(table: HardpointTable) -> str:
    """URDF text of a double wishbone from ``table`` (project frame, SI)."""
    LF, LR, UF, UR, BL, BU, T, H = (
        table.point(k) for k in ("LF", "LR", "UF", "UR", "BL", "BU", "T", "H")
    )
    E, S0, S1 = table.wheel.centre, table.spring.upper, table.spring.lower
    on = table.spring.on or "lower_arm"
    origin_on = LF if on == "lower_arm" else UF
    grey, blue, cyan, red, dark = (xml.COLOURS[k] for k in ("grey", "blue", "cyan", "red", "dark"))
    out = [
        base.header(
            table,
            "Double wishbone suspension",
            "How to write such a file: docs/writing-a-suspension-urdf.md.",
        )
    ]
    w = out.append
    w(f'<robot name="{table.name or "double_wishbone"}" xmlns:sus="urn:rbdo-suspension:urdf:1">\n')
    w('  <link name="chassis">\n')
    for pt, r in ((LF, 0.012), (LR, 0.012), (UF, 0.011), (UR, 0.011), (S0, 0.02)):
        w(xml.sphere(r, dark, pt))
    w("  </link>\n\n")
    w(_a_arm("lower", LF, LR, BL, (0.013, 0.010), blue))
    w(_a_arm("upper", UF, UR, BU, (0.011, 0.009), cyan, xml.sphere(0.014, red, BU - UF)))
    w("  <!-- Upright (knuckle with the hub and the wheel): ball joint BL on the lower arm. -->\n")
    w('  <link name="upright">\n' + xml.INERTIAL)
    w(
        xml.bar(BL, BU, BL, 0.022, grey)
        + xml.bar(BL, H, BL, 0.011, grey)
        + xml.bar(BL, E, BL, 0.016, grey)
    )
    w(xml.sphere(0.016, red, np.zeros(3)))
    w("  </link>\n")
    w(base.floating_joint("BL", "lower_arm", "upright", BL - LF, spherical=True))
    w(base.wheel_link(table, "upright", BL))
    w(
        base.rack_and_tie_rod(
            table,
            "upright",
            xml.sphere(0.012, dark, np.zeros(3)),
            lambda t, h: xml.bar(t, h, t, 0.009, red),
        )
    )
    w("  <!-- ===== Extension elements (docs/writing-a-suspension-urdf.md) ===== -->\n")
    w("  <!-- Frames: a named placement on a link (link-local xyz/rpy). Bushing frames have z")
    w(" along\n       the bushing axis: front -> rear bush of each arm. -->\n")
    rpy = {k: base.bushing_rpy(table, k, LR - LF) for k in ("LF", "LR")}
    rpy |= {k: base.bushing_rpy(table, k, UR - UF) for k in ("UF", "UR")}
    w(
        base.frames_block(
            base.bushing_frames(
                table,
                rpy,
                {
                    "LF": ("lower_arm", LF, "LF_arm"),
                    "LR": ("lower_arm", LF, "LR_arm"),
                    "UF": ("upper_arm", UF, "UF_arm"),
                    "UR": ("upper_arm", UF, "UR_arm"),
                },
            )
        )
    )
    w("\n")
    w("  <!-- Bushings. Kinematic mode: each arm turns about its bush axis (revolute at the\n")
    w("       front bush, about frame z); the rear bush adds nothing (type none). -->\n")
    for name in ("LF", "LR", "UF", "UR"):
        front = name.endswith("F")
        w(
            base.bushing_block(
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
    w(base.ball_block("BU", "upright", "upper_arm", BU - BL, BU - UF))
    w(base.ball_block("H", "upright", "tie_rod", H - BL, H - T))
    w("\n  <!-- No sus:kinematic_lock needed: the universal joint T already removes the tie")
    w(" rod's\n       spin about its own axis, and nothing else can move idly. -->\n\n")
    w("  <!-- The steering input: held at its value in every mode; steering events set it. -->\n")
    w('  <sus:rack joint="rack"/>\n\n')
    arm = on.replace("_", " ")
    w(f"  <!-- Coil-over: top mount S0 on the body (seat A), lower eye S1 on the {arm} (seat")
    w(" B).\n")
    free = base.spring_free_length(table)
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
    w(base.coil_spring_element(table, S0, on, S1 - origin_on))
    w(base.bump_stop_blocks(table, {"lower_arm": LF, "upper_arm": UF}, "lower_arm"))
    w(base.wheel_element(table))
    w("  <!-- Steer (kingpin) axis: lower ball joint BL to upper ball joint BU, both on the")
    w(" upright. -->\n")
    w(base.steer_axis_element("upright", np.zeros(3), "upright", BU - BL))
    w(
        base.hardpoints_footer(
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
    return "".join(out)


TEMPLATE = base.Template(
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
