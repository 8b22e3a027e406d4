"""Convex decomposition of scene meshes (CoACD), cached per file.

The simulator renders a mesh object's own triangles and uses its convex pieces for contacts and
the truth checks (true contact, true clearance): MuJoCo collides convex shapes only.

Pieces are computed in the mesh file's frame, unscaled, so one decomposition serves every scale
and orientation of the file (a linear map of a convex set is convex); the key is the sha256 of the
file's bytes, the CoACD version and :data:`COACD_PARAMS`. A file whose mesh is convex already (its
hull's volume within 1 % of its own) is one piece and never reaches CoACD.

Lookup order: the pieces shipped with the package (``robonav/world/assets/convex/<key>.npz``,
written by ``scripts/gen_s6_meshes.py`` for the S6 meshes), then the user cache
(``$ROBONAV_CONVEX_CACHE``, default ``~/.cache/robonav/convex``), then CoACD (slow: seconds to
minutes of CPU per mesh), whose result is written to the user cache.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from robonav.world.mesh_file import ASSETS_DIR, MeshData

COACD_VERSION = "1.0.14"
#: CoACD's parameters (fixed, seeded: the same file gives the same pieces).
COACD_PARAMS = dict(threshold=0.05, max_convex_hull=24, preprocess_mode="auto", preprocess_resolution=40,
                    resolution=1000, mcts_nodes=20, mcts_iterations=100, mcts_max_depth=3, merge=True,
                    max_ch_vertex=64, seed=0)
SHIPPED_DIR = ASSETS_DIR / "convex"
CACHE_ENV = "ROBONAV_CONVEX_CACHE"
#: A mesh whose convex hull's volume exceeds its own by at most this fraction is its own piece.
CONVEX_TOLERANCE = 0.01


def cache_dir() -> Path:
    """The user cache of convex pieces (``$ROBONAV_CONVEX_CACHE`` or ``~/.cache/robonav/convex``)."""
    v = os.environ.get(CACHE_ENV)
    return Path(v).expanduser() if v else Path.home() / ".cache" / "robonav" / "convex"


def cache_key(mesh: MeshData) -> str:
    blob = json.dumps({"file": mesh.sha256, "coacd": COACD_VERSION, "params": COACD_PARAMS}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def cached_pieces(mesh: MeshData) -> tuple[list[np.ndarray] | None, str]:
    """(pieces or None, where from: "shipped" / "cache" / "miss") without computing anything."""
    key = cache_key(mesh)
    for where, folder in (("shipped", SHIPPED_DIR), ("cache", cache_dir())):
        f = folder / f"{key}.npz"
        if f.is_file():
            try:
                with np.load(f) as z:
                    return [z[k].astype(float) for k in sorted(z.files, key=lambda s: int(s[1:]))], where
            except (OSError, ValueError, KeyError):
                continue   # a damaged cache file: recompute
    return None, "miss"


def convex_pieces(mesh: MeshData) -> list[np.ndarray]:
    """Vertices (K_i, 3) [m, file frame] of each convex piece of ``mesh`` (see the module doc)."""
    pieces, _ = cached_pieces(mesh)
    if pieces is not None:
        return pieces
    pieces = decompose(mesh)
    store(mesh, pieces, cache_dir())
    return [np.asarray(p, dtype=np.float32).astype(float) for p in pieces]   # as a later cache hit reads them


def is_convex(mesh: MeshData) -> bool:
    import trimesh

    t = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    return float(t.convex_hull.volume) <= (1.0 + CONVEX_TOLERANCE) * abs(float(t.volume))


def decompose(mesh: MeshData) -> list[np.ndarray]:
    """Run the decomposition (no cache): hull vertices of each piece."""
    import trimesh

    if is_convex(mesh):
        hull = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).convex_hull
        return [np.asarray(hull.vertices, dtype=float)]
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int32)),
                            **COACD_PARAMS)
    return [np.asarray(trimesh.Trimesh(v, f).convex_hull.vertices, dtype=float) for v, f in parts]


def store(mesh: MeshData, pieces: list[np.ndarray], folder: Path) -> Path:
    """Write ``pieces`` for ``mesh`` under ``folder`` (atomically); returns the file."""
    folder.mkdir(parents=True, exist_ok=True)
    f = folder / f"{cache_key(mesh)}.npz"
    tmp = folder / f".{f.name}.{os.getpid()}.tmp.npz"
    np.savez_compressed(tmp, **{f"p{i}": np.asarray(p, dtype=np.float32) for i, p in enumerate(pieces)})
    os.replace(tmp, f)
    return f
