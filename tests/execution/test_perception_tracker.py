"""The camera-based moving-obstacle tracker: it recovers a known mover's position and velocity
from depth frames alone, reports nothing moving in a static scene, and the arm crossing a seeded
intruder's path under it makes no contact (a stop, holds while the tracker runs, replans)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from planning_helpers import robot
from tpem_helpers import fresh, independent_min_clearance, intruder_scene, make_scene, request, truth_prims

from robonav.execution import PerceptionTracker
from robonav.execution.perception_tracker import CONFIRM_HITS, Track
from robonav.world.primitives import Primitive
from robonav.world.scene import BoxObject, Motion

RATE_HZ = 10.0
SPEED = (0.0, 0.10, 0.0)


def _mover_scene():
    # in full view of the camera the whole time (the arm at home hides none of its path)
    box = BoxObject(id="mover", label="tote", shape="box", position=(0.45, -0.62, 0.0), size=(0.16, 0.14, 0.12),
                    motion=Motion(velocity=SPEED, start_s=0.2, stop_s=6.0))
    still = BoxObject(id="still", label="box", shape="box", position=(0.35, 0.45, 0.0), size=(0.12, 0.12, 0.15))
    return make_scene("mover", [box, still])


def _watch(sc, duration_s: float, perceived=lambda prims: prims):
    """Hold the arm at home for ``duration_s`` [s], updating a perception tracker at RATE_HZ; the
    tracker is given the scene's true objects at t = 0 as the perceived scene (the static map),
    passed through ``perceived``."""
    world, _ = fresh(sc)
    tracker = PerceptionTracker(world, perceived(truth_prims(sc, world)), rate_hz=RATE_HZ, seed=3)
    q = robot().home
    every = int(round(1.0 / (RATE_HZ * world.model.opt.timestep)))
    log = []
    for k in range(1, int(round(duration_s / world.model.opt.timestep)) + 1):
        world.step(q, np.zeros(7))
        if k % every == 0:
            tracker.update()
            log.append((world.t_exec, {p.id: p for p in tracker.tracked()}))
    return world, tracker, log


@pytest.fixture(scope="module")
def mover_run():
    return _watch(_mover_scene(), 3.0)


def test_tracker_recovers_a_known_movers_position_and_velocity(mover_run):
    world, tracker, log = mover_run
    obj = world.scene.objects[0]
    late = [(t, p["mover"]) for t, p in log if t >= 1.5 and "mover" in p]
    assert len(late) >= 10, "the mover was not tracked through the last 1.5 s"
    H = tracker.horizon_s
    pos_err, vel_err = [], []
    for t, p in late:
        v = np.asarray(p.velocity)
        est = np.asarray(p.position)[:2] - 0.5 * H * v[:2]     # undo the sweep-centre shift
        pos_err.append(float(np.linalg.norm(est - obj.position_at(t)[:2])))
        vel_err.append(float(np.linalg.norm(v[:2] - np.asarray(SPEED[:2]))))
        assert 0.0 < p.track_std_m < 0.10    # 1-sigma at the 1 s horizon (white-acceleration model)
    assert np.median(pos_err) < 0.01 and np.max(pos_err) < 0.03, np.round(pos_err, 3)
    assert np.median(vel_err) < 0.02 and np.max(vel_err) < 0.04, np.round(vel_err, 3)
    # the static box is never made a mover, and no other object appears
    assert all(set(p) <= {"mover"} | set(tracker.slot_ids) for _, p in log)
    moved_slots = [pid for _, p in log for pid, q in p.items() if pid in tracker.slot_ids and q.position[0] < 10]
    assert not moved_slots, moved_slots


def test_a_static_scene_shows_no_moving_obstacle():
    still = BoxObject(id="still", label="box", shape="box", position=(0.45, 0.2, 0.0), size=(0.12, 0.12, 0.15))
    world, tracker, log = _watch(make_scene("static", [still]), 1.0)
    assert not tracker.state.tracks
    assert all(np.linalg.norm(p.velocity) == 0.0 for _, ps in log for p in ps.values())


def test_crossing_intruder_under_the_perception_tracker_makes_no_contact():
    # safety only: under the camera's estimates the replans after the stop need not reach the goal
    # (the intruder comes to rest beside the stopped arm, which hides part of it)
    sc = intruder_scene()
    world, tpem = fresh(sc)
    req = request("RRTConnect", 0.5, 0.02, seed=0)
    outcomes = [tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), req)]
    for _ in range(3):
        if outcomes[-1].status == "reached":
            break
        outcomes.append(tpem.hold(truth_prims(sc, world), 1.0))
        outcomes.append(tpem.plan_and_execute(truth_prims(sc, world), sc.goal(0), req))
    assert outcomes[0].status == "stopped", "the intruder pushed into the path must stop the first motion"
    # what perception holds of the intruder is out of date: TPEM names it for the next view to forget
    assert tpem.moved_ids() == {"intruder"}
    for o in outcomes:
        assert not o.collided and not o.contacts, o.contacts
        if len(o.executed_q):
            assert o.min_true_clearance_m > 0.0
            assert independent_min_clearance(sc, o.executed_t, o.executed_q, every=25) > 0.0
    assert any(o.status == "reached" for o in outcomes[1::2]), "the holds ran to their end"


def test_a_belief_box_beside_a_mover_never_moves():
    # unknown space just beside the mover's path, the mover itself not perceived (it came later):
    # its cluster touches the box, yet space does not move (such a box was once linked like a
    # perceived object, and the mover dragged its inflation along)
    sc = _mover_scene()
    world, _ = fresh(sc)
    unknown = Primitive(id="u0", label="unknown space", shape="box", position=np.array([0.58, -0.45, 0.0]),
                        dims=(0.06, 0.10, 0.12), kind="unknown")
    seen = [p for p in truth_prims(sc, world) if p.id != "mover"]
    tracker = PerceptionTracker(world, seen + [unknown], rate_hz=RATE_HZ, seed=3)
    q = robot().home
    every = int(round(1.0 / (RATE_HZ * world.model.opt.timestep)))
    for k in range(1, int(round(2.5 / world.model.opt.timestep)) + 1):
        world.step(q, np.zeros(7))
        if k % every == 0:
            tracker.update()
            assert "u0" not in tracker.links
            u = next(p for p in tracker.primitives if p.id == "u0")
            assert np.allclose(u.position, unknown.position) and not np.any(u.velocity)
    assert any(tid for sid, tid in tracker.links.items() if sid in tracker.slot_ids), "the mover is tracked as a new object"


def test_a_track_seen_through_is_dropped_and_a_tracked_mover_is_not(mover_run):
    world, tracker, _ = mover_run
    st = tracker.state
    n_real = len(st.tracks)
    assert n_real >= 1
    # a track held at rest (unseen for longer than it may coast) on empty floor in full view
    t = float(world.t_exec)
    ghost = Track(st.next_id, np.array([0.45, 0.10, 0.0, 0.0]), np.diag([0.05 ** 2] * 2 + [0.1 ** 2] * 2), t,
                  hits=CONFIRM_HITS, last_seen=t - 2.0, radius_m=0.08, height_m=0.14)
    st.next_id += 1
    st.tracks.append(ghost)
    for _ in range(int(round(0.1 / world.model.opt.timestep))):
        world.step(robot().home, np.zeros(7))
    tracker.update()
    assert ghost not in st.tracks, "the camera sees the floor through the ghost track's volume"
    assert any(tr.link == "mover" for tr in st.tracks), "the mover's own track is kept"
    assert st.dropped and st.dropped[-1]["track"] == ghost.tid


def test_unseen_tracks_are_the_confirmed_ones_no_frame_measured_lately():
    """What an observe move may reveal: confirmed tracks unseen for MAX_COAST_S, by their planning ids."""
    from robonav.execution.perception_tracker import MAX_COAST_S, Track, TrackerState, unseen_tracks

    def track(tid, seen, hits=10, **kw):
        return Track(tid, np.array([0.5, -0.3, 0.0, 0.0]), np.eye(4) * 1e-4, t=5.0, hits=hits, last_seen=seen,
                     radius_m=0.10, height_m=0.16, **kw)

    st = TrackerState(rng=np.random.default_rng(0))
    st.tracks = [track(1, 5.0 - MAX_COAST_S - 0.5, slot=0), track(2, 4.9, link="p3"), track(3, 1.0, hits=1),
                 track(4, 2.0, link="p7")]
    out = unseen_tracks(st, 5.0)
    assert [p.id for p in out] == ["track:new1", "p7"]
    assert out[0].shape == "cylinder" and np.allclose(out[0].dims, (0.08, 0.14)) and np.allclose(out[0].position[:2], (0.5, -0.3))



def test_a_held_track_reacquired_far_away_gets_the_mean_velocity_not_a_jump():
    """A track unseen for longer than it may coast is held at rest with the covariance it had. When
    it is measured again 0.3 m from there 5 s later, the filter restarts there with the mean velocity
    (0.06 m/s) -- a Kalman update across the gap made one step's velocity of the whole distance --
    and while held its predicted uncertainty carries no velocity over the horizon (it is asserted at rest)."""
    from robonav.execution.perception_tracker import MAX_COAST_S, MEAS_STD_M, REACQUIRE_VEL_STD

    tr = Track(1, np.array([0.4, 0.8, 0.0, -0.06]), np.diag([0.01 ** 2] * 2 + [0.09 ** 2] * 2), t=3.0,
               hits=10, last_seen=3.0)
    tr.predict(3.0 + MAX_COAST_S + 0.2)
    assert tr.held and np.allclose(tr.x[2:], 0.0)
    pos_std = float(np.sqrt(max(tr.P[0, 0], tr.P[1, 1])))
    assert tr.std_at(1.0) == pytest.approx(pos_std, rel=1e-6)
    tr.predict(8.0)
    z = np.array([0.4, 0.5])
    tr.update(z)
    assert not tr.held and tr.last_seen == 8.0
    assert np.allclose(tr.x[:2], z)
    assert np.allclose(tr.x[2:], (0.0, -0.06), atol=1e-9)
    # the velocity's uncertainty is its own size (it may have stopped): 0.06 m/s, not a new track's 0.15
    assert np.allclose(np.sqrt(np.diag(tr.P)), (MEAS_STD_M, MEAS_STD_M, 0.06, 0.06))
    # re-measured where it was lost: at rest, with the least velocity uncertainty
    tr2 = Track(2, np.array([0.4, 0.8, 0.0, 0.0]), np.diag([0.05 ** 2] * 4), t=3.0, hits=10, last_seen=3.0)
    tr2.predict(8.0)
    tr2.update(np.array([0.401, 0.8]))
    assert np.hypot(*tr2.x[2:]) < 1e-3 and np.sqrt(tr2.P[2, 2]) == pytest.approx(REACQUIRE_VEL_STD)


def test_a_lost_track_is_not_tied_to_an_object_that_stood_still_all_along():
    """A held track's re-tie gate grows with how far its object could have gone (up to 0.5 m). An
    object the last call's frames held static is not the lost one turning up there: beyond
    ``RELINK_M`` it is not tied to the track (S5 seed 0 #0: a lost moving ball's track took a static
    ball 0.41 m away, which then "moved" at 5 cm/s). An object that did not stand there is tied."""
    from robonav.execution.perception_tracker import MAX_COAST_S, RELINK_M, TrackerState

    cup = BoxObject(id="cup", label="box", shape="box", position=(0.45, 0.30, 0.0), size=(0.10, 0.10, 0.12))
    sc = make_scene("lost", [cup])

    def tracker_after_loss(stood_still: bool):
        world, _ = fresh(sc)
        prims = truth_prims(sc, world)
        # a track of a like-sized object, lost 0.3 m from the cup for 6 s at 0.1 m/s
        held = Track(1, np.array([0.45, 0.0, 0.0, 0.0]), np.diag([0.03 ** 2] * 2 + [0.05 ** 2] * 2), t=5.0,
                     hits=10, last_seen=5.0 - MAX_COAST_S - 5.0, slot=0, radius_m=0.09, height_m=0.14,
                     lost_speed=0.1)
        st = TrackerState(rng=np.random.default_rng(0), tracks=[held], next_id=2)
        st.background = np.zeros((120, 160), np.float32)
        st.static_xy = np.array([[0.45, 0.30]]) if stood_still else np.zeros((0, 2))
        world.t_exec = 5.0
        PerceptionTracker(world, prims, rate_hz=RATE_HZ, state=st)
        return held

    assert np.hypot(0.0, 0.30) > RELINK_M
    assert tracker_after_loss(stood_still=True).link is None
    assert tracker_after_loss(stood_still=False).link == "cup"


def test_a_mover_coming_out_of_the_arms_shadow_is_its_held_track_and_its_slot_its_size():
    """A mover the arm hid is seen less and less, its track slows, then is held where it was lost.
    Seen again 0.36 m away 5 s later -- beyond the filter's gate, within how far it could have gone
    at its speed when lost plus its velocity uncertainty -- it is that track re-acquired, not a new
    track beside a ghost that the arm's own place keeps (S5 seed 3 #8: the ghost put the arm's start
    106 mm inside its inflation to the end of the episode). Its reserved cylinder has the track's
    size (radius and top plus 2 cm), not a fixed one; the unused slots stay parked."""
    from robonav.execution.perception_tracker import GATE_M, MAX_COAST_S, SLOT_PARK_DIMS, TrackerState, slot_id

    tote = BoxObject(id="tote", label="tote", shape="box", position=(0.45, -0.30, 0.0), size=(0.16, 0.14, 0.12))
    sc = make_scene("reappear", [tote])
    world, _ = fresh(sc)
    world.t_exec = 10.0
    held = Track(1, np.array([0.45, 0.05, 0.0, 0.0]), np.diag([0.03 ** 2] * 2 + [0.05 ** 2] * 2), t=10.0,
                 hits=40, last_seen=10.0 - MAX_COAST_S - 4.0, slot=0, radius_m=0.12, height_m=0.14, lost_speed=0.06)
    assert held.held and 0.35 > held.gate_m() > GATE_M
    st = TrackerState(rng=np.random.default_rng(0), tracks=[held], next_id=2)
    st.background = np.zeros((120, 160), np.float32)   # unknown: the static scene (nothing) decides
    tracker = PerceptionTracker(world, [], rate_hz=RATE_HZ, state=st)
    assert [tr.tid for tr in st.tracks] == [1], "the mover started a new track"
    assert held.last_seen == 10.0 and not held.held
    assert np.linalg.norm(held.x[:2] - (0.45, -0.30)) < 0.10
    assert held.x[3] < -0.03                           # it went -y while unseen
    prims = {p.id: p for p in tracker.primitives}
    slot = prims[slot_id(0)]
    assert slot.dims == (round(held.radius_m, 4), round(held.height_m, 4))
    assert 0.10 < slot.dims[0] < 0.2 and 0.12 < slot.dims[1] < 0.2
    assert all(prims[slot_id(i)].dims == SLOT_PARK_DIMS for i in (1, 2, 3))


def test_a_person_walking_in_gets_a_slot_as_tall_as_the_region_of_interest():
    """A person's top is above the camera's view (it sees up to about 0.7 m over the workspace):
    the visible points reach the image's top rows, so the slot's cylinder goes up to ``ROI_TOP_M``,
    not to the highest point seen; its radius is the fitted one (0.2 m person: under 0.3 m). The arm
    cuts the person in two in the image: one object, one track (the two pieces of its first frame
    made two tracks, the second coasting 20 cm ahead of the person)."""
    from robonav.execution.perception_tracker import ROI_TOP_M, slot_id
    from robonav.world.scene import CylinderObject

    person = CylinderObject(id="person", label="person", shape="cylinder", position=(0.85, 0.9, 0.0), radius=0.2,
                            height=1.7, motion=Motion(velocity=(0.0, -0.4, 0.0), start_s=0.0, stop_s=3.0))
    world, _ = fresh(make_scene("walker", [person]))
    tracker = PerceptionTracker(world, [], rate_hz=RATE_HZ, seed=3)    # never perceived: a new object
    every = int(round(1.0 / (RATE_HZ * world.model.opt.timestep)))
    for k in range(1, int(round(2.0 / world.model.opt.timestep)) + 1):
        world.step(robot().home, np.zeros(7))
        if k % every == 0:
            tracker.update()
    prims = {p.id: p for p in tracker.primitives}
    used = [prims[slot_id(tr.slot)] for tr in tracker.state.tracks if tr.slot is not None]
    assert len(used) == 1, [(tr.tid, tr.slot, tr.hits) for tr in tracker.state.tracks]
    r, h = used[0].dims
    assert h == pytest.approx(ROI_TOP_M) and 0.15 < r < 0.3
    truth = person.position_at(world.t_exec)[:2]
    assert np.linalg.norm(np.asarray(used[0].position)[:2] - truth) < 0.3


def _filtered(path: np.ndarray, seed: int = 0, noise_m: float = 0.01, dt: float = 0.1) -> tuple[Track, list[tuple]]:
    """A track fed ``path`` (N, 2) [m] measured every ``dt`` [s] with ``noise_m`` white noise: the
    track, and per step after the first (time, the track's position / velocity / std_at(1 s), the
    manoeuvring filter's alone: velocity, std at 1 s, its quiet-model probability)."""
    from robonav.execution.perception_tracker import VEL0_STD, _F

    rng = np.random.default_rng(seed)
    z0 = path[0] + rng.normal(0.0, noise_m, 2)
    tr = Track(1, np.array([z0[0], z0[1], 0.0, 0.0]), np.diag([noise_m ** 2] * 2 + [VEL0_STD ** 2] * 2), t=0.0, last_seen=0.0)
    out = []
    F = _F(1.0)
    for k in range(1, len(path)):
        tr.predict(k * dt)
        tr.update(path[k] + rng.normal(0.0, noise_m, 2))
        pos, vel, std = tr.estimate(1.0)
        std_a = float(np.sqrt(np.linalg.eigvalsh((F @ tr.P @ F.T)[:2, :2]).max()))
        out.append((k * dt, pos, vel, std, tr.x[2:].copy(), std_a, tr.mu_quiet))
    return tr, out


def test_the_two_model_filter_knows_a_still_object_better_and_sees_it_start():
    """The quiet model: an object at rest measured with 1 cm noise at 10 Hz is predicted a second
    ahead with about half the manoeuvring filter's uncertainty, its velocity nearer zero. Started at
    0.12 m/s, the mixture follows within 0.6 s as the manoeuvring filter does, and while the object
    glides on, the ball planning inflates it by (centre p + v H / 2, radius |v| H / 2 + 2 sigma)
    holds where it truly is over the next second in nearly every step."""
    n = 80
    still = np.tile([0.5, -0.3], (n, 1))
    for seed in range(5):
        rows = _filtered(still, seed)[1][30:]
        mix_std = np.median([r[3] for r in rows])
        agile_std = np.median([r[5] for r in rows])
        assert mix_std < 0.6 * agile_std, (mix_std, agile_std)
        assert np.median([np.hypot(*r[2]) for r in rows]) < np.median([np.hypot(*r[4]) for r in rows])
        assert np.median([np.hypot(*(r[1] - still[0])) for r in rows]) < 0.008
        assert np.median([r[6] for r in rows]) > 0.8
    start = 30
    moving = np.array([[0.5 + 0.012 * max(k - start, 0), -0.3] for k in range(n)])
    for seed in range(5):
        _, rows = _filtered(moving, seed)
        k = start + 6 - 1          # 0.6 s after the start (rows begin at step 1)
        t, pos, vel, std, vel_a, std_a, mu = rows[k]
        assert mu < 0.5 and abs(vel[0] - 0.12) < 0.05 and abs(vel_a[0] - 0.12) < 0.05, (mu, vel, vel_a)
    # gliding steadily at 6 cm/s: the inflated ball covers the true positions of the next second
    glide = np.array([[0.3 + 0.006 * k, -0.3] for k in range(n + 10)])
    covered = total = 0
    for seed in range(5):
        _, rows = _filtered(glide[:n], seed)
        for t, pos, vel, std, *_ in rows[20:]:
            k = int(round(t / 0.1))
            centre, radius = pos + 0.5 * vel, 0.5 * np.hypot(*vel) + 2.0 * std
            future = glide[k:k + 11]
            covered += int(np.all(np.linalg.norm(future - centre, axis=1) <= radius))
            total += 1
    assert covered / total > 0.95, covered / total


def test_a_still_object_the_arm_hides_is_held_with_the_quiet_models_uncertainty():
    """Watched at rest for 4 s, then hidden: after coasting the track is held at rest with the two
    models' mixture, not the manoeuvring filter's coasted uncertainty alone (S5 seed 2 #28: a tote
    the arm hid was held at sigma 7.9 cm and refused the goal beside it). The mixture still carries
    the manoeuvring model's share: about 3 cm here against its 4.7 cm."""
    from robonav.execution.perception_tracker import MAX_COAST_S, _F

    tr, _ = _filtered(np.tile([0.5, -0.3], (41, 1)), seed=1)
    coast = _F(MAX_COAST_S + 0.1)
    agile_coasted = float(np.sqrt(np.linalg.eigvalsh((coast @ tr.P @ coast.T)[:2, :2]).max()))
    for k in range(1, 16):
        tr.predict(4.0 + 0.1 * k)
    assert tr.held and np.allclose(tr.x[2:], 0.0) and np.allclose(tr.velocity, 0.0)
    assert tr.std_at(1.0) < 0.75 * agile_coasted, (tr.std_at(1.0), agile_coasted)
    assert np.hypot(*(tr.position - (0.5, -0.3))) < 0.02


def test_a_fit_to_a_box_top_alone_is_uncertain_where_it_stands_and_the_filter_barely_moves():
    """The shape fit's covariance (S5 seed 2 #28: a box at rest the arm left 5-7 pixels of, all on
    its top, was measured 3-10 cm off; trusted at 1 cm, the filter saw it move at 6-12 cm/s and
    stopped two motions). Points on two side faces pin the box down to millimetres; points on its top
    face alone leave where it stands open (the fit's sigma beyond 5 cm), and a track fed such a
    measurement 8 cm off moves by less than a centimetre; re-acquired from it, a held track's
    position sigma is at most its footprint radius."""
    from robonav.execution.perception_tracker import fit_translation

    box = Primitive(id="p0", label="box", shape="box", position=np.array([0.5, 0.0, 0.0]), dims=(0.12, 0.12, 0.12),
                    zone="inside")
    rng = np.random.default_rng(3)
    u, h = rng.uniform(-0.05, 0.05, 40), rng.uniform(0.01, 0.11, 40)
    sides = np.concatenate([np.column_stack([np.full(20, 0.44), u[:20], h[:20]]),           # its -x face
                            np.column_stack([0.5 + u[20:], np.full(20, -0.06), h[20:]])])   # its -y face
    xy, cov = fit_translation(box, sides + rng.normal(0, 0.002, sides.shape), np.array([0.52, 0.02]))
    assert np.hypot(*(xy - (0.5, 0.0))) < 0.005
    assert np.sqrt(np.linalg.eigvalsh(cov).max()) < 0.005
    top = np.column_stack([0.5 + rng.uniform(-0.02, 0.02, 7), rng.uniform(-0.02, 0.02, 7), np.full(7, 0.12)])
    fit = fit_translation(box, top, np.array([0.58, 0.0]))
    assert fit is not None
    z, cov_top = fit
    assert np.sqrt(np.linalg.eigvalsh(cov_top).min()) > 0.05
    tr, _ = _filtered(np.tile([0.5, 0.0], (31, 1)), seed=2)
    before = tr.position.copy()
    tr.predict(3.1)
    tr.update(z, fit_cov=cov_top)
    assert np.hypot(*(tr.position - before)) < 0.01, (tr.position, before, z)
    held = Track(2, np.array([0.5, 0.0, 0.0, 0.0]), np.diag([0.01 ** 2] * 4), t=3.0, hits=10, last_seen=3.0, radius_m=0.1)
    held.predict(6.0)
    held.update(z, fit_cov=cov_top)
    assert np.sqrt(np.linalg.eigvalsh(held.P[:2, :2]).max()) <= 0.1 + 1e-9


def test_a_mover_that_has_settled_rejoins_the_static_scene_at_the_next_view():
    """The tote stops at 2.7 s, in full view. Watched on to 7.5 s, its track has settled (at
    rest, measured, for ``SETTLED_S``; the quiet model takes 2-3 s to win after a stop); the next
    call, whose view perceives it there, ends the track and plans around it as a static object (no
    moving term: S5 seed 2 #13, a box at rest beside the arm stopped five motions as a track).
    Still moving at 2 s, the next call ties it to its track as before."""
    from robonav.execution.perception_tracker import SETTLED_S

    box = BoxObject(id="mover", label="tote", shape="box", position=(0.45, -0.62, 0.0), size=(0.16, 0.14, 0.12),
                    motion=Motion(velocity=SPEED, start_s=0.2, stop_s=2.7))
    sc = make_scene("settles", [box])
    for duration, settled in ((7.5, True), (2.0, False)):
        world, tracker, _ = _watch(sc, duration)
        [tr] = [tr for tr in tracker.state.tracks if tr.link == "mover"]
        assert tr.settled(world.t_exec) is settled
        if settled:
            assert world.t_exec - tr.rest_since >= SETTLED_S and np.hypot(*tr.velocity) < 0.01
        prims = [replace(p, points=500) for p in truth_prims(sc, world)]
        nxt = PerceptionTracker(world, prims, rate_hz=RATE_HZ, state=tracker.state, seed=3)
        mover = {p.id: p for p in nxt.primitives}["mover"]
        if settled:
            assert nxt.state.released == 1 and "mover" not in nxt.links
            assert mover.speed == 0.0 and mover.track_std_m is None
        else:
            assert nxt.state.released == 0 and "mover" in nxt.links and mover.track_std_m is not None


def test_a_static_object_with_a_wide_uncertainty_that_starts_moving_is_its_own_track():
    """The tote was perceived with 4 cm of uncertainty (partly hidden, say). The foreground leaves
    out every point within STATIC_TOL_M + that uncertainty of it, so the cluster it makes moving
    off lies that far from it at least: the cluster is tied to it by the distance from the object
    grown by its uncertainty (it used to be measured from the bare object, against LINK_DIST_M = 6
    cm that 3 + 4 cm exceeds: the moving tote became a new object, of unknown size and velocity,
    in a slot; S5 seed 0 #11 was refused by such a track)."""
    world, tracker, _ = _watch(_mover_scene(), 2.0, lambda prims: [
        replace(p, uncertainty_m=0.04) if p.id == "mover" else p for p in prims])
    assert "mover" in tracker.links
    parked = {p.id: p.position[0] >= 10 for p in tracker.tracked() if p.id in tracker.slot_ids}
    assert all(parked.values()), "no new object beside the tote"
    [tr] = [tr for tr in tracker.state.tracks if tr.link == "mover"]
    assert np.linalg.norm(tr.position - np.asarray(world.object_position("mover"))[:2]) < 0.03
