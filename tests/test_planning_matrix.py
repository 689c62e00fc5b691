"""The intersection planner's many-to-many ``lengths`` in both of its modes (per-destination
trees over the completed visibility graph, and one lazy A* per pair) against the
visibility-graph oracle: seeded maps, map changes with warm caches, moved origins,
unreachable destinations, endpoints inside obstacles, empty inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from uavfleet.assignment.costs import PlannerCosts
from uavfleet.planning import IntersectionPlanner, VisibilityGraphPlanner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points

MODES = {
    "trees": {"graph_min_pairs": 1},
    "per_pair": {"graph_max_vertices": 0},
}


def _same(m_ref: np.ndarray, m: np.ndarray) -> None:
    assert m.shape == m_ref.shape
    assert np.array_equal(np.isinf(m_ref), np.isinf(m)), np.argwhere(np.isinf(m_ref) ^ np.isinf(m))
    fin = np.isfinite(m_ref)
    np.testing.assert_allclose(m[fin], m_ref[fin], rtol=1e-9, atol=0)


def _uses_trees(ip: IntersectionPlanner) -> bool:
    return ip._graph.active


@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize("seed", range(4))
def test_matrix_equals_oracle_on_seeded_maps(mode: str, seed: int) -> None:
    rng = np.random.default_rng(500 + seed)
    n = int(rng.integers(10, 30))
    obs = random_obstacles(n, rng, spacing=45.0)
    ip = IntersectionPlanner(obs, margin_m=2.0, **MODES[mode])
    vg = VisibilityGraphPlanner(obs, margin_m=2.0)
    # random points: some fall inside inflated obstacles (rows / columns of inf)
    pts = random_points(45, rng, map_side(n, 45.0))
    o, d = pts[:12], pts[12:]
    m_ref = vg.lengths(o, d)
    assert np.isinf(m_ref).any() and np.isfinite(m_ref).any()
    _same(m_ref, ip.lengths(o, d))
    assert _uses_trees(ip) is (mode == "trees")
    # next event: origins moved a little, destinations the same (trees reused)
    o2 = [(x + float(rng.normal()) * 3, y + float(rng.normal()) * 3) for x, y in o]
    _same(vg.lengths(o2, d), ip.lengths(o2, d))
    # the matrix agrees with single queries of the same planner
    m = ip.lengths(o2, d)
    for i in range(0, len(o2), 3):
        for j in range(0, len(d), 4):
            assert m[i, j] == pytest.approx(ip.plan(o2[i], d[j]).length, rel=1e-9)


@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize("seed", range(3))
def test_matrix_after_adds_and_removes_equals_fresh_oracle(mode: str, seed: int) -> None:
    rng = np.random.default_rng(600 + seed)
    n = 22
    side = map_side(n, 45.0)
    obs = random_obstacles(n, rng, spacing=45.0)
    ip = IntersectionPlanner({f"o{k}": p for k, p in enumerate(obs)}, margin_m=2.0, **MODES[mode])
    pts = random_points(40, rng, side)
    o, d = pts[:10], pts[10:]
    extra = random_obstacles(5, rng, spacing=45.0 * np.sqrt(n / 5))
    _same(VisibilityGraphPlanner(ip.obstacle_map).lengths(o, d), ip.lengths(o, d))
    removed: set[int] = set()
    for step in range(6):
        if step % 2 == 0:
            ip.add_obstacle(f"pop{step}", extra[step // 2])
        elif step == 3:
            ip.remove_obstacle("pop0")
        else:
            k = int(rng.choice([k for k in range(n) if k not in removed]))
            removed.add(k)
            ip.remove_obstacle(f"o{k}")
        vg = VisibilityGraphPlanner(ip.obstacle_map)
        _same(vg.lengths(o, d), ip.lengths(o, d))
        o = [(x + float(rng.normal()) * 4, y + float(rng.normal()) * 4) for x, y in o]


@pytest.mark.parametrize("mode", sorted(MODES))
def test_matrix_graph_survives_a_change_between_uses(mode: str) -> None:
    """A change right after the graph is completed, before any tree exists, and an
    obstacle that merges with others (vertices die and appear)."""
    rng = np.random.default_rng(7)
    obs = random_obstacles(15, rng, spacing=40.0)
    ip = IntersectionPlanner({f"o{k}": p for k, p in enumerate(obs)}, margin_m=2.0, **MODES[mode])
    pts = random_points(30, rng, map_side(15, 40.0))
    o, d = pts[:8], pts[8:]
    ip.lengths(o, d)
    big = box(20, 20, 110, 35)
    ip.add_obstacle("wall", big)
    _same(VisibilityGraphPlanner(ip.obstacle_map).lengths(o, d), ip.lengths(o, d))
    ip.remove_obstacle("wall")
    ip.remove_obstacle("o3")
    _same(VisibilityGraphPlanner(ip.obstacle_map).lengths(o, d), ip.lengths(o, d))


def _walls() -> list[object]:
    # four walls enclosing [0, 30]^2 without a gap, and one building outside
    return [
        box(-2, -2, 32, 0),
        box(-2, 30, 32, 32),
        box(-2, 0, 0, 30),
        box(30, 0, 32, 30),
        box(-40, 5, -30, 25),
    ]


@pytest.mark.parametrize("mode", sorted(MODES))
def test_unreachable_destinations_and_blocked_endpoints_are_inf(mode: str) -> None:
    ip = IntersectionPlanner(_walls(), margin_m=0.0, **MODES[mode])
    vg = VisibilityGraphPlanner(_walls(), margin_m=0.0)
    origins = [(-50.0, 15.0), (-35.0, 15.0), (15.0, 15.0), (-20.0, 40.0)]  # 2nd: inside
    dests = [(15.0, 5.0), (-20.0, 15.0), (-60.0, 20.0), (31.0, 15.0), (40.0, 15.0)]  # 4th: inside
    m = ip.lengths(origins, dests)
    _same(vg.lengths(origins, dests), m)
    assert np.isinf(m[1]).all()  # origin inside an obstacle
    assert np.isinf(m[:, 3]).all()  # destination inside an obstacle
    assert np.isinf(m[[0, 3], 0]).all()  # pocket destination from outside
    assert np.isinf(m[2, [1, 2, 4]]).all()  # from inside the pocket to outside
    assert m[2, 0] == pytest.approx(10.0)
    assert np.isfinite(m[[0, 3]][:, [1, 2, 4]]).all()
    assert m[0, 4] == pytest.approx(vg.plan((-50.0, 15.0), (40.0, 15.0)).length, rel=1e-9)


@pytest.mark.parametrize("mode", sorted(MODES))
def test_empty_inputs(mode: str) -> None:
    ip = IntersectionPlanner(_walls(), margin_m=1.0, **MODES[mode])
    assert ip.lengths([], [(1.0, 2.0)]).shape == (0, 1)
    assert ip.lengths([(1.0, 2.0), (3.0, 4.0)], []).shape == (2, 0)
    assert ip.lengths([], []).shape == (0, 0)
    empty = IntersectionPlanner((), margin_m=1.0, **MODES[mode])
    m = empty.lengths([(0.0, 0.0)], [(3.0, 4.0), (0.0, 0.0)])
    assert m.tolist() == [[5.0, 0.0]]


def test_default_switches_to_trees_for_large_matrices_only() -> None:
    rng = np.random.default_rng(11)
    obs = random_obstacles(25, rng, spacing=40.0)
    pts = random_points(400, rng, map_side(25, 40.0))
    small = IntersectionPlanner(obs, margin_m=2.0)
    small.lengths(pts[:2], pts[2:6])
    assert not _uses_trees(small)
    big = IntersectionPlanner(obs, margin_m=2.0)
    o, d = pts[:40], pts[40:]
    m = big.lengths(o, d)
    assert _uses_trees(big)
    _same(VisibilityGraphPlanner(obs, margin_m=2.0).lengths(o, d), m)


@pytest.mark.parametrize("mode", sorted(MODES))
def test_edges_blocked_by_a_removed_obstacle_are_free_again(mode: str) -> None:
    """The wall blocks the corner-to-corner segments of two buildings it does not touch;
    once it is removed those segments must be usable again."""
    obs = {"a": box(0, 0, 10, 10), "b": box(0, 40, 10, 50), "c": box(60, 20, 70, 30)}
    ip = IntersectionPlanner(obs, margin_m=0.0, **MODES[mode])
    o = [(5.0, -5.0), (-3.0, 5.0), (13.0, 2.0)]
    d = [(5.0, 55.0), (-4.0, 45.0), (12.0, 48.0), (65.0, 35.0)]
    before = ip.lengths(o, d)
    ip.add_obstacle("wall", box(-30, 20, 40, 30))
    walled = ip.lengths(o, d)
    _same(VisibilityGraphPlanner(ip.obstacle_map).lengths(o, d), walled)
    assert (walled[:, :3] > before[:, :3] + 1.0).all()
    ip.remove_obstacle("wall")
    _same(before, ip.lengths(o, d))


def _seen_oracle(ip: IntersectionPlanner, p: tuple[float, float]) -> set[tuple[float, float]]:
    """Vertices ``p`` sees along a tangent segment, recomputed from scratch (one shapely
    segment test each)."""
    cand = ip._corners.seen_from_point(np.asarray(p, dtype=float))
    return {
        (float(ip._xy[v, 0]), float(ip._xy[v, 1]))
        for v in cand.tolist()
        if ip._corners.blocker.segment_free(p, (float(ip._xy[v, 0]), float(ip._xy[v, 1])))
    }


@pytest.mark.parametrize("seed", range(3))
def test_destination_visibility_cache_is_repaired_on_map_changes(seed: int) -> None:
    """The per-destination visible sets kept across events equal a fresh computation
    after adds (merging with others), removes and re-adds, and the matrices stay equal
    to the oracle's."""
    rng = np.random.default_rng(900 + seed)
    n = 18
    obs = random_obstacles(n, rng, spacing=40.0)
    ip = IntersectionPlanner(
        {f"o{k}": p for k, p in enumerate(obs)}, margin_m=2.0, graph_min_pairs=1
    )
    pts = random_points(36, rng, map_side(n, 40.0))
    o, d = pts[:8], pts[8:]
    ip.lengths(o, d)
    assert ip._graph._pvis
    extra = random_obstacles(3, rng, spacing=40.0 * np.sqrt(n / 3))
    changes = [
        ("add", "p0", extra[0]),
        ("add", "wall", box(10, 10, 120, 25)),
        ("remove", "o2", None),
        ("remove", "wall", None),
        ("add", "p1", extra[1]),
        ("remove", "p0", None),
    ]
    for op, oid, poly in changes:
        if op == "add":
            ip.add_obstacle(oid, poly)
        else:
            ip.remove_obstacle(oid)
        for p in list(ip._graph._pvis)[::3]:
            ids, _ = ip._graph._visible_vertices(np.asarray(p, dtype=float))
            got = {(float(ip._xy[v, 0]), float(ip._xy[v, 1])) for v in ids.tolist()}
            assert got == _seen_oracle(ip, p)
        _same(VisibilityGraphPlanner(ip.obstacle_map).lengths(o, d), ip.lengths(o, d))
        o = [(x + float(rng.normal()) * 4, y + float(rng.normal()) * 4) for x, y in o]


@pytest.mark.parametrize("seed", range(3))
def test_vectorised_segment_test_equals_shapely_per_segment(seed: int) -> None:
    """The disk shortcuts of ``Blocker.segments_free`` (segments through an inscribed disk
    blocked, segments missing the enclosing disk free) agree with shapely's predicate on
    every segment, including ones between corners (touching) and tiny obstacles that
    erode to nothing."""
    from uavfleet.planning._common import Blocker

    rng = np.random.default_rng(950 + seed)
    obs = random_obstacles(20, rng, spacing=35.0)
    ip = IntersectionPlanner(obs, margin_m=2.0)
    polys = [*ip.obstacle_map.polygons, box(-50, -50, -50 + 1e-9, -49)]
    blk = Blocker(ip.obstacle_map.tol)
    blk.rebuild(polys)
    side = map_side(20, 35.0)
    pts = np.asarray(random_points(600, rng, side) + [(-51.0, -49.5)] * 10, dtype=float)
    corners = ip._xy[rng.integers(0, len(ip._xy), 600)]
    a = np.concatenate([pts[:300], corners[:300], pts[300:]])
    b = np.concatenate([pts[300:600], corners[300:], corners[:310] + 1e-7])
    fast = blk.segments_free(a, b)
    slow = [
        blk.segment_free(tuple(p), tuple(q)) for p, q in zip(a.tolist(), b.tolist(), strict=True)
    ]
    assert fast.tolist() == slow
    assert 0 < int(fast.sum()) < len(fast)


@pytest.mark.parametrize("seed", range(6))
def test_compiled_tree_minimum_equals_its_definition(seed: int) -> None:
    """The compiled lazy minimum over the trees (each row tests only its best candidates)
    gives exactly the minimum over every vertex the point sees (all segment-tested with
    shapely), for points anywhere, rows in any order and repeated, trees with inf."""
    rng = np.random.default_rng(1200 + seed)
    n = int(rng.integers(8, 30))
    obs = random_obstacles(n, rng, spacing=40.0)
    ip = IntersectionPlanner(obs, margin_m=2.0, graph_min_pairs=1)
    side = map_side(n, 40.0)
    pts = random_points(60, rng, side)
    ip.lengths(pts[:5], pts[5:])  # completes the graph
    g = ip._graph
    dests = [p for p in pts[20:] if ip._corners.blocker.point_free(p)]
    trees = g.trees_for(dests)
    trees[:, rng.random(trees.shape[1]) < 0.1] = np.inf  # unreachable vertices too
    origins = [np.asarray(p) for p in pts[:20] if ip._corners.blocker.point_free(p)]
    rows = [rng.integers(0, len(dests), int(rng.integers(0, 2 * len(dests)))) for _ in origins]
    fast = g.via_trees_many(origins, trees, rows)
    slow = g.via_trees_reference(origins, trees, rows)
    assert len(fast) == len(slow) == len(origins)
    for f, s in zip(fast, slow, strict=True):
        assert f.tolist() == s.tolist()  # bit for bit: the same sums, the same minimum
    assert any(np.isfinite(f).any() for f in fast)


@pytest.mark.parametrize("seed", range(3))
def test_vectorised_point_checks_equal_the_per_point_ones(seed: int) -> None:
    """``Blocker.points_free`` and ``Regions.locate_many`` (one query for all of a
    matrix's endpoints) equal the per-point checks, pockets and nested walls included,
    points on boundaries too."""
    from uavfleet.planning._common import Regions

    rng = np.random.default_rng(1300 + seed)
    walls = [
        *_walls(),
        box(8, 8, 22, 10),
        box(8, 20, 22, 22),
        box(8, 10, 10, 20),
        box(20, 10, 22, 20),
    ]
    obs = [*walls, *random_obstacles(6, rng, spacing=30.0)]
    ip = IntersectionPlanner(obs, margin_m=0.5)
    polys = list(ip.obstacle_map.local_polygons)
    regions = Regions.of(polys)
    assert regions.holes  # pockets exist
    pts = np.concatenate(
        [
            rng.uniform(-60, 60, (300, 2)),
            np.asarray([(15.0, 15.0), (5.0, 15.0), (-0.5, 15.0), (0.0, 0.0)]),
        ]
    )
    blk = ip._corners.blocker
    assert blk.points_free(pts).tolist() == [blk.point_free(tuple(p)) for p in pts.tolist()]
    assert regions.locate_many(pts).tolist() == [regions.locate(tuple(p)) for p in pts.tolist()]
    assert len(set(regions.locate_many(pts).tolist())) >= 3
    assert blk.points_free(pts[:0]).shape == (0,) and regions.locate_many(pts[:0]).shape == (0,)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_trees_equal_scipy_bit_for_bit(seed: int) -> None:
    """The compiled Dijkstra per destination equals scipy's multi-source Dijkstra over
    the same graph exactly (the same sums, so equal floats), on seeded maps, after an
    obstacle is added (edges blocked, vertices dead and new) and after one is removed,
    with unreachable vertices (a closed pocket) and coincident destinations."""
    rng = np.random.default_rng(1400 + seed)
    n = int(rng.integers(10, 25))
    obs = {f"o{k}": p for k, p in enumerate(random_obstacles(n, rng, spacing=40.0))}
    obs.update({f"w{k}": w for k, w in enumerate(_walls())})
    ip = IntersectionPlanner(obs, margin_m=1.0, graph_min_pairs=1)
    side = map_side(n, 40.0)
    pts = random_points(50, rng, side)
    o, d = pts[:6], [*pts[6:], pts[7], (15.0, 15.0)]
    g = ip._graph
    for step in range(3):
        ip.lengths(o, d)
        free = [p for p in d if ip._corners.blocker.point_free(ip.obstacle_map.to_local(p, "p"))]
        loc = [ip.obstacle_map.to_local(p, "p") for p in free]
        fast = g.trees_for(loc)
        slow = g.trees_reference(loc)
        assert fast.shape == slow.shape
        assert np.array_equal(fast, slow)
        assert np.isinf(fast).any() and np.isfinite(fast).any()
        if step == 0:
            ip.add_obstacle("pop", box(side * 0.3, side * 0.3, side * 0.6, side * 0.4))
        else:
            ip.remove_obstacle(f"o{step}")


@pytest.mark.parametrize("seed", range(5))
def test_trees_repaired_after_popups_equal_fresh_ones(seed: int) -> None:
    """Pop-ups (alone, merging with a building, two between uses) keep the trees and
    repair them: every tree equals scipy's fresh one over the new graph, the matrix equals
    the oracle's; so after a removal (trees dropped if it frees a segment)."""
    rng = np.random.default_rng(1500 + seed)
    n = int(rng.integers(12, 25))
    obs = random_obstacles(n, rng, spacing=40.0)
    ip = IntersectionPlanner(
        {f"o{k}": p for k, p in enumerate(obs)}, margin_m=2.0, graph_min_pairs=1
    )
    side = map_side(n, 40.0)
    pts = random_points(60, rng, side)
    o, d = pts[:10], pts[10:]
    g = ip._graph
    ip.lengths(o, d)
    pops = random_obstacles(6, rng, spacing=side / 3)
    near = obs[int(rng.integers(0, n))]
    cx, cy = np.asarray(near, dtype=float).reshape(-1, 2).mean(axis=0)  # overlaps it: a merge
    merged = box(cx - 3, cy - 3, cx + 12, cy + 12)
    steps: list[list[tuple[str, object]]] = [
        [("p0", pops[0])],
        [("m", merged)],
        [("p1", pops[1]), ("p2", pops[2])],
        [("p3", pops[3])],
    ]
    repaired = 0
    for adds in steps:
        for oid, poly in adds:
            ip.add_obstacle(oid, poly)
        o = [(x + float(rng.normal()) * 4, y + float(rng.normal()) * 4) for x, y in o]
        stale = g._stale
        _same(VisibilityGraphPlanner(ip.obstacle_map).lengths(o, d), ip.lengths(o, d))
        repaired += stale
        loc = list(g._trees)
        fast = g.trees_for(loc)
        slow = g.trees_reference(loc)
        assert np.array_equal(np.isinf(fast), np.isinf(slow))
        fin = np.isfinite(slow)
        np.testing.assert_allclose(fast[fin], slow[fin], rtol=1e-12, atol=0)
    assert repaired == len(steps)  # the trees were kept and repaired every time
    # a removal: dropped when it frees a segment, else repaired like an add
    ip.remove_obstacle("p0")
    _same(VisibilityGraphPlanner(ip.obstacle_map).lengths(o, d), ip.lengths(o, d))
    loc = list(g._trees)
    np.testing.assert_allclose(g.trees_for(loc), g.trees_reference(loc), rtol=1e-12, atol=0)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(6, 20),
    pops=st.lists(st.integers(0, 3), min_size=1, max_size=4),
)
def test_warm_cost_rows_after_popups_equal_a_fresh_computation(
    seed: int, n: int, pops: list[int]
) -> None:
    """Events as a mission asks them: one warm planner (completed graph, kept and repaired
    trees) behind the assigner's cached cost rows, origins moving between events and
    pop-ups (0 to 3 before each event) joining the map; every matrix equals a fresh
    planner's over the same map, pair by pair (the lazy A*), inf pattern included."""
    rng = np.random.default_rng(seed)
    obs = random_obstacles(n, rng, spacing=45.0)
    ip = IntersectionPlanner(
        {f"o{k}": p for k, p in enumerate(obs)}, margin_m=2.0, graph_min_pairs=1
    )
    costs = PlannerCosts(ip)
    side = map_side(n, 45.0)
    pts = random_points(45, rng, side)
    o, d = pts[:10], pts[10:]
    costs.prepare(d, len(o))
    extra = iter(random_obstacles(sum(pops) + 1, rng, spacing=side / 3))
    for event, k in enumerate(pops):
        for q in range(k):
            ip.add_obstacle(f"pop{event}_{q}", next(extra))
        got = costs.costs(o, d)
        fresh = IntersectionPlanner(ip.obstacle_map, graph_max_vertices=0).lengths(o, d)
        _same(fresh, got)
        assert np.array_equal(got, ip.lengths(o, d))  # the cache answers as the planner
        o = [(x + float(rng.normal()) * 4, y + float(rng.normal()) * 4) for x, y in o]
    assert ip._graph.active
