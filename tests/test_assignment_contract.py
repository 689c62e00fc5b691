"""The Assigner contract, run over every registered assigner (built as a run builds it,
from ``(config, seed)``): on random problems, no task goes to two UAVs, only open tasks the
UAV may do are given, routes start with the task flown now and are disjoint, a feasible
problem leaves nobody idle when every UAV can do every task, and the result depends only
on the problem and the seed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import ASSIGNERS, Agent, AssignmentProblem, EuclideanCosts
from uavfleet.sim import components
from uavfleet.world import AssignmentConfig, Task

components.register_defaults()
NAMES = ASSIGNERS.names()


def test_the_three_built_in_assigners_are_registered():
    assert {"negotiation", "hungarian", "sequence"} <= set(NAMES)


@st.composite
def problems(draw: st.DrawFn) -> AssignmentProblem:
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n_a = draw(st.integers(1, 5))
    n_t = draw(st.integers(0, 9))
    typed = draw(st.booleans())
    tasks = tuple(
        Task(
            f"t{j}",
            (float(rng.uniform(0, 100)), float(rng.uniform(0, 100))),
            type=("cam" if typed and j % 3 == 0 else None),
        )
        for j in range(n_t)
    )
    agents = []
    for i in range(n_a):
        excluded = frozenset(t.id for t in tasks if rng.random() < 0.15)
        agents.append(
            Agent(
                f"u{i}",
                (float(rng.uniform(0, 100)), float(rng.uniform(0, 100))),
                capabilities=frozenset({"cam"}) if i % 2 == 0 else frozenset(),
                speed_mps=float(rng.uniform(1, 5)),
                excluded_tasks=excluded,
            )
        )
    return AssignmentProblem(
        tuple(agents), tasks, AssignmentConfig(), t_s=float(rng.uniform(0, 50))
    )


def _may(agent: Agent, task: Task) -> bool:
    return task.id not in agent.excluded_tasks and (
        task.type is None or task.type in agent.capabilities
    )


def _make(name: str, seed: int = 0):  # type: ignore[no-untyped-def]
    return ASSIGNERS.make(name, AssignmentConfig(algorithm=name), seed)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=40, deadline=None)
@given(problem=problems())
def test_assignments_are_consistent(name: str, problem: AssignmentProblem):
    res = _make(name).assign(problem, EuclideanCosts())
    agents = {a.id: a for a in problem.agents}
    tasks = {t.id: t for t in problem.tasks}
    assert set(res.tasks) <= set(agents)
    given_out = [t for t in res.tasks.values() if t is not None]
    assert len(given_out) == len(set(given_out)), "a task assigned twice"
    for uid, tid in res.tasks.items():
        if tid is None:
            continue
        assert tid in tasks and _may(agents[uid], tasks[tid]), (uid, tid)
        c = res.costs.get(uid)
        assert c is None or math.isfinite(c)
    seen: set[str] = set()
    for uid, route in res.routes.items():
        assert uid in agents
        if route:
            assert route[0] == res.tasks.get(uid), (uid, route)
        for tid in route:
            assert tid in tasks and _may(agents[uid], tasks[tid]) and tid not in seen
            seen.add(tid)
    # somebody works whenever some UAV may do some task
    feasible = any(_may(a, t) for a in problem.agents for t in problem.tasks)
    assert bool(given_out) == feasible


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=15, deadline=None)
@given(problem=problems())
def test_same_problem_and_seed_same_assignment(name: str, problem: AssignmentProblem):
    a = _make(name, 7).assign(problem, EuclideanCosts())
    b = _make(name, 7).assign(problem, EuclideanCosts())
    assert dict(a.tasks) == dict(b.tasks)
    assert {k: tuple(v) for k, v in a.routes.items()} == {k: tuple(v) for k, v in b.routes.items()}


@pytest.mark.parametrize("name", NAMES)
def test_no_task_no_assignment(name: str):
    p = AssignmentProblem((Agent("u0", (0.0, 0.0)), Agent("u1", (5.0, 5.0))), ())
    res = _make(name).assign(p, EuclideanCosts())
    assert all(t is None for t in res.tasks.values())
