"""The scene report ``robonav-report/1`` (shared/interfaces.md section 2) as a pydantic schema.

Each object uses the scene file's geometry fields in the same frame and conventions (base frame,
``position`` = centre of the bottom face, box ``size`` full extents before ``yaw``, cylinder
``radius`` + ``height`` with a vertical axis, sphere ``radius``), so a report compares object by
object with the truth. On top of interfaces.md s.2 the report carries the paper's scene-analysis
output (``obstacle_analysis``, ``workspace_summary``, ``safe_to_move``) and what planning needs for
its extra clearance (``uncertainty_m``, ``fit_residual_m``, ``points``). Labels are sanitised.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from robonav.text import MAX_LABEL_CHARS, sanitize_label

REPORT_FORMAT = "robonav-report/1"

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]
ShapeName = Literal["box", "cylinder", "sphere"]
ZoneName = Literal["inside", "outside", "critical"]
RiskName = Literal["low", "medium", "high"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ReportObject(_Model):
    """One perceived obstacle."""

    id: Annotated[str, Field(min_length=1, max_length=64)]
    label: Annotated[str, Field(max_length=MAX_LABEL_CHARS)]
    shape: ShapeName
    position: Vec3
    size: tuple[Positive, Positive, Positive] | None = None
    yaw: Finite = 0.0
    radius: Positive | None = None
    height: Positive | None = None
    zone: ZoneName
    points: Annotated[int, Field(ge=0)] = Field(..., description="depth pixels of the object at the processing resolution")
    distance_to_tcp_m: Finite
    risk: RiskName
    # --- beyond interfaces.md s.2 (optional extensions)
    distance_to_robot_m: Finite | None = None
    distance_to_goal_m: Finite | None = None
    distance_to_path_m: Finite | None = None
    footprint_radius_m: NonNeg = 0.0
    position_paper: Vec3 | None = Field(None, description="the paper's p_i: mean of the ground-support region B_i")
    uncertainty_m: NonNeg = 0.0
    fit_residual_m: NonNeg = 0.0
    shape_scores: dict[ShapeName, NonNeg] = Field(default_factory=dict)
    grounded: bool = True
    occluded: bool = False
    source: str = ""

    @field_validator("label", mode="before")
    @classmethod
    def _clean_label(cls, v):
        return sanitize_label(v)

    @model_validator(mode="after")
    def _shape_fields(self) -> "ReportObject":
        if self.shape == "box" and self.size is None:
            raise ValueError(f"object {self.id}: a box needs 'size'")
        if self.shape == "cylinder" and (self.radius is None or self.height is None):
            raise ValueError(f"object {self.id}: a cylinder needs 'radius' and 'height'")
        if self.shape == "sphere" and self.radius is None:
            raise ValueError(f"object {self.id}: a sphere needs 'radius'")
        return self

    @property
    def dims(self) -> tuple[float, ...]:
        """Primitive dims: box (sx, sy, sz), cylinder (r, h), sphere (r,) [m]."""
        if self.shape == "box":
            return tuple(self.size)
        if self.shape == "cylinder":
            return (self.radius, self.height)
        return (self.radius,)

    @property
    def top_z(self) -> float:
        return self.position[2] + {"box": lambda: self.size[2], "cylinder": lambda: self.height,
                                   "sphere": lambda: 2 * self.radius}[self.shape]()


class ObstacleAnalysis(_Model):
    """The paper's per-obstacle scene analysis (``obstacle_analysis`` of the Scene Analysis Prompt)."""

    id: str
    label: Annotated[str, Field(max_length=MAX_LABEL_CHARS)]
    zone: ZoneName
    risk: RiskName
    distance_to_tcp_m: Finite
    distance_to_robot_m: Finite | None = None
    reason: Annotated[str, Field(max_length=300)]

    @field_validator("label", mode="before")
    @classmethod
    def _clean_label(cls, v):
        return sanitize_label(v)


class FloorEstimate(_Model):
    normal: Vec3
    offset_m: Finite
    inliers: Annotated[int, Field(ge=0)]
    rms_m: NonNeg
    fitted: bool


class OccupancySummary(_Model):
    """The volumetric map after this frame (:mod:`robonav.perception.occupancy`): cell size, views
    fused, and the cells above the floor by label."""

    resolution_m: Positive
    views: Annotated[int, Field(ge=0)]
    free_cells: Annotated[int, Field(ge=0)]
    occupied_cells: Annotated[int, Field(ge=0)]
    unknown_cells: Annotated[int, Field(ge=0)]


class SceneReport(_Model):
    """What OSUM returns: ``robonav-report/1``."""

    format: Literal["robonav-report/1"] = REPORT_FORMAT
    objects: list[ReportObject] = Field(default_factory=list)
    obstacle_count: Annotated[int, Field(ge=0)]
    min_obstacle_distance_m: Finite | None = Field(
        None, description="smallest distance robot collision geometry <-> perceived obstacle; null without obstacles")
    workspace_summary: Annotated[str, Field(max_length=2000)]
    safe_to_move: bool
    timing_s: dict[str, NonNeg] = Field(default_factory=dict)
    # --- beyond interfaces.md s.2
    obstacle_analysis: list[ObstacleAnalysis] = Field(default_factory=list)
    zone_counts: dict[ZoneName, Annotated[int, Field(ge=0)]] = Field(default_factory=dict)
    safety_reasons: list[str] = Field(default_factory=list)
    goal: Vec3 | None = None
    tcp_position: Vec3 | None = None
    q: list[Finite] | None = None
    workspace_visible_fraction: Annotated[float, Field(ge=0, le=1)] = 1.0
    view_blocked: bool = False
    floor: FloorEstimate | None = None
    detector: str = "geometric"
    noise: bool = True
    seed: int = 0
    support_estimator: Literal["footprint", "paper"] = "footprint"
    image_size: tuple[int, int] = (640, 480)
    processing_size: tuple[int, int] = (640, 480)
    occupancy: OccupancySummary | None = None

    @model_validator(mode="after")
    def _consistent(self) -> "SceneReport":
        if self.obstacle_count != len(self.objects):
            raise ValueError(f"obstacle_count {self.obstacle_count} != number of objects {len(self.objects)}")
        ids = [o.id for o in self.objects]
        if len(set(ids)) != len(ids):
            raise ValueError("object ids must be unique")
        if self.min_obstacle_distance_m is not None and not math.isfinite(self.min_obstacle_distance_m):
            raise ValueError("min_obstacle_distance_m must be finite")
        return self

    def to_json(self, indent: int | None = 2) -> str:
        return self.model_dump_json(indent=indent)


def parse_report(text: str) -> SceneReport:
    """Validate report JSON text (raises pydantic's ValidationError on a bad report)."""
    return SceneReport.model_validate_json(text)
