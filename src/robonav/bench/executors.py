"""Where benchmark trials run: a pool of spawned processes on this machine (the default), or Ray
(a local Ray started on demand, or an existing cluster by address).

An executor runs ``fn(item, *args)`` for every item and yields ``(item, result, error)`` as each
finishes, in completion order: ``error`` is None on success, else the text of the exception of
its last attempt. Every item is tried at most ``1 + retries`` times (a trial whose worker died or
raised runs once more, elsewhere if the executor can); the number of attempts an item took is
:attr:`Executor.attempts`. Nothing is written here: the bench driver streams the results into
``results.jsonl`` as they come.

Ray is an optional extra (``pip install 'robonav-arm[ray]'``). On a cluster every node needs
robonav-arm installed (the same version) and ``MUJOCO_GL=egl``; a local Ray is started with
``workers`` CPUs, no dashboard, and stopped at the end.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from robonav.errors import InputError

EXECUTORS = ("process", "ray")
#: attempts after the first for a trial whose worker died or raised
DEFAULT_RETRIES = 1
#: environment of every worker: one BLAS / OpenMP thread (the pool is the parallelism), offscreen EGL
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MUJOCO_GL": "egl"}

Outcome = tuple[object, object, str | None]


class Executor:
    name = "?"
    workers = 1

    def __init__(self, retries: int = DEFAULT_RETRIES):
        if retries < 0:
            raise InputError(f"retries must be >= 0, got {retries}")
        self.retries = retries
        self.attempts: dict[int, int] = {}   # index of the item -> attempts it took

    def map(self, fn: Callable, items: Sequence, args: tuple = ()) -> Iterator[Outcome]:
        raise NotImplementedError

    def describe(self) -> dict:
        return {"executor": self.name, "workers": self.workers, "retries": self.retries}

    def close(self) -> None:
        pass


class InlineExecutor(Executor):
    """In this process, one item after another (``--workers 1``)."""

    name = "inline"

    def map(self, fn, items, args=()):
        for i, item in enumerate(items):
            for attempt in range(1 + self.retries):
                self.attempts[i] = attempt + 1
                try:
                    result = fn(item, *args)
                except Exception as e:   # a trial that raises is retried, then recorded as failed
                    error = f"{type(e).__name__}: {e}"
                    continue
                yield item, result, None
                break
            else:
                yield item, None, error


# ---------------------------------------------------------------------------- process pool
#: prctl(2) option: the signal a process gets when the thread that created it ends.
_PR_SET_PDEATHSIG = 1
#: Seconds between the watchdog's looks at the parent (where prctl is unavailable).
_WATCHDOG_PERIOD_S = 1.0


def _die_with_parent(parent_pid: int) -> None:
    """End this worker when the main process ends, however it ends (SIGKILL included)."""
    armed = False
    if sys.platform.startswith("linux"):
        try:
            armed = ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent_pid:   # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(_WATCHDOG_PERIOD_S)
            os._exit(1)

        threading.Thread(target=watch, name="robonav-parent-watchdog", daemon=True).start()


def _worker_init(parent_pid: int) -> None:
    _die_with_parent(parent_pid)
    for var, value in WORKER_ENV.items():
        os.environ.setdefault(var, value)


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` spawned processes (not forked: a fork of a process with threads -- renderers,
    ChromaDB, llama.cpp -- can inherit a held lock and hang), each of which dies with this process."""
    return ProcessPoolExecutor(max_workers=workers, initializer=_worker_init, initargs=(os.getpid(),),
                               mp_context=multiprocessing.get_context("spawn"))


class ProcessExecutor(Executor):
    """``workers`` spawned processes on this machine. A worker that dies (a crash in native code,
    the OOM killer) breaks the whole pool and every trial running in it; so a retry runs alone in a
    fresh one-process pool (``workers`` of those at a time), where a crash can only be its own."""

    name = "process"

    def __init__(self, workers: int, retries: int = DEFAULT_RETRIES):
        super().__init__(retries)
        if workers < 1:
            raise InputError(f"--workers must be >= 1, got {workers}")
        self.workers = workers

    def map(self, fn, items, args=()):
        retry: dict[int, str] = {}
        pool = worker_pool(self.workers)
        try:
            futures = {pool.submit(fn, item, *args): i for i, item in enumerate(items)}
            self.attempts.update({i: 1 for i in futures.values()})
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    yield items[i], fut.result(), None
                except BrokenProcessPool as e:
                    retry[i] = f"worker died: {e}"
                except Exception as e:
                    retry[i] = f"{type(e).__name__}: {e}"
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        for _ in range(self.retries):
            if not retry:
                break
            with ThreadPoolExecutor(self.workers) as threads:
                solo = {threads.submit(_alone, fn, items[i], args): i for i in retry}
                for i in retry:
                    self.attempts[i] += 1
                retry = {}
                for fut in as_completed(solo):
                    i = solo[fut]
                    result, error = fut.result()
                    if error is None:
                        yield items[i], result, None
                    else:
                        retry[i] = error
        for i, error in retry.items():
            yield items[i], None, error


def _alone(fn, item, args) -> tuple[object, str | None]:
    """``fn(item, *args)`` in a one-process pool of its own: (result, None) or (None, what went wrong)."""
    pool = worker_pool(1)
    try:
        return pool.submit(fn, item, *args).result(), None
    except BrokenProcessPool as e:
        return None, f"worker died: {e}"
    except Exception as e:
        return None, f"{type(e).__name__}: {e}"
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


# ---------------------------------------------------------------------------- Ray
class RayExecutor(Executor):
    """One Ray task per item (1 CPU each). ``address``: an existing cluster (``auto``, ``ray://HOST:
    10001``, ``HOST:6379``); None starts a local Ray with ``workers`` CPUs and stops it at the end."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None, retries: int = DEFAULT_RETRIES):
        super().__init__(retries)
        try:
            import ray
        except ImportError:
            raise InputError("--executor ray needs Ray, which is not installed: pip install 'robonav-arm[ray]'") from None
        if workers is not None and workers < 1:
            raise InputError(f"--workers must be >= 1, got {workers}")
        self._ray = ray
        self.address = address
        self._started = False
        if not ray.is_initialized():
            env = {k: os.environ.get(k, v) for k, v in WORKER_ENV.items()}
            if os.environ.get("PYTHONPATH"):
                env["PYTHONPATH"] = os.environ["PYTHONPATH"]   # a source checkout run without installing
            kwargs = dict(include_dashboard=False, log_to_driver=False, configure_logging=False,
                          runtime_env={"env_vars": env})
            try:
                if address:
                    ray.init(address=address, **kwargs)
                else:
                    ray.init(num_cpus=workers or os.cpu_count() or 1, **kwargs)
            except (ConnectionError, ValueError, RuntimeError) as e:
                where = f"the Ray cluster at {address}" if address else "a local Ray"
                raise InputError(f"--executor ray: could not start or reach {where}: {e}") from None
            self._started = True
        self.workers = int(ray.cluster_resources().get("CPU", workers or 1))

    def describe(self) -> dict:
        return {**super().describe(), "address": self.address or "local"}

    def map(self, fn, items, args=()):
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        shared = [ray.put(a) for a in args]
        refs = {}
        for i, item in enumerate(items):
            self.attempts[i] = 1
            refs[remote.remote(item, *shared)] = i
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                i = refs.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as e:
                    if self.attempts[i] <= self.retries:
                        self.attempts[i] += 1
                        refs[remote.remote(items[i], *shared)] = i
                    else:
                        yield items[i], None, f"{type(e).__name__}: {str(e).strip().splitlines()[-1][:300]}"
                    continue
                yield items[i], result, None

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False


def make_executor(name: str, workers: int | None, address: str | None = None) -> Executor:
    """The executor ``name`` (``process``: ``workers`` processes, inline for 1; ``ray``)."""
    if name not in EXECUTORS:
        raise InputError(f"--executor {name!r}: unknown executor (valid: {', '.join(EXECUTORS)})")
    if address and name != "ray":
        raise InputError("--ray-address needs --executor ray")
    if name == "ray":
        return RayExecutor(workers, address)
    workers = workers or os.cpu_count() or 1
    return InlineExecutor() if workers == 1 else ProcessExecutor(workers)
