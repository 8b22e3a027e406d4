"""Memory entries m_i = (E_i, tau_i, c_i, r_i) and retrieval hits.

* ``E``  (``embedding``): the scene descriptor of :mod:`robonav.memory.descriptor`.
* ``tau`` (``trajectory``): joint waypoints (M, 7) [rad] that moved the arm from the entry's
  start to its goal without contact (empty for an entry that records a failure).
* ``c``  (``safety``): the safety context that worked: planner, velocity scale, base safety
  margin, and the measured true minimum clearance and duration.
* ``r``  (``recovery``): what failed first (planner, kind, parameters) and what then worked.
"""

from __future__ import annotations

import json
import uuid
from datetime import datetime, timezone
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from robonav.memory.descriptor import DESCRIPTOR_VERSION

Finite = Annotated[float, Field(allow_inf_nan=False)]


class Attempt(BaseModel):
    """One plan call of an episode: the parameters and what came of it."""

    model_config = ConfigDict(extra="ignore")
    planner: str
    velocity_scale: Finite
    safety_margin_m: Finite
    status: str                        # reached | stopped | refused | failed
    kind: str | None = None            # failure kind when not reached
    seeded: bool = False               # a remembered trajectory was offered as the seed


class SafetyContext(BaseModel):
    """c_i: the parameters that worked and what they achieved."""

    model_config = ConfigDict(extra="ignore")
    planner: str | None = None
    velocity_scale: Finite | None = None
    safety_margin_m: Finite | None = None
    min_clearance_m: Finite | None = None
    execution_time_s: Finite | None = None
    planning_time_s: Finite | None = None


class Recovery(BaseModel):
    """r_i: the failed attempts in order, then the attempt that worked (None if none did)."""

    model_config = ConfigDict(extra="ignore")
    failed: list[Attempt] = Field(default_factory=list)
    worked: Attempt | None = None


class MemoryEntry(BaseModel):
    """One stored experience. ``embedding`` is E_i; ``trajectory`` is tau_i."""

    model_config = ConfigDict(extra="ignore")
    id: str = Field(default_factory=lambda: uuid.uuid4().hex)
    created: str = Field(default_factory=lambda: datetime.now(timezone.utc).isoformat(timespec="seconds"))
    descriptor_version: int = DESCRIPTOR_VERSION
    scene: str = ""
    goal: tuple[Finite, Finite, Finite]
    start_q: list[Finite]
    embedding: list[Finite]
    success: bool
    trajectory: list[list[Finite]] = Field(default_factory=list)
    safety: SafetyContext = Field(default_factory=SafetyContext)
    recovery: Recovery = Field(default_factory=Recovery)
    replans: int = 0
    obstacle_count: int = 0

    def metadata(self) -> dict:
        """Flat scalar metadata for ChromaDB filters (the full entry is the document)."""
        return {
            "success": self.success, "scene": self.scene[:200], "created": self.created,
            "descriptor_version": self.descriptor_version,
            "planner": self.safety.planner or "", "replans": self.replans,
            "obstacle_count": self.obstacle_count, "has_trajectory": bool(self.trajectory),
        }

    def document(self) -> str:
        return self.model_dump_json(exclude={"embedding"})

    @classmethod
    def from_document(cls, doc: str, embedding) -> "MemoryEntry":
        data = json.loads(doc)
        data["embedding"] = [float(v) for v in embedding] if embedding is not None else []
        return cls.model_validate(data)


class MemoryHit(BaseModel):
    """A retrieved entry with its kappa similarity (and the squared descriptor distance)."""

    entry: MemoryEntry
    kappa: float
    distance: float

    def summary(self) -> dict:
        """The hit as it appears in a run record's ``mem`` step (``output.hits``)."""
        e = self.entry
        return {
            "id": e.id, "similarity": round(self.kappa, 4), "kappa": round(self.kappa, 4),
            "distance": round(self.distance, 4), "scene": e.scene, "success": e.success,
            "planner": e.safety.planner, "velocity_scale": e.safety.velocity_scale,
            "safety_margin_m": e.safety.safety_margin_m, "min_clearance_m": e.safety.min_clearance_m,
            "failed_planners": [a.planner for a in e.recovery.failed],
            "failed_kinds": [a.kind for a in e.recovery.failed],
            "trajectory_points": len(e.trajectory), "replans": e.replans, "goal": list(e.goal),
        }
