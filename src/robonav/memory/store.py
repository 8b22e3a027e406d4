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

Any failure of the store is :class:`MemoryUnavailable` (the run goes on without memory): ChromaDB
and SQLite errors, and the ``pyo3_runtime.PanicException`` its Rust core raises on a corrupted
``chroma.sqlite3`` (a ``BaseException``, not an ``Exception``). Entries that cannot be read or
decoded are skipped (counted in ``unreadable``) while the rest stay readable, where the library
can still read them.

``read_only=True`` (``robonav run --memory-readonly``, ``memory stats`` / ``search``) never writes:
a store in a directory this process may not write (a read-only mount) is read from a private
snapshot copy, because ChromaDB cannot open a database it may not write to; ``add`` is refused.

Embeddings are always passed explicitly. The collection carries :class:`RefusingEmbedding`,
an embedding function that raises if ChromaDB ever tries to embed text itself, so the default
embedding model (which ChromaDB would download) is never used.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
import tempfile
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
#: Entries read per request when a whole read failed and the readable ones are recovered.
RECOVERY_BATCH = 32
#: Exceptions that are never a store failure: they stop the process as they should.
_NOT_STORE_FAILURES = (KeyboardInterrupt, SystemExit, GeneratorExit)


class MemoryUnavailable(RuntimeError):
    """The memory store cannot be reached or used; the message says why."""


def _describe(e: BaseException) -> str:
    name = type(e).__name__
    return f"{'ChromaDB internal panic (corrupted store?) ' if name == 'PanicException' else ''}{name}: {str(e)[:300]}"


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

    def __init__(self, spec: str, threshold: float = KAPPA_THRESHOLD, timeout_s: float = DEFAULT_TIMEOUT_S,
                 read_only: bool = False):
        self.spec = spec
        self.threshold = float(threshold)
        self.timeout_s = float(timeout_s)
        self.read_only = bool(read_only)
        #: entries skipped by the last read because they could not be read or decoded
        self.unreadable = 0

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
        except _NOT_STORE_FAILURES:
            raise
        except BaseException as e:  # chromadb / httpx / sqlite errors and Rust panics: memory not usable now
            raise MemoryUnavailable(f"memory {self.kind} store {self.spec}: {what} failed: {_describe(e)}") from e

    # ------------------------------------------------------------------ the contract
    def add(self, entry: MemoryEntry) -> None:
        """Store one entry (its ``embedding`` is E_i; the full entry is the document)."""
        if len(entry.embedding) != DIM:
            raise ValueError(f"entry embedding has {len(entry.embedding)} values, expected {DIM}")
        if self.read_only:
            raise MemoryUnavailable(f"memory {self.kind} store {self.spec} is open read-only: nothing is stored")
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
            self.unreadable = 0
            for doc, dist, e in zip(res["documents"][0], res["distances"][0], res["embeddings"][0]):
                kap = kappa_from_sq_distance(dist)
                if kap >= thr:
                    entry = _decode(doc, e)
                    if entry is None:
                        self.unreadable += 1
                        continue
                    hits.append(MemoryHit(entry=entry, kappa=kap, distance=float(dist)))
            return hits

        return self._guard("query", run)

    def count(self) -> int:
        return self._guard("count", lambda col: col.count())

    def entries(self, limit: int | None = None) -> list[MemoryEntry]:
        """Every readable entry (at most ``limit``). When one read of them all fails, the ids are
        read and the entries fetched in batches, then one by one in a failing batch: what can be
        read is returned, the rest counted in ``unreadable``."""
        def decode_all(res) -> list[MemoryEntry]:
            got = [_decode(d, e) for d, e in zip(res["documents"], res["embeddings"])]
            self.unreadable += sum(g is None for g in got)
            return [g for g in got if g is not None]

        def run(col):
            self.unreadable = 0
            try:
                return decode_all(col.get(limit=limit, include=["documents", "embeddings"]))
            except _NOT_STORE_FAILURES:
                raise
            except BaseException:
                pass   # recover what can be read below
            ids = list(col.get(include=[])["ids"])[:limit]
            out: list[MemoryEntry] = []
            for i in range(0, len(ids), RECOVERY_BATCH):
                batch = ids[i:i + RECOVERY_BATCH]
                try:
                    out += decode_all(col.get(ids=batch, include=["documents", "embeddings"]))
                    continue
                except _NOT_STORE_FAILURES:
                    raise
                except BaseException:
                    pass
                for one in batch:
                    try:
                        out += decode_all(col.get(ids=[one], include=["documents", "embeddings"]))
                    except _NOT_STORE_FAILURES:
                        raise
                    except BaseException:
                        self.unreadable += 1
            return out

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
            "unreadable": self.unreadable, "read_only": self.read_only,
            "successes": sum(e.success for e in entries), "failures": sum(not e.success for e in entries),
            "with_trajectory": sum(bool(e.trajectory) for e in entries), "planners": planners,
            "descriptor_dim": DIM, "kappa_threshold": self.threshold,
        }

    def clear(self) -> int:
        """Delete every entry; returns how many there were."""
        if self.read_only:
            raise MemoryUnavailable(f"memory {self.kind} store {self.spec} is open read-only: nothing is deleted")

        def run(col):
            ids = col.get(include=[])["ids"]
            for i in range(0, len(ids), 500):
                col.delete(ids=ids[i:i + 500])
            return len(ids)

        return self._guard("clear", run)


class EmbeddedStore(MemoryStore):
    """``chromadb.PersistentClient`` at a directory, one locked open/close per operation."""

    kind = "embedded"

    def __init__(self, path: str | Path, threshold: float = KAPPA_THRESHOLD, timeout_s: float = 30.0,
                 read_only: bool = False):
        super().__init__(str(path), threshold, timeout_s, read_only)
        self.path = Path(path)
        self._snapshot: Path | None = None
        if read_only:
            if not (self.path / "chroma.sqlite3").is_file():
                raise MemoryUnavailable(f"memory store {path}: no ChromaDB store there to read")
            if not os.access(self.path, os.W_OK):
                self._take_snapshot()
        else:
            try:
                self.path.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise MemoryUnavailable(f"memory store {path}: cannot create directory: {e.strerror}") from None
            if not os.access(self.path, os.W_OK):
                raise MemoryUnavailable(f"memory store {path}: directory is not writable "
                                        f"(--memory-readonly reads a store without writing to it)")
        try:
            self.count()  # opens once: a broken store is reported now, not mid-run
        except MemoryUnavailable:
            self.close()
            raise

    def _take_snapshot(self) -> None:
        """Copy the store (under a shared lock when it has a lock file) into a private directory:
        ChromaDB cannot open a database it may not write to."""
        tmp = Path(tempfile.mkdtemp(prefix="robonav-memory-ro-"))
        try:
            with self._lock(shared=True, on=self.path):
                shutil.copytree(self.path, tmp / "store", ignore=shutil.ignore_patterns(LOCK_NAME))
        except MemoryUnavailable:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        except OSError as e:
            shutil.rmtree(tmp, ignore_errors=True)
            raise MemoryUnavailable(f"memory store {self.path}: cannot read it: {e.strerror or e}") from None
        self._snapshot = tmp

    @property
    def _data_dir(self) -> Path:
        return self._snapshot / "store" if self._snapshot is not None else self.path

    def close(self) -> None:
        if self._snapshot is not None:
            shutil.rmtree(self._snapshot, ignore_errors=True)
            self._snapshot = None

    @contextmanager
    def _lock(self, shared: bool = False, on: Path | None = None) -> Iterator[None]:
        """The store's ``flock``: exclusive, or shared (``shared``: a read of a store this process
        may not write; without a lock file there is no writer to wait for)."""
        lock_path = (on or self._data_dir) / LOCK_NAME
        if shared and not lock_path.exists():
            yield
            return
        with open(lock_path, "r" if shared else "a") as lf:
            deadline = time.monotonic() + self.timeout_s
            while True:
                try:
                    fcntl.flock(lf, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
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
            client = chromadb.PersistentClient(path=str(self._data_dir), settings=_settings())
            try:
                yield client.get_or_create_collection(
                    COLLECTION, embedding_function=RefusingEmbedding(),
                    configuration={"hnsw": {"space": "l2"}})
            finally:
                client.close()


class ServerStore(MemoryStore):
    """``chromadb.HttpClient`` against a ``chroma run`` server, every request with a timeout."""

    kind = "server"

    def __init__(self, url: str, threshold: float = KAPPA_THRESHOLD, timeout_s: float = DEFAULT_TIMEOUT_S,
                 read_only: bool = False):
        super().__init__(url, threshold, timeout_s, read_only)
        u = urlparse(url)
        if u.scheme not in ("http", "https") or not u.hostname:
            raise MemoryUnavailable(f"memory server URL {url!r}: expected http://HOST:PORT")
        self.host, self.port, self.ssl = u.hostname, u.port or 8000, u.scheme == "https"
        self._client = None
        self._heartbeat()
        try:
            self._client = chromadb.HttpClient(host=self.host, port=self.port, ssl=self.ssl, settings=_settings())
        except _NOT_STORE_FAILURES:
            raise
        except BaseException as e:
            raise MemoryUnavailable(f"memory server {url}: {_describe(e)}") from None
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
            except _NOT_STORE_FAILURES:
                raise
            except BaseException:
                pass
            self._client = None


def _decode(doc, embedding) -> MemoryEntry | None:
    """The entry stored as ``doc``, or None when it cannot be decoded (a damaged document)."""
    try:
        return MemoryEntry.from_document(doc, embedding)
    except (TypeError, ValueError):   # json and pydantic errors
        return None


def open_memory(spec: str | None, threshold: float = KAPPA_THRESHOLD,
                timeout_s: float | None = None, read_only: bool = False) -> MemoryStore | None:
    """The store named by ``spec``: None/"" -> None, ``http(s)://HOST:PORT`` -> server, else a path.
    ``read_only``: never write (see the module docstring).

    Raises :class:`MemoryUnavailable` (message says why) when the store cannot be used.
    """
    if spec is None or str(spec).strip() == "":
        return None
    spec = str(spec).strip()
    if spec.startswith(("http://", "https://")):
        return ServerStore(spec, threshold, DEFAULT_TIMEOUT_S if timeout_s is None else timeout_s, read_only)
    return EmbeddedStore(spec, threshold, 30.0 if timeout_s is None else timeout_s, read_only)
