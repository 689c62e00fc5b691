"""Travel costs in a steady wind: flight time, not distance, priced in still-air metres.

In a uniform steady wind a leg's flight time is an asymmetric function of its displacement
(upwind legs take longer than downwind ones), so the cheapest task is not always the
nearest. :class:`WindTimeCosts` prices each (UAV, task) pair by the **least flight time**
around the known obstacles (:class:`~uavfleet.planning.wind.WindTimePlanner`: exact on the
reduced visibility graph with directed time weights), expressed as the distance that time
is worth in still air, ``airspeed_mps * t`` (m). The costs stay metre-equivalents, so the
weights ``w_d``/``w_c`` of Eq. 1 and the ``cost_m`` of ``TaskAssigned`` events keep their
unit (``cost_m`` is then "still-air metres": the time priced at the reference airspeed);
without wind they equal the path lengths.

What it ignores: gusts (zero-mean, left out), the turn radius (as the polyline lengths do)
and the differences between the UAVs' airspeeds: the reference airspeed is the slowest
UAV's (the one the wind slows most; :func:`reference_airspeed`). Whether the exact time
is worth it over the time along the distance-shortest path is measured in
``benchmarks/wind_costs.py``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from uavfleet.assignment.costs import PlannerCosts
from uavfleet.geometry import ObstacleMap
from uavfleet.planning.wind import WindTimePlanner
from uavfleet.world import Point, Scenario

FloatMatrix = npt.NDArray[np.float64]


class AirDistances:
    """A :class:`~uavfleet.assignment.costs.BatchPlanner` whose ``lengths`` are
    still-air-equivalent metres ``airspeed * least time`` over the shared ``obstacle_map``
    (cached by :class:`PlannerCosts` per map version)."""

    def __init__(self, obstacle_map: ObstacleMap, airspeed_mps: float, wind: Point) -> None:
        self.time_planner = WindTimePlanner(obstacle_map, airspeed_mps=airspeed_mps, wind=wind)

    @property
    def obstacle_map(self) -> ObstacleMap:
        return self.time_planner.obstacle_map

    def lengths(self, origins: Sequence[Point], destinations: Sequence[Point]) -> FloatMatrix:
        t = self.time_planner.times(origins, destinations)
        return np.asarray(t * self.time_planner.airspeed_mps, dtype=np.float64)

    def plan(self, start: Point, goal: Point, budget_s: float | None = None) -> object:
        return self.time_planner.plan(start, goal, budget_s)


class WindTimeCosts(PlannerCosts):
    """Least flight times in the steady ``wind`` (m/s) around the obstacles of
    ``obstacle_map`` (shared with the run's planner: pop-ups reach both), as still-air
    metres at ``airspeed_mps`` (see the module doc); inf where there is no path."""

    def __init__(
        self, obstacle_map: ObstacleMap, airspeed_mps: float, wind: Point, max_origins: int = 4096
    ) -> None:
        super().__init__(AirDistances(obstacle_map, airspeed_mps, wind), max_origins)


def reference_airspeed(scenario: Scenario) -> float:
    """The airspeed (m/s) the wind costs are priced at: the slowest UAV's."""
    return min((u.speed_mps for u in scenario.uavs), default=1.0)


def wind_costs(scenario: Scenario, obstacle_map: ObstacleMap) -> WindTimeCosts | None:
    """The time costs of ``scenario`` in its steady wind over ``obstacle_map``; None
    without a steady wind (gusts alone do not change the expected times)."""
    wind = scenario.environment.wind
    if not (wind.enabled and wind.speed_mps > 0.0):
        return None
    return WindTimeCosts(obstacle_map, reference_airspeed(scenario), wind.steady_mps)
