"""The typed summary of a mission, as written to ``summary.json``.

:class:`MissionSummary` is a frozen value; :meth:`MissionSummary.to_dict` gives the
mapping a :class:`~uavfleet.sim.trace.Trace` carries, with the keys in the order
``summary.json`` has always had (the file's bytes are unchanged by the type).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np


@dataclass(frozen=True)
class TimingStats:
    """Wall-clock compute times of one kind (ms): mean, max and how many."""

    mean: float = 0.0
    max: float = 0.0
    count: int = 0

    @staticmethod
    def of(ms: Sequence[float]) -> TimingStats:
        if not ms:
            return TimingStats()
        return TimingStats(float(np.mean(ms)), float(np.max(ms)), len(ms))

    def to_dict(self) -> dict[str, float]:
        return {"mean": self.mean, "max": self.max, "count": self.count}


def _opt(x: float, digits: int) -> float | None:
    return None if math.isinf(x) else round(x, digits)


@dataclass(frozen=True)
class MissionSummary:
    """What a run came to. Distances in m, times in s (``*_ms``: measured wall clock).

    ``mission_completed``: every task (added ones too) was done. ``min_separation_m`` and
    ``min_obstacle_clearance_m`` include mission start (None: never measured);
    ``margin_breaches``: episodes of flown clearance below ``margin_m``."""

    scenario: str
    seed: int
    tasks_total: int
    tasks_completed: int
    tasks_unreachable: tuple[str, ...]
    tasks_open: tuple[str, ...]
    mission_completed: bool
    makespan_s: float
    t_end_s: float
    distance_m: Mapping[str, float]
    loiter_distance_m: Mapping[str, float]
    tasks_per_uav: Mapping[str, tuple[str, ...]]
    uavs_lost: tuple[str, ...]
    min_separation_m: float | None
    separation_m: float
    min_obstacle_clearance_m: float | None
    obstacle_intrusions: int
    margin_m: float
    margin_breaches: int
    assignments: int  # runs of the assignment layer, whichever assigner (see sim.events)
    assignment_ms: TimingStats
    planning_ms: TimingStats
    planning_timeouts: int
    wall_s: float

    @staticmethod
    def rounded(**values: Any) -> MissionSummary:
        """Build from raw figures, rounded as ``summary.json`` stores them (``inf``
        minimum distances become None)."""
        v = dict(values)
        v["makespan_s"] = round(v["makespan_s"], 6)
        v["t_end_s"] = round(v["t_end_s"], 6)
        v["distance_m"] = {k: round(d, 3) for k, d in v["distance_m"].items()}
        v["loiter_distance_m"] = {k: round(d, 3) for k, d in v["loiter_distance_m"].items()}
        v["min_separation_m"] = _opt(v["min_separation_m"], 6)
        v["min_obstacle_clearance_m"] = _opt(v["min_obstacle_clearance_m"], 6)
        v["wall_s"] = round(v["wall_s"], 4)
        return MissionSummary(**v)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready mapping (lists for sequences), keys in declaration order."""
        out: dict[str, Any] = {}
        for f in fields(self):
            x = getattr(self, f.name)
            if isinstance(x, TimingStats):
                x = x.to_dict()
            elif isinstance(x, tuple):
                x = list(x)
            elif isinstance(x, Mapping):
                x = {k: list(w) if isinstance(w, tuple) else w for k, w in x.items()}
            out[f.name] = x
        return out
