"""The ``Detector`` interface: one RGB-D frame in, instance masks (+ optional labels) out.

A detector sees a :class:`DetectorInput` (the measured frame after the self filter and the floor
fit) and returns :class:`Detection` s. Geometry (support point, footprint, shape, size) is fitted
downstream from the masked *measured* depth, whatever the detector, so detectors only segment.
An open-vocabulary detector + segmenter (YOLO-World + SAM, the paper's choice) fits this
interface unchanged: masks from SAM, labels from YOLO-World; it is not shipped because its
weights cannot be obtained here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Protocol, runtime_checkable

import numpy as np

from robonav.perception.floor import Plane
from robonav.sensing.camera import CameraIntrinsics


@dataclass(frozen=True)
class DetectorInput:
    """One measured frame, ready for segmentation.

    Attributes:
        rgb: (H, W, 3) uint8 colour image.
        depth_m: (H, W) measured depth along the optical axis [m], 0 = no return.
        points_base: (H, W, 3) back-projected points in the base frame [m], NaN without depth.
        usable: (H, W) bool, pixels with depth that the self filter kept and that lie in the
            region of interest.
        height_m: (H, W) height above the fitted floor [m] (NaN without depth).
        above_floor: (H, W) bool, usable pixels higher above the floor than the noise allows
            for a floor point (candidate object pixels).
        floor_threshold_m: (H, W) that height threshold [m] (grows with the depth noise).
        self_removed: (H, W) bool, the pixels the self filter removed (the arm and its padding).
        floor: the fitted support plane.
        sigma_m: (H, W) the sensor's RMS depth error at each pixel's depth [m].
        intrinsics, T_base_cam: the camera model (optical frame pose in the base frame).
        segmentation: the simulator's geom-id buffer; present only for detectors that declare
            ``needs_segmentation`` (the oracle ablation). The geometric detector never sees it.
        segmentation_objects: geom id -> (object id, label) of that buffer (same condition).
        seen_free: ``points (N, 3) [m, base frame] -> (N,) bool``: the points lie in space the
            volumetric map has seen free (this view and the earlier ones fused into it); None
            without a map.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    points_base: np.ndarray
    usable: np.ndarray
    height_m: np.ndarray
    above_floor: np.ndarray
    floor_threshold_m: np.ndarray
    self_removed: np.ndarray
    floor: Plane
    sigma_m: np.ndarray
    intrinsics: CameraIntrinsics
    T_base_cam: np.ndarray
    segmentation: np.ndarray | None = None
    segmentation_objects: Mapping[int, tuple[str, str]] = field(default_factory=dict)
    seen_free: Callable[[np.ndarray], np.ndarray] | None = None


@dataclass(frozen=True)
class Detection:
    """One instance: ``mask`` (H, W) bool; ``label`` ("" = let geometry name it by shape);
    ``score`` in [0, 1]; ``source`` the detector's name."""

    mask: np.ndarray
    label: str = ""
    score: float = 1.0
    source: str = ""


@runtime_checkable
class Detector(Protocol):
    """Instance segmentation of a measured RGB-D frame."""

    name: str
    needs_segmentation: bool

    def detect(self, frame: DetectorInput) -> list[Detection]:
        """Instance masks of the obstacles in ``frame`` (robot and floor excluded)."""
        ...
