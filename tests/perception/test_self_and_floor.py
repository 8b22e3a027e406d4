"""The robot's own links never appear as obstacles; the floor never appears as an obstacle; the
geometric detector never reads the simulator's segmentation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage
from perception_helpers import box, make_scene, perceive_scene

from robonav.perception.selffilter import DILATE_PX
from robonav.sensing.render import CameraRenderer


def _poses(robot):
    rng = np.random.default_rng(5)
    qs = [robot.home, robot.retract]
    while len(qs) < 5:
        q = rng.uniform(robot.q_lower, robot.q_upper)
        q = np.clip(q, -2.5, 2.5)  # keep within the finite joint ranges
        qs.append(q)
    return qs


def test_empty_scene_arm_and_floor_never_reported(robot):
    from robonav.perception import perceive_world
    from robonav.world.simulator import SimWorld

    world = SimWorld(make_scene([], "empty"))
    for i, q in enumerate(_poses(robot)):
        world.reset(q)
        if world.in_collision():
            continue
        for seed in (0, 1):
            p = perceive_world(world, q, (0.36, 0.64, 0.10), seed=seed)
            assert p.report.obstacle_count == 0, (i, seed, p.report.workspace_summary)
            assert p.report.floor.fitted and p.report.floor.normal[2] > 0.999


def test_self_mask_covers_the_robot_only_segmentation(robot):
    """The self filter's robot pixels are the robot-only world's segmentation of the robot; a
    pixel is removed only where the measured depth is the robot's (a surface 5 cm behind it is
    not the robot)."""
    from robonav.perception.selffilter import self_filter
    from robonav.world.simulator import SimWorld

    world = SimWorld(None)
    r = CameraRenderer(world.model)
    robot_geoms = {g for g in range(world.model.ngeom) if world.model.geom_bodyid[g] in world.robot_body_ids}
    for q in _poses(robot)[:3]:
        world.reset(q)
        view = r.render(world.data, rgb=False, depth=True)
        truth = np.isin(view.segmentation, list(robot_geoms))
        sm = self_filter().mask(q, view.depth_m)
        agree = (sm.robot == truth).mean()
        assert agree > 0.995
        assert np.all(sm.removed[truth])      # measured at the robot's depth: explained by the model
        behind = np.where(truth, view.depth_m + 0.05, view.depth_m).astype(np.float32)
        # The filter explains a depth anywhere in its neighbourhood's robot depth range: where one
        # link is seen 5 cm or more in front of another (the real meshes' many inner edges), a
        # surface 5 cm behind the front one is the other link's depth. Elsewhere it is not the robot.
        k = 2 * DILATE_PX + 1
        zr = np.where(truth, view.depth_m, np.nan).astype(np.float64)
        span = (ndimage.maximum_filter(np.nan_to_num(zr, nan=-np.inf), size=k, mode="nearest")
                - ndimage.minimum_filter(np.nan_to_num(zr, nan=np.inf), size=k, mode="nearest"))
        flat = truth & (span < 0.05 - 0.01)
        assert flat.sum() > 0.8 * truth.sum()
        assert self_filter().mask(q, behind).removed[flat].mean() < 0.02
        assert not self_filter().mask(q, np.zeros_like(view.depth_m)).removed.any()   # no depth: nothing to explain


def test_object_in_front_of_the_arm_is_kept(robot):
    """A box between the camera and the arm (behind the base, its image over the arm's) is not
    filtered away with the arm."""
    b = box("front", -0.22, 0.0, (0.10, 0.10, 0.35))
    p, _ = perceive_scene(make_scene([b]), robot, seed=2)
    m = p.instance_mask == 0
    assert p.report.obstacle_count == 1
    assert (m & p.robot_mask).sum() > 100  # it does cover the arm in the image
    assert abs(p.report.objects[0].position[0] + 0.22) < 0.04 and p.report.objects[0].zone == "outside"


def test_geometric_detector_never_sees_the_segmentation(robot, monkeypatch):
    calls = []
    original = CameraRenderer.render

    def spy(self, data, rgb=True, depth=True, segmentation=True):
        calls.append(segmentation)
        return original(self, data, rgb=rgb, depth=depth, segmentation=segmentation)

    monkeypatch.setattr(CameraRenderer, "render", spy)
    from robonav.perception.detectors.geometric import GeometricDetector

    seen = []
    orig_detect = GeometricDetector.detect

    def detect(self, frame):
        seen.append(frame.segmentation)
        return orig_detect(self, frame)

    monkeypatch.setattr(GeometricDetector, "detect", detect)
    p, _ = perceive_scene(make_scene([box("b", 0.5, 0.3, (0.15, 0.1, 0.1))]), robot, seed=0)
    assert p.report.obstacle_count == 1
    assert calls and not any(calls)          # no segmentation pass was rendered at all
    assert seen == [None]
    assert p.frame.segmentation is None      # the frame carries no simulator truth either


@pytest.mark.parametrize("detector", ["oracle"])
def test_oracle_uses_segmentation_but_geometry_from_noisy_depth(robot, detector):
    b = box("b", 0.5, -0.3, (0.16, 0.10, 0.12), yaw=0.3, label="cereal box")
    p_or, _ = perceive_scene(make_scene([b]), robot, seed=4, detector=detector)
    o = p_or.report.objects[0]
    assert o.label == "cereal box" and o.source == "oracle"
    p_noiseless, _ = perceive_scene(make_scene([b]), robot, seed=4, detector=detector, noise=False)
    assert o.position != p_noiseless.report.objects[0].position  # noise reaches the geometry


def test_each_thread_has_its_own_self_filter_renderer():
    """A renderer's EGL context belongs to the thread that renders: runs on two threads at once (the
    GUI's tabs) must not share one (sharing fails with EGL_BAD_ACCESS)."""
    import threading

    from robonav.perception.selffilter import self_filter

    here = self_filter()
    assert self_filter() is here
    other = []

    def in_thread():
        f = self_filter()
        other.append(f is not here and f.renderer is not here.renderer)
        # release the EGL context in the thread it is current in: freed later from the main
        # thread, it would unbind the main thread's renderer (EGL_BAD_ACCESS in later tests)
        f.renderer.close()

    t = threading.Thread(target=in_thread)
    t.start()
    t.join()
    assert other == [True]
    q = np.zeros(7)
    assert here.mask(q, np.zeros((480, 640), np.float32)).robot.any()   # this thread's renderer still renders


def test_flat_pixels_are_the_patch_not_the_floors_shading_or_stray_pixels():
    """The floor's colour model is its chromaticity: a grey checker floor under a brightness ramp
    and a dark shadow gives no flat pixel, a coloured 20 x 30 px patch is found whole, and single
    coloured pixels (colour at depth edges) are not kept."""
    from robonav.perception.flat import flat_pixels

    h, w = 120, 160
    yy, xx = np.mgrid[0:h, 0:w]
    grey = np.where(((yy // 20) + (xx // 20)) % 2 == 0, 150.0, 110.0) * (0.6 + 0.4 * xx / w)
    grey[60:90, 10:60] *= 0.45                                     # a shadow
    rgb = np.repeat(grey[..., None], 3, axis=2) * np.array([1.03, 1.0, 0.94])
    band = np.ones((h, w), bool)
    band[:10] = False                                             # not floor: never flagged
    assert not flat_pixels(rgb.astype(np.uint8), band).any()
    rgb[40:60, 100:130] = (200, 60, 160)                          # a magenta plate
    for v, u in ((20, 20), (100, 140), (70, 80)):
        rgb[v, u] = (40, 200, 60)                                 # stray pixels
    rgb[2:8, 2:8] = (40, 200, 60)                                 # coloured, but not in the band
    flat = flat_pixels(rgb.astype(np.uint8), band)
    patch = np.zeros((h, w), bool)
    patch[40:60, 100:130] = True
    assert (flat == patch).all()
