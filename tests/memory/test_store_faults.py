"""Store faults (issue 15, items 4 and 10): a corrupted ``chroma.sqlite3`` makes ChromaDB's Rust
core raise ``pyo3_runtime.PanicException`` (a BaseException): that, and every other store failure,
is ``MemoryUnavailable``; damaged entries are skipped and the rest stay readable; a read-only
store is read (``--memory-readonly``) without writing to it."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sqlite3
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hostile_inputs import cli

from robonav.memory import MemoryEntry
from robonav.memory.descriptor import DIM
from robonav.memory.store import MemoryUnavailable, open_memory
from robonav.world.scenarios import generate_scenario

N = 12


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("faults") / "mem"
    store = open_memory(str(path))
    rng = np.random.default_rng(15)
    for i in range(N):
        store.add(MemoryEntry(id=f"e{i}", goal=(0.4, 0.1, 0.2), start_q=[0.0] * 7, embedding=rng.normal(size=DIM).tolist(),
                              success=True, trajectory=rng.normal(size=(5, 7)).tolist(), scene="faults"))
    store.close()
    return path


def damaged_copy(src: Path, dst: Path, sql: str) -> Path:
    """A copy of the store with ``sql`` applied to its SQLite file (values of the wrong type or
    garbage where ChromaDB expects its own data: what corruption in the middle of the file does)."""
    shutil.copytree(src, dst)
    con = sqlite3.connect(dst / "chroma.sqlite3")
    con.execute(sql)
    con.commit()
    con.close()
    return dst


def test_a_rust_panic_in_chromadb_is_memory_unavailable(store_dir, tmp_path):
    bad = damaged_copy(store_dir, tmp_path / "panic", "UPDATE migrations SET sql = x'ff00ff'")
    with pytest.raises(MemoryUnavailable, match="PanicException"):
        open_memory(str(bad))
    with pytest.raises(MemoryUnavailable):
        open_memory(str(bad), read_only=True)


def test_memory_stats_on_a_panicking_store_is_one_line_exit_1(store_dir, tmp_path):
    bad = damaged_copy(store_dir, tmp_path / "panic", "UPDATE migrations SET sql = x'ff00ff'")
    code, out, err = cli("memory", "stats", "--memory", bad)
    assert code == 1 and "Traceback" not in err and "memory unavailable" not in out
    assert [ln for ln in err.splitlines() if ln.startswith("error:")] and "PanicException" in err


def test_damaged_entries_are_skipped_and_the_rest_stay_readable(store_dir, tmp_path):
    bad = damaged_copy(store_dir, tmp_path / "docs",
                       "UPDATE embedding_metadata SET string_value = '{not json' WHERE key = 'chroma:document' "
                       "AND id IN (SELECT id FROM embedding_metadata WHERE key = 'chroma:document' LIMIT 3)")
    store = open_memory(str(bad), read_only=True)
    entries = store.entries()
    assert len(entries) == N - 3 and store.unreadable == 3
    stats = store.stats()
    assert stats["entries"] == N - 3 and stats["unreadable"] == 3
    # retrieval still works on what is intact: every intact entry finds itself
    for e in entries[:3]:
        hits = store.query_embedding(e.embedding, k=1, threshold=0.99)
        assert hits and hits[0].entry.id == e.id
    store.close()


def test_a_run_goes_on_when_the_store_panics(store_dir, tmp_path):
    """The run used to die with no result.json; now memory is reported unavailable and the run goes on."""
    bad = damaged_copy(store_dir, tmp_path / "panic", "UPDATE migrations SET sql = x'ff00ff'")
    scene = tmp_path / "s1.json"
    scene.write_text(generate_scenario("S1", 0, n_goals=1).to_json())
    code, out, err = cli("run", "--scene", scene, "--memory", bad, "--out", tmp_path / "run", "--quiet")
    assert code in (0, 1) and "Traceback" not in err
    rec = json.loads((tmp_path / "run" / "result.json").read_text())
    assert rec["memory"]["available"] is False and "PanicException" in rec["memory"]["reason"]
    assert rec["collided"] is False and code == (0 if rec["success"] else 1)


@contextlib.contextmanager
def read_only_view(src: Path, where: Path):
    """``src`` seen through a directory this process cannot write to: a read-only bind mount
    (root ignores file modes), or the modes themselves for another user. Skips where neither works."""
    where.mkdir()
    if os.geteuid() != 0:
        shutil.rmtree(where)
        shutil.copytree(src, where)
        for p in [where, *where.rglob("*")]:
            p.chmod(0o555 if p.is_dir() else 0o444)
        try:
            yield where
        finally:
            for p in [where, *where.rglob("*")]:
                p.chmod(0o755 if p.is_dir() else 0o644)
        return
    r = subprocess.run(["mount", "--bind", "-o", "ro", str(src), str(where)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"no read-only mount possible here ({r.stderr.strip()[:80]})")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], check=False)


def test_a_read_only_store_is_read_without_writing_to_it(store_dir, tmp_path):
    src = tmp_path / "src"
    shutil.copytree(store_dir, src)
    before = {p.name: p.read_bytes() for p in src.rglob("*") if p.is_file()}
    with read_only_view(src, tmp_path / "ro") as ro:
        assert not os.access(ro, os.W_OK)
        with pytest.raises(MemoryUnavailable, match="not writable"):
            open_memory(str(ro))                             # to write, it must be writable ...
        store = open_memory(str(ro), read_only=True)         # ... to read, it need not be
        try:
            assert len(store.entries()) == N and store.unreadable == 0
            e = store.entries()[0]
            assert store.query_embedding(e.embedding, k=1, threshold=0.99)[0].entry.id == e.id
            with pytest.raises(MemoryUnavailable, match="read-only"):
                store.add(e.model_copy(update={"id": "new"}))
        finally:
            store.close()
    after = {p.name: p.read_bytes() for p in src.rglob("*") if p.is_file()}
    assert after == before


def test_run_memory_readonly_reads_a_store_on_a_read_only_mount(store_dir, tmp_path):
    """``--memory-readonly`` used to refuse a read-only store it could read: now the run queries it
    and stores nothing."""
    src = tmp_path / "src"
    shutil.copytree(store_dir, src)
    before = {p.name: p.read_bytes() for p in src.rglob("*") if p.is_file()}
    scene = tmp_path / "s4.json"
    scene.write_text(generate_scenario("S4", 1, n_goals=1).to_json())   # execution-critical: the rules consult memory
    with read_only_view(src, tmp_path / "ro") as ro:
        code, out, err = cli("run", "--scene", scene, "--memory", ro, "--memory-readonly", "--out", tmp_path / "run",
                             "--quiet")
    assert code in (0, 1) and "Traceback" not in err, err
    rec = json.loads((tmp_path / "run" / "result.json").read_text())
    assert rec["memory"]["available"] is True and rec["memory"]["queries"] >= 1, rec["memory"]
    assert rec["memory"]["stored"] is None and rec["collided"] is False
    assert all("error" not in d["output"] for d in rec["decisions"] if d["tool"] == "mem")
    assert {p.name: p.read_bytes() for p in src.rglob("*") if p.is_file()} == before
