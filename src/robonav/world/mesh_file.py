"""Mesh files of scene objects (the ``mesh`` shape of ``robonav-scene/1``): finding, loading,
checking and placing them.

A mesh file is OBJ, STL or PLY (read with ``trimesh``), metres in its own frame (z up). A file is
refused (``ValueError`` naming the problem; the scene loader prefixes the field,
``objects[3].file: ...``) when it is missing or unreadable, larger than
``SceneLimits.max_mesh_bytes``, not a mesh, empty, holds more than ``SceneLimits.max_mesh_faces``
triangles or non-finite coordinates, or is not closed (every edge shared by exactly two faces,
consistent winding: the simulator and the coverage figures need an inside).

``file`` is a path relative to the scene file's folder (or absolute), or ``robonav:<path>`` for a
mesh shipped with the package (``robonav/world/assets/<path>``, e.g. the S6 meshes).

Placement (:func:`place_vertices`): the file's vertices are scaled (per axis), rotated (``quat``,
wxyz) and then translated so that the centre of the bottom face of their axis-aligned bounding
box (base frame) is at the object's ``position``: the same support-point convention as boxes,
cylinders and spheres.
"""

from __future__ import annotations

import functools
import hashlib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robonav.limits import DEFAULT_SCENE_LIMITS, SceneLimits

MESH_SUFFIXES = (".obj", ".stl", ".ply")
PACKAGE_PREFIX = "robonav:"
#: Folder of the meshes and convex pieces shipped with the package.
ASSETS_DIR = Path(__file__).resolve().parent / "assets"


@dataclass(frozen=True, eq=False)
class MeshData:
    """A checked, closed triangle mesh: ``vertices`` (N, 3) [m, file frame], ``faces`` (M, 3)
    vertex indices (outward winding), ``sha256`` of the file's bytes, ``path`` it came from."""

    vertices: np.ndarray
    faces: np.ndarray
    sha256: str
    path: str

    @property
    def extents(self) -> np.ndarray:
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)


def resolve_mesh_path(file: str, base_dir: str | Path | None = None) -> Path:
    """The file a scene's ``file`` field names (``robonav:`` -> the package's assets; relative ->
    under ``base_dir``, default the working directory)."""
    if file.startswith(PACKAGE_PREFIX):
        rel = Path(file[len(PACKAGE_PREFIX):])
        if rel.is_absolute() or ".." in rel.parts:
            raise ValueError(f"{file!r}: a {PACKAGE_PREFIX} path must stay inside the package's assets")
        return ASSETS_DIR / rel
    p = Path(file)
    return p if p.is_absolute() else Path(base_dir if base_dir is not None else Path.cwd()) / p


def load_mesh(path: str | Path, limits: SceneLimits = DEFAULT_SCENE_LIMITS) -> MeshData:
    """Read and check the mesh file ``path`` (see the module doc); cached per file version."""
    path = Path(path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ValueError(f"{str(path)[-200:]}: not a mesh file name (valid endings: {', '.join(MESH_SUFFIXES)})")
    try:
        st = path.stat()
    except OSError as e:
        raise ValueError(f"{str(path)[-200:]}: cannot read mesh file: {e.strerror or e}") from None
    if not path.is_file():
        raise ValueError(f"{str(path)[-200:]}: cannot read mesh file: not a regular file")
    if st.st_size > limits.max_mesh_bytes:
        raise ValueError(f"{str(path)[-200:]}: mesh file of {st.st_size} bytes is larger than {limits.max_mesh_bytes} "
                         f"bytes (SceneLimits.max_mesh_bytes)")
    return _load(str(path.resolve()), st.st_size, st.st_mtime_ns, limits.max_mesh_faces)


@functools.lru_cache(maxsize=256)
def _load(path: str, size: int, mtime_ns: int, max_faces: int) -> MeshData:
    import trimesh

    name = path[-200:]
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise ValueError(f"{name}: cannot read mesh file: {e.strerror or e}") from None
    if not data.strip():
        raise ValueError(f"{name}: empty mesh file (no triangles)")
    suffix = Path(path).suffix.lower()[1:]
    try:
        mesh = trimesh.load(io.BytesIO(data), file_type=suffix, force="mesh", process=True)
    except Exception as e:   # trimesh raises many kinds on a malformed file; all mean "not a mesh"
        raise ValueError(f"{name}: not a readable {suffix.upper()} mesh ({type(e).__name__}: {str(e)[:120]})") from None
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
    if len(faces) == 0 or len(vertices) < 4:
        raise ValueError(f"{name}: empty mesh (no triangles)")
    if len(faces) > max_faces:
        raise ValueError(f"{name}: {len(faces)} triangles, at most {max_faces} (SceneLimits.max_mesh_faces)")
    if not np.all(np.isfinite(vertices)):
        raise ValueError(f"{name}: non-finite vertex coordinates")
    if not (mesh.is_watertight and mesh.is_winding_consistent):
        raise ValueError(f"{name}: mesh is not closed (edges not shared by exactly two faces, or inconsistent "
                         f"winding): a scene object needs a watertight mesh")
    if mesh.volume < 0:
        faces = faces[:, ::-1]
    if not abs(mesh.volume) > 0:
        raise ValueError(f"{name}: mesh encloses no volume")
    vertices.setflags(write=False)
    faces.setflags(write=False)
    return MeshData(vertices, faces, hashlib.sha256(data).hexdigest(), path)


def quat_matrix(quat_wxyz) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


@dataclass(frozen=True, eq=False)
class Placement:
    """How a mesh file sits in a scene: ``linear`` (3, 3) = rotation x scale and ``offset`` (3,)
    [m] map file-frame points to the object's support frame (origin at ``position``, axes of the
    base frame); ``local_vertices`` (N, 3) [m] in that frame."""

    linear: np.ndarray
    offset: np.ndarray
    local_vertices: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        """File-frame points (N, 3) -> support-frame points (N, 3) [m]."""
        return np.asarray(points, dtype=float) @ self.linear.T + self.offset

    @property
    def height(self) -> float:
        return float(self.local_vertices[:, 2].max())

    @property
    def footprint_radius(self) -> float:
        return float(np.max(np.hypot(self.local_vertices[:, 0], self.local_vertices[:, 1])))

    @property
    def half_extents_xy(self) -> np.ndarray:
        return np.abs(self.local_vertices[:, :2]).max(axis=0)


def place_vertices(mesh: MeshData, scale, quat_wxyz) -> Placement:
    """The :class:`Placement` of ``mesh`` scaled by ``scale`` (a number or 3 per-axis factors) and
    rotated by ``quat_wxyz`` (see the module doc for the support-point convention)."""
    s = np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    linear = quat_matrix(quat_wxyz) @ np.diag(s)
    v = mesh.vertices @ linear.T
    lo, hi = v.min(axis=0), v.max(axis=0)
    offset = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    return Placement(linear, offset, v + offset)



def inside_mesh(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """Which ``points`` (N, 3) lie inside the closed mesh (``vertices``, ``faces``; same frame):
    its generalised winding number (sum of the faces' signed solid angles / 4 pi) is above 1/2."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    tri = np.asarray(vertices, dtype=float)[np.asarray(faces)]          # (M, 3, 3)
    out = np.zeros(len(pts), dtype=bool)
    for s in range(0, len(pts), chunk):
        r = tri[None, :, :, :] - pts[s:s + chunk, None, None, :]      # (n, M, 3, 3)
        a, b, c = r[..., 0, :], r[..., 1, :], r[..., 2, :]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        num = np.einsum("...i,...i", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("...i,...i", a, b) * lc + np.einsum("...i,...i", b, c) * la \
            + np.einsum("...i,...i", c, a) * lb
        w = np.arctan2(num, den).sum(axis=1) / (2.0 * math.pi)
        out[s:s + chunk] = np.abs(w) > 0.5
    return out
