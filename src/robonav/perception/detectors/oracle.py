"""``oracle`` detector (ablation only, never the default): perfect instance masks from the
simulator's segmentation buffer, restricted to pixels with measured depth. Labels are the scene's
labels. Everything downstream (points, support point, size, shape) still comes from the noisy
measured depth, so the ablation isolates segmentation errors from geometry errors."""

from __future__ import annotations

import numpy as np

from robonav.perception.detectors.base import Detection, DetectorInput


class OracleDetector:
    name = "oracle"
    needs_segmentation = True

    def __init__(self, world):
        self._geom_to_object = {g: oid for oid, g in world.object_geom.items()}
        self._labels = {o.id: o.label for o in (world.scene.objects if world.scene else [])}

    def detect(self, frame: DetectorInput) -> list[Detection]:
        if frame.segmentation is None:
            raise ValueError("the oracle detector needs the frame's segmentation buffer")
        seg = frame.segmentation
        out = []
        for gid in np.unique(seg):
            oid = self._geom_to_object.get(int(gid))
            if oid is None:
                continue
            mask = (seg == gid) & frame.usable & np.isfinite(frame.height_m)
            if mask.sum() >= 10:
                out.append(Detection(mask=mask, label=self._labels.get(oid, ""), score=1.0, source=self.name))
        return out
