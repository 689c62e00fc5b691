"""The margin is a guarantee: every point on or outside an inflated obstacle, and every
path either planner returns, keeps at least ``margin`` from the raw obstacles, at every
corner angle, on merged margins and on random polygons.

Regression: GEOS round joins put up to 1.5 x 22.5° under one chord, so a fixed radius
correction left paths 2.4 % inside the margin (1.95 m of 2 m at a 33.5° corner).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from uavfleet.geometry import ObstacleMap, inflate_one, inflation_radius
from uavfleet.planning import PLANNERS, make_planner

NAMES = PLANNERS.names()
M = 2.0
REL = 1e-9  # paths keep margin * (1 - REL)


def corner_quad(a_deg: float) -> list[tuple[float, float]]:
    """The issue's quadrilateral: the corner at (10, 0) turns by ``a_deg``."""
    a = math.radians(a_deg)
    return [(0.0, 0.0), (10.0, 0.0), (10 + 10 * math.cos(a), 10 * math.sin(a)), (0.0, 10.0)]


def grazing_query(a_deg: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Start and goal 2.2 m off the two edges meeting at (10, 0), 8 m along them: the
    shortest path wraps the corner's inflated arc for all but the flattest corners."""
    a = math.radians(a_deg)
    s = (10.0 - 8.0, -2.2)
    g = (10 + 8 * math.cos(a) + 2.2 * math.sin(a), 8 * math.sin(a) - 2.2 * math.cos(a))
    return s, g


def path_clearance(path: tuple[tuple[float, float], ...], raws: list[Polygon]) -> float:
    """Exact distance (m) of the polyline from the raw obstacles (segment-to-segment)."""
    geom = LineString(path) if len(path) > 1 else shapely.Point(path[0])
    return min(float(r.distance(geom)) for r in raws)


def boundary_clearance(grown: shapely.Geometry, raw: Polygon) -> float:
    return float(raw.distance(grown.boundary))


# -- the inflated polygon ---------------------------------------------------------------


def test_inflated_corner_keeps_the_margin_at_every_angle_in_tenths_of_a_degree() -> None:
    angles = np.round(np.arange(1.0, 179.0 + 1e-9, 0.1), 1)
    worst, worst_out = math.inf, 0.0
    for a in angles.tolist():
        raw = Polygon(corner_quad(a))
        assert raw.is_valid
        grown = inflate_one(raw, M)
        worst = min(worst, boundary_clearance(grown, raw) / M)
        # and never far out: no corner vertex beyond the chord bound
        far = max(float(raw.distance(shapely.Point(q))) for q in grown.exterior.coords)
        worst_out = max(worst_out, far)
    assert len(angles) == 1781
    assert worst >= 1 - 1e-12, worst
    assert worst_out <= inflation_radius(M) * (1 + 1e-12)


def test_the_issue_reproducer_keeps_the_margin() -> None:
    raw = Polygon(corner_quad(33.5))
    assert boundary_clearance(inflate_one(raw, M), raw) >= M * (1 - 1e-12)
    for name in NAMES:
        p = make_planner(name, [corner_quad(33.5)], margin_m=M)
        s, g = grazing_query(33.5)
        r = p.plan(s, g)
        assert r.ok and len(r.path) > 2  # it does wrap the corner
        assert path_clearance(r.path, [raw]) >= M * (1 - REL)


@pytest.mark.parametrize("name", NAMES)
def test_planned_paths_keep_the_margin_around_every_corner_angle(name: str) -> None:
    grazing = 0
    angles = np.round(np.arange(1.0, 179.0 + 1e-9, 0.5), 1).tolist()
    for a in angles:
        p = make_planner(name, [corner_quad(a)], margin_m=M)
        s, g = grazing_query(a)
        r = p.plan(s, g)
        assert r.ok, (a, r.status)
        grazing += len(r.path) > 2
        assert path_clearance(r.path, [Polygon(corner_quad(a))]) >= M * (1 - REL), a
    assert grazing >= 0.95 * len(angles)  # the sweep does exercise the corner


def test_straight_edges_keep_exactly_the_margin() -> None:
    raw = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    grown = inflate_one(raw, M)
    assert grown.bounds == pytest.approx((-M, -M, 10 + M, 10 + M), abs=M * 0.02)
    # the offset of an edge is exactly at the margin (not 1.9 % out as before)
    assert float(grown.exterior.distance(shapely.Point(5, -M))) == pytest.approx(0.0, abs=1e-12)


# -- random polygons, merged margins ------------------------------------------------------


@st.composite
def star_polygon(draw: st.DrawFn, cx: float, cy: float) -> list[tuple[float, float]]:
    """A simple star-shaped polygon around (cx, cy) with float vertices (m)."""
    k = draw(st.integers(3, 9))
    angs = sorted(draw(st.lists(st.floats(0.0, 2 * math.pi), min_size=k, max_size=k)))
    pts = []
    for t in angs:
        r = draw(st.floats(1.0, 12.0))
        pts.append((cx + r * math.cos(t), cy + r * math.sin(t)))
    assume(Polygon(pts).area > 1e-3)  # the planners reject zero-area polygons
    return pts


@st.composite
def scene(draw: st.DrawFn) -> tuple[list[list[tuple[float, float]]], float, list[tuple]]:
    n = draw(st.integers(1, 4))
    # centres close enough that margins often overlap and merge
    centres = [(draw(st.floats(0.0, 30.0)), draw(st.floats(0.0, 30.0))) for _ in range(n)]
    polys = [draw(star_polygon(cx, cy)) for cx, cy in centres]
    margin = draw(st.floats(0.1, 5.0))
    q = st.tuples(st.floats(-30.0, 60.0), st.floats(-30.0, 60.0))
    queries = draw(st.lists(st.tuples(q, q), min_size=1, max_size=6))
    return polys, margin, queries


@settings(max_examples=60, deadline=None)
@given(scene())
def test_random_polygons_paths_keep_the_margin_in_both_planners(
    case: tuple[list[list[tuple[float, float]]], float, list[tuple]],
) -> None:
    polys, margin, queries = case
    raws = [shapely.make_valid(Polygon(p)) for p in polys]
    raws = [r for r in raws if r.area > 0]
    if not raws:
        return
    m = ObstacleMap({f"o{i}": p for i, p in enumerate(polys)}, margin=margin)
    for poly in m.polygons:  # every merged polygon keeps the margin on its boundary
        assert min(float(r.distance(poly.boundary)) for r in raws) >= margin * (1 - REL)
    for name in NAMES:
        p = make_planner(name, polys, margin_m=margin)
        for s, g in queries:
            r = p.plan(s, g)
            if r.ok:
                assert path_clearance(r.path, raws) >= margin * (1 - REL), (name, s, g)


def test_merged_margins_keep_the_margin() -> None:
    # three sharp wedges whose margins overlap: the merged polygon's corners, where two
    # offsets cross, still keep the margin from both obstacles
    a = [(0.0, 0.0), (10.0, 0.0), (10.0 + 10 * math.cos(0.6), 10 * math.sin(0.6))]
    b = [(x + 3.0, y - 5.0) for x, y in a]
    c = [(14.0, -3.0), (20.0, -3.0), (17.0, 2.0)]
    raws = [Polygon(q) for q in (a, b, c)]
    m = ObstacleMap({"a": a, "b": b, "c": c}, margin=M)
    assert len(m.polygons) < 3  # merged
    for poly in m.polygons:
        assert min(float(r.distance(poly.boundary)) for r in raws) >= M * (1 - REL)
    rng = np.random.default_rng(3)
    checked = 0
    for name in NAMES:
        p = make_planner(name, [a, b, c], margin_m=M)
        for _ in range(40):
            s = tuple(rng.uniform(-15, 35, 2).tolist())
            g = tuple(rng.uniform(-15, 35, 2).tolist())
            r = p.plan(s, g)
            if r.ok:
                checked += 1
                assert path_clearance(r.path, raws) >= M * (1 - REL)
    assert checked >= 20
