"""The free screen's "clearly blocked" line test, which lets the flyable planner's polyline
queries skip the polyline planner's own straight-line test: one-sided against that test
(a line it calls blocked is blocked for the planner's blocker) on random maps, lines
through, along, grazing and beside the inflated polygons included; not vacuous (it finds
most lines that cross an obstacle); and a planner told ``line_blocked`` answers as one not
told."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.planning import IntersectionPlanner
from uavfleet.planning._verify import FreeScreen
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points


def _lines(m, rng, side, n):
    pts = random_points(2 * n, rng, side)
    out = list(zip(pts[::2], pts[1::2], strict=True))
    # along, just inside and just outside the inflated edges, and through the vertices
    for poly in m.polygons[:5]:
        xy = np.asarray(poly.exterior.coords)
        c = np.asarray(poly.centroid.coords[0])
        for k in range(min(6, len(xy) - 1)):
            a, b = xy[k], xy[k + 1]
            for f in (0.0, 1e-9, 1e-7, 1e-6, 1e-3, -1e-9, -1e-6, -1e-3):
                da = f * (c - a) / max(np.hypot(*(c - a)), 1e-12)
                db = f * (c - b) / max(np.hypot(*(c - b)), 1e-12)
                out.append((tuple(map(float, a + da)), tuple(map(float, b + db))))
            far = xy[(k + len(xy) // 2) % (len(xy) - 1)]
            out.append((tuple(map(float, a)), tuple(map(float, far))))  # a chord
            out.append((tuple(map(float, 2 * a - c)), tuple(map(float, 2 * b - c))))
    return out


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 100_000), grow=st.sampled_from([0.0, 1.0, 10.0]))
def test_clearly_blocked_lines_are_blocked_for_the_planner(seed: int, grow: float) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 20))
    obs = random_obstacles(n, rng)
    side = map_side(n)
    planner = IntersectionPlanner(obs, margin_m=2.0 + grow)
    m = planner.obstacle_map
    screen = FreeScreen(m.local_polygons, m.origin, m.local_limit_m, m.tol)
    planner.plan(*random_points(2, rng, side))  # the planner's caches in sync with the map
    blocker = planner._corners.blocker
    found = crossing = 0  # among the random lines (the first 150)
    for k, (a, b) in enumerate(_lines(m, rng, side, 150)):
        la, lb = m.to_local(a, "a"), m.to_local(b, "b")
        free = blocker.segment_free(la, lb)
        hit = screen.clearly_blocked(a, b)
        if hit:
            assert not free, (a, b)
            assert not screen.clearly_free(a, b)
        if k < 150 and not free:
            crossing += 1
            found += hit
    assert found >= 0.8 * crossing  # most random lines that cross an obstacle are found


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_a_planner_told_the_line_is_blocked_answers_the_same(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 25))
    obs = random_obstacles(n, rng)
    side = map_side(n)
    planner = IntersectionPlanner(obs, margin_m=float(rng.choice([1.0, 3.0])))
    m = planner.obstacle_map
    screen = FreeScreen(m.local_polygons, m.origin, m.local_limit_m, m.tol)
    pts = random_points(40, rng, side)
    told = 0
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        if not screen.clearly_blocked(a, b):
            continue
        told += 1
        want = planner.plan(a, b)
        got = planner.plan(a, b, line_blocked=True)
        assert (got.status, got.path, got.length) == (want.status, want.path, want.length)
    assert told or n < 10  # lines across a map of many obstacles cross some


def test_plain_and_degenerate_lines() -> None:
    sq = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    m = IntersectionPlanner([sq], margin_m=1.0).obstacle_map
    screen = FreeScreen(m.local_polygons, m.origin, m.local_limit_m, m.tol)
    assert screen.clearly_blocked((-5.0, 5.0), (15.0, 5.0))  # through the square
    assert screen.clearly_blocked((5.0, 5.0), (5.0, 5.0))  # a point deep inside
    assert not screen.clearly_blocked((-5.0, -5.0), (15.0, -5.0))  # beside it
    assert not screen.clearly_blocked((-1.0 - 1e-12, -5.0), (-1.0 - 1e-12, 15.0))  # grazing
    empty = FreeScreen([], (0.0, 0.0), 1e6)
    assert not empty.clearly_blocked((0.0, 0.0), (1.0, math.pi))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 100_000), grow=st.sampled_from([0.0, 1.0, 10.0]))
def test_route_is_the_three_tests_in_one_call(seed: int, grow: float) -> None:
    """``FreeScreen.route``: the states of both ends and what the line is, as the
    separate tests say, beyond the map's local range and on an empty map too."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 15))
    obs = random_obstacles(n, rng)
    side = map_side(n)
    m = IntersectionPlanner(obs, margin_m=2.0 + grow).obstacle_map
    screens = [
        FreeScreen(m.local_polygons, m.origin, m.local_limit_m, m.tol),
        FreeScreen(m.local_polygons, m.origin, 0.5 * side, m.tol),  # some ends out of range
        FreeScreen([], m.origin, 0.5 * side),
    ]
    for screen in screens:
        for a, b in _lines(m, rng, side, 60):
            line = 1 if screen.clearly_free(a, b) else 0 if screen.clearly_blocked(a, b) else -1
            assert screen.route(a, b) == (screen.state(a), screen.state(b), line)
