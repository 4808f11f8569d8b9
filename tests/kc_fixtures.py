"""A hand-made double wishbone whose arm pivot axes are parallel to x and whose ball joints
lie in the vertical plane of the wheel centre: its front-view instant centre is exactly the
intersection of the arm lines (tests only)."""

from __future__ import annotations

import numpy as np

import macpherson as mp

P = {  # vehicle coordinates [m]
    "LF": (-0.15, 0.35, 0.00),
    "LR": (0.15, 0.35, 0.00),
    "BL": (0.0, 0.72, -0.02),
    "UF": (-0.12, 0.45, 0.30),
    "UR": (0.12, 0.45, 0.30),
    "BU": (0.0, 0.67, 0.30),
    "E": (0.0, 0.75, 0.12),
    "T": (0.15, 0.35, 0.10),
    "H": (0.14, 0.70, 0.10),
    "S0": (0.0, 0.50, 0.45),
    "S1": (0.0, 0.55, 0.0),
}
P = {k: np.array(v) for k, v in P.items()}
X_AXIS_RPY = "0 1.5707963267948966 0"  # frame z along vehicle x


def _v(a) -> str:
    return " ".join(f"{x:.9g}" for x in a)


def planar_double_wishbone() -> mp.SuspensionSpec:
    p = P
    rod = (p["H"] - p["T"]) / np.linalg.norm(p["H"] - p["T"])
    u1 = np.array([0.0, 0.0, 1.0]) - rod[2] * rod
    u1 /= np.linalg.norm(u1)
    u2 = np.cross(rod, u1)
    bush = []
    for name, arm, pivot, kin in (
        ("LF", "lower_arm", "LF", 'revolute" axis="0 0 1'),
        ("LR", "lower_arm", "LR", "none"),
        ("UF", "upper_arm", "UF", 'revolute" axis="0 0 1'),
        ("UR", "upper_arm", "UR", "none"),
    ):
        origin = p["LF"] if arm == "lower_arm" else p["UF"]
        bush.append(f"""
  <sus:frame name="{name}_c" link="chassis" xyz="{_v(p[pivot])}" rpy="{X_AXIS_RPY}"/>
  <sus:frame name="{name}_a" link="{arm}" xyz="{_v(p[pivot] - origin)}" rpy="{X_AXIS_RPY}"/>
  <sus:linear_bushing name="{name}">
    <sus:bushing_frameA name="{name}_c"/><sus:bushing_frameC name="{name}_a"/>
    <sus:bushing_force_stiffness value="2e6 2e6 2e5"/>
    <sus:bushing_torque_stiffness value="1000 1000 100"/>
    <sus:kinematic_joint type="{kin}"/>
  </sus:linear_bushing>""")
    text = f"""<?xml version="1.0"?>
<robot name="planar_dw" xmlns:sus="urn:rbdo-suspension:urdf:1">
  <link name="chassis"/><link name="lower_arm"/><link name="upper_arm"/><link name="upright"/>
  <link name="wheel"/><link name="tie_rod_cross"/><link name="tie_rod"/>
  <joint name="lower_mount" type="floating"><parent link="chassis"/><child link="lower_arm"/>
    <origin xyz="{_v(p["LF"])}"/></joint>
  <joint name="upper_mount" type="floating"><parent link="chassis"/><child link="upper_arm"/>
    <origin xyz="{_v(p["UF"])}"/></joint>
  <joint name="BL" type="floating"><parent link="lower_arm"/><child link="upright"/>
    <origin xyz="{_v(p["BL"] - p["LF"])}"/><sus:joint_type value="spherical"/></joint>
  <joint name="wheel_mount" type="fixed"><parent link="upright"/><child link="wheel"/>
    <origin xyz="{_v(p["E"] - p["BL"])}"/></joint>
  <joint name="T_1" type="revolute"><parent link="chassis"/><child link="tie_rod_cross"/>
    <origin xyz="{_v(p["T"])}"/><axis xyz="{_v(u1)}"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="T_2" type="revolute"><parent link="tie_rod_cross"/><child link="tie_rod"/>
    <axis xyz="{_v(u2)}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  {"".join(bush)}
  <sus:ball_constraint name="BU">
    <sus:ball_constraint_body_A name="upright"/><sus:ball_constraint_body_B name="upper_arm"/>
    <sus:ball_constraint_p_AP value="{_v(p["BU"] - p["BL"])}"/>
    <sus:ball_constraint_p_BQ value="{_v(p["BU"] - p["UF"])}"/>
  </sus:ball_constraint>
  <sus:ball_constraint name="H">
    <sus:ball_constraint_body_A name="upright"/><sus:ball_constraint_body_B name="tie_rod"/>
    <sus:ball_constraint_p_AP value="{_v(p["H"] - p["BL"])}"/>
    <sus:ball_constraint_p_BQ value="{_v(p["H"] - p["T"])}"/>
  </sus:ball_constraint>
  <sus:coil_spring name="spring" stiffness="30000" free_length="0.55">
    <sus:seat_A link="chassis" xyz="{_v(p["S0"])}"/>
    <sus:seat_B link="lower_arm" xyz="{_v(p["S1"] - p["LF"])}"/>
  </sus:coil_spring>
  <sus:wheel link="wheel" spin_axis="0 1 0" tyre_radius="0.3"/>
  <sus:steer_axis><sus:lower link="upright" xyz="0 0 0"/>
    <sus:upper link="upright" xyz="{_v(p["BU"] - p["BL"])}"/></sus:steer_axis>
</robot>
"""
    return mp.parse_spec(text, path="planar_dw.urdf")
