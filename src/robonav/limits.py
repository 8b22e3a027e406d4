"""Every limit of a plan request and of the safety envelope, in one validated object.

:class:`Limits` is what TPEM enforces whoever asks (the agent, the GUI, a script): the safety
margin's floor and cap, the velocity-scale and time-budget ranges, the reach tolerance, the fixed
clearances to the floor and between links, the cap on the perception-uncertainty term, the
monitor's stop threshold and the longest hold for a moving obstacle. ``DEFAULT_LIMITS`` is the
project's configuration; :class:`robonav.planning.margins.SafetyMargins` reads its floor and
uncertainty cap from it.

:class:`AgentLimits` are the decision agent's guardrails: the same quantities, tighter (an LLM
gets a narrower box than TPEM enforces), plus where a proposal stops being a value to clamp and
becomes nonsense to refuse. They are derived from a :class:`Limits` by
:func:`AgentLimits.derive`, the one place that says how the two relate; the derivation refuses
an agent range that is not inside TPEM's.

Units: metres, seconds; velocity scale is a fraction of the Gen3's joint velocity and
acceleration limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

#: Safety strategies an agent may name instead of a margin, and what each adds to the floor [m].
STRATEGY_EXTRA_M = {"tight": 0.0, "standard": 0.01, "conservative": 0.03}
STRATEGIES = tuple(STRATEGY_EXTRA_M)


def strategy_margin_m(floor_m: float, strategy: str) -> float:
    """d_safe [m] of a named safety strategy: the floor plus ``STRATEGY_EXTRA_M[strategy]``."""
    if strategy not in STRATEGY_EXTRA_M:
        raise ValueError(f"unknown safety strategy {strategy!r} (valid: {', '.join(STRATEGIES)})")
    return round(floor_m + STRATEGY_EXTRA_M[strategy], 6)


def _check_number(owner: str, name: str, value, *, lo: float = -math.inf, lo_open: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{owner}.{name} must be a finite number, got {value!r}")
    if value < lo or (lo_open and value == lo):
        raise ValueError(f"{owner}.{name} must be {'>' if lo_open else '>='} {lo:g}, got {value!r}")


def _check_range(owner: str, name: str, rng, *, lo: float = 0.0) -> None:
    if not isinstance(rng, tuple) or len(rng) != 2:
        raise ValueError(f"{owner}.{name} must be a (low, high) tuple, got {rng!r}")
    for v in rng:
        _check_number(owner, name, v, lo=lo, lo_open=True)
    if not rng[0] <= rng[1]:
        raise ValueError(f"{owner}.{name} must have low <= high, got {rng!r}")


@dataclass(frozen=True)
class Limits:
    """TPEM's limits (see the module docstring). Validated on construction.

    Attributes:
        margin_floor_m: no obstacle is inflated by a d_safe below this [m].
        margin_max_m: d_safe above this is capped [m].
        velocity_scale_range: allowed fraction of the joint velocity / acceleration limits.
        time_budget_range_s: allowed planning budget per call [s].
        reach_tolerance_m: the goal counts as reached when the TCP ends this close [m].
        floor_clearance_m: required distance from the robot to the floor plane z = 0 [m].
        self_clearance_m: required distance between non-adjacent links [m].
        max_uncertainty_term_m: the perception-uncertainty term of sigma_i is capped here [m].
        stop_threshold_m: the monitor stops when phi = d_i - sigma_i falls below this [m] (<= 0).
        min_stop_threshold_m: the lowest stop threshold a request may set [m] (half the floor
            inside the inflation zone: the arm still keeps half the floor from the object).
        max_wait_s: the longest hold for a predicted moving-obstacle crossing [s].
        conflict_horizon_s: during execution, a moving obstacle's predicted conflict with the
            remaining trajectory stops the arm only when the arm would reach it within this much
            time [s]; one farther ahead is re-judged at the next tracker update (at least the
            update period plus the worst braking time, 0.1 + 0.9 s, doubled).
        track_hysteresis_m: while a planned motion executes, each tracked obstacle's requirement is
            lower by up to this much [m] -- never more than its moving term (v H / 2 + k sigma): the
            floor and the perception terms stay whole -- so a path planned against the full
            inflation keeps that slack against the tracker's next estimates (their jitter of a few
            mm stopped paths that grazed a mover's inflation at the first update).
    """

    margin_floor_m: float = 0.02
    margin_max_m: float = 0.15
    velocity_scale_range: tuple[float, float] = (0.05, 1.0)
    time_budget_range_s: tuple[float, float] = (0.05, 30.0)
    reach_tolerance_m: float = 0.01
    floor_clearance_m: float = 0.01
    self_clearance_m: float = 0.002
    max_uncertainty_term_m: float = 0.05
    stop_threshold_m: float = -0.005
    max_wait_s: float = 5.0
    conflict_horizon_s: float = 2.0
    track_hysteresis_m: float = 0.01

    def __post_init__(self):
        own = type(self).__name__
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.endswith("_range") or f.name.endswith("_range_s"):
                _check_range(own, f.name, v)
            elif f.name == "stop_threshold_m":
                _check_number(own, f.name, v)
            else:
                _check_number(own, f.name, v, lo=0.0, lo_open=f.name in ("margin_floor_m", "reach_tolerance_m"))
        if self.margin_max_m < self.margin_floor_m:
            raise ValueError(f"{own}.margin_max_m ({self.margin_max_m}) is below margin_floor_m ({self.margin_floor_m})")
        if self.velocity_scale_range[1] > 1.0:
            raise ValueError(f"{own}.velocity_scale_range may not exceed the joint limits (1.0), got {self.velocity_scale_range}")
        if not self.min_stop_threshold_m <= self.stop_threshold_m <= 0.0:
            raise ValueError(f"{own}.stop_threshold_m must be in [{self.min_stop_threshold_m:g}, 0], got {self.stop_threshold_m}")

    @property
    def min_stop_threshold_m(self) -> float:
        return -0.5 * self.margin_floor_m

    def strategy_margin_m(self, strategy: str) -> float:
        """d_safe [m] of a named safety strategy (``tight`` / ``standard`` / ``conservative``)."""
        return strategy_margin_m(self.margin_floor_m, strategy)


DEFAULT_LIMITS = Limits()


@dataclass(frozen=True)
class AgentLimits:
    """The agent's guardrails (tighter than :class:`Limits`; build them with :meth:`derive`).

    Attributes:
        margin_floor_m: the same floor as TPEM's [m].
        margin_max_m: a proposed margin above this (and up to ``margin_refuse_above_m``) is lowered to it [m].
        margin_refuse_above_m: a proposed margin above this is not a margin: refused [m].
        velocity_range: a proposed scale outside it (but in (0, ``velocity_refuse_above``]) is clamped.
        velocity_refuse_above: a proposed scale above this (or <= 0) is not a scale: refused.
        time_budget_range_s: the agent's planning-budget range per plan call [s].
        default_time_budget_s: the budget when a decision gives none [s].
        stop_margin_max_m: the rules policy raises the margin by 1 cm after a stop, up to this [m].
        reach_tolerance_m: the simulator's independent "reached" check [m] (TPEM's tolerance).
    """

    margin_floor_m: float
    margin_max_m: float
    margin_refuse_above_m: float
    velocity_range: tuple[float, float]
    velocity_refuse_above: float
    time_budget_range_s: tuple[float, float]
    default_time_budget_s: float
    stop_margin_max_m: float
    reach_tolerance_m: float

    @classmethod
    def derive(cls, limits: Limits = DEFAULT_LIMITS, *, margin_max_m: float = 0.10, margin_refuse_above_m: float = 0.25,
               velocity_refuse_above: float = 1.5, time_budget_range_s: tuple[float, float] = (0.2, 10.0),
               default_time_budget_s: float = 1.0, stop_margin_max_m: float = 0.06) -> "AgentLimits":
        """The guardrails inside ``limits``: floor, velocity range and reach tolerance are TPEM's;
        the margin cap and the time budget are narrower (refused here if they are not)."""
        own = cls.__name__
        if not limits.margin_floor_m <= margin_max_m <= limits.margin_max_m:
            raise ValueError(f"{own}.margin_max_m ({margin_max_m}) must lie in TPEM's margin range "
                             f"[{limits.margin_floor_m}, {limits.margin_max_m}]")
        if not limits.margin_floor_m <= stop_margin_max_m <= margin_max_m:
            raise ValueError(f"{own}.stop_margin_max_m ({stop_margin_max_m}) must lie in [floor, margin_max_m]")
        if margin_refuse_above_m < margin_max_m:
            raise ValueError(f"{own}.margin_refuse_above_m must be >= margin_max_m")
        lo, hi = limits.time_budget_range_s
        if not (lo <= time_budget_range_s[0] <= time_budget_range_s[1] <= hi):
            raise ValueError(f"{own}.time_budget_range_s {time_budget_range_s} must lie in TPEM's [{lo}, {hi}] s")
        if not time_budget_range_s[0] <= default_time_budget_s <= time_budget_range_s[1]:
            raise ValueError(f"{own}.default_time_budget_s must lie in time_budget_range_s")
        if velocity_refuse_above < limits.velocity_scale_range[1]:
            raise ValueError(f"{own}.velocity_refuse_above must be >= the largest velocity scale")
        return cls(margin_floor_m=limits.margin_floor_m, margin_max_m=margin_max_m,
                   margin_refuse_above_m=margin_refuse_above_m, velocity_range=limits.velocity_scale_range,
                   velocity_refuse_above=velocity_refuse_above, time_budget_range_s=time_budget_range_s,
                   default_time_budget_s=default_time_budget_s, stop_margin_max_m=stop_margin_max_m,
                   reach_tolerance_m=limits.reach_tolerance_m)

    def strategy_margin_m(self, strategy: str) -> float:
        """d_safe [m] of a named safety strategy (the same as TPEM's: the floors are equal)."""
        return strategy_margin_m(self.margin_floor_m, strategy)


DEFAULT_AGENT_LIMITS = AgentLimits.derive(DEFAULT_LIMITS)


@dataclass(frozen=True)
class SceneLimits:
    """Caps on a scene file (``robonav-scene/1``), checked by :mod:`robonav.world.scene` before
    (sizes, counts, nesting) or while (ranges) it is validated; a scene beyond them is bad input.

    The scenes this project is for hold a few dozen objects within a metre of the base; the caps
    are far beyond that and far below what breaks the simulator (MuJoCo's broad phase ran out of
    its arena at about 2,000 objects) or the machine (a 44 MB file took 3.2 GB to refuse).

    Attributes:
        max_file_bytes: largest scene file read [bytes] (an S4 scene with 30 goals is about 6 kB).
        max_objects: most objects in a scene.
        max_goals: most goals in a scene.
        max_nesting: deepest JSON nesting (the format itself needs 5 levels).
        max_coordinate_m: largest |x|, |y|, |z| of an object's position (also where its motion
            takes it) or of a goal [m].
        max_extent_m: largest object size / diameter / height [m].
        max_speed_mps: fastest obstacle motion [m/s] (2 m/s: ISO 13855's approach speed of a
            human hand; a faster obstacle is not one a monitored arm can keep clear of).
        max_motion_time_s: latest ``start_s`` / ``stop_s`` of an obstacle motion [s].
        max_mesh_bytes: largest mesh file (``mesh`` objects) read [bytes].
        max_mesh_faces: most triangles of a mesh file (the S6 meshes have about 1,000).
        min_mesh_extent_m: smallest extent (x, y and z, after scaling) of a ``mesh`` object [m].
    """

    max_file_bytes: int = 1_048_576
    max_objects: int = 256
    max_goals: int = 1000
    max_nesting: int = 16
    max_coordinate_m: float = 10.0
    max_extent_m: float = 10.0
    max_speed_mps: float = 2.0
    max_motion_time_s: float = 3600.0
    max_mesh_bytes: int = 16_777_216
    max_mesh_faces: int = 200_000
    min_mesh_extent_m: float = 0.002

    def __post_init__(self):
        own = type(self).__name__
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.startswith("max_") and f.type == "int":
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise ValueError(f"{own}.{f.name} must be a positive integer, got {v!r}")
            else:
                _check_number(own, f.name, v, lo=0.0, lo_open=True)


DEFAULT_SCENE_LIMITS = SceneLimits()
