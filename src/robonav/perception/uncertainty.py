"""Per-object geometric uncertainty ``uncertainty_m`` [m]: how far the true surface may lie outside
the reported primitive, for planning's extra clearance lambda_i.

    u = K_NOISE * sigma + K_RESIDUAL * fit_residual + K_POINTS / sqrt(points) + OCCLUDED_M * occluded
        + K_EXTENDED * extended

* ``sigma``: the sensor's RMS depth error at the object's range (``DepthNoiseModel.sigma_m``);
* ``fit_residual``: trimmed RMS distance of the points to the fitted surface (model mismatch);
* ``points``: pixels seen, counted at 640 x 480 (few: far, small or mostly hidden objects);
* ``occluded``: the object's image outline touches an occluder (the arm, a nearer object), so part
  of it may be hidden and its footprint truncated;
* ``extended``: how far the primitive reaches beyond its measured points into unknown space [m]
  (:mod:`robonav.perception.bounding`: an object extended down to the floor under its seen top,
  completion kept where the map has not seen through it): the less of it was seen, the wider
  the margin around it.

The constants were set with ``robonav perceive-eval`` (S2-S4, noise on): the reported primitive
grown by ``u`` plus the 2 cm planning floor covers 97.8 % of the true volume on S3/S4 (95.3 %
without ``u``), with a median ``u`` of 1.6 cm; see the results in ``robonav.bench.perception_eval``.
"""

from __future__ import annotations

import math

K_NOISE = 1.0
K_RESIDUAL = 1.0
K_POINTS_M = 0.10
OCCLUDED_M = 0.015
K_EXTENDED = 0.25
MAX_UNCERTAINTY_M = 0.10


def object_uncertainty(sigma_m: float, fit_residual_m: float, points: int, occluded: bool,
                       extended_m: float = 0.0) -> float:
    """``uncertainty_m`` [m] of one perceived object (see the module docstring)."""
    u = (K_NOISE * sigma_m + K_RESIDUAL * fit_residual_m + K_POINTS_M / math.sqrt(max(points, 1))
         + (OCCLUDED_M if occluded else 0.0) + K_EXTENDED * max(float(extended_m), 0.0))
    return float(min(u, MAX_UNCERTAINTY_M))
