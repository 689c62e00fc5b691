"""The open tasks' reachability that remembers its witnesses (``sim.reach.Reachability``)
against the answer from scratch (``sim.reach.reachable``, every pair it needs asked again)
at every step: seeded walks of UAVs on a map with a walled courtyard (jumps through the
walls, exclusions, UAVs leaving and coming back, a wall added), and every assignment event
of whole missions with pop-ups, lost UAVs, added tasks (some inside obstacles) and task
types only some UAVs have. The able mask by blocks is compared with ``capable`` pair by
pair."""

from __future__ import annotations

import dataclasses
import random
from typing import Any

import numpy as np
import pytest
from shapely.geometry import Polygon, box

from uavfleet import api
from uavfleet.assignment.base import Agent
from uavfleet.assignment.costs import EuclideanCosts, PlannerCosts, capable
from uavfleet.geometry import ObstacleMap
from uavfleet.planning import IntersectionPlanner
from uavfleet.planning.paper import PaperPlanner
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import reach, tasking
from uavfleet.world import Scenario, Task, TaskAddedEvent, UAVLostEvent

COURTYARD = Polygon(
    [(20, 20), (80, 20), (80, 80), (20, 80)], [[(30, 30), (70, 30), (70, 70), (30, 70)]]
)
"""A square wall with a courtyard inside (30..70): nothing inside reaches out."""


def _planner() -> IntersectionPlanner:
    m = ObstacleMap({"wall": COURTYARD, "block": box(100, 40, 120, 60)}, margin=2.0)
    return IntersectionPlanner(m)


def test_a_witness_that_jumped_through_a_wall_is_not_believed() -> None:
    planner = _planner()
    costs = PlannerCosts(planner)
    r = reach.Reachability(costs, planner)
    assert reach.connectivity_map(costs, planner) is planner.obstacle_map
    tasks = [Task("in", (50.0, 50.0)), Task("out", (150.0, 50.0))]
    inside = [Agent("a", (45.0, 45.0))]
    assert r(inside, tasks).tolist() == [True, False]
    outside = [Agent("a", (5.0, 5.0))]  # through the wall: no free segment joins the points
    assert r(outside, tasks).tolist() == [False, True]
    assert reach.reachable(costs, outside, tasks).tolist() == [False, True]
    # moving inside the courtyard keeps the witness (nothing asked; a task nobody
    # reaches is asked every time, but it is closed at its first event)
    r(inside, tasks)
    asked = r.asked
    assert r([Agent("a", (60.0, 40.0))], tasks[:1]).tolist() == [True]
    assert r.asked == asked


def test_an_excluded_witness_no_longer_counts() -> None:
    planner = _planner()
    costs = PlannerCosts(planner)
    r = reach.Reachability(costs, planner)
    tasks = [Task("in", (50.0, 50.0))]
    assert r([Agent("a", (45.0, 45.0)), Agent("b", (5.0, 5.0))], tasks).tolist() == [True]
    a = Agent("a", (46.0, 45.0), excluded_tasks=frozenset({"in"}))
    assert r([a, Agent("b", (5.0, 6.0))], tasks).tolist() == [False]


def test_other_oracles_are_asked_every_time() -> None:
    planner = _planner()
    assert reach.connectivity_map(EuclideanCosts(), planner) is None
    paper = PaperPlanner(planner.obstacle_map)
    assert paper.obstacle_map is planner.obstacle_map
    assert reach.connectivity_map(PlannerCosts(paper), planner) is None
    assert reach.connectivity_map(PlannerCosts(_planner()), planner) is None  # another map


def _agents(
    rng: np.random.Generator, pos: dict[str, tuple[float, float]], ex: dict[str, set[str]]
) -> list[Agent]:
    return [
        Agent(
            u,
            p,
            capabilities=frozenset({"cam"} if k % 2 else {"cam", "drop"}),
            excluded_tasks=frozenset(ex[u]),
        )
        for k, (u, p) in enumerate(sorted(pos.items()))
    ]


@pytest.mark.parametrize("seed", range(6))
def test_seeded_walks_answer_as_from_scratch(seed: int) -> None:
    rng = np.random.default_rng(seed)
    planner = _planner()
    costs = PlannerCosts(planner)
    r = reach.Reachability(costs, planner)
    pts = rng.uniform(0.0, 160.0, size=(14, 2))
    tasks = [
        Task(f"t{j}", (float(x), float(y)), type="drop" if j % 5 == 0 else None)
        for j, (x, y) in enumerate(pts)
    ]
    tasks.append(Task("deep", (50.0, 50.0)))
    pos = {f"u{i}": (float(rng.uniform(0, 160)), float(rng.uniform(0, 160))) for i in range(5)}
    ex: dict[str, set[str]] = {u: set() for u in pos}
    gone: dict[str, tuple[float, float]] = {}
    checked = 0
    for step in range(40):
        for u in list(pos):
            roll = rng.uniform()
            x, y = pos[u]
            if roll < 0.6:  # a small step (may enter the margin)
                pos[u] = (x + float(rng.normal(0, 3)), y + float(rng.normal(0, 3)))
            elif roll < 0.75:  # a jump anywhere (through walls)
                pos[u] = (float(rng.uniform(0, 160)), float(rng.uniform(0, 160)))
            elif roll < 0.8:
                ex[u].add(tasks[int(rng.integers(len(tasks)))].id)
            elif roll < 0.85 and len(pos) > 1:
                gone[u] = pos.pop(u)
        if gone and rng.uniform() < 0.3:
            u, p = gone.popitem()
            pos[u] = p
        if step == 25:
            planner.obstacle_map.add("late", box(40, 0, 45, 20))
        agents = [
            Agent(
                a.id,
                tasking_anchor(planner, a.position),
                a.capabilities,
                excluded_tasks=a.excluded_tasks,
            )
            for a in _agents(rng, pos, ex)
        ]
        got = r(agents, tasks)
        want = reach.reachable(costs, agents, tasks)
        assert got.tolist() == want.tolist(), step
        checked += len(tasks)
    assert r.remembered > checked // 4  # the witnesses did spare many answers


def tasking_anchor(planner: IntersectionPlanner, p: tuple[float, float]) -> tuple[float, float]:
    """The planning point the tasking gives a UAV at ``p`` (its ``anchor``)."""
    t = tasking.Tasking.__new__(tasking.Tasking)
    t.planner = planner  # type: ignore[assignment]
    return t.anchor(p)


def test_able_by_blocks_is_capable_pair_by_pair() -> None:
    rng = random.Random(3)
    types = [None, "cam", "drop", "rare"]
    for _ in range(50):
        tasks = [Task(f"t{j}", (0.0, 0.0), rng.choice(types)) for j in range(rng.randint(0, 9))]
        agents = [
            Agent(
                f"u{i}",
                (0.0, 0.0),
                frozenset(rng.sample(["cam", "drop", "rare"], rng.randint(0, 3))),
                excluded_tasks=frozenset(t.id for t in tasks if rng.random() < 0.2) | {"nope"},
            )
            for i in range(rng.randint(0, 6))
        ]
        want = [[capable(a, t) for t in tasks] for a in agents]
        assert reach.able(agents, tasks).reshape(len(agents), len(tasks)).tolist() == want


def _mission(u: int, t: int, o: int, p: int, seed: int, kind: str) -> Scenario:
    s = generate_scenario(u, t, o, p, seed=seed, kind=kind)
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=30.0))
    rng = random.Random(seed)
    uavs = tuple(
        dataclasses.replace(
            x,
            capabilities=frozenset(
                ({"cam"} if i % 3 else {"cam", "drop"}) | ({"rare"} if i == 1 else set())
            ),
        )
        for i, x in enumerate(s.uavs)
    )
    tasks = tuple(
        dataclasses.replace(x, type="drop" if i % 4 == 0 else None) for i, x in enumerate(s.tasks)
    )
    xs = [x.position[0] for x in s.tasks]
    ys = [x.position[1] for x in s.tasks]
    evs: list[Any] = [UAVLostEvent(at_s=6.0, uav=s.uavs[1].id)]  # the only "rare" one
    evs += [UAVLostEvent(at_s=9.0 + 5 * k, uav=s.uavs[3 + k].id) for k in range(2)]
    evs += [
        TaskAddedEvent(
            at_s=4.0 + 5 * k,
            task=Task(f"added{k}", (rng.uniform(min(xs), max(xs)), rng.uniform(min(ys), max(ys)))),
        )
        for k in range(3)
    ]
    evs += [  # inside an obstacle: nobody reaches it
        TaskAddedEvent(
            at_s=3.0 + 4 * k, task=Task(f"inside{k}", tuple(ob.shape().centroid.coords[0]))
        )
        for k, ob in enumerate(s.obstacles[:2])
    ]
    evs.append(TaskAddedEvent(at_s=2.0, task=Task("rare0", s.tasks[-1].position, type="rare")))
    return dataclasses.replace(s, uavs=uavs, tasks=tasks, events=(*s.events, *evs))


@pytest.mark.parametrize(
    ("size", "seed", "kind"),
    [
        ((8, 30, 20, 4), 1, "fixed_wing"),
        ((8, 30, 20, 4), 2, "multirotor"),
        ((16, 60, 40, 6), 3, "fixed_wing"),
    ],
)
def test_whole_missions_answer_as_from_scratch(
    size: tuple[int, int, int, int], seed: int, kind: str, monkeypatch: Any
) -> None:
    s = _mission(*size, seed=seed, kind=kind)
    seen = {"events": 0, "unreachable": 0, "asked": 0}
    real = tasking.Tasking._reachable

    def both(self: tasking.Tasking, agents: Any, tasks: Any) -> Any:
        before = self._reach.asked
        got = real(self, agents, tasks)
        want = reach.reachable(self.costs, agents, tasks)
        assert got.tolist() == want.tolist()
        seen["events"] += 1
        seen["unreachable"] += int((~want).sum())
        seen["asked"] += self._reach.asked - before
        return got

    monkeypatch.setattr(tasking.Tasking, "_reachable", both)
    tr = api.simulate(s, seed=1)
    assert seen["events"] >= 10
    assert seen["unreachable"] >= 2  # the tasks inside obstacles, the "rare" one
    assert seen["asked"] < seen["events"]  # the witnesses spared some events
    assert tr.summary["tasks_completed"] > 0
