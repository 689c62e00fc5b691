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


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.frozensets(st.sampled_from(["cam", "lidar", "drop"]), max_size=2),
            st.frozensets(st.sampled_from(["t0", "t1", "t2", "t3", "zz"]), max_size=3),
        ),
        max_size=5,
    ),
    st.lists(st.sampled_from([None, "cam", "lidar", "drop", "gas"]), max_size=6),
    st.booleans(),
)
def test_character_costs_equal_the_per_pair_rule(agent_specs, task_types, duplicate):
    """The block-wise ``J_character`` equals ``capable`` and the configured extra pair
    by pair: typed and untyped tasks, unlisted types, excluded tasks (also ids that are
    not open), a task id listed twice."""
    from uavfleet.assignment.costs import capable, character_costs

    agents = tuple(
        Agent(f"u{k}", (0.0, 0.0), caps, excluded_tasks=ex)
        for k, (caps, ex) in enumerate(agent_specs)
    )
    tasks = [Task(f"t{k}", (float(k), 0.0), ty) for k, ty in enumerate(task_types)]
    if duplicate and tasks:
        tasks.append(Task(tasks[0].id, (9.0, 9.0), "cam"))
    cfg = AssignmentConfig(character_costs={"cam": 3.5, "lidar": 0.0, "drop": 12.0})
    got = character_costs(agents, tasks, cfg)
    assert got.shape == (len(agents), len(tasks))
    for i, a in enumerate(agents):
        for j, t in enumerate(tasks):
            extra = cfg.character_costs.get(t.type, 0.0) if t.type is not None else 0.0
            assert got[i, j] == (extra if capable(a, t) else math.inf)


def test_a_popup_on_a_cached_task_to_task_path_changes_its_cost():
    """Task-to-task costs are cached across events; a pop-up that blocks the cached
    shortest path (straight, or around a wall through the graph) changes them to the
    new shortest length, and a pop-up elsewhere changes nothing."""
    walls = {"wall": WALL, "far": [(40.0, 40.0), (42.0, 40.0), (42.0, 42.0), (40.0, 42.0)]}
    planner = planning.IntersectionPlanner(walls, margin_m=1.0, graph_min_pairs=1)
    oracle = PlannerCosts(planner)
    tasks = [(0.0, 5.0), (10.0, 5.0), (0.0, 20.0), (10.0, 20.0), (0.0, -20.0)]
    before = oracle.costs(tasks, tasks)
    assert before[2, 3] == pytest.approx(10.0)  # straight, above the wall
    assert before[0, 1] > 10.0  # around the wall, over its top end (the nearer)
    planner.add_obstacle("far2", [(60.0, 60.0), (62.0, 60.0), (62.0, 62.0), (60.0, 62.0)])
    assert np.array_equal(oracle.costs(tasks, tasks), before)
    # a pop-up across the top end of the wall: the way around it over the top is gone
    planner.add_obstacle("pop", [(3.0, 10.0), (7.0, 10.0), (7.0, 25.0), (3.0, 25.0)])
    after = oracle.costs(tasks, tasks)
    ref = planning.VisibilityGraphPlanner(planner.obstacle_map).lengths(tasks, tasks)
    np.testing.assert_allclose(after, ref, rtol=1e-9)
    assert after[2, 3] > before[2, 3] + 1.0 and after[0, 1] > before[0, 1]
    assert after[0, 1] == pytest.approx(planner.plan(tasks[0], tasks[1]).length, rel=1e-9)


def test_prepared_costs_equal_unprepared_ones():
    """``prepare`` builds the graph and the task trees ahead; the costs asked afterwards
    are bit for bit those of an oracle that was not prepared (and a small problem, where
    the per-pair search is used, is left alone)."""
    from uavfleet.planning.random_maps import map_side, random_obstacles, random_points

    rng = np.random.default_rng(77)
    obs = random_obstacles(20, rng, spacing=40.0)
    pts = random_points(90, rng, map_side(20, 40.0))
    uavs, tasks = pts[:12], pts[12:]
    cold = PlannerCosts(planning.IntersectionPlanner(obs, 2.0))
    warm_planner = planning.IntersectionPlanner(obs, 2.0)
    warm = PlannerCosts(warm_planner)
    warm.prepare(tasks, len(uavs))
    assert warm_planner._graph.built and warm_planner._graph._trees
    assert not warm_planner._graph.active  # lengths decides, as without prepare
    # a pop-up between prepare and the first query: the built graph is repaired too
    pop = [(60.0, 60.0), (75.0, 60.0), (75.0, 75.0), (60.0, 75.0)]
    for p in (warm_planner, cold.planner):
        p.add_obstacle("pop", pop)  # type: ignore[attr-defined]
    for k in range(3):
        moved = [(x + k, y - k) for x, y in uavs]
        assert np.array_equal(warm.costs(moved, tasks), cold.costs(moved, tasks))
    ref = planning.VisibilityGraphPlanner(warm_planner.obstacle_map).lengths(uavs, tasks)
    np.testing.assert_allclose(warm.costs(uavs, tasks), ref, rtol=1e-9)
    small = planning.IntersectionPlanner(obs, 2.0)
    PlannerCosts(small).prepare(tasks[:3], 2)
    assert not small._graph.built
