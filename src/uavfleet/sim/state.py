"""The mutable state of one run that the simulator's pieces share: one record per vehicle.

The records are owned by the simulator; the pieces (:mod:`~uavfleet.sim.knowledge`,
:mod:`~uavfleet.sim.safety`) get positions and ids from them as values, never the records;
:mod:`~uavfleet.sim.tasking` is given the records themselves (it sets tasks, routes and
paths on them).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from uavfleet.sim.flyable import ArcFollower
from uavfleet.sim.vehicles import VehicleDriver
from uavfleet.vehicles.guidance import PathFollower
from uavfleet.world import UAVSpec, UAVState


@dataclass
class UAVRecord:
    """Per-run bookkeeping of one vehicle: whether it flies, the task it holds and the
    route it intends, its path follower or loiter centre (m), its progress watch
    (``best_remaining`` m at ``best_t`` s), tasks it reported unreachable, the distance it
    flew (m) and the tasks it completed, in order."""

    spec: UAVSpec
    driver: VehicleDriver
    alive: bool = True
    task: str | None = None
    route: tuple[str, ...] = ()
    follower: PathFollower | ArcFollower | None = None
    loiter_center: tuple[float, float] | None = None
    hold: ArcFollower | None = None  # a fixed-wing's verified holding circle, if any
    best_remaining: float = math.inf
    best_t: float = 0.0
    excluded: set[str] = field(default_factory=set)
    distance_m: float = 0.0  # flown toward tasks
    loiter_distance_m: float = 0.0  # flown holding (no task, or waiting for a plan)
    completed: list[str] = field(default_factory=list)
    believed: UAVState | None = None  # its navigation solution now (None: it is the truth)
    id: str = field(init=False, repr=False, compare=False)
    """The vehicle's id (its spec's), read a thousand times a tick at 50 UAVs: a plain
    attribute, not a property (the spec of a record does not change)."""

    def __post_init__(self) -> None:
        self.id = self.spec.id

    def nav_state(self) -> UAVState:
        """The state the UAV's own decisions use: what it believes of itself with
        navigation noise, else its true state."""
        return self.believed if self.believed is not None else self.driver.state()


def alive_records(uavs: Mapping[str, UAVRecord]) -> list[UAVRecord]:
    """The records of the vehicles still flying, in the mapping's (visiting) order."""
    return [u for u in uavs.values() if u.alive]


def dist(a: Sequence[float], b: Sequence[float]) -> float:
    """Distance (m) between two points."""
    return math.hypot(a[0] - b[0], a[1] - b[1])


def path_length(path: Sequence[Sequence[float]]) -> float:
    """Length (m) of a polyline."""
    return sum(dist(path[i], path[i + 1]) for i in range(len(path) - 1))
