#!/usr/bin/env python3
"""Write the Kinova Gen3 7-DOF + Robotiq 2F-85 MJCF from the reference URDF.

The kinematic chain (joint origins, axes, inertials, velocity/effort limits) is read from
``shared/reference/kinova_gen3_7dof.urdf``; the tighter position limits of
``shared/reference/kinova_gen3.md`` replace the URDF's; collision and visual geometry are
primitives written here. Run from the repository root:

    python scripts/gen_robot_mjcf.py ../shared/reference/kinova_gen3_7dof.urdf

It rewrites ``src/robonav/robot/assets/gen3_2f85.xml`` (committed; the package never needs the
URDF at run time).
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

OUT = Path(__file__).resolve().parents[1] / "src/robonav/robot/assets/gen3_2f85.xml"

# Tighter limits (kinova_gen3.md): Menagerie / user guide values for joints 2, 4, 6; the continuous
# joints 1, 3, 5, 7 are limited by the firmware to about +-2 pi.
TWO_PI = 2.0 * np.pi
POSITION_LIMITS = {
    "joint_1": (-TWO_PI, TWO_PI), "joint_2": (-2.2497, 2.2497), "joint_3": (-TWO_PI, TWO_PI),
    "joint_4": (-2.5796, 2.5796), "joint_5": (-TWO_PI, TWO_PI), "joint_6": (-2.0996, 2.0996),
    "joint_7": (-TWO_PI, TWO_PI),
}
# MoveIt "hard" acceleration limits of the Gen3 configuration (rad/s^2).
ACCEL_LIMITS = [1.56, 1.56, 1.56, 1.56, 3.0, 3.0, 3.0]

# Collision capsule radius per link (m). The reference gives actuator housings of 0.09-0.10 m
# (joints 1-4) and 0.07-0.08 m (joints 5-7) diameter; a sphere that encloses a housing cylinder of
# radius 0.05 and half length 0.033 has radius 0.06, so the capsules are at least that thick.
LINK_RADIUS = {
    "shoulder_link": 0.060, "half_arm_1_link": 0.060, "half_arm_2_link": 0.060,
    "forearm_link": 0.055, "spherical_wrist_1_link": 0.050, "spherical_wrist_2_link": 0.050,
    "bracelet_link": 0.048,
}
URDF_LINK_NAMES = {
    "Shoulder_Link": "shoulder_link", "HalfArm1_Link": "half_arm_1_link",
    "HalfArm2_Link": "half_arm_2_link", "ForeArm_Link": "forearm_link",
    "SphericalWrist1_Link": "spherical_wrist_1_link", "SphericalWrist2_Link": "spherical_wrist_2_link",
    "Bracelet_Link": "bracelet_link",
}
LARGE_JOINTS = {"joint_1", "joint_2", "joint_3", "joint_4"}


def fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def quat_wxyz_from_rpy(rpy) -> np.ndarray:
    # URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    x, y, z, w = Rotation.from_euler("xyz", rpy).as_quat()
    return np.array([w, x, y, z])


def parse_urdf(path: Path):
    root = ET.parse(path).getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    joints = []
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        limit = joint.find("limit")
        joints.append({
            "name": joint.get("name"),
            "type": joint.get("type"),
            "parent": joint.find("parent").get("link"),
            "child": joint.find("child").get("link"),
            "xyz": np.array([float(v) for v in origin.get("xyz").split()]),
            "rpy": np.array([float(v) for v in origin.get("rpy").split()]),
            "axis": joint.find("axis").get("xyz") if joint.find("axis") is not None else None,
            "effort": float(limit.get("effort")) if limit is not None else None,
            "velocity": float(limit.get("velocity")) if limit is not None else None,
        })
    return links, joints


def inertial_xml(link, indent: str) -> str:
    inertial = link.find("inertial")
    if inertial is None:
        return ""
    pos = inertial.find("origin").get("xyz")
    mass = inertial.find("mass").get("value")
    i = inertial.find("inertia").attrib
    full = [i["ixx"], i["iyy"], i["izz"], i["ixy"], i["ixz"], i["iyz"]]
    return f'{indent}<inertial pos="{pos}" mass="{mass}" fullinertia="{" ".join(full)}"/>\n'


def gripper_xml(indent: str) -> str:
    """Robotiq 2F-85, fully open, rigid (the project reaches positions, it does not grasp).

    Frame: the tool flange (``EndEffector_Link``), z pointing out of the arm, fingers opening
    along y. Body about 0.15 m from the mount to the fingertips; the pinch point (``tcp``) is
    0.12 m out; open stroke 85 mm between the finger pads.
    """
    i = indent
    return (
        f'{i}<body name="gripper" childclass="gen3" gravcomp="1">\n'
        f'{i}  <inertial pos="0 0 0.055" mass="0.925" diaginertia="0.0016 0.0014 0.0008"/>\n'
        f'{i}  <site name="flange" pos="0 0 0" size="0.005" rgba="1 0.5 0 1" group="4"/>\n'
        f'{i}  <site name="tcp" pos="0 0 0.12" size="0.006" rgba="1 0 0 1" group="4"/>\n'
        # collision: coupling + palm, knuckles/linkage at full opening, two fingertips
        f'{i}  <geom name="gripper_palm_col" class="collision" type="box" size="0.036 0.046 0.047" pos="0 0 0.047"/>\n'
        f'{i}  <geom name="gripper_knuckles_col" class="collision" type="box" size="0.018 0.066 0.021" pos="0 0 0.099"/>\n'
        f'{i}  <geom name="gripper_finger_left_col" class="collision" type="box" size="0.012 0.012 0.028" pos="0 0.0545 0.124"/>\n'
        f'{i}  <geom name="gripper_finger_right_col" class="collision" type="box" size="0.012 0.012 0.028" pos="0 -0.0545 0.124"/>\n'
        # visual
        f'{i}  <geom class="visual_dark" type="cylinder" size="0.038 0.008" pos="0 0 0.008"/>\n'
        f'{i}  <geom class="visual_dark" type="box" size="0.032 0.042 0.040" pos="0 0 0.054"/>\n'
        f'{i}  <geom class="visual_dark" type="box" size="0.016 0.062 0.018" pos="0 0 0.098"/>\n'
        f'{i}  <geom class="visual_black" type="box" size="0.010 0.010 0.026" pos="0 0.0535 0.124"/>\n'
        f'{i}  <geom class="visual_black" type="box" size="0.010 0.010 0.026" pos="0 -0.0535 0.124"/>\n'
        f'{i}  <geom class="visual_pad" type="box" size="0.009 0.002 0.012" pos="0 0.0435 0.136"/>\n'
        f'{i}  <geom class="visual_pad" type="box" size="0.009 0.002 0.012" pos="0 -0.0435 0.136"/>\n'
        f'{i}</body>\n'
    )


def build(urdf_path: Path) -> str:
    links, joints = parse_urdf(urdf_path)
    movable = [j for j in joints if j["type"] in ("revolute", "continuous")]
    fixed_ee = next(j for j in joints if j["child"] == "EndEffector_Link")
    child_of = {j["parent"]: j for j in joints}

    body_xml = ""
    indent = "    "
    base = links["base_link"]
    body_xml += f'{indent}<body name="base_link" childclass="gen3">\n'
    body_xml += inertial_xml(base, indent + "  ")
    body_xml += (f'{indent}  <geom name="base_link_col" class="collision" type="cylinder" size="0.062 0.0782" pos="0 0 0.0782"/>\n'
                 f'{indent}  <geom class="visual_light" type="cylinder" size="0.057 0.075" pos="0 0 0.075"/>\n'
                 f'{indent}  <geom class="visual_dark" type="cylinder" size="0.058 0.006" pos="0 0 0.150"/>\n')
    depth = 1
    for n, joint in enumerate(movable, start=1):
        name = URDF_LINK_NAMES[joint["child"]]
        jname = f"joint_{n}"
        ind = indent + "  " * depth
        quat = quat_wxyz_from_rpy(joint["rpy"])
        lo, hi = POSITION_LIMITS[jname]
        jclass = "large" if jname in LARGE_JOINTS else "small"
        body_xml += f'{ind}<body name="{name}" pos="{fmt(joint["xyz"])}" quat="{fmt(quat)}" gravcomp="1">\n'
        body_xml += inertial_xml(links[joint["child"]], ind + "  ")
        body_xml += f'{ind}  <joint name="{jname}" class="{jclass}" axis="0 0 1" range="{lo:.6f} {hi:.6f}"/>\n'
        nxt = child_of[joint["child"]]
        tip = nxt["xyz"]
        r = LINK_RADIUS[name]
        body_xml += f'{ind}  <geom name="{name}_col" class="collision" type="capsule" size="{r}" fromto="0 0 0 {fmt(tip)}"/>\n'
        body_xml += f'{ind}  <geom class="visual_light" type="capsule" size="{r - 0.012:.3f}" fromto="0 0 0 {fmt(tip)}"/>\n'
        # actuator ring around this joint's axis (dark band, as on the real arm)
        ring_r = r - 0.008
        body_xml += f'{ind}  <geom class="visual_dark" type="cylinder" size="{ring_r:.3f} 0.012" pos="0 0 0"/>\n'
        depth += 1
    # tool flange + gripper
    ind = indent + "  " * depth
    body_xml += (f'{ind}<body name="end_effector_link" pos="{fmt(fixed_ee["xyz"])}" '
                 f'quat="{fmt(quat_wxyz_from_rpy(fixed_ee["rpy"]))}" gravcomp="1">\n')
    body_xml += gripper_xml(ind + "  ")
    body_xml += f"{ind}</body>\n"
    for d in range(depth - 1, -1, -1):
        body_xml += indent + "  " * d + "</body>\n"

    vel = [j["velocity"] for j in movable]
    eff = [j["effort"] for j in movable]
    actuators = ""
    for n in range(1, 8):
        cls = "large" if f"joint_{n}" in LARGE_JOINTS else "small"
        actuators += f'    <position name="actuator_{n}_pos" class="{cls}" joint="joint_{n}"/>\n'
    for n in range(1, 8):
        cls = "large" if f"joint_{n}" in LARGE_JOINTS else "small"
        actuators += f'    <velocity name="actuator_{n}_vel" class="{cls}" joint="joint_{n}"/>\n'

    home = [0.0, 0.2618, np.pi, -2.2689, 0.0, 0.9599, np.pi / 2]
    retract = [0.0, -0.35, np.pi, -2.54, 0.0, -0.87, np.pi / 2]
    ctrl = lambda q: fmt(list(q) + [0.0] * 7)  # noqa: E731

    return f"""<!-- Kinova Gen3 7-DOF + Robotiq 2F-85 (open, rigid), written for RoboNav-Arm.
     GENERATED by scripts/gen_robot_mjcf.py from shared/reference/kinova_gen3_7dof.urdf: do not edit.
     Joint order, axes, zero positions and signs are Kinova's (a joint vector means the same pose
     as on the real arm). Frames: base at the origin on the ground plane z = 0, x forward, z up.
     Units: m, rad, kg, s.
     Velocity limits (rad/s, URDF/gen3_macro.xacro): {fmt(vel)}
     Acceleration limits (rad/s^2, Gen3 MoveIt hard limits): {fmt(ACCEL_LIMITS)}
     Effort limits (N m): {fmt(eff)}
     Actuators: 0-6 position servos (ctrl = joint target), 7-13 velocity servos (ctrl = joint
     velocity feed-forward), together a PD joint controller; gravity is compensated (gravcomp),
     as the Gen3's low-level controller does. Collision geoms: group 3; visual geoms: group 2. -->
<mujoco model="kinova_gen3_2f85">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <custom>
    <numeric name="velocity_limits" data="{fmt(vel)}"/>
    <numeric name="acceleration_limits" data="{fmt(ACCEL_LIMITS)}"/>
    <numeric name="effort_limits" data="{fmt(eff)}"/>
  </custom>
  <default>
    <default class="gen3">
      <joint damping="0.1" actuatorgravcomp="true"/>
      <default class="large">
        <joint armature="0.1" actuatorfrcrange="-39 39"/>
        <position kp="2500" forcerange="-39 39"/>
        <velocity kv="100" forcerange="-39 39"/>
      </default>
      <default class="small">
        <joint armature="0.03" actuatorfrcrange="-9 9"/>
        <position kp="600" forcerange="-9 9"/>
        <velocity kv="12" forcerange="-9 9"/>
      </default>
      <default class="collision">
        <geom group="3" contype="1" conaffinity="1" rgba="0.9 0.3 0.3 0.4" density="0"/>
      </default>
      <default class="visual_light">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.78 0.79 0.81 1" material="gen3_light"/>
      </default>
      <default class="visual_dark">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.13 0.14 0.16 1" material="gen3_dark"/>
      </default>
      <default class="visual_black">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.05 0.05 0.05 1"/>
      </default>
      <default class="visual_pad">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.35 0.35 0.38 1"/>
      </default>
    </default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.80 0.76" rgb2="0.74 0.72 0.68" width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="gen3_light" specular="0.4" shininess="0.5"/>
    <material name="gen3_dark" specular="0.2" shininess="0.3"/>
  </asset>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <worldbody>
    <light name="key" pos="0.3 -0.6 2.2" dir="-0.1 0.3 -1" diffuse="0.6 0.6 0.6" castshadow="false"/>
    <!-- the ground plane the robot and the objects stand on: z = 0 -->
    <geom name="floor" type="plane" size="3 3 0.05" material="floor" contype="2" conaffinity="1" group="0"/>
{body_xml}  </worldbody>
  <contact>
    <!-- base_link is welded to the world, so MuJoCo's parent-child filter does not cover it -->
    <exclude body1="base_link" body2="shoulder_link"/>
    <!-- pairs across the short spherical wrist that the joint-6 limit keeps apart on the real
         arm (as the Gen3 SRDF disables them); their capsules overlap near that limit -->
    <exclude body1="forearm_link" body2="spherical_wrist_2_link"/>
    <exclude body1="spherical_wrist_1_link" body2="bracelet_link"/>
    <exclude body1="world" body2="base_link"/>
  </contact>
  <actuator>
{actuators}  </actuator>
  <keyframe>
    <key name="home" qpos="{fmt(home)}" ctrl="{ctrl(home)}"/>
    <key name="retract" qpos="{fmt(retract)}" ctrl="{ctrl(retract)}"/>
  </keyframe>
</mujoco>
"""


def main() -> None:
    urdf = Path(sys.argv[1] if len(sys.argv) > 1 else "../shared/reference/kinova_gen3_7dof.urdf")
    OUT.write_text(build(urdf))
    print(OUT)


if __name__ == "__main__":
    main()
