"""Facts read from a trace: negotiations and their compute times, the compute of each
mission event against the tick, tasks per UAV, Table 2 and its hand-overs, the Fig. 5
snapshot times. Pure functions of the trace (mission seconds, wall-clock milliseconds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from uavfleet.reproduce.constants import PAPER
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace, TraceEvent


@dataclass(frozen=True)
class AssignmentFacts:
    """The negotiations of one run.

    ``compute_ms``: measured compute time (ms) of each negotiation, in order; ``times_s``:
    their mission times (s); ``swaps``: numbers (1-based) of the negotiations in which a UAV
    gave up a task it held and had not finished for another one; ``tick_s``: the
    simulator's tick (s), the paper's "iteration time"."""

    count: int
    tasks: int
    times_s: tuple[float, ...]
    compute_ms: tuple[float, ...]
    swaps: tuple[int, ...]
    tick_s: float | None

    @property
    def during_mission(self) -> int:
        """Negotiations after the first (the first runs before the UAVs set off)."""
        return max(0, self.count - 1)

    @property
    def max_ms(self) -> float | None:
        return max(self.compute_ms) if self.compute_ms else None

    @property
    def max_k(self) -> int | None:
        """Number (1-based) of the slowest negotiation."""
        if not self.compute_ms:
            return None
        return 1 + max(range(len(self.compute_ms)), key=lambda i: self.compute_ms[i])

    @property
    def in_flight_max_ms(self) -> float | None:
        return max(self.compute_ms[1:]) if len(self.compute_ms) > 1 else None


def assignment_facts(trace: Trace) -> AssignmentFacts:
    """Count, compute times and task swaps of the ``AssignmentHeld`` events of ``trace``."""
    negs = list(trace.events_of(ev.ASSIGNMENT_HELD))
    done_at: dict[str, float] = {}
    for e in trace.events_of(ev.TASK_COMPLETED):
        done_at.setdefault(str(e.data.get("task")), e.t_s)
    swaps: list[int] = []
    prev: Mapping[str, Any] = {}
    for k, e in enumerate(negs, start=1):
        cur: Mapping[str, Any] = e.data.get("assignment") or {}
        swapped = False
        for uav, held in prev.items():
            if held is None:
                continue
            finished = held in done_at and done_at[held] <= e.t_s + 1e-9
            new = cur.get(uav)
            if not finished and new is not None and new != held:
                swapped = True
        if swapped:
            swaps.append(k)
        prev = cur
    tasks = len(trace.scenario.tasks) if trace.scenario is not None else 0
    tasks += sum(1 for _ in trace.events_of(ev.TASK_ADDED))
    ms = []
    for e in negs:
        v = e.data.get("compute_ms")
        ms.append(float(v) if v is not None else math.nan)
    return AssignmentFacts(
        count=len(negs),
        tasks=tasks,
        times_s=tuple(e.t_s for e in negs),
        compute_ms=tuple(ms),
        swaps=tuple(swaps),
        tick_s=trace.scenario.sim.dt_s if trace.scenario is not None else None,
    )


def tasks_completed_by(trace: Trace) -> dict[str, list[str]]:
    """UAV id → the tasks it completed, in order (from the ``TaskCompleted`` events)."""
    out: dict[str, list[str]] = {u: [] for u in trace.uav_ids}
    for e in trace.events_of(ev.TASK_COMPLETED):
        out.setdefault(str(e.data.get("uav")), []).append(str(e.data.get("task")))
    return out


def table2(trace: Trace) -> list[tuple[int, float, tuple[str, ...]]]:
    """The assignment history as (step, mission time (s), one cell per UAV), like Table 2."""
    from uavfleet.viz.assignment_table import assignment_table

    return [(r.step, r.t_s, r.cells) for r in assignment_table(trace).rows]


def handovers(
    rows: Sequence[Sequence[str]], uavs: Sequence[str]
) -> list[tuple[int, str, str, str]]:
    """Tasks passed from one UAV to another between consecutive steps of an assignment table.

    ``rows``: one sequence of cells per step (one cell per UAV, in ``uavs`` order; a cell
    is a task id, or a marker such as *Finish*). Returns (step, task, from UAV, to UAV) for
    every task held by one UAV at a step and by another at the next step (1-based step of
    the new holder). Works the same on the paper's Table 2 and on ours."""
    markers = {"Finish", "—", "lost", ""}
    out: list[tuple[int, str, str, str]] = []
    prev: dict[str, str] = {}
    for k, cells in enumerate(rows, start=1):
        cur = {c: u for u, c in zip(uavs, cells, strict=True) if c not in markers}
        for task, holder in sorted(cur.items()):
            before = prev.get(task)
            if before is not None and before != holder:
                out.append((k, task, before, holder))
        prev = cur
    return out


def snapshot_plan(trace: Trace) -> tuple[list[float], bool]:
    """The Fig. 5 snapshot times (s) for ``trace`` and whether they are the paper's own.

    The paper's t = 10, 60, 120, 185 s when the mission lasts that long; otherwise the same
    fractions (10/185, 60/185, 120/185, 1) of our mission's span."""
    paper = list(PAPER["sim_snapshot_times_s"])
    if len(trace.times) == 0:
        return (paper, True)
    t0, t1 = float(trace.times[0]), float(trace.times[-1])
    if t1 >= paper[-1]:
        return (paper, True)
    span = t1 - t0
    return ([round(t0 + span * t / paper[-1], 1) for t in paper], False)


@dataclass(frozen=True)
class EventCompute:
    """The compute of one mission event (one mission time ``t_s``), from the trace.

    ``assignment_ms``: the ``AssignmentHeld`` event's measured time, which spans the whole
    ``assign`` call, so it includes the path-length (cost) queries the assigner makes
    through the planner while it negotiates (None when the event held no negotiation: a
    replan after a pop-up); ``plans`` / ``plans_ms``: the ``PathPlanned`` events at the
    same mission time (the paths planned for the new assignment, or the replans) and their
    summed measured time. Milliseconds of wall clock."""

    t_s: float
    assignment: int | None
    trigger: str | None
    assignment_ms: float | None
    plans: int
    plans_ms: float

    @property
    def total_ms(self) -> float:
        """Everything the event computed (ms): the negotiation with its cost queries and
        the paths planned after it."""
        return (self.assignment_ms or 0.0) + self.plans_ms


def event_computes(trace: Trace) -> list[EventCompute]:
    """One :class:`EventCompute` per mission time at which the trace records a negotiation
    or a path plan, in time order."""
    negs: dict[float, TraceEvent] = {}
    for e in trace.events_of(ev.ASSIGNMENT_HELD):
        negs.setdefault(e.t_s, e)
    plans: dict[float, list[float]] = {}
    for e in trace.events_of(ev.PATH_PLANNED):
        v = e.data.get("compute_ms")
        plans.setdefault(e.t_s, []).append(float(v) if v is not None else math.nan)
    out = []
    for t in sorted({*negs, *plans}):
        n = negs.get(t)
        ms = n.data.get("compute_ms") if n is not None else None
        out.append(
            EventCompute(
                t_s=t,
                assignment=int(n.data["k"]) if n is not None and "k" in n.data else None,
                trigger=str(n.data.get("trigger")) if n is not None else None,
                assignment_ms=float(ms) if ms is not None else None,
                plans=len(plans.get(t, [])),
                plans_ms=float(sum(plans.get(t, []))),
            )
        )
    return out
