"""The operator's cancel (robonav.execution.control.RunControl) through a whole agent run: the arm
brakes along its path within the Gen3's limits (no jump), the record says ``cancelled``, no contact,
no further step; the motion observer sees the executed motion as it happens."""

from __future__ import annotations

import numpy as np
import pytest

from robonav.agent.runner import RunConfig, run_scene
from robonav.execution.control import RunControl
from robonav.robot.model import load_robot
from robonav.world.scenarios import generate_scenario

pytestmark = pytest.mark.timeout(300)


def _run(cancel_after: int | None):
    scene = generate_scenario("S3", 0)
    seen: list[tuple[float, np.ndarray]] = []
    steps: list[tuple[str, str]] = []
    control = RunControl(motion_every_steps=10)

    def on_motion(t, q):
        seen.append((t, q))
        if cancel_after is not None and len(seen) == cancel_after:
            control.cancel()

    control.on_motion = on_motion
    record, ep = run_scene(scene, scene.goal(0), RunConfig(agent="rules", seed=0, memory=None), scenario="S3",
                           control=control, observer=lambda phase, rec, st: steps.append((phase, rec.tool)))
    return record, ep, seen, steps


@pytest.fixture(scope="module")
def cancelled():
    return _run(cancel_after=40)     # 40 x 10 control steps = 0.8 s into the first motion


def test_cancel_brakes_within_limits_and_the_record_says_cancelled(cancelled):
    record, ep, seen, steps = cancelled
    assert record["success"] is False
    assert record["failure"]["kind"] == "cancelled", record["failure"]
    assert "cancelled by the operator" in record["failure"]["message"]
    assert record["collided"] is False
    plans = [d for d in record["decisions"] if d["tool"] == "plan"]
    assert len(plans) == 1 and plans[-1] is record["decisions"][-1], [d["tool"] for d in record["decisions"]]
    assert plans[0]["output"]["status"] == "stopped"
    # the arm decelerated: joint velocity and acceleration (finite differences) within the robot's limits
    robot = load_robot()
    t, q = np.asarray(ep.executed_t), np.asarray(ep.executed_q)
    dt = np.diff(t)
    qd = np.diff(q, axis=0) / dt[:, None]
    assert np.all(np.abs(qd) <= robot.v_max * 1.05), np.abs(qd).max(axis=0)
    qdd = np.diff(qd, axis=0) / dt[1:, None]
    assert np.all(np.abs(qdd) <= robot.a_max * 1.5 + 1.0), np.abs(qdd).max(axis=0)
    # it stopped soon after the cancel and came to rest (not the whole motion)
    t_cancel = seen[39][0]
    assert t[-1] - t_cancel < 1.5, (t_cancel, t[-1])
    assert np.abs(qd[-10:]).max() < 0.02
    assert np.linalg.norm(q[-1] - q[0]) > 1e-3          # it had moved before


def test_observer_sees_every_step_and_the_motion_as_it_runs(cancelled):
    record, ep, seen, steps = cancelled
    tools = [d["tool"] for d in record["decisions"]]
    assert [s for s in steps if s[0] == "decided"] == [("decided", x) for x in tools]
    assert [s for s in steps if s[0] == "finished"] == [("finished", x) for x in tools]
    ts = [s[0] for s in seen]
    assert ts == sorted(ts) and len(seen) >= 40
    # every observed configuration is one the executor recorded (the stream is the motion itself)
    t, q = np.asarray(ep.executed_t), np.asarray(ep.executed_q)
    for tt, qq in seen[::7]:
        i = int(np.argmin(np.abs(t - tt)))
        assert abs(t[i] - tt) < 1e-9 and np.allclose(q[i], qq)


def test_without_cancel_the_run_is_unchanged():
    record, _, seen, _ = _run(cancel_after=None)
    assert record["success"] is True and record.get("failure") is None
    assert seen


def test_a_cancelled_hold_is_recorded_as_stopped_cancelled():
    """The operator's cancel also ends a ``wait`` hold (TPEM.hold): stopped, kind cancelled, no contact."""
    from tpem_helpers import fresh, truth_prims

    sc = generate_scenario("S1", 0)
    world, tpem = fresh(sc, tracker="oracle")
    control = RunControl(motion_every_steps=10)
    control.on_motion = lambda t, q: control.cancel()
    tpem.control = control
    out = tpem.hold(truth_prims(sc, world), 2.0)
    assert out.status == "stopped", (out.status, out.stop_reason, out.stop_detail)
    assert out.failure is not None and out.failure.kind == "cancelled", out.failure
    assert not out.collided
    assert out.executed_t[-1] < 1.0, out.executed_t[-1]
