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
