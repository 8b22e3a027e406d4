"""The CMRM store on real ChromaDB: embedded (PersistentClient) and a real `chroma run` server."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from robonav.memory import MemoryEntry, describe
from robonav.memory.descriptor import DIM
from robonav.memory.entry import Attempt, Recovery, SafetyContext
from robonav.memory.store import COLLECTION, EmbeddedStore, MemoryUnavailable, ServerStore, open_memory

GOAL = (0.36, 0.64, 0.10)


def entry(rng, goal=GOAL, success=True, planner="BiTRRT", scene="t", emb=None) -> MemoryEntry:
    e = emb if emb is not None else rng.normal(size=DIM)
    return MemoryEntry(scene=scene, goal=goal, start_q=[0.0] * 7, embedding=[float(v) for v in e], success=success,
                       trajectory=[[0.0] * 7, [0.1] * 7] if success else [],
                       safety=SafetyContext(planner=planner if success else None, velocity_scale=0.4, safety_margin_m=0.03),
                       recovery=Recovery(failed=[Attempt(planner="RRTConnect", velocity_scale=0.7, safety_margin_m=0.03,
                                                         status="failed", kind="no_plan")]))


def roundtrip(store, robot):
    rng = np.random.default_rng(1)
    prims = []
    e_here = describe(prims, robot.home, GOAL)
    e_far = describe(prims, robot.home, (0.5, -0.3, 0.2))
    stored = entry(rng, emb=e_here, scene="near")
    store.add(stored)
    store.add(entry(rng, emb=e_far, scene="far", planner="PRM"))
    hits = store.query(prims, robot.home, GOAL, k=3)
    assert [h.entry.scene for h in hits] == ["near"]  # the far one is below the kappa threshold
    h = hits[0]
    assert h.kappa == pytest.approx(1.0, abs=1e-6)
    assert h.entry.id == stored.id and h.entry.trajectory == stored.trajectory
    assert h.entry.recovery.failed[0].planner == "RRTConnect" and h.entry.safety.planner == "BiTRRT"
    assert len(h.entry.embedding) == DIM
    s = h.summary()
    assert s["similarity"] == s["kappa"] and s["failed_planners"] == ["RRTConnect"]
    # threshold 0: the nearest entries whatever their similarity, most similar first
    all_hits = store.query(prims, robot.home, GOAL, k=5, threshold=0.0)
    assert [h.entry.scene for h in all_hits] == ["near", "far"]
    assert all_hits[0].kappa > all_hits[1].kappa
    st = store.stats()
    assert st["entries"] == 2 and st["planners"] == {"BiTRRT": 1, "PRM": 1}
    assert store.clear() == 2 and store.count() == 0


def test_embedded_roundtrip_and_persistence(tmp_path, robot):
    store = open_memory(str(tmp_path / "mem"))
    assert isinstance(store, EmbeddedStore)
    roundtrip(store, robot)
    rng = np.random.default_rng(2)
    e = entry(rng)
    store.add(e)
    # another process sees the committed entry
    code = (f"from robonav.memory.store import open_memory; s = open_memory({str(tmp_path / 'mem')!r}); "
            "print(s.ids())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True).stdout
    assert e.id in out


def test_never_uses_chromadb_default_embedding(tmp_path):
    import chromadb

    store = open_memory(str(tmp_path / "mem"))
    store.add(entry(np.random.default_rng(0)))
    client = chromadb.PersistentClient(path=str(tmp_path / "mem"))
    try:
        col = client.get_collection(COLLECTION)
        assert col.configuration_json["embedding_function"]["name"] == "robonav-refuse"
        with pytest.raises(Exception, match="embeddings must be passed explicitly"):
            col.add(ids=["x"], documents=["text that would need a model"])
        with pytest.raises(Exception, match="embeddings must be passed explicitly"):
            col.query(query_texts=["a dense cluttered scene"])
    finally:
        client.close()


def test_bad_embedding_length_refused(tmp_path):
    store = open_memory(str(tmp_path / "mem"))
    with pytest.raises(ValueError, match="expected"):
        store.add(entry(np.random.default_rng(0), emb=np.zeros(5)))


def test_server_roundtrip(chroma_server, robot):
    store = open_memory(chroma_server.url)
    assert isinstance(store, ServerStore)
    try:
        roundtrip(store, robot)
    finally:
        store.close()


def test_server_down_is_reported_quickly():
    from chroma_helpers import free_port

    t0 = time.perf_counter()
    with pytest.raises(MemoryUnavailable, match="not reachable"):
        open_memory(f"http://127.0.0.1:{free_port()}")
    assert time.perf_counter() - t0 < 6.0


def test_server_dying_mid_session_raises_memory_unavailable(tmp_path, robot):
    from chroma_helpers import ChromaServer

    srv = ChromaServer(tmp_path / "data").start()
    store = open_memory(srv.url, timeout_s=2.0)
    store.add(entry(np.random.default_rng(0)))
    srv.stop()
    t0 = time.perf_counter()
    with pytest.raises(MemoryUnavailable):
        store.query([], robot.home, GOAL)
    assert time.perf_counter() - t0 < 6.0
