"""OSUM, the paper's Object-Level Scene Understanding Module: RGB-D -> objects -> scene report.

Public API::

    perceive(world, q, goal, *, detector="geometric", seed=0, noise=True) -> Perception
    report_to_primitives(report) -> list[Primitive]
    SceneReport, ReportObject (robonav-report/1), DETECTORS (name registry), sanitize_label
"""

from robonav.perception.detectors import DEFAULT_DETECTOR, DETECTORS, Detection, Detector, DetectorInput
from robonav.perception.handoff import load_report, report_to_primitives
from robonav.perception.pipeline import Perception, perceive
from robonav.perception.report import REPORT_FORMAT, ReportObject, SceneReport, parse_report
from robonav.perception.sanitize import sanitize_label

__all__ = [
    "DEFAULT_DETECTOR", "DETECTORS", "Detection", "Detector", "DetectorInput", "Perception", "REPORT_FORMAT",
    "ReportObject", "SceneReport", "load_report", "parse_report", "perceive", "report_to_primitives",
    "sanitize_label",
]
