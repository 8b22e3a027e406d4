"""Space the camera cannot see: the label of unknown-space obstacles and the test for them.

A single fixed view never sees the space behind what is in front of it: behind the robot's own
arm (the largest such shadow over its workspace) and behind objects. Planning must not treat that
space as free. The volumetric map (:mod:`robonav.perception.occupancy`) knows which cells no ray
has reached; :mod:`robonav.perception.belief` turns them into box obstacles labelled
``UNKNOWN_LABEL`` ("unknown space is occupied", the conservative reading of an occupancy map),
and the agent's ``observe`` move (:mod:`robonav.agent.observe`) looks for them by this label.
"""

from __future__ import annotations

UNKNOWN_LABEL = "unknown space (hidden from the camera)"


def is_unknown_space(p) -> bool:
    """``p`` is an unknown-space box (not a detected object)."""
    return str(getattr(p, "label", "")).startswith("unknown space")
