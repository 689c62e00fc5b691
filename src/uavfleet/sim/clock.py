"""Clocks for the mission loop: simulated time (as fast as possible) or wall time.

The simulator asks the clock to wait until the next tick's time; a simulated clock returns
at once, a wall clock sleeps, so the ground station runs the same loop against real time.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def start(self) -> None: ...

    def wait_until(self, t_s: float) -> None:
        """Block until mission time ``t_s`` (s) has come."""
        ...


class SimClock:
    """Simulated time: never waits."""

    def start(self) -> None:
        return None

    def wait_until(self, t_s: float) -> None:
        return None


class WallClock:
    """Mission time = wall time since :meth:`start`, scaled by ``rate`` (1: real time)."""

    def __init__(self, rate: float = 1.0) -> None:
        self.rate = rate
        self._t0 = 0.0

    def start(self) -> None:
        self._t0 = time.monotonic()

    def wait_until(self, t_s: float) -> None:
        delay = t_s / self.rate - (time.monotonic() - self._t0)
        if delay > 0:
            time.sleep(delay)
