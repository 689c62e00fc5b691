"""The constant-speed mission evaluator, with the one-task assigners."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import Agent, EuclideanCosts, HungarianAssigner, NegotiationAssigner
from uavfleet.assignment.mission import run_mission
from uavfleet.errors import InputError
from uavfleet.world import Task, TaskAddedEvent, UAVLostEvent


def test_one_uav_on_a_line_visits_nearest_first():
    agents = [Agent("u", (0.0, 0.0), speed_mps=2.0)]
    tasks = [Task("far", (10.0, 0.0)), Task("near", (4.0, 0.0)), Task("mid", (7.0, 0.0))]
    res = run_mission(agents, tasks, NegotiationAssigner(), EuclideanCosts())
    assert res.completed == {"far": ("u", 5.0), "mid": ("u", 3.5), "near": ("u", 2.0)}
    assert res.makespan_s == 5.0 and res.total_distance_m == pytest.approx(10.0)
    assert [e.trigger for e in res.events] == ["mission_start", "task_completed", "task_completed"]


def test_busy_uav_is_reassigned_when_a_closer_one_frees_up():
    # b finishes its task at t=1 and is closer to 'x' than a, which was flying to it
    agents = [Agent("a", (0.0, 0.0)), Agent("b", (19.0, 0.0))]
    tasks = [Task("x", (20.0, 10.0)), Task("y", (20.0, 0.0))]
    res = run_mission(agents, tasks, NegotiationAssigner(), EuclideanCosts())
    assert res.completed["y"] == ("b", 1.0)
    assert res.completed["x"][0] == "b"
    assert res.completed["x"][1] == pytest.approx(11.0)


def test_lost_uav_task_is_renegotiated_and_added_task_is_done():
    agents = [Agent("a", (0.0, 0.0)), Agent("b", (100.0, 0.0))]
    tasks = [Task("t1", (10.0, 0.0)), Task("t2", (90.0, 0.0))]
    events = [UAVLostEvent(5.0, "b"), TaskAddedEvent(3.0, Task("t3", (0.0, 10.0)))]
    res = run_mission(agents, tasks, NegotiationAssigner(), EuclideanCosts(), events=events)
    assert set(res.completed) == {"t1", "t2", "t3"}
    assert all(u == "a" for u, _ in res.completed.values())
    assert "uav_lost" in [e.trigger for e in res.events]
    assert res.distance_m["b"] == pytest.approx(5.0)


def test_infeasible_task_is_reported_not_looped_on():
    agents = [Agent("a", (0.0, 0.0))]
    tasks = [Task("t1", (1.0, 0.0)), Task("cam", (2.0, 0.0), "camera")]
    res = run_mission(agents, tasks, HungarianAssigner(), EuclideanCosts())
    assert res.unassigned == ("cam",) and set(res.completed) == {"t1"}


def test_bad_speed_names_the_field():
    with pytest.raises(InputError, match=r"agents\[0\]\.speed_mps"):
        run_mission(
            [Agent("a", (0.0, 0.0), speed_mps=0.0)], [], NegotiationAssigner(), EuclideanCosts()
        )


@st.composite
def instances(draw):
    n = draw(st.integers(1, 4))
    m = draw(st.integers(0, 8))
    rng = np.random.default_rng(draw(st.integers(0, 10_000)))
    caps = ["cam", "drop"]
    agents = [
        Agent(
            f"u{i}",
            tuple(rng.uniform(0, 100, 2).tolist()),
            frozenset(c for c in caps if rng.random() < 0.5),
            speed_mps=float(rng.uniform(1, 3)),
        )
        for i in range(n)
    ]
    tasks = [
        Task(
            f"t{j}",
            tuple(rng.uniform(0, 100, 2).tolist()),
            draw(st.sampled_from([None, None, "cam", "drop"])),
        )
        for j in range(m)
    ]
    return agents, tasks


@settings(max_examples=60, deadline=None)
@given(instances(), st.sampled_from([NegotiationAssigner, HungarianAssigner]))
def test_every_feasible_task_is_done_by_a_capable_uav(inst, cls):
    agents, tasks = inst
    res = run_mission(agents, tasks, cls(), EuclideanCosts())
    by_id = {a.id: a for a in agents}
    feasible = {
        t.id for t in tasks if any(t.type is None or t.type in a.capabilities for a in agents)
    }
    assert set(res.completed) == feasible
    assert set(res.unassigned) == {t.id for t in tasks} - feasible
    for t in tasks:
        if t.id in res.completed:
            assert t.type is None or t.type in by_id[res.completed[t.id][0]].capabilities
    # a UAV cannot be faster than its straight-line distance allows
    for t in tasks:
        if t.id in res.completed:
            u, tt = res.completed[t.id]
            a = by_id[u]
            assert tt * a.speed_mps >= math.dist(a.position, t.position) - 1e-6
    again = run_mission(agents, tasks, cls(), EuclideanCosts())
    assert again.completed == res.completed and again.distance_m == res.distance_m
