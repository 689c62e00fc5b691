"""A fabricated, fully known mission trace for tests, demos and documentation of the viz layer.

:func:`synthetic_trace` flies each UAV at constant speed along a given polyline, marks the
tasks on it done when the UAV passes within ``task_radius_m``, and writes the events a
simulator would (assignments with their assignments, plans, completions, pop-ups, a lost
UAV, the end of the mission). Everything is deterministic and known in advance, so tests
can check that a picture draws each thing exactly where it is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace, TraceEvent
from uavfleet.world import Obstacle, PopUp, Scenario, SimConfig, Task, UAVSpec

Point = tuple[float, float]


@dataclass(frozen=True)
class Leg:
    """Fly to ``to`` (m); when ``task`` is set, that task lies at ``to``."""

    to: Point
    task: str | None = None


DEFAULT_ROUTES: Mapping[str, tuple[Point, Sequence[Leg]]] = {
    "uav1": (
        (5.0, 10.0),
        (Leg((30.0, 10.0), "t1"), Leg((60.0, 10.0), "t2"), Leg((90.0, 20.0), "t3")),
    ),
    "uav2": (
        (5.0, 25.0),
        (Leg((35.0, 25.0), "t4"), Leg((35.0, 55.0), "t5"), Leg((60.0, 70.0), "t6")),
    ),
    "uav3": ((95.0, 5.0), (Leg((95.0, 40.0), "t7"), Leg((85.0, 75.0), "t8"))),
}
BOX: tuple[Point, ...] = ((40.0, 30.0), (55.0, 30.0), (55.0, 45.0), (40.0, 45.0))
WALL = PopUp("wall", ((70.0, 50.0), (76.0, 50.0), (76.0, 62.0), (70.0, 62.0)), 60.0)
THREAT = PopUp(
    "threat", ((10.0, 60.0), (16.0, 60.0), (16.0, 66.0), (10.0, 66.0)), 30.0, (0.25, 0.0)
)


def _polyline(start: Point, legs: Sequence[Leg]) -> np.ndarray:
    return np.array([start, *[leg.to for leg in legs]], dtype=float)


def _sample(poly: np.ndarray, speed: float, t: float) -> tuple[float, float, float]:
    """Position and heading at time ``t`` along ``poly`` flown at ``speed`` (stops at the end)."""
    seg = np.diff(poly, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    s = min(speed * t, float(lens.sum()))
    acc = 0.0
    for i, length in enumerate(lens):
        if s <= acc + length or i == len(lens) - 1:
            f = 0.0 if length == 0 else (s - acc) / length
            p = poly[i] + f * seg[i]
            return (float(p[0]), float(p[1]), math.atan2(seg[i, 1], seg[i, 0]))
        acc += length
    return (float(poly[-1, 0]), float(poly[-1, 1]), 0.0)


def synthetic_trace(
    routes: Mapping[str, tuple[Point, Sequence[Leg]]] = DEFAULT_ROUTES,
    *,
    speed_mps: float = 1.0,
    dt_s: float = 0.5,
    obstacles: Sequence[Obstacle] = (Obstacle("box", BOX),),
    popups: Sequence[PopUp] = (WALL, THREAT),
    lost: Mapping[str, float] | None = None,
    margin_m: float = DEFAULT_MARGIN_M,
    area_m: tuple[float, float, float, float] | None = (0.0, 0.0, 100.0, 80.0),
    name: str = "synthetic",
) -> Trace:
    """A deterministic trace of UAVs flying ``routes`` (id → (start, legs)) at ``speed_mps``.

    ``lost`` maps a UAV id to its loss time (s; default: ``uav3`` at 55 s when present).
    An assignment is held at the start, after every completed task and after every loss;
    it assigns each live UAV the next task on its own route (``None`` when it has none left;
    a lost UAV's tasks stay unassigned)."""
    if lost is None:
        lost = {"uav3": 55.0} if "uav3" in routes else {}
    ids = tuple(sorted(routes))
    polys = {u: _polyline(routes[u][0], routes[u][1]) for u in ids}
    tasks: list[Task] = []
    for u in ids:
        tasks += [Task(leg.task, leg.to) for leg in routes[u][1] if leg.task is not None]
    sim = SimConfig(dt_s=dt_s, task_radius_m=2.0)
    uavs = []
    for u in ids:
        p = polys[u]
        h = math.atan2(p[1, 1] - p[0, 1], p[1, 0] - p[0, 0]) if len(p) > 1 else 0.0
        uavs.append(UAVSpec(u, (float(p[0, 0]), float(p[0, 1])), h, speed_mps))
    scenario = Scenario(
        name=name,
        margin_m=margin_m,
        uavs=tuple(uavs),
        tasks=tuple(tasks),
        obstacles=tuple(obstacles),
        popups=tuple(popups),
        area_m=area_m,
        description="A fabricated mission with known tracks, for the viz layer.",
        sim=sim,
    )
    lengths = {u: float(np.hypot(*np.diff(polys[u], axis=0).T).sum()) for u in ids}
    t_end = max(lengths[u] / speed_mps for u in ids) + dt_s
    n = math.ceil(t_end / dt_s) + 1
    times = np.round(np.arange(n) * dt_s, 9)
    states = np.full((n, len(ids), 4), np.nan)
    alive = np.zeros((n, len(ids)), dtype=bool)
    for j, u in enumerate(ids):
        for k, t in enumerate(times):
            if u in lost and t > lost[u]:
                continue
            x, y, h = _sample(polys[u], speed_mps, float(t))
            states[k, j] = (x, y, h, speed_mps)
            alive[k, j] = True

    queue = {u: [leg.task for leg in routes[u][1] if leg.task is not None] for u in ids}
    pos = {t.id: t.position for t in tasks}
    task_s: dict[str, float] = {}
    for u in ids:
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(polys[u], axis=0).T))])
        for i, leg in enumerate(routes[u][1]):
            if leg.task is not None:
                task_s[leg.task] = float(cum[i + 1])
    events: list[TraceEvent] = [
        TraceEvent(0.0, ev.MISSION_STARTED, {"uavs": list(ids), "tasks": [t.id for t in tasks]})
    ]
    assignments = 0

    def negotiate(t: float, trigger: str, k: int, changed: Sequence[str]) -> None:
        nonlocal assignments
        assignments += 1
        live = [u for u in ids if not (u in lost and lost[u] <= t)]
        assignment = {u: (queue[u][0] if queue[u] else None) for u in live}
        events.append(
            TraceEvent(
                t,
                ev.ASSIGNMENT_HELD,
                {
                    "k": assignments,
                    "trigger": trigger,
                    "rounds": 1,
                    "messages": len(live),
                    "compute_ms": round(0.4 + 0.15 * assignments, 3),
                    "assignment": assignment,
                    "routes": {u: list(queue[u]) for u in live},
                },
            )
        )
        for u in changed:
            task = assignment.get(u)
            if task is None:
                continue
            j = ids.index(u)
            here = [float(states[k, j, 0]), float(states[k, j, 1])]
            path = [here, [pos[task][0], pos[task][1]]]
            length = math.dist(path[0], path[1])
            events.append(
                TraceEvent(
                    t,
                    ev.TASK_ASSIGNED,
                    {
                        "uav": u,
                        "task": task,
                        "cost_m": round(length, 3),
                        "assignment": assignments,
                    },
                )
            )
            events.append(
                TraceEvent(
                    t,
                    ev.PATH_PLANNED,
                    {
                        "uav": u,
                        "task": task,
                        "status": "exact",
                        "path": path,
                        "length_m": round(length, 3),
                        "compute_ms": round(1.0 + 0.5 * len(events) % 7, 3),
                        "reason": trigger,
                    },
                )
            )

    negotiate(0.0, "mission_start", 0, ids)
    popup_times = sorted((p.appears_s, p) for p in popups)
    for k in range(1, n):
        t = float(times[k])
        for at, pu in popup_times:
            if float(times[k - 1]) < at <= t:
                events.append(
                    TraceEvent(
                        at,
                        ev.OBSTACLE_APPEARED,
                        {
                            "obstacle": pu.id,
                            "polygon": [list(p) for p in pu.polygon],
                            "velocity_mps": list(pu.velocity_mps),
                        },
                    )
                )
        for u, lt in sorted(lost.items()):
            if float(times[k - 1]) < lt <= t:
                held = queue[u][0] if queue[u] else None
                events.append(TraceEvent(lt, ev.UAV_LOST, {"uav": u, "task": held}))
                negotiate(lt, "uav_lost", k, ())
        for j, u in enumerate(ids):
            if not alive[k, j] or not queue[u]:
                continue
            task = queue[u][0]
            # Reached when the arc length flown passes the task's vertex (ticks may be
            # coarser than the task radius).
            if speed_mps * t >= task_s[task] - sim.task_radius_m:
                queue[u].pop(0)
                events.append(TraceEvent(t, ev.TASK_COMPLETED, {"uav": u, "task": task}))
                negotiate(t, "task_completed", k, (u,))
    done = {e.data["task"] for e in events if e.type == ev.TASK_COMPLETED}
    open_tasks = [t.id for t in tasks if t.id not in done]
    t_last = float(times[-1])
    if open_tasks:
        events.append(
            TraceEvent(t_last, ev.MISSION_TIMED_OUT, {"t_max_s": t_last, "tasks_open": open_tasks})
        )
    else:
        events.append(TraceEvent(t_last, ev.MISSION_COMPLETED, {"makespan_s": t_last}))
    neg_ms = [float(e.data["compute_ms"]) for e in events if e.type == ev.ASSIGNMENT_HELD]
    plan_ms = [float(e.data["compute_ms"]) for e in events if e.type == ev.PATH_PLANNED]
    summary = {
        "seed": 0,
        "tasks_total": len(tasks),
        "tasks_completed": len(done),
        "tasks_unreachable": [],
        "makespan_s": t_last,
        "distance_m": {u: round(lengths[u], 3) for u in ids},
        "min_separation_m": 10.0,
        "min_obstacle_clearance_m": 5.0,
        "obstacle_intrusions": 0,
        "assignments": assignments,
        "assignment_ms": {"mean": float(np.mean(neg_ms)), "max": float(np.max(neg_ms))},
        "planning_ms": {"mean": float(np.mean(plan_ms)), "max": float(np.max(plan_ms))},
    }
    events.sort(key=lambda e: e.t_s)  # stable: same-time events keep their order
    return Trace(
        scenario=scenario,
        seed=0,
        times=times,
        uav_ids=ids,
        states=states,
        alive=alive,
        events=tuple(events),
        summary=summary,
    )


def crowded_trace(n_uavs: int = 50, n_tasks: int = 1000, seed: int = 0) -> Trace:
    """A large fabricated mission (``n_uavs`` UAVs sharing ``n_tasks`` tasks on straight
    zig-zag routes over a 1 km square) for checking that pictures stay readable."""
    rng = np.random.default_rng(seed)
    per = [n_tasks // n_uavs + (1 if i < n_tasks % n_uavs else 0) for i in range(n_uavs)]
    routes: dict[str, tuple[Point, Sequence[Leg]]] = {}
    c = 0
    for i in range(n_uavs):
        start = (float(rng.uniform(0, 1000)), float(rng.uniform(0, 1000)))
        legs = []
        for _ in range(per[i]):
            c += 1
            legs.append(Leg((float(rng.uniform(0, 1000)), float(rng.uniform(0, 1000))), f"t{c}"))
        routes[f"uav{i + 1:02d}"] = (start, legs)
    obstacles = []
    for k in range(20):
        x, y = rng.uniform(50, 950, size=2)
        s = float(rng.uniform(10, 40))
        obstacles.append(Obstacle(f"o{k}", ((x, y), (x + s, y), (x + s, y + s), (x, y + s))))
    return synthetic_trace(
        routes,
        speed_mps=60.0,
        dt_s=2.0,
        obstacles=obstacles,
        popups=(),
        lost={"uav01": 30.0},
        area_m=(0.0, 0.0, 1000.0, 1000.0),
        name="crowded",
    )
