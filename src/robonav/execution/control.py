"""A run's control from outside: an operator's cancel request and a motion observer.

A caller that watches a run live (the GUI) makes one :class:`RunControl` and hands it to the run
(``robonav.agent.runner.run_scene(control=...)``); it reaches the executor through TPEM. Data
flows one way: the run *reads* the cancel flag and *calls* ``on_motion`` with what it did; it
never asks the caller anything and knows nothing about it.

* Cancel: :meth:`RunControl.cancel` may be called from any thread. The executor checks the flag
  every control step; once set it stops like a monitor stop (``stop_reason == "cancelled"``):
  decelerating along the planned path within the Gen3's acceleration limits, then holding. TPEM
  records the call as stopped with failure kind ``cancelled``; the agent takes no further step.
* Motion: ``on_motion(t_exec [s], q (7,) [rad])`` every ``motion_every_steps`` control steps
  (and at each motion's last sample), from the run's thread. An exception in it propagates (the
  caller's bug ends the run).
* Tracks: ``on_tracks(t_exec [s], primitives)`` at every obstacle update of a motion, with the
  primitives the tracker moves as planning sees them then (each at the centre of its predicted
  sweep, with its ``velocity`` [m/s] and ``track_std_m``; reserved ones not in use parked far away),
  from the run's thread.
* Pacing: with ``realtime`` set (a factor, 1.0 = real time), the executor sleeps so the
  simulated execution clock does not run ahead of wall time x ``realtime``; the motion is the
  same step for step, only slower to watch (and possible to cancel by hand).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

#: ``ExecutionResult.stop_reason`` of a stop the operator asked for.
CANCELLED = "cancelled"


@dataclass
class RunControl:
    """Cancel flag, motion observer and optional real-time pacing of one run (see module doc)."""

    on_motion: Callable[[float, np.ndarray], None] | None = None
    on_tracks: Callable[[float, list], None] | None = None
    motion_every_steps: int = 20
    realtime: float | None = None
    _cancel: threading.Event = field(default_factory=threading.Event, repr=False)
    _pace: tuple[float, float] | None = field(default=None, repr=False)   # (wall, t_exec) at the motion start

    def __post_init__(self):
        if int(self.motion_every_steps) < 1:
            raise ValueError(f"motion_every_steps must be >= 1, got {self.motion_every_steps}")
        if self.realtime is not None and not float(self.realtime) > 0:
            raise ValueError(f"realtime must be > 0, got {self.realtime}")

    def cancel(self) -> None:
        self._cancel.set()

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    # ------------------------------------------------------------------ the executor's side
    def motion_start(self, t_exec: float) -> None:
        self._pace = (time.monotonic(), float(t_exec))

    def tracks_update(self, t_exec: float, primitives: list) -> None:
        """Called by the executor after each obstacle update with the primitives it moved."""
        if self.on_tracks is not None:
            self.on_tracks(float(t_exec), list(primitives))

    def motion_step(self, k: int, t_exec: float, q: np.ndarray, last: bool = False) -> None:
        """Called by the executor after control step ``k`` of a motion."""
        if not last and k % self.motion_every_steps:
            return
        if self.realtime is not None and self._pace is not None:
            wall0, t0 = self._pace
            ahead = (float(t_exec) - t0) / float(self.realtime) - (time.monotonic() - wall0)
            if ahead > 0:
                time.sleep(ahead)
        if self.on_motion is not None:
            self.on_motion(float(t_exec), np.array(q, dtype=float))
