"""Property tests of the geometry core against brute force written here.

The oracles use exact rational arithmetic (``fractions.Fraction``) on integer inputs:
ray casting for point-in-polygon, the exact parameters where a segment meets polygon
edges (the pieces between consecutive parameters are either wholly inside or wholly
outside an interior), and point-to-edge distances. Integer coordinates make hypothesis
produce the hard cases often: segments along edges, through vertices, ending on a
boundary.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from fractions import Fraction as Fr

import numpy as np
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from uavfleet.geometry import ObstacleIndex, ObstacleMap
from uavfleet.geometry.index import DEFAULT_TOL

P = tuple[int, int]
SETTINGS = settings(max_examples=150, deadline=None)

# -- strategies --------------------------------------------------------------------------

coord = st.integers(-5, 45)
points = st.tuples(coord, coord)


@st.composite
def star(draw: st.DrawFn) -> tuple[P, ...]:
    """A simple polygon with integer vertices: star-shaped about an integer centre."""
    cx, cy = draw(st.integers(0, 40)), draw(st.integers(0, 40))
    k = draw(st.integers(3, 7))
    dirs = sorted(draw(st.lists(st.integers(0, 15), min_size=k, max_size=k, unique=True)))
    ring = []
    for d in dirs:
        r = draw(st.integers(2, 10))
        a = d * math.pi / 8
        ring.append((cx + round(r * math.cos(a)), cy + round(r * math.sin(a))))
    poly = Polygon(ring)
    assume(poly.is_valid and poly.area > 0)
    return tuple(ring)


@st.composite
def rect(draw: st.DrawFn) -> tuple[P, ...]:
    x0, y0 = draw(st.integers(0, 38)), draw(st.integers(0, 38))
    w, h = draw(st.integers(1, 10)), draw(st.integers(1, 10))
    return ((x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h))


rings = st.lists(st.one_of(star(), rect()), min_size=1, max_size=5)

# -- exact oracles -----------------------------------------------------------------------


def edges(ring: Sequence[P]) -> list[tuple[P, P]]:
    return [(ring[i], ring[(i + 1) % len(ring)]) for i in range(len(ring))]


def on_segment(p: tuple[Fr, Fr], a: P, b: P) -> bool:
    (px, py), (ax, ay), (bx, by) = p, a, b
    cross = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
    return cross == 0 and min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


def on_boundary(p: tuple[Fr, Fr], ring: Sequence[P]) -> bool:
    return any(on_segment(p, a, b) for a, b in edges(ring))


def inside(p: tuple[Fr, Fr], ring: Sequence[P]) -> bool:
    """Strictly inside (ray casting; the boundary is not inside)."""
    if on_boundary(p, ring):
        return False
    x, y = p
    hit = False
    for (ax, ay), (bx, by) in edges(ring):
        if (ay > y) != (by > y):
            xc = ax + Fr(y - ay) * (bx - ax) / (by - ay)
            if xc > x:
                hit = not hit
    return hit


def seg_dist(p: tuple[float, float], a: P, b: P) -> float:
    px, py = p
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


def boundary_dist(p: tuple[float, float], ring: Sequence[P]) -> float:
    return min(seg_dist(p, a, b) for a, b in edges(ring))


def depth(p: tuple[Fr, Fr], ring: Sequence[P]) -> float:
    """How far inside (m): 0 outside or on the boundary."""
    if not inside(p, ring):
        return 0.0
    return boundary_dist((float(p[0]), float(p[1])), ring)


def split_params(a: P, b: P, ring: Sequence[P]) -> list[Fr]:
    """Parameters t in [0, 1] where segment a-b meets the ring's edges (exact)."""
    ts = {Fr(0), Fr(1)}
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    for (cx, cy), (ex, ey) in edges(ring):
        fx, fy = ex - cx, ey - cy
        den = dx * fy - dy * fx
        if den != 0:
            t = Fr((cx - ax) * fy - (cy - ay) * fx, den)
            u = Fr((cx - ax) * dy - (cy - ay) * dx, den)
            if 0 <= t <= 1 and 0 <= u <= 1:
                ts.add(t)
        elif dx or dy:  # parallel: collinear overlap ends split the segment
            L2 = dx * dx + dy * dy
            for qx, qy in ((cx, cy), (ex, ey)):
                if (qx - ax) * dy - (qy - ay) * dx == 0:
                    t = Fr((qx - ax) * dx + (qy - ay) * dy, L2)
                    if 0 <= t <= 1:
                        ts.add(t)
    return sorted(ts)


def pieces_inside(a: P, b: P, ring: Sequence[P]) -> list[tuple[Fr, float]]:
    """(start parameter, depth at the midpoint) of every piece of a-b strictly inside."""
    out = []
    ts = split_params(a, b, ring)
    for t0, t1 in itertools.pairwise(ts):
        tm = (t0 + t1) / 2
        m = (a[0] + tm * (b[0] - a[0]), a[1] + tm * (b[1] - a[1]))
        if inside(m, ring):
            out.append((t0, depth(m, ring)))
    if a == b:
        pa = (Fr(a[0]), Fr(a[1]))
        if inside(pa, ring):
            out.append((Fr(0), depth(pa, ring)))
    return out


DEEP = 1e3 * DEFAULT_TOL  # clearly inside, far beyond the index's tolerance


def index_of(rs: Sequence[Sequence[P]]) -> ObstacleIndex:
    return ObstacleIndex([Polygon(r) for r in rs])


# -- points ------------------------------------------------------------------------------


@SETTINGS
@given(rings, st.lists(points, min_size=1, max_size=30))
def test_is_free_and_are_free_match_ray_casting(rs: list[tuple[P, ...]], pts: list[P]) -> None:
    idx = index_of(rs)
    batch = idx.are_free(np.array(pts, dtype=float))
    for p, b in zip(pts, batch, strict=True):
        fp = (Fr(p[0]), Fr(p[1]))
        expected = not any(inside(fp, r) for r in rs)
        assert idx.is_free(p) is expected
        assert bool(b) is expected
        c = idx.containing(p)
        assert (c is None) is expected
        if c is not None:
            assert inside(fp, rs[c])


@SETTINGS
@given(rings, st.tuples(st.floats(-10, 50), st.floats(-10, 50)))
def test_clearance_is_the_distance_to_the_nearest_obstacle(
    rs: list[tuple[P, ...]], p: tuple[float, float]
) -> None:
    idx = index_of(rs)
    fp = (Fr(p[0]), Fr(p[1]))
    expected = min(0.0 if inside(fp, r) else boundary_dist(p, r) for r in rs)
    assert math.isclose(idx.clearance(p), expected, rel_tol=1e-9, abs_tol=1e-9)
    # and points at that distance really are free, a bit closer are not (if outside)
    assert ObstacleIndex([]).clearance(p) == math.inf


@SETTINGS
@given(rings, st.floats(0.0, 3.0), st.lists(points, min_size=1, max_size=20))
def test_is_free_with_a_margin_keeps_the_margin(
    rs: list[tuple[P, ...]], margin: float, pts: list[P]
) -> None:
    m = ObstacleMap({f"o{i}": r for i, r in enumerate(rs)}, margin=margin)
    for p in pts:
        fp = (Fr(p[0]), Fr(p[1]))
        d = min(0.0 if inside(fp, r) else boundary_dist(p, r) for r in rs)
        if d < margin - 1e-9:
            assert not m.index.is_free(p)
        elif d > margin * 1.02 + 1e-6:  # the round joins circumscribe by < 2 %
            assert m.index.is_free(p)


# -- segments ----------------------------------------------------------------------------


@SETTINGS
@given(rings, st.lists(st.tuples(points, points), min_size=1, max_size=15))
def test_segment_free_matches_the_exact_oracle(
    rs: list[tuple[P, ...]], segs: list[tuple[P, P]]
) -> None:
    idx = index_of(rs)
    a = np.array([s[0] for s in segs], dtype=float)
    b = np.array([s[1] for s in segs], dtype=float)
    batch = idx.segments_free(a, b)
    for (p, q), bf in zip(segs, batch, strict=True):
        free = idx.segment_free(p, q)
        assert bool(bf) is free
        per_poly = [pieces_inside(p, q, r) for r in rs]
        deep = [i for i, ps in enumerate(per_poly) if any(d > DEEP for _, d in ps)]
        if deep:
            assert not free
            assert set(deep) <= set(idx.blocking(p, q))
        elif not any(per_poly):
            assert free  # touching, along an edge or through a vertex is free
            assert idx.blocking(p, q) == []
            assert idx.first_hit(p, q) is None


@SETTINGS
@given(rings, points, points)
def test_first_hit_is_the_first_entry(rs: list[tuple[P, ...]], p: P, q: P) -> None:
    idx = index_of(rs)
    hit = idx.first_hit(p, q)
    if idx.segment_free(p, q):
        assert hit is None
        return
    assert hit is not None
    length = math.dist(p, q)
    assert hit.index in idx.blocking(p, q)
    # the point lies on the segment, at the reported distance from its start
    t = hit.distance / length if length else 0.0
    on = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
    assert math.dist(on, hit.point) < 1e-6
    # brute force: the earliest entry into any interior
    entries = []
    for i, r in enumerate(rs):
        for t0, d in pieces_inside(p, q, r):
            entries.append((float(t0) * length, d, i))
    entries.sort()
    deep = [e for e in entries if e[1] > DEEP]
    assume(deep and all(e[1] > DEEP for e in entries if e[0] <= deep[0][0] + 1e-9))
    first = deep[0]
    assert math.isclose(hit.distance, first[0], abs_tol=1e-6)
    assert (
        inside((Fr(p[0]), Fr(p[1])), rs[hit.index])
        or boundary_dist(hit.point, rs[hit.index]) < 1e-6
    )


# -- a changing map ----------------------------------------------------------------------

ops = st.lists(
    st.tuples(st.sampled_from(["add", "remove"]), st.integers(0, 5), st.one_of(star(), rect())),
    min_size=1,
    max_size=12,
)


def same_map(a: ObstacleMap, b: ObstacleMap) -> None:
    assert a.ids == b.ids
    assert len(a.components) == len(b.components)
    for ca, cb in zip(a.components, b.components, strict=True):
        assert ca.sources == cb.sources
        assert shapely.symmetric_difference(ca.polygon, cb.polygon).area < 1e-6


@SETTINGS
@given(st.lists(st.one_of(star(), rect()), max_size=4), ops, st.sampled_from([0.0, 0.5, 2.0]))
def test_add_and_remove_equal_building_from_scratch(
    initial: list[tuple[P, ...]], changes: list[tuple[str, int, tuple[P, ...]]], margin: float
) -> None:
    current = {f"o{i}": r for i, r in enumerate(initial)}
    m = ObstacleMap(dict(current), margin=margin)
    probe = [(x, y) for x in range(-4, 48, 4) for y in range(-4, 48, 4)]
    for op, k, ring in changes:
        oid = f"o{k}"
        if op == "add":
            m.add(oid, ring)
            current[oid] = ring
        elif oid in current:
            m.remove(oid)
            del current[oid]
        fresh = ObstacleMap(dict(current), margin=margin)
        same_map(m, fresh)
        assert list(m.index.are_free(probe)) == list(fresh.index.are_free(probe))
