"""Peer planners for the planner benchmark (optional extras, imported only when asked for).

    PEERS                 names accepted by ``robonav bench planners --peer``
    make_peer(name)       the peer object (InputError naming the extra when it is not installed)

A peer plans the same joint-space query as ours (start, goal configurations, the scene's
primitives with their sigma_i) with its own collision checking; the benchmark checks every path
of both with the same independent dense checker.
"""

from __future__ import annotations

from robonav.errors import InputError

PEERS = ("roboplan",)


def make_peer(name: str, **options):
    """A peer planner by name; ``options`` go to its constructor."""
    key = str(name).strip().lower()
    if key not in PEERS:
        raise InputError(f"--peer {name!r}: unknown peer (valid: {', '.join(PEERS)})")
    try:
        # optional dependency (the ``peer`` extra): imported only when the peer is requested
        from robonav.bench.peers.roboplan_peer import RoboplanPeer
    except ImportError as e:
        raise InputError(f"--peer roboplan needs the optional extra: pip install 'robonav[peer]' ({e})") from None
    return RoboplanPeer(**options)


__all__ = ["PEERS", "make_peer"]
