"""The mission simulator: the paper's hierarchy (Fig. 4) on one event queue.

Layers and when each runs:

* **task assignment** (negotiation by default) on an event: mission start, a task
  completed, a task added, a UAV lost, a UAV reporting its task unreachable;
* **path planning** with the obstacles known so far, for a UAV whose task changed and
  for every UAV whose remaining path a newly known static pop-up blocks;
* **collision avoidance** every tick for every UAV, against other UAVs, moving threats,
  pop-ups not yet in the planner's map and known obstacles near the vehicle.

Time: one heap ordered by ``(time, priority, sequence)``; periodic ticks are entries of
the same heap (lowest priority at their time), so scheduled events (pop-ups, UAV loss,
new tasks) and derived ones (task completed, renegotiation) interleave deterministically.
Tick ``k`` runs at ``k * dt_s`` exactly (no accumulated float drift). UAVs are always
visited in sorted id order. The clock is injected: a :class:`~uavfleet.sim.clock.SimClock`
runs as fast as possible, a wall clock paces the same loop for a ground station.

Outputs: an immutable :class:`~uavfleet.sim.trace.Trace` and nothing else.

Pieces it delegates to, each given values and returning what it decided:
:mod:`~uavfleet.sim.components` (the algorithms, built from the scenario and seed),
:mod:`~uavfleet.sim.knowledge` (pop-ups and who has sensed them),
:mod:`~uavfleet.sim.tasking` (task state, negotiations, planning, task completion and the
stall watch; given the vehicle records and the event log, it asks for later work through
a callback),
:mod:`~uavfleet.sim.disturbances` (the environment's wind, believed states, detection
draws and position broadcasts, from the run's seed),
:mod:`~uavfleet.sim.safety` (intrusions, margin breaches, clearance, separation),
:mod:`~uavfleet.sim.flight` (the tick: sensing, the avoider's view, commands, vehicle
steps and the tick's measurements, for the whole fleet at once where a layer allows it) and
:mod:`~uavfleet.sim.summary` (the typed summary). What is left here is the heap, the loop,
the recording of each tick's states into the trace's arrays and the dispatch of the
heap's entries (including the news of UAVs lost or rejoined and of pop-ups, which decide
what the other pieces are told; a detection made while the tick senses comes back here
through :meth:`Simulator._on_detection`).
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavfleet.assignment.base import Assigner, CostOracle
from uavfleet.avoidance.base import Avoider
from uavfleet.environment import EnvironmentConfig
from uavfleet.geometry import geometry_of
from uavfleet.planning.base import Planner
from uavfleet.sim import events as ev
from uavfleet.sim._frozen import frozen_setup
from uavfleet.sim.clock import Clock, SimClock
from uavfleet.sim.components import Components
from uavfleet.sim.components import build as build_components
from uavfleet.sim.disturbances import Disturbances, planning_scenario, simulated_vehicle
from uavfleet.sim.flight import Flight
from uavfleet.sim.knowledge import Detection, Knowledge, PopUpTrack
from uavfleet.sim.safety import SafetyMonitor
from uavfleet.sim.state import UAVRecord, alive_records
from uavfleet.sim.summary import MissionSummary, TimingStats
from uavfleet.sim.tasking import Tasking, start_loiter
from uavfleet.sim.trace import Trace, TraceEvent
from uavfleet.sim.vehicles import VehicleDriver, make_driver
from uavfleet.world import (
    Dynamics,
    Scenario,
    Task,
    TaskAddedEvent,
    UAVLostEvent,
    VehicleKind,
    natural_key,
)

# Priorities at equal time: losses first (a lost UAV must not win a negotiation), then
# new knowledge, then derived work, the tick last.
_P_LOST, _P_TASK_ADDED, _P_POPUP, _P_NEGOTIATE, _P_REPLAN, _P_TICK = 0, 1, 2, 5, 6, 9
_SCHEDULED = {"negotiate": _P_NEGOTIATE, "replan": _P_REPLAN}
"""Priority of the work the tasking asks for, by kind (see
:data:`~uavfleet.sim.tasking.ScheduleFn`)."""

XY = tuple[float, float]

ProgressFn = Callable[[float, float], None]
TickGateFn = Callable[[float], bool]
"""Asked before each tick's work at its mission time ``t_s``: False skips that work (the
vehicles' next step covers the time), so a real-time loop that is late catches up instead
of stretching mission time. The tick is still recorded and watched."""
ObserverFn = Callable[
    [float, Mapping[str, tuple[float, float, float, float]], Sequence[TraceEvent]], None
]
"""Called after each tick is recorded with its mission time, each live UAV's
``(x, y, heading_rad, speed)`` and the events since the last call (a live map's feed)."""
MonitorFn = Callable[[float], Sequence[tuple[str, str]]]
"""Called at each tick's mission time ``t_s`` (after the clock's wait, before the tick) with
news from outside the simulation, as ``(kind, uav)`` pairs: ``("lost", id)`` (the link
fell silent), ``("rejoined", id)`` (heard again), ``("stop", reason)`` (end the run now,
e.g. Ctrl-C at a ground station). A ground station's link watchdog is one."""


@dataclass(order=True)
class _Entry:
    t_s: float
    priority: int
    seq: int
    kind: str = field(compare=False)
    payload: Any = field(compare=False, default=None)


class Simulator:
    """One mission run. Build it, call :meth:`run` once, get a :class:`Trace`."""

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int | None = None,
        planner: Planner | None = None,
        assigner: Assigner | None = None,
        avoider: Avoider | None = None,
        costs: CostOracle | None = None,
        components: Components | None = None,
        clock: Clock | None = None,
        drivers: Mapping[str, VehicleDriver] | None = None,
        progress: ProgressFn | None = None,
        monitor: MonitorFn | None = None,
        tick_gate: TickGateFn | None = None,
        observer: ObserverFn | None = None,
    ) -> None:
        self.scenario = scenario
        self.monitor = monitor
        self.tick_gate = tick_gate
        self.observer = observer
        self._observed = 0  # events already passed to the observer
        self._stopped: str | None = None
        self.cfg = scenario.sim
        self.seed = scenario.sim.seed if seed is None else int(seed)
        self.clock = clock or SimClock()
        self.progress = progress
        # planners see the margin widened by the disturbances' allowances and, in wind,
        # fixed-wings' ground turn radii; the safety measurements keep the scenario's own
        plans = planning_scenario(scenario, EnvironmentConfig() if drivers else None)
        if components is None:
            components = build_components(
                plans,
                self.seed,
                planner=planner,
                assigner=assigner,
                avoider=avoider,
                costs=costs,
            )
        else:
            components = components.replace(
                planner=planner, assigner=assigner, avoider=avoider, costs=costs
            )
        self.planner: Planner = components.planner
        self.assigner: Assigner = components.assigner
        self.avoider: Avoider = components.avoider
        self.costs: CostOracle = components.costs
        # The run's one obstacle geometry: raw polygons for intrusions, clearance and the
        # avoider's view; the planner searches its inflated map.
        self.geometry = geometry_of(scenario)
        self.safety = SafetyMonitor(self.geometry, scenario.sim.separation_m)
        self.uavs: dict[str, UAVRecord] = {}
        # vehicles behind drivers (a ground station's) fly in the real world's disturbances
        env = scenario.environment if not drivers else EnvironmentConfig()
        for spec in sorted(plans.uavs, key=lambda u: natural_key(u.id)):  # uav2 < uav10
            drv = (drivers or {}).get(spec.id) or (
                make_driver(spec, scenario.origin)
                if spec.dynamics is Dynamics.JSBSIM
                else simulated_vehicle(env, spec)
            )
            self.uavs[spec.id] = UAVRecord(spec=spec, driver=drv)
        self.disturbances = Disturbances(
            env, [u.driver.state() for u in self.uavs.values()], self.seed
        )
        self.knowledge = Knowledge(scenario.popups, scenario.sim)
        self.events: list[TraceEvent] = []
        self._heap: list[_Entry] = []
        self._seq = itertools.count()
        self.tasking = Tasking(
            plans,
            self.uavs,
            self.events,
            planner=self.planner,
            assigner=self.assigner,
            costs=self.costs,
            schedule=lambda t_s, kind, payload: self._push(t_s, _SCHEDULED[kind], kind, payload),
        )
        self.flight = Flight(
            scenario,
            self.uavs,
            avoider=self.avoider,
            geometry=self.geometry,
            safety=self.safety,
            knowledge=self.knowledge,
            disturbances=self.disturbances,
            tasking=self.tasking,
            events=self.events,
            on_detection=self._on_detection,
        )
        self._pending_task_events = sum(1 for e in scenario.events if isinstance(e, TaskAddedEvent))
        self.t_end = 0.0
        self.finished = False

    @property
    def tasks(self) -> Mapping[str, Task]:
        """Every task of the mission so far (added ones too), by id."""
        return self.tasking.tasks

    @property
    def open(self) -> set[str]:
        """Tasks neither completed nor unreachable."""
        return self.tasking.open

    @property
    def completed(self) -> Mapping[str, str]:
        """Completed tasks and the UAV that completed each."""
        return self.tasking.completed

    def _observe(
        self, observer: ObserverFn, t: float, ids: Sequence[str], row: Any, alive_row: Any
    ) -> None:
        states = {
            uid: (float(row[j, 0]), float(row[j, 1]), float(row[j, 2]), float(row[j, 3]))
            for j, uid in enumerate(ids)
            if alive_row[j]
        }
        new = self.events[self._observed :]
        self._observed = len(self.events)
        observer(t, states, new)

    # -- queue ------------------------------------------------------------------------------
    def _push(self, t_s: float, priority: int, kind: str, payload: Any = None) -> None:
        heapq.heappush(self._heap, _Entry(t_s, priority, next(self._seq), kind, payload))

    def _emit(self, t_s: float, type_: str, **data: Any) -> None:
        self.events.append(TraceEvent(t_s, type_, data))

    # -- run --------------------------------------------------------------------------------
    @frozen_setup  # the set-up stays out of the collector's full passes until the end
    def run(self) -> Trace:
        cfg = self.cfg
        dt = cfg.dt_s
        n_ticks = math.floor(cfg.t_max_s / dt + 1e-9)
        for e in self.scenario.events:
            if isinstance(e, UAVLostEvent):
                self._push(e.at_s, _P_LOST, "uav_lost", e.uav)
            elif isinstance(e, TaskAddedEvent):
                self._push(e.at_s, _P_TASK_ADDED, "task_added", e.task)
        for tr in self.knowledge.tracks.values():
            self._push(tr.popup.appears_s, _P_POPUP, "popup", tr.popup.id)
        ids = tuple(self.uavs)
        states = np.full((n_ticks + 1, len(ids), 4), np.nan)
        alive = np.zeros((n_ticks + 1, len(ids)), dtype=bool)
        noisy = self.disturbances.navigation is not None
        self._believed = np.full((n_ticks + 1, len(ids), 3), np.nan) if noisy else None
        self.flight.update_beliefs()
        self._emit(0.0, ev.MISSION_STARTED, uavs=list(ids), tasks=sorted(self.tasks))
        self.flight.check_start(0.0)
        self.tasking.request_negotiation(0.0, "mission_start")
        self._push(0.0, _P_TICK, "tick", 0)
        # every heap entry but the tick: kind -> handler(t, payload)
        handlers: dict[str, Callable[[float, Any], None]] = {
            "negotiate": lambda t, _: self.tasking.negotiate(t),
            "uav_lost": lambda t, uid: self._on_uav_lost(t, str(uid)),
            "task_added": self._on_task_added,
            "popup": lambda t, pid: self._on_popup(t, str(pid)),
            "replan": lambda t, job: self.tasking.replan(t, *job),
        }
        self.clock.start()
        wall0 = time.perf_counter()
        last_k = 0
        while self._heap:
            entry = heapq.heappop(self._heap)
            t = entry.t_s
            if entry.kind == "tick":
                k = int(entry.payload)
                self.clock.wait_until(t)
                if self.monitor is not None:
                    self._on_news(t, self.monitor(t))
                self._record(states, alive, k)
                if self.observer is not None:
                    self._observe(self.observer, t, ids, states[k], alive[k])
                last_k = k
                if self._stopped is not None:
                    break
                if self._mission_done():
                    self._finish(t)
                    break
                if k >= n_ticks:
                    break
                if self.tick_gate is None or self.tick_gate(t):
                    self.flight.tick(t, dt)
                self._push((k + 1) * dt, _P_TICK, "tick", k + 1)
                if self.progress is not None and k % 50 == 0:
                    self.progress(t, cfg.t_max_s)
            else:
                handlers[entry.kind](t, entry.payload)
        if not self.finished and self._stopped is not None:
            self.t_end = last_k * dt
            self._emit(self.t_end, ev.MISSION_STOPPED, reason=self._stopped)
        elif not self.finished:
            self.t_end = last_k * dt
            self._emit(
                self.t_end, ev.MISSION_TIMED_OUT, t_max_s=cfg.t_max_s, tasks_open=sorted(self.open)
            )
        if self.observer is not None and self._observed < len(self.events):
            # the mission's last facts (finished, completed, timed out) come after its last
            # recorded tick
            self.observer(self.t_end, {}, self.events[self._observed :])
            self._observed = len(self.events)
        wall = time.perf_counter() - wall0
        if self.progress is not None:
            self.progress(cfg.t_max_s, cfg.t_max_s)
        times = np.arange(last_k + 1, dtype=np.float64) * dt
        states = states[: last_k + 1]
        alive = alive[: last_k + 1]
        summary = self._summary(wall).to_dict()
        return Trace(
            scenario=self.scenario,
            seed=self.seed,
            times=times,
            uav_ids=ids,
            states=states,
            alive=alive,
            events=tuple(self.events),
            summary=summary,
            believed=None if self._believed is None else self._believed[: last_k + 1],
        )

    def _mission_done(self) -> bool:
        return not self.open and self._pending_task_events == 0

    def _alive(self) -> list[UAVRecord]:
        return alive_records(self.uavs)

    def _finish(self, t: float) -> None:
        """The mission is over (paper §3, event iii): nothing is left open. The assignment
        layer hears it as its last event, every UAV still flying is sent to loiter (a
        multirotor hovers) where it is, and the trace says whether every task was done."""
        self.finished = True
        self.t_end = t
        orders: dict[str, str] = {}
        for u in self._alive():
            u.task, u.route, u.follower = None, (), None
            start_loiter(u, self.tasking.flyable)
            orders[u.id] = "hover" if u.spec.kind is VehicleKind.MULTIROTOR else "loiter"
        done = self._all_done()
        self._emit(
            t,
            ev.MISSION_FINISHED,
            outcome="completed" if done else "incomplete",
            tasks_completed=len(self.completed),
            tasks_unreachable=sorted(self.tasking.unreachable),
            orders=orders,
        )
        if done:
            self._emit(t, ev.MISSION_COMPLETED, makespan_s=round(self.tasking.makespan, 6))

    def _all_done(self) -> bool:
        """Every task of the mission (added ones too) was completed."""
        return self.finished and len(self.completed) == len(self.tasks)

    def _record(self, states: np.ndarray, alive: np.ndarray, k: int) -> None:
        """Row ``k`` of the trace (true states, beliefs with noise), one write per row."""
        bel, live, rows = self._believed, [], []
        for j, u in enumerate(self.uavs.values()):
            if u.alive:
                s = u.driver.state()
                live.append(j)
                rows.append((s.position[0], s.position[1], s.heading_rad, s.speed_mps))
                if bel is not None and (b := u.believed) is not None:
                    bel[k, j] = (b.position[0], b.position[1], b.heading_rad)
        if live:  # a plain row write when every UAV flies (faster than a list index)
            at = slice(None) if len(live) == states.shape[1] else live
            states[k, at], alive[k, at] = rows, True

    # -- events -----------------------------------------------------------------------------
    def _on_uav_lost(self, t: float, uid: str) -> None:
        u = self.uavs.get(uid)
        if u is None or not u.alive:
            return
        u.alive = False
        self._emit(t, ev.UAV_LOST, uav=uid, task=u.task)
        u.task, u.route, u.follower = None, (), None
        if not any(v.alive for v in self.uavs.values()):
            for tid in sorted(self.open):
                self.tasking.mark_unreachable(t, tid, None, "no UAV left")
            return
        self.tasking.request_negotiation(t, "uav_lost")

    def _on_news(self, t: float, news: Sequence[tuple[str, str]]) -> None:
        """Facts from the monitor (see :data:`MonitorFn`), in the order given."""
        for kind, arg in news:
            if kind == "lost":
                self._on_uav_lost(t, arg)
            elif kind == "rejoined":
                self._on_uav_rejoined(t, arg)
            elif kind == "stop":
                self._stopped = arg or "stopped"
            else:
                raise ValueError(f"monitor: unknown news {kind!r}")

    def _on_uav_rejoined(self, t: float, uid: str) -> None:
        """A lost UAV is heard again: it loiters where it is until the renegotiation."""
        u = self.uavs.get(uid)
        if u is None or u.alive:
            return
        u.alive = True
        u.task, u.route, u.follower, u.loiter_center = None, (), None, None
        self._emit(t, ev.UAV_REJOINED, uav=uid)
        start_loiter(u, self.tasking.flyable)
        self.tasking.request_negotiation(t, "uav_rejoined")

    def _on_task_added(self, t: float, task: Task) -> None:
        self._pending_task_events -= 1
        self.tasking.add_task(task)
        self._emit(
            t, ev.TASK_ADDED, task=task.id, position=list(task.position), task_type=task.type
        )
        self.tasking.request_negotiation(t, "task_added")

    def _on_popup(self, t: float, pid: str) -> None:
        appeared, detection = self.knowledge.appear(t, pid)
        self.events.append(appeared)
        if detection is not None:
            self._on_detection(detection)

    def _on_detection(self, d: Detection) -> None:
        """A UAV (or, with sensing off, everybody) learnt of a pop-up. News for the fleet:
        a static one joins the planner's map, blocked paths are replanned and tasks it
        swallowed are unreachable. A second UAV sensing a known one (detections not
        shared): that UAV replans if blocked."""
        t, tr = d.t_s, d.track
        self.events.append(d.event())
        if not d.first:
            if d.uav is not None:
                self.tasking.replan_if_blocked(t, self.uavs[d.uav], tr.grown)
            return
        p = tr.popup
        if p.moving:
            return  # moving threats are the avoidance layer's (paper §6)
        self.tasking.add_obstacle(p.id, p.shape_at(t))
        tr.in_planner = True
        omap = self.planner.obstacle_map  # its inflation of the pop-up, if the map keeps it
        tr.grown = omap.inflated(p.id) if p.id in omap else self.geometry.grow(p.shape_at(t))
        for u in self._alive():
            if self._knows(u, tr):
                self.tasking.replan_if_blocked(t, u, tr.grown)
        # Task positions swallowed by the new obstacle can no longer be reached.
        self.tasking.mark_swallowed(t, p.id)

    def _knows(self, u: UAVRecord, tr: PopUpTrack) -> bool:
        return self.knowledge.knows(u.id, tr)

    # -- summary ----------------------------------------------------------------------------
    def _summary(self, wall_s: float) -> MissionSummary:
        return MissionSummary.rounded(
            scenario=self.scenario.name,
            seed=self.seed,
            tasks_total=len(self.tasks),
            tasks_completed=len(self.completed),
            tasks_unreachable=tuple(sorted(self.tasking.unreachable)),
            tasks_open=tuple(sorted(self.open)),
            mission_completed=self._all_done(),
            makespan_s=self.tasking.makespan,
            t_end_s=self.t_end,
            distance_m={u.id: u.distance_m for u in self.uavs.values()},
            loiter_distance_m={u.id: u.loiter_distance_m for u in self.uavs.values()},
            tasks_per_uav={u.id: tuple(u.completed) for u in self.uavs.values()},
            uavs_lost=tuple(sorted(u.id for u in self.uavs.values() if not u.alive)),
            min_separation_m=self.safety.min_separation_m,
            separation_m=self.cfg.separation_m,
            min_obstacle_clearance_m=self.safety.min_clearance_m,
            obstacle_intrusions=self.safety.intrusions,
            margin_m=self.scenario.margin_m,
            margin_breaches=self.safety.breaches,
            assignments=self.tasking.assignments,
            assignment_ms=TimingStats.of(self.tasking.neg_ms),
            planning_ms=TimingStats.of(self.tasking.plan_ms),
            planning_timeouts=self.tasking.plan_timeouts,
            wall_s=wall_s,
        )


def simulate(
    scenario: Scenario,
    *,
    seed: int | None = None,
    progress: ProgressFn | None = None,
    **components: Any,
) -> Trace:
    """Run ``scenario`` to completion (or ``sim.t_max_s``) and return its trace."""
    return Simulator(scenario, seed=seed, progress=progress, **components).run()
