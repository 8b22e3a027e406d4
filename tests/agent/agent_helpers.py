"""Helpers for the decision-layer tests: synthetic reports and states (no simulator needed)."""

from __future__ import annotations

import numpy as np

from robonav.agent.decision import GuardContext
from robonav.agent.state import AgentState, situation_from_report
from robonav.limits import DEFAULT_AGENT_LIMITS
from robonav.memory.descriptor import primitives_from_report

PLANNERS = ("RRTConnect", "BiTRRT", "RRTstar", "PRM")
FLOOR = DEFAULT_AGENT_LIMITS.margin_floor_m


def make_report(n_inside: int = 3, min_d: float = 0.12, label: str = "box", safe: bool = True) -> dict:
    objs = []
    for i in range(n_inside):
        objs.append({"id": f"p{i}", "label": label, "shape": "box", "position": [0.40 + 0.03 * i, -0.3 + 0.1 * i, 0.0],
                     "size": [0.06, 0.06, 0.10], "yaw": 0.0, "zone": "inside", "points": 500,
                     "distance_to_tcp_m": 0.3 + 0.01 * i, "risk": "low"})
    return {"format": "robonav-report/1", "objects": objs, "obstacle_count": len(objs),
            "min_obstacle_distance_m": min_d, "workspace_summary": f"{len(objs)} obstacles", "safe_to_move": safe}


def state_with(report: dict | None, goal=(0.36, 0.64, 0.10), fresh: bool = True) -> AgentState:
    st = AgentState(goal_xyz=np.array(goal, dtype=float), q=np.zeros(7))
    if report is not None:
        st.report = report
        st.primitives = primitives_from_report(report)
        st.situation = situation_from_report(report, st.primitives, st.goal_xyz)
        st.scene_fresh = fresh
    return st


def ctx_for(st: AgentState, memory: bool = False, plans_left: int = 5) -> GuardContext:
    return GuardContext(planners=PLANNERS, has_scene=st.report is not None,
                        scene_fresh=st.scene_fresh, memory_available=memory, mem_since_env=st.mem_since_env,
                        critical=st.critical, reached=st.reached, failed_plans=len(st.failures),
                        scene_unsafe=bool(st.situation is not None and not st.situation.safe_to_move),
                        scene_unobservable=bool(st.situation is not None and not st.situation.observable),
                        failed_params={(a.planner, round(a.velocity_scale, 4), round(a.safety_margin_m, 4))
                                       for a in st.failures},
                        plans_left=plans_left - len(st.attempts), goal_blocked=st.goal_blocked_at_floor(FLOOR))
