"""What the robot knows after one or more views: fused detections plus the space still unseen.

Each new view (a :class:`robonav.perception.pipeline.Perception` taken with the arm at ``q``):

* objects detected now replace what was known of their surroundings;
* an object detected in an earlier view and hidden now (its support column is unknown in the
  current view) is kept: the arm moved in front of it, it did not vanish;
* the unknown space is what no view has seen: the intersection of every view's hidden columns
  (see :mod:`robonav.perception.visibility`), minus the columns that the known objects explain.

Which occluders count (``object_shadows``): by default only the robot's own pixels (the arm's
shadow, dilated by ``ROBOT_SHADOW_DILATION_PX``). That shadow moves with the arm, so a view from
elsewhere reveals it, and it is where objects go missing (an object under the arm at the start is
invisible to every detector). The shadows that objects cast from the fixed camera never change:
treated as occupied up to ``MAX_OBJECT_HEIGHT_M`` they would wall off every goal behind an object
for good, so by default they are not; an object entirely hidden behind another one is then not
planned around (a documented limit of a single fixed camera). ``object_shadows=True`` counts them
(the strictly conservative reading).

``obstacles`` = known objects + unknown-space boxes: what planning must avoid.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_dilation

from robonav.perception.visibility import HiddenColumns, drop_explained, hidden_columns, unknown_primitives
from robonav.world.primitives import Primitive


#: The robot mask is grown by this many pixels before it counts as the occluder (edge pixels).
ROBOT_SHADOW_DILATION_PX = 4


class SceneMap:
    def __init__(self, robot=None, object_shadows: bool = False):
        self.robot = robot
        self.object_shadows = bool(object_shadows)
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
        occluders = None
        if not self.object_shadows:
            occluders = binary_dilation(np.asarray(perception.robot_mask, bool), iterations=ROBOT_SHADOW_DILATION_PX)
        now = hidden_columns(f.depth_m, f.intrinsics, f.T_base_cam, q=np.asarray(q, float), robot=self.robot,
                             occluder_mask=occluders)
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
