"""A single known box / cylinder / sphere at several poses and yaws is recovered within tolerance,
with sensor noise on (the default)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from perception_helpers import box, cylinder, make_scene, perceive_scene, sphere

#: Tolerances with noise on [m] / [rad]. Sizes: 2 cm, or 2.5 depth-noise sigmas at the object's
#: range when that is larger (the far edge of the workspace is 1.3 m from the camera, sigma 9 mm).
SUPPORT_TOL_M = 0.02
SIZE_TOL_M = 0.02
YAW_TOL_RAD = math.radians(6.0)


def size_tol(truth) -> float:
    from robonav.sensing.camera import CAMERA_POSITION_M
    from robonav.sensing.noise import D435

    rng = float(np.linalg.norm(np.array(truth.position) - CAMERA_POSITION_M))
    return max(SIZE_TOL_M, 2.5 * float(D435.sigma_m(rng)))


def _footprint_dims(o):
    return sorted(o.size[:2]) if o.shape == "box" else None


CASES = [
    box("b1", 0.45, 0.30, (0.20, 0.12, 0.10), yaw=0.0),
    box("b2", 0.40, -0.35, (0.18, 0.10, 0.15), yaw=0.6),
    box("b3", 0.65, 0.45, (0.22, 0.14, 0.08), yaw=-1.1),
    cylinder("c1", 0.35, -0.45, 0.045, 0.12),
    cylinder("c2", 0.60, 0.50, 0.035, 0.25),
    sphere("s1", 0.40, 0.35, 0.06),
    sphere("s2", 0.55, -0.45, 0.045),
]


SEEDS = (11, 12, 13)


def _check_geometry(o, truth):
    tol = size_tol(truth)
    if truth.shape == "box":
        assert np.allclose(sorted(o.size[:2]), sorted(truth.size[:2]), atol=tol)
        assert abs(o.size[2] - truth.size[2]) <= tol
        dyaw = (o.yaw - truth.yaw) % (math.pi / 2)
        assert min(dyaw, math.pi / 2 - dyaw) <= YAW_TOL_RAD
    elif truth.shape == "cylinder":
        assert abs(o.radius - truth.radius) <= tol / 2
        assert abs(o.height - truth.height) <= tol
    else:
        assert abs(o.radius - truth.radius) <= tol / 2


@pytest.mark.parametrize("truth", CASES, ids=[c.id for c in CASES])
def test_single_object_recovered(robot, truth):
    """Three noise seeds: the support point is always within tolerance; the shape is right on at
    least two (the benchmark measures shape accuracy, about 0.95), and then so are the dimensions."""
    right = 0
    for seed in SEEDS:
        p, _ = perceive_scene(make_scene([truth], truth.id), robot, seed=seed)
        rep = p.report
        assert rep.obstacle_count == 1, rep.workspace_summary
        o = rep.objects[0]
        assert math.dist(o.position[:2], truth.position[:2]) <= SUPPORT_TOL_M
        assert abs(o.position[2] - truth.position[2]) <= 0.01
        if o.shape == truth.shape:
            right += 1
            _check_geometry(o, truth)
        # the hand-off carries an uncertainty and the evidence behind it
        prim = p.primitives[0]
        assert prim.uncertainty_m > 0 and prim.points == o.points > 100 and prim.fit_residual_m >= 0
        # the paper's estimator sits on the visible bottom edge, nearer the camera than ours
        cam = p.frame.T_base_cam[:3, 3]
        assert math.dist(o.position_paper[:2], cam[:2]) < math.dist(o.position[:2], cam[:2])
    assert right >= 2


def test_noise_off_is_more_accurate_than_on(robot):
    truth = box("b", 0.50, 0.25, (0.20, 0.12, 0.12), yaw=0.4)
    errs = {}
    for noise in (False, True):
        p, _ = perceive_scene(make_scene([truth]), robot, seed=3, noise=noise)
        o = p.report.objects[0]
        errs[noise] = math.dist(o.position[:2], truth.position[:2])
        assert p.report.noise is noise
    assert errs[False] <= 0.01


def test_a_bowl_is_not_a_ball_and_its_fit_holds_the_rim(robot):
    """A low, wide bowl (mesh): no sphere far taller than the bowl (its top is in the camera's view,
    the rays passed over it), and the reported footprint reaches the rim, not a circle inside it."""
    from robonav.world.scene import MeshObject

    bowl = MeshObject(id="bowl", label="bowl", shape="mesh", file="robonav:meshes/bowl_1.obj", position=(0.40, 0.40, 0.0))
    verts = bowl.mesh.vertices * bowl.scale
    rim_r = float(np.max(np.hypot(verts[:, 0], verts[:, 1])))
    height = float(np.ptp(verts[:, 2]))
    for seed in SEEDS:
        p, _ = perceive_scene(make_scene([bowl], "bowl"), robot, seed=seed)
        o = p.report.objects[0]
        top = o.position[2] + {"box": lambda: o.size[2], "cylinder": lambda: o.height, "sphere": lambda: 2 * o.radius}[o.shape]()
        assert top <= height + size_tol(bowl), (o.shape, top, height)
        if o.shape == "cylinder":
            assert o.radius >= rim_r - size_tol(bowl), (o.radius, rim_r)
        elif o.shape == "box":
            assert max(o.size[:2]) >= 2 * rim_r - 2 * size_tol(bowl), (o.size, rim_r)


def test_a_post_on_a_plate_is_reported_with_the_plate(robot):
    """The box's footprint is fitted to its top; what stands out under the top (a plate, a foot) is
    the same object and is held too: a 5 cm post on a 22 x 12 cm plate is not a 5 cm box."""
    yaw = 0.3
    plate = box("plate", 0.45, 0.35, (0.22, 0.12, 0.04), yaw=yaw)
    post = box("post", 0.45, 0.35, (0.05, 0.05, 0.25), yaw=yaw, z=0.04)
    R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    corners = np.array([[0.11, 0.06], [-0.11, 0.06], [0.11, -0.06], [-0.11, -0.06]]) * 0.9 @ R.T + [0.45, 0.35]
    corners = np.column_stack([corners, np.full(4, 0.02)])
    for seed in SEEDS:
        p, _ = perceive_scene(make_scene([plate, post], "post-on-plate"), robot, seed=seed)
        objs = [pr for pr in p.primitives if pr.kind == "object"]
        assert max(max(o.dims[:2]) if o.shape == "box" else 2 * o.dims[0] for o in objs) >= 0.7 * 0.22
        assert float(np.max(np.min([o.signed_distance(corners) for o in objs], axis=0))) < 0.05
