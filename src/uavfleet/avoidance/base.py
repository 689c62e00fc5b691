"""The collision-avoidance protocol (paper §5): one vehicle, one tick, one command."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from shapely.geometry import Polygon

from uavfleet.registry import Registry
from uavfleet.world import AvoidanceConfig, Command, Point, UAVSpec, UAVState


@dataclass(frozen=True)
class Neighbour:
    """Another UAV as this one senses it: position (m) and velocity (m/s)."""

    id: str
    position: Point
    velocity: Point


@dataclass(frozen=True)
class ObstacleView:
    """An obstacle or threat near the vehicle: its polygon (as drawn, m) and velocity (m/s).
    ``known`` tells whether the path planner already routes around it."""

    id: str
    polygon: Polygon
    velocity: Point = (0.0, 0.0)
    known: bool = False


@dataclass(frozen=True)
class Situation:
    """What the avoider sees this tick."""

    state: UAVState
    spec: UAVSpec
    waypoint: Point | None
    obstacles: tuple[ObstacleView, ...] = ()
    neighbours: tuple[Neighbour, ...] = ()
    dt_s: float = 0.1
    margin_m: float = 0.0
    separation_m: float = 2.0
    config: AvoidanceConfig = field(default_factory=AvoidanceConfig)
    nominal: Command | None = None
    """The command plain guidance would fly this tick (path following or loitering); None:
    the avoider steers for ``waypoint`` itself (or holds course/hovers without one)."""


@runtime_checkable
class Avoider(Protocol):
    def command(self, situation: Situation) -> Command: ...


AVOIDERS: Registry[Avoider] = Registry("avoider")
