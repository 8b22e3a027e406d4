"""The hostile-input corpus (issue 15) and an in-process CLI runner for it.

``HOSTILE_SCENES``: name -> (file bytes, words the refusal must contain). Every one of them is
bad input: ``load_scene`` raises ``SceneError`` naming the problem and every command that takes
``--scene`` exits 2 with one line on stderr, no traceback, nothing executed. ``SAFE_SCENES``:
careless but usable inputs that must end in a normal result (no contact).

``cli(*args)`` runs ``robonav.cli.main`` in this process (the real entry point: argument parsing,
InputError -> exit 2) and returns (exit code, stdout, stderr); an exception that escapes ``main``
escapes ``cli`` too, so a test fails on any traceback.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import sys

from robonav.limits import DEFAULT_SCENE_LIMITS

LIM = DEFAULT_SCENE_LIMITS

BASE = {
    "format": "robonav-scene/1", "name": "hostile", "start": "home", "goals": [[0.36, 0.64, 0.10]],
    "objects": [
        {"id": "o1", "label": "box", "shape": "box", "position": [0.45, -0.30, 0.0], "size": [0.12, 0.10, 0.20],
         "yaw": 0.3},
        {"id": "o2", "label": "cup", "shape": "cylinder", "position": [0.60, -0.35, 0.0], "radius": 0.04,
         "height": 0.10},
    ],
}


def scene_bytes(mutate=None) -> bytes:
    d = copy.deepcopy(BASE)
    if mutate is not None:
        mutate(d)
    return json.dumps(d).encode()


def _set(path, value):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return f


def _many_objects(n):
    def f(d):
        d["objects"] = [dict(BASE["objects"][0], id=f"o{i}", position=[2.0 + 0.2 * (i % 40), 0.2 * (i // 40), 0.0])
                        for i in range(n)]
    return f


_TEXT = json.dumps(BASE)

HOSTILE_SCENES: dict[str, tuple[bytes, tuple[str, ...]]] = {
    # 1. text that crashed MuJoCo's XML parser or passed validation
    "NUL in an object id": (scene_bytes(_set(["objects", 0, "id"], "o\x001")), ("objects[0].id", "safe id")),
    "NUL in the name": (scene_bytes(_set(["name"], "h\x00x")), ("name", "U+0000")),
    "newline in an id": (scene_bytes(_set(["objects", 0, "id"], "o1\n")), ("objects[0].id",)),
    "XML in an id": (scene_bytes(_set(["objects", 0, "id"], '"/><geom name="x')), ("objects[0].id",)),
    "escape in a key": (scene_bytes(_set(["objects", 0, "col\x1b[2Jor"], 1)), ("objects[0]", "Extra inputs")),
    "not UTF-8": (_TEXT.encode().replace(b'"box"', b'"b\xffx"', 1), ("not UTF-8", "0xff")),
    "5000-digit integer": (_TEXT.replace('"yaw": 0.3', '"yaw": 1' + "0" * 5000).encode(), ("too many digits",)),
    "400-digit integer": (_TEXT.replace('"yaw": 0.3', '"yaw": 1' + "0" * 400).encode(), ("objects[0].yaw", "out of range")),
    "100,000-deep nesting": ((_TEXT[:-1] + ', "x": ' + "[" * 100_000 + "]" * 100_000 + "}").encode(), ("nested deeper",)),
    "20-deep nesting": ((_TEXT[:-1] + ', "x": ' + "[" * 20 + "]" * 20 + "}").encode(), ("x", "nested deeper")),
    "duplicate key": (_TEXT.replace('"yaw": 0.3', '"yaw": 0.3, "yaw": 9.0').encode(), ("objects[0]", "duplicate key 'yaw'")),
    "duplicate top-level key": (_TEXT.replace('"name": "hostile"', '"name": "a", "name": "b"').encode(), ("duplicate key 'name'",)),
    "entirely below the floor": (scene_bytes(_set(["objects", 0, "position"], [0.45, -0.3, -0.5])),
                                 ("objects[0]", "below the floor")),
    "sinks below the floor": (scene_bytes(_set(["objects", 1, "motion"], {"velocity": [0, 0, -0.5], "start_s": 0,
                                                                           "stop_s": 2})),
                              ("objects[1]", "below the floor", "motion stops")),
    "infinite yaw": (_TEXT.replace('"yaw": 0.3', '"yaw": Infinity').encode(), ("objects[0].yaw", "finite")),
    "NaN position": (_TEXT.replace("[0.45, -0.3, 0.0]", "[NaN, -0.3, 0.0]").encode(), ("objects[0].position", "finite")),
    "1e308 size": (scene_bytes(_set(["objects", 0, "size"], [1e308, 1e308, 0.2])), ("objects[0]", "footprint diameter")),
    "far away": (scene_bytes(_set(["objects", 0, "position"], [1e6, 0.0, 0.0])), ("objects[0].position", "SceneLimits")),
    "goal far away": (scene_bytes(_set(["goals"], [[1e300, 0.0, 0.1]])), ("goals[0]", "SceneLimits")),
    "1e6 m/s obstacle": (scene_bytes(_set(["objects", 1, "motion"], {"velocity": [1e6, 0, 0], "stop_s": 1.0})),
                         ("objects[1].motion.velocity", "m/s")),
    "motion for a year": (scene_bytes(_set(["objects", 1, "motion"], {"velocity": [0, 0.01, 0], "stop_s": 3.2e7})),
                          ("objects[1].motion.stop_s",)),
    "zero quaternion": (scene_bytes(_set(["goals"], [{"position": [0.4, 0, 0.2], "quat_wxyz": [0, 0, 0, 0]}])),
                        ("goals[0]", "nonzero norm")),
    # 2. sizes
    "2,500 objects": (scene_bytes(_many_objects(2500)), ("objects", "2500", "SceneLimits.max_objects")),
    "too many goals": (scene_bytes(_set(["goals"], [[0.4, 0.0, 0.2]] * (LIM.max_goals + 1))), ("goals", "max_goals")),
    "larger than the file cap": (scene_bytes(_set(["name"], "n" * (LIM.max_file_bytes + 10))), ("larger than", "bytes")),
    # schema basics, for completeness
    "empty file": (b"", ("not valid JSON",)),
    "a JSON list": (b"[1, 2, 3]", ("must be a JSON object",)),
    "wrong format tag": (scene_bytes(_set(["format"], "robonav-scene/9\x1b[31m")), ("format",)),
}

#: Careless inputs that are usable: normalised on load, then run like any scene.
SAFE_SCENES: dict[str, bytes] = {
    "yaw 1e308": scene_bytes(_set(["objects", 0, "yaw"], 1e308)),
    "byte-order mark": b"\xef\xbb\xbf" + scene_bytes(),
    "escapes in a label": scene_bytes(_set(["objects", 1, "label"], "cup\x1b[2J\x07\n")),
    "unnormalised quaternion": scene_bytes(_set(["goals"], [{"position": [0.36, 0.64, 0.10],
                                                              "quat_wxyz": [0.0, 1e200, 0.0, 1.763e199]}])),
}


def cli(*args) -> tuple[int, str, str]:
    """``robonav ARGS`` through ``robonav.cli.main`` in this process: (exit code, stdout, stderr)."""
    from robonav.cli import main

    out, err = io.StringIO(), io.StringIO()
    argv = sys.argv
    sys.argv = ["robonav", *map(str, args)]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main()
                code = 0
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        sys.argv = argv
    return code, out.getvalue(), err.getvalue()


def assert_refused(code: int, out: str, err: str, *words: str) -> None:
    """Exit 2, one printable line on stderr naming the problem, no traceback, nothing run."""
    assert code == 2, (code, out, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines and "Traceback" not in err, err
    assert all(ch.isprintable() for ch in err.replace("\n", "")), repr(err)
    assert all(w in err for w in words), (words, err)
    assert "step 0" not in err and "success" not in out   # nothing was executed
