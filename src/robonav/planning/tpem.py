"""TPEM, importable from the planning package too (``robonav.planning.tpem``).

The implementation lives in :mod:`robonav.execution.tpem` (it plans *and* executes).
"""

from robonav.execution.tpem import (FAILURE_KINDS, MAX_SAFETY_MARGIN_M, REACH_TOLERANCE_M, STATUSES, TPEM,
                                    VELOCITY_SCALE_RANGE, PlanRequest, TPEMOutcome, sanitize_request)
from robonav.planning.margins import SAFETY_MARGIN_FLOOR_M
from robonav.planning.planners import PLANNERS

__all__ = ["TPEM", "PlanRequest", "TPEMOutcome", "sanitize_request", "PLANNERS", "SAFETY_MARGIN_FLOOR_M",
           "MAX_SAFETY_MARGIN_M", "VELOCITY_SCALE_RANGE", "REACH_TOLERANCE_M", "FAILURE_KINDS", "STATUSES"]
