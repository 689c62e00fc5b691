"""The sequence planner: valid routes, brute force on tiny instances, vs the negotiation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import ASSIGNERS, Agent, AssignmentProblem, EuclideanCosts
from uavfleet.assignment.mission import run_mission
from uavfleet.assignment.negotiation import NegotiationAssigner
from uavfleet.assignment.sequence import SequenceAssigner
from uavfleet.errors import InputError
from uavfleet.world import Task


def random_instance(seed: int, n: int, m: int, typed: bool = False):
    rng = np.random.default_rng(seed)
    agents = tuple(
        Agent(
            f"u{i}",
            tuple(rng.uniform(0, 100, 2).tolist()),
            frozenset({"cam"}) if (typed and i == 0) else frozenset(),
            speed_mps=float(rng.uniform(1.0, 2.0)),
        )
        for i in range(n)
    )
    tasks = tuple(
        Task(
            f"t{j}", tuple(rng.uniform(0, 100, 2).tolist()), "cam" if typed and j % 3 == 0 else None
        )
        for j in range(m)
    )
    return agents, tasks


def makespan(agents, tasks, routes) -> float:
    pos = {t.id: t.position for t in tasks}
    worst = 0.0
    for a in agents:
        p, d = a.position, 0.0
        for tid in routes.get(a.id, ()):
            d += math.dist(p, pos[tid])
            p = pos[tid]
        worst = max(worst, d / a.speed_mps)
    return worst


def brute_force_makespan(agents, tasks) -> float:
    """Every ordered split of the tasks into one ordered list per UAV."""
    n, m = len(agents), len(tasks)
    best = math.inf
    for perm in itertools.permutations(range(m)):
        for cuts in itertools.combinations_with_replacement(range(m + 1), n - 1):
            bounds = (0, *cuts, m)
            routes = {
                agents[k].id: tuple(tasks[j].id for j in perm[bounds[k] : bounds[k + 1]])
                for k in range(n)
            }
            best = min(best, makespan(agents, tasks, routes))
    return best


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 4), st.integers(0, 12), st.booleans())
def test_routes_are_a_permutation_of_the_feasible_tasks(seed, n, m, typed):
    agents, tasks = random_instance(seed, n, m, typed)
    a = SequenceAssigner(iterations=20).assign(AssignmentProblem(agents, tasks), EuclideanCosts())
    flat = [t for r in a.routes.values() for t in r]
    assert sorted(flat) == sorted(t.id for t in tasks)  # u0 always has 'cam'
    assert len(flat) == len(set(flat))
    caps = {x.id: x.capabilities for x in agents}
    types = {t.id: t.type for t in tasks}
    for u, r in a.routes.items():
        assert a.tasks[u] == (r[0] if r else None)
        assert all(types[t] is None or types[t] in caps[u] for t in r)
    again = SequenceAssigner(iterations=20).assign(
        AssignmentProblem(agents, tasks), EuclideanCosts()
    )
    assert again.routes == a.routes


@pytest.mark.parametrize("seed", range(8))
def test_tiny_instances_are_within_a_few_percent_of_brute_force(seed):
    agents, tasks = random_instance(seed, 3, 5)
    a = SequenceAssigner(iterations=60).assign(AssignmentProblem(agents, tasks), EuclideanCosts())
    got = makespan(agents, tasks, a.routes)
    best = brute_force_makespan(agents, tasks)
    assert got >= best - 1e-9
    assert got <= best * 1.03


@pytest.mark.parametrize("seed", range(6))
def test_mission_makespan_not_worse_than_negotiation(seed):
    agents, tasks = random_instance(100 + seed, 3, 10)
    seq = run_mission(agents, tasks, SequenceAssigner(iterations=30), EuclideanCosts())
    neg = run_mission(agents, tasks, NegotiationAssigner(), EuclideanCosts())
    assert set(seq.completed) == {t.id for t in tasks}
    # the planned routes are flown as planned; small slack for greedy luck on tiny cases
    assert seq.makespan_s <= neg.makespan_s * 1.02


def test_warm_start_keeps_a_good_plan():
    agents, tasks = random_instance(7, 3, 9)
    first = SequenceAssigner(iterations=40).assign(
        AssignmentProblem(agents, tasks), EuclideanCosts()
    )
    again = SequenceAssigner(iterations=0).assign(
        AssignmentProblem(agents, tasks, previous_routes=first.routes), EuclideanCosts()
    )
    assert makespan(agents, tasks, again.routes) <= makespan(agents, tasks, first.routes) + 1e-9


def test_registered_and_validates_arguments():
    assert isinstance(ASSIGNERS.get("sequence")(), SequenceAssigner)
    with pytest.raises(InputError, match="iterations"):
        SequenceAssigner(iterations=-1)
