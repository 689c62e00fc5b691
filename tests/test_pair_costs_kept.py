"""``PlannerCosts.pair_costs`` keeps what its asks add in its own array and saves it to the
cache at the next query: a later query on the same points asks the planner nothing and
gets the same numbers as a fresh oracle's whole matrix; after a map change nothing of the
old asks is saved (the new map's lengths are planned again). Real planner, seeded maps."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import box

from uavfleet.assignment.costs import PlannerCosts
from uavfleet.planning import IntersectionPlanner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points
from uavfleet.world import Point


def _setup(seed: int) -> tuple[IntersectionPlanner, list[Point], list[Point]]:
    rng = np.random.default_rng(seed)
    obs = {f"o{k}": p for k, p in enumerate(random_obstacles(30, rng, spacing=35.0))}
    planner = IntersectionPlanner(obs, margin_m=2.0, graph_min_pairs=1)
    pts = random_points(30, rng, map_side(30, 35.0))
    origins = pts[:10] + pts[:2]  # two origins twice
    return planner, origins, pts[10:]


@pytest.mark.parametrize("seed", range(4))
def test_asked_pairs_are_kept_for_the_next_query(seed: int) -> None:
    planner, origins, dests = _setup(seed)
    costs = PlannerCosts(planner)
    twin = IntersectionPlanner(planner.obstacle_map.copy(), graph_min_pairs=1)
    whole = PlannerCosts(twin).costs(origins, dests)
    rng = np.random.default_rng(seed)
    ask = costs.pair_costs(origins, dests)
    asked = np.zeros(whole.shape, dtype=bool)
    for _ in range(3):
        mask = rng.uniform(size=whole.shape) < 0.3
        got = ask(mask)
        assert np.array_equal(got[mask], whole[mask])
        asked |= mask
    before = costs.queries
    again = costs.pair_costs(origins, dests)(asked)  # the same pairs: all kept
    assert costs.queries == before
    assert np.array_equal(again[asked], whole[asked])
    assert np.array_equal(costs.costs(origins, dests), whole)


def test_a_map_change_drops_what_the_asks_added() -> None:
    planner, origins, dests = _setup(7)
    costs = PlannerCosts(planner)
    ask = costs.pair_costs(origins, dests)
    ask(np.ones((len(origins), len(dests)), dtype=bool))
    planner.obstacle_map.add("late", box(-5.0, -5.0, 5.0, 5.0))
    planner.refresh()
    fresh = PlannerCosts(IntersectionPlanner(planner.obstacle_map.copy(), graph_min_pairs=1))
    assert np.array_equal(costs.costs(origins, dests), fresh.costs(origins, dests))
