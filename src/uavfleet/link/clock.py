"""The ground station's clocks: mission seconds from wall time, and the mission loop's
clock that knows when it is late (see :class:`GroundClock`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from uavfleet.errors import InputError


class ScaledClock:
    """Mission seconds since construction: wall seconds × ``rate`` (monotonic)."""

    def __init__(self, rate: float = 1.0) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"--rate: must be a positive number, got {rate!r}")
        self.rate = rate
        self._t0 = time.monotonic()

    def __call__(self) -> float:
        return (time.monotonic() - self._t0) * self.rate


MAX_SKIPPED_TICKS = 100
"""At most this many ticks in a row are skipped when the mission loop is late: a safety
net (a skipped tick costs microseconds, so the loop catches up long before), so that the
vehicles are still commanded if it ever could not."""


class GroundClock:
    """The mission loop's clock at a ground station: mission time is the links' time.

    It implements the simulator's clock (``start`` / ``wait_until``) on a
    :class:`ScaledClock`, and knows when it is late: at each tick it measures the lag
    (mission seconds the loop is behind the vehicles' time), keeps the worst one and calls
    ``warn`` once when the lag first exceeds a tick. :meth:`behind` tells the ground
    station's loop to skip the work of a tick that is already more than a tick late, so
    mission time never stretches: the next tick's step covers the skipped ones.
    """

    def __init__(
        self,
        scaled: ScaledClock,
        dt_s: float,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        self.scaled = scaled
        self.dt_s = dt_s
        self.warn = warn
        self._t0 = 0.0
        self.lag_s = 0.0
        self.worst_lag_s = 0.0
        self.worst_lag_at_s = 0.0
        self.late_ticks = 0
        self.skipped_ticks = 0
        self.final_lag_s = 0.0
        self.warned = False
        self._run_of_skips = 0
        self._skip = False

    def start(self) -> None:
        self._t0 = self.scaled()

    def now(self) -> float:
        """Mission seconds since :meth:`start`."""
        return self.scaled() - self._t0

    def wait_until(self, t_s: float) -> None:
        lag = self.now() - t_s
        if lag <= 0:
            time.sleep(-lag / self.scaled.rate)
            self.lag_s = 0.0
            self._skip = False
            self._run_of_skips = 0
            return
        self.lag_s = lag
        self._skip = lag > self.dt_s and self._run_of_skips < MAX_SKIPPED_TICKS
        self._run_of_skips = self._run_of_skips + 1 if self._skip else 0
        if lag > self.worst_lag_s:
            self.worst_lag_s, self.worst_lag_at_s = lag, t_s
        if lag > self.dt_s:
            self.late_ticks += 1
            if not self.warned:
                self.warned = True
                if self.warn is not None:
                    self.warn(
                        f"ground station: the mission loop is {lag:.2f} s behind the vehicles "
                        f"at t={t_s:.1f} s (a tick is {self.dt_s:g} s); skipping ticks to keep "
                        "up (is the machine loaded, or --rate too high?)"
                    )

    def behind(self) -> bool:
        """True when the current tick is more than a tick late, so its work is skipped;
        never more than :data:`MAX_SKIPPED_TICKS` in a row (the vehicles must still be
        commanded when even skipped ticks cannot keep up)."""
        return self._skip

    def report(self) -> dict[str, float | int]:
        return {
            "worst_lag_s": round(self.worst_lag_s, 4),
            "worst_lag_at_s": round(self.worst_lag_at_s, 4),
            "late_ticks": self.late_ticks,
            "skipped_ticks": self.skipped_ticks,
            "final_lag_s": round(self.final_lag_s, 4),
        }
