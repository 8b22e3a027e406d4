"""Detector registry: instance segmentation behind one interface, chosen by name.

``geometric`` (default) segments from depth geometry alone; ``oracle`` reads the simulator's
segmentation buffer and exists for ablations only. A detector factory takes the world (the oracle
needs its object ids; others ignore it).
"""

from __future__ import annotations

from typing import Callable

from robonav.errors import InputError
from robonav.perception.detectors.base import Detection, Detector, DetectorInput
from robonav.perception.detectors.geometric import GeometricDetector
from robonav.perception.detectors.oracle import OracleDetector

#: name -> factory(world) -> Detector. The first entry is the default.
DETECTORS: dict[str, Callable[..., Detector]] = {
    "geometric": GeometricDetector,
    "oracle": OracleDetector,
}
DEFAULT_DETECTOR = "geometric"


def make_detector(name: str, world) -> Detector:
    """The detector registered as ``name``; :class:`InputError` naming ``--detector`` otherwise."""
    if name not in DETECTORS:
        raise InputError(f"--detector: unknown detector {name!r} (valid: {', '.join(DETECTORS)})")
    return DETECTORS[name](world)


__all__ = ["DETECTORS", "DEFAULT_DETECTOR", "Detection", "Detector", "DetectorInput", "make_detector"]
