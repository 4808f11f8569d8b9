"""Write ``urdf/double_wishbone.urdf`` from a hardpoint table in vehicle coordinates.

A front double wishbone (short-long arm) suspension, right wheel, of a mid-size car. The URDF
stores every point in its link's frame (URDF convention); engineers think in vehicle
coordinates. This script keeps the hardpoint table in vehicle coordinates [mm] and converts.
Run it after editing the table: ``python tools/make_double_wishbone_urdf.py``.

Vehicle axes (as the strut's file): x rearward, y outboard (right wheel), z up. Origin: x = 0
one metre ahead of the front axle (the wheel centre is at x = 1000 mm, as the strut's is near
x = 980 mm), y = 0 on the vehicle centre line, z = 0 at the wheel-centre height at design.
Every link frame is parallel to the vehicle axes at design; a link's origin is its joint's
point (the arms' origins are their front bushes, the upright's its lower ball joint, the
tie rod's its inner joint).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# Hardpoints [mm], vehicle coordinates. Not from a published drawing: a plausible mid-size car
# (the class of the 1998-2007 Honda Accord / Mazda 6 front suspensions: high-mounted short
# upper arm, long lower A-arm, coil-over on the lower arm), laid out from these targets:
#   * track 1550 mm: wheel centre E at y = 775 mm; 205/60 R16 tyre, loaded radius 310 mm, so
#     the ground is at z = -310 mm.
#   * lower ball joint BL 160 mm below the wheel centre (below a 280 mm brake disc, inside the
#     16" rim) and 43 mm inboard of the wheel plane; upper ball joint BU 230 mm above the
#     centre, inboard of the tyre's inner shoulder (goose-neck upright). Steer axis BL -> BU:
#     KPI = atan(73 / 390) = 10.6 deg, caster = atan(31 / 390) = 4.5 deg; it meets the ground
#     15 mm inboard of the contact patch (small positive scrub radius) and 17 mm ahead of it
#     (mechanical trail).
#   * lower arm 387 mm long in front view (pivots at y = 345 mm), upper arm 254 mm (pivots at
#     y = 405 mm), 0.66 of it: the short upper arm pulls the top of the wheel inboard in bump
#     (negative camber gain, about -0.7 deg per 50 mm at design, growing with travel). The
#     arms' front-view instant centre is 4.5 m inboard of the wheel centre: roll centre 57 mm
#     above the ground. The lower arm falls 14 mm to its ball joint, the upper arm rises 16 mm
#     to its; both pivot axes are parallel to x in plan view and rise 4 / 8 mm rearward
#     (the side-view instant centre is 30 m ahead, 23 cm below the ground: a few per cent of
#     anti-dive).
#   * tie rod behind the wheel centre (rear steer, like the strut's): the steering arm runs
#     130 mm rearward and 32 mm inboard of the steer axis (Ackermann), the rack (locked) ends
#     near y = 340 mm, 10 mm ahead of the outer joint (the rod is 1.7 deg off the y axis in
#     plan view). The inner joint's y and z were placed by minimizing the largest toe change
#     over -80..+90 mm in kinematic mode (Nelder-Mead on this toolkit's sweep, rounded to the
#     mm): bump steer within +-0.05 deg.
#   * coil-over from the lower arm (lower eye S1, 70 % of the way out to the ball joint) to a
#     top mount S0 on the body, passing through the fork of the upper arm.
P = {
    "LF": (850.0, 345.0, -146.0),  # lower arm, front bush (chassis)
    "LR": (1160.0, 345.0, -142.0),  # lower arm, rear bush (chassis)
    "UF": (880.0, 405.0, 214.0),  # upper arm, front bush (chassis)
    "UR": (1180.0, 405.0, 222.0),  # upper arm, rear bush (chassis)
    "BL": (995.0, 732.0, -160.0),  # lower ball joint (upright on lower arm)
    "BU": (1026.0, 659.0, 230.0),  # upper ball joint (upright on upper arm)
    "T": (1120.0, 341.0, -54.0),  # tie rod inner joint (rack end, chassis)
    "H": (1130.0, 680.0, -60.0),  # tie rod outer ball joint (steering arm)
    "E": (1000.0, 775.0, 0.0),  # wheel centre
    "S0": (1030.0, 560.0, 330.0),  # coil-over top mount (chassis)
    "S1": (1020.0, 615.0, -150.0),  # coil-over lower eye (lower arm)
}
P = {k: np.array(v) / 1000.0 for k, v in P.items()}  # -> m

# Bushing rates: translational [N/mm] (radial, radial, axial), rotational [N mm/deg]
# (conical, conical, torsional), of the order of the paper's Table 1, converted to N/m and
# N m/rad. The lower front bush takes most of the lateral load (stiffest); the lower rear one
# is the softer compliance bush; the upper arm's two are alike.
DEG = np.pi / 180.0
BUSH = {
    "LF": ((2500, 2500, 250), (25000, 25000, 2500)),
    "LR": ((1200, 1200, 120), (12000, 12000, 1200)),
    "UF": ((2000, 2000, 200), (20000, 20000, 2000)),
    "UR": ((2000, 2000, 200), (20000, 20000, 2000)),
}
# Coil-over: the spring acts along the line from the lower eye S1 to the top mount S0 (the
# sus:coil_spring seats); free_length is that distance at which the spring would be unloaded.
# Motion ratio (spring length per wheel travel) about 0.69, so 50 N/mm gives a wheel rate of
# about 24 N/mm (1.3 Hz for 370 kg on the corner); the preload is set for about 4 kN of static
# wheel load at design.
SPRING_RATE = 50.0e3  # N/m
SPRING_PRELOAD = 5800.0  # N, spring force at design (compression)
TYRE_RADIUS = 0.310  # m, 205/60 R16, loaded
TYRE_WIDTH = 0.205  # m


def fmt(v) -> str:
    return " ".join(f"{x:.10g}" if abs(x) > 1e-12 else "0" for x in np.asarray(v, float))


def frame_z_to_rpy(z: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw of a frame whose z axis is ``z`` and whose x axis is as close to the
    vehicle x axis as the constraint allows (bushing frames: z = bushing axis)."""
    z = z / np.linalg.norm(z)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    pitch = np.arcsin(-R[2, 0])
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def spring_free_length(p: dict) -> float:
    """Free length [m] giving SPRING_PRELOAD at the design seat distance (rounded to 0.1 mm)."""
    return round(float(np.linalg.norm(p["S0"] - p["S1"])) + SPRING_PRELOAD / SPRING_RATE, 4)


def build(p: dict | None = None) -> str:
    """The URDF text for hardpoint table ``p`` (default: the table above), in metres."""
    p = P if p is None else p
    LF, LR, UF, UR, BL, BU, T, H, E, S0, S1 = (
        p[k] for k in ("LF", "LR", "UF", "UR", "BL", "BU", "T", "H", "E", "S0", "S1")
    )
    rod = unit(H - T)  # tie-rod axis
    # Universal joint at T: first axis vertical-ish (perpendicular to the rod), second
    # perpendicular to both, so the rod's spin about its own axis is removed.
    u1 = unit(np.array([0.0, 0.0, 1.0]) - rod[2] * rod)
    u2 = unit(np.cross(rod, u1))
    rpy_lower = frame_z_to_rpy(LR - LF)  # lower-arm bush axis, front -> rear
    rpy_upper = frame_z_to_rpy(UR - UF)  # upper-arm bush axis, front -> rear
    kt = {k: np.array(v[0], float) * 1e3 for k, v in BUSH.items()}
    kr = {k: np.array(v[1], float) * 1e-3 / DEG for k, v in BUSH.items()}

    def cyl(radius: float, length: float, rgba: str, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
        return (
            f'    <visual><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>'
            f'<geometry><cylinder radius="{radius:g}" length="{length:.6g}"/></geometry>'
            f'<material name="m"><color rgba="{rgba}"/></material></visual>\n'
        )

    def bar(a: np.ndarray, b: np.ndarray, origin: np.ndarray, radius: float, rgba: str) -> str:
        """A cylinder from vehicle point a to b, in the frame of a link whose origin is
        ``origin`` (all link frames are parallel to the vehicle axes at design)."""
        mid = (a + b) / 2 - origin
        return cyl(radius, float(np.linalg.norm(b - a)), rgba, mid, frame_z_to_rpy(b - a))

    def sphere(radius: float, rgba: str, xyz) -> str:
        return (
            f'    <visual><origin xyz="{fmt(xyz)}"/><geometry><sphere radius="{radius:g}"/>'
            f'</geometry><material name="m"><color rgba="{rgba}"/></material></visual>\n'
        )

    grey, blue, cyan, red, dark = (
        "0.6 0.6 0.6 1",
        "0.2 0.4 0.8 1",
        "0.2 0.6 0.7 1",
        "0.8 0.2 0.2 1",
        "0.15 0.15 0.15 1",
    )
    inertial = '    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>\n'
    tiny = '    <inertial><mass value="0.001"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>\n'
    big = 1e3
    out: list[str] = []
    w = out.append
    w('<?xml version="1.0"?>\n')
    w("<!-- Double wishbone (short-long arm) front suspension, right wheel, of a mid-size car.\n")
    w("     Generated by tools/make_double_wishbone_urdf.py: edit the table there, not here.\n")
    w("     SI units (m, rad, N/m, N m/rad). Vehicle axes: x rearward, y outboard, z up.\n")
    w("     Every link frame is parallel to the vehicle axes at design; a link's origin is its\n")
    w("     joint's point. How to write such a file: docs/writing-a-suspension-urdf.md. -->\n")
    w('<robot name="double_wishbone" xmlns:sus="urn:rbdo-suspension:urdf:1">\n')
    w('  <link name="chassis">\n')
    for pt, r in ((LF, 0.012), (LR, 0.012), (UF, 0.011), (UR, 0.011), (S0, 0.02)):
        w(sphere(r, dark, pt))
    w("  </link>\n\n")
    # Lower arm: on bushings LF and LR (compliant); revolute about LF-LR (kinematic).
    w("  <!-- Lower A-arm: hangs from the chassis on bushings LF and LR. -->\n")
    w('  <link name="lower_arm">\n' + inertial)
    w(bar(LF, BL, LF, 0.013, blue) + bar(LR, BL, LF, 0.013, blue) + bar(LF, LR, LF, 0.010, blue))
    w("  </link>\n")
    w('  <joint name="lower_arm_mount" type="floating">\n')
    w(
        f'    <parent link="chassis"/><child link="lower_arm"/><origin xyz="{fmt(LF)}" rpy="0 0 0"/>\n'
    )
    w("  </joint>\n\n")
    # Upper arm: on bushings UF and UR; closed to the upright by ball joint BU.
    w("  <!-- Upper A-arm: hangs from the chassis on bushings UF and UR. -->\n")
    w('  <link name="upper_arm">\n' + inertial)
    w(bar(UF, BU, UF, 0.011, cyan) + bar(UR, BU, UF, 0.011, cyan) + bar(UF, UR, UF, 0.009, cyan))
    w(sphere(0.014, red, BU - UF))
    w("  </link>\n")
    w('  <joint name="upper_arm_mount" type="floating">\n')
    w(
        f'    <parent link="chassis"/><child link="upper_arm"/><origin xyz="{fmt(UF)}" rpy="0 0 0"/>\n'
    )
    w("  </joint>\n\n")
    # Upright on ball joint BL.
    w("  <!-- Upright (knuckle with the hub and the wheel): ball joint BL on the lower arm. -->\n")
    w('  <link name="upright">\n' + inertial)
    w(bar(BL, BU, BL, 0.022, grey) + bar(BL, H, BL, 0.011, grey) + bar(BL, E, BL, 0.016, grey))
    w(sphere(0.016, red, np.zeros(3)))
    w("  </link>\n")
    w('  <joint name="BL" type="floating">\n')
    w(
        f'    <parent link="lower_arm"/><child link="upright"/><origin xyz="{fmt(BL - LF)}" rpy="0 0 0"/>\n'
    )
    w('    <sus:joint_type value="spherical"/>\n')
    w("  </joint>\n\n")
    # Wheel.
    w(
        "  <!-- Wheel: fixed to the upright at the wheel centre E; spin axis along the link's y. -->\n"
    )
    w('  <link name="wheel">\n' + tiny)
    w(cyl(TYRE_RADIUS, TYRE_WIDTH, "0.1 0.1 0.1 0.6", rpy=(np.pi / 2, 0, 0)))
    w("  </link>\n")
    w('  <joint name="wheel_mount" type="fixed">\n')
    w(
        f'    <parent link="upright"/><child link="wheel"/><origin xyz="{fmt(E - BL)}" rpy="0 0 0"/>\n'
    )
    w("  </joint>\n\n")
    # Steering rack: a slide of T along vehicle y, held by sus:rack unless steering drives it.
    w(
        "  <!-- Steering rack: a slide of the tie-rod inner point T along the rack axis (vehicle y),\n"
    )
    w("       locked (declared by sus:rack) unless a steering event drives it. -->\n")
    w('  <link name="rack">\n' + tiny + sphere(0.012, dark, np.zeros(3)) + "  </link>\n")
    w('  <joint name="rack" type="prismatic">\n')
    w(f'    <parent link="chassis"/><child link="rack"/><origin xyz="{fmt(T)}" rpy="0 0 0"/>\n')
    w(f'    <axis xyz="0 1 0"/><limit lower="-0.08" upper="0.08" effort="{big:g}" velocity="1"/>\n')
    w("  </joint>\n")
    # Tie rod: universal joint at T (two revolutes), ball at H closes the loop.
    w("  <!-- Tie rod: universal joint T on the rack, ball joint H to the upright. -->\n")
    w('  <link name="tie_rod_cross">\n' + tiny + "  </link>\n")
    w('  <joint name="T_1" type="revolute">\n')
    w('    <parent link="rack"/><child link="tie_rod_cross"/><origin xyz="0 0 0" rpy="0 0 0"/>\n')
    w(
        f'    <axis xyz="{fmt(u1)}"/><limit lower="-1.5" upper="1.5" effort="{big:g}" velocity="1"/>\n'
    )
    w("  </joint>\n")
    w('  <link name="tie_rod">\n' + inertial + bar(T, H, T, 0.009, red) + "  </link>\n")
    w('  <joint name="T_2" type="revolute">\n')
    w(
        '    <parent link="tie_rod_cross"/><child link="tie_rod"/><origin xyz="0 0 0" rpy="0 0 0"/>\n'
    )
    w(
        f'    <axis xyz="{fmt(u2)}"/><limit lower="-1.5" upper="1.5" effort="{big:g}" velocity="1"/>\n'
    )
    w("  </joint>\n\n")
    w("  <!-- ===== Extension elements (docs/writing-a-suspension-urdf.md) ===== -->\n")
    w(
        "  <!-- Frames: a named placement on a link (link-local xyz/rpy). Bushing frames have z along\n"
    )
    w("       the bushing axis: front -> rear bush of each arm. -->\n")
    frames = [
        ("LF_chassis", "chassis", LF, rpy_lower),
        ("LF_arm", "lower_arm", LF - LF, rpy_lower),
        ("LR_chassis", "chassis", LR, rpy_lower),
        ("LR_arm", "lower_arm", LR - LF, rpy_lower),
        ("UF_chassis", "chassis", UF, rpy_upper),
        ("UF_arm", "upper_arm", UF - UF, rpy_upper),
        ("UR_chassis", "chassis", UR, rpy_upper),
        ("UR_arm", "upper_arm", UR - UF, rpy_upper),
    ]
    for name, link, xyz, rpy in frames:
        w(f'  <sus:frame name="{name}" link="{link}" xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n')
    w("\n")
    w("  <!-- Bushings. Kinematic mode: each arm turns about its bush axis (revolute at the\n")
    w("       front bush, about frame z); the rear bush adds nothing (type none). -->\n")
    kin = {
        "LF": ("revolute", ' axis="0 0 1"'),
        "LR": ("none", ""),
        "UF": ("revolute", ' axis="0 0 1"'),
        "UR": ("none", ""),
    }
    for name in ("LF", "LR", "UF", "UR"):
        ktype, extra = kin[name]
        w(f'  <sus:linear_bushing name="{name}">\n')
        w(f'    <sus:bushing_frameA name="{name}_chassis"/>\n')
        w(f'    <sus:bushing_frameC name="{name}_arm"/>\n')
        w(f'    <sus:bushing_force_stiffness value="{fmt(kt[name])}"/>\n')
        w(f'    <sus:bushing_torque_stiffness value="{fmt(kr[name])}"/>\n')
        w(f'    <sus:kinematic_joint type="{ktype}"{extra}/>\n')
        w("  </sus:linear_bushing>\n")
    w("\n  <!-- Loop closures: upper ball joint BU (housing in the upper arm) and tie-rod outer\n")
    w("       ball joint H (housing in the tie-rod end). -->\n")
    for name, pa, body_b, pb in (
        ("BU", BU - BL, "upper_arm", BU - UF),
        ("H", H - BL, "tie_rod", H - T),
    ):
        w(f'  <sus:ball_constraint name="{name}">\n')
        w('    <sus:ball_constraint_body_A name="upright"/>\n')
        w(f'    <sus:ball_constraint_body_B name="{body_b}"/>\n')
        w(f'    <sus:ball_constraint_p_AP value="{fmt(pa)}"/>\n')
        w(f'    <sus:ball_constraint_p_BQ value="{fmt(pb)}"/>\n')
        w("  </sus:ball_constraint>\n")
    w(
        "\n  <!-- No sus:kinematic_lock needed: the universal joint T already removes the tie rod's\n"
    )
    w("       spin about its own axis, and nothing else can move idly. -->\n\n")
    w("  <!-- The steering input: held at its value in every mode; steering events set it. -->\n")
    w('  <sus:rack joint="rack"/>\n\n')
    w(
        "  <!-- Coil-over: top mount S0 on the body (seat A), lower eye S1 on the lower arm (seat B).\n"
    )
    w(
        f"       free_length gives {SPRING_PRELOAD:g} N of preload at the design seat distance. -->\n"
    )
    w(
        f'  <sus:coil_spring name="spring" stiffness="{SPRING_RATE:g}" free_length="{spring_free_length(p):.10g}">\n'
    )
    w(f'    <sus:seat_A link="chassis" xyz="{fmt(S0)}"/>\n')
    w(f'    <sus:seat_B link="lower_arm" xyz="{fmt(S1 - LF)}"/>\n')
    w("  </sus:coil_spring>\n\n")
    w("  <!-- Wheel: centre = origin of link wheel, spin axis in that link, tyre radius. -->\n")
    w(
        f'  <sus:wheel link="wheel" spin_axis="0 1 0" tyre_radius="{TYRE_RADIUS:g}" side="right" static_toe="0" static_camber="0"/>\n\n'
    )
    w(
        "  <!-- Steer (kingpin) axis: lower ball joint BL to upper ball joint BU, both on the upright. -->\n"
    )
    w("  <sus:steer_axis>\n")
    w('    <sus:lower link="upright" xyz="0 0 0"/>\n')
    w(f'    <sus:upper link="upright" xyz="{fmt(BU - BL)}"/>\n')
    w("  </sus:steer_axis>\n\n")
    w("  <!-- Hardpoints (for reports and the viewer). -->\n")
    hp = [
        ("LF", "chassis", LF),
        ("LR", "chassis", LR),
        ("UF", "chassis", UF),
        ("UR", "chassis", UR),
        ("T", "rack", np.zeros(3)),
        ("S0", "chassis", S0),
        ("S1", "lower_arm", S1 - LF),
        ("BL", "upright", np.zeros(3)),
        ("BU", "upright", BU - BL),
        ("H", "upright", H - BL),
        ("E", "upright", E - BL),
    ]
    for name, link, xyz in hp:
        w(f'  <sus:hardpoint name="{name}" link="{link}" xyz="{fmt(xyz)}"/>\n')
    w("</robot>\n")
    return "".join(out)


def main() -> None:
    path = Path(__file__).resolve().parents[1] / "urdf" / "double_wishbone.urdf"
    path.write_text(build())
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
