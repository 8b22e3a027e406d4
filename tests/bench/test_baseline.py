"""The MoveIt-default-like baseline: its record, that it works on an easy scene, that it is
repeatable, and what its discrete edge checking misses that conservative advancement catches."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robonav.bench.baseline import (LONGEST_VALID_SEGMENT_FRACTION, DiscreteChecking, ZeroPadding, build_baseline_scene,
                                    run_baseline)
from robonav.limits import DEFAULT_LIMITS
from robonav.planning.margins import SafetyMargins
from robonav.planning.scene import build_planning_scene
from robonav.planning.timing import waypoint_count
from robonav.planning.validation import check_segment
from robonav.world.primitives import Primitive
from robonav.world.scenarios import generate_scenario

pytestmark = pytest.mark.timeout(300)

RECORD_FIELDS = ("format", "scene", "goal", "seed", "agent", "success", "reached_error_m", "collided",
                 "min_clearance_m", "planning_time_s", "execution_time_s", "trajectory_points", "replans",
                 "planner_used", "decisions", "executed", "failure", "detector")
TIMING_FIELDS = ("planning_time_s", "wall_time_s", "perception_time_s")


@pytest.fixture(scope="module")
def s1_records():
    scene = generate_scenario("S1", 0)
    return scene, [run_baseline(scene, scene.goal(0), seed=3) for _ in range(2)]


def test_record_has_every_field(s1_records):
    scene, (rec, _) = s1_records
    missing = [f for f in RECORD_FIELDS if f not in rec]
    assert not missing
    assert rec["format"] == "robonav-result/1"
    assert rec["agent"] == {"backend": "baseline", "model": None}
    assert rec["scene"] == scene.name and rec["seed"] == 3 and rec["detector"] == "geometric"
    assert rec["replans"] == 0 and rec["planner_used"] == ["RRTConnect"]
    assert [d["tool"] for d in rec["decisions"]] == ["env", "plan"]
    assert rec["decisions"][1]["input"]["safety_margin_m"] == 0.0
    assert rec["baseline"]["velocity_scale"] == 0.1 and rec["baseline"]["monitoring"] is False
    assert rec["planning_time_s"] > 0 and rec["execution_time_s"] > 0


def test_s1_goal_0_reached_without_contact(s1_records, robot):
    scene, (rec, _) = s1_records
    assert rec["success"] is True and rec["failure"] is None, rec["failure"]
    assert rec["collided"] is False and rec["min_clearance_m"] >= 0.0
    assert rec["reached_error_m"] <= DEFAULT_LIMITS.reach_tolerance_m
    t, q = np.asarray(rec["executed"]["t"]), np.asarray(rec["executed"]["q"])
    assert len(t) == len(q) > 1 and q.shape[1] == 7 and np.all(np.diff(t) > 0)
    assert np.allclose(q[0], scene.start_q(robot), atol=1e-6)
    # the trajectory's duration is at most the executed time (the executor holds 0.1 s at the end)
    duration = rec["decisions"][1]["output"]["duration_s"]
    assert rec["trajectory_points"] == waypoint_count(duration)
    assert duration <= rec["execution_time_s"] + 1e-9


def test_same_seed_same_record(s1_records):
    _, (a, b) = s1_records

    def strip(r):
        r = {k: v for k, v in r.items() if k not in TIMING_FIELDS}
        r["decisions"] = [{**d, "output": {k: v for k, v in d["output"].items() if not k.endswith("time_s")}}
                          for d in r["decisions"]]
        return r

    assert strip(a) == strip(b)


def test_zero_padding():
    prim = Primitive(id="b", label="box", shape="box", position=np.array([0.5, 0.0, 0.0]), dims=(0.1, 0.1, 0.1),
                     zone="critical", uncertainty_m=0.02, velocity=np.array([0.1, 0.0, 0.0]))
    assert ZeroPadding().sigma(prim) == 0.0 and SafetyMargins().sigma(prim) > 0.02
    assert build_baseline_scene([prim]).sigmas == {"b": 0.0}


def _thin_wall_case():
    """A stretched arm swinging joint 1 by 0.8 rad, and a 1 cm wall (3 x 4 cm) standing across the
    left finger's path halfway between two of the discrete validator's checked states."""
    import mujoco

    # joint 7 at 0: the finger's thin side leads (the 2F-85 is mounted as Kinova mounts it)
    qa = np.array([0.0, 0.9, 0.0, 0.6, 0.0, 0.6, 0.0])
    qb = qa.copy()
    qb[0] += 0.8
    empty = build_baseline_scene([])
    nd = math.ceil(np.linalg.norm(qb - qa) / DiscreteChecking(empty, qa, [qb]).segment_rad)
    m, d = empty.model, empty.data
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "gripper_finger_left_col")

    def finger(s):
        d.qpos[:7] = qa + s * (qb - qa)
        mujoco.mj_kinematics(m, d)
        return d.geom_xpos[gid].copy()

    s_mid = (nd // 2 + 0.5) / nd
    p = finger(s_mid)
    v = finger(s_mid + 1e-4) - finger(s_mid - 1e-4)
    wall = Primitive(id="wall", label="thin wall", shape="box", position=np.array([p[0], p[1], p[2] - 0.02]),
                     dims=(0.01, 0.03, 0.04), yaw=math.atan2(v[1], v[0]))
    return qa, qb, nd, s_mid, wall


def test_discrete_checking_misses_a_thin_wall_that_ca_catches():
    qa, qb, nd, s_mid, wall = _thin_wall_case()
    scene = build_baseline_scene([wall])
    checking = DiscreteChecking(scene, qa, [qb])
    assert checking.resolution == LONGEST_VALID_SEGMENT_FRACTION and 0.05 < checking.segment_rad < 0.12
    # every state the discrete validator looks at is free ...
    assert all(scene.is_valid(qa + (j / nd) * (qb - qa)) for j in range(nd + 1))
    assert checking.check_motion(qa, qb)
    # ... but the finger goes through the wall between two of them (exact distance < 0)
    assert scene.distances(qa + s_mid * (qb - qa))["wall"] < -0.01
    # conservative advancement rejects the motion, with zero padding and with the agent's margins
    assert not check_segment(scene, qa, qb)
    assert not check_segment(build_planning_scene([wall], SafetyMargins()), qa, qb)
