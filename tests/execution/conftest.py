"""Fixtures for the TPEM tests: the planning tests' helpers are importable from here too."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
for helper_dir in (HERE, HERE.parent / "planning"):   # tpem_helpers, planning_helpers
    if str(helper_dir) not in sys.path:
        sys.path.append(str(helper_dir))
