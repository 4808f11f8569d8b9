"""Semi-trailing (or trailing) arm: one arm carrying the wheel, on two bushings PO (outer)
and PI (inner) on the body; the wheel's motion is a rotation about the pivot axis PO-PI
(a pure trailing arm when the axis is parallel to y). One degree of freedom, no steering;
coil spring S0 (body) - S1 (arm).

Kinematic mode: a revolute about PO-PI at PO, PI adds nothing. No ``sus:steer_axis`` and no
rack: the file has no steer-axis characteristics (caster, KPI, scrub, trail are absent).
"""

from __future__ import annotations

import numpy as np

from macpherson.description.hardpoints import HardpointTable
from macpherson.description.templates.base import (
    Point,
    Template,
    bushing_block,
    bushing_rpy,
    frames_block,
    hardpoint_lines,
    header,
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
    Point("PO", "chassis", "arm pivot, outer bush (revolute axis PO-PI in kinematic mode)"),
    Point("PI", "chassis", "arm pivot, inner bush"),
    Point("A", "arm", "spindle mount on the arm (visual, reports)"),
    Point("wheel.centre", "arm", "wheel centre E"),
    Point("spring.upper", "chassis", "spring upper seat S0"),
    Point("spring.lower", "arm", "spring lower seat S1"),
)


def build(table: HardpointTable) -> str:
    """URDF text of a semi-trailing arm from ``table`` (project frame, SI)."""
    PO, PI, A = (table.point(k) for k in ("PO", "PI", "A"))
    E, S0, S1 = table.wheel.centre, table.spring.upper, table.spring.lower
    side = "right" if table.side > 0 else "left"
    out: list[str] = []
    w = out.append
    w(
        header(
            table,
            f"Semi-trailing arm suspension, {side} wheel.",
            "Extension elements (namespace sus) are described in docs/urdf-format.md.",
        )
    )
    w(
        f'<robot name="{table.name or "semi_trailing_arm"}" '
        'xmlns:sus="urn:rbdo-suspension:urdf:1">\n'
    )
    w('  <link name="chassis">\n')
    w(sphere(0.014, COLOURS["dark"], PO) + sphere(0.014, COLOURS["dark"], PI))
    w(sphere(0.02, COLOURS["dark"], S0))
    w("  </link>\n\n")
    w(
        "  <!-- Arm (with the hub and the wheel): hangs from the chassis on bushings PO and"
        " PI. -->\n"
    )
    w('  <link name="arm">\n' + INERTIAL)
    w(bar(PO, A, PO, 0.018, COLOURS["blue"]) + bar(PI, A, PO, 0.018, COLOURS["blue"]))
    w(bar(A, E, PO, 0.016, COLOURS["grey"]))
    w("  </link>\n")
    w('  <joint name="arm_mount" type="floating">\n')
    w(f'    <parent link="chassis"/><child link="arm"/><origin xyz="{fmt(PO)}" rpy="0 0 0"/>\n')
    w("  </joint>\n\n")
    w("  <!-- Wheel: fixed to the arm at the wheel centre E; spin axis along the link's y. -->\n")
    w('  <link name="wheel">\n' + TINY)
    w(cylinder(table.wheel.tyre_radius, table.wheel.width, COLOURS["tyre"], rpy=(np.pi / 2, 0, 0)))
    w("  </link>\n")
    w('  <joint name="wheel_mount" type="fixed">\n')
    w(f'    <parent link="arm"/><child link="wheel"/><origin xyz="{fmt(E - PO)}" rpy="0 0 0"/>\n')
    w("  </joint>\n\n")
    w("  <!-- ===== Extension elements (docs/urdf-format.md) ===== -->\n")
    w("  <!-- Bushing frames: z along the pivot axis PO -> PI. -->\n")
    rpy = {k: bushing_rpy(table, k, PI - PO) for k in ("PO", "PI")}
    w(
        frames_block(
            [
                ("PO_chassis", "chassis", PO, rpy["PO"]),
                ("PO_arm", "arm", PO - PO, rpy["PO"]),
                ("PI_chassis", "chassis", PI, rpy["PI"]),
                ("PI_arm", "arm", PI - PO, rpy["PI"]),
            ]
        )
    )
    w("\n  <!-- Kinematic mode: the arm turns about the pivot axis (revolute at PO). -->\n")
    w(bushing_block(table, "PO", "PO_chassis", "PO_arm", "revolute", ' axis="0 0 1"'))
    w(bushing_block(table, "PI", "PI_chassis", "PI_arm", "none"))
    w("\n  <!-- Coil spring: upper seat S0 on the body, lower seat S1 on the arm. -->\n")
    w(
        f'  <sus:coil_spring name="spring" stiffness="{num(table.spring.rate)}" '
        f'free_length="{num(spring_free_length(table))}">\n'
    )
    w(f'    <sus:seat_A link="chassis" xyz="{fmt(S0)}"/>\n')
    w(f'    <sus:seat_B link="arm" xyz="{fmt(S1 - PO)}"/>\n')
    w("  </sus:coil_spring>\n\n")
    w("  <!-- Wheel: centre = origin of link wheel, spin axis in that link, tyre radius. -->\n")
    w(wheel_element(table))
    w("  <!-- No sus:steer_axis and no rack: a trailing arm does not steer. -->\n\n")
    w("  <!-- Hardpoints (for reports and the viewer). -->\n")
    w(
        hardpoint_lines(
            [
                ("PO", "chassis", PO),
                ("PI", "chassis", PI),
                ("S0", "chassis", S0),
                ("A", "arm", A - PO),
                ("E", "arm", E - PO),
                ("S1", "arm", S1 - PO),
            ]
        )
    )
    w("</robot>\n")
    return "".join(out)


TEMPLATE = Template(
    name="semi_trailing_arm",
    summary="semi-trailing / trailing arm (one arm on two bushes, one DOF, no steering)",
    points=POINTS,
    bushings=("PO", "PI"),
    spring_on=("arm",),
    kingpin=None,
    steering=False,
    build=build,
)
