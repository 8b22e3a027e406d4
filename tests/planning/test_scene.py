"""Planning scene: exact clearances, inflation, the lever-arm bound."""

import mujoco
import numpy as np
import pytest
from planning_helpers import IndependentClearance, kinematics, robot, scene_of

from robonav.limits import DEFAULT_LIMITS
from robonav.planning import LOOKAHEAD_M, SafetyMargins, build_planning_scene
from robonav.world.primitives import Primitive, primitives_from_scene
from robonav.world.scenarios import generate_scenario


@pytest.fixture(scope="module")
def s4():
    sc = generate_scenario("S4", 0)
    prims = primitives_from_scene(sc)
    return sc, prims, build_planning_scene(prims, robot(), SafetyMargins(0.03))


def test_reported_slack_is_the_exact_distance_minus_sigma(s4):
    """Every pair within the look-ahead is reported with its exact distance (box-box and
    cylinder pairs included, via proxies + GJK), checked against the test's own distances."""
    sc, prims, ps = s4
    ind = IndependentClearance(sc)
    rng = np.random.default_rng(1)
    r = robot()
    # configurations among the objects: IK to points above random objects, perturbed
    seeds = []
    for o in sc.objects:
        res = kinematics().ik(np.asarray(o.position) + np.array([0, 0, 0.12 + 0.1 * rng.random()]), start=r.home,
                              n_seeds=2, max_solutions=1, rng=rng)
        seeds.extend(res.solutions)
    assert seeds
    configs = [np.clip(seeds[k % len(seeds)] + rng.normal(scale=0.15, size=7), r.q_lower, r.q_upper)
               for k in range(300)]
    n_close = 0
    for q in configs:
        ev = ps.evaluate(q)
        truth = ind.at(q)
        for i, o in enumerate(ps.obstacles):
            true_slack = truth[o.id] - o.sigma_m
            rep = [s for s, ob in zip(*ev[::2]) if ob == i] if ev is not None else []
            if true_slack < LOOKAHEAD_M - 1e-9:
                n_close += 1
                assert rep, f"pair with {o.id} at slack {true_slack:.4f} not reported"
                assert min(rep) == pytest.approx(true_slack, abs=1e-6)
            else:
                assert not rep or min(rep) >= LOOKAHEAD_M - 1e-6
    assert n_close > 50


def test_inflation_terms_and_floor():
    p = Primitive(id="a", label="cup", shape="cylinder", position=np.zeros(3), dims=(0.04, 0.1),
                  zone="critical", uncertainty_m=0.01, velocity=np.array([0.1, 0.0, 0.0]))
    m = SafetyMargins(d_safe_m=0.005, uncertainty_gain=1.0, moving_horizon_s=1.0)
    t = m.breakdown(p)
    assert t["d_safe"] == DEFAULT_LIMITS.margin_floor_m          # raised to the floor
    assert t["uncertainty"] == pytest.approx(0.01)
    assert t["zone"] > 0
    assert t["moving"] == pytest.approx(0.1)
    assert m.sigma(p) == pytest.approx(sum(v for k, v in t.items() if k != "sigma"))
    ps = build_planning_scene([p], robot(), m)
    assert ps.sigmas["a"] == pytest.approx(m.sigma(p))
    with pytest.raises(ValueError):
        SafetyMargins(d_safe_m=float("nan"))


def test_validity_requires_sigma_not_just_no_contact():
    """A configuration 1 cm from an obstacle is valid with d_safe 0.5 cm (floor 2 cm: invalid)
    and the violation names the obstacle."""
    r = robot()
    base = build_planning_scene([], r)
    tcp = base.tcp_position(r.home)
    # a sphere just below the tool, 1.0 cm clear of the robot at home (lifted until it is: the
    # 2F-85's fitted boxes are turned, so the distance is not linear in the lift)
    lift = 0.0
    for _ in range(20):
        ball = Primitive(id="ball", label="ball", shape="sphere", position=np.array([tcp[0], tcp[1], lift]),
                         dims=(0.05,))
        d = build_planning_scene([ball], r).distances(r.home)["ball"]
        if abs(d - 0.01) < 1e-7:
            break
        lift += d - 0.01
    ps = build_planning_scene([ball], r, SafetyMargins(0.005))
    assert ps.distances(r.home)["ball"] == pytest.approx(0.01, abs=1e-6)
    assert not ps.is_valid(r.home)
    assert ps.violations(r.home)[0][0] == "ball"
    assert ps.clearance(r.home) == pytest.approx(0.01 - DEFAULT_LIMITS.margin_floor_m, abs=1e-6)


def test_floor_requirement():
    r = robot()
    ps = build_planning_scene([], r)
    q = r.home.copy()
    assert ps.is_valid(q)
    # bend the shoulder forward until the gripper reaches the floor: invalid before contact
    found = False
    for a in np.linspace(0.26, 2.2, 200):
        q[1] = a
        d = ps.distances(q)["floor"]
        if d < DEFAULT_LIMITS.floor_clearance_m:
            assert not ps.is_valid(q)
            found = True
            break
        assert ps.is_valid(q) or ps.violations(q)[0][0] == "self"
    assert found


def test_lever_arm_bound_covers_the_motion_of_every_robot_point():
    """sum_j R[j, k] |dq_j| bounds the travel of every corner of every robot geom of link k
    (measured by the test on a dense subdivision of random segments)."""
    r = robot()
    ps = build_planning_scene([], r)
    m, d = ps.model, ps.data
    R = ps.levers.R
    rng = np.random.default_rng(3)
    geoms = list(ps.robot_geoms)

    def points(q):
        d.qpos[:7] = q
        mujoco.mj_kinematics(m, d)
        pts = []
        for g in geoms:
            c, M, s = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                offs = [np.array([a, b, e]) * s for a in (-1, 1) for b in (-1, 1) for e in (-1, 1)]
            else:  # capsule / cylinder: segment end points pushed out by the radius on 6 sides
                h = s[1]
                offs = [np.array([0, 0, z]) + rad for z in (-h, h)
                        for rad in (np.array([s[0], 0, 0]), np.array([-s[0], 0, 0]), np.array([0, s[0], 0]),
                                    np.array([0, -s[0], 0]), np.array([0, 0, s[0] * np.sign(z or 1)]))]
            pts.append(np.array([c + M @ o for o in offs]))
        return pts

    for _ in range(20):
        qa = rng.uniform(r.q_lower * 0.7, r.q_upper * 0.7)
        qb = qa + rng.normal(scale=0.4, size=7)
        qb = np.clip(qb, r.q_lower, r.q_upper)
        travel = [np.zeros(len(p)) for p in points(qa)]
        prev = points(qa)
        for s in np.linspace(0, 1, 200)[1:]:
            cur = points(qa + s * (qb - qa))
            for i in range(len(geoms)):
                travel[i] += np.linalg.norm(cur[i] - prev[i], axis=1)
            prev = cur
        for i, g in enumerate(geoms):
            k = int(ps.levers.body_link[m.geom_bodyid[g]])
            bound = float(sum(R[j, k] * abs(qb[j - 1] - qa[j - 1]) for j in range(1, k + 1)))
            assert travel[i].max() <= bound + 1e-9


def test_moving_obstacle_update_changes_sigma_and_pose():
    r = robot()
    p = Primitive(id="m", label="box", shape="box", position=np.array([0.5, 0.5, 0.0]), dims=(0.1, 0.1, 0.1))
    ps = build_planning_scene([p], r, SafetyMargins(0.02, moving_horizon_s=1.0))
    s0 = ps.sigmas["m"]
    from dataclasses import replace

    ps.update_obstacles([replace(p, position=np.array([0.5, 0.3, 0.0]), velocity=np.array([0.0, -0.1, 0.0]))])
    assert ps.sigmas["m"] == pytest.approx(s0 + 0.1)
    ind = IndependentClearance(scene_of([replace(p, position=np.array([0.5, 0.3, 0.0]))]))
    assert ps.distances(r.home)["m"] == pytest.approx(ind.at(r.home)["m"], abs=1e-9)


def test_an_escapes_relaxation_survives_an_obstacle_update():
    """An escape lowers the requirement of the obstacle the arm is already inside; an update that
    changes another obstacle's sigma (a tracked mover's speed) must not restore it mid-escape (it
    did: every escape out of a held track's inflation was stopped at the first tracker update)."""
    from dataclasses import replace

    r = robot()
    q = r.home
    # a tall post beside the tool, moved until home is 1 cm from it (inside its 2 cm inflation)
    post = Primitive(id="post", label="box", shape="box", position=np.zeros(3), dims=(0.1, 0.1, 1.0))
    tcp = build_planning_scene([post], r, SafetyMargins(0.02)).tcp_position(q)
    gap = 0.10
    for _ in range(4):
        post = replace(post, position=np.array([tcp[0] + 0.05 + gap, tcp[1], 0.0]))
        d = build_planning_scene([post], r, SafetyMargins(0.02)).distances(q)["post"]
        gap -= d - 0.01
    mover = Primitive(id="mover", label="box", shape="box", position=np.array([0.5, -0.6, 0.0]), dims=(0.1, 0.1, 0.1))
    ps = build_planning_scene([post, mover], r, SafetyMargins(0.02, moving_horizon_s=1.0))
    d = ps.distances(q)["post"]
    assert 0.005 < d < ps.sigmas["post"]
    assert not ps.is_valid(q)
    ps.relax({0: d - 0.001})
    assert ps.is_valid(q)
    ps.update_obstacles([replace(mover, velocity=np.array([0.0, 0.1, 0.0]))])
    assert ps.sigmas["mover"] > 0.02
    assert ps.is_valid(q), "the update restored the relaxed obstacle's full inflation"
    ps.relax(None)
    assert not ps.is_valid(q)


def test_a_cylinder_resized_by_an_update_checks_like_one_built_at_that_size():
    """A tracker's reserved cylinder takes the size of the object it follows through
    ``update_obstacles``. Every check then agrees with a scene built at that size, the broad phase
    included: before its bounding box moved with the size, a grown cylinder's new part was never
    reported (14 of 3000 random configurations inside it were valid). A box cannot change size."""
    from dataclasses import replace

    r = robot()
    rng = np.random.default_rng(7)
    cyl = Primitive(id="slot", label="tracked object", shape="cylinder", position=np.array([0.45, 0.1, 0.0]),
                    dims=(0.05, 0.2))
    box = Primitive(id="b", label="box", shape="box", position=np.array([0.3, -0.4, 0.0]), dims=(0.1, 0.1, 0.2))
    ps = build_planning_scene([cyl, box], r, SafetyMargins(0.02))
    for dims in [(0.2, 0.9), (0.35, 2.0), (0.03, 0.1), (0.05, 0.2)]:
        sized = replace(cyl, dims=dims)
        ps.update_obstacles([sized])
        built = build_planning_scene([sized, box], r, SafetyMargins(0.02))
        inside = 0
        for q in rng.uniform(r.q_lower, r.q_upper, size=(800, 7)):
            valid = built.is_valid(q)
            inside += not valid
            assert ps.is_valid(q) == valid and ps.quick_violation(q) == built.quick_violation(q)
            assert ps.clearance(q) == pytest.approx(built.clearance(q), abs=1e-9)
        assert inside > 50     # the size matters in the sample
    with pytest.raises(ValueError, match="size of a box"):
        ps.update_obstacles([replace(box, dims=(0.2, 0.1, 0.2))])


def test_the_execution_hysteresis_lowers_only_a_tracked_obstacles_moving_term():
    """``set_hysteresis(d)``: a tracked obstacle's requirement is lower by d, at most by its moving
    term (v H / 2 + k sigma); an untracked obstacle, the floor and the perception terms keep theirs;
    0 restores the full inflation."""
    from dataclasses import replace

    r = robot()
    q = r.home
    tcp = build_planning_scene([], r, SafetyMargins(0.02)).tcp_position(q)
    post = Primitive(id="post", label="box", shape="box", position=np.array([tcp[0] + 0.12, tcp[1], 0.0]),
                     dims=(0.1, 0.1, 1.0))
    slow = replace(post, id="slow", position=np.array([tcp[0] - 0.3, tcp[1] + 0.5, 0.0]), track_std_m=0.002)
    fast = replace(post, id="fast", position=np.array([tcp[0] - 0.3, tcp[1] - 0.5, 0.0]), track_std_m=0.01,
                   velocity=np.array([0.1, 0.0, 0.0]))
    ps = build_planning_scene([post, slow, fast], r, SafetyMargins(0.02, moving_horizon_s=1.0))
    d = ps.distances(q)
    full = {k: d[k] - ps.sigmas[k] for k in ("post", "slow", "fast")}

    ps.set_hysteresis(0.01)
    req = {o.id: ps._requirement(o) for o in ps.obstacles}
    assert req["post"] == pytest.approx(ps.sigmas["post"])                  # not tracked
    assert req["slow"] == pytest.approx(ps.sigmas["slow"] - 2 * 0.002)     # its moving term only: 2 sigma
    assert req["fast"] == pytest.approx(ps.sigmas["fast"] - 0.01)
    assert min(req.values()) >= DEFAULT_LIMITS.margin_floor_m
    assert ps.clearance(q) == pytest.approx(min(full.values()), abs=1e-9)   # the post is the nearest
    ps.set_hysteresis(0.0)
    assert all(ps._requirement(o) == o.sigma_m for o in ps.obstacles)
    with pytest.raises(ValueError, match="hysteresis"):
        ps.set_hysteresis(-0.01)
