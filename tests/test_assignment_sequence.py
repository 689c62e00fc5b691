"""The sequence planner: valid routes, brute force on tiny instances, vs the negotiation."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import ASSIGNERS, Agent, AssignmentProblem, EuclideanCosts
from uavfleet.assignment.mission import run_mission
from uavfleet.assignment.negotiation import NegotiationAssigner
from uavfleet.assignment.sequence import SequenceAssigner, default_iterations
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


def objective(agents, tasks, routes) -> float:
    """The planner's documented objective: makespan + 0.01 * mean route time."""
    pos = {t.id: t.position for t in tasks}
    times = []
    for a in agents:
        p, d = a.position, 0.0
        for tid in routes.get(a.id, ()):
            d += math.dist(p, pos[tid])
            p = pos[tid]
        times.append(d / a.speed_mps)
    return max(times) + 0.01 * sum(times) / len(times)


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


@pytest.mark.parametrize("seed", range(4))
def test_default_is_deterministic_and_within_a_few_percent_of_brute_force(seed):
    agents, tasks = random_instance(50 + seed, 2, 6)
    problem = AssignmentProblem(agents, tasks)
    # the defaults: the fixed iteration count decides, not the machine's speed
    a = SequenceAssigner().assign(problem, EuclideanCosts())
    b = SequenceAssigner().assign(problem, EuclideanCosts())
    assert a.routes == b.routes
    got = makespan(agents, tasks, a.routes)
    best = brute_force_makespan(agents, tasks)
    assert best - 1e-9 <= got <= best * 1.03


def test_seed_changes_the_search_but_not_validity():
    agents, tasks = random_instance(3, 4, 40)
    problem = AssignmentProblem(agents, tasks)
    plans = [
        SequenceAssigner(iterations=30, seed=s).assign(problem, EuclideanCosts()) for s in (0, 1)
    ]
    for p in plans:
        assert sorted(t for r in p.routes.values() for t in r) == sorted(t.id for t in tasks)
    with pytest.raises(InputError, match="seed"):
        SequenceAssigner(seed=-1)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 4), st.integers(1, 25))
def test_warm_start_never_worse_than_the_plan_it_starts_from(seed, n, m):
    """The annealing returns its best plan on its objective, the warm start included (the
    makespan alone may rise a little where the tie-break term falls more)."""
    agents, tasks = random_instance(seed, n, m)
    rng = np.random.default_rng(seed)
    order = [tasks[int(i)].id for i in rng.permutation(m)]
    prev = {a.id: tuple(order[k::n]) for k, a in enumerate(agents)}  # a poor plan
    problem = AssignmentProblem(agents, tasks, previous_routes=prev)
    got = SequenceAssigner(iterations=10).assign(problem, EuclideanCosts())
    assert objective(agents, tasks, got.routes) <= objective(agents, tasks, prev) + 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_warm_start_close_to_cold_start_on_a_changed_problem(seed):
    """After an event (some tasks done, UAVs moved, tasks added) the warm start is not far
    behind planning from scratch."""
    agents, tasks = random_instance(200 + seed, 5, 60)
    first = SequenceAssigner().assign(AssignmentProblem(agents, tasks), EuclideanCosts())
    done = {r[0] for r in first.routes.values() if r}
    moved = tuple(
        Agent(
            a.id,
            next(t.position for t in tasks if t.id == first.routes[a.id][0]),
            speed_mps=a.speed_mps,
        )
        if first.routes[a.id]
        else a
        for a in agents
    )
    _, extra = random_instance(900 + seed, 1, 5)
    extra = tuple(Task(f"x{j}", t.position) for j, t in enumerate(extra))
    left = tuple(t for t in tasks if t.id not in done) + extra
    prev = {u: tuple(t for t in r if t not in done) for u, r in first.routes.items()}
    warm = SequenceAssigner().assign(
        AssignmentProblem(moved, left, t_s=1.0, previous_routes=prev), EuclideanCosts()
    )
    cold = SequenceAssigner().assign(AssignmentProblem(moved, left, t_s=1.0), EuclideanCosts())
    assert sorted(t for r in warm.routes.values() for t in r) == sorted(t.id for t in left)
    assert makespan(moved, left, warm.routes) <= makespan(moved, left, cold.routes) * 1.10


def test_excluded_tasks_and_capabilities_are_kept():
    agents, tasks = random_instance(11, 3, 30, typed=True)
    # u0 (the only 'cam' UAV) reports t0 unreachable: nobody else may take it (typed)
    # u1 reports t1 (untyped) unreachable: u0 or u2 must take it
    agents = (
        Agent(
            agents[0].id,
            agents[0].position,
            agents[0].capabilities,
            speed_mps=agents[0].speed_mps,
            excluded_tasks=frozenset({"t0"}),
        ),
        Agent(
            agents[1].id,
            agents[1].position,
            speed_mps=agents[1].speed_mps,
            excluded_tasks=frozenset({"t1"}),
        ),
        agents[2],
    )
    got = SequenceAssigner().assign(AssignmentProblem(agents, tasks), EuclideanCosts())
    routed = [t for r in got.routes.values() for t in r]
    assert "t0" not in routed
    assert sorted(routed) == sorted(t.id for t in tasks if t.id != "t0")
    assert "t1" not in got.routes["u1"]
    types = {t.id: t.type for t in tasks}
    for u, r in got.routes.items():
        caps = next(a.capabilities for a in agents if a.id == u)
        assert all(types[t] is None or types[t] in caps for t in r)


def test_larger_instance_routes_are_a_permutation_and_deterministic():
    agents, tasks = random_instance(5, 8, 120, typed=True)
    problem = AssignmentProblem(agents, tasks)
    a = SequenceAssigner().assign(problem, EuclideanCosts())
    b = SequenceAssigner().assign(problem, EuclideanCosts())
    assert a.routes == b.routes
    flat = [t for r in a.routes.values() for t in r]
    assert sorted(flat) == sorted(t.id for t in tasks)
    # the plan's reported lengths match the routes
    pos = {t.id: t.position for t in tasks}
    for ag in agents:
        p, d = ag.position, 0.0
        for t in a.routes[ag.id]:
            d += math.dist(p, pos[t])
            p = pos[t]
        assert a.costs[ag.id] == pytest.approx(d, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize(("n", "m"), [(3, 12), (8, 120), (20, 200)])
def test_default_plan_is_the_same_under_a_slowed_clock(monkeypatch, n, m):
    # issue #17: the default settings must not read the clock to decide (a loaded machine
    # made the 50 ms cap fire and changed the plans); a clock that runs 1 s per reading
    # stands for any load
    agents, tasks = random_instance(40 + n, n, m)
    problem = AssignmentProblem(agents, tasks, t_s=12.5)
    normal = SequenceAssigner().assign(problem, EuclideanCosts())
    ticks = iter(range(10**9))
    monkeypatch.setattr(time, "perf_counter", lambda: float(next(ticks)))
    slowed = SequenceAssigner().assign(problem, EuclideanCosts())
    assert not normal.capped and not slowed.capped
    assert slowed.routes == normal.routes
    assert slowed.costs == normal.costs


def test_a_cold_start_runs_four_times_the_steps_and_a_warm_one_the_default():
    agents, tasks = random_instance(12, 6, 60)
    cold = AssignmentProblem(agents, tasks, t_s=3.0)
    its = default_iterations(6, 60)
    got = SequenceAssigner().assign(cold, EuclideanCosts())
    assert got.routes == SequenceAssigner(iterations=4 * its).assign(cold, EuclideanCosts()).routes
    warm = AssignmentProblem(agents, tasks, t_s=3.0, previous_routes=dict(got.routes))
    again = SequenceAssigner().assign(warm, EuclideanCosts())
    assert again.routes == SequenceAssigner(iterations=its).assign(warm, EuclideanCosts()).routes


def test_opt_in_time_cap_reads_the_injected_clock_and_says_when_it_fired():
    agents, tasks = random_instance(9, 8, 120)
    problem = AssignmentProblem(agents, tasks)
    ticks = iter(range(10**9))
    slow = SequenceAssigner(budget_s=5.0, clock=lambda: float(next(ticks)))
    cut = slow.assign(problem, EuclideanCosts())
    assert cut.capped
    assert sorted(t for r in cut.routes.values() for t in r) == sorted(t.id for t in tasks)
    roomy = SequenceAssigner(budget_s=1e9, clock=lambda: 0.0).assign(problem, EuclideanCosts())
    assert not roomy.capped
    assert roomy.routes == SequenceAssigner().assign(problem, EuclideanCosts()).routes


def test_time_cap_still_gives_a_complete_plan_and_says_so():
    agents, tasks = random_instance(8, 4, 50)
    problem = AssignmentProblem(agents, tasks)
    cut = SequenceAssigner(budget_s=0.0).assign(problem, EuclideanCosts())
    assert cut.capped
    assert sorted(t for r in cut.routes.values() for t in r) == sorted(t.id for t in tasks)
    full = SequenceAssigner(budget_s=30.0).assign(problem, EuclideanCosts())
    assert not full.capped
