"""The CLI runner and constants of the end-to-end ``robonav run`` tests."""

from __future__ import annotations

import os
import subprocess
import sys

#: The key the local llama.cpp server is started with; it must never appear in any output.
LLAMA_KEY = "sk-robonav-local-7c1d2e3f4a5b6978"
MODEL_ALIAS = "gemma3-270m-local"


def robonav(*args, env: dict | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    e = dict(os.environ)
    e.setdefault("MUJOCO_GL", "egl")
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "robonav.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=e)
