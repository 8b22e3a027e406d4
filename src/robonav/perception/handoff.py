"""Planning-scene hand-off: a scene report becomes the planner's collision objects.

``report_to_primitives(report)`` gives one :class:`robonav.world.primitives.Primitive` per reported
object, in the report's geometry, with ``uncertainty_m`` (the perception part of planning's extra
clearance lambda_i), ``points`` (pixels seen) and ``fit_residual_m`` (RMS distance of the points to
the fitted surface). How ``uncertainty_m`` is estimated is documented in
``robonav.perception.uncertainty``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robonav.perception.report import SceneReport, parse_report
from robonav.world.primitives import Primitive


def report_to_primitives(report: SceneReport) -> list[Primitive]:
    """Collision primitives of every reported object (base frame, scene-file conventions)."""
    return [
        Primitive(id=o.id, label=o.label, shape=o.shape, position=np.array(o.position, dtype=float),
                  dims=tuple(float(v) for v in o.dims), yaw=float(o.yaw) if o.shape == "box" else 0.0,
                  zone=o.zone, uncertainty_m=float(o.uncertainty_m), points=int(o.points),
                  fit_residual_m=float(o.fit_residual_m))
        for o in report.objects
    ]


def load_report(path: str | Path) -> SceneReport:
    """Read and validate a ``scene_report.json``."""
    return parse_report(Path(path).read_text())
