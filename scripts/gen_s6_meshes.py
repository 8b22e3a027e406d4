"""Write the S6 family's everyday-object meshes and their convex pieces into the package.

    python scripts/gen_s6_meshes.py            # meshes + pieces (CoACD: minutes of CPU)
    python scripts/gen_s6_meshes.py --meshes   # meshes only

Every mesh is the project's own: built here from primitives with exact booleans (``manifold3d``,
which guarantees closed, manifold output; needed by this script only, not by the package), in
metres, z up, the object standing on z = 0. Seven kinds, ``VARIANTS`` variants each (dimensions
drawn from a fixed seed): mug with handle, bowl, bottle with neck, L-bracket, tray, soft blob,
stacked books. Output: ``src/robonav/world/assets/meshes/<kind>_<k>.obj`` and, for each,
``src/robonav/world/assets/convex/<key>.npz`` (:mod:`robonav.world.convex`; shipped so that tests
and benchmarks never run CoACD). Rerunning gives the same files.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from robonav.world import convex  # noqa: E402
from robonav.world.everyday import KINDS, VARIANTS, mesh_name  # noqa: E402
from robonav.world.mesh_file import ASSETS_DIR, load_mesh  # noqa: E402

SEG = 28   # segments of round parts: low-poly, small files


def _m():
    import manifold3d

    return manifold3d


def revolve(profile) -> "object":
    """A solid of revolution about z of a closed (r, z) polygon (r >= 0)."""
    m = _m()
    return m.CrossSection([np.asarray(profile, dtype=float)]).revolve(SEG)


def cyl(h, r, z0=0.0):
    return _m().Manifold.cylinder(h, r, r, SEG).translate([0, 0, z0])


def box(sx, sy, sz, x=0.0, y=0.0, z=0.0, yaw_deg=0.0):
    return _m().Manifold.cube([sx, sy, sz], True).rotate([0, 0, yaw_deg]).translate([x, y, z + sz / 2])


def mug(rng):
    r, h, wall = rng.uniform(0.038, 0.046), rng.uniform(0.085, 0.105), 0.005
    body = cyl(h, r) - cyl(h, r - wall, wall)
    ring = revolve([[0.018, -0.005], [0.028, -0.005], [0.028, 0.005], [0.018, 0.005]])   # a square-section ring
    handle = ring.rotate([90, 0, 0]).translate([r + 0.008, 0, h * 0.55])
    return body + (handle - cyl(h, r - wall * 0.5))


def bowl(rng):
    r, h, wall = rng.uniform(0.07, 0.09), rng.uniform(0.05, 0.07), 0.006
    base = 0.45 * r
    outer = [[0, 0], [base, 0]] + [[base + (r - base) * t ** 0.7, h * t] for t in np.linspace(0.15, 1.0, 8)]
    inner = [[base + (r - base) * t ** 0.7 - wall, h * t] for t in np.linspace(1.0, 0.15, 8)] + [[0, wall]]
    return revolve(outer + inner)


def bottle(rng):
    r, h, rn = rng.uniform(0.032, 0.040), rng.uniform(0.16, 0.20), rng.uniform(0.012, 0.015)
    neck_h = rng.uniform(0.05, 0.07)
    prof = [[0, 0], [r - 0.004, 0], [r, 0.004], [r, h]]
    prof += [[rn + (r - rn) * math.cos(a), h + 0.035 * math.sin(a)] for a in np.linspace(0.2, math.pi / 2, 5)]
    prof += [[rn, h + 0.035 + neck_h], [0, h + 0.035 + neck_h]]
    return revolve(prof)


def bracket(rng):
    length, width, height, t = rng.uniform(0.12, 0.16), rng.uniform(0.04, 0.06), rng.uniform(0.09, 0.13), 0.012
    m = _m()
    poly = np.array([[0, 0], [length, 0], [length, t], [t, t], [t, height], [0, height]]) - [length / 2, 0]
    return m.CrossSection([poly]).extrude(width).rotate([90, 0, 0]).translate([0, width / 2, 0])


def tray(rng):
    sx, sy, h, wall = rng.uniform(0.22, 0.28), rng.uniform(0.15, 0.19), rng.uniform(0.025, 0.035), 0.006
    return box(sx, sy, h) - box(sx - 2 * wall, sy - 2 * wall, h, z=wall)


def blob(rng):
    r = rng.uniform(0.045, 0.06)
    k = rng.uniform(0.10, 0.18, 3)
    ph = rng.uniform(0, 2 * math.pi, 3)

    def warp(p):
        x, y, z = p
        d = math.sqrt(x * x + y * y + z * z) or 1.0
        f = 1.0 + k[0] * math.sin(3 * x / d + ph[0]) * math.cos(2 * y / d + ph[1]) + k[1] * math.sin(2 * z / d + ph[2])
        return [x * f, y * f, 0.75 * z * f]

    s = _m().Manifold.sphere(r, SEG).warp(warp)
    lo = np.asarray(s.bounding_box()[:3])
    return s.translate([0, 0, -lo[2]])


def books(rng):
    n = int(rng.integers(3, 5))
    z, out = 0.0, None
    for _ in range(n):
        sx, sy, sz = rng.uniform(0.15, 0.23), rng.uniform(0.11, 0.16), rng.uniform(0.02, 0.045)
        b = box(sx, sy, sz + 0.0005, x=rng.uniform(-0.01, 0.01), y=rng.uniform(-0.01, 0.01), z=z,
                yaw_deg=rng.uniform(-15, 15))
        out = b if out is None else out + b
        z += sz
    return out


BUILDERS = {"mug": mug, "bowl": bowl, "bottle": bottle, "bracket": bracket, "tray": tray, "blob": blob, "books": books}


def write_obj(path: Path, solid) -> None:
    mesh = solid.to_mesh()
    v = np.asarray(mesh.vert_properties)[:, :3]
    f = np.asarray(mesh.tri_verts)
    lines = ["# robonav S6 everyday-object mesh (scripts/gen_s6_meshes.py), metres, z up"]
    lines += [f"v {a:.5f} {b:.5f} {c:.5f}" for a, b, c in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--meshes", action="store_true", help="write the meshes only (no decomposition)")
    args = ap.parse_args()
    assert tuple(BUILDERS) == KINDS, "the builders and robonav.world.families.everyday.KINDS differ"
    out = ASSETS_DIR / "meshes"
    out.mkdir(parents=True, exist_ok=True)
    for kind in KINDS:
        for k in range(VARIANTS):
            rng = np.random.default_rng([6, KINDS.index(kind), k])
            path = out / mesh_name(kind, k)
            write_obj(path, BUILDERS[kind](rng))
            mesh = load_mesh(path)
            msg = f"{path.name}: {len(mesh.vertices)} vertices, {len(mesh.faces)} faces, extents {np.round(mesh.extents, 3)}"
            if not args.meshes:
                t0 = time.process_time()
                pieces = convex.decompose(mesh)
                f = convex.store(mesh, pieces, convex.SHIPPED_DIR)
                msg += f"; {len(pieces)} pieces ({time.process_time() - t0:.1f} s CPU) -> {f.name}"
            print(msg, flush=True)


if __name__ == "__main__":
    main()
