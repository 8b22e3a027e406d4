"""Components: the detector registry, the clustering against scikit-learn, distances, RANSAC,
occlusion completion."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from perception_helpers import box, cylinder, make_scene, perceive_scene

from robonav.errors import InputError


def test_registry_default_is_geometric_and_unknown_names_are_refused():
    from robonav.perception import DEFAULT_DETECTOR, DETECTORS, Detector, perceive
    from robonav.perception.detectors import make_detector

    assert DEFAULT_DETECTOR == "geometric" and list(DETECTORS)[0] == "geometric"
    assert inspect.signature(perceive).parameters["detector"].default == "geometric"
    assert set(DETECTORS) == {"geometric", "oracle"}
    for name in DETECTORS:
        assert isinstance(make_detector(name), Detector)
    with pytest.raises(InputError, match="--detector.*valid: geometric, oracle"):
        make_detector("yolo")


def test_weighted_dbscan_matches_scikit_learn():
    from sklearn.cluster import DBSCAN

    from robonav.perception.detectors.geometric import weighted_dbscan

    rng = np.random.default_rng(0)
    pts = np.vstack([rng.normal(c, 0.01, (150, 3)) for c in ((0, 0, 0), (0.1, 0, 0), (0, 0.2, 0.05))]
                    + [rng.uniform(-0.3, 0.3, (40, 3))])
    w = rng.integers(1, 4, len(pts))
    ours = weighted_dbscan(pts, w, 0.018, 6)
    ref = DBSCAN(eps=0.018, min_samples=6).fit(pts, sample_weight=w).labels_
    assert np.array_equal(ours == -1, ref == -1)
    core = ref >= 0
    # same partition up to label names
    pairs = set(zip(ours[core].tolist(), ref[core].tolist()))
    assert len(pairs) == len(set(ref[core].tolist())) == len(set(ours[core].tolist()))


def test_primitive_sdf_signs_and_values():
    from robonav.world.primitives import primitive_sdf

    pts = np.array([[0.0, 0.0, 0.05], [0.2, 0.0, 0.05], [0.0, 0.0, 0.3]])
    d = primitive_sdf(pts, "box", (0, 0, 0), (0.2, 0.1, 0.1), 0.0)
    assert d[0] < 0 and math.isclose(d[1], 0.1, abs_tol=1e-9) and math.isclose(d[2], 0.2, abs_tol=1e-9)
    d = primitive_sdf(pts, "cylinder", (0, 0, 0), (0.05, 0.1))
    assert d[0] < 0 and math.isclose(d[1], 0.15, abs_tol=1e-9)
    d = primitive_sdf(np.array([[0, 0, 0.05], [0, 0, 0.2]]), "sphere", (0, 0, 0), (0.05,))
    assert math.isclose(d[0], -0.05) and math.isclose(d[1], 0.1)
    # yaw rotates the box about z
    d = primitive_sdf(np.array([[0.0, 0.09, 0.05]]), "box", (0, 0, 0), (0.2, 0.02, 0.1), math.pi / 2)
    assert d[0] < 0


def test_ransac_floor_recovers_a_tilted_plane_with_outliers():
    from robonav.perception.floor import fit_floor

    rng = np.random.default_rng(1)
    xy = rng.uniform(-1, 1, (6000, 2))
    n = np.array([0.03, -0.02, 1.0])
    n /= np.linalg.norm(n)
    z = -(n[0] * xy[:, 0] + n[1] * xy[:, 1] + 0.01) / n[2] + rng.normal(0, 0.002, len(xy))
    pts = np.column_stack([xy, z])
    pts[:1500, 2] += rng.uniform(0.03, 0.25, 1500)   # objects above the floor
    plane = fit_floor(pts, np.full(len(pts), 0.002), rng)
    assert plane is not None and np.degrees(math.acos(abs(plane.normal @ n))) < 0.3
    assert abs(plane.offset - 0.01 / 1.0) < 0.003


def test_box_behind_the_arm_is_completed_and_covered(robot):
    """The arm at home hides most of a box under the tool: the report marks it occluded and the
    completed primitive (+ 2 cm) still covers most of the true box."""
    from robonav.bench.perception_eval import DEFAULT_INFLATION_M, sample_volume
    from robonav.world.primitives import primitive_sdf

    truth = box("hidden", 0.566, 0.059, (0.199, 0.159, 0.127), yaw=-0.009)
    p, _ = perceive_scene(make_scene([truth]), robot, seed=0)
    assert p.report.obstacle_count == 1
    o = p.report.objects[0]
    assert o.occluded
    pts = sample_volume(truth, 2000, np.random.default_rng(0))
    cover = np.mean(primitive_sdf(pts, o.shape, o.position, o.dims, o.yaw) <= DEFAULT_INFLATION_M)
    assert cover > 0.9


def test_perceive_refuses_bad_inputs_naming_them(robot):
    from robonav.perception import perceive_world
    from robonav.world.simulator import SimWorld

    world = SimWorld(make_scene([]))
    world.reset(robot.home)
    with pytest.raises(InputError, match="^q:"):
        perceive_world(world, [0.0] * 6, None)
    with pytest.raises(InputError, match="^goal:"):
        perceive_world(world, robot.home, (0.3, float("nan"), 0.1))
    with pytest.raises(InputError, match="--detector"):
        perceive_world(world, robot.home, None, detector="sam")
    with pytest.raises(InputError, match="--seed"):
        perceive_world(world, robot.home, None, seed=-3)


def test_no_goal_means_no_critical_zone(robot):
    p, _ = perceive_scene(make_scene([box("b", 0.36, 0.50, (0.10, 0.08, 0.08))]), robot, goal=None, seed=0)
    assert p.report.goal is None and p.report.objects[0].zone == "inside"
    assert p.report.objects[0].distance_to_goal_m is None


def test_decimation_keeps_surfaces_apart_and_the_pinhole_model():
    from robonav.perception.cloud import organised_points
    from robonav.perception.decimate import decimate_depth, decimated_intrinsics
    from robonav.sensing.camera import CameraIntrinsics, T_base_optical

    z = np.full((8, 8), 2.0, np.float32)
    z[:, 3:] = 1.0          # an edge inside the 2x2 blocks of columns 2-3
    z[0, 0] = 0.0           # one missing pixel
    z[6:, 6:] = 0.0         # a block without depth
    d = decimate_depth(z, 2)
    assert d.shape == (4, 4)
    assert set(np.unique(d).tolist()) <= {0.0, 1.0, 2.0}   # no depth between the two surfaces
    assert d[0, 1] == 1.0 and d[0, 0] == 2.0 and d[3, 3] == 0.0
    # a decimated pixel back-projects to the centre of its full-resolution block
    intr = CameraIntrinsics()
    T = T_base_optical()
    full = organised_points(np.full((480, 640), 1.5, np.float32), intr, T)
    half = organised_points(np.full((240, 320), 1.5, np.float32), decimated_intrinsics(intr, 2), T)
    assert np.allclose(half[10, 20], full[20:22, 40:42].reshape(-1, 3).mean(axis=0), atol=1e-5)


def test_two_objects_side_by_side_behind_a_nearer_one_stay_two(robot):
    """A tall box and a bottle of nearly its height stand 12 cm apart behind a nearer box that hides
    both their lower parts (S5 seed 4's o1, o3, o9). The occlusion repair merged them into one
    0.35 m box around the goal's space; the camera sees the floor far behind between them, which an
    occluder that cut one object in two would have covered: three objects, each near its truth."""
    near = box("near", 0.1602, 0.277, (0.201, 0.165, 0.227), yaw=0.405)
    tall = box("tall", 0.5322, 0.4762, (0.196, 0.079, 0.297), yaw=-1.089)
    bottle = cylinder("bottle", 0.4376, 0.2416, 0.032, 0.276, label="bottle")
    p, _ = perceive_scene(make_scene([near, tall, bottle]), robot, seed=0)
    objs = p.report.objects
    assert len(objs) == 3, [(o.shape, o.position, o.dims) for o in objs]
    for truth in (near, tall, bottle):
        d = [float(np.hypot(*(np.asarray(o.position[:2]) - truth.position[:2]))) for o in objs]
        o = objs[int(np.argmin(d))]
        assert min(d) < 0.02 and o.shape == truth.shape, (truth.id, o.shape, o.position)
        top = o.size[2] if o.shape == "box" else o.height
        assert top == pytest.approx(truth.position[2] + (truth.size[2] if truth.shape == "box" else truth.height), abs=0.02)
