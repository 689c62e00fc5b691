"""Which open tasks some UAV can still reach, asked at every assignment event.

A task nobody may do (capability, exclusions) or nobody has a finite travel cost to is
reported unreachable by the tasking (:meth:`~uavfleet.sim.tasking.Tasking.negotiate`).
:func:`reachable` is the answer from scratch: per task, its able UAVs are asked nearest
first until one has a finite cost. :class:`Reachability` gives the same answers and
remembers why a task was reachable, so that most events ask nothing.

Why a remembered answer stays true. Where the costs are finite exactly when a free path
exists on the planner's map (:func:`connectivity_map`: the polyline planner's lengths,
with or without the fixed-wings' turn, which only raises a finite length), a task ``j``
reached from point ``a`` (UAV ``u``'s planning point then) is reached from any point
``a'`` such that the segment ``a``-``a'`` keeps off every inflated obstacle: ``a'`` then
has a free path to ``j`` through ``a``. So the task keeps ``u`` as its witness while

* the map is the same (its ``version``: a pop-up, or any change, forgets everything),
* ``u`` takes part in the event (alive) and may still do ``j`` (capable, not excluded),
* every step of ``u``'s planning point from one event to the next is a segment that does
  not touch any inflated obstacle, boundary included (or the point did not move).

The UAVs themselves need not stay in free space between events (a fixed-wing cuts a
corner inside the margin, the avoider pushes it, a lost UAV rejoins elsewhere): only the
planning points of consecutive events are joined, by a straight segment tested here. A
planning point on an obstacle's boundary (:meth:`~uavfleet.sim.tasking.Tasking.anchor`
of a UAV inside the margin) touches it, so its witnesses are dropped: conservative. What
is not known is asked as :func:`reachable` asks it, for the tasks without a witness
only; the witnesses it finds are kept. Tested against :func:`reachable` at every event
of whole missions with pop-ups, UAV losses and added tasks (``tests/test_reach_cache.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely

from uavfleet.assignment.base import Agent, CostOracle
from uavfleet.world import Task

XY = tuple[float, float]
BoolArray = npt.NDArray[np.bool_]

_EXACT_PLANNERS = frozenset({"intersection", "visibility_graph"})
"""Planners whose lengths are finite exactly when a free path exists (complete and exact
on the inflated map)."""


def connectivity_map(costs: CostOracle, planner: Any) -> Any | None:
    """The obstacle map whose free-space connectivity alone decides where ``costs`` is
    finite, when that is known: ``PlannerCosts`` over an exact planner on ``planner``'s
    map (the run's), possibly inside ``FlyableCosts`` (the turn raises a finite length
    and keeps inf as it is). None otherwise (wind times, the paper's planner, straight
    lines, another oracle): then nothing is remembered."""
    from uavfleet.assignment.costs import PlannerCosts
    from uavfleet.sim.flyable_costs import FlyableCosts

    base = costs.base if type(costs) is FlyableCosts else costs
    if type(base) is not PlannerCosts:
        return None
    inner = base.planner
    m = getattr(planner, "obstacle_map", None)
    if m is None or getattr(inner, "obstacle_map", None) is not m:
        return None
    if getattr(inner, "name", None) not in _EXACT_PLANNERS:
        return None
    if getattr(planner, "name", None) not in _EXACT_PLANNERS:
        return None
    return m


def able(agents: Sequence[Agent], tasks: Sequence[Task]) -> BoolArray:
    """``[i, j]``: agent ``i`` may do task ``j`` (it has the task's type, if any, and did
    not exclude it): :func:`uavfleet.assignment.costs.capable` for every pair, by blocks
    (one per task type, one per agent's exclusions)."""
    out = np.ones((len(agents), len(tasks)), dtype=bool)
    by_type: dict[str, list[int]] = {}
    for j, t in enumerate(tasks):
        if t.type is not None:
            by_type.setdefault(t.type, []).append(j)
    for ty, cols in by_type.items():
        lacking = [i for i, a in enumerate(agents) if ty not in a.capabilities]
        if lacking:
            out[np.ix_(lacking, cols)] = False
    col: dict[str, list[int]] | None = None
    for i, a in enumerate(agents):
        if a.excluded_tasks:
            if col is None:
                col = {}
                for j, t in enumerate(tasks):
                    col.setdefault(t.id, []).append(j)
            for tid in a.excluded_tasks:
                out[i, col.get(tid, [])] = False
    return out


def reachable(
    costs: CostOracle,
    agents: Sequence[Agent],
    tasks: Sequence[Task],
    may: BoolArray | None = None,
    witness: list[int] | None = None,
) -> BoolArray:
    """Per task: whether some UAV that may do it (``may``, default :func:`able`) has a
    finite travel cost to it. With an oracle that answers pairs (``pair_costs``), each
    task asks its UAVs nearest first and stops at the first finite cost (the pairs the
    assignment asked are kept by the oracle); else the whole matrix. ``witness`` (if
    given) receives per task the agent whose finite cost decided it (-1: none known)."""
    if may is None:
        may = able(agents, tasks)
    origins = [a.position for a in agents]
    dests = [tk.position for tk in tasks]
    opener = getattr(costs, "pair_costs", None)
    if opener is None:
        d = np.asarray(costs.costs(origins, dests), dtype=np.float64)
        fin = may & np.isfinite(d)
        if witness is not None:
            first = np.argmax(fin, axis=0)
            witness[:] = np.where(fin.any(axis=0), first, -1).tolist()
        return np.asarray(fin.any(axis=0))
    a = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(dests, dtype=np.float64).reshape(-1, 2)
    near = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    order = np.argsort(np.where(may, near, np.inf), axis=0, kind="stable")
    left = may.sum(axis=0)
    reach = np.zeros(len(tasks), dtype=bool)
    who = np.full(len(tasks), -1, dtype=np.int64)
    cols = np.arange(len(tasks))
    ask = None
    for k in range(len(agents)):
        todo = cols[~reach & (left > k)]
        if not len(todo):
            break
        pick = np.zeros(may.shape, dtype=bool)
        rows = order[k, todo]
        pick[rows, todo] = True
        if ask is None:
            ask = opener(origins, dests)
        d = np.asarray(ask(pick), dtype=np.float64)
        got = np.isfinite(d[rows, todo])
        reach[todo] = got
        who[todo[got]] = rows[got]
    if witness is not None:
        witness[:] = who.tolist()
    return reach


class Reachability:
    """:func:`reachable` at every event of one run, remembering each reachable task's
    witness (a UAV and the planning point it was reached from) while that stays a proof
    (see the module doc). ``planner``: the run's planner (its map is the one the
    connectivity is read on)."""

    def __init__(self, costs: CostOracle, planner: Any) -> None:
        self.costs = costs
        self._map = connectivity_map(costs, planner)
        self._version: int | None = None
        self._tree: shapely.STRtree | None = None
        self._witness: dict[str, tuple[str, int]] = {}  # task -> (uav, its proof's number)
        # uav -> (its planning point, joined to the points its witnesses were proven from;
        # the number of that chain: a UAV dropped and proven again starts a new one)
        self._at: dict[str, tuple[XY, int]] = {}
        self._chains = 0
        self.asked = 0
        """Events at which some task had no witness (the oracle was asked)."""
        self.remembered = 0
        """Tasks answered from their witness, over all events."""

    def _segments_clear(self, a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> BoolArray:
        """Per row: the segment ``a[k]``-``b[k]`` touches no inflated obstacle (closed)."""
        assert self._map is not None
        if self._tree is None:
            self._tree = shapely.STRtree(list(self._map.polygons))
        clear = np.ones(len(a), dtype=bool)
        if len(a) and len(self._tree):
            lines = shapely.linestrings(np.stack([a, b], axis=1))
            hit = self._tree.query(lines, predicate="intersects")
            clear[hit[0]] = False
        return clear

    def __call__(self, agents: Sequence[Agent], tasks: Sequence[Task]) -> BoolArray:
        """Per task of ``tasks``: whether an agent that may do it reaches it (as
        :func:`reachable` answers)."""
        may = able(agents, tasks)
        if self._map is None:
            return reachable(self.costs, agents, tasks, may)
        m = self._map
        if m.version != self._version:
            self._version = m.version
            self._tree = None
            self._witness.clear()
            self._at.clear()
        rank = {a.id: i for i, a in enumerate(agents)}
        # the remembered planning points still joined to this event's
        moved: list[tuple[str, XY, XY]] = []
        for uid, (p, _) in list(self._at.items()):
            i = rank.get(uid)
            if i is None:
                del self._at[uid]
                continue
            q = agents[i].position
            if q != p:
                moved.append((uid, p, q))
        if moved:
            a = np.array([p for _, p, _ in moved], dtype=np.float64).reshape(-1, 2)
            b = np.array([q for _, _, q in moved], dtype=np.float64).reshape(-1, 2)
            for (uid, _, q), ok in zip(moved, self._segments_clear(a, b).tolist(), strict=True):
                if ok:
                    self._at[uid] = (q, self._at[uid][1])
                else:
                    del self._at[uid]
        at = self._at
        wit = self._witness
        w = np.fromiter(
            (
                rank[u]
                if (x := wit.get(t.id)) is not None and (c := at.get(u := x[0])) and c[1] == x[1]
                else -1
                for t in tasks
            ),
            dtype=np.int64,
            count=len(tasks),
        )
        cols = np.arange(len(tasks))
        known = w >= 0
        known[known] = may[w[known], cols[known]]
        reach = known.copy()
        self.remembered += int(known.sum())
        todo = np.flatnonzero(~known)
        if len(todo):
            self.asked += 1
            sub = [tasks[j] for j in todo.tolist()]
            who: list[int] = []
            got = reachable(self.costs, agents, sub, np.ascontiguousarray(may[:, todo]), who)
            reach[todo] = got
            for j, i in zip(todo.tolist(), who, strict=True):
                if i >= 0:
                    uid = agents[i].id
                    chain = at.get(uid)
                    if chain is None:  # proven from here: a new chain
                        self._chains += 1
                        chain = at[uid] = (agents[i].position, self._chains)
                    wit[tasks[j].id] = (uid, chain[1])
        return reach
