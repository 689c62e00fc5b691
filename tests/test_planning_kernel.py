"""The intersection planner's compiled kernels against slow references: the grid segment
test against shapely's predicate (the Blocker), the banded candidate scan against the
full scan, and the compiled search against the visibility-graph oracle on larger maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavfleet.geometry import ObstacleMap
from uavfleet.planning import IntersectionPlanner, PlanStatus, VisibilityGraphPlanner, _lazy
from uavfleet.planning import _kernel as kern
from uavfleet.planning._common import ANGLE_EPS
from uavfleet.planning._corners import Corners
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points


def _corners(n: int, seed: int) -> Corners:
    """The corner table and segment grid of a seeded map (2 m margin)."""
    rng = np.random.default_rng(seed)
    m = ObstacleMap({f"o{k}": o for k, o in enumerate(random_obstacles(n, rng))}, margin=2.0)
    c = Corners(m.tol)
    c.sync(list(m.local_polygons))
    return c


@pytest.mark.parametrize("seed", range(3))
def test_grid_segment_test_equals_shapely(seed: int) -> None:
    """Free points and corners, long and short segments, axis-parallel ones, corners to
    their ring neighbours (along an edge) and to themselves: the same answer as the
    Blocker's shapely predicate on every one."""
    c = _corners(60, 10 + seed)
    rng = np.random.default_rng(seed)
    side = map_side(60)
    pts = np.asarray(random_points(800, rng, side * 1.1), dtype=float) - 0.05 * side
    pts = pts[[c.blocker.point_free((float(x), float(y))) for x, y in pts]]
    corners = c.xy[rng.integers(0, len(c.xy), 800)]
    near = corners + rng.normal(0.0, 3.0, corners.shape)
    near = near[[c.blocker.point_free((float(x), float(y))) for x, y in near]]
    m = min(len(near), len(pts) // 2)
    a = np.concatenate([pts[:m], corners[:m], corners[m : 2 * m], corners[:m], corners[:50]])
    b = np.concatenate(
        [pts[m : 2 * m], corners[m : 2 * m], near[:m], np.roll(corners[:m], 1, 0), corners[:50]]
    )
    # axis-parallel: the grid walk's vertical (dx == 0) and horizontal cases
    b = np.concatenate([b, np.c_[a[:200, 0], b[:200, 1]], np.c_[b[200:400, 0], a[200:400, 1]]])
    a = np.concatenate([a, a[:200], a[200:400]])
    ok = [c.blocker.point_free((float(x), float(y))) for x, y in b]
    a, b = a[ok], b[ok]
    slow = np.array(
        [
            c.blocker.segment_free(tuple(p), tuple(q))
            for p, q in zip(a.tolist(), b.tolist(), strict=True)
        ]
    )
    fast = c.grid.free(a, b)
    assert fast.tolist() == slow.tolist()
    assert 0.2 < slow.mean() < 0.9  # both answers well represented
    singles = [
        not c.grid.blocked(tuple(p), tuple(q))
        for p, q in zip(a[:300].tolist(), b[:300].tolist(), strict=True)
    ]
    assert singles == slow[:300].tolist()


@pytest.mark.parametrize("seed", range(3))
def test_bands_partition_the_full_candidate_scan(seed: int) -> None:
    """Band after band until the last, a corner's candidates are exactly those of the
    full scan (f < ub), each once, each inside its band."""
    c = _corners(80, 20 + seed)
    rng = np.random.default_rng(seed)
    X, Y, upx, upy, unx, uny = c.cols
    closed = rng.uniform(size=len(X)) < 0.1
    seen = several = 0
    for _ in range(25):
        x = int(rng.integers(0, len(X)))
        node = -1 if rng.uniform() < 0.2 else x
        px, py = (
            (float(X[x]) + 0.5, float(Y[x]) + 0.5) if node == -1 else (float(X[x]), float(Y[x]))
        )
        gx, gy = (float(v) for v in rng.uniform(0.0, map_side(80), 2))
        ddx, ddy = math.cos(rng.uniform(0, 6.3)), 0.0
        ddy = math.sqrt(1 - ddx * ddx)
        side = float(rng.choice([-1.0, 0.0, 1.0])) if node >= 0 else 0.0
        g = float(rng.uniform(0.0, 100.0))
        ub = float(rng.choice([math.inf, g + math.hypot(gx - px, gy - py) * 1.3]))
        args = (X, Y, upx, upy, unx, uny, c.alive, closed, ddx, ddy, side, g, gx, gy)
        full_ids, _ = kern.candidates(px, py, node, *args, ub, ANGLE_EPS)
        dist = math.hypot(gx - px, gy - py)
        got: list[int] = []
        p = c.points
        for k in range(40):
            s = (_lazy.BAND_SHARE * dist + _lazy.BAND_M) * _lazy.BAND_GROWTH**k
            lo = -math.inf if k == 0 else g + dist + s / _lazy.BAND_GROWTH
            hi = g + dist + s
            ids, f, full = kern.candidates_band(
                px,
                py,
                node,
                *args,
                lo,
                hi,
                ub,
                ANGLE_EPS,
                p.x0,
                p.y0,
                p.inv,
                p.nx,
                p.ny,
                p.start,
                p.items,
            )
            assert (f >= lo).all() and (full or (f < hi).all())
            got.extend(ids.tolist())
            if full or hi >= ub:
                break
        else:
            pytest.fail("the bands never reached the whole grid")
        assert sorted(got) == sorted(full_ids.tolist())
        seen += len(full_ids)
        several += k > 0
    assert seen > 100 and several > 5  # real candidate sets, spread over several bands


@pytest.mark.parametrize("seed", range(2))
def test_compiled_search_equals_the_oracle_on_larger_maps(seed: int) -> None:
    rng = np.random.default_rng(40 + seed)
    n = 120
    obs = random_obstacles(n, rng)
    ip = IntersectionPlanner(obs, margin_m=2.0)
    vg = VisibilityGraphPlanner(ip.obstacle_map)
    pts = [p for p in random_points(120, rng, map_side(n)) if ip.obstacle_map.index.is_free(p)]
    pairs = list(zip(pts[::2], pts[1::2], strict=False))[:30]
    detours = 0
    for a, b in pairs:
        r, ref = ip.plan(a, b), vg.plan(a, b)
        assert r.status == ref.status
        if ref.status is PlanStatus.EXACT:
            assert math.isclose(r.length, ref.length, rel_tol=1e-9)
            path = np.asarray(r.path)
            assert ip.obstacle_map.index.segments_free(path[:-1], path[1:]).all()
            detours += len(r.path) > 2
    assert detours >= 10


def test_search_past_its_deadline_times_out() -> None:
    c = _corners(40, 3)
    side = map_side(40)
    a, b = (1.0, 1.0), (side - 1.0, side - 1.0)
    assert c.grid.blocked(a, b)
    with pytest.raises(_lazy.Timeout):
        _lazy.search(c, a, b, 0.0)
    assert math.isfinite(_lazy.search(c, a, b, math.inf)[0])


def test_grid_holds_every_part_of_a_split_polygon() -> None:
    """An eroded polygon can come apart (a neck thinner than twice the tolerance): the
    edges of every part, and of holes, are in the grid."""
    from shapely.geometry import MultiPolygon, Polygon, box

    from uavfleet.planning._corners import EdgeGrid

    ring = Polygon(box(20, 0, 30, 10).exterior, [box(23, 3, 27, 7).exterior.coords])
    grid = EdgeGrid([MultiPolygon([box(0, 0, 10, 10), box(12, 0, 18, 10)]), ring])
    assert grid.blocked((-1.0, 5.0), (11.0, 5.0))
    assert grid.blocked((11.0, 5.0), (19.0, 5.0))  # the second part
    assert not grid.blocked((11.0, -1.0), (11.0, 11.0))  # the gap between the parts
    assert grid.blocked((24.0, 5.0), (31.0, 5.0))  # from inside the hole out
    assert not grid.blocked((24.0, 4.0), (26.0, 6.0))  # inside the hole
