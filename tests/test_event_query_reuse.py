"""What an assignment event's cost queries keep from the one before (the same open tasks
asked again) and the compiled pieces they now call, against their slow definitions:

- the tangent corners with their distances in one compiled call equal ``seen_many`` and
  numpy's ``hypot`` of the same differences, bit for bit;
- the table of kept trees gives each destination the row ``trees_for`` gives, after new
  trees, map changes (trees repaired) and removals (trees dropped);
- the destinations kept by ``PlannerCosts``, the intersection planner and
  ``FlyableCosts`` between two queries with equal destinations give the numbers of fresh
  oracles asked the whole matrix, when the destinations are equal but new objects, when
  they change, and across map changes.

Real planners on seeded maps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import box

from uavfleet.assignment.costs import PlannerCosts
from uavfleet.planning import IntersectionPlanner
from uavfleet.planning import _kernel as kern
from uavfleet.planning._common import ANGLE_EPS
from uavfleet.planning._reuse import LastPoints
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points
from uavfleet.sim.flyable import FlyablePlans
from uavfleet.sim.flyable_costs import FlyableCosts, dubins_pairs, dubins_pairs_of, turn_centres
from uavfleet.world import Point, UAVSpec


def _planner(seed: int, n: int = 25) -> tuple[IntersectionPlanner, list[Point]]:
    rng = np.random.default_rng(seed)
    obs = {f"o{k}": p for k, p in enumerate(random_obstacles(n, rng, spacing=38.0))}
    planner = IntersectionPlanner(obs, margin_m=2.0, graph_min_pairs=1)
    return planner, random_points(60, rng, map_side(n, 38.0))


@pytest.mark.parametrize("seed", range(5))
def test_seen_with_distances_equals_seen_many_and_numpy_hypot(seed: int) -> None:
    planner, pts = _planner(300 + seed)
    c = planner._corners
    X, Y, upx, upy, unx, uny = c.cols
    xy = np.asarray(pts, dtype=np.float64)
    ids, at, dc = kern.seen_many_dist(
        xy[:, 0].copy(), xy[:, 1].copy(), X, Y, upx, upy, unx, uny, c.alive, ANGLE_EPS
    )
    ids0, at0 = planner._graph.seen_many(xy)
    assert ids.tolist() == ids0.tolist() and at.tolist() == at0.tolist()
    owner = np.repeat(np.arange(len(xy)), np.diff(at0))
    ref = np.hypot(*(c.xy[ids0] - xy[owner]).T)
    assert len(ids) > 100
    assert dc.view(np.int64).tolist() == ref.view(np.int64).tolist()  # bit for bit


def _check_table(planner: IntersectionPlanner, dests: list[Point]) -> None:
    g = planner._graph
    table, rows = g.tree_table(dests)
    ref = g.trees_for(dests)
    assert table[rows].tolist() == ref.tolist()
    assert g.trees_reference(dests).shape == ref.shape


@pytest.mark.parametrize("seed", range(4))
def test_the_tree_table_follows_new_repaired_and_dropped_trees(seed: int) -> None:
    planner, pts = _planner(400 + seed)
    free = [p for p in pts if planner._corners.blocker.point_free(p)]
    origins, dests = free[:8], free[8:]
    planner.lengths(origins, dests[:10])  # completes the graph, ten trees
    _check_table(planner, dests[:10])
    table, _ = planner._graph.tree_table(dests[:10])
    assert planner._graph.tree_table(dests[:5])[0] is table  # kept while no tree changes
    _check_table(planner, dests[5:20])  # new trees join the table
    planner.obstacle_map.add("late", box(-6.0, -6.0, 6.0, 6.0))  # trees repaired
    planner._sync()
    left = [p for p in dests[:20] if planner._corners.blocker.point_free(p)]
    _check_table(planner, left)
    planner.obstacle_map.remove("late")  # frees segments: trees dropped
    planner._sync()
    _check_table(planner, dests[:20])


def _asks(costs: object, origins: list[Point], dests: list[Point], seed: int) -> np.ndarray:
    """Three masks asked in a row of one pair query; every entry asked at least once."""
    rng = np.random.default_rng(seed)
    ask = costs.pair_costs(origins, dests)  # type: ignore[attr-defined]
    out = np.full((len(origins), len(dests)), np.nan)
    left = np.ones(out.shape, dtype=bool)
    for k in range(3):
        mask = left if k == 2 else (rng.uniform(size=out.shape) < 0.3) & left
        got = np.asarray(ask(mask))
        out[mask] = got[mask]
        left &= ~mask
    return out


@pytest.mark.parametrize("seed", range(4))
def test_kept_destinations_give_a_fresh_oracles_numbers(seed: int) -> None:
    planner, pts = _planner(500 + seed)
    costs = PlannerCosts(planner)
    rng = np.random.default_rng(seed)
    dests = pts[20:]
    for event in range(6):
        origins = [(x + float(rng.normal()) * 5, y + float(rng.normal()) * 5) for x, y in pts[:12]]
        if event == 2:
            dests = dests[3:]  # tasks closed
        if event == 3:
            dests = [(float(x), float(y)) for x, y in dests]  # equal, new objects
        if event == 4:  # a pop-up over a task: its column is inf from now on
            x, y = dests[0]
            planner.obstacle_map.add("late", box(x - 4.0, y - 4.0, x + 4.0, y + 4.0))
            costs.refresh()
        got = _asks(costs, origins, dests, seed + event)
        fresh = PlannerCosts(IntersectionPlanner(planner.obstacle_map.copy(), graph_min_pairs=1))
        whole = fresh.costs(origins, dests)
        assert np.array_equal(got, whole), event
        if event >= 4:
            assert np.isinf(got[:, 0]).all()
            # what the planner keeps of the destinations follows the map
            assert not planner._destinations(costs._dest_cols(dests)[0])[2][0]


@pytest.mark.parametrize("seed", range(3))
def test_kept_goals_of_the_fixed_wings_legs(seed: int) -> None:
    planner, pts = _planner(600 + seed)
    spec = UAVSpec(id="u", position=(0.0, 0.0), heading_rad=0.0, speed_mps=15.0, turn_radius_m=25.0)
    rng = np.random.default_rng(seed)
    oracle = FlyableCosts(PlannerCosts(planner), FlyablePlans({}, 2.0))
    dests = pts[20:]
    for event in range(4):
        origins = [(x + float(rng.normal()) * 5, y + float(rng.normal()) * 5) for x, y in pts[:10]]
        oracle.observe_poses(
            {o: (spec, float(rng.uniform(-math.pi, math.pi))) for o in origins[::2]}
        )
        if event == 2:
            dests = dests[::-1]  # another order: another array
        got = _asks(oracle, origins, dests, seed + event)
        twin = FlyableCosts(
            PlannerCosts(IntersectionPlanner(planner.obstacle_map.copy(), graph_min_pairs=1)),
            FlyablePlans({}, 2.0),
        )
        twin.observe_poses(oracle._poses)
        assert np.array_equal(got, twin.costs(origins, dests)), event


def test_turns_from_the_poses_centres_equal_dubins_pairs_bit_for_bit() -> None:
    """The compiled turn costs against the numpy definition: far and near goals, goals
    on the poses and inside the circles, headings on the axes, large coordinates."""
    rng = np.random.default_rng(7)
    for trial in range(600):
        k, n = int(rng.integers(1, 40)), int(rng.integers(1, 300))
        scale = (1.0, 1e3, 1e5)[trial % 3]
        p = rng.uniform(-500, 500, (k, 2)) * scale
        h = rng.uniform(-7, 7, k)
        if trial % 4 == 0:
            h = rng.integers(-8, 8, k) * (math.pi / 4)
        r = rng.uniform(0.5, 80, k)
        g = rng.uniform(-500, 500, (n, 2)) * scale
        if trial % 2 == 0:  # goals near the poses: inside turning circles, on the poses
            near = rng.normal(0, 30, (n // 2, 2)) * rng.choice([0, 1e-9, 1, 3], (n // 2, 1))
            g[: n // 2] = p[rng.integers(0, k, n // 2)] + near
        ii, jj = np.nonzero(rng.random((k, n)) < rng.random())
        ref = dubins_pairs(p[ii], h[ii], r[ii], g[jj])
        got = dubins_pairs_of(turn_centres(p, h, r), r, ii, g[jj])
        assert got.view(np.int64).tolist() == ref.view(np.int64).tolist()


def test_kept_destinations_follow_the_map() -> None:
    planner, pts = _planner(700)
    dests = [p for p in pts if planner._corners.blocker.point_free(p)]
    first = planner._destinations(dests)
    assert first[2].all()
    again = planner._destinations(dests[2:])  # tasks done: the rest of the same points
    assert again[0] == first[0][2:] and again[1].tolist() == first[1][2:].tolist()
    x, y = dests[3]
    planner.obstacle_map.add("late", box(x - 4.0, y - 4.0, x + 4.0, y + 4.0))
    planner._sync()  # as a pair query does first
    after = planner._destinations(dests[2:])
    assert not after[2][1] and after[2][0]  # the task under the pop-up is no longer free
    fresh = IntersectionPlanner(planner.obstacle_map.copy(), margin_m=2.0, graph_min_pairs=1)
    ref = fresh._destinations([(float(a), float(b)) for a, b in dests[2:]])
    assert after[0] == ref[0] and after[1].tolist() == ref[1].tolist()
    assert after[2].tolist() == ref[2].tolist() and after[3].tolist() == ref[3].tolist()


def test_last_points_selects_only_its_own_objects() -> None:
    memo = LastPoints()
    pts = [(1.0, 2.0), (3.0, 4.0), (5.0, 6.0)]
    assert memo.find(pts, 1) is None  # nothing kept
    memo.keep(pts, 1, "v")
    assert memo.find(pts[::-1], 1).tolist() == [2, 1, 0]
    assert memo.find(pts[1:], 1).tolist() == [1, 2]
    assert memo.find(pts, 2) is None  # another key (map version)
    assert memo.find([(float("1"), 2.0)], 1) is None  # equal, but not the same object
    assert memo.find([*pts, (7.0, 8.0)], 1) is None  # a new point
    memo.keep([[1.0, 2.0]], 1, "w")  # lists can change: not kept
    assert memo.find([[1.0, 2.0]], 1) is None and memo.value is None


@pytest.mark.parametrize("seed", range(6))
def test_many_points_tangent_corners_equal_the_single_query(seed: int) -> None:
    """``seen_many`` (a square root only where the tangency is close) against
    ``Corners.seen_from_point`` (the single query's tangency test) for free points
    anywhere and for points on the corners themselves and next to them."""
    planner, pts = _planner(800 + seed)
    c = planner._corners
    rng = np.random.default_rng(seed)
    near = c.xy[rng.integers(0, len(c.xy), 40)] + rng.normal(0, 1e-6, (40, 2))
    xy = np.concatenate([np.asarray(pts, dtype=np.float64), c.xy[:40], near])
    xy = xy[[c.blocker.point_free(tuple(p)) for p in xy.tolist()]]
    ids, at = planner._graph.seen_many(xy)
    for k, p in enumerate(xy):
        assert ids[at[k] : at[k + 1]].tolist() == c.seen_from_point(p).tolist()
