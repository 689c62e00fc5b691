"""An event-driven, constant-speed mission evaluator over a :class:`CostOracle`.

Owns the lightweight mission model used by tests and benchmarks to compare assigners (the
full simulator with kinematics and avoidance lives elsewhere). Model:

- each UAV flies at its constant ``speed_mps`` along the oracle's path to its task (the
  oracle's ``path(a, b)`` if it has one, else the straight segment), covering the oracle
  distance; positions between events are interpolated along that path;
- an event happens at mission start, at every task completion (simultaneous completions
  are one event), when a scheduled task is added and when a scheduled UAV is lost; at each
  event the assigner runs with every alive UAV (busy ones included, at their current
  position, with ``current_task`` set) and every open task, including tasks other UAVs are
  flying to;
- a UAV whose task is unchanged keeps flying its current leg; a UAV given another task
  leaves from where it is; a UAV given none loiters in place.

The mission ends when no task is open, or when nobody is flying and nothing is scheduled
(the remaining tasks are infeasible for every UAV: reported in ``unassigned``). Times in
seconds from mission start, distances in metres.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from uavfleet.assignment.base import Agent, Assigner, AssignmentProblem, CostOracle
from uavfleet.errors import InputError
from uavfleet.world import AssignmentConfig, Point, ScheduledEvent, Task, TaskAddedEvent

_EPS = 1e-9


@dataclass(frozen=True)
class MissionEvent:
    """One assignment event: when, why, and what the assigner reported."""

    t_s: float
    trigger: str
    agents: int
    tasks: int
    compute_s: float
    rounds: int
    messages: int


@dataclass(frozen=True)
class MissionResult:
    """Outcome of :func:`run_mission`.

    ``completed[task] = (uav, t_s)``; ``distance_m[uav]`` the distance it flew;
    ``makespan_s`` the time of the last completion (0 if none).
    """

    makespan_s: float
    total_distance_m: float
    distance_m: Mapping[str, float]
    completed: Mapping[str, tuple[str, float]]
    unassigned: tuple[str, ...]
    events: tuple[MissionEvent, ...] = field(default=())

    @property
    def compute_s(self) -> tuple[float, ...]:
        return tuple(e.compute_s for e in self.events)

    @property
    def rounds(self) -> int:
        return sum(e.rounds for e in self.events)

    @property
    def messages(self) -> int:
        return sum(e.messages for e in self.events)


class _Leg:
    """A UAV's flight to one task: a polyline scaled to the oracle distance."""

    def __init__(self, task: str, points: Sequence[Point], distance: float) -> None:
        self.task = task
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
        self.points = pts
        self.cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.distance = float(distance)
        self.flown = 0.0

    @property
    def remaining(self) -> float:
        return max(0.0, self.distance - self.flown)

    def position(self) -> Point:
        total = float(self.cum[-1])
        if total <= 0.0 or self.distance <= 0.0:
            p = self.points[-1]
            return (float(p[0]), float(p[1]))
        s = min(1.0, self.flown / self.distance) * total
        k = int(np.searchsorted(self.cum, s, side="right")) - 1
        k = min(max(k, 0), len(self.points) - 2)
        seg = self.cum[k + 1] - self.cum[k]
        f = 0.0 if seg <= 0 else (s - self.cum[k]) / seg
        p = self.points[k] + f * (self.points[k + 1] - self.points[k])
        return (float(p[0]), float(p[1]))


def _path(oracle: CostOracle, a: Point, b: Point) -> tuple[Point, ...]:
    fn = getattr(oracle, "path", None)
    if fn is None:
        return (a, b)
    path: tuple[Point, ...] = tuple(fn(a, b))
    return path if len(path) >= 2 else (a, b)


def run_mission(
    agents: Sequence[Agent],
    tasks: Sequence[Task],
    assigner: Assigner,
    oracle: CostOracle,
    config: AssignmentConfig | None = None,
    events: Sequence[ScheduledEvent] = (),
    max_events: int | None = None,
) -> MissionResult:
    """Fly a whole mission with ``assigner`` deciding at every event (module docstring).

    ``agents``: the fleet at mission start (positions in m, ``speed_mps`` > 0);
    ``tasks``: the tasks known at start; ``events``: scheduled UAV losses / task additions.
    """
    cfg = config or AssignmentConfig()
    ids = [a.id for a in agents]
    if len(set(ids)) != len(ids):
        raise InputError("agents: duplicate UAV ids")
    for i, a in enumerate(agents):
        if not (a.speed_mps > 0 and math.isfinite(a.speed_mps)):
            raise InputError(f"agents[{i}].speed_mps: must be > 0, got {a.speed_mps}")
    tids = [t.id for t in tasks]
    if len(set(tids)) != len(tids):
        raise InputError("tasks: duplicate task ids")

    fleet: dict[str, Agent] = {a.id: a for a in sorted(agents, key=lambda a: a.id)}
    pos: dict[str, Point] = {a.id: a.position for a in fleet.values()}
    legs: dict[str, _Leg | None] = dict.fromkeys(fleet)
    flown: dict[str, float] = dict.fromkeys(fleet, 0.0)
    open_tasks: dict[str, Task] = {t.id: t for t in tasks}
    done: dict[str, tuple[str, float]] = {}
    scheduled = sorted(events, key=lambda e: e.at_s)
    log: list[MissionEvent] = []
    routes: dict[str, tuple[str, ...]] = {}
    limit = max_events if max_events is not None else 4 * (len(tasks) + len(events)) + 16
    t = 0.0
    trigger = "mission_start"

    while True:
        # one assignment event
        if open_tasks and fleet:
            alive = tuple(
                replace(
                    fleet[u],
                    position=pos[u],
                    current_task=(lg.task if (lg := legs[u]) is not None else None),
                )
                for u in fleet
            )
            problem = AssignmentProblem(
                agents=alive,
                tasks=tuple(open_tasks[k] for k in sorted(open_tasks)),
                config=cfg,
                t_s=t,
                trigger=trigger,
                previous_routes={
                    u: tuple(k for k in r if k in open_tasks)
                    for u, r in routes.items()
                    if u in fleet
                },
            )
            t0 = time.perf_counter()
            result = assigner.assign(problem, oracle)
            wall = time.perf_counter() - t0
            routes = {u: tuple(r) for u, r in result.routes.items()}
            log.append(
                MissionEvent(
                    t_s=t,
                    trigger=trigger,
                    agents=len(alive),
                    tasks=len(problem.tasks),
                    compute_s=wall,
                    rounds=result.rounds,
                    messages=result.messages,
                )
            )
            _apply(result.tasks, fleet, pos, legs, open_tasks, oracle)
        if not open_tasks or len(log) >= limit:
            break
        # next event time
        dt_task = min(
            (lg.remaining / fleet[u].speed_mps for u, lg in legs.items() if lg is not None),
            default=math.inf,
        )
        dt_sched = scheduled[0].at_s - t if scheduled else math.inf
        dt = min(dt_task, max(0.0, dt_sched))
        if not math.isfinite(dt):
            break
        t += dt
        finished: list[str] = []
        for u, lg in legs.items():
            if lg is None:
                continue
            step = fleet[u].speed_mps * dt
            if lg.remaining <= step + _EPS * max(1.0, lg.distance):
                flown[u] += lg.remaining
                lg.flown = lg.distance
                finished.append(u)
            else:
                lg.flown += step
                flown[u] += step
            pos[u] = lg.position()
        triggers: list[str] = []
        for u in sorted(finished):
            lg = legs[u]
            if lg is None:
                continue
            done[lg.task] = (u, t)
            open_tasks.pop(lg.task, None)
            end = lg.points[-1]
            pos[u] = (float(end[0]), float(end[1]))
            legs[u] = None
            triggers.append("task_completed")
        while scheduled and scheduled[0].at_s <= t + _EPS:
            ev = scheduled.pop(0)
            if isinstance(ev, TaskAddedEvent):
                if ev.task.id not in done:
                    open_tasks[ev.task.id] = ev.task
                triggers.append("task_added")
            elif ev.uav in fleet:
                del fleet[ev.uav]
                legs.pop(ev.uav, None)
                triggers.append("uav_lost")
        trigger = triggers[0] if triggers else "timer"
        if not fleet:
            break

    makespan = max((tt for _, tt in done.values()), default=0.0)
    return MissionResult(
        makespan_s=makespan,
        total_distance_m=float(sum(flown.values())),
        distance_m=dict(sorted(flown.items())),
        completed=dict(sorted(done.items())),
        unassigned=tuple(sorted(open_tasks)),
        events=tuple(log),
    )


def _apply(
    chosen: Mapping[str, str | None],
    fleet: Mapping[str, Agent],
    pos: dict[str, Point],
    legs: dict[str, _Leg | None],
    open_tasks: Mapping[str, Task],
    oracle: CostOracle,
) -> None:
    """Start new legs where the assigner changed a UAV's task; keep unchanged legs."""
    taken: set[str] = set()
    new: list[tuple[str, Task]] = []
    for u in fleet:
        k = chosen.get(u)
        if k is None or k not in open_tasks or k in taken:
            legs[u] = None
            continue
        taken.add(k)
        lg = legs[u]
        if lg is not None and lg.task == k:
            continue
        new.append((u, open_tasks[k]))
    for u, tk in new:
        d: npt.NDArray[np.float64] = np.asarray(
            oracle.costs([pos[u]], [tk.position]), dtype=np.float64
        )
        dist = float(d[0, 0])
        if not math.isfinite(dist):
            legs[u] = None  # no path: the UAV loiters; the task stays open
            continue
        legs[u] = _Leg(tk.id, _path(oracle, pos[u], tk.position), dist)
