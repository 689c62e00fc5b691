"""The collision-avoidance protocol (paper §5): one vehicle, one tick, one command.

An avoider may also decide all the vehicles of a tick in one call (``command_many``, see
:class:`BatchAvoider`); :func:`commands` uses it when there, else one call per vehicle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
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
    """What the avoider sees this tick.

    ``margin_m``: the run's safety margin (m) (the simulator adds its navigation allowance
    under noise); keyword-only and required, so that no caller flies an avoider at a
    default margin other than its run's."""

    state: UAVState
    spec: UAVSpec
    waypoint: Point | None
    obstacles: tuple[ObstacleView, ...] = ()
    neighbours: tuple[Neighbour, ...] = ()
    dt_s: float = 0.1
    margin_m: float = field(kw_only=True)
    separation_m: float = 2.0
    config: AvoidanceConfig = field(default_factory=AvoidanceConfig)
    nominal: Command | None = None
    """The command plain guidance would fly this tick (path following or loitering); None:
    the avoider steers for ``waypoint`` itself (or holds course/hovers without one)."""


@runtime_checkable
class Avoider(Protocol):
    def command(self, situation: Situation) -> Command: ...


@dataclass(frozen=True)
class Crowd:
    """The vehicles of one tick as each other's neighbours, as one array: ``table`` rows
    ``(x, y, vx, vy)`` (m, m/s) in the order the situations list their neighbours, and
    ``own[a]`` the row of situation ``a``'s own vehicle (``-1``: none). Situation ``a``'s
    ``neighbours`` are exactly the rows of ``table`` but ``own[a]``, in order (a promise
    the caller makes: a batch avoider reads the table instead of the tuples)."""

    table: npt.NDArray[np.float64]
    own: npt.NDArray[np.int64]


@runtime_checkable
class BatchAvoider(Protocol):
    def command(self, situation: Situation) -> Command: ...

    def command_many(
        self, situations: Sequence[Situation], crowd: Crowd | None = None
    ) -> list[Command]:
        """``[command(s) for s in situations]``, decided together."""
        ...


def commands(
    avoider: Avoider, situations: Sequence[Situation], crowd: Crowd | None = None
) -> list[Command]:
    """The commands of ``situations``: one batch call if ``avoider`` has ``command_many``,
    else one :meth:`Avoider.command` per situation (``crowd`` is then not needed)."""
    many = getattr(avoider, "command_many", None)
    if many is not None and situations:
        out: list[Command] = many(situations, crowd)
        return out
    return [avoider.command(s) for s in situations]


AVOIDERS: Registry[Avoider] = Registry("avoider")
