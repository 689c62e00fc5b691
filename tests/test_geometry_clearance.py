"""The compiled clearance primitives (uavfleet.geometry.clearance) against shapely, on
random polygons with and without holes: signed distance to the boundary (negative
strictly inside, the even-odd rule making a hole outside), the vector to the nearest
boundary point, points exactly on vertices and edges, and the edge tables equal to the
numpy reference's."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from uavfleet.geometry.clearance import (
    nearest_vectors,
    polygon_edges,
    ring_edges,
    signed_clearance,
    signed_clearances,
)


@st.composite
def polygons(draw: st.DrawFn) -> Polygon:
    """A star-shaped polygon (concave in general) around a random centre and scale,
    optionally with a hole (a smaller star around the same centre)."""
    n = draw(st.integers(3, 9))
    cx = draw(st.floats(-1e3, 1e3))
    cy = draw(st.floats(-1e3, 1e3))
    scale = draw(st.sampled_from([0.01, 1.0, 10.0, 300.0]))
    gaps = draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n))
    radii = draw(st.lists(st.floats(0.5, 1.0), min_size=n, max_size=n))
    ang = np.cumsum(gaps) / sum(gaps) * 2.0 * math.pi
    pts = [
        (cx + scale * r * math.cos(a), cy + scale * r * math.sin(a))
        for a, r in zip(ang, radii, strict=True)
    ]
    hole = None
    if draw(st.booleans()):
        hole = [(cx + 0.3 * (x - cx), cy + 0.3 * (y - cy)) for x, y in pts[::-1]]
    poly = Polygon(pts, [hole] if hole else None)
    assume(poly.is_valid and poly.area > 1e-6 * scale * scale)
    return poly


def _boundary_distance(poly: Polygon, p: tuple[float, float]) -> float:
    return float(poly.boundary.distance(Point(p)))


@settings(max_examples=200, deadline=None)
@given(
    poly=polygons(), u=st.lists(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)), max_size=12)
)
def test_signed_clearance_is_shapelys_signed_distance(poly: Polygon, u) -> None:
    x0, y0, x1, y1 = poly.bounds
    cx, cy, w, h = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    pts = np.array([(cx + a * w, cy + b * h) for a, b in u] + [(cx, cy)], dtype=float)
    edges, _ = polygon_edges(poly)
    sd = signed_clearances(edges, pts)
    nv = nearest_vectors(edges, pts, tie=0.0)
    tol = 1e-9 * max(1.0, w, h, abs(cx), abs(cy))
    for p, s, v in zip(pts, sd, nv, strict=True):
        d = _boundary_distance(poly, (p[0], p[1]))
        assert abs(s) == pytest.approx(d, abs=tol)
        if d > tol:  # off the boundary: the sign says inside or out
            assert (s < 0.0) == poly.contains(Point(p)), (p, s)
        # the nearest vector ends on the boundary and is as long as the distance
        assert math.hypot(*v) == pytest.approx(d, abs=tol)
        assert _boundary_distance(poly, (p[0] + v[0], p[1] + v[1])) <= tol


@settings(max_examples=150, deadline=None)
@given(poly=polygons(), t=st.floats(0.0, 1.0), which=st.integers(0, 100))
def test_points_on_the_boundary_have_zero_clearance(poly: Polygon, t: float, which: int) -> None:
    """Vertices and points along edges (as exactly as floats allow) are at clearance 0
    (to rounding), whatever side the even-odd test puts them on."""
    rings = [poly.exterior, *poly.interiors]
    coords = np.asarray(rings[which % len(rings)].coords)
    i = which % (len(coords) - 1)
    a, b = coords[i], coords[i + 1]
    scale = max(1.0, float(np.abs(coords).max()))
    edges, _ = polygon_edges(poly)
    for p in (a, a + t * (b - a)):
        assert abs(signed_clearances(edges, p[None])[0]) <= 1e-9 * scale
        assert math.hypot(*nearest_vectors(edges, p[None], tie=0.0)[0]) <= 1e-9 * scale
        # with the tie tolerance (squared metres, relative above 1 m^2) an edge a hair
        # farther may be named first, never one farther than the tolerance allows
        v = nearest_vectors(edges, p[None])[0]
        assert v @ v <= 1e-12 + 1e-18 * scale * scale


@settings(max_examples=100, deadline=None)
@given(poly=polygons(), ox=st.floats(-50, 50), oy=st.floats(-50, 50))
def test_an_offset_is_the_polygon_moved(poly: Polygon, ox: float, oy: float) -> None:
    edges, _ = polygon_edges(poly)
    moved, _ = polygon_edges(shapely.affinity.translate(poly, ox, oy))
    x0, y0, x1, y1 = poly.bounds
    # not level with a vertex: there the shifted crossing test may round the other way
    # (the module doc's caveat, shown below)
    ym = y0 + 0.3183 * (y1 - y0) + oy
    for p in ((x0 - 1.0 + ox, ym), ((x0 + x1) / 2 + ox, ym), (x1 + 0.5 + ox, ym)):
        a = signed_clearance(edges, 0, len(edges), p[0], p[1], ox, oy)
        b = signed_clearances(moved, np.array([p]))[0]
        assert a == pytest.approx(b, abs=1e-9 * max(1.0, abs(x0), abs(y0), abs(ox), abs(oy)))


def test_the_shifted_crossing_test_at_a_vertex_level() -> None:
    """The caveat, pinned: a point left of a triangle and exactly level with its lowest
    vertex is outside; shifted by an offset whose rounding differs from the edges', the
    crossing test can count it inside (a measure-zero case; the avoider's numpy
    reference decides it the same way)."""
    tri = Polygon([(-0.005, 0.009), (-0.005, -0.009), (0.01, -2.449e-18)])
    edges, _ = polygon_edges(tri)
    assert signed_clearances(edges, np.array([[-1.005, -0.009]]))[0] == pytest.approx(1.0)
    flips = 0
    for oy in np.linspace(-50.0, 50.0, 201):
        p = (-1.005, -0.009 + oy)
        flips += signed_clearance(edges, 0, len(edges), p[0], p[1], 0.0, oy) < 0.0
    assert flips < 201  # mostly right; a nonzero count is the documented rounding case


def test_edge_tables_are_the_reference_numpy_tables() -> None:
    """Bit for bit the numpy formulation of the same expressions (as the avoider's
    reference builds them), with and without holes, horizontal edges included."""
    rng = np.random.default_rng(11)
    checked = 0
    for i in range(300):
        pts = rng.uniform(-10, 10, (int(rng.integers(3, 9)), 2)) * 10.0 ** rng.integers(-2, 4)
        if i % 3 == 0:
            pts[1, 1] = pts[0, 1]
        poly = Polygon(pts).convex_hull
        if i % 2 and isinstance(poly, Polygon):
            c = poly.centroid
            hole = shapely.affinity.scale(poly, 0.3, 0.3, origin=c)
            poly = Polygon(poly.exterior.coords, [hole.exterior.coords])
        if not isinstance(poly, Polygon) or not poly.is_valid or poly.is_empty:
            continue
        rings = [np.asarray(poly.exterior.coords)] + [np.asarray(r.coords) for r in poly.interiors]
        a = np.concatenate([r[:-1] for r in rings])
        d = np.concatenate([r[1:] - r[:-1] for r in rings])
        ll = np.maximum(d[:, 0] ** 2 + d[:, 1] ** 2, 1e-300)
        flat = d[:, 1] == 0.0
        slope = np.where(flat, 0.0, d[:, 0] / np.where(flat, 1.0, d[:, 1]))
        want = np.column_stack([a, d, 1.0 / ll, slope])
        rows, bounds = polygon_edges(poly)
        assert np.array_equal(rows, want)
        assert bounds == poly.bounds
        checked += 1
    assert checked > 200


def test_ring_edges_and_empty_polygons() -> None:
    rows, box = ring_edges(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 0.0]]))
    assert rows.shape == (3, 6) and box.tolist() == [0.0, 0.0, 2.0, 1.0]
    assert rows[0].tolist() == [0.0, 0.0, 2.0, 0.0, 0.25, 0.0]
    with pytest.raises(ValueError, match="empty"):
        polygon_edges(Polygon())


def test_nearest_ties_go_to_the_first_edge() -> None:
    """Equidistant from two edges (a square's corner bisector), the first edge's vector."""
    edges, _ = polygon_edges(Polygon([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]))
    v = nearest_vectors(edges, np.array([[1.0, 1.0], [3.0, 1.0]]))
    assert v.tolist() == [[0.0, -1.0], [-1.0, 0.0]]


def test_a_hole_is_outside() -> None:
    outer = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    hole = [(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)]
    edges, _ = polygon_edges(Polygon(outer, [hole]))
    sd = signed_clearances(edges, np.array([[5.0, 5.0], [2.0, 5.0], [-1.0, 5.0]]))
    assert sd.tolist() == [1.0, -2.0, 1.0]
