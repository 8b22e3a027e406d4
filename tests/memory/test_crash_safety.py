"""A store survives SIGKILL mid-write and two concurrent writers (embedded ChromaDB + our lock)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np

from robonav.memory.store import open_memory

WRITER = r"""
import sys, numpy as np
from robonav.memory import MemoryEntry
from robonav.memory.descriptor import DIM
from robonav.memory.store import open_memory
path, tag, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
store = open_memory(path)
rng = np.random.default_rng(abs(hash(tag)) % 2**32)
print("ready", flush=True)
for i in range(n):
    e = MemoryEntry(id=f"{tag}-{i}", goal=(0.4, 0.1, 0.2), start_q=[0.0] * 7, embedding=rng.normal(size=DIM).tolist(),
                    success=True, trajectory=rng.normal(size=(40, 7)).tolist(), scene=tag)
    store.add(e)
    print(e.id, flush=True)
"""


def spawn(path, tag, n):
    return subprocess.Popen([sys.executable, "-c", WRITER, str(path), tag, str(n)], stdout=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONHASHSEED="0"))


def assert_consistent(path, expected_ids):
    store = open_memory(str(path))
    ids = set(store.ids())
    assert set(expected_ids) <= ids
    # every entry is retrievable by its own descriptor (the vector index is complete)
    for e in store.entries():
        hits = store.query_embedding(e.embedding, k=1, threshold=0.99)
        assert hits and hits[0].entry.id == e.id
    return store, ids


def test_sigkill_during_writes_leaves_a_reopenable_store(tmp_path):
    path = tmp_path / "mem"
    p = spawn(path, "k", 10_000)
    committed = []
    assert p.stdout.readline().strip() == "ready"
    deadline = time.monotonic() + 120
    while len(committed) < 25 and time.monotonic() < deadline:
        line = p.stdout.readline().strip()
        if line:
            committed.append(line)
    os.kill(p.pid, signal.SIGKILL)  # mid-write: the next add is in flight
    p.wait(10)
    assert len(committed) >= 25
    store, ids = assert_consistent(path, committed)
    assert len(ids) - len(committed) <= 1  # at most the add in flight, and only if it committed
    # still writable after the crash
    from robonav.memory import MemoryEntry
    from robonav.memory.descriptor import DIM

    e = MemoryEntry(goal=(0.4, 0.1, 0.2), start_q=[0.0] * 7, embedding=np.ones(DIM).tolist(), success=False)
    store.add(e)
    assert store.query_embedding(e.embedding, k=1)[0].entry.id == e.id


def test_two_writers_do_not_corrupt_the_store(tmp_path):
    path = tmp_path / "mem"
    open_memory(str(path))  # create it before both writers start
    a, b = spawn(path, "a", 40), spawn(path, "b", 40)
    out_a, _ = a.communicate(timeout=300)
    out_b, _ = b.communicate(timeout=300)
    assert a.returncode == 0 and b.returncode == 0
    ids_a = [x for x in out_a.split() if x != "ready"]
    ids_b = [x for x in out_b.split() if x != "ready"]
    assert len(ids_a) == len(ids_b) == 40
    store, ids = assert_consistent(path, ids_a + ids_b)
    assert len(ids) == 80
