"""CMRM: the contextual memory and retrieval module (paper Section II).

Experiences m_i = (E_i, tau_i, c_i, r_i) live in ChromaDB (embedded ``PersistentClient`` for a
path, ``HttpClient`` for ``http://HOST:PORT``), indexed by the fixed-length geometric descriptor
of :mod:`robonav.memory.descriptor` and retrieved by kappa similarity above a threshold.

    store = open_memory("out/mem")            # or "http://127.0.0.1:8000"
    hits = store.query(report, start_q, goal, k=3)
    store.add(MemoryEntry(...))
"""

from robonav.memory.descriptor import DIM, KAPPA_THRESHOLD, describe, kappa
from robonav.memory.entry import Attempt, MemoryEntry, MemoryHit, Recovery, SafetyContext

__all__ = ["DIM", "KAPPA_THRESHOLD", "describe", "kappa", "Attempt", "MemoryEntry", "MemoryHit",
           "Recovery", "SafetyContext", "MemoryStore", "MemoryUnavailable", "open_memory"]


def __getattr__(name):  # chromadb is imported only when a store is used
    if name in ("MemoryStore", "MemoryUnavailable", "open_memory", "EmbeddedStore", "ServerStore"):
        from robonav.memory import store

        return getattr(store, name)
    raise AttributeError(name)
