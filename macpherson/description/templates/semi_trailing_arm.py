"""Semi-trailing (or trailing) arm: one arm carrying the wheel, on two bushings PO (outer)
and PI (inner) on the body; the wheel's motion is a rotation about the pivot axis PO-PI
(a pure trailing arm when the axis is parallel to y). One degree of freedom, no steering;
coil spring S0 (body) - S1 (arm).

Kinematic mode: a revolute about PO-PI at PO, PI adds nothing. No ``sus:steer_axis`` and no
rack: the file has no steer-axis characteristics (caster, KPI, scrub, trail are absent).
"""

from __future__ import annotations

from macpherson.description.hardpoints import HardpointTable
from macpherson.description.templates import base, xml

__all__ = ["TEMPLATE", "build"]

POINTS = (
    base.Point("PO", "chassis", "arm pivot, outer bush (revolute axis PO-PI in kinematic mode)"),
    base.Point("PI", "chassis", "arm pivot, inner bush"),
    base.Point("A", "arm", "spindle mount on the arm (visual, reports)"),
    *base.section_points("arm", "arm"),
)


def build(table: HardpointTable) -> str:
    """URDF text of a semi-trailing arm from ``table`` (project frame, SI)."""
    PO, PI, A = (table.point(k) for k in ("PO", "PI", "A"))
    E, S0, S1 = table.wheel.centre, table.spring.upper, table.spring.lower
    out = [
        base.header(
            table,
            "Semi-trailing arm suspension",
            "Extension elements (namespace sus) are described in docs/urdf-format.md.",
        )
    ]
    w = out.append
    w(
        f'<robot name="{table.name or "semi_trailing_arm"}" '
        'xmlns:sus="urn:rbdo-suspension:urdf:1">\n'
    )
    w('  <link name="chassis">\n')
    w(xml.sphere(0.014, xml.COLOURS["dark"], PO) + xml.sphere(0.014, xml.COLOURS["dark"], PI))
    w(xml.sphere(0.02, xml.COLOURS["dark"], S0))
    w("  </link>\n\n")
    w(
        "  <!-- Arm (with the hub and the wheel): hangs from the chassis on bushings PO and"
        " PI. -->\n"
    )
    w('  <link name="arm">\n' + xml.INERTIAL)
    w(
        xml.bar(PO, A, PO, 0.018, xml.COLOURS["blue"])
        + xml.bar(PI, A, PO, 0.018, xml.COLOURS["blue"])
    )
    w(xml.bar(A, E, PO, 0.016, xml.COLOURS["grey"]))
    w("  </link>\n")
    w(base.floating_joint("arm_mount", "chassis", "arm", PO))
    w(base.wheel_link(table, "arm", PO))
    w("  <!-- ===== Extension elements (docs/urdf-format.md) ===== -->\n")
    w("  <!-- Bushing frames: z along the pivot axis PO -> PI. -->\n")
    rpy = {k: base.bushing_rpy(table, k, PI - PO) for k in ("PO", "PI")}
    w(
        base.frames_block(
            base.bushing_frames(
                table, rpy, {"PO": ("arm", PO, "PO_arm"), "PI": ("arm", PO, "PI_arm")}
            )
        )
    )
    w("\n  <!-- Kinematic mode: the arm turns about the pivot axis (revolute at PO). -->\n")
    w(base.bushing_block(table, "PO", "PO_chassis", "PO_arm", "revolute", ' axis="0 0 1"'))
    w(base.bushing_block(table, "PI", "PI_chassis", "PI_arm", "none"))
    w("\n  <!-- Coil spring: upper seat S0 on the body, lower seat S1 on the arm. -->\n")
    w(base.coil_spring_element(table, S0, "arm", S1 - PO))
    w(base.bump_stop_blocks(table, {"arm": PO}, "arm"))
    w(base.wheel_element(table))
    w("  <!-- No sus:steer_axis and no rack: a trailing arm does not steer. -->\n\n")
    w(
        base.hardpoints_footer(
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
    return "".join(out)


TEMPLATE = base.Template(
    name="semi_trailing_arm",
    summary="semi-trailing / trailing arm (one arm on two bushes, one DOF, no steering)",
    points=POINTS,
    bushings=("PO", "PI"),
    spring_on=("arm",),
    kingpin=None,
    steering=False,
    build=build,
)
