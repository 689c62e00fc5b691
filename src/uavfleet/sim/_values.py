"""The tick's per-UAV values built without the frozen dataclasses' ``__init__``.

A frozen dataclass sets each field through ``object.__setattr__``: about 1.5 µs for a
:class:`~uavfleet.world.Command` or a :class:`~uavfleet.avoidance.base.Neighbour` and 5 µs
for a :class:`~uavfleet.avoidance.base.Situation` on the shared host, more than the
arithmetic that fills them, and a tick builds dozens of each. These functions give the
very objects the constructors give (same class, same ``__dict__``: equal, same hash; none
of the classes has a ``__post_init__``), field for field; ``tests/test_tick_values.py``
holds them to the constructors and to the classes' field lists.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from uavfleet.avoidance.base import Neighbour, ObstacleView, Situation
from uavfleet.world import AvoidanceConfig, Command, Point, UAVSpec, UAVState

_new = object.__new__


def command(turn_rate_rad_s: float, speed_mps: float) -> Command:
    """``Command(turn_rate_rad_s, speed_mps)``."""
    c = _new(Command)
    c.__dict__.update(turn_rate_rad_s=turn_rate_rad_s, speed_mps=speed_mps, preview=())
    return c


def neighbour(uid: str, position: Point, velocity: Point) -> Neighbour:
    """``Neighbour(uid, position, velocity)``."""
    n = _new(Neighbour)
    n.__dict__.update(id=uid, position=position, velocity=velocity)
    return n


def fleet_neighbours(ids: Iterable[str], states: Iterable[UAVState]) -> list[Neighbour]:
    """``[Neighbour(uid, s.position, (s.speed_mps * cos(s.heading_rad), s.speed_mps *
    sin(s.heading_rad))) ...]`` for the pairs of ``ids`` and ``states``: the fleet as the
    others see it."""
    out = []
    cos, sin = math.cos, math.sin
    for uid, st in zip(ids, states, strict=True):
        v, h = st.speed_mps, st.heading_rad
        n = _new(Neighbour)
        n.__dict__.update(id=uid, position=st.position, velocity=(v * cos(h), v * sin(h)))
        out.append(n)
    return out


def situation(
    state: UAVState,
    spec: UAVSpec,
    waypoint: Point | None,
    obstacles: tuple[ObstacleView, ...],
    neighbours: tuple[Neighbour, ...],
    dt_s: float,
    margin_m: float,
    separation_m: float,
    config: AvoidanceConfig,
    nominal: Command | None,
) -> Situation:
    """``Situation(...)`` with every field given (in the class's order)."""
    s = _new(Situation)
    s.__dict__.update(
        state=state,
        spec=spec,
        waypoint=waypoint,
        obstacles=obstacles,
        neighbours=neighbours,
        dt_s=dt_s,
        margin_m=margin_m,
        separation_m=separation_m,
        config=config,
        nominal=nominal,
    )
    return s
