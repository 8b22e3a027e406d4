"""The volumetric belief fused over views: unknown space covers what the camera cannot see, the
robot's own space is never an obstacle, views fuse, object shadows count by policy."""

from __future__ import annotations

import numpy as np

from robonav.perception.occupancy import FREE, UNKNOWN
from robonav.perception.robot_volume import RobotVolume
from robonav.perception.scene_map import SceneMap
from robonav.planning.scene import build_planning_scene
from robonav.world.primitives import primitive_sdf
from robonav.world.scenarios import generate_scenario
from robonav.world.scene import parse_scene
from robonav.world.simulator import SimWorld


def _covered(prims, points, inflation_m: float = 0.0) -> np.ndarray:
    """Points inside the obstacles, each grown by ``inflation_m`` plus its uncertainty."""
    pts = np.asarray(points, dtype=float)
    d = np.min(np.stack([p.signed_distance(pts) - p.uncertainty_m for p in prims]), axis=0)
    return d <= inflation_m


#: A pose of the real-geometry arm (4 cm or more from every object of S3 seed 0) whose forearm and
#: gripper hide the cup o2 from the camera: no pixel of it is seen (the thinner mesh-fitted arm
#: no longer hides the cereal box at home that this test used before).
HIDING_Q = (-0.561, 0.837, 2.949, -2.19, 0.027, 1.51, 1.41)


def test_object_hidden_by_the_arm_lies_in_unknown_space(robot):
    """S3 seed 0, the arm between the camera and the cup: the cup is invisible to the detector; the
    belief (objects, occupied and unknown boxes, grown by the 2 cm margin floor) covers its whole
    volume, and the arm's configuration is valid against it."""
    from robonav.sensing.render import CameraRenderer

    scene = generate_scenario("S3", 0)
    world = SimWorld(scene)
    q = np.array(HIDING_Q)
    world.reset(q)
    hidden = next(o for o in scene.objects if o.id == "o2")
    assert not (CameraRenderer(world.model).render(world.data, rgb=False).segmentation == world.object_geom["o2"]).any()
    m = SceneMap(robot)
    p = m.perceive_world(world, q, scene.goals[0], seed=1)
    assert all(np.linalg.norm(np.asarray(d.position[:2]) - hidden.position[:2]) > 0.06 for d in p.primitives)
    rng = np.random.default_rng(0)
    from robonav.bench.perception_eval import sample_volume

    pts = sample_volume(hidden, 400, rng)
    assert _covered(m.obstacles, pts, 0.02).mean() >= 0.995
    assert len(m.obstacles) == len(m.planned_objects) + len(m.occupied) + len(m.unknown)
    ps = build_planning_scene(m.obstacles)
    assert ps.is_valid(q), ps.violations(q)


def test_free_space_seen_and_the_robot_volume_free(robot):
    empty = parse_scene('{"format": "robonav-scene/1", "name": "empty"}')
    world = SimWorld(empty)
    world.reset(robot.retract)
    m = SceneMap(robot)
    p = m.perceive_world(world, robot.retract, None, seed=2)
    g = p.grid
    # the open front of the workspace, far from the retracted arm: free above the floor
    assert (g.label_at(np.array([[0.6, 0.4, z] for z in (0.03, 0.1, 0.3)])) == FREE).all()
    # nothing is occupied in an empty scene; every cell inside the robot is free
    assert g.count(1) == 0
    vol = RobotVolume(robot, robot.retract)
    inside = g.centres()[vol.sdf(g.centres()) <= 0.0]
    assert len(inside) > 50 and (g.label_at(inside) == FREE).all()
    for b in m.unknown:   # no unknown box reaches into the robot
        assert vol.sdf(np.array([b.centroid]))[0] > 0.0
        assert build_planning_scene([b]).distances(robot.retract)[b.id] > 0.0


def test_second_view_reveals_and_fuses(robot):
    scene = generate_scenario("S3", 0)
    world = SimWorld(scene)
    world.reset(robot.home)
    m = SceneMap(robot)
    m.perceive_world(world, robot.home, None, seed=1)
    before = m.summary()["unknown_volume_m3"]
    first = m.occupancy.grid.labels.copy()
    hidden = next(o for o in scene.objects if o.id == "o4")
    q2 = robot.home.copy()
    q2[0] += 1.2                  # swing the arm aside and look again
    world.reset(q2)
    m.perceive_world(world, q2, None, seed=2)
    assert m.summary()["views"] == 2 and m.occupancy.views == 2
    assert m.summary()["unknown_volume_m3"] < before - 0.01
    assert any(np.linalg.norm(np.asarray(d.position[:2]) - hidden.position[:2]) < 0.06 for d in m.objects)
    # fusion: what the first view could not see and the second saw is known now; nothing the
    # first view saw free became unknown
    second = m.occupancy.grid.labels
    assert np.count_nonzero((first == UNKNOWN) & (second == FREE)) > 2000
    assert np.count_nonzero((first == FREE) & (second == UNKNOWN)) == 0


def test_object_shadows_count_unless_the_policy_is_robot_only(robot):
    """A tall box casts a shadow no view of the fixed camera reveals: unknown, planned around by
    default; the ``robot`` policy keeps only what the arm hid."""
    scene = parse_scene('{"format": "robonav-scene/1", "name": "tall box", "objects": [{"id": "b", "label": "box", '
                        '"shape": "box", "position": [0.55, -0.35, 0.0], "size": [0.12, 0.12, 0.30], "yaw": 0.0}]}')
    world = SimWorld(scene)
    world.reset(robot.retract)
    strict, robot_only = SceneMap(robot), SceneMap(robot, shadows="robot")
    strict.perceive_world(world, robot.retract, None, seed=3)
    robot_only.perceive_world(world, robot.retract, None, seed=3)
    behind = np.array([[0.70, -0.40, 0.04], [0.68, -0.38, 0.08]])   # beyond the box as seen from the camera
    assert (strict.occupancy.grid.label_at(behind) == UNKNOWN).all()
    assert _covered(strict.unknown, behind).all()
    assert not _covered(robot_only.unknown, behind).any()


def test_an_object_the_tracker_saw_move_is_forgotten_not_kept(robot):
    """A box perceived at A, then moved to B (the tracker saw it go): forgotten, its old cells are
    unknown until the next view, which sees A free and the box at B; nothing of it stays at A.
    Without the forgetting, the map's evidence at A (hit in the first view, one miss since) still
    holds the box there beside its new place (about 30 occupied boxes)."""
    def world_with_box_at(xy):
        scene = parse_scene('{"format": "robonav-scene/1", "name": "mover", "objects": [{"id": "b", "label": "box", '
                            f'"shape": "box", "position": [{xy[0]}, {xy[1]}, 0.0], "size": [0.10, 0.10, 0.20]}}]}}')
        w = SimWorld(scene)
        w.reset(robot.home)
        return w

    A, B = (0.45, 0.35), (0.45, -0.05)
    at_a = lambda objs: [o for o in objs if np.linalg.norm(np.asarray(o.centroid[:2]) - A) < 0.08]   # noqa: E731
    results = {}
    for forget in (True, False):
        m = SceneMap(robot)
        p1 = m.perceive_world(world_with_box_at(A), robot.home, None, seed=1)
        box = next(o for o in p1.primitives if o.kind == "object")
        inside = np.array([box.centroid + d for d in ((0, 0, 0), (0.02, 0.02, 0.05), (-0.02, -0.02, -0.05))])
        if forget:
            assert m.forget({box.id, "not-an-id"}) == [box.id] and box.id not in [o.id for o in m.objects]
            assert (m.occupancy.grid.label_at(inside) == UNKNOWN).all()
        m.perceive_world(world_with_box_at(B), robot.home, None, seed=2)
        assert any(np.linalg.norm(np.asarray(o.centroid[:2]) - B) < 0.06 for o in m.objects)
        results[forget] = at_a(m.objects) + at_a(m.occupied)
    assert results[True] == []
    assert results[False], "the case the forgetting is for: without it the old place still holds the box"


def test_a_shelf_is_planned_as_the_maps_cells_not_as_one_box(robot):
    """SHELF seed 0: the shelf (two sides, a board, a can on it, a box under it) is fitted as one box
    that is mostly space the map saw free: it stays in the report but planning avoids the map's
    cells instead. The belief still covers every true part of it (grown by the 2 cm floor), the
    seen-free gap the box enclosed is free again, and a solid box of the same scene stays a
    primitive."""
    from robonav.bench.perception_eval import sample_volume
    from robonav.perception.belief import hollow

    scene = generate_scenario("SHELF", 0)
    world = SimWorld(scene)
    q = scene.start_q(robot)
    world.reset(q)
    m = SceneMap(robot)
    p = m.perceive_world(world, q, scene.goals[9], seed=0)
    grid = m.occupancy.grid
    shelf_parts = [o for o in scene.objects if o.id in ("o1", "o2", "o3", "o4", "o5")]
    board = next(t for t in shelf_parts if t.id == "o3")
    board_centre = np.asarray(board.position) + (0.0, 0.0, 0.01)
    enclosing = [o for o in m.objects if o.signed_distance(board_centre[None])[0] < 0.0]
    assert enclosing and all(hollow(grid, o, p.frame, p.robot_mask) for o in enclosing)
    assert {o.id for o in m.hollow} == {o.id for o in enclosing}
    assert not {o.id for o in m.hollow} & {o.id for o in m.obstacles}
    assert {o.id for o in m.hollow} <= {o.id for o in p.report.objects}          # still reported
    assert any(o.kind == "object" and o.shape == "box" and hollow(grid, o, p.frame, p.robot_mask) is False
               for o in m.planned_objects)
    rng = np.random.default_rng(0)
    for part in shelf_parts:
        assert _covered(m.obstacles, sample_volume(part, 400, rng), 0.02).mean() >= 0.995, part.id
    gap = grid.centres(grid.labels == FREE)
    in_box = np.min(np.stack([o.signed_distance(gap) for o in enclosing]), axis=0) < -0.03
    assert in_box.sum() > 20
    assert not _covered(m.obstacles, gap[in_box], 0.0).all()


def test_a_flat_plate_below_the_floor_band_is_seen_by_its_colour(robot, monkeypatch):
    """A 1 cm plate lying on the floor is within the floor's noise band: the depth image cannot
    tell it from the floor, no object is reported, and without its colour the map would carve its
    cells free. Its colour against the floor's puts it in the map's lowest layer: the belief covers
    it (grown by the 2 cm floor), and the empty floor around it gains no occupied box."""
    import robonav.perception.pipeline as pipeline
    from robonav.bench.perception_eval import sample_volume
    from perception_helpers import box, make_scene

    plate = box("o1", 0.50, 0.25, (0.14, 0.10, 0.010), yaw=0.3, label="plate")
    scene = make_scene([plate], "flat_plate")
    samples = sample_volume(plate, 400, np.random.default_rng(0))

    def belief(flat: bool) -> SceneMap:
        monkeypatch.setattr(pipeline, "FLAT_OBJECTS", flat)
        world = SimWorld(scene)
        world.reset(robot.home)
        m = SceneMap(robot)
        m.perceive_world(world, robot.home, (0.36, 0.64, 0.10), seed=0)
        assert not any(o.signed_distance(samples).min() < 0.02 for o in m.objects)   # not detected
        return m

    seen = belief(True)
    assert seen.occupied and _covered(seen.obstacles, samples, 0.02).mean() >= 0.995
    # every occupied box is the plate's (within a cell of it), none on the empty floor
    centres = np.array([np.asarray(b.position) + (0.0, 0.0, b.height / 2) for b in seen.occupied])
    assert (primitive_sdf(centres, "box", plate.position, plate.size, plate.yaw) < 0.03).all()
    assert _covered(belief(False).obstacles, samples, 0.02).mean() < 0.5


#: GAPS seed 2, after the viewpoint move of goal #1: the forearm crosses the 37 cm box o4 in the
#: image, between its top and its foot.
ACROSS_Q = (1.26, -0.69, 3.56, 1.24, 0.09, 1.25, -0.01)


def test_a_box_the_arm_cuts_in_two_stays_one_object(robot):
    """The arm across a tall box splits it into two segments: the top is the box seen before, and
    the foot, fitted alone, would be completed into a block of the unseen space behind it (24 cm
    deep for a 10 cm box) that stands beside the goal. The foot's points lie inside the box's
    estimate, so it is a piece of it: one object is planned there, fitted to the box, and the
    belief still covers the whole box."""
    from robonav.bench.perception_eval import sample_volume

    scene = generate_scenario("GAPS", 2)
    box4 = next(o for o in scene.objects if o.id == "o4")
    world = SimWorld(scene)
    q0 = scene.start_q(robot)
    world.reset(q0)
    m = SceneMap(robot)
    m.perceive_world(world, q0, scene.goals[1], seed=0)
    q = np.array(ACROSS_Q)
    world.reset(q)
    p = m.perceive_world(world, q, scene.goals[1], seed=1)
    near = [d for d in p.primitives if np.linalg.norm(np.asarray(d.position[:2]) - box4.position[:2]) < 0.1]
    assert len(near) >= 2                                   # the view sees the box as two segments
    planned = [o for o in m.planned_objects if np.linalg.norm(np.asarray(o.position[:2]) - box4.position[:2]) < 0.1]
    assert len(planned) == 1
    corners = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (0.0, 1.0)]) * box4.size
    c, s = np.cos(box4.yaw), np.sin(box4.yaw)
    true_corners = corners @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + box4.position
    assert np.max(np.abs(planned[0].signed_distance(true_corners))) < 0.02
    pts = sample_volume(box4, 400, np.random.default_rng(0))
    assert _covered(m.obstacles, pts, 0.02).mean() >= 0.995


#: MANY seed 4, the viewpoint move of goal #11: the arm lies low over the objects at y 0.1-0.7 m.
OVER_Q = (0.94, -1.14, 1.66, -1.22, 2.23, 1.57, 0.69)


def test_an_arm_over_small_objects_does_not_merge_them_into_one(robot):
    """With the arm lying over a field of small objects, many of their segments border the arm in
    the image and their tops are at about the same height, so the occlusion repair would merge
    them pair by pair into one box of 0.4 x 0.7 m next to the arm (the run was then held inside
    that box's inflation zone). The first view saw the floor between them: the map keeps them
    apart (a pair whose floor between them no view saw may still become one envelope), and the
    belief still covers them all."""
    from robonav.bench.perception_eval import sample_volume

    scene = generate_scenario("MANY", 4)
    world = SimWorld(scene)
    q0 = scene.start_q(robot)
    world.reset(q0)
    m = SceneMap(robot)
    goal = scene.goals[11]
    m.perceive_world(world, q0, goal, seed=0)
    q = np.array(OVER_Q)
    world.reset(q)
    m.perceive_world(world, q, goal, seed=1)
    region = [o for o in m.planned_objects if 0.0 < o.position[0] < 0.4 and 0.0 < o.position[1] < 0.75]
    assert len(region) >= 8                                 # 12 true objects there, a few seen as pairs
    for o in region:
        assert max(o.dims[:2]) < 0.4, (o.id, o.dims)        # (the chain of merges: 0.53-0.69 m)
    truths = [t for t in scene.objects if 0.0 < t.position[0] < 0.4 and 0.0 < t.position[1] < 0.75]
    rng = np.random.default_rng(0)
    for t in truths:
        assert _covered(m.obstacles, sample_volume(t, 200, rng), 0.02).mean() >= 0.995, t.id
