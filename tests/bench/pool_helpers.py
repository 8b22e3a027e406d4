"""A task for the worker-pool tests: runs in a spawned benchmark worker (importable there through
PYTHONPATH), says which process runs it, then keeps the worker busy."""

from __future__ import annotations

import os
import time
from pathlib import Path


def mark_and_sleep(marker: str, seconds: float) -> int:
    """Write this process's pid to ``marker``, then sleep ``seconds``."""
    Path(marker).write_text(str(os.getpid()))
    time.sleep(seconds)
    return os.getpid()


def crash_first_time(item: str, marker_dir: str) -> str:
    """Kill this worker process (as a native crash would) the first time ``item`` is seen; return
    ``item`` the next time. ``item`` ``always`` crashes every time."""
    marker = Path(marker_dir) / f"seen-{item}"
    if item == "always" or not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(3)
    return item


def crash_if_always(item: str, marker_dir: str) -> str:
    """Kill this worker process when ``item`` is ``always``; else return ``item``."""
    if item == "always":
        os._exit(3)
    return item
