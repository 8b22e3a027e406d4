#!/usr/bin/env python3
"""Write the Kinova Gen3 7-DOF + Robotiq 2F-85 MJCF from the reference URDF.

The kinematic chain (joint origins, axes, inertials, velocity/effort limits) is read from
``shared/reference/kinova_gen3_7dof.urdf``; the tighter position limits of
``shared/reference/kinova_gen3.md`` replace the URDF's. Visual geometry: Kinova's Gen3 link
meshes and Robotiq's 2F-85 meshes from the robosuite wheel (``make meshes`` fetches them into
``src/robonav/robot/assets/meshes/``); collision geometry: capsules / boxes / a cylinder fitted to
those meshes' vertices (``scripts/robot_mesh_fit.py``) so that they enclose every vertex. The
gripper is mounted as Kinova mounts it (fingers opening along the flange x axis). Run from the
repository root (after ``make meshes``):

    python scripts/gen_robot_mjcf.py ../shared/reference/kinova_gen3_7dof.urdf

It rewrites ``src/robonav/robot/assets/gen3_2f85.xml`` (bracelet with the vision module, as
shipped: the default model) and ``gen3_2f85_novision.xml`` (bracelet without it), both committed;
the package never needs the URDF at run time, the meshes it needs for the visual geoms.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from robot_mesh_fit import fit_best, fit_box, fit_capsule, fit_cylinder_z, max_outside, read_stl

OUT = Path(__file__).resolve().parents[1] / "src/robonav/robot/assets/gen3_2f85.xml"
OUT_NO_VISION = OUT.with_name("gen3_2f85_novision.xml")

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

# Smallest collision capsule radius (m): the reference's actuator housings are 0.09-0.10 m
# (joints 1-4) and 0.07-0.08 m (joints 5-7) in diameter; a fitted capsule is never thinner.
MIN_RADIUS = {"shoulder_link": 0.05, "half_arm_1_link": 0.05, "half_arm_2_link": 0.05, "forearm_link": 0.04,
              "spherical_wrist_1_link": 0.04, "spherical_wrist_2_link": 0.04, "bracelet_link": 0.04}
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


# --------------------------------------------------------------------------- real link meshes
MESH_DIR = OUT.parent / "meshes"
ROBOSUITE = "1.5.2"
#: body -> its Kinova link mesh (robosuite's kinova3 meshes, metres, in the URDF link frames).
ARM_MESH = {
    "base_link": "base_link", "shoulder_link": "shoulder_link", "half_arm_1_link": "half_arm_1_link",
    "half_arm_2_link": "half_arm_2_link", "forearm_link": "forearm_link",
    "spherical_wrist_1_link": "spherical_wrist_1_link", "spherical_wrist_2_link": "spherical_wrist_2_link",
}
BRACELET_MESH = {True: "bracelet_with_vision_link", False: "bracelet_no_vision_link"}
#: Robotiq 2F-85 mesh parts (robosuite's robotiq_gripper_85.xml, fully open = every finger joint 0),
#: as (name, mesh, mesh scale, chain of (pos, quat wxyz) from the gripper's adapter frame).
_L_OUTER = ((0, -0.0306011, 0.054904), (0, 0, 0, 1))
_R_OUTER = ((0, 0.0306011, 0.054904), (1, 0, 0, 0))
_L_INNER = ((0, -0.0127, 0.06142), (0, 0, 0, 1))
_R_INNER = ((0, 0.0127, 0.06142), (1, 0, 0, 0))
_OUTER_FINGER = ((0, 0.0315, -0.0041), (1, 0, 0, 0))
_INNER_FINGER = ((0, 0.0376, 0.043), (1, 0, 0, 0))
MM = 0.001
GRIPPER_PARTS = [
    ("palm", "robotiq_arg2f_base_link", 1.0, ()),
    *[(f"{side}_outer_knuckle", "robotiq_arg2f_85_outer_knuckle_vis", MM, (outer,))
      for side, outer in (("left", _L_OUTER), ("right", _R_OUTER))],
    *[(f"{side}_outer_finger", "robotiq_arg2f_85_outer_finger_vis", MM, (outer, _OUTER_FINGER))
      for side, outer in (("left", _L_OUTER), ("right", _R_OUTER))],
    *[(f"{side}_inner_knuckle", "robotiq_arg2f_85_inner_knuckle_vis", MM, (inner,))
      for side, inner in (("left", _L_INNER), ("right", _R_INNER))],
    *[(f"finger_{side}", "robotiq_arg2f_85_inner_finger_vis", MM, (outer, _INNER_FINGER))
      for side, outer in (("left", _L_OUTER), ("right", _R_OUTER))],
]
#: robosuite's fingertip pad box (half extents, centre in the inner finger frame) [m].
PAD_HALF = np.array([0.011, 0.003175, 0.01875])
PAD_POS = np.array([0.0, -0.0220203, 0.03242])
#: Kinova's mounting (ros2_kortex gen3_2f85.urdf: robotiq_85_base_link = end_effector_link, the
#: knuckles at x = +-0.0306): robosuite's adapter frame has them at y, so it is turned +90 deg
#: about the flange z axis; the fingers then open along the flange x axis.
MOUNT_QUAT_WXYZ = (np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4))


def _rot(quat_wxyz) -> Rotation:
    w, x, y, z = quat_wxyz
    return Rotation.from_quat([x, y, z, w])


def part_pose(chain) -> tuple[np.ndarray, Rotation]:
    """Pose (position, rotation) of a gripper part in the gripper (flange) frame."""
    pos, rot = np.zeros(3), _rot(MOUNT_QUAT_WXYZ)
    for p, q in chain:
        pos = pos + rot.apply(np.asarray(p, dtype=float))
        rot = rot * _rot(q)
    return pos, rot


def mesh_vertices(mesh: str, scale: float = 1.0) -> np.ndarray:
    path = MESH_DIR / f"{mesh}.stl"
    if not path.is_file():
        sys.exit(f"{path} is missing: run `make meshes` (scripts/fetch_robot_meshes.py) first")
    return read_stl(path, scale)


def quat_attr(rot: Rotation) -> str:
    x, y, z, w = rot.as_quat()
    return fmt([w, x, y, z])


def gripper_parts():
    """(name, mesh, scale, pos, rot, vertices in the gripper frame) of every gripper part; the
    inner finger's vertices include its pad box's corners."""
    out = []
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * PAD_HALF + PAD_POS
    for name, mesh, scale, chain in GRIPPER_PARTS:
        pos, rot = part_pose(chain)
        local = mesh_vertices(mesh, scale)
        if name.startswith("finger_"):
            local = np.vstack([local, corners])
        out.append((name, mesh, scale, pos, rot, pos + rot.apply(local)))
    return out


def gripper_xml(indent: str) -> str:
    """Robotiq 2F-85, fully open, rigid (the project reaches positions, it does not grasp).

    Frame: the tool flange (``EndEffector_Link``), z pointing out of the arm; mounted as Kinova
    mounts it, the fingers open along the flange x axis. The tcp site stays 0.12 m out on z.
    Visual: Robotiq's meshes (group 2); collision: one fitted box or capsule per part (group 3).
    """
    i = indent
    xml = (f'{i}<body name="gripper" childclass="gen3" gravcomp="1">\n'
           f'{i}  <inertial pos="0 0 0.055" mass="0.925" diaginertia="0.0016 0.0014 0.0008"/>\n'
           f'{i}  <site name="flange" pos="0 0 0" size="0.005" rgba="1 0.5 0 1" group="4"/>\n'
           f'{i}  <site name="tcp" pos="0 0 0.12" size="0.006" rgba="1 0 0 1" group="4"/>\n')
    worst = 0.0
    for name, mesh, _scale, pos, rot, verts in gripper_parts():
        fit = (fit_box(verts) if name == "palm"
               else fit_best(verts, verts.mean(axis=0) - [0, 0, 0.01], verts.mean(axis=0) + [0, 0, 0.01]))
        worst = max(worst, max_outside([fit], verts))
        xml += f'{i}  <geom name="gripper_{name}_col" class="collision" {fit.xml()}/>\n'
        cls = "visual_light" if "knuckle" in name else "visual_dark"
        xml += f'{i}  <geom class="{cls}" type="mesh" mesh="{mesh}" pos="{fmt(pos)}" quat="{quat_attr(rot)}"/>\n'
        if name.startswith("finger_"):
            pad = pos + rot.apply(PAD_POS)
            xml += (f'{i}  <geom class="visual_pad" type="box" size="{fmt(PAD_HALF)}" pos="{fmt(pad)}" '
                    f'quat="{quat_attr(rot)}"/>\n')
    FIT_REPORT["gripper"] = worst
    return xml + f"{i}</body>\n"


def link_geoms(body: str, tip, indent: str, vision: bool) -> str:
    """Visual mesh + fitted collision capsule(s) of one arm link (``tip``: the next joint's origin)."""
    mesh = BRACELET_MESH[vision] if body == "bracelet_link" else ARM_MESH[body]
    verts = mesh_vertices(mesh)
    if body == "base_link":
        fits = [fit_cylinder_z(verts)]
    elif body == "bracelet_link":
        # the ring without the vision module is a capsule; the module is a box around what of the
        # vision bracelet sticks out of that capsule
        fits = [fit_capsule(mesh_vertices(BRACELET_MESH[False]), np.zeros(3), tip, MIN_RADIUS[body])]
        out = verts[fits[0].outside(verts) > 0.0]
        if len(out):
            fits.append(fit_box(out))
    else:
        fits = [fit_capsule(verts, np.zeros(3), tip, MIN_RADIUS[body])]
    FIT_REPORT[body] = max_outside(fits, verts)
    names = [f"{body}_col"] + [f"{body}_vision_col"] * (len(fits) - 1)
    xml = "".join(f'{indent}<geom name="{n}" class="collision" {f.xml()}/>\n' for n, f in zip(names, fits))
    return xml + f'{indent}<geom class="visual_light" type="mesh" mesh="{mesh}"/>\n'


def mesh_assets(vision: bool) -> str:
    arm = list(ARM_MESH.values()) + [BRACELET_MESH[vision]]
    hand = sorted({(mesh, scale) for _n, mesh, scale, _c in GRIPPER_PARTS})
    xml = "".join(f'    <mesh name="{m}" file="{m}.stl"/>\n' for m in arm)
    return xml + "".join(f'    <mesh name="{m}" file="{m}.stl" scale="{s:g} {s:g} {s:g}"/>\n' for m, s in hand)


#: largest vertex distance [m] outside the fitted primitives, per body (filled by build()).
FIT_REPORT: dict[str, float] = {}


def build(urdf_path: Path, vision: bool = True) -> str:
    links, joints = parse_urdf(urdf_path)
    movable = [j for j in joints if j["type"] in ("revolute", "continuous")]
    fixed_ee = next(j for j in joints if j["child"] == "EndEffector_Link")
    child_of = {j["parent"]: j for j in joints}

    body_xml = ""
    indent = "    "
    base = links["base_link"]
    body_xml += f'{indent}<body name="base_link" childclass="gen3">\n'
    body_xml += inertial_xml(base, indent + "  ")
    body_xml += link_geoms("base_link", None, indent + "  ", vision)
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
        body_xml += link_geoms(name, tip, ind + "  ", vision)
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
     as the Gen3's low-level controller does. Collision geoms: group 3; visual geoms: group 2.
     Visual meshes: Kinova Gen3 (bracelet {"with" if vision else "without"} the vision module) and
     Robotiq 2F-85 from robosuite {ROBOSUITE} (MIT), in meshes/ (`make meshes`). Collision: capsules,
     boxes and a cylinder fitted to those meshes' vertices; the largest vertex distance outside
     them is {1000 * max(FIT_REPORT.values()):.2f} mm. The 2F-85 is mounted as in Kinova's
     ros2_kortex gen3_2f85.urdf: fingers open along the flange (end-effector) x axis. -->
<mujoco model="kinova_gen3_2f85">
  <compiler angle="radian" autolimits="true" meshdir="meshes"/>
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
{mesh_assets(vision)}  </asset>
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
    for vision, out in ((True, OUT), (False, OUT_NO_VISION)):
        FIT_REPORT.clear()
        out.write_text(build(urdf, vision))
        worst = ", ".join(f"{b} {1000 * d:.2f}" for b, d in FIT_REPORT.items())
        print(f"{out}: largest vertex distance outside the collision model [mm]: {worst}")


if __name__ == "__main__":
    main()
