"""The CMRM store: experiences in ChromaDB, indexed by our own geometric descriptor.

``open_memory(spec)``:

* ``PATH`` (a directory): an embedded ``chromadb.PersistentClient``. ChromaDB's embedded mode
  keeps an in-process copy of the vector index, and two processes holding one store open lose
  entries from each other's index (measured: 1 of 600 concurrent adds unretrievable). So every
  operation here takes an exclusive ``flock`` on ``PATH/.robonav.lock``, opens the client, does
  its work and closes the client before releasing the lock: each process sees every committed
  entry and writers never interleave. A process killed with SIGKILL releases the lock (the
  kernel does) and leaves SQLite's last committed transaction, so the store reopens.
* ``http://HOST:PORT``: a ``chromadb.HttpClient`` against a ``chroma run`` server (the server
  serialises writers). Every request has a timeout (``timeout_s``); a server that is down or
  stalls raises :class:`MemoryUnavailable`, never hangs the run.

Embeddings are always passed explicitly. The collection carries :class:`RefusingEmbedding`,
an embedding function that raises if ChromaDB ever tries to embed text itself, so the default
embedding model (which ChromaDB would download) is never used.
"""

from __future__ import annotations

import errno
import fcntl
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlparse

import chromadb
import numpy as np
from chromadb.config import Settings
from chromadb.utils.embedding_functions import register_embedding_function

from robonav.memory.descriptor import DESCRIPTOR_VERSION, DIM, KAPPA_THRESHOLD, describe, kappa_from_sq_distance
from robonav.memory.entry import MemoryEntry, MemoryHit

COLLECTION = f"robonav-cmrm-v{DESCRIPTOR_VERSION}"
LOCK_NAME = ".robonav.lock"
DEFAULT_TIMEOUT_S = 5.0


class MemoryUnavailable(RuntimeError):
    """The memory store cannot be reached or used; the message says why."""


class RefusingEmbedding(chromadb.EmbeddingFunction):
    """Refuses to embed: RoboNav passes its own geometric descriptors explicitly."""

    def __init__(self) -> None:
        pass

    def __call__(self, input):  # noqa: A002 (chromadb's signature)
        raise RuntimeError("robonav memory: embeddings must be passed explicitly "
                           "(ChromaDB's default embedding model is never used)")

    @staticmethod
    def name() -> str:
        return "robonav-refuse"

    def get_config(self) -> dict:
        return {}

    @staticmethod
    def build_from_config(config: dict) -> "RefusingEmbedding":
        return RefusingEmbedding()

    def default_space(self):
        return "l2"

    def supported_spaces(self):
        return ["l2"]


register_embedding_function(RefusingEmbedding)


def _settings() -> Settings:
    return Settings(anonymized_telemetry=False, allow_reset=False)


class MemoryStore:
    """CMRM over a ChromaDB collection. Use :func:`open_memory` to make one.

    Attributes:
        spec: what the user gave (path or URL).
        kind: ``"embedded"`` or ``"server"``.
        threshold: kappa threshold for :meth:`query`.
    """

    kind = "abstract"

    def __init__(self, spec: str, threshold: float = KAPPA_THRESHOLD, timeout_s: float = DEFAULT_TIMEOUT_S):
        self.spec = spec
        self.threshold = float(threshold)
        self.timeout_s = float(timeout_s)

    # ------------------------------------------------------------------ backend hooks
    @contextmanager
    def _collection(self) -> Iterator:
        raise NotImplementedError
        yield  # pragma: no cover

    def close(self) -> None:
        pass

    def _guard(self, what: str, fn):
        try:
            with self._collection() as col:
                return fn(col)
        except MemoryUnavailable:
            raise
        except Exception as e:  # chromadb / httpx / sqlite errors all mean: memory not usable now
            raise MemoryUnavailable(f"memory {self.kind} store {self.spec}: {what} failed: "
                                    f"{type(e).__name__}: {str(e)[:300]}") from e

    # ------------------------------------------------------------------ the contract
    def add(self, entry: MemoryEntry) -> None:
        """Store one entry (its ``embedding`` is E_i; the full entry is the document)."""
        if len(entry.embedding) != DIM:
            raise ValueError(f"entry embedding has {len(entry.embedding)} values, expected {DIM}")
        self._guard("add", lambda col: col.add(ids=[entry.id], embeddings=[list(map(float, entry.embedding))],
                                               documents=[entry.document()], metadatas=[entry.metadata()]))

    def query(self, report, start_q, goal, k: int = 3, threshold: float | None = None,
              success_only: bool = False) -> list[MemoryHit]:
        """The ``k`` most similar entries with kappa >= threshold, most similar first.

        ``report``: the current scene report (or primitives); ``start_q`` (7,) [rad]; ``goal`` (3,).
        """
        return self.query_embedding(describe(report, start_q, goal), k=k, threshold=threshold,
                                    success_only=success_only)

    def query_embedding(self, embedding, k: int = 3, threshold: float | None = None,
                        success_only: bool = False) -> list[MemoryHit]:
        thr = self.threshold if threshold is None else float(threshold)
        emb = [float(v) for v in np.asarray(embedding, dtype=float).reshape(-1)]
        where: dict = {"descriptor_version": DESCRIPTOR_VERSION}
        if success_only:
            where = {"$and": [where, {"success": True}]}

        def run(col):
            n = col.count()
            if n == 0:
                return []
            res = col.query(query_embeddings=[emb], n_results=min(max(1, k), n), where=where,
                            include=["documents", "distances", "embeddings"])
            hits = []
            for doc, dist, e in zip(res["documents"][0], res["distances"][0], res["embeddings"][0]):
                kap = kappa_from_sq_distance(dist)
                if kap >= thr:
                    hits.append(MemoryHit(entry=MemoryEntry.from_document(doc, e), kappa=kap, distance=float(dist)))
            return hits

        return self._guard("query", run)

    def count(self) -> int:
        return self._guard("count", lambda col: col.count())

    def entries(self, limit: int | None = None) -> list[MemoryEntry]:
        def run(col):
            res = col.get(limit=limit, include=["documents", "embeddings"])
            return [MemoryEntry.from_document(d, e) for d, e in zip(res["documents"], res["embeddings"])]

        return self._guard("read", run)

    def ids(self) -> list[str]:
        return self._guard("read", lambda col: list(col.get(include=[])["ids"]))

    def stats(self) -> dict:
        entries = self.entries()
        planners: dict[str, int] = {}
        for e in entries:
            if e.success and e.safety.planner:
                planners[e.safety.planner] = planners.get(e.safety.planner, 0) + 1
        return {
            "store": self.kind, "spec": self.spec, "collection": COLLECTION, "entries": len(entries),
            "successes": sum(e.success for e in entries), "failures": sum(not e.success for e in entries),
            "with_trajectory": sum(bool(e.trajectory) for e in entries), "planners": planners,
            "descriptor_dim": DIM, "kappa_threshold": self.threshold,
        }

    def clear(self) -> int:
        """Delete every entry; returns how many there were."""
        def run(col):
            ids = col.get(include=[])["ids"]
            for i in range(0, len(ids), 500):
                col.delete(ids=ids[i:i + 500])
            return len(ids)

        return self._guard("clear", run)


class EmbeddedStore(MemoryStore):
    """``chromadb.PersistentClient`` at a directory, one locked open/close per operation."""

    kind = "embedded"

    def __init__(self, path: str | Path, threshold: float = KAPPA_THRESHOLD, timeout_s: float = 30.0):
        super().__init__(str(path), threshold, timeout_s)
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise MemoryUnavailable(f"memory store {path}: cannot create directory: {e.strerror}") from None
        if not os.access(self.path, os.W_OK):
            raise MemoryUnavailable(f"memory store {path}: directory is not writable")
        self.count()  # opens once: a broken store is reported now, not mid-run

    @contextmanager
    def _lock(self) -> Iterator[None]:
        with open(self.path / LOCK_NAME, "a") as lf:
            deadline = time.monotonic() + self.timeout_s
            while True:
                try:
                    fcntl.flock(lf, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except OSError as e:
                    if e.errno not in (errno.EAGAIN, errno.EACCES):
                        raise
                    if time.monotonic() > deadline:
                        raise MemoryUnavailable(f"memory store {self.path}: locked by another process "
                                                f"for more than {self.timeout_s:.0f} s") from None
                    time.sleep(0.02)
            try:
                yield
            finally:
                fcntl.flock(lf, fcntl.LOCK_UN)

    @contextmanager
    def _collection(self):
        with self._lock():
            client = chromadb.PersistentClient(path=str(self.path), settings=_settings())
            try:
                yield client.get_or_create_collection(
                    COLLECTION, embedding_function=RefusingEmbedding(),
                    configuration={"hnsw": {"space": "l2"}})
            finally:
                client.close()


class ServerStore(MemoryStore):
    """``chromadb.HttpClient`` against a ``chroma run`` server, every request with a timeout."""

    kind = "server"

    def __init__(self, url: str, threshold: float = KAPPA_THRESHOLD, timeout_s: float = DEFAULT_TIMEOUT_S):
        super().__init__(url, threshold, timeout_s)
        u = urlparse(url)
        if u.scheme not in ("http", "https") or not u.hostname:
            raise MemoryUnavailable(f"memory server URL {url!r}: expected http://HOST:PORT")
        self.host, self.port, self.ssl = u.hostname, u.port or 8000, u.scheme == "https"
        self._client = None
        self._heartbeat()
        try:
            self._client = chromadb.HttpClient(host=self.host, port=self.port, ssl=self.ssl, settings=_settings())
        except Exception as e:
            raise MemoryUnavailable(f"memory server {url}: {type(e).__name__}: {str(e)[:300]}") from None
        session = getattr(getattr(self._client, "_server", None), "_session", None)
        if session is not None:  # chromadb's HTTP session has no timeout by default
            import httpx

            session.timeout = httpx.Timeout(self.timeout_s)
        self._col = None

    def _heartbeat(self) -> None:
        import httpx

        scheme = "https" if self.ssl else "http"
        try:
            r = httpx.get(f"{scheme}://{self.host}:{self.port}/api/v2/heartbeat", timeout=self.timeout_s)
            r.raise_for_status()
        except Exception as e:
            raise MemoryUnavailable(f"memory server {self.spec} is not reachable: {type(e).__name__}: "
                                    f"{str(e)[:200]}") from None

    @contextmanager
    def _collection(self):
        if self._col is None:
            self._col = self._client.get_or_create_collection(
                COLLECTION, embedding_function=RefusingEmbedding(),
                configuration={"hnsw": {"space": "l2"}})
        yield self._col

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            except Exception:
                pass
            self._client = None


def open_memory(spec: str | None, threshold: float = KAPPA_THRESHOLD,
                timeout_s: float | None = None) -> MemoryStore | None:
    """The store named by ``spec``: None/"" -> None, ``http(s)://HOST:PORT`` -> server, else a path.

    Raises :class:`MemoryUnavailable` (message says why) when the store cannot be used.
    """
    if spec is None or str(spec).strip() == "":
        return None
    spec = str(spec).strip()
    if spec.startswith(("http://", "https://")):
        return ServerStore(spec, threshold, DEFAULT_TIMEOUT_S if timeout_s is None else timeout_s)
    return EmbeddedStore(spec, threshold, 30.0 if timeout_s is None else timeout_s)
