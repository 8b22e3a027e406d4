"""Peer planners for the planner benchmark (optional extras, imported only when asked for).

    PEERS                 names accepted by ``robonav bench planners --peer``
    make_peer(name)       the peer object (InputError naming the extra when it is not installed)
    peer_note()           one line for a run without a peer: which peers are installed, how to add one

A peer plans the same joint-space query as ours (start, goal configurations, the scene's
primitives with their sigma_i) with its own collision checking; the benchmark checks every path
of both with the same independent dense checker.
"""

from __future__ import annotations

from importlib.util import find_spec

from robonav.errors import InputError

PEERS = ("roboplan",)
#: The optional extra that installs the peers (pyproject ``[project.optional-dependencies]``).
PEER_EXTRA = "peer"


def make_peer(name: str, **options):
    """A peer planner by name; ``options`` go to its constructor."""
    key = str(name).strip().lower()
    if key not in PEERS:
        raise InputError(f"--peer {name!r}: unknown peer (valid: {', '.join(PEERS)})")
    try:
        # optional dependency (the ``peer`` extra): imported only when the peer is requested
        from robonav.bench.peers.roboplan_peer import RoboplanPeer
    except ImportError as e:
        raise InputError(f"--peer roboplan: roboplan is not installed; it is the optional extra "
                         f"pip install 'robonav[{PEER_EXTRA}]' ({e})") from None
    return RoboplanPeer(**options)


def peer_note() -> str:
    """What a run without ``--peer`` says about the peers (installed or not)."""
    installed = find_spec("roboplan") is not None
    how = ("installed: add --peer roboplan to compare" if installed
           else f"NOT installed (optional extra: pip install 'robonav[{PEER_EXTRA}]')")
    return f"no peer compared; roboplan {how}"


__all__ = ["PEERS", "PEER_EXTRA", "make_peer", "peer_note"]
