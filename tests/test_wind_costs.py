"""Time costs in a steady wind: the directed-weight visibility graph against a brute force
over the full visibility graph, the assignment's oracle in still-air metres, and the
simulator's choice of oracle."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
from shapely.geometry import LineString
from shapely.geometry import Point as ShPoint
from shapely.ops import unary_union
from shapely.prepared import prep

from uavfleet.assignment.costs import PlannerCosts
from uavfleet.assignment.wind_costs import WindTimeCosts, reference_airspeed
from uavfleet.environment import EnvironmentConfig, WindConfig
from uavfleet.planning.random_maps import random_obstacles
from uavfleet.planning.visibility_graph import VisibilityGraphPlanner
from uavfleet.planning.wind import WindTimePlanner, path_time_s, travel_times
from uavfleet.sim.components import build
from uavfleet.sim.flyable_costs import FlyableCosts
from uavfleet.world import Scenario, Task, UAVSpec


def time_of(a: tuple[float, float], b: tuple[float, float], v: float, w: tuple[float, float]):
    """Flight time from ``a`` to ``b``: the root of ``|d - W t| = V t`` (independent of the
    ground-speed form the planner uses)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    dw = dx * w[0] + dy * w[1]
    k = v * v - (w[0] ** 2 + w[1] ** 2)
    return (-dw + math.sqrt(dw * dw + k * (dx * dx + dy * dy))) / k


def brute_force(polys, pts, v, w):
    """Least times between ``pts`` over the *full* visibility graph (every pair of free
    vertices and endpoints that see each other), Dijkstra in plain Python."""
    body = prep(unary_union([p.buffer(-1e-6, join_style=2) for p in polys]))
    verts = [
        (float(x), float(y))
        for p in polys
        for x, y in list(p.exterior.coords)[:-1]
        if not body.contains(ShPoint(x, y))
    ]
    nodes = list(pts) + verts
    n = len(nodes)
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if body.intersects(LineString([nodes[i], nodes[j]])):
                continue
            adj[i].append((j, time_of(nodes[i], nodes[j], v, w)))
            adj[j].append((i, time_of(nodes[j], nodes[i], v, w)))
    out = np.full((len(pts), len(pts)), math.inf)
    for s in range(len(pts)):
        if body.contains(ShPoint(pts[s])):
            continue
        dist = [math.inf] * n
        dist[s] = 0.0
        heap = [(0.0, s)]
        while heap:
            d, i = heapq.heappop(heap)
            if d > dist[i]:
                continue
            for j, c in adj[i]:
                if d + c < dist[j]:
                    dist[j] = d + c
                    heapq.heappush(heap, (d + c, j))
        out[s] = dist[: len(pts)]
    return out


@pytest.mark.parametrize("seed", range(8))
def test_time_shortest_paths_equal_the_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    obs = random_obstacles(6, rng, spacing=50.0)
    v = float(rng.uniform(2.0, 20.0))
    ang, ws = rng.uniform(0, 2 * math.pi), rng.uniform(0.0, 0.85) * v
    wind = (ws * math.cos(ang), ws * math.sin(ang))
    wt = WindTimePlanner(obs, 2.0, airspeed_mps=v, wind=wind)
    om = wt.obstacle_map
    side = 50.0 * math.sqrt(6)
    pts = [(float(x), float(y)) for x, y in rng.uniform(-10, side + 10, size=(6, 2))]
    got = wt.times(pts, pts)
    want = brute_force(list(om.local_polygons), [om.to_local(p, "p") for p in pts], v, wind)
    assert np.array_equal(np.isfinite(got), np.isfinite(want))
    fin = np.isfinite(want)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-9, atol=1e-9)
    # asymmetric where the wind blows, and the path plan() returns takes that time
    for i, j in zip(*np.nonzero(fin & ~np.eye(len(pts), dtype=bool)), strict=True):
        res = wt.plan(pts[i], pts[j])
        assert res.ok
        assert wt.path_time(res.path) == pytest.approx(got[i, j], rel=1e-9)
        break


def test_without_wind_times_are_lengths_over_airspeed():
    rng = np.random.default_rng(7)
    obs = random_obstacles(10, rng)
    pts = [tuple(p) for p in rng.uniform(0, 190, size=(7, 2))]
    vg = VisibilityGraphPlanner(obs, 2.0)
    wt = WindTimePlanner(obs, 2.0, airspeed_mps=8.0, wind=(0.0, 0.0))
    lengths, times = vg.lengths(pts, pts), wt.times(pts, pts)
    fin = np.isfinite(lengths)
    assert np.array_equal(fin, np.isfinite(times))
    np.testing.assert_allclose(8.0 * times[fin], lengths[fin], rtol=1e-12, atol=1e-9)


def test_upwind_costs_more_than_downwind():
    t = travel_times(np.array([[100.0, 0.0], [-100.0, 0.0], [0.0, 100.0]]), 10.0, (4.0, 0.0))
    assert t[0] == pytest.approx(100 / 14)
    assert t[1] == pytest.approx(100 / 6)
    assert t[2] == pytest.approx(100 / math.sqrt(100 - 16))
    assert path_time_s([(0, 0), (100, 0), (0, 0)], 10.0, (4.0, 0.0)) == pytest.approx(t[0] + t[1])


def test_a_wind_faster_than_the_vehicle_is_refused():
    with pytest.raises(Exception, match="wind"):
        WindTimePlanner([], 2.0, airspeed_mps=5.0, wind=(6.0, 0.0))


def _scenario(env: EnvironmentConfig) -> Scenario:
    uavs = (
        UAVSpec("a", (0.0, 0.0), 0.0, 15.0),
        UAVSpec("b", (0.0, 50.0), 0.0, 12.0),
    )
    return Scenario(
        name="w",
        margin_m=2.0,
        obstacles=(),
        uavs=uavs,
        tasks=(Task("t", (60.0, 0.0)),),
        environment=env,
    )


def test_the_simulator_prices_time_in_a_steady_wind_and_lengths_otherwise():
    # without a steady wind: the planner's lengths (under the fixed-wings' turn correction)
    calm = build(_scenario(EnvironmentConfig()), seed=1).costs
    assert isinstance(calm, FlyableCosts) and type(calm.base) is PlannerCosts
    gusts = build(_scenario(EnvironmentConfig(wind=WindConfig(gust_mps=1.0))), seed=1).costs
    assert isinstance(gusts, FlyableCosts) and type(gusts.base) is PlannerCosts
    env = EnvironmentConfig(wind=WindConfig(speed_mps=4.0, from_deg=270.0))  # toward +x
    s = _scenario(env)
    c = build(s, seed=1).costs
    assert isinstance(c, WindTimeCosts)
    assert reference_airspeed(s) == 12.0
    got = c.costs([(0.0, 0.0), (120.0, 0.0)], [(60.0, 0.0)])
    # still-air metres: 60 m downwind at 16 m/s, upwind at 8 m/s, priced at 12 m/s
    assert got[0, 0] == pytest.approx(12.0 * 60.0 / 16.0)
    assert got[1, 0] == pytest.approx(12.0 * 60.0 / 8.0)
