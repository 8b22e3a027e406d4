"""What the robot knows after one or more views: fused detections plus the space still unseen.

Each new view (a :class:`robonav.perception.pipeline.Perception` taken with the arm at ``q``):

* objects detected now replace what was known of their surroundings;
* an object detected in an earlier view and hidden now (its support column is unknown in the
  current view) is kept: the arm moved in front of it, it did not vanish;
* the unknown space is what no view has seen: the intersection of every view's hidden columns
  (see :mod:`robonav.perception.visibility`), minus the columns that the known objects explain.

``obstacles`` = known objects + unknown-space boxes: what planning must avoid.
"""

from __future__ import annotations

import numpy as np

from robonav.perception.visibility import HiddenColumns, drop_explained, hidden_columns, unknown_primitives
from robonav.world.primitives import Primitive


class SceneMap:
    def __init__(self, robot=None):
        self.robot = robot
        self.columns: HiddenColumns | None = None
        self.objects: list[Primitive] = []
        self.unknown: list[Primitive] = []
        self.views = 0

    @staticmethod
    def _column_height(columns: HiddenColumns, xy) -> float:
        i = int((xy[0] - columns.origin_xy[0]) // columns.cell_m)
        j = int((xy[1] - columns.origin_xy[1]) // columns.cell_m)
        nx, ny = columns.height_m.shape
        return float(columns.height_m[i, j]) if 0 <= i < nx and 0 <= j < ny else 0.0

    def update(self, perception, q) -> list[Primitive]:
        """Fuse one view; returns the obstacles for planning."""
        f = perception.frame
        now = hidden_columns(f.depth_m, f.intrinsics, f.T_base_cam, q=np.asarray(q, float), robot=self.robot)
        current = list(perception.primitives)
        kept = []
        for o in self.objects:
            hidden_now = self._column_height(now, o.position) >= 0.5 * o.height
            near_current = any(np.linalg.norm(np.asarray(o.position[:2]) - np.asarray(c.position[:2])) < 0.05 for c in current)
            if hidden_now and not near_current:
                kept.append(o if o.id.startswith("k") else _renamed(o, f"k{self.views}_{o.id}"))
        self.objects = current + kept
        self.columns = now if self.columns is None else self.columns.intersect(now)
        self.unknown = unknown_primitives(drop_explained(self.columns, self.objects))
        self.views += 1
        return self.obstacles

    @property
    def obstacles(self) -> list[Primitive]:
        return self.objects + self.unknown

    def summary(self) -> dict:
        return {"views": self.views, "unknown_area_m2": round(self.columns.area_m2, 4) if self.columns is not None else None,
                "unknown_boxes": len(self.unknown), "kept_from_earlier_views": sum(o.id.startswith("k") for o in self.objects)}


def _renamed(p: Primitive, new_id: str) -> Primitive:
    from dataclasses import replace

    return replace(p, id=new_id)
