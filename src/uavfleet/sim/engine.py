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
:mod:`~uavfleet.sim.safety` (intrusions, margin breaches, clearance, separation) and
:mod:`~uavfleet.sim.summary` (the typed summary). Why the rest is one module (about 800
lines): the heap, the loop, the tick and the tasking (assignment events, task state,
planning and the stall watch) all read and change the same per-UAV records within one
event; split further, they would pass those records back and forth on every call.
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
import shapely
from shapely.geometry import LineString, Point
from shapely.ops import nearest_points

from uavfleet.assignment.base import Agent, Assigner, AssignmentProblem, CostOracle
from uavfleet.avoidance.base import Avoider, Neighbour, ObstacleView, Situation
from uavfleet.geometry import inflate_one
from uavfleet.planning.base import Planner, PlanStatus
from uavfleet.sim import events as ev
from uavfleet.sim.clock import Clock, SimClock
from uavfleet.sim.components import Components
from uavfleet.sim.components import build as build_components
from uavfleet.sim.knowledge import Detection, Knowledge, PopUpTrack
from uavfleet.sim.safety import SafetyMonitor
from uavfleet.sim.state import UAVRecord, dist, path_length
from uavfleet.sim.summary import MissionSummary, TimingStats
from uavfleet.sim.trace import Trace, TraceEvent
from uavfleet.sim.vehicles import SimulatedVehicle, VehicleDriver
from uavfleet.vehicles.guidance import PathFollower
from uavfleet.world import (
    Command,
    Scenario,
    Task,
    TaskAddedEvent,
    UAVLostEvent,
    UAVState,
    VehicleKind,
    natural_key,
)

# Priorities at equal time: losses first (a lost UAV must not win a negotiation), then
# new knowledge, then derived work, the tick last.
_P_LOST, _P_TASK_ADDED, _P_POPUP, _P_NEGOTIATE, _P_REPLAN, _P_TICK = 0, 1, 2, 5, 6, 9

PLAN_RETRY_S = 1.0
"""A plan that ran out of its budget is retried this much mission time later (s): a
timeout says nothing about whether a path exists, so the task stays the UAV's."""
COMMS_RETRY_S = 1.0
"""Delay (s) before negotiating again when lost messages left a UAV unreached."""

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
        if components is None:
            components = build_components(
                scenario,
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
        # Raw (not inflated) static obstacles, for intrusion and clearance measurement.
        self.safety = SafetyMonitor(
            scenario.obstacles, scenario.margin_m, scenario.sim.separation_m
        )
        self._static_views = [
            ObstacleView(id=o.id, polygon=o.shape(), known=True) for o in scenario.obstacles
        ]
        self._static_tree = shapely.STRtree([v.polygon for v in self._static_views])
        self.uavs: dict[str, UAVRecord] = {}
        for spec in sorted(scenario.uavs, key=lambda u: natural_key(u.id)):  # uav2 < uav10
            drv = (drivers or {}).get(spec.id) or SimulatedVehicle(spec)
            self.uavs[spec.id] = UAVRecord(spec=spec, driver=drv)
        self.tasks: dict[str, Task] = {t.id: t for t in scenario.tasks}
        self.open: set[str] = set(self.tasks)
        self.completed: dict[str, str] = {}  # task -> uav
        self.unreachable: set[str] = set()
        self.knowledge = Knowledge(scenario.popups, scenario.sim)
        self.events: list[TraceEvent] = []
        self._heap: list[_Entry] = []
        self._seq = itertools.count()
        self._negotiation_at: float | None = None
        self._pending_triggers: list[str] = []
        self.negotiations = 0
        self.neg_ms: list[float] = []
        self.plan_ms: list[float] = []
        self.plan_timeouts = 0
        self._pending_task_events = sum(1 for e in scenario.events if isinstance(e, TaskAddedEvent))
        self.t_end = 0.0
        self.makespan = 0.0
        self.finished = False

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

    def _request_negotiation(self, t_s: float, trigger: str) -> None:
        self._pending_triggers.append(trigger)
        if self._negotiation_at is None:
            self._negotiation_at = t_s
            self._push(t_s, _P_NEGOTIATE, "negotiate")

    # -- run --------------------------------------------------------------------------------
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
        self._emit(0.0, ev.MISSION_STARTED, uavs=list(ids), tasks=sorted(self.tasks))
        self._check_start(0.0)
        self._request_negotiation(0.0, "mission_start")
        self._push(0.0, _P_TICK, "tick", 0)
        # every heap entry but the tick: kind -> handler(t, payload)
        handlers: dict[str, Callable[[float, Any], None]] = {
            "negotiate": lambda t, _: self._negotiate(t),
            "uav_lost": lambda t, uid: self._on_uav_lost(t, str(uid)),
            "task_added": self._on_task_added,
            "popup": lambda t, pid: self._on_popup(t, str(pid)),
            "replan": lambda t, job: self._on_replan(t, *job),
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
                    self._tick(t, dt)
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
        )

    def _mission_done(self) -> bool:
        return not self.open and self._pending_task_events == 0

    def _finish(self, t: float) -> None:
        """The mission is over (paper §3, event iii): nothing is left open. The assignment
        layer hears it as its last event, every UAV still flying is sent to loiter (a
        multirotor hovers) where it is, and the trace says whether every task was done."""
        self.finished = True
        self.t_end = t
        orders: dict[str, str] = {}
        for u in self._alive():
            u.task, u.route, u.follower = None, (), None
            self._start_loiter(u)
            orders[u.id] = "hover" if u.spec.kind is VehicleKind.MULTIROTOR else "loiter"
        done = self._all_done()
        self._emit(
            t,
            ev.MISSION_FINISHED,
            outcome="completed" if done else "incomplete",
            tasks_completed=len(self.completed),
            tasks_unreachable=sorted(self.unreachable),
            orders=orders,
        )
        if done:
            self._emit(t, ev.MISSION_COMPLETED, makespan_s=round(self.makespan, 6))

    def _all_done(self) -> bool:
        """Every task of the mission (added ones too) was completed."""
        return self.finished and len(self.completed) == len(self.tasks)

    def _record(self, states: np.ndarray, alive: np.ndarray, k: int) -> None:
        for j, u in enumerate(self.uavs.values()):
            if u.alive:
                s = u.driver.state()
                states[k, j] = (s.position[0], s.position[1], s.heading_rad, s.speed_mps)
                alive[k, j] = True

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
                self._mark_unreachable(t, tid, None, "no UAV left")
            return
        self._request_negotiation(t, "uav_lost")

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
        self._start_loiter(u)
        self._request_negotiation(t, "uav_rejoined")

    def _on_task_added(self, t: float, task: Task) -> None:
        self._pending_task_events -= 1
        self.tasks[task.id] = task
        self.open.add(task.id)
        self._emit(
            t, ev.TASK_ADDED, task=task.id, position=list(task.position), task_type=task.type
        )
        self._request_negotiation(t, "task_added")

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
                self._replan_if_blocked(t, self.uavs[d.uav], tr)
            return
        p = tr.popup
        if p.moving:
            return  # moving threats are the avoidance layer's (paper §6)
        self.planner.add_obstacle(p.id, p.shape_at(t))
        tr.in_planner = True
        tr.grown = inflate_one(p.shape_at(t), self.scenario.margin_m)
        for u in self._alive():
            if self._knows(u, tr):
                self._replan_if_blocked(t, u, tr)
        # Task positions swallowed by the new obstacle can no longer be reached.
        for tid in sorted(self.open):
            if not self.planner.obstacle_map.index.is_free(self.tasks[tid].position):
                self._mark_unreachable(t, tid, None, f"inside pop-up {p.id}")

    def _knows(self, u: UAVRecord, tr: PopUpTrack) -> bool:
        return self.knowledge.knows(u.id, tr)

    def _replan_if_blocked(self, t: float, u: UAVRecord, tr: PopUpTrack) -> None:
        if u.task is None or u.follower is None or tr.grown is None:
            return
        f = u.follower
        rest = [u.driver.state().position, *f.path[f.index :]]
        line = LineString(rest) if len(rest) > 1 else Point(rest[0])
        if line.intersects(tr.grown):
            self._plan(t, u, reason="popup")

    # -- assignment -------------------------------------------------------------------------
    def _alive(self) -> list[UAVRecord]:
        return [u for u in self.uavs.values() if u.alive]

    def _anchor(self, p: tuple[float, float]) -> tuple[float, float]:
        """A free point to plan from: ``p`` itself, or the nearest boundary point of the
        inflated obstacle it strayed into (a fixed-wing cutting a corner flies inside the
        margin, never inside the obstacle)."""
        index = self.planner.obstacle_map.index
        i = index.containing(p)
        if i is None:
            return p
        poly = index.polygons[i]
        q = nearest_points(poly.boundary, Point(p))[0]
        return (float(q.x), float(q.y))

    def _negotiate(self, t: float) -> None:
        self._negotiation_at = None
        triggers = self._pending_triggers
        self._pending_triggers = []
        alive = self._alive()
        if not alive or not self.open:
            for u in alive:
                self._set_task(t, u, None, 0)
            return
        self.negotiations += 1
        k = self.negotiations
        agents = tuple(
            Agent(
                id=u.id,
                position=self._anchor(u.driver.state().position),
                capabilities=u.spec.capabilities,
                current_task=u.task,
                speed_mps=u.spec.speed_mps,
                excluded_tasks=frozenset(u.excluded),
            )
            for u in alive
        )
        tasks = tuple(self.tasks[tid] for tid in sorted(self.open))
        problem = AssignmentProblem(
            agents=agents,
            tasks=tasks,
            config=self.scenario.assignment,
            t_s=t,
            trigger=triggers[0],
            previous_routes={
                u.id: tuple(x for x in u.route if x in self.open) for u in alive if u.route
            },
        )
        t0 = time.perf_counter()
        result = self.assigner.assign(problem, self.costs)
        ms = (time.perf_counter() - t0) * 1e3
        self.neg_ms.append(ms)
        self._emit(
            t,
            ev.NEGOTIATION_HELD,
            k=k,
            trigger=triggers[0],
            triggers=triggers,
            rounds=result.rounds,
            messages=result.messages,
            compute_ms=round(ms, 4),
            assignment={a.id: result.tasks.get(a.id) for a in agents},
            routes={uid: list(r) for uid, r in sorted(result.routes.items())},
            **({} if result.comms is None else {"comms": dict(result.comms)}),
        )
        if result.comms is not None and not result.comms.get("complete", True):
            # lost messages left a UAV unreached (it loiters or keeps its task): ask again
            self._request_negotiation(t + COMMS_RETRY_S, "comms_retry")
        # Tasks no UAV can do at all (capability or no path from anywhere) are reported.
        self._report_infeasible(t, agents, tasks)
        for u in alive:
            tid = result.tasks.get(u.id)
            if tid is not None and tid not in self.open:
                tid = None
            u.route = tuple(result.routes.get(u.id, (tid,) if tid else ()))
            self._set_task(t, u, tid, k, cost=result.costs.get(u.id))

    def _report_infeasible(self, t: float, agents: Sequence[Agent], tasks: Sequence[Task]) -> None:
        if not tasks:
            return
        d = self.costs.costs([a.position for a in agents], [tk.position for tk in tasks])
        for j, tk in enumerate(tasks):
            ok = False
            for i, a in enumerate(agents):
                if tk.id in a.excluded_tasks:
                    continue
                if tk.type is not None and tk.type not in a.capabilities:
                    continue
                if math.isfinite(float(d[i, j])):
                    ok = True
                    break
            if not ok:
                self._mark_unreachable(t, tk.id, None, "no UAV can reach it")

    def _mark_unreachable(self, t: float, tid: str, uid: str | None, reason: str) -> None:
        if tid not in self.open:
            return
        self.open.discard(tid)
        self.unreachable.add(tid)
        self._emit(t, ev.TASK_UNREACHABLE, task=tid, uav=uid, reason=reason)
        for u in self._alive():
            if u.task == tid:
                self._set_task(t, u, None, self.negotiations)

    def _set_task(
        self, t: float, u: UAVRecord, tid: str | None, k: int, cost: float | None = None
    ) -> None:
        changed = tid != u.task
        u.task = tid
        if tid is None:
            if changed or u.loiter_center is None:
                u.follower = None
                self._start_loiter(u)
            return
        u.loiter_center = None
        if changed:
            self._emit(
                t,
                ev.TASK_ASSIGNED,
                uav=u.id,
                task=tid,
                negotiation=k,
                cost_m=None if cost is None or not math.isfinite(cost) else round(cost, 6),
            )
            u.best_remaining, u.best_t = math.inf, t
            self._plan(t, u, reason="assignment")
        elif u.follower is None:
            self._plan(t, u, reason="assignment")

    def _start_loiter(self, u: UAVRecord) -> None:
        s = u.driver.state()
        if u.spec.kind is VehicleKind.MULTIROTOR:
            u.loiter_center = s.position
            return
        from uavfleet.vehicles.kinematics import loiter_radius

        r = max(loiter_radius(u.spec), 1e-6)
        # Circle to the left of the current heading: the turn starts at once, no overshoot.
        h = s.heading_rad
        u.loiter_center = (s.position[0] - r * math.sin(h), s.position[1] + r * math.cos(h))

    # -- planning ---------------------------------------------------------------------------
    def _plan(self, t: float, u: UAVRecord, reason: str) -> None:
        assert u.task is not None
        task = self.tasks[u.task]
        pos = u.driver.state().position
        start = self._anchor(pos)
        t0 = time.perf_counter()
        res = self.planner.plan(start, task.position, budget_s=self.scenario.planning.budget_s)
        ms = (time.perf_counter() - t0) * 1e3
        self.plan_ms.append(ms)
        path = tuple(res.path)
        if res.ok and start != pos:
            path = (pos, *path)
        self._emit(
            t,
            ev.PATH_PLANNED,
            uav=u.id,
            task=u.task,
            status=str(res.status),
            path=[[round(x, 6), round(y, 6)] for x, y in path],
            length_m=round(res.length, 6) if math.isfinite(res.length) else None,
            compute_ms=round(ms, 4),
            reason=reason,
        )
        if res.status is PlanStatus.TIMEOUT:
            # Out of budget is not proof that no path exists: keep the task, loiter, retry.
            self.plan_timeouts += 1
            u.follower = None
            self._start_loiter(u)
            self._push(t + PLAN_RETRY_S, _P_REPLAN, "replan", (u.id, u.task))
            return
        if not res.ok:
            self._unreachable_for(t, u, u.task, f"planner: {res.status}")
            return
        accept = max(self.cfg.task_radius_m, 0.5 * u.spec.min_turn_radius_m, 1e-3)
        u.follower = PathFollower.start(path, acceptance_m=accept)

    def _on_replan(self, t: float, uid: str, tid: str) -> None:
        """Retry a plan that timed out, if the UAV still holds that task without a path."""
        u = self.uavs[uid]
        if u.alive and u.task == tid and u.follower is None and tid in self.open:
            u.loiter_center = None
            self._plan(t, u, reason="retry")

    def _unreachable_for(self, t: float, u: UAVRecord, tid: str, reason: str) -> None:
        """``u`` cannot do ``tid``: exclude the pair and renegotiate (paper §6)."""
        u.excluded.add(tid)
        self._emit(t, ev.TASK_UNREACHABLE, task=tid, uav=u.id, reason=reason)
        u.task, u.follower, u.route = None, None, ()
        self._start_loiter(u)
        self._request_negotiation(t, "task_unreachable")

    # -- the tick ---------------------------------------------------------------------------
    def _tick(self, t: float, dt: float) -> None:
        alive = self._alive()
        if not alive:
            return
        states = {u.id: u.driver.state() for u in alive}
        self._sense(t, alive, states)
        views = self.knowledge.views(t)
        new_states: dict[str, UAVState] = {}
        # every UAV as the others see it, built once per tick
        seen = [
            Neighbour(
                id=o.id,
                position=(st := states[o.id]).position,
                velocity=(
                    st.speed_mps * math.cos(st.heading_rad),
                    st.speed_mps * math.sin(st.heading_rad),
                ),
            )
            for o in alive
        ]
        for i, u in enumerate(alive):
            s = states[u.id]
            target = self._target(u, s)
            neighbours = (*seen[:i], *seen[i + 1 :])
            near = self._near(s, [v for tr, v in views if self._knows(u, tr)])
            if (u.task is None or u.follower is None) and u.loiter_center is not None:
                cmd = self._loiter(u, s, near, neighbours, dt)
            else:
                cmd = self.avoider.command(self._situation(u, s, target, near, neighbours, dt))
            new_states[u.id] = u.driver.apply(cmd, target, t, dt)
        t1 = t + dt
        for u in alive:
            a, b = states[u.id].position, new_states[u.id].position
            if u.task is None or u.follower is None:  # holding: no task, or waiting for a plan
                u.loiter_distance_m += dist(a, b)
            else:
                u.distance_m += dist(a, b)
            self._check_safety(t1, u, a, b)
        self._check_separation(t1, alive, new_states)
        self._check_tasks(t1, alive, states, new_states)
        self._check_progress(t1, alive, new_states)

    def _loiter(
        self,
        u: UAVRecord,
        s: UAVState,
        near: tuple[ObstacleView, ...],
        neighbours: tuple[Neighbour, ...],
        dt: float,
    ) -> Command:
        from uavfleet.vehicles.kinematics import loiter_command

        assert u.loiter_center is not None
        close = [
            n
            for n in neighbours
            if dist(n.position, s.position) < self.scenario.avoidance.influence_m
        ]
        if not near and not close:
            return loiter_command(u.spec, s, u.loiter_center)
        return self.avoider.command(self._situation(u, s, u.loiter_center, near, neighbours, dt))

    def _situation(
        self,
        u: UAVRecord,
        s: UAVState,
        waypoint: XY | None,
        near: tuple[ObstacleView, ...],
        neighbours: tuple[Neighbour, ...],
        dt: float,
    ) -> Situation:
        """What the avoider sees this tick: the one place a :class:`Situation` is built."""
        return Situation(
            state=s,
            spec=u.spec,
            waypoint=waypoint,
            obstacles=near,
            neighbours=neighbours,
            dt_s=dt,
            margin_m=self.scenario.margin_m,
            separation_m=self.cfg.separation_m,
            config=self.scenario.avoidance,
        )

    def _target(self, u: UAVRecord, s: UAVState) -> tuple[float, float] | None:
        """The path vertex to steer for (the follower skips vertices reached or passed)."""
        if u.follower is None or u.task is None:
            return u.loiter_center
        u.follower = u.follower.update(s.position)
        return u.follower.target

    def _sense(self, t: float, alive: Sequence[UAVRecord], states: Mapping[str, UAVState]) -> None:
        for d in self.knowledge.sense(t, {u.id: states[u.id].position for u in alive}):
            self._on_detection(d)

    def _near(self, s: UAVState, dynamic: Sequence[ObstacleView]) -> tuple[ObstacleView, ...]:
        """Obstacles the avoider should see: within what the vehicle can cover over the
        horizon plus the influence distance and the margin (the avoider filters finer)."""
        av = self.scenario.avoidance
        reach = s.speed_mps * max(av.horizon_s, 2.0) + av.influence_m + self.scenario.margin_m
        p = Point(s.position)
        static: list[ObstacleView] = []
        if self._static_views:
            idx = self._static_tree.query(p, predicate="dwithin", distance=reach)
            static = [self._static_views[int(i)] for i in sorted(idx)]
        return tuple(static) + tuple(v for v in dynamic if v.polygon.distance(p) <= reach)

    # -- measurements -----------------------------------------------------------------------
    def _check_start(self, t: float) -> None:
        """The measurements of a tick, on the states at mission start (a UAV starting too
        close to another or to an obstacle counts like one flying there)."""
        alive = self._alive()
        states = {u.id: u.driver.state() for u in alive}
        for u in alive:
            p = states[u.id].position
            self._check_safety(t, u, p, p)
        self._check_separation(t, alive, states)

    def _check_safety(self, t: float, u: UAVRecord, a: XY, b: XY) -> None:
        self.events += self.safety.flown(t, u.id, a, b, self.knowledge.shapes(t))

    def _check_separation(
        self, t: float, alive: Sequence[UAVRecord], states: Mapping[str, UAVState]
    ) -> None:
        self.events += self.safety.separation(t, {u.id: states[u.id].position for u in alive})

    def _check_tasks(
        self,
        t: float,
        alive: Sequence[UAVRecord],
        before: Mapping[str, UAVState],
        after: Mapping[str, UAVState],
    ) -> None:
        """A task is done when the UAV commanded to it passes within ``task_radius_m`` of it
        during the tick (paper §8: "if the UAV passes the commanded location within a
        prescribed bound"); the swept segment is tested, so a fast UAV cannot skip over it
        between samples. Flying over a task commanded to nobody, or to another UAV, does not
        count: the assignment, the exported plans and Table 2 stay consistent."""
        r = self.cfg.task_radius_m
        done_any = False
        for u in alive:
            tid = u.task
            if tid is None or tid not in self.open:
                continue
            seg = LineString([before[u.id].position, after[u.id].position])
            if seg.distance(Point(self.tasks[tid].position)) > r:
                continue
            self.open.discard(tid)
            self.completed[tid] = u.id
            u.completed.append(tid)
            self.makespan = t
            self._emit(t, ev.TASK_COMPLETED, uav=u.id, task=tid)
            done_any = True
            u.task, u.follower, u.route = None, None, ()
            self._start_loiter(u)
        if done_any:
            self._request_negotiation(t, "task_completed")

    def _check_progress(
        self, t: float, alive: Sequence[UAVRecord], states: Mapping[str, UAVState]
    ) -> None:
        """No progress toward the task for ``stall_timeout_s``: the UAV reports it unreachable."""
        for u in alive:
            if u.task is None or u.follower is None:
                continue
            f = u.follower
            pos = states[u.id].position
            rest = dist(pos, f.target) + path_length(f.path[f.index :])
            if rest < u.best_remaining - 0.5:
                u.best_remaining, u.best_t = rest, t
            elif t - u.best_t > self.cfg.stall_timeout_s:
                self._unreachable_for(t, u, u.task, "no progress")

    # -- summary ----------------------------------------------------------------------------
    def _summary(self, wall_s: float) -> MissionSummary:
        return MissionSummary.rounded(
            scenario=self.scenario.name,
            seed=self.seed,
            tasks_total=len(self.tasks),
            tasks_completed=len(self.completed),
            tasks_unreachable=tuple(sorted(self.unreachable)),
            tasks_open=tuple(sorted(self.open)),
            mission_completed=self._all_done(),
            makespan_s=self.makespan,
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
            negotiations=self.negotiations,
            negotiation_ms=TimingStats.of(self.neg_ms),
            planning_ms=TimingStats.of(self.plan_ms),
            planning_timeouts=self.plan_timeouts,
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
