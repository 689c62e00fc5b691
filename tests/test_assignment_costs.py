"""Eq. 1 cost matrix and the cost oracles (planner-backed with the real IntersectionPlanner)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import Agent, AssignmentProblem, EuclideanCosts, PlannerCosts, cost_matrix
from uavfleet.world import AssignmentConfig, Task

planning = pytest.importorskip("uavfleet.planning")

WALL = [(4.0, -10.0), (6.0, -10.0), (6.0, 10.0), (4.0, 10.0)]


def test_eq1_weights_character_costs_and_capabilities():
    agents = (Agent("a", (0.0, 0.0), frozenset({"cam"})), Agent("b", (3.0, 4.0)))
    tasks = (Task("p", (0.0, 0.0)), Task("q", (3.0, 0.0), "cam"))
    cfg = AssignmentConfig(w_d=2.0, w_c=0.5, character_costs={"cam": 10.0})
    j, dist = cost_matrix(AssignmentProblem(agents, tasks, cfg), EuclideanCosts())
    assert dist.tolist() == [[0.0, 3.0], [5.0, 4.0]]
    assert j[0].tolist() == [0.0, 2.0 * 3.0 + 0.5 * 10.0]
    assert j[1, 0] == 10.0 and math.isinf(j[1, 1])


def test_planner_costs_go_around_and_cache_per_map_version():
    planner = planning.IntersectionPlanner({"wall": WALL}, margin_m=1.0)
    oracle = PlannerCosts(planner)
    o, d = [(0.0, 0.0), (0.0, 20.0)], [(10.0, 0.0), (10.0, 20.0)]
    got = oracle.costs(o, d)
    np.testing.assert_allclose(got, planner.lengths(o, d))
    assert got[0, 0] > 10.0 and got[1, 1] == pytest.approx(10.0)
    assert oracle.queries == 1
    oracle.costs(o[:1], d)
    assert oracle.queries == 1  # cached
    planner.remove_obstacle("wall")
    assert oracle.costs(o[:1], d[:1])[0, 0] == pytest.approx(10.0)
    assert oracle.queries == 2
    path = oracle.path((0.0, 0.0), (10.0, 0.0))
    assert path[0] == (0.0, 0.0) and path[-1] == (10.0, 0.0)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.lists(st.integers(0, 7), min_size=1, max_size=5),  # origins (from a pool)
            st.lists(st.integers(0, 9), min_size=1, max_size=6),  # destinations
        ),
        min_size=1,
        max_size=6,
    ),
    st.integers(1, 4),
)
def test_planner_costs_equal_the_planner_whatever_the_call_sequence(calls, max_origins):
    """Rows grow as destinations appear, origins are evicted past max_origins, duplicates
    are allowed: every answer still equals a direct planner query."""
    planner = planning.IntersectionPlanner({"wall": WALL}, margin_m=1.0)
    pool_o = [(0.0, -12.0 + 3.0 * k) for k in range(8)]
    pool_d = [(10.0 + (k % 3), -14.0 + 3.0 * k) for k in range(10)]
    oracle = PlannerCosts(planner, max_origins=max_origins)
    for oi, di in calls:
        o = [pool_o[k] for k in oi]
        d = [pool_d[k] for k in di]
        np.testing.assert_allclose(oracle.costs(o, d), planner.lengths(o, d), rtol=1e-12)
        assert len(oracle._rows) <= max_origins


def test_planner_costs_ask_only_for_what_is_missing():
    planner = planning.IntersectionPlanner({"wall": WALL}, margin_m=1.0)
    oracle = PlannerCosts(planner)
    o, d = [(0.0, 0.0), (0.0, 20.0)], [(10.0, 0.0), (10.0, 20.0)]
    oracle.costs(o, d)
    oracle.costs(o, [*d, (12.0, 5.0)])  # one new destination: one more batch
    assert oracle.queries == 2
    oracle.costs(o[::-1], [(12.0, 5.0), d[0]])
    assert oracle.queries == 2
