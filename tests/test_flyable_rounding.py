"""The flyable planner's quicker pieces against their plain references, bit for bit: the
corner rounding with less Python (``_rounding.round_fast``) against ``round_polyline`` on
random polylines and poses (short legs, S-bends, merged and dropped corners, waypoints
inside the turning circle included), and the screen's point states against the map's index
(a point the screen calls free or blocked is so for the index). The planner's results with
every quick piece against the planner without any are compared in
``tests/test_flyable_fast_paths.py``."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from uavfleet.planning import IntersectionPlanner
from uavfleet.planning._rounding import round_fast
from uavfleet.planning._verify import FreeScreen, ShapelyVerifier
from uavfleet.planning.flyable import FlyablePlanner, round_polyline
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points

coord = st.floats(-200.0, 200.0, allow_nan=False)


class _Reference(FlyablePlanner):
    """The planner without its quick pieces: shapely checks, every polyline query asked
    (endpoints tested again), the plain rounding, the candidates checked in order."""

    verifier_type = ShapelyVerifier
    quick_screen = False
    fast_rounding = False
    ordered_checks = False


def _same(a, b) -> None:
    (pa, wa), (pb, wb) = a, b
    assert wa == wb
    assert (pa is None) == (pb is None)
    if pa is not None:
        assert pa == pb  # the same floats in every segment
        assert pa.length == pb.length
        assert pa.offsets().tolist() == pb.offsets().tolist()


@settings(max_examples=600, deadline=None)
@given(
    start=st.tuples(coord, coord),
    heading=st.floats(-4.0, 4.0),
    rest=st.lists(st.tuples(coord, coord), min_size=0, max_size=9),
    radius=st.sampled_from([0.5, 3.0, 10.0, 25.0, 80.0]),
    direction=st.sampled_from([1.0, -1.0]),
)
def test_round_fast_is_round_polyline(start, heading, rest, radius, direction) -> None:
    poly = [start, *rest]
    _same(
        round_fast(start, heading, poly, radius, direction),
        round_polyline(start, heading, poly, radius, direction),
    )


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 100_000), direction=st.sampled_from([1.0, -1.0]))
def test_round_fast_on_close_corners(seed: int, direction: float) -> None:
    """Zigzags with legs about one turn radius long (merges, drops, repeated points)."""
    rng = np.random.default_rng(seed)
    radius = float(rng.uniform(1.0, 30.0))
    n = int(rng.integers(2, 12))
    steps = rng.normal(size=(n, 2)) * radius * rng.uniform(0.2, 3.0)
    if n > 3:
        steps[int(rng.integers(1, n))] = 0.0  # a repeated vertex
    pts = np.cumsum(steps, axis=0)
    poly = [(float(x), float(y)) for x, y in pts]
    h = float(rng.uniform(-math.pi, math.pi))
    _same(
        round_fast(poly[0], h, poly, radius, direction),
        round_polyline(poly[0], h, poly, radius, direction),
    )


def test_round_fast_degenerate_routes() -> None:
    for poly in ([(1.0, 2.0)], [(1.0, 2.0), (1.0, 2.0)], [(0.0, 0.0), (0.5, 0.0)]):
        for d in (1.0, -1.0):
            _same(
                round_fast(poly[0], 0.3, poly, 5.0, d), round_polyline(poly[0], 0.3, poly, 5.0, d)
            )


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 100_000), grow=st.sampled_from([0.0, 1.0, 10.0]))
def test_point_states_are_one_sided(seed: int, grow: float) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 20))
    obs = random_obstacles(n, rng)
    side = map_side(n)
    m = IntersectionPlanner(obs, margin_m=2.0 + grow).obstacle_map
    screen = FreeScreen(m.local_polygons, m.origin, m.local_limit_m, m.tol)
    pts = random_points(200, rng, side)
    # on, just inside and just outside the inflated boundaries, where it matters
    for poly in m.polygons[:4]:
        xy = np.asarray(poly.exterior.coords)
        mid = 0.5 * (xy[:-1] + xy[1:])
        c = np.asarray(poly.centroid.coords[0])
        for q in (*xy[:6], *mid[:6]):
            for f in (0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-3, 0.1, -1e-9, -1e-4, -0.1):
                p = q + f * (c - q) / max(np.hypot(*(c - q)), 1e-12)
                pts.append((float(p[0]), float(p[1])))
    states = screen.states(pts)
    free = m.index.are_free(pts)
    assert np.all(free[states == 1])
    assert not np.any(free[states == 0])
    assert all(bool(screen.clearly_free(p)) == (s == 1) for p, s in zip(pts, states, strict=True))
    assert (states == 0).any() and (states == 1).any()
    assert [screen.state(p) for p in pts] == states.tolist()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 100_000), exhaustive=st.booleans())
def test_plans_near_walls_equal_the_reference(seed: int, exhaustive: bool) -> None:
    """Poses and goals just outside the margin of an obstacle (inside the wider inflations,
    where the routes follow the margin's polyline out: the shared samples, the endpoints
    passed as free) and the run-outs: every field as the planner without quick pieces."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 20))
    obs = random_obstacles(n, rng)
    radius = float(rng.uniform(3.0, 20.0))
    margin = float(rng.choice([1.0, 2.0]))
    fast = FlyablePlanner(obs, margin_m=margin, turn_radius_m=radius, exhaustive=exhaustive)
    ref = _Reference(obs, margin_m=margin, turn_radius_m=radius, exhaustive=exhaustive)
    near = []
    for ring in obs[:6]:
        shell = Polygon(ring).buffer(margin + float(rng.uniform(0.01, 1.5) * radius))
        xy = np.asarray(shell.exterior.coords)
        near += [(float(x), float(y)) for x, y in xy[rng.integers(0, len(xy) - 1, size=2)]]
    side = map_side(n)
    for k in range(0, len(near) - 1, 2):
        h = float(rng.uniform(-math.pi, math.pi))
        far = random_points(1, rng, side)[0]
        for s, g in ((near[k], near[k + 1]), (near[k], far), (far, near[k + 1])):
            a, b = fast.plan(s, h, g), ref.plan(s, h, g)
            assert a.status is b.status and a.path == b.path
            assert (a.length, a.lower_bound, a.variant, a.reason, a.candidates) == (
                b.length, b.lower_bound, b.variant, b.reason, b.candidates,
            )  # fmt: skip
            assert a.clearance_m == b.clearance_m or not a.ok
