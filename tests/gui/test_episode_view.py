"""From the agent's episode to what the viewer draws: the point cloud of a real perception, the
inflated envelopes of the planning package, the run configuration ``robonav run`` would use."""

from __future__ import annotations

import numpy as np
import pytest

from robonav.errors import InputError
from robonav.gui import episode as epi
from robonav.limits import DEFAULT_LIMITS
from robonav.world.scenarios import generate_scenario


@pytest.fixture(scope="module")
def s4_perception(robot):
    from robonav.perception import perceive_world
    from robonav.world.simulator import SimWorld

    scene = generate_scenario("S4", 3)
    world = SimWorld(scene)
    world.reset(scene.start_q(robot))
    return scene, perceive_world(world, world.q, np.array([0.36, 0.64, 0.10]), seed=0)


def test_cloud_is_the_perceived_frame_without_the_robot(s4_perception):
    from robonav.perception.cloud import organised_points

    _, p = s4_perception
    pts, cols, rgb = epi.cloud_from_perception(p, hide_floor=False)
    f = p.frame
    keep = (f.depth_m > 0) & ~p.self_mask.removed
    assert len(pts) == int(keep.sum()) and cols.shape == pts.shape and cols.dtype == np.uint8
    assert rgb.shape == (f.intrinsics.height, f.intrinsics.width, 3)
    # same back-projection as perception's own (base frame)
    ref = organised_points(f.depth_m, f.intrinsics, f.T_base_cam)[keep]
    assert np.allclose(pts, ref, atol=1e-5)
    # the points of each perceived instance carry that instance's colour
    inst = p.instance_mask[keep]
    assert (inst >= 0).any()
    on = inst >= 0
    assert np.array_equal(cols[on], epi.INSTANCE_COLOURS[inst[on] % len(epi.INSTANCE_COLOURS)])
    # without the floor: every instance point stays, the floor returns go
    shown, shown_cols, _ = epi.cloud_from_perception(p)
    assert int(on.sum()) <= len(shown) < 0.5 * len(pts)
    height = p.floor.height(shown.astype(float))
    instance_rows = np.isin(shown_cols.view([("", np.uint8)] * 3).ravel(),
                            epi.INSTANCE_COLOURS.view([("", np.uint8)] * 3).ravel())
    assert np.all(height[~instance_rows] > 0.008 - 1e-6)


def test_camera_images_depth_and_mask_of_the_perceived_frame(s4_perception):
    _, p = s4_perception
    f = p.frame
    imgs = epi.camera_images(p)
    assert set(imgs) == set(epi.IMAGE_KINDS)
    assert all(im.shape == (f.intrinsics.height, f.intrinsics.width, 3) and im.dtype == np.uint8 for im in imgs.values())
    assert np.array_equal(imgs["rgb"], f.rgb)
    valid = f.depth_m > 0
    assert np.all(imgs["depth"][~valid] == 0) and np.all(imgs["mask"][~valid] == 0)
    # depth: nearer pixels are yellower (more red), farther bluer (more blue)
    d, red, blue = f.depth_m[valid], imgs["depth"][valid][:, 0].astype(int), imgs["depth"][valid][:, 2].astype(int)
    near, far = d < np.percentile(d, 10), d > np.percentile(d, 90)
    assert red[near].mean() > red[far].mean() + 100 and blue[far].mean() > blue[near].mean() + 100
    # mask: instances in the point cloud's colours, the robot's pixels in the robot colour
    inst = p.instance_mask
    on = inst >= 0
    assert on.any() and np.array_equal(imgs["mask"][on], epi.INSTANCE_COLOURS[inst[on] % len(epi.INSTANCE_COLOURS)])
    robot = p.self_mask.removed & valid & ~on
    assert robot.any() and np.all(imgs["mask"][robot] == epi.MASK_ROBOT)
    rest = valid & ~on & ~p.self_mask.removed
    assert np.all(imgs["mask"][rest] == epi.MASK_BACKGROUND)


def test_envelopes_use_the_planning_margins(s4_perception):
    from robonav.planning.margins import SafetyMargins

    _, p = s4_perception
    env = epi.envelopes(p.primitives, 0.03)
    assert len(env) == len(p.primitives)
    for (obj, sigma), prim in zip(env, p.primitives):
        assert sigma == pytest.approx(SafetyMargins(d_safe_m=0.03).sigma(prim))
        assert sigma >= 0.03 and obj["shape"] == prim.shape
    # a margin below the floor is raised to it, as planning does
    low = epi.envelopes(p.primitives, 0.0)
    assert all(s >= DEFAULT_LIMITS.margin_floor_m for _, s in low)
    assert epi.envelopes(p.primitives, None) == []
    # the sigma_i the planning scene reports wins over the recomputation
    first = p.primitives[0]
    given = epi.envelopes(p.primitives, 0.03, {first.id: 0.123})
    assert given[0][1] == 0.123 and given[1][1] == pytest.approx(env[1][1])


def test_run_config_is_robonav_runs(s4_perception):
    scene, _ = s4_perception
    req = epi.EpisodeRequest(scene=scene, goal=scene.goal(0), agent="rules", seed=4, velocity_scale=0.35)
    cfg = epi.run_config(req)
    assert cfg.agent == "rules" and cfg.seed == 4 and cfg.velocity_scale_override == pytest.approx(0.35)
    with pytest.raises(InputError, match="backend"):
        epi.run_config(epi.EpisodeRequest(scene=scene, goal=scene.goal(0), agent="gpt-42"))
    with pytest.raises(InputError):
        epi.run_config(epi.EpisodeRequest(scene=scene, goal=scene.goal(0), velocity_scale=3.0))


def test_masks_at_a_processing_resolution_are_upsampled():
    m = np.array([[True, False], [False, True]])
    up = epi._at_resolution(m, (4, 4))
    assert up.shape == (4, 4) and up[:2, :2].all() and not up[:2, 2:].any() and up[2:, 2:].all()
    assert epi._at_resolution(up, (4, 4)) is up
