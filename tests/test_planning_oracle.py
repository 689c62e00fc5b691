"""Oracle tests: the intersection planner against the visibility graph, and the visibility
graph against a brute-force all-vertices, all-pairs visibility graph with Floyd-Warshall."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import shapely.affinity
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import floyd_warshall

from uavfleet.geometry import ObstacleMap
from uavfleet.planning import IntersectionPlanner, PlanStatus, VisibilityGraphPlanner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points


def _free_pairs(m: ObstacleMap, pts: list) -> list[tuple]:
    free = [p for p in pts if m.index.is_free(p)]
    return list(zip(free[::2], free[1::2], strict=False))


def brute_force_length(m: ObstacleMap, a: tuple, b: tuple) -> float:
    """Every ring vertex of every inflated polygon plus both ends; every pair tested with
    the geometry core's index; Floyd-Warshall. O(V^3), obviously correct."""
    verts = [a, b]
    for p in m.polygons:
        for ring in [p.exterior, *p.interiors]:
            verts.extend(tuple(c) for c in list(ring.coords)[:-1])
    xy = np.asarray(verts, dtype=float)
    n = len(xy)
    i, j = np.triu_indices(n, k=1)
    free = m.index.segments_free(xy[i], xy[j])
    w = np.full((n, n), np.inf)
    d = np.hypot(*(xy[j] - xy[i]).T)
    w[i[free], j[free]] = d[free]
    w[j[free], i[free]] = d[free]
    np.fill_diagonal(w, 0.0)
    return float(floyd_warshall(w, directed=False)[0, 1])


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("margin", [0.0, 2.0])
def test_intersection_equals_visibility_graph(seed: int, margin: float) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(8, 30))
    obs = random_obstacles(n, rng, spacing=45.0)
    vg = VisibilityGraphPlanner(obs, margin_m=margin)
    ip = IntersectionPlanner(obs, margin_m=margin)
    pairs = _free_pairs(vg.obstacle_map, random_points(80, rng, map_side(n, 45.0)))
    for a, b in pairs:
        r1, r2 = vg.plan(a, b), ip.plan(a, b)
        assert r1.status is r2.status, (a, b)
        if r1.ok:
            assert r2.length == pytest.approx(r1.length, rel=1e-9), (a, b)
    # warm caches answer the same
    for a, b in pairs[:10]:
        assert ip.plan(b, a).length == pytest.approx(vg.plan(a, b).length, rel=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_lengths_matrix_equals_oracle(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    obs = random_obstacles(20, rng, spacing=45.0)
    vg = VisibilityGraphPlanner(obs, margin_m=2.0)
    ip = IntersectionPlanner(obs, margin_m=2.0)
    pts = random_points(20, rng, map_side(20, 45.0))
    o, d = pts[:7], pts[7:]
    m1, m2 = vg.lengths(o, d), ip.lengths(o, d)
    assert np.array_equal(np.isinf(m1), np.isinf(m2))
    fin = np.isfinite(m1)
    np.testing.assert_allclose(m2[fin], m1[fin], rtol=1e-9)
    for i in range(len(o)):
        for j in range(len(d)):
            assert m2[i, j] == pytest.approx(ip.plan(o[i], d[j]).length, rel=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_visibility_graph_equals_brute_force(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    obs = random_obstacles(6, rng, spacing=35.0)
    for margin in (0.0, 1.0):
        vg = VisibilityGraphPlanner(obs, margin_m=margin)
        for a, b in _free_pairs(vg.obstacle_map, random_points(16, rng, map_side(6, 35.0))):
            bf = brute_force_length(vg.obstacle_map, a, b)
            r = vg.plan(a, b)
            if np.isinf(bf):
                assert r.status is PlanStatus.NO_PATH
            else:
                assert r.length == pytest.approx(bf, rel=1e-9), (a, b)


@pytest.mark.parametrize("seed", range(3))
def test_incremental_map_changes_match_a_fresh_oracle(seed: int) -> None:
    """Adds and removes with warm caches in between: the repaired planner must answer as
    a visibility graph built from scratch on the changed map."""
    rng = np.random.default_rng(300 + seed)
    n = 25
    side = map_side(n, 45.0)
    obs = random_obstacles(n, rng, spacing=45.0)
    ip = IntersectionPlanner({f"o{k}": p for k, p in enumerate(obs)}, margin_m=2.0)
    pts = random_points(40, rng, side)
    extra = random_obstacles(6, rng, spacing=45.0 * np.sqrt(n / 6))
    for step in range(6):
        if step % 2 == 0:
            ip.add_obstacle(f"pop{step}", extra[step])
        else:
            ip.remove_obstacle(f"o{int(rng.integers(0, n))}" if step != 3 else "pop0")
        vg = VisibilityGraphPlanner(ip.obstacle_map)
        for a, b in _free_pairs(ip.obstacle_map, pts):
            r1, r2 = vg.plan(a, b), ip.plan(a, b)
            assert r1.status is r2.status, (step, a, b)
            if r1.ok:
                assert r2.length == pytest.approx(r1.length, rel=1e-9), (step, a, b)


rects = st.tuples(
    st.floats(0, 80), st.floats(0, 80), st.floats(2, 25), st.floats(2, 25), st.floats(0, 3.2)
)


def _rect(cx: float, cy: float, w: float, h: float, a: float) -> list[tuple[float, float]]:
    box = shapely.box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
    rot = shapely.affinity.rotate(box, a, use_radians=True)
    return list(rot.exterior.coords)[:-1]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(rects, min_size=1, max_size=8),
    st.tuples(st.floats(-10, 90), st.floats(-10, 90)),
    st.tuples(st.floats(-10, 90), st.floats(-10, 90)),
    st.sampled_from([0.0, 1.5]),
)
def test_property_intersection_matches_oracle_and_is_symmetric(
    boxes: list, a: tuple, b: tuple, margin: float
) -> None:
    obs = [_rect(*r) for r in boxes]
    vg = VisibilityGraphPlanner(obs, margin_m=margin)
    ip = IntersectionPlanner(obs, margin_m=margin)
    r1, r2, r3 = vg.plan(a, b), ip.plan(a, b), ip.plan(b, a)
    assert r1.status is r2.status
    if r1.ok:
        assert r2.length == pytest.approx(r1.length, rel=1e-9, abs=1e-9)
        assert r3.length == pytest.approx(r2.length, rel=1e-9, abs=1e-9)
        p = np.asarray(r2.path)
        assert vg.obstacle_map.index.segments_free(p[:-1], p[1:]).all()
