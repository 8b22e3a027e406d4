"""The S6 family's set of everyday-object meshes: kinds, variants and shipped file names.

The meshes are the project's own (``scripts/gen_s6_meshes.py`` builds them and their convex
pieces); they ship in ``robonav/world/assets/meshes`` and a scene names them
``robonav:meshes/<kind>_<k>.obj`` (:mod:`robonav.world.mesh_file`).
"""

from __future__ import annotations

#: Object kinds, in generation order; the scene label of each.
KINDS = ("mug", "bowl", "bottle", "bracket", "tray", "blob", "books")
LABELS = {"mug": "mug", "bowl": "bowl", "bottle": "bottle", "bracket": "L-bracket", "tray": "tray",
          "blob": "soft blob", "books": "stacked books"}
#: Variants (different dimensions) of each kind.
VARIANTS = 3


def mesh_name(kind: str, k: int) -> str:
    return f"{kind}_{k}.obj"


def mesh_ref(kind: str, k: int) -> str:
    """The scene ``file`` of variant ``k`` of ``kind``."""
    return f"robonav:meshes/{mesh_name(kind, k)}"


def all_refs() -> list[str]:
    return [mesh_ref(kind, k) for kind in KINDS for k in range(VARIANTS)]
