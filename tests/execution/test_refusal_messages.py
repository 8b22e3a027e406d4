"""Refusal messages in the units of what is violated (issue 15, item 10): joints beyond their
limits in rad (they were reported in "mm"), obstacle / floor depths in mm; a start beyond the
joint limits in a scene file is bad input (exit 2 naming the joint), not a run."""

from __future__ import annotations

import json

from hostile_inputs import BASE, assert_refused, cli
from tpem_helpers import make_scene

from robonav.limits import DEFAULT_LIMITS
from robonav.planning import SafetyMargins, build_planning_scene
from robonav.tpem.stages import describe_violations
from robonav.world.primitives import primitives_from_scene
from robonav.world.scene import BoxObject

#: a box around the gripper at the home pose (as in test_tpem_refusals.test_start_in_collision)
CRATE = BoxObject(id="crate", label="box", shape="box", position=(0.577, 0.0, 0.30), size=(0.12, 0.12, 0.20))


def _scene(objects=()):
    sc = make_scene("messages", list(objects))
    return build_planning_scene(primitives_from_scene(sc), SafetyMargins(DEFAULT_LIMITS.margin_floor_m))


def test_joints_beyond_their_limits_are_reported_in_rad(robot):
    q = robot.home.copy()
    q[1] = 4.0                                         # q2 is limited to about +-2.25 rad
    msg = describe_violations(_scene(), q)
    assert "joint limits" in msg and "q2 = 4 rad outside [" in msg, msg
    assert "mm" not in msg.split(")")[0], msg          # the limits part is in rad, not mm


def test_an_obstacle_around_the_start_is_reported_in_mm_inside_its_zone(robot):
    msg = describe_violations(_scene([CRATE]), robot.home)
    assert "crate (" in msg and " mm inside its inflation zone" in msg and "joint limits" not in msg, msg
    depth_mm = float(msg.split("crate (")[1].split(" mm")[0])
    assert 0.0 < depth_mm < 200.0, msg                 # a physical depth, not 999999210.4 mm


def test_a_scene_start_beyond_the_joint_limits_is_bad_input(tmp_path):
    d = json.loads(json.dumps(BASE))
    d["start"] = [0.0, 4.0, 3.1416, -2.2689, 0.0, 0.9599, 1.5708]
    f = tmp_path / "start.json"
    f.write_text(json.dumps(d))
    out = tmp_path / "o"
    code, stdout, stderr = cli("run", "--scene", f, "--out", out)
    assert_refused(code, stdout, stderr, "start", "joint limits", "q2 = 4 rad")
    assert "mm" not in stderr and not (out / "result.json").exists()
