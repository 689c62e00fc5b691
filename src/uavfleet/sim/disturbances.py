"""The run's imperfect world: the scenario's ``environment:`` made into per-UAV random
streams from the run's seed, asked by the simulator once per tick.

Every draw comes from :class:`~uavfleet.environment.SeedTree` streams named by what they
drive and by UAV (``wind/uav3``, ``navigation/uav3``, ``detection/uav3``,
``comms/positions/uav3``), so one UAV's draws never depend on how many others there are
or in which order they are visited. With everything off, nothing is drawn and the
simulator runs exactly as in a perfect world (the seed is then inert).

What each disturbance does to the mission:

* **wind** (:class:`~uavfleet.environment.WindField`): each tick's wind per UAV, steady
  plus turbulence, handed to its :class:`~uavfleet.sim.vehicles.WindVehicle`;
* **navigation** (:class:`~uavfleet.environment.NavigationNoise`): the state a UAV
  *believes* (position and course off by the error), which its guidance, avoidance, task
  completion, progress watch and plans use; the safety measurements use the truth;
* **detection** (:class:`~uavfleet.environment.Detector`): whether a UAV's sensing tick
  detects a pop-up it is within range of;
* **comms** (:class:`PositionLinks`): the other UAVs' positions as a UAV's avoider knows
  them: broadcast every tick (the believed state), each message lost with probability
  ``loss`` and delivered ``latency_s`` later; a receiver extrapolates the last message it
  got along its velocity to now (dead reckoning). Messages of the assignment layer are
  the negotiation's business.

How the guidance copes (see :meth:`Disturbances.steers_legs`): with wind or navigation
noise a UAV steers for a point on its current leg a lookahead ahead
(:meth:`~uavfleet.vehicles.guidance.PathFollower.carrot`: :func:`lookahead_m`) instead of
the leg's end, so a push off the leg is flown back to it; and the avoider predicts a
fixed-wing's candidate paths at its ground speed (:meth:`Disturbances.guidance_spec`);
with navigation noise the avoider keeps the believed position a further
:attr:`Disturbances.navigation_allowance_m` from obstacles.
In a perfect world neither applies (the vehicle is always on its leg), so runs without
disturbances are those of before, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from uavfleet.avoidance.base import Neighbour
from uavfleet.environment import (
    CommsConfig,
    Detector,
    EnvironmentConfig,
    NavigationNoise,
    SeedTree,
    WindConfig,
    WindField,
)
from uavfleet.geometry.inflate import inflation_radius
from uavfleet.planning.wind import ground_turn_radius_m, wind_bound_mps
from uavfleet.sim.vehicles import SimulatedVehicle, VehicleDriver, WindVehicle
from uavfleet.world import Dynamics, Point, Scenario, UAVSpec, UAVState, VehicleKind

ALLOWANCE_SIGMAS = 2.0
"""Navigation allowance in standard deviations of the position error. Measured on the
paper's simulation (2 m margin, 1 m noise): without it a UAV hugging the margin with its
believed position intruded 0.1 m into a wall when its error reached 2.8 m (1 run in 22);
with 2 sigma that run keeps 1.97 m."""

NeighbourView = Callable[[int, str], tuple[Neighbour, ...]]
"""``view(i, uav)``: the other UAVs as UAV ``uav`` (the ``i``-th live one) knows them."""


@dataclass(frozen=True)
class PositionReport:
    """What one UAV broadcasts about itself: sent at ``t_s`` (s), position (m) and ground
    velocity (m/s) as it believes them."""

    sender: str
    t_s: float
    position: Point
    velocity: Point

    def at(self, t_s: float) -> Point:
        """The position extrapolated to ``t_s`` along the velocity (m)."""
        age = max(0.0, t_s - self.t_s)
        return (
            self.position[0] + self.velocity[0] * age,
            self.position[1] + self.velocity[1] * age,
        )


class PositionLinks:
    """The UAV-to-UAV position broadcasts: for every receiver, the last report it got from
    each sender. Per receiver one stream (``comms/positions/<receiver>``), one draw per
    sender per tick in id order; the delay is the same for every message, so each
    receiver's queue stays in send order."""

    def __init__(
        self,
        config: CommsConfig,
        ids: Sequence[str],
        seeds: SeedTree,
        start: Sequence[PositionReport],
    ) -> None:
        self.config = config
        self.ids = tuple(ids)
        self._rng = {r: seeds.rng(f"comms/positions/{r}") for r in self.ids}
        self._queue: dict[str, deque[PositionReport]] = {r: deque() for r in self.ids}
        # the mission plan tells everybody where everybody starts
        self.last: dict[str, dict[str, PositionReport]] = {
            r: {p.sender: p for p in start if p.sender != r} for r in self.ids
        }
        self.sent = 0
        self.dropped = 0

    def broadcast(self, t_s: float, reports: Sequence[PositionReport]) -> None:
        """Every report of ``reports`` (one per live sender, in id order) offered to every
        other live UAV at ``t_s``; those due by ``t_s`` are delivered at once."""
        senders = {p.sender for p in reports}
        loss, latency = self.config.loss, self.config.latency_s
        for r in self.ids:
            if r not in senders:
                continue
            out = [p for p in reports if p.sender != r]
            if not out:
                continue
            self.sent += len(out)
            draws = self._rng[r].random(len(out)) if loss > 0 else None
            q = self._queue[r]
            for i, p in enumerate(out):
                if draws is not None and draws[i] < loss:
                    self.dropped += 1
                    continue
                q.append(PositionReport(p.sender, p.t_s + latency, p.position, p.velocity))
            last = self.last[r]
            while q and q[0].t_s <= t_s + 1e-9:
                m = q.popleft()
                sent_at = m.t_s - latency  # stored as the delivery time while queued
                last[m.sender] = PositionReport(m.sender, sent_at, m.position, m.velocity)

    def known(self, receiver: str, t_s: float) -> dict[str, tuple[Point, Point, float]]:
        """What ``receiver`` knows of the others at ``t_s``: sender -> (extrapolated
        position m, velocity m/s, age of the report s)."""
        return {
            s: (p.at(t_s), p.velocity, t_s - p.t_s) for s, p in self.last.get(receiver, {}).items()
        }


class Disturbances:
    """The disturbances of one run (see the module doc). Build with the scenario's
    environment, the UAVs' start states (id order) and the run's seed."""

    def __init__(self, config: EnvironmentConfig, start: Sequence[UAVState], seed: int) -> None:
        self.config = config
        self.seeds = SeedTree(seed)
        ids = [s.id for s in start]
        self.ids = tuple(ids)
        self.wind = WindField(config.wind, ids, self.seeds) if config.wind.enabled else None
        self.navigation = (
            NavigationNoise(config.navigation, ids, self.seeds)
            if config.navigation.enabled
            else None
        )
        self.detectors = (
            {u: Detector(config.detection, self.seeds.rng(f"detection/{u}")) for u in ids}
            if config.detection.enabled
            else None
        )
        self.positions = (
            PositionLinks(config.comms, ids, self.seeds, [report(s) for s in start])
            if config.comms.enabled
            else None
        )
        self._wind_now: dict[str, Point] = {}
        self._ground_specs: dict[tuple[str, float], UAVSpec] = {}

    @property
    def steers_legs(self) -> bool:
        """Whether guidance must fly legs back (wind or navigation noise push UAVs off)."""
        return self.wind is not None or self.navigation is not None

    def guidance_spec(self, spec: UAVSpec, state: UAVState) -> UAVSpec:
        """The vehicle as the avoider should predict it: in wind a fixed-wing flies its
        candidate arcs over the ground at its ground speed (rounded to 0.25 m/s, so the
        avoider's per-vehicle tables are reused), not at its airspeed; else ``spec``."""
        if self.wind is None or spec.kind is not VehicleKind.FIXED_WING:
            return spec
        v = max(0.25, round(state.speed_mps * 4.0) / 4.0)
        key = (spec.id, v)
        got = self._ground_specs.get(key)
        if got is None or got.speed_mps != v or got.id != spec.id:
            got = dataclasses.replace(spec, speed_mps=v)
            self._ground_specs[key] = got
        return got

    @property
    def navigation_allowance_m(self) -> float:
        """How much further than the margin the avoider keeps a UAV's *believed* position
        from obstacles (m): ``ALLOWANCE_SIGMAS`` standard deviations of the position
        error, so that the true position crosses the obstacle's edge only when the error
        across the track exceeds ``margin_m`` plus that allowance."""
        if self.navigation is None:
            return 0.0
        return ALLOWANCE_SIGMAS * self.config.navigation.position_sigma_m

    @property
    def separation_allowance_m(self) -> float:
        """How much further than ``separation_m`` the avoider keeps a UAV's *believed*
        position from the others as it hears them (m): ``ALLOWANCE_SIGMAS`` standard
        deviations of the error of their difference (each position is off by its own
        navigation error, independent: ``sqrt(2)`` sigma), so that two UAVs come closer
        than ``separation_m`` in truth only when that error exceeds the allowance. Without
        it, two UAVs the avoider kept 2.2 m apart as they believed flew side by side
        0.4-1 m apart in truth (the paper's simulation, 1 m noise)."""
        if self.navigation is None:
            return 0.0
        return ALLOWANCE_SIGMAS * math.sqrt(2.0) * self.config.navigation.position_sigma_m

    def set_winds(self, dt_s: float, drivers: Mapping[str, VehicleDriver]) -> None:
        """Advance the turbulence and tell each wind-carried vehicle its wind for the
        coming tick (its airspeed sets how fast its turbulence decorrelates)."""
        if self.wind is None:
            return
        winds = self.advance_wind(dt_s, {u: d.spec.speed_mps for u, d in drivers.items()})
        steady = self.steady_wind
        for u, d in drivers.items():
            if isinstance(d, WindVehicle):
                d.set_wind(steady, winds[u])

    def neighbours(self, t_s: float, states: Mapping[str, UAVState]) -> NeighbourView:
        """How each live UAV (``states``: believed states, visiting order) sees the others
        this tick: their states as broadcast, at once, in a perfect link; with ``comms``,
        the last report received, extrapolated to now."""
        ids = list(states)
        if self.positions is None:
            seen = [
                Neighbour(
                    id=o,
                    position=(st := states[o]).position,
                    velocity=(
                        st.speed_mps * math.cos(st.heading_rad),
                        st.speed_mps * math.sin(st.heading_rad),
                    ),
                )
                for o in ids
            ]
            return lambda i, _u: (*seen[:i], *seen[i + 1 :])
        links = self.positions
        links.broadcast(t_s, [report(states[o]) for o in ids])

        def heard(_i: int, u: str) -> tuple[Neighbour, ...]:
            known = links.known(u, t_s)
            return tuple(
                Neighbour(id=o, position=known[o][0], velocity=known[o][1])
                for o in ids
                if o != u and o in known
            )

        return heard

    @property
    def steady_wind(self) -> Point:
        """The steady wind (east, north m/s); (0, 0) without wind."""
        return self.config.wind.steady_mps if self.wind is not None else (0.0, 0.0)

    def advance_wind(self, dt_s: float, airspeed_mps: Mapping[str, float]) -> dict[str, Point]:
        """The wind each UAV meets over the coming tick (m/s), turbulence advanced."""
        if self.wind is None:
            return {}
        self._wind_now = self.wind.step(dt_s, dict(airspeed_mps))
        return self._wind_now

    def believed(self, truth: UAVState) -> UAVState:
        """What the UAV believes of itself (the truth without navigation noise)."""
        if self.navigation is None:
            return truth
        pos, heading = self.navigation.believed(truth.id, truth.position, truth.heading_rad)
        return UAVState(truth.id, truth.t_s, pos, heading, truth.speed_mps, truth.alive)

    def advance_navigation(self, dt_s: float) -> None:
        if self.navigation is not None:
            self.navigation.step(dt_s)

    def detects(self, uav: str) -> bool:
        """One sensing tick of ``uav`` on a pop-up in its range: detected or not."""
        return self.detectors is None or self.detectors[uav].detects()


def simulated_vehicle(config: EnvironmentConfig, spec: UAVSpec) -> VehicleDriver:
    """The simulated vehicle for ``spec``: in wind, one the air mass carries (a fixed-wing
    saying how far it may stray from a flyable plan: :func:`planning_allowance_m`, the
    gusts' tracking allowance and, with navigation noise, the believed position's wander:
    a plan is flown back to from within that, and replanned from the pose beyond it)."""
    if config.wind.enabled:
        drv = WindVehicle(spec, config.wind.steady_mps)
        if spec.kind is VehicleKind.FIXED_WING:
            drv.allowance_m = planning_allowance_m(config)
        return drv
    return SimulatedVehicle(spec)


STEADY_TRACKING_M = 0.3
"""Cross-track error (m) of a fixed-wing flying a flyable plan of its ground turn radius in
a steady wind (any direction, any speed below its airspeed): at most 0.18 m measured on
random plans at 15 m/s, 10 Hz; the property test in ``tests/test_wind_flight.py`` holds
the bound on random winds and plans."""

GUST_TRACKING_S = 2.0
"""What gusts add to that error, in seconds of the gust's standard deviation (m per m/s):
flying random plans at 15 m/s in a 5 m/s wind with 1.5 m/s gusts (length scale 200 m),
the worst cross-track error of 40 flights was 2.6 m (median 1.1 m), i.e. 1.7 s of the
gust; the autopilot corrects for the wind it estimates over
:data:`~uavfleet.sim.vehicles.WIND_ESTIMATE_S`, the arc tracker's feedback the rest."""


def wind_tracking_allowance_m(wind: WindConfig) -> float:
    """How far (m) a wind-carried fixed-wing may stray from the flyable plan it tracks:
    ``STEADY_TRACKING_M + GUST_TRACKING_S * gust_mps`` (0 without wind)."""
    if not wind.enabled:
        return 0.0
    return STEADY_TRACKING_M + GUST_TRACKING_S * float(wind.gust_mps)


def planning_allowance_m(config: EnvironmentConfig) -> float:
    """How much wider than ``margin_m`` (m) the run's planners keep their paths from the
    known obstacles in an imperfect world: the navigation allowance (the believed position
    the guidance keeps on the plan is that far from the truth, :data:`ALLOWANCE_SIGMAS`
    sigmas) plus, in wind, the tracking allowance (:func:`wind_tracking_allowance_m`).
    The margin breaches are still measured against ``margin_m``."""
    nav = (
        ALLOWANCE_SIGMAS * config.navigation.position_sigma_m if config.navigation.enabled else 0.0
    )
    return nav + wind_tracking_allowance_m(config.wind)


def planning_scenario(scenario: Scenario, config: EnvironmentConfig | None = None) -> Scenario:
    """``scenario`` as the run's planners see it in the disturbances ``config`` (default:
    its ``environment``): the margin widened by :func:`planning_allowance_m`, and each
    kinematic fixed-wing given the turn radius it can hold over the ground in the wind
    (:func:`~uavfleet.planning.wind.ground_turn_radius_m` with
    :func:`~uavfleet.planning.wind.wind_bound_mps`), so that its flyable plans are arcs
    it flies. A perfect world returns ``scenario`` itself (the runs of before, bit for
    bit).

    The allowance gives way to the tasks: it is never wider than the room the nearest task
    leaves beyond the margin (:func:`task_room_m`), so a task the margin itself allows is
    never made unreachable by it (a task 7.6 m from a wall, margin 5 m, allowance 5.3 m, was
    declared unreachable at the start). The avoider keeps its own navigation allowance."""
    env = scenario.environment if config is None else config
    extra = planning_allowance_m(env)
    w_max = wind_bound_mps(env.wind)
    if extra <= 0.0 and w_max <= 0.0:
        return scenario
    if extra > 0.0:
        extra = min(extra, max(0.0, task_room_m(scenario)))
    uavs = tuple(
        dataclasses.replace(
            u,
            turn_radius_m=max(
                u.min_turn_radius_m,
                ground_turn_radius_m(u.speed_mps, u.max_turn_rate_rad_s, w_max),
            ),
        )
        if w_max > 0.0 and u.kind is VehicleKind.FIXED_WING and u.dynamics is Dynamics.KINEMATIC
        else u
        for u in scenario.uavs
    )
    return dataclasses.replace(scenario, margin_m=scenario.margin_m + extra, uavs=uavs)


def task_room_m(scenario: Scenario) -> float:
    """How much the planning margin may grow beyond ``margin_m`` (m) with every task still
    outside it: the least distance from a task to a known obstacle, less the margin
    inflated as the planners inflate it (its corner fans lie up to
    :func:`~uavfleet.geometry.inflate.inflation_radius` out) and 1 cm; inf without tasks
    or obstacles."""
    if not scenario.tasks or not scenario.obstacles:
        return math.inf
    polys = [shapely.Polygon(o.polygon, o.holes) for o in scenario.obstacles]
    points = shapely.points([t.position for t in scenario.tasks])
    d = float(np.min(shapely.distance(points[:, None], np.asarray(polys)[None, :])))
    scale = scenario.margin_m / inflation_radius(scenario.margin_m) if scenario.margin_m else 1.0
    return d * scale - scenario.margin_m - 0.01


def lookahead_m(spec: UAVSpec, task_radius_m: float) -> float:
    """How far along its leg a UAV pushed off it steers to rejoin it (m): two minimum turn
    radii of a fixed-wing, two seconds of flight of a multirotor, never under two task
    radii."""
    r = 2.0 * task_radius_m
    if spec.kind is VehicleKind.FIXED_WING:
        return max(r, 2.0 * spec.min_turn_radius_m)
    return max(r, 2.0 * spec.speed_mps)


def report(s: UAVState) -> PositionReport:
    """``s`` as a position broadcast (its ground velocity from course and speed)."""
    return PositionReport(
        s.id,
        s.t_s,
        s.position,
        (s.speed_mps * math.cos(s.heading_rad), s.speed_mps * math.sin(s.heading_rad)),
    )
