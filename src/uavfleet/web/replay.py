"""Feeding a finished :class:`~uavfleet.sim.trace.Trace` to a live map at a chosen speed.

Mission time is kept equal to wall time × ``speed``: when the producer falls behind (a
busy machine), ticks are merged (their events delivered together, the latest states
shown), never stretched. ``speed=math.inf`` feeds everything at once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from uavfleet.sim.trace import Trace
from uavfleet.web.feed import LiveFeed, State


def replay(
    trace: Trace,
    feed: LiveFeed,
    *,
    speed: float = 1.0,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    should_stop: Callable[[], bool] = lambda: False,
) -> int:
    """Feed every tick of ``trace`` to ``feed``; returns the number of feed updates made
    (fewer than ticks when ticks were merged to keep pace)."""
    if not speed > 0:
        raise ValueError("speed must be > 0")
    events = sorted(trace.events, key=lambda e: e.t_s)
    k_ev = 0
    start = clock()
    updates = 0
    n = len(trace.times)
    for k, t in enumerate(trace.times):
        if should_stop():
            break
        if math.isfinite(speed):
            due = start + float(t) / speed
            now = clock()
            if now < due:
                sleep(due - now)
            elif k + 1 < n and clock() >= start + float(trace.times[k + 1]) / speed:
                continue  # behind: merge this tick into the next one
        batch = []
        while k_ev < len(events) and events[k_ev].t_s <= float(t) + 1e-9:
            batch.append(events[k_ev])
            k_ev += 1
        states: dict[str, State] = {}
        for j, uid in enumerate(trace.uav_ids):
            if trace.alive[k, j] and np.all(np.isfinite(trace.states[k, j])):
                x, y, h, v = (float(c) for c in trace.states[k, j])
                states[uid] = (x, y, h, v)
        feed.update(float(t), states, batch)
        updates += 1
    if k_ev < len(events):
        last_t = float(trace.times[-1]) if n else 0.0
        feed.update(last_t, {}, events[k_ev:])
        updates += 1
    return updates
