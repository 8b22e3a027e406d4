"""Property-based tests (Hypothesis) over the scene schema ``robonav-scene/1``.

* A valid scene round-trips through its JSON, and what is accepted keeps the schema's promises
  (finite numbers inside ``SceneLimits``, safe ids, printable text, nothing below the floor,
  yaw in [-pi, pi], unit quaternions).
* Any mutation of a valid scene with hostile values, any text, any bytes: ``parse_scene`` /
  ``load_scene`` return a scene that keeps those promises or raise ``SceneError``, nothing else.
* Every accepted scene compiles into the MuJoCo world (the ids become MuJoCo names).

Seeded and deterministic (``derandomize``; no example database).
"""

from __future__ import annotations

import copy
import json
import math

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hostile_inputs import BASE, LIM

from robonav.text import SAFE_NAME, is_safe_name
from robonav.world.scene import GoalPose, Scene, SceneError, load_scene, parse_scene
from robonav.world.simulator import build_world_xml

SETTINGS = settings(derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

coord = st.floats(-1.5, 1.5, allow_nan=False)
pos = st.tuples(coord, coord, st.floats(-0.05, 0.8, allow_nan=False))
extent = st.floats(0.005, 0.6, allow_nan=False)
text = st.text(st.characters(codec="utf-8"), max_size=60)
printable_text = text.filter(str.isprintable)
ids = st.from_regex(SAFE_NAME, fullmatch=True)
motion = st.fixed_dictionaries({
    "velocity": st.tuples(*[st.floats(-0.5, 0.5, allow_nan=False)] * 2, st.just(0.0)),
    "start_s": st.floats(0, 5, allow_nan=False), "stop_s": st.floats(5.01, 9.0, allow_nan=False)})


def _obj(shape: str, **fields):
    return st.fixed_dictionaries({"shape": st.just(shape), "position": pos, **fields},
                                 optional={"label": printable_text, "motion": motion})


objects = st.lists(st.one_of(
    _obj("box", size=st.tuples(extent, extent, extent), yaw=st.floats(-1e300, 1e300, allow_nan=False)),
    _obj("cylinder", radius=extent, height=extent),
    _obj("sphere", radius=extent)), max_size=6)
goals = st.lists(st.one_of(
    st.tuples(coord, coord, coord),
    st.fixed_dictionaries({"position": st.tuples(coord, coord, coord)},
                          optional={"quat_wxyz": st.tuples(*[st.floats(-1e3, 1e3, allow_nan=False)] * 4)
                                    .filter(lambda q: math.hypot(*q) > 1e-3)})), max_size=4)


@st.composite
def valid_scene_dicts(draw):
    objs = draw(objects)
    names = draw(st.lists(ids, min_size=len(objs), max_size=len(objs), unique=True))
    for o, i in zip(objs, names):
        o["id"] = i
        h = o.get("height", 2 * o.get("radius", 0.0)) if o["shape"] != "box" else o["size"][2]
        z = max(o["position"][2], -0.5 * h)      # not entirely below the floor
        o["position"] = (o["position"][0], o["position"][1], z)
        if "motion" in o:
            o["motion"]["velocity"] = (*o["motion"]["velocity"][:2], 0.0)
    return {"format": "robonav-scene/1", "name": draw(printable_text.filter(lambda s: 1 <= len(s) <= 200)),
            "start": draw(st.one_of(st.just("home"), st.just("retract"))), "goals": draw(goals), "objects": objs}


def assert_promises(s: Scene) -> None:
    """What every accepted scene guarantees to the rest of the system."""
    assert s.name.isprintable() and len(s.objects) <= LIM.max_objects and len(s.goals) <= LIM.max_goals
    seen = set()
    for o in s.objects:
        assert is_safe_name(o.id) and o.id not in seen and o.label.isprintable()
        seen.add(o.id)
        assert all(math.isfinite(v) and abs(v) <= LIM.max_coordinate_m for v in o.position)
        assert math.isfinite(o.footprint_radius) and 2 * o.footprint_radius <= LIM.max_extent_m
        assert math.isfinite(o.height) and 0 < o.height <= LIM.max_extent_m
        assert o.position[2] + o.height >= 0
        if hasattr(o, "yaw"):
            assert -math.pi <= o.yaw <= math.pi
        if o.motion is not None:
            assert np.linalg.norm(o.motion.velocity) <= LIM.max_speed_mps
            end = o.position_at(o.motion.stop_s)
            assert np.all(np.isfinite(end)) and end[2] + o.height >= 0
    for g in s.goals:
        p = g.position if isinstance(g, GoalPose) else g
        assert all(math.isfinite(v) and abs(v) <= LIM.max_coordinate_m for v in p)
        if isinstance(g, GoalPose) and g.quat_wxyz is not None:
            assert abs(np.linalg.norm(g.quat_wxyz) - 1.0) < 1e-6


@SETTINGS
@given(valid_scene_dicts())
def test_valid_scenes_round_trip_and_keep_the_promises(d):
    s = parse_scene(json.dumps(d))
    assert_promises(s)
    assert parse_scene(s.to_json()) == s
    for o, raw in zip(s.objects, d["objects"]):
        if raw["shape"] == "box" and abs(raw["yaw"]) < 1e6:   # the same direction, normalised
            assert math.cos(o.yaw) == pytest.approx(math.cos(raw["yaw"]), abs=1e-6)
            assert math.sin(o.yaw) == pytest.approx(math.sin(raw["yaw"]), abs=1e-6)


HOSTILE_VALUES = st.one_of(
    st.sampled_from([None, True, 0, -1, 10 ** 400, 1e308, -1e308, 5e-324, 1e15, "", "\x00", "\x1b[2J", "NaN",
                     [], {}, [[[[]]]], [1e308] * 3, [0, 0], [0, 0, 0, 0], {"shape": "box"}, "o 1", "\u202e", "a" * 300]),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(), text,
    st.lists(st.floats(allow_nan=False), max_size=8),
    st.recursive(st.none() | st.booleans() | st.floats() | text,
                 lambda c: st.lists(c, max_size=3) | st.dictionaries(text, c, max_size=3), max_leaves=8))


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, path + (i,))


BASE_PATHS = list(_paths(json.loads(json.dumps(BASE))))


@settings(SETTINGS, max_examples=300)
@given(st.lists(st.tuples(st.sampled_from(BASE_PATHS), HOSTILE_VALUES, st.booleans()), min_size=1, max_size=3))
def test_hostile_mutations_are_refused_or_keep_the_promises(edits):
    d = json.loads(json.dumps(BASE))
    for path, value, as_new_key in edits:
        node = d
        try:
            for k in path[:-1]:
                node = node[k]
            if not path:
                d = value
            elif as_new_key and isinstance(node, dict):
                node[f"{path[-1]}_extra"] = value
            else:
                node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    try:
        txt = json.dumps(d)
    except (ValueError, TypeError):
        return
    try:
        s = parse_scene(txt)
    except SceneError as e:
        assert str(e) and all(ch.isprintable() for ch in str(e))
        return
    assert_promises(s)


@SETTINGS
@given(st.one_of(text, st.text(max_size=400), st.from_regex(r'\{"format": "robonav-scene/1".*', fullmatch=True)))
def test_any_text_is_a_scene_or_a_scene_error(t):
    try:
        assert_promises(parse_scene(t))
    except SceneError:
        pass


@SETTINGS
@given(st.binary(max_size=300), st.integers(0, 200))
def test_any_bytes_in_a_file_are_a_scene_or_a_scene_error(tmp_path_factory, data, cut):
    f = tmp_path_factory.mktemp("bytes") / "scene.json"
    good = json.dumps(BASE).encode()
    f.write_bytes(good[:cut] + data + good[cut:])   # garbage spliced into a valid file
    try:
        assert_promises(load_scene(f))
    except SceneError:
        pass


@settings(SETTINGS, max_examples=25)
@given(valid_scene_dicts())
def test_accepted_scenes_compile_into_the_mujoco_world(d):
    s = parse_scene(json.dumps(d))
    model = mujoco.MjModel.from_xml_string(build_world_xml(s))
    for o in s.objects:
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "obj:" + o.id) >= 0


def test_a_copy_of_the_base_scene_is_valid():
    """The base the mutations start from is itself accepted (else they would prove nothing)."""
    assert_promises(parse_scene(json.dumps(copy.deepcopy(BASE))))
