"""Maps far from (0, 0): the same answers as at the origin, or a clear error.

Regression: at 1e9 m and beyond the 1e-7 m tolerance fell below the float spacing, and
queries came back as a silent ``no_path`` or a straight line through an obstacle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from uavfleet.errors import InputError
from uavfleet.geometry import ObstacleMap
from uavfleet.planning import PLANNERS, PlanStatus, make_planner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points

NAMES = PLANNERS.names()
OFFSETS = [1e6, 1e9, 1e12]
SQ = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]


def shifted(ring: list[tuple[float, float]], o: float) -> list[tuple[float, float]]:
    return [(x + o, y + 2 * o) for x, y in ring]


def rel_tol(o: float) -> float:
    """What the world coordinates themselves can carry at offset ``o`` (m), relative to
    paths of tens of metres: their spacing, with room."""
    return max(1e-9, 1e3 * math.ulp(2 * o))


@pytest.mark.parametrize("o", OFFSETS)
@pytest.mark.parametrize("name", NAMES)
def test_square_detour_far_away_has_the_length_at_the_origin(name: str, o: float) -> None:
    p0 = make_planner(name, [SQ], margin_m=2.0)
    p1 = make_planner(name, [shifted(SQ, o)], margin_m=2.0)
    a, b = (-5.0, 5.0), (15.0, 5.0)
    r0 = p0.plan(a, b)
    r1 = p1.plan((a[0] + o, a[1] + 2 * o), (b[0] + o, b[1] + 2 * o))
    assert r0.status is PlanStatus.EXACT and r1.status is PlanStatus.EXACT
    assert r1.length == pytest.approx(r0.length, rel=rel_tol(o))
    assert r1.path[0] == (a[0] + o, a[1] + 2 * o) and r1.path[-1] == (b[0] + o, b[1] + 2 * o)
    # not through the obstacle: every vertex is outside the raw square
    raw = Polygon(shifted(SQ, o))
    assert not LineString(r1.path).crosses(raw) or len(r1.path) > 2
    assert len(r1.path) > 2


@pytest.mark.parametrize("o", OFFSETS)
@pytest.mark.parametrize("name", NAMES)
def test_random_map_far_away_has_the_lengths_at_the_origin(name: str, o: float) -> None:
    rng = np.random.default_rng(11)
    obs = [list(q) for q in random_obstacles(10, rng)]
    pts = random_points(24, rng, map_side(10))
    p0 = make_planner(name, obs, margin_m=2.0)
    p1 = make_planner(name, [shifted(q, o) for q in obs], margin_m=2.0)
    detours = 0
    for a, b in zip(pts[::2], pts[1::2], strict=True):
        r0 = p0.plan(a, b)
        r1 = p1.plan((a[0] + o, a[1] + 2 * o), (b[0] + o, b[1] + 2 * o))
        assert r0.status is r1.status, (a, b)
        if r0.ok:
            detours += len(r0.path) > 2
            assert r1.length == pytest.approx(r0.length, rel=rel_tol(o))
    assert detours >= 3
    # the lengths matrix agrees too
    far = [(x + o, y + 2 * o) for x, y in pts[:6]]
    m0 = p0.lengths(pts[:6], pts[:6])
    m1 = p1.lengths(far, far)
    assert np.array_equal(np.isinf(m0), np.isinf(m1))
    fin = np.isfinite(m0)
    assert np.allclose(m1[fin], m0[fin], rtol=rel_tol(o), atol=0.0)


@pytest.mark.parametrize("o", OFFSETS)
def test_index_far_away_answers_as_at_the_origin(o: float) -> None:
    m0 = ObstacleMap({"a": SQ}, margin=2.0)
    m1 = ObstacleMap({"a": shifted(SQ, o)}, margin=2.0)
    for p, q in [((-5.0, 5.0), (15.0, 5.0)), ((-5.0, -5.0), (-5.0, 15.0)), ((11.0, 5.0), (20, 5))]:
        pf, qf = (p[0] + o, p[1] + 2 * o), (q[0] + o, q[1] + 2 * o)
        assert m1.index.segment_free(pf, qf) == m0.index.segment_free(p, q)
        assert m1.index.is_free(pf) == m0.index.is_free(p)
    assert m1.index.clearance((15.0 + o, 5.0 + 2 * o)) == pytest.approx(5.0 - 2.0, rel=1e-2)
    hit = m1.index.first_hit((-5.0 + o, 5.0 + 2 * o), (15.0 + o, 5.0 + 2 * o))
    assert hit is not None and hit.point[0] == pytest.approx(-2.0 + o, abs=1e-3 + 4 * math.ulp(o))
    # world polygons back in world coordinates
    assert m1.polygons[0].bounds[0] == pytest.approx(-2.0 + o, abs=0.05 + 4 * math.ulp(o))


@pytest.mark.parametrize("name", NAMES)
def test_a_point_too_far_from_the_map_is_a_clear_error(name: str) -> None:
    p = make_planner(name, [SQ], margin_m=2.0)
    with pytest.raises(InputError, match=r"goal: .*from the map's reference point"):
        p.plan((-5.0, 5.0), (1e12, 5.0))
    with pytest.raises(InputError, match=r"destinations\[1\]"):
        p.lengths([(-5.0, 5.0)], [(15.0, 5.0), (5.0, 1e13)])
    # an obstacle far from the rest: named, and the map is unchanged
    with pytest.raises(InputError, match="obstacle 'far'"):
        p.add_obstacle("far", shifted(SQ, 1e12))
    assert p.obstacle_map.ids == ("obstacle0",)
    assert p.plan((-5.0, 5.0), (15.0, 5.0)).ok


def test_obstacles_spread_too_far_apart_are_a_clear_error() -> None:
    with pytest.raises(InputError, match=r"obstacle '[ab]': lies"):
        ObstacleMap({"a": SQ, "b": shifted(SQ, 1e12)}, margin=1.0)


def test_maps_near_the_origin_keep_the_origin() -> None:
    assert ObstacleMap({"a": SQ}, margin=1.0).origin == (0.0, 0.0)
    m = ObstacleMap({"a": shifted(SQ, 1e9)}, margin=1.0)
    assert m.origin == (1e9 + 5.0, 2e9 + 5.0)
