"""Monitored execution in the simulator (TPEM's execution half; :mod:`robonav.tpem` drives it).

    execute(world, trajectory, scene, tracker, stop_threshold_m, monitor_period_steps) -> ExecutionResult
    make_tracker(kind, world, primitives, ...)  moving obstacles: "perception" (camera, default) | "oracle"
    PerceptionTracker(world, primitives)       moving obstacles from the fixed camera (Kalman filter)
    OracleObstacleTracker(world, primitives)   moving obstacles from the simulator (the ablation)
    TrueClearance(world).measure()             exact robot-to-true-object distance
"""

from robonav.execution.control import CANCELLED, RunControl
from robonav.execution.executor import POSITION_GAIN, ExecutionResult, execute
from robonav.execution.perception_tracker import PerceptionTracker, TrackerState
from robonav.execution.tracking import TRACKERS, OracleObstacleTracker, TrueClearance, make_tracker

__all__ = ["execute", "CANCELLED", "RunControl", "ExecutionResult", "OracleObstacleTracker", "PerceptionTracker", "TrackerState", "TRACKERS",
           "make_tracker", "TrueClearance", "POSITION_GAIN"]
