"""The ``robonav-scene/1`` scene file (see README "Scene files" and shared/interfaces.md s.1).

Frame: robot base frame (origin at the base centre on the ground plane z = 0, x forward, y left,
z up); metres, radians. ``position`` is the centre of an object's bottom face (its ground-support
point). Every field is validated on load; a bad file raises :class:`SceneError` whose message
names the offending field (``objects[2].radius: ...``).

Untrusted input: a file is read up to :class:`robonav.limits.SceneLimits` ``max_file_bytes`` and
must be UTF-8 (a byte-order mark is allowed); its JSON may not nest deeper than ``max_nesting``,
repeat a key, or hold a non-finite or out-of-range number; object and goal counts are checked
before the objects are validated. The scene's ``name`` must be printable (it names the MuJoCo
model); an object ``label`` is made printable (control sequences dropped); object ids are safe names (they become MuJoCo names: :data:`robonav.text.SAFE_NAME_RULE`).
Positions, goals, sizes, speeds and motion times are bounded (``SceneLimits``); no object may lie
entirely below the floor z = 0, at the start or where its motion ends. A box's ``yaw`` is
normalised to [-pi, pi]; a goal's ``quat_wxyz`` to unit length.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import (AfterValidator, BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator,
                      model_validator)

from robonav.errors import InputError
from robonav.limits import DEFAULT_SCENE_LIMITS, SceneLimits
from robonav.text import SAFE_NAME_RULE, first_unprintable, is_safe_name, printable
from robonav.world import mesh_file

SCENE_FORMAT = "robonav-scene/1"

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]


def _wrap_angle(a: float) -> float:
    """``a`` [rad] as the same direction in [-pi, pi] (exact for any finite ``a``)."""
    return math.remainder(a, 2.0 * math.pi)


#: An angle about z [rad], normalised to [-pi, pi] on validation.
Yaw = Annotated[float, Field(allow_inf_nan=False), AfterValidator(_wrap_angle)]


def _printable_text(what: str, v: str) -> str:
    bad = first_unprintable(v)
    if bad is not None:
        i, ch = bad
        raise ValueError(f"{what} must be printable text: character U+{ord(ch):04X} at index {i}")
    return v


def _unit_quat(q):
    """``q`` (4 numbers) scaled to unit length (ValueError for a zero quaternion)."""
    if q is None:
        return q
    big = max(abs(v) for v in q)
    norm = big * math.sqrt(sum((v / big) ** 2 for v in q)) if big > 0 else 0.0   # no overflow
    if not norm >= 1e-6:
        raise ValueError("quaternion must have a nonzero norm")
    if abs(norm - 1.0) > 1e-9:
        q = tuple(v / norm for v in q)
    return q


Quat = tuple[Finite, Finite, Finite, Finite]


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

    @field_validator("id")
    @classmethod
    def _safe_id(cls, v: str) -> str:
        if not is_safe_name(v):
            raise ValueError(f"{v[:80]!r} is not a safe id ({SAFE_NAME_RULE})")
        return v

    @field_validator("label")
    @classmethod
    def _printable_label(cls, v: str) -> str:
        return printable(v, 200)   # free text: made printable (control sequences dropped), never refused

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
    yaw: Yaw = 0.0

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


class MeshObject(_Object):
    """A closed triangle mesh from a file (an extension of ``robonav-scene/1``, see the README
    "Mesh objects" and :mod:`robonav.world.mesh_file`): ``file`` (OBJ / STL / PLY; relative to the
    scene file's folder, absolute, or ``robonav:<path>`` for a shipped mesh), ``scale`` (one factor
    or three per-axis factors, file units -> m), orientation ``yaw`` [rad] about z or ``quat_wxyz``
    (not both); ``position`` is the centre of the bottom face of the placed mesh's axis-aligned
    bounding box. Loaded from a file, a relative ``file`` is stored resolved (absolute)."""

    shape: Literal["mesh"]
    file: Annotated[str, Field(min_length=1, max_length=1000)]
    scale: Positive | tuple[Positive, Positive, Positive] = 1.0
    yaw: Yaw | None = None
    quat_wxyz: Quat | None = None

    @field_validator("file")
    @classmethod
    def _readable_mesh(cls, v: str, info: ValidationInfo) -> str:
        _printable_text("the file name", v)
        base = (info.context or {}).get("base_dir") if info.context is not None else None
        path = mesh_file.resolve_mesh_path(v, base)
        limits = (info.context or {}).get("limits", DEFAULT_SCENE_LIMITS)
        mesh_file.load_mesh(path, limits)   # ValueError naming the problem
        return v if v.startswith(mesh_file.PACKAGE_PREFIX) or Path(v).is_absolute() else str(path.resolve())

    @field_validator("quat_wxyz")
    @classmethod
    def _unit(cls, q):
        return _unit_quat(q)

    @model_validator(mode="after")
    def _one_orientation(self) -> "MeshObject":
        if self.yaw is not None and self.quat_wxyz is not None:
            raise ValueError("give yaw or quat_wxyz, not both")
        ext = self.placement.local_vertices.max(axis=0) - self.placement.local_vertices.min(axis=0)
        small = DEFAULT_SCENE_LIMITS.min_mesh_extent_m
        if not ext.min() >= small:
            raise ValueError(f"scale: the placed mesh's extents {np.round(ext, 5).tolist()} m include one under "
                             f"{small:g} m (SceneLimits.min_mesh_extent_m)")
        return self

    @property
    def quat(self) -> tuple[float, float, float, float]:
        """Orientation (w, x, y, z) of the mesh file in the base frame."""
        if self.quat_wxyz is not None:
            return self.quat_wxyz
        return mesh_file.yaw_quat(self.yaw or 0.0)

    @property
    def path(self) -> Path:
        return mesh_file.resolve_mesh_path(self.file)

    @property
    def mesh(self) -> "mesh_file.MeshData":
        return mesh_file.load_mesh(self.path)

    @property
    def placement(self) -> "mesh_file.Placement":
        return mesh_file.place_vertices(self.mesh, self.scale, self.quat)

    @property
    def height(self) -> float:
        return self.placement.height

    @property
    def footprint_radius(self) -> float:
        return self.placement.footprint_radius


SceneObject = Annotated[Union[BoxObject, CylinderObject, SphereObject, MeshObject], Field(discriminator="shape")]


class GoalPose(_Strict):
    position: Vec3
    quat_wxyz: Quat | None = None

    @field_validator("quat_wxyz")
    @classmethod
    def _unit(cls, q):
        return _unit_quat(q)


Joint7 = tuple[Finite, Finite, Finite, Finite, Finite, Finite, Finite]


class Scene(_Strict):
    format: Literal["robonav-scene/1"]
    name: Annotated[str, Field(min_length=1, max_length=200)]
    start: Literal["home", "retract"] | Joint7 = "home"
    goals: list[Union[Vec3, GoalPose]] = Field(default_factory=list)
    objects: list[SceneObject] = Field(default_factory=list)

    @field_validator("name")
    @classmethod
    def _printable_name(cls, v: str) -> str:
        return _printable_text("the name", v)

    @model_validator(mode="after")
    def _unique_ids(self) -> "Scene":
        seen: set[str] = set()
        for i, o in enumerate(self.objects):
            if o.id in seen:
                raise ValueError(f"objects[{i}].id: duplicate id '{o.id}'")
            seen.add(o.id)
        return self

    @model_validator(mode="after")
    def _within_limits(self) -> "Scene":
        check_scene_limits(self)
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
        """The start joint configuration (7,) [rad] for ``robot`` (a RobotModel); a start outside
        the robot's joint limits is bad input (:class:`SceneError` naming the joints)."""
        if isinstance(self.start, str):
            return robot.keyframe(self.start)
        q = np.array(self.start, dtype=float)
        if not robot.within_limits(q):
            lo, hi = robot.q_lower, robot.q_upper
            bad = [f"q{j + 1} = {q[j]:.4g} rad not in [{lo[j]:.4f}, {hi[j]:.4f}]" for j in range(len(q))
                   if not lo[j] <= q[j] <= hi[j]]
            raise SceneError(f"scene '{self.name}': start: outside the robot's joint limits: " + "; ".join(bad))
        return q

    @property
    def moving_objects(self) -> list:
        return [o for o in self.objects if o.moving]

    def to_json(self, indent: int | None = 2) -> str:
        return self.model_dump_json(indent=indent, exclude_none=True)


def check_scene_limits(scene: "Scene", limits: SceneLimits = DEFAULT_SCENE_LIMITS) -> None:
    """Raise ``ValueError("<field>: ...")`` for the first thing in ``scene`` beyond ``limits``
    (counts, coordinates, extents, speeds, motion times) or an object entirely below the floor."""
    lim = limits
    if len(scene.objects) > lim.max_objects:
        raise ValueError(f"objects: {len(scene.objects)} objects, at most {lim.max_objects} (SceneLimits.max_objects)")
    if len(scene.goals) > lim.max_goals:
        raise ValueError(f"goals: {len(scene.goals)} goals, at most {lim.max_goals} (SceneLimits.max_goals)")

    def coords(where: str, p) -> None:
        if not all(abs(v) <= lim.max_coordinate_m for v in p):
            raise ValueError(f"{where}: {[round(float(v), 3) for v in p]} lies beyond {lim.max_coordinate_m:g} m "
                             f"from the base on an axis (SceneLimits.max_coordinate_m)")

    for i, g in enumerate(scene.goals):
        coords(f"goals[{i}]" if not isinstance(g, GoalPose) else f"goals[{i}].position",
               g.position if isinstance(g, GoalPose) else g)
    for i, o in enumerate(scene.objects):
        where = f"objects[{i}]"
        coords(f"{where}.position", o.position)
        height = getattr(o, "height", None)
        diameter = 2.0 * getattr(o, "footprint_radius", 0.0)
        for what, v in (("height", height), ("footprint diameter", diameter)):
            if v is not None and not v <= lim.max_extent_m:
                raise ValueError(f"{where}: {what} {v:.4g} m is larger than {lim.max_extent_m:g} m "
                                 f"(SceneLimits.max_extent_m)")
        ends = [("", np.asarray(o.position, dtype=float))]
        if o.motion is not None:
            m = o.motion
            speed = float(np.linalg.norm(m.velocity))
            if not speed <= lim.max_speed_mps:
                raise ValueError(f"{where}.motion.velocity: {speed:.4g} m/s is faster than {lim.max_speed_mps:g} m/s "
                                 f"(SceneLimits.max_speed_mps)")
            if not m.stop_s <= lim.max_motion_time_s:
                raise ValueError(f"{where}.motion.stop_s: {m.stop_s:g} s is later than {lim.max_motion_time_s:g} s "
                                 f"(SceneLimits.max_motion_time_s)")
            end = o.position_at(m.stop_s)
            coords(f"{where}.motion: where it stops", end)
            ends.append((" where its motion stops", end))
        if height is not None:
            for when, p in ends:
                if p[2] + height < 0.0:
                    raise ValueError(f"{where}: entirely below the floor z = 0{when} (top at z = {p[2] + height:.3f} m)")


def _format_errors(err: ValidationError, source: str) -> str:
    lines = []
    for e in err.errors():
        loc = ""
        for part in e["loc"]:
            if isinstance(part, int):
                loc += f"[{part}]"
            elif part in ("box", "cylinder", "sphere", "mesh", "tuple[float, float, float]", "GoalPose",
                          "function-after[_ordered(), Motion]", "literal['home','retract']", "json-or-python[json=list[...],python=chain[is-instance[list],function-wrap[validate_list()]]]"):
                continue  # union-branch tags pydantic puts in the location
            elif str(part).startswith(("tuple[", "function-", "literal[", "json-or-python")):
                continue
            else:  # a key from the file: shown escaped unless it is a plain name
                loc += ("." if loc else "") + (str(part) if is_safe_name(part) else repr(str(part)[:40]))
        msg = e["msg"]
        if msg.startswith("Value error, "):  # our validators' messages
            msg = msg[len("Value error, "):]
            head = msg.split(":", 1)[0]
            if not loc and head.startswith(("objects", "goals", "start", "name")):
                lines.append(msg)   # the message names its own field
                continue
        if e["type"] == "union_tag_invalid":
            msg = "unknown shape " + repr(e.get("input", {}).get("shape") if isinstance(e.get("input"), dict) else e.get("input")) + " (valid: box, cylinder, sphere, mesh)"
        elif e["type"] == "union_tag_not_found":
            msg = "missing field 'shape' (valid: box, cylinder, sphere, mesh)"
        lines.append(f"{loc or '<root>'}: {msg}")
    # pydantic reports each failed union branch; keep the list short and unique
    uniq = list(dict.fromkeys(lines))
    return f"{source}: invalid scene: " + "; ".join(uniq[:8]) + (f" (+{len(uniq) - 8} more)" if len(uniq) > 8 else "")


class _DuplicateKeys(dict):
    """A JSON object that repeated a key (``duplicates``: the repeated keys)."""

    duplicates: tuple[str, ...] = ()


def _object_pairs(pairs: list) -> dict:
    d = dict(pairs)
    if len(d) != len(pairs):
        seen: set = set()
        dup = _DuplicateKeys(d)
        dup.duplicates = tuple(dict.fromkeys(k for k, _ in pairs if k in seen or seen.add(k)))
        return dup
    return d


def _loc_key(loc: str, k: str) -> str:
    k = k if is_safe_name(k) else repr(k[:40])
    return f"{loc}.{k}" if loc else k


def _first_problem(value, max_nesting: int) -> str | None:
    """The first problem of parsed JSON, as "<location>: <what>": nesting deeper than
    ``max_nesting``, a repeated key, a non-finite number or an integer beyond the float range."""
    stack = [(value, "", 1)]
    while stack:
        v, loc, depth = stack.pop()
        if isinstance(v, float) and not math.isfinite(v):
            return f"{loc or '<root>'}: numbers must be finite (NaN and infinity are refused)"
        if isinstance(v, int) and not isinstance(v, bool) and abs(v) > 1e308:
            return f"{loc or '<root>'}: number out of range ({len(str(abs(v)))} digits)"
        if isinstance(v, (dict, list)):
            if depth > max_nesting:
                return f"{loc or '<root>'}: nested deeper than {max_nesting} levels (SceneLimits.max_nesting)"
            if isinstance(v, _DuplicateKeys):
                return f"{loc or '<root>'}: duplicate key {v.duplicates[0]!r} (each key may appear once)"
            items = ([(_loc_key(loc, str(k)), x) for k, x in v.items()] if isinstance(v, dict)
                     else [(f"{loc}[{i}]", x) for i, x in enumerate(v)])
            stack.extend((x, sub, depth + 1) for sub, x in reversed(items))
    return None


def parse_scene(text: str, source: str = "<scene>", limits: SceneLimits = DEFAULT_SCENE_LIMITS,
                base_dir: str | Path | None = None) -> Scene:
    """Parse and validate scene JSON text; raises :class:`SceneError` naming the field. A mesh
    object's relative ``file`` is found under ``base_dir`` (default: the working directory).

    Sizes first (``limits``: text length, JSON nesting, object and goal counts), then the JSON's
    numbers and keys, then every field (pydantic)."""
    if len(text) > limits.max_file_bytes:
        raise SceneError(f"{source}: scene text of {len(text)} characters is larger than {limits.max_file_bytes} "
                         f"bytes (SceneLimits.max_file_bytes)")
    try:
        raw = json.loads(text, object_pairs_hook=_object_pairs)
    except RecursionError:
        raise SceneError(f"{source}: not a scene: JSON nested deeper than {limits.max_nesting} levels "
                         f"(SceneLimits.max_nesting)") from None
    except json.JSONDecodeError as e:
        raise SceneError(f"{source}: not valid JSON: {e}") from None
    except ValueError as e:   # an integer literal beyond Python's digit limit
        what = "a number with too many digits" if "integer string conversion" in str(e) else str(e)[:200]
        raise SceneError(f"{source}: not valid JSON: {what}") from None
    bad = _first_problem(raw, limits.max_nesting)
    if bad:
        raise SceneError(f"{source}: invalid scene: {bad}")
    if not isinstance(raw, dict):
        raise SceneError(f"{source}: <root>: a scene must be a JSON object, got {type(raw).__name__}")
    fmt_tag = raw.get("format")
    if fmt_tag != SCENE_FORMAT:
        raise SceneError(f"{source}: format: expected '{SCENE_FORMAT}', got {str(fmt_tag)[:80]!r}")
    for key, cap, name in (("objects", limits.max_objects, "max_objects"), ("goals", limits.max_goals, "max_goals")):
        if isinstance(raw.get(key), list) and len(raw[key]) > cap:
            raise SceneError(f"{source}: invalid scene: {key}: {len(raw[key])} {key}, at most {cap} "
                             f"(SceneLimits.{name})")
    try:
        scene = Scene.model_validate_json(text, context={"base_dir": base_dir, "limits": limits})
    except ValidationError as e:
        raise SceneError(_format_errors(e, source)) from None
    if limits != DEFAULT_SCENE_LIMITS:   # the model checked the default limits; these are others
        try:
            check_scene_limits(scene, limits)
        except ValueError as e:
            raise SceneError(f"{source}: invalid scene: {e}") from None
    return scene


def load_scene(path: str | Path, limits: SceneLimits = DEFAULT_SCENE_LIMITS) -> Scene:
    """Read and validate a scene file: at most ``limits.max_file_bytes`` bytes are read (a larger
    file is refused unread), UTF-8 (with or without a byte-order mark)."""
    path = Path(path)
    cap = limits.max_file_bytes
    try:
        with path.open("rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size > cap:
                raise SceneError(f"{path}: scene file of {size} bytes is larger than {cap} bytes "
                                 f"(SceneLimits.max_file_bytes)")
            data = f.read(cap + 1)
    except OSError as e:
        raise SceneError(f"{path}: cannot read scene file: {e.strerror or e}") from None
    if len(data) > cap:
        raise SceneError(f"{path}: scene file larger than {cap} bytes (SceneLimits.max_file_bytes)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise SceneError(f"{path}: not UTF-8 text: byte 0x{data[e.start]:02x} at offset {e.start}") from None
    return parse_scene(text, source=str(path), limits=limits, base_dir=path.parent)
