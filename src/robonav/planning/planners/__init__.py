"""Planner registry: OMPL's planners and the project's BiTRRT behind one interface.

    PLANNERS                       names, in registry order
    get_planner(name)              the planner object (raises ``KeyError`` listing valid names)
    plan(start, goal_configs, scene, time_budget, seed, planner="RRTConnect") -> PlanResult
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from robonav.planning.planners.base import STATUSES, Planner, PlanResult, path_length, plan_with
from robonav.planning.planners.bitrrt import BiTRRT
from robonav.planning.planners.bubble import BubbleConnect
from robonav.planning.planners.lazy import LazyRRTConnect
from robonav.planning.planners.ompl_planners import OMPLPlanner, ompl_registry

_REGISTRY: dict = {**ompl_registry(), "BiTRRT": BiTRRT(), "BubbleConnect": BubbleConnect(), "LazyRRTConnect": LazyRRTConnect()}
#: Registered planner names.
PLANNERS: tuple[str, ...] = tuple(_REGISTRY)
DEFAULT_PLANNER = "RRTConnect"


def get_planner(name: str) -> Planner:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown planner {name!r} (valid: {', '.join(PLANNERS)})") from None


def plan(start: np.ndarray, goal_configs: Sequence[np.ndarray], scene, time_budget: float = 1.0, seed: int = 0,
         planner: str = DEFAULT_PLANNER, max_checks: int | None = None,
         seed_path: Sequence[np.ndarray] | None = None, try_direct: bool = True) -> PlanResult:
    """Plan from ``start`` (7,) [rad] to any of ``goal_configs`` in ``scene`` with planner ``planner``.

    ``time_budget`` [s] bounds the whole call (anytime planners use all of it); ``max_checks``
    optionally bounds the collision passes (a budget independent of the machine's speed);
    ``seed`` makes the run repeatable; ``seed_path`` is a remembered path tried first.
    """
    return plan_with(get_planner(planner), start, goal_configs, scene, time_budget=time_budget, seed=seed,
                     max_checks=max_checks, seed_path=seed_path, try_direct=try_direct)


__all__ = ["PLANNERS", "DEFAULT_PLANNER", "STATUSES", "PlanResult", "Planner", "BiTRRT", "OMPLPlanner",
           "get_planner", "plan", "path_length"]
