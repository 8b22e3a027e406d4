"""TPEM, execution half: monitored execution in the simulator, stops, and the agent's plan tool.

    TPEM(world, robot=None).plan_and_execute(primitives, goal, request) -> TPEMOutcome
    PlanRequest(planner, velocity_scale, safety_margin_m, time_budget_s=1.0, seed=0, seed_path=None)
    execute(world, trajectory, scene, tracker) -> ExecutionResult
"""

from robonav.execution.executor import POSITION_GAIN, STOP_THRESHOLD_M, ExecutionResult, execute
from robonav.execution.tpem import (FAILURE_KINDS, MAX_SAFETY_MARGIN_M, REACH_TOLERANCE_M, STATUSES, TPEM,
                                    VELOCITY_SCALE_RANGE, PlanRequest, TPEMOutcome, sanitize_request)
from robonav.execution.tracking import OracleObstacleTracker, TrueClearance
from robonav.planning import PLANNERS, SAFETY_MARGIN_FLOOR_M

__all__ = ["TPEM", "PlanRequest", "TPEMOutcome", "sanitize_request", "execute", "ExecutionResult",
           "OracleObstacleTracker", "TrueClearance", "PLANNERS", "SAFETY_MARGIN_FLOOR_M", "MAX_SAFETY_MARGIN_M",
           "VELOCITY_SCALE_RANGE", "REACH_TOLERANCE_M", "FAILURE_KINDS", "STATUSES", "STOP_THRESHOLD_M",
           "POSITION_GAIN"]
