"""The tasking of a run: who does which task, and the path to it.

It owns the task state of the mission (every task, the open ones, who completed which,
the unreachable ones), the negotiation requests waiting for their turn, and the counters
and compute times of assignments and plans. On an event it runs the assignment layer,
sets the UAVs' tasks and plans their paths (paper Fig. 4); after each tick it decides
which tasks were completed and which UAVs stalled.

It is given the run's shared values: the vehicle records and the event log, both owned by
the simulator (it appends the events it decided to the log and changes the records'
task, route, follower and loiter fields), and a :data:`ScheduleFn` through which it asks
the loop for later work (a negotiation, a plan retry). It never imports or calls the
simulator, so the loop, its heap and its priorities stay in :mod:`~uavfleet.sim.engine`.

Why one module (about 500 lines): assignment and planning share the task state they
change within one event (an award sets a task, its plan may find it unreachable, which
frees it for the next assignment), in the order the golden runs pin; the flyable
planning of fixed-wings lives in :mod:`~uavfleet.sim.flyable` and is only called here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import nearest_points

from uavfleet.assignment.base import Agent, Assigner, AssignmentProblem, CostOracle
from uavfleet.planning.base import Planner, PlanStatus
from uavfleet.sim import events as ev
from uavfleet.sim._arrays import xy_array
from uavfleet.sim.flyable import ArcFollower, FlyablePlans
from uavfleet.sim.reach import Reachability
from uavfleet.sim.state import UAVRecord, alive_records, dist, path_length
from uavfleet.sim.trace import TraceEvent
from uavfleet.vehicles.guidance import PathFollower
from uavfleet.world import Scenario, Task, UAVState, VehicleKind

_SCREEN_BY_LOOP = 8
"""Up to this many UAVs, task completion's distance bound is a loop; above, numpy."""
_FAR_TOL_M = 1e-6
"""A swept segment is left out of the task-completion measurement only when its end is
this much (m) beyond what its length and the task radius allow (far above rounding)."""

PLAN_RETRY_S = 1.0
"""A plan that ran out of its budget is retried this much mission time later (s): a
timeout says nothing about whether a path exists, so the task stays the UAV's."""
COMMS_RETRY_S = 1.0
"""Delay (s) before negotiating again when lost messages left a UAV unreached."""

FLYABLE_RETRIES = 12
"""A fixed-wing without a flyable plan from its pose holds on a verified circle and tries
again this many times, spread over one turn of the circle (every 30 degrees of heading),
before it falls back to a polyline; without a clear holding circle it flies the fallback
polyline and tries again every ``R / v`` seconds (one turn radius further on), as many
times."""

XY = tuple[float, float]
Point2 = tuple[float, float]

ScheduleFn = Callable[[float, str, Any], None]
"""Asks the loop to run work of ``kind`` with ``payload`` at mission time ``t_s``:
``("negotiate", None)`` or ``("replan", (uav, task))``; the loop orders it among its
other entries and hands it back to :meth:`Tasking.negotiate` or :meth:`Tasking.replan`."""


def start_loiter(u: UAVRecord, plans: FlyablePlans | None = None) -> None:
    """Hold ``u`` where it is: a multirotor hovers on the spot, a fixed-wing circles (on a
    verified holding circle when it has flyable ``plans``, see
    :meth:`~uavfleet.sim.flyable.FlyablePlans.hold`)."""
    s = u.nav_state()
    u.hold = None
    if u.spec.kind is VehicleKind.MULTIROTOR:
        u.loiter_center = s.position
        return
    if plans is not None and plans.applies(u.spec, u.driver):
        circle = plans.hold(u.spec, s.position, s.heading_rad)
        if circle is not None:
            u.hold = ArcFollower.start(circle, u.spec)
            u.loiter_center = circle.segments[-1].center  # type: ignore[union-attr]
            return
    from uavfleet.vehicles.kinematics import loiter_radius

    r = max(loiter_radius(u.spec), 1e-6)
    # Circle to the left of the current heading: the turn starts at once, no overshoot.
    h = s.heading_rad
    u.loiter_center = (s.position[0] - r * math.sin(h), s.position[1] + r * math.cos(h))


def beyond_reach(
    a: Sequence[Point2], b: Sequence[Point2], goals: Sequence[Point2], r: float
) -> list[bool]:
    """Per swept segment ``a[i]``-``b[i]`` (m), whether its end is farther from
    ``goals[i]`` than its length plus ``r`` (m) plus ``_FAR_TOL_M``: then the whole segment
    stays farther than ``r`` from it. Up to a few segments by ``math.hypot``; above, by
    numpy's (within an ulp of it, far below the tolerance: a segment it calls far stays
    farther than ``r``, which is all the task-completion test reads)."""
    if len(a) <= _SCREEN_BY_LOOP:
        return [
            dist(q, g) - dist(p, q) > r + _FAR_TOL_M for p, q, g in zip(a, b, goals, strict=True)
        ]
    pa, pb, pg = xy_array(a), xy_array(b), xy_array(goals)
    ends = np.hypot(pb[:, 0] - pg[:, 0], pb[:, 1] - pg[:, 1])
    lengths = np.hypot(pb[:, 0] - pa[:, 0], pb[:, 1] - pa[:, 1])
    far: list[bool] = (ends - lengths > r + _FAR_TOL_M).tolist()
    return far


class Tasking:
    """Task state, assignment and planning of one run (see the module doc).

    ``uavs``: the run's vehicle records in visiting order, ``events``: the run's event log
    (both shared with the simulator); ``schedule``: how later work reaches the loop."""

    def __init__(
        self,
        scenario: Scenario,
        uavs: Mapping[str, UAVRecord],
        events: list[TraceEvent],
        *,
        planner: Planner,
        assigner: Assigner,
        costs: CostOracle,
        schedule: ScheduleFn,
    ) -> None:
        self.scenario = scenario
        self.cfg = scenario.sim
        self.uavs = uavs
        self.events = events
        self.planner = planner
        self.flyable = FlyablePlans.of(scenario)
        self.assigner = assigner
        self.costs = costs
        self._schedule = schedule
        self.tasks: dict[str, Task] = {t.id: t for t in scenario.tasks}
        self.open: set[str] = set(self.tasks)
        self.completed: dict[str, str] = {}  # task -> uav
        self.unreachable: set[str] = set()
        self._negotiation_at: float | None = None
        self._pending_triggers: list[str] = []
        self.assignments = 0
        self.neg_ms: list[float] = []
        self.plan_ms: list[float] = []
        self.plan_timeouts = 0
        self.makespan = 0.0  # mission time (s) of the last task completed
        self._flyable_tries: dict[tuple[str, str], int] = {}  # (uav, task) -> holds so far
        self._reach = Reachability(costs, planner)
        # the cost oracle builds what the task costs need before the clock starts (the
        # planner's graph and task trees), not in the first assignment event
        prepare = getattr(costs, "prepare", None)
        if prepare is not None:
            prepare([t.position for t in scenario.tasks], len(uavs))
        # and the flyable planners of the fixed-wings, every width (a first plan would
        # otherwise build them inside the first assignment event: hundreds of ms at 80
        # obstacles, longer than a tick)
        self.flyable.prepare(
            u.spec for u in uavs.values() if self.flyable.applies(u.spec, u.driver)
        )

    def _emit(self, t_s: float, type_: str, **data: Any) -> None:
        self.events.append(TraceEvent(t_s, type_, data))

    def _alive(self) -> list[UAVRecord]:
        return alive_records(self.uavs)

    # -- tasks ------------------------------------------------------------------------------
    def add_task(self, task: Task) -> None:
        """A task joins the mission, open (the caller records the event and asks for a
        negotiation)."""
        self.tasks[task.id] = task
        self.open.add(task.id)

    def request_negotiation(self, t_s: float, trigger: str) -> None:
        """Ask for a negotiation at ``t_s``; requests before it runs join it (their
        triggers are recorded in order)."""
        self._pending_triggers.append(trigger)
        if self._negotiation_at is None:
            self._negotiation_at = t_s
            self._schedule(t_s, "negotiate", None)

    def add_obstacle(self, oid: str, polygon: Polygon) -> None:
        """A static pop-up joins the planners' maps (the polyline planner's and the
        flyable ones'), and the cost oracle catches up with it (``costs.refresh``)."""
        self.planner.add_obstacle(oid, polygon)
        self.flyable.add_obstacle(oid, polygon)
        # the cost oracle's planner repairs its kept trees now, in this step, not inside
        # the next assignment event's query (the answers are the same)
        refresh = getattr(self.costs, "refresh", None)
        if refresh is not None:
            refresh()

    def anchor(self, p: XY) -> XY:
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

    def anchors(self, points: Sequence[XY]) -> list[XY]:
        """:meth:`anchor` of each of ``points``: one spatial query for them all, the
        nearest boundary point only for those inside an obstacle."""
        free = self.planner.obstacle_map.index.are_free(points).tolist() if points else []
        return [p if ok else self.anchor(p) for p, ok in zip(points, free, strict=True)]

    def negotiate(self, t: float) -> None:
        """Run the assignment layer on the open tasks and the live UAVs (its triggers are
        the requests since the last one) and give every UAV its task."""
        self._negotiation_at = None
        triggers = self._pending_triggers
        self._pending_triggers = []
        alive = self._alive()
        if not alive or not self.open:
            for u in alive:
                self.set_task(t, u, None, 0)
            return
        self.assignments += 1
        k = self.assignments
        states = [u.nav_state() for u in alive]
        points = self.anchors([s.position for s in states])
        agents = tuple(
            Agent(
                id=u.id,
                position=p,
                capabilities=u.spec.capabilities,
                current_task=u.task,
                speed_mps=u.spec.speed_mps,
                excluded_tasks=frozenset(u.excluded),
            )
            for u, p in zip(alive, points, strict=True)
        )
        observe = getattr(self.costs, "observe_poses", None)
        if observe is not None:  # fixed-wings' legs from their pose (sim/flyable_costs.py)
            observe(
                {
                    a.position: (u.spec, s.heading_rad)
                    for a, u, s in zip(agents, alive, states, strict=True)
                    if self.flyable.applies(u.spec, u.driver)
                }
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
            ev.ASSIGNMENT_HELD,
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
            self.request_negotiation(t + COMMS_RETRY_S, "comms_retry")
        # Tasks no UAV can do at all (capability or no path from anywhere) are reported.
        self._report_infeasible(t, agents, tasks)
        for u in alive:
            tid = result.tasks.get(u.id)
            if tid is not None and tid not in self.open:
                tid = None
            u.route = tuple(result.routes.get(u.id, (tid,) if tid else ()))
            self.set_task(t, u, tid, k, cost=result.costs.get(u.id))

    def _report_infeasible(self, t: float, agents: Sequence[Agent], tasks: Sequence[Task]) -> None:
        if not tasks:
            return
        for j in np.flatnonzero(~self._reachable(agents, tasks)).tolist():
            self.mark_unreachable(t, tasks[j].id, None, "no UAV can reach it")

    def _reachable(self, agents: Sequence[Agent], tasks: Sequence[Task]) -> npt.NDArray[np.bool_]:
        """Per task: whether some UAV that may do it (capable, not excluded) has a finite
        travel cost to it (:class:`~uavfleet.sim.reach.Reachability`: what is still known
        from earlier events is not asked again)."""
        return self._reach(agents, tasks)

    def mark_unreachable(self, t: float, tid: str, uid: str | None, reason: str) -> None:
        """Task ``tid`` (if still open) can be done by nobody: it closes as unreachable and
        a UAV holding it is released."""
        if tid not in self.open:
            return
        self.open.discard(tid)
        self.unreachable.add(tid)
        self._emit(t, ev.TASK_UNREACHABLE, task=tid, uav=uid, reason=reason)
        for u in self._alive():
            if u.task == tid:
                self.set_task(t, u, None, self.assignments)

    def mark_swallowed(self, t: float, popup_id: str) -> None:
        """Open tasks whose position the planner's map no longer leaves free (a static
        pop-up ``popup_id`` just joined it) can no longer be reached."""
        for tid in sorted(self.open):
            if not self.planner.obstacle_map.index.is_free(self.tasks[tid].position):
                self.mark_unreachable(t, tid, None, f"inside pop-up {popup_id}")

    def set_task(
        self, t: float, u: UAVRecord, tid: str | None, k: int, cost: float | None = None
    ) -> None:
        """Give ``u`` task ``tid`` (None: none, it holds) from negotiation ``k``; a changed
        task is recorded and planned."""
        changed = tid != u.task
        u.task = tid
        if tid is None:
            if changed or u.loiter_center is None:
                u.follower = None
                start_loiter(u, self.flyable)
            return
        u.loiter_center = None
        if changed:
            self._emit(
                t,
                ev.TASK_ASSIGNED,
                uav=u.id,
                task=tid,
                assignment=k,
                cost_m=None if cost is None or not math.isfinite(cost) else round(cost, 6),
            )
            u.best_remaining, u.best_t = math.inf, t
            self.plan(t, u, reason="assignment")
        elif u.follower is None:
            self.plan(t, u, reason="assignment")

    # -- planning ---------------------------------------------------------------------------
    def plan(self, t: float, u: UAVRecord, reason: str) -> None:
        """Plan ``u``'s path to its task with the obstacles known so far; a timeout holds
        it and retries :data:`PLAN_RETRY_S` later, no path reports the task unreachable.
        A fixed-wing with flyable plans gets one from its pose (:meth:`plan_flyable`);
        where none exists from there it gets a polyline like everybody else, and the event
        says why (``flyable``: the flyable planner's status)."""
        assert u.task is not None
        task = self.tasks[u.task]
        extra: dict[str, Any] = {}
        if self.flyable.applies(u.spec, u.driver):
            why = self.plan_flyable(t, u, reason)
            if not why or self._hold_and_retry(t, u, why, reason):
                return
            extra["flyable"] = why
        pos = u.nav_state().position
        start = self.anchor(pos)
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
            **extra,
        )
        if res.status is PlanStatus.TIMEOUT:
            # Out of budget is not proof that no path exists: keep the task, loiter, retry.
            self.plan_timeouts += 1
            u.follower = None
            start_loiter(u, self.flyable)
            self._schedule(t + PLAN_RETRY_S, "replan", (u.id, u.task))
            return
        if not res.ok:
            self.unreachable_for(t, u, u.task, f"planner: {res.status}")
            return
        accept = max(self.cfg.task_radius_m, 0.5 * u.spec.min_turn_radius_m, 1e-3)
        u.follower = PathFollower.start(path, acceptance_m=accept)
        if "flyable" in extra:  # a fixed-wing on a fallback polyline: try again further on
            key = (u.id, u.task)
            n = self._flyable_tries.get(key, 0)
            if n < FLYABLE_RETRIES:
                self._flyable_tries[key] = n + 1
                wait = u.spec.min_turn_radius_m / u.spec.speed_mps
                self._schedule(t + wait, "replan", (u.id, u.task))

    def _hold_and_retry(self, t: float, u: UAVRecord, why: str, reason: str) -> bool:
        """No flyable plan from ``u``'s pose (status ``why``): hold on a verified circle
        and try again from a heading 30 degrees further round it, up to a full turn
        (:data:`FLYABLE_RETRIES` tries, recorded as a ``PathPlanned`` without a path); False
        when that is over or no holding circle is clear (the caller falls back to a
        polyline)."""
        assert u.task is not None
        key = (u.id, u.task)
        n = self._flyable_tries.get(key, 0)
        if n >= FLYABLE_RETRIES:
            return False
        pos = u.nav_state().position
        if u.hold is not None and u.hold.off_track_m(pos) <= 1.0:  # on its circle: keep it
            u.loiter_center = u.hold.path.segments[0].center  # type: ignore[union-attr]
        else:
            start_loiter(u, self.flyable)
        if u.hold is None:
            return False
        self._flyable_tries[key] = n + 1
        u.follower = None
        wait = u.hold.path.length / u.spec.speed_mps / FLYABLE_RETRIES
        self._emit(
            t,
            ev.PATH_PLANNED,
            uav=u.id,
            task=u.task,
            status=why,
            path=[],
            length_m=None,
            compute_ms=round(self.plan_ms[-1], 4),
            reason=reason,
            planner="flyable",
            retry_s=round(wait, 6),
        )
        self._schedule(t + wait, "replan", (u.id, u.task))
        return True

    def plan_flyable(self, t: float, u: UAVRecord, reason: str) -> str:
        """A flyable plan for the fixed-wing ``u`` from its position and heading (see
        :mod:`uavfleet.sim.flyable`), recorded and given to ``u`` to fly: returns ``""``;
        when none exists from there, records nothing and returns the planner's status."""
        assert u.task is not None
        s = u.nav_state()
        t0 = time.perf_counter()
        res = self.flyable.plan(u.spec, s.position, s.heading_rad, self.tasks[u.task].position)
        ms = (time.perf_counter() - t0) * 1e3
        self.plan_ms.append(ms)
        if not res.ok or res.path is None:
            return str(res.status)
        f = ArcFollower.start(res.path, u.spec)
        lower = round(res.lower_bound, 6) if math.isfinite(res.lower_bound) else None
        self._emit(
            t,
            ev.PATH_PLANNED,
            uav=u.id,
            task=u.task,
            status=str(res.status),
            path=[[round(x, 6), round(y, 6)] for x, y in f.polyline()],
            length_m=round(res.length, 6),
            compute_ms=round(ms, 4),
            reason=reason,
            planner="flyable",
            lower_bound_m=lower,
        )
        u.follower = f
        return ""

    def replan(self, t: float, uid: str, tid: str) -> None:
        """Retry a plan that timed out, if the UAV still holds that task without a path
        (or a fixed-wing's flyable plan, if it still flies a fallback polyline)."""
        u = self.uavs[uid]
        waiting = u.follower is None or (
            isinstance(u.follower, PathFollower) and self.flyable.applies(u.spec, u.driver)
        )
        if u.alive and u.task == tid and waiting and tid in self.open:
            u.loiter_center = None
            self.plan(t, u, reason="retry")

    def replan_if_blocked(self, t: float, u: UAVRecord, grown: Polygon | None) -> None:
        """Replan ``u`` if the rest of its path crosses ``grown`` (an inflated pop-up)."""
        if u.task is None or u.follower is None or grown is None:
            return
        f = u.follower
        pos = u.nav_state().position
        rest = f.rest(pos) if isinstance(f, ArcFollower) else [pos, *f.path[f.index :]]
        line = LineString(rest) if len(rest) > 1 else Point(rest[0])
        if line.intersects(grown):
            self.plan(t, u, reason="popup")

    def unreachable_for(self, t: float, u: UAVRecord, tid: str, reason: str) -> None:
        """``u`` cannot do ``tid``: exclude the pair and renegotiate (paper §6)."""
        u.excluded.add(tid)
        self._emit(t, ev.TASK_UNREACHABLE, task=tid, uav=u.id, reason=reason)
        u.task, u.follower, u.route = None, None, ()
        start_loiter(u, self.flyable)
        self.request_negotiation(t, "task_unreachable")

    # -- after a tick -----------------------------------------------------------------------
    def check_tasks(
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
        # every swept segment's distance to its UAV's task in one vectorised call, but for
        # the segments whose end is farther from the task than the segment is long plus
        # the radius (they cannot pass within it: gap set above the radius)
        gap: dict[str, float] = {}
        holding = []
        todo = [u for u in alive if u.task is not None and u.task in self.open]
        far = beyond_reach(
            [before[u.id].position for u in todo],
            [after[u.id].position for u in todo],
            [self.tasks[str(u.task)].position for u in todo],
            r,
        )
        for u, f in zip(todo, far, strict=True):
            if f:
                gap[u.id] = math.inf
            else:
                holding.append(u)
        if holding:
            segs = shapely.linestrings(
                [[before[u.id].position, after[u.id].position] for u in holding]
            )
            goals = shapely.points([self.tasks[str(u.task)].position for u in holding])
            gap.update(
                zip([u.id for u in holding], shapely.distance(segs, goals).tolist(), strict=True)
            )
        for u in alive:
            tid = u.task
            if tid is None or tid not in self.open:
                continue
            if gap[u.id] > r:
                continue
            self.open.discard(tid)
            self.completed[tid] = u.id
            u.completed.append(tid)
            self.makespan = t
            self._emit(t, ev.TASK_COMPLETED, uav=u.id, task=tid)
            done_any = True
            u.task, u.follower, u.route = None, None, ()
            start_loiter(u, self.flyable)
        if done_any:
            self.request_negotiation(t, "task_completed")

    def check_progress(
        self, t: float, alive: Sequence[UAVRecord], states: Mapping[str, UAVState]
    ) -> None:
        """No progress toward the task for ``stall_timeout_s``: the UAV reports it unreachable."""
        for u in alive:
            if u.task is None or u.follower is None:
                continue
            f = u.follower
            pos = states[u.id].position
            if isinstance(f, ArcFollower):
                rest = f.remaining_m(pos)
            else:
                rest = dist(pos, f.target) + path_length(f.path[f.index :])
            if rest < u.best_remaining - 0.5:
                u.best_remaining, u.best_t = rest, t
            elif t - u.best_t > self.cfg.stall_timeout_s:
                self.unreachable_for(t, u, u.task, "no progress")
