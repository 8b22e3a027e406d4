"""Safety inflation sigma_i of each obstacle (the paper's g_i' = g_i (+) B(sigma_i), sigma_i = f(g_i, lambda_i)).

    sigma_i = max(d_safe, limits.margin_floor_m) + lambda_i       (objects, measured occupied space)
    sigma_i = limits.margin_floor_m + lambda_i                    (unknown space)
    lambda_i = min(uncertainty_gain * uncertainty_m_i, limits.max_uncertainty_term_m)   (perception)
             + zone_extra_m[zone_i]                          (critical zone: close to goal / tool path)
             + speed_i * moving_horizon_s                    (moving obstacle: ISO/TS 15066 separation)

Unknown space (``Primitive.kind == "unknown"``: cells of the volumetric belief no ray has reached)
is already a conservative region -- whatever may stand there lies inside it -- so it is kept at the
margin floor, not at the agent's d_safe, which widens the berth around perceived objects (whose
geometry is uncertain). It has no perception-uncertainty term of its own (``uncertainty_m`` 0).

For a *tracked* moving obstacle (``Primitive.track_std_m`` set, by
:mod:`robonav.execution.perception_tracker` or the oracle ablation) the last term is instead the
predicted swept volume plus the uncertainty: the tracker places the primitive at the centre of
its predicted sweep over the horizon (estimate + v H / 2), so the sweep is covered by the ball

             + speed_i * moving_horizon_s / 2 + track_sigma_k * track_std_m_i

(``track_std_m``: the 1-sigma position uncertainty the track's filter predicts at the horizon).

The moving-obstacle term follows the speed-and-separation idea of ISO/TS 15066
(S_p = v_h (T_r + T_s) + ... ): an obstacle moving at ``speed_i`` [m/s] can travel
``speed_i * moving_horizon_s`` before the robot has reacted (obstacle update period + monitor
period) and come to rest (braking time); ``moving_horizon_s`` defaults to 1.0 s, which covers a
100 ms update period, a 10 ms monitor period and the Gen3's worst braking time at the scaled
velocities used here (v / a <= 1.3963 / 1.56 = 0.9 s at full speed).

The other clearances the planning scene enforces are fixed, because they are known exactly:
the floor (``Limits.floor_clearance_m``) and the robot itself (``Limits.self_clearance_m``).
Every limit comes from :class:`robonav.limits.Limits` (``SafetyMargins.limits``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping

from robonav.limits import DEFAULT_LIMITS, Limits
from robonav.world.primitives import Primitive

_DEFAULT_ZONE_EXTRA = MappingProxyType({"critical": 0.005, "inside": 0.0, "outside": 0.0})


@dataclass(frozen=True)
class SafetyMargins:
    """How obstacles are inflated. ``d_safe_m`` comes from the agent's decision (clamped to the floor).

    Attributes:
        d_safe_m: base margin d_safe [m]; values below ``limits.margin_floor_m`` are raised to it.
        uncertainty_gain: multiplier on a primitive's ``uncertainty_m`` (1.0: treat it as a bound).
        zone_extra_m: extra margin [m] per perception zone (``critical`` / ``inside`` / ``outside``).
        moving_horizon_s: reaction + braking horizon [s] multiplying a moving obstacle's speed.
        track_sigma_k: how many standard deviations of a tracked obstacle's predicted position
            uncertainty are added (2: about 95 % per axis).
        limits: the floor, the uncertainty cap and the fixed floor / self clearances.
    """

    d_safe_m: float = DEFAULT_LIMITS.margin_floor_m
    uncertainty_gain: float = 1.0
    zone_extra_m: Mapping[str, float] = field(default_factory=lambda: _DEFAULT_ZONE_EXTRA)
    moving_horizon_s: float = 1.0
    track_sigma_k: float = 2.0
    limits: Limits = DEFAULT_LIMITS

    def __post_init__(self):
        for name in ("d_safe_m", "uncertainty_gain", "moving_horizon_s", "track_sigma_k"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"SafetyMargins.{name} must be a finite number >= 0, got {v!r}")
        for zone, v in self.zone_extra_m.items():
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"SafetyMargins.zone_extra_m[{zone!r}] must be >= 0, got {v!r}")

    @property
    def base_m(self) -> float:
        """d_safe after the floor is applied [m]."""
        return max(float(self.d_safe_m), self.limits.margin_floor_m)

    def with_d_safe(self, d_safe_m: float) -> "SafetyMargins":
        """The same inflation rule with another base margin."""
        return replace(self, d_safe_m=d_safe_m)

    def breakdown(self, prim: Primitive) -> dict[str, float]:
        """The terms of sigma_i [m] for one primitive (``sigma`` is their sum)."""
        unc = min(self.uncertainty_gain * max(float(prim.uncertainty_m), 0.0), self.limits.max_uncertainty_term_m)
        zone = float(self.zone_extra_m.get(prim.zone, 0.0))
        if prim.track_std_m is None:
            moving = float(prim.speed) * self.moving_horizon_s
        else:
            moving = 0.5 * float(prim.speed) * self.moving_horizon_s + self.track_sigma_k * float(prim.track_std_m)
        base = self.limits.margin_floor_m if prim.kind == "unknown" else self.base_m
        terms = {"d_safe": base, "uncertainty": unc, "zone": zone, "moving": moving}
        terms["sigma"] = sum(terms.values())
        return terms

    def sigma(self, prim: Primitive) -> float:
        """sigma_i [m]: the radius of the ball the obstacle is Minkowski-summed with."""
        return self.breakdown(prim)["sigma"]
