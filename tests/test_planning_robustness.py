"""Robustness cases of the planning issue, each a test, over every registered planner."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

import uavfleet.planning  # noqa: F401
from uavfleet.planning import PLANNERS, Planner, PlanStatus, make_planner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points

NAMES = PLANNERS.names()
SQ = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]


def box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def check(p: Planner, a: tuple, b: tuple) -> float:
    r = p.plan(a, b)
    assert r.status is PlanStatus.EXACT, r.status
    assert r.path[0] == a and r.path[-1] == b
    pts = np.asarray(r.path)
    assert p.obstacle_map.index.segments_free(pts[:-1], pts[1:]).all()
    return r.length


@pytest.fixture(params=NAMES)
def name(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def test_empty_map_is_a_straight_line(name: str) -> None:
    p = make_planner(name, [], margin_m=2.0)
    r = p.plan((0, 0), (3, 4))
    assert r.path == ((0.0, 0.0), (3.0, 4.0)) and r.length == 5.0
    assert p.lengths([(0, 0)], [(3, 4), (0, 0)]).tolist() == [[5.0, 0.0]]


def test_start_equal_to_goal(name: str) -> None:
    p = make_planner(name, [SQ], margin_m=0.0)
    r = p.plan((-1.0, -1.0), (-1.0, -1.0))
    assert r.status is PlanStatus.EXACT and r.length == 0.0
    assert r.path[0] == r.path[-1] == (-1.0, -1.0)


def test_square_detour_is_exact(name: str) -> None:
    p = make_planner(name, [SQ], margin_m=0.0)
    assert check(p, (-5.0, 5.0), (15.0, 5.0)) == pytest.approx(2 * math.hypot(5, 5) + 10)


def test_touching_polygons_merge_and_block(name: str) -> None:
    # two squares sharing an edge: no passage between them
    p = make_planner(name, [SQ, box(10, 0, 20, 10)], margin_m=0.0)
    assert check(p, (15.0, -5.0), (15.0, 15.0)) == pytest.approx(10 + 2 * math.hypot(5, 5))
    assert check(p, (5.0, -5.0), (15.0, 15.0)) == pytest.approx(
        10 + math.hypot(15, 5) + math.hypot(5, 5)
    )


def test_corner_touching_polygons_block_passing_the_touch_point(name: str) -> None:
    # a point contact blocks passage (the safe convention): the diagonal through the
    # shared corner and a query off that diagonal both go around
    p = make_planner(name, [SQ, box(10, 10, 20, 20)], margin_m=0.0)
    for (a, b), want in ((((20.0, 0.0), (0.0, 20.0)), 40.0), (((20.0, 1.0), (1.0, 20.0)), 38.0)):
        got = check(p, a, b)
        if getattr(type(p), "shortest", True):
            assert got == pytest.approx(want)
        else:  # the paper's Algorithm 1: around as well, maybe the longer way
            assert got >= want * (1 - 1e-9)


def test_overlapping_polygons(name: str) -> None:
    p = make_planner(name, [SQ, box(5, 5, 15, 15)], margin_m=0.0)
    a, b = (-1.0, 12.0), (12.0, -1.0)
    # the union's corner (0, 0) is the only bend (a non-shortest planner: no shorter)
    best = math.dist(a, (0, 0)) + math.dist((0, 0), b)
    if getattr(type(p), "shortest", True):
        assert check(p, a, b) == pytest.approx(best)
    else:
        assert check(p, a, b) >= best - 1e-9


@pytest.mark.parametrize(
    "start", [(10.0, 5.0), (10.0, 10.0), (0.0, 0.0), (5.0, 0.0)], ids=["edge", "v1", "v0", "e2"]
)
def test_start_or_goal_on_edge_or_vertex(name: str, start: tuple) -> None:
    p = make_planner(name, [SQ], margin_m=0.0)
    goal = (-5.0, 5.0)
    vg = make_planner("visibility_graph", [SQ], margin_m=0.0)
    expect = vg.plan(start, goal).length
    assert check(p, start, goal) == pytest.approx(expect, rel=1e-9)
    assert check(p, goal, start) == pytest.approx(expect, rel=1e-9)
    # analytic: on (10, 5) go around (0, 10) or (0, 0) via (10, 10)
    if start == (10.0, 5.0):
        assert expect == pytest.approx(5 + 10 + math.hypot(5, 5))


def test_collinear_grazing_along_edges_and_vertices(name: str) -> None:
    boxes = [box(0, 0, 10, 10), box(20, 5, 30, 10), box(40, 0, 50, 10)]
    p = make_planner(name, boxes, margin_m=0.0)
    # the line y = 10 runs along all three top edges: free, straight
    assert check(p, (-10.0, 10.0), (60.0, 10.0)) == pytest.approx(70.0)
    # vertex to vertex along the same line
    assert check(p, (0.0, 10.0), (30.0, 10.0)) == pytest.approx(30.0)
    # the diagonal y = x grazes the corner (10, 10) of one box from above and the corner
    # (20, 20) of another from below: free and straight
    q = make_planner(name, [box(10, 0, 20, 10), box(0, 20, 20, 30)], margin_m=0.0)
    assert check(q, (0.0, 0.0), (30.0, 30.0)) == pytest.approx(math.hypot(30, 30))
    assert check(q, (10.0, 10.0), (20.0, 20.0)) == pytest.approx(math.hypot(10, 10))


def test_redundant_vertices_change_nothing(name: str) -> None:
    clean = make_planner(name, [SQ], margin_m=0.0)
    noisy_sq = [(0, 0), (5, 0), (5, 0), (10, 0), (10, 3), (10, 10), (4, 10), (0, 10), (0, 10)]
    noisy = make_planner(name, [noisy_sq], margin_m=0.0)
    for a, b in [((-5, 5), (15, 5)), ((5, -3), (5, 13)), ((-2, -2), (12, 12))]:
        assert check(noisy, a, b) == pytest.approx(check(clean, a, b), rel=1e-12)


def test_start_or_goal_inside_is_a_status(name: str) -> None:
    p = make_planner(name, [SQ], margin_m=2.0)
    assert p.plan((5, 5), (20, 20)).status is PlanStatus.INVALID_START
    assert p.plan((20, 20), (5, 5)).status is PlanStatus.INVALID_GOAL
    # inside the margin but outside the raw polygon: still invalid
    assert p.plan((11.0, 5.0), (20, 20)).status is PlanStatus.INVALID_START
    assert np.isinf(p.lengths([(5, 5)], [(20, 20)])).all()


def _ring_with_pocket() -> list[list[tuple[float, float]]]:
    # four walls enclosing [0, 30]^2 without a gap
    return [box(-2, -2, 32, 0), box(-2, 30, 32, 32), box(-2, 0, 0, 30), box(30, 0, 32, 30)]


def test_enclosed_goal_is_no_path_quickly(name: str) -> None:
    p = make_planner(name, _ring_with_pocket(), margin_m=0.0)
    r = p.plan((-20.0, 15.0), (15.0, 15.0))
    assert r.status is PlanStatus.NO_PATH and r.expanded == 0
    assert p.plan((15.0, 15.0), (-20.0, 15.0)).status is PlanStatus.NO_PATH
    # both inside the pocket: fine, around an inner obstacle
    p.add_obstacle("inner", box(10, 10, 20, 20))
    assert check(p, (5.0, 15.0), (25.0, 15.0)) == pytest.approx(10 + 2 * math.hypot(5, 5))
    assert np.isinf(p.lengths([(-20.0, 15.0)], [(15.0, 5.0)])).all()


def test_polygon_with_a_hole_as_given(name: str) -> None:
    donut = Polygon(box(0, 0, 40, 40), [box(10, 10, 30, 30)])
    p = make_planner(name, [donut], margin_m=0.0)
    assert p.plan((-5.0, 5.0), (20.0, 20.0)).status is PlanStatus.NO_PATH
    assert check(p, (12.0, 12.0), (28.0, 28.0)) == pytest.approx(math.hypot(16, 16))


def test_u_shaped_pocket(name: str) -> None:
    # U open to the top; start deep inside, goal straight below the base
    u = [(0, 0), (30, 0), (30, 30), (25, 30), (25, 5), (5, 5), (5, 30), (0, 30)]
    p = make_planner(name, [u], margin_m=0.0)
    a, b = (15.0, 10.0), (15.0, -10.0)
    expect = math.dist(a, (5, 30)) + 5 + 30 + math.dist((0, 0), b)
    assert check(p, a, b) == pytest.approx(expect, rel=1e-9)
    assert check(p, b, a) == pytest.approx(expect, rel=1e-9)


def test_one_micrometre_gap_is_passable(name: str) -> None:
    gap = 1e-6
    p = make_planner(name, [box(0, 0, 10, 10), box(10 + gap, 0, 20, 10)], margin_m=0.0)
    x = 10 + gap / 2
    assert check(p, (x, -5.0), (x, 15.0)) == pytest.approx(20.0)
    # with a margin the gap closes
    q = make_planner(name, [box(0, 0, 10, 10), box(10 + gap, 0, 20, 10)], margin_m=0.5)
    assert q.plan((x, -5.0), (x, 15.0)).length > 20.0 + 1.0


def test_utm_size_coordinates(name: str) -> None:
    rng = np.random.default_rng(11)
    obs = random_obstacles(12, rng)
    pts = random_points(20, rng, map_side(12))
    ox, oy = 500_000.0, 5_000_000.0
    shifted = [[(x + ox, y + oy) for x, y in o] for o in obs]
    p0 = make_planner(name, obs, margin_m=2.0)
    p1 = make_planner(name, shifted, margin_m=2.0)
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        r0 = p0.plan(a, b)
        r1 = p1.plan((a[0] + ox, a[1] + oy), (b[0] + ox, b[1] + oy))
        assert r0.status is r1.status
        if r0.ok:
            assert r1.length == pytest.approx(r0.length, rel=1e-9)


def test_margin_keeps_distance_from_original_polygons(name: str) -> None:
    rng = np.random.default_rng(5)
    obs = random_obstacles(15, rng)
    margin = 2.0
    p = make_planner(name, obs, margin_m=margin)
    raws = [Polygon(o) for o in obs]
    pts = random_points(30, rng, map_side(15))
    n_checked = 0
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        r = p.plan(a, b)
        if not r.ok:
            continue
        line = LineString(r.path)
        # endpoints are free (outside the margin); sample the whole polyline densely
        for t in np.linspace(0.0, 1.0, 400):
            q = line.interpolate(float(t), normalized=True)
            assert min(rp.distance(q) for rp in raws) >= margin - 1e-6
        n_checked += 1
    assert n_checked >= 8
