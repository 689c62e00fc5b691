"""The inflation of non-convex obstacles (the winding region of the pieces' outer chain,
see uavfleet.geometry.inflate) against the construction it stands for, written here the
slow, obvious way: the union of the obstacle, one rectangle per edge (the half-strip) and
one fan per convex corner, each a simple polygon."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from uavfleet.geometry import inflate_one, inflation_radius
from uavfleet.planning.random_maps import random_obstacles

inflate_mod = sys.modules["uavfleet.geometry.inflate"]


def union_of_pieces(polygon: Polygon, d: float, quad_segs: int = 4) -> Polygon:
    poly = orient(polygon, sign=1.0)
    step = math.pi / (2 * quad_segs)
    pts = list(poly.exterior.coords)[:-1]
    n = len(pts)
    pieces = [poly]
    us = []
    for i in range(n):
        (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % n]
        length = math.hypot(x1 - x0, y1 - y0)
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        us.append((ux, uy))
        strip = [(x0, y0), (x1, y1), (x1 + d * uy, y1 - d * ux), (x0 + d * uy, y0 - d * ux)]
        pieces.append(Polygon(strip))
    for i in range(n):
        (px, py), (ux, uy) = us[i - 1], us[i]
        th = math.atan2(px * uy - py * ux, px * ux + py * uy)
        if abs(th) > math.pi - 1e-9:
            th = math.pi
        if th <= 1e-12:
            continue
        k = max(1, math.ceil(th / step - 1e-9))
        phi = th / k
        r = d / math.cos(phi / 2)
        a0 = math.atan2(-px, py)
        cx, cy = pts[i]
        fan = [
            (cx + r * math.cos(a0 + (j + 0.5) * phi), cy + r * math.sin(a0 + (j + 0.5) * phi))
            for j in range(k)
        ]
        pieces.append(
            Polygon([(cx, cy), (cx + d * py, cy - d * px), *fan, (cx + d * uy, cy - d * ux)])
        )
    return shapely.unary_union(pieces)


def _obstacles(seed: int) -> list[Polygon]:
    rng = np.random.default_rng(seed)
    out = [Polygon(o) for o in random_obstacles(150, rng)]
    for _ in range(60):  # star polygons: short edges next to wide turns, reflex runs
        k = int(rng.integers(4, 25))
        ang = np.sort(rng.uniform(0.0, 2 * math.pi, k))
        rad = rng.uniform(0.5, 20.0, k)
        out.append(Polygon(np.c_[rad * np.cos(ang), rad * np.sin(ang)]))
    return [p for p in out if p.is_valid and not p.interiors]


def _check(p: Polygon, d: float) -> None:
    got = inflate_one(p, d)
    want = union_of_pieces(p, d)
    assert got.symmetric_difference(want).area <= 1e-9 * want.area
    # the properties the margin relies on: every boundary point at least d away, no
    # vertex further than the inflation radius
    assert p.distance(got.boundary) >= d * (1 - 1e-12)
    xy = shapely.get_coordinates(got)
    far = max(p.exterior.distance(shapely.points(q)) for q in xy)
    assert far <= inflation_radius(d) * (1 + 1e-9)


@pytest.mark.parametrize("d", [0.3, 2.0, 7.0])
@pytest.mark.parametrize("seed", range(2))
def test_inflation_equals_the_union_of_strips_and_fans(seed: int, d: float) -> None:
    obs = _obstacles(seed)
    assert sum(not shapely.equals(p, p.convex_hull) for p in obs) > 50  # mostly non-convex
    for p in obs:
        _check(p, d)


@settings(max_examples=120, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0.0, 2 * math.pi), st.floats(0.2, 15.0)), min_size=3, max_size=14),
    st.floats(0.05, 6.0),
)
def test_inflation_of_random_star_polygons(rays: list[tuple[float, float]], d: float) -> None:
    rays = sorted(rays)
    angles = [a for a, _ in rays]
    gaps = [b - a for a, b in zip(angles, [*angles[1:], angles[0] + 2 * math.pi], strict=True)]
    assume(min(gaps) > 1e-3)
    p = Polygon([(r * math.cos(a), r * math.sin(a)) for a, r in rays])
    assume(p.is_valid and p.area > 1e-3)
    _check(p, d)


def test_the_union_of_pieces_is_the_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    """When the winding region fails its checks, the union of the pieces is used: the same
    polygon either way (so a broken zero buffer cannot cut the margin)."""
    p = Polygon([(0, 0), (10, 0), (10, 10), (7, 10), (7, 3), (3, 3), (3, 10), (0, 10)])
    calls = []
    real = inflate_mod._winding_region
    monkeypatch.setattr(inflate_mod, "_winding_region", lambda c: calls.append(c) or real(c))
    fast = inflate_one(p, 2.0)
    assert len(calls) == 1  # the U shape takes the winding path
    monkeypatch.setattr(inflate_mod, "_winding_region", lambda chain: Polygon())
    slow = inflate_one(p, 2.0)
    assert fast.symmetric_difference(slow).area <= 1e-9 * slow.area
    assert fast.symmetric_difference(union_of_pieces(p, 2.0)).area <= 1e-9 * slow.area
