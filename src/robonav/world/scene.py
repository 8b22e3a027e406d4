"""The ``robonav-scene/1`` scene file (see README "Scene files" and shared/interfaces.md s.1).

Frame: robot base frame (origin at the base centre on the ground plane z = 0, x forward, y left,
z up); metres, radians. ``position`` is the centre of an object's bottom face (its ground-support
point). Every field is validated on load; a bad file raises :class:`SceneError` whose message
names the offending field (``objects[2].radius: ...``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from robonav.errors import InputError

SCENE_FORMAT = "robonav-scene/1"

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]


class SceneError(InputError):
    """A scene file that cannot be used; the message names the field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class Leg(_Strict):
    """One more piece of a motion: ``velocity`` [m/s] (zeros: a pause) for ``duration_s`` [s]."""

    velocity: Vec3
    duration_s: Positive


class Motion(_Strict):
    """Piecewise constant-velocity motion of an obstacle: ``velocity`` [m/s] in the base frame
    between ``start_s`` and ``stop_s`` [s] after the first trajectory starts executing, then each
    of ``legs`` (optional) in turn; at rest before ``start_s`` and after the last piece."""

    velocity: Vec3
    start_s: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    stop_s: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    legs: tuple[Leg, ...] | None = None

    @model_validator(mode="after")
    def _ordered(self) -> "Motion":
        if self.stop_s <= self.start_s:
            raise ValueError(f"stop_s ({self.stop_s}) must be greater than start_s ({self.start_s})")
        return self

    def pieces(self) -> list[tuple[float, float, np.ndarray]]:
        """(t_from [s], t_to [s], velocity (3,) [m/s]) of every piece, in order."""
        out = [(float(self.start_s), float(self.stop_s), np.array(self.velocity, dtype=float))]
        t = float(self.stop_s)
        for leg in self.legs or ():
            out.append((t, t + float(leg.duration_s), np.array(leg.velocity, dtype=float)))
            t += float(leg.duration_s)
        return out

    @property
    def end_s(self) -> float:
        """When the last piece ends [s] (``stop_s`` without legs)."""
        return self.pieces()[-1][1]


class _Object(_Strict):
    id: Annotated[str, Field(min_length=1, max_length=64)]
    label: Annotated[str, Field(max_length=200)] = ""
    position: Vec3
    motion: Motion | None = None

    @property
    def moving(self) -> bool:
        return self.motion is not None

    def position_at(self, t: float) -> np.ndarray:
        """Support point [m] at ``t`` seconds after execution started."""
        p = np.array(self.position, dtype=float)
        if self.motion is None or t <= self.motion.start_s:
            return p
        for a, b, v in self.motion.pieces():
            if t <= a:
                break
            p = p + (min(t, b) - a) * v
        return p

    def velocity_at(self, t: float) -> np.ndarray:
        """Velocity (3,) [m/s] at ``t`` (the piece with t_from <= t < t_to; zero at rest)."""
        for a, b, v in (self.motion.pieces() if self.motion is not None else []):
            if a <= t < b:
                return v.copy()
        return np.zeros(3)


class BoxObject(_Object):
    shape: Literal["box"]
    size: tuple[Positive, Positive, Positive]
    yaw: Finite = 0.0

    @property
    def height(self) -> float:
        return self.size[2]

    @property
    def footprint_radius(self) -> float:
        return 0.5 * math.hypot(self.size[0], self.size[1])


class CylinderObject(_Object):
    shape: Literal["cylinder"]
    radius: Positive
    height: Positive

    @property
    def footprint_radius(self) -> float:
        return self.radius


class SphereObject(_Object):
    shape: Literal["sphere"]
    radius: Positive

    @property
    def height(self) -> float:
        return 2.0 * self.radius

    @property
    def footprint_radius(self) -> float:
        return self.radius


SceneObject = Annotated[Union[BoxObject, CylinderObject, SphereObject], Field(discriminator="shape")]


class GoalPose(_Strict):
    position: Vec3
    quat_wxyz: tuple[Finite, Finite, Finite, Finite] | None = None

    @field_validator("quat_wxyz")
    @classmethod
    def _unit(cls, q):
        if q is not None and math.sqrt(sum(v * v for v in q)) < 1e-6:
            raise ValueError("quaternion must have a nonzero norm")
        return q


Joint7 = tuple[Finite, Finite, Finite, Finite, Finite, Finite, Finite]


class Scene(_Strict):
    format: Literal["robonav-scene/1"]
    name: Annotated[str, Field(min_length=1, max_length=200)]
    start: Literal["home", "retract"] | Joint7 = "home"
    goals: list[Union[Vec3, GoalPose]] = Field(default_factory=list)
    objects: list[SceneObject] = Field(default_factory=list)

    @model_validator(mode="after")
    def _unique_ids(self) -> "Scene":
        seen: set[str] = set()
        for i, o in enumerate(self.objects):
            if o.id in seen:
                raise ValueError(f"objects[{i}].id: duplicate id '{o.id}'")
            seen.add(o.id)
        return self

    # ------------------------------------------------------------------ convenience
    def goal(self, index: int) -> GoalPose:
        if not 0 <= index < len(self.goals):
            raise InputError(f"--goal-index {index}: scene '{self.name}' has {len(self.goals)} goals "
                             f"(valid: 0..{len(self.goals) - 1})" if self.goals else
                             f"--goal-index {index}: scene '{self.name}' has no goals")
        g = self.goals[index]
        return g if isinstance(g, GoalPose) else GoalPose(position=g)

    def start_q(self, robot) -> np.ndarray:
        """The start joint configuration (7,) [rad] for ``robot`` (a RobotModel)."""
        if isinstance(self.start, str):
            return robot.keyframe(self.start)
        return np.array(self.start, dtype=float)

    @property
    def moving_objects(self) -> list:
        return [o for o in self.objects if o.moving]

    def to_json(self, indent: int | None = 2) -> str:
        return self.model_dump_json(indent=indent, exclude_none=True)


def _format_errors(err: ValidationError, source: str) -> str:
    lines = []
    for e in err.errors():
        loc = ""
        for part in e["loc"]:
            if isinstance(part, int):
                loc += f"[{part}]"
            elif part in ("box", "cylinder", "sphere", "tuple[float, float, float]", "GoalPose",
                          "function-after[_ordered(), Motion]", "literal['home','retract']", "json-or-python[json=list[...],python=chain[is-instance[list],function-wrap[validate_list()]]]"):
                continue  # union-branch tags pydantic puts in the location
            elif str(part).startswith(("tuple[", "function-", "literal[", "json-or-python")):
                continue
            else:
                loc += ("." if loc else "") + str(part)
        msg = e["msg"]
        if e["type"] == "union_tag_invalid":
            msg = "unknown shape " + repr(e.get("input", {}).get("shape") if isinstance(e.get("input"), dict) else e.get("input")) + " (valid: box, cylinder, sphere)"
        elif e["type"] == "union_tag_not_found":
            msg = "missing field 'shape' (valid: box, cylinder, sphere)"
        lines.append(f"{loc or '<root>'}: {msg}")
    # pydantic reports each failed union branch; keep the list short and unique
    uniq = list(dict.fromkeys(lines))
    return f"{source}: invalid scene: " + "; ".join(uniq[:8]) + (f" (+{len(uniq) - 8} more)" if len(uniq) > 8 else "")


def _first_nonfinite(value, loc: str = "") -> str | None:
    """Location of the first NaN / infinite number in parsed JSON, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return loc or "<root>"
    if isinstance(value, dict):
        items = ((f"{loc}.{k}" if loc else str(k), v) for k, v in value.items())
    elif isinstance(value, list):
        items = ((f"{loc}[{i}]", v) for i, v in enumerate(value))
    else:
        return None
    for sub_loc, v in items:
        found = _first_nonfinite(v, sub_loc)
        if found:
            return found
    return None


def parse_scene(text: str, source: str = "<scene>") -> Scene:
    """Parse and validate scene JSON text; raises :class:`SceneError` naming the field."""
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as e:
        raise SceneError(f"{source}: not valid JSON: {e}") from None
    bad = _first_nonfinite(raw)
    if bad:
        raise SceneError(f"{source}: invalid scene: {bad}: numbers must be finite (NaN and infinity are refused)")
    if not isinstance(raw, dict):
        raise SceneError(f"{source}: <root>: a scene must be a JSON object, got {type(raw).__name__}")
    fmt_tag = raw.get("format")
    if fmt_tag != SCENE_FORMAT:
        raise SceneError(f"{source}: format: expected '{SCENE_FORMAT}', got {fmt_tag!r}")
    try:
        return Scene.model_validate_json(text)
    except ValidationError as e:
        raise SceneError(_format_errors(e, source)) from None


def load_scene(path: str | Path) -> Scene:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SceneError(f"{path}: cannot read scene file: {e.strerror}") from None
    return parse_scene(text, source=str(path))
