"""The compiled segment checks against their shapely reference: the same verdict on random
lines, arcs, points and polygons (convex, non-convex, with holes, several at once), with
and without a margin; where they differ, the reference passed by less than the sliver and
the compiled check refused (never the other way round)."""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon
from shapely.geometry import Point as ShPoint

from uavfleet.planning._flyable_kernel import SLIVER
from uavfleet.planning._verify import ShapelyVerifier, Verifier
from uavfleet.planning.dubins import Arc, FlyablePath, Line


def _star(cx: float, cy: float, r: float, k: int, seed: int, convex: bool) -> Polygon:
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0, 2 * math.pi, size=k))
    rad = r * rng.uniform(0.3, 1.0, size=k)
    p = Polygon(np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], axis=1))
    return p.convex_hull if convex or not p.is_valid else p


def _holed(cx: float, cy: float, r: float) -> Polygon:
    outer = [(cx - r, cy - r), (cx + r, cy - r), (cx + r, cy + r), (cx - r, cy + r)]
    h = 0.6 * r
    inner = [(cx - h, cy - h), (cx - h, cy + h), (cx + h, cy + h), (cx + h, cy - h)]
    return Polygon(outer, [inner])


def _distance(ref: ShapelyVerifier, seg: Line | Arc) -> float:
    """The reference's own distance: from what it checks to what it checks against."""
    if isinstance(seg, Arc):
        gs: list[object] = list(ref.arc_region(seg))
    elif seg.length <= 1e-9:
        gs = [ShPoint(seg.a)]
    else:
        gs = [LineString([seg.a, seg.b])]
    return min(float(shapely.distance(g, o)) for g in gs for o in ref._geoms)


def _agree(fast: Verifier, ref: ShapelyVerifier, seg: Line | Arc) -> None:
    a, b = fast.segment_clear(seg), ref.segment_clear(seg)
    if a == b:
        return
    assert not a, f"the compiled check passed what the reference refuses: {seg}"
    threshold = ref._d if ref._d > 0.0 else 0.0
    assert _distance(ref, seg) <= threshold + 10 * SLIVER, seg


polygons = st.builds(
    lambda cx, cy, r, k, seed, kind: (
        _holed(cx, cy, r) if kind == 2 else _star(cx, cy, r, k, seed, kind == 0)
    ),
    st.floats(-60, 60),
    st.floats(-60, 60),
    st.floats(1.0, 30.0),
    st.integers(3, 9),
    st.integers(0, 10_000),
    st.integers(0, 2),
)
margins = st.sampled_from([2.0, 0.5, 1e-8, 0.0, -1.0])


@settings(max_examples=300, deadline=None)
@given(
    polys=st.lists(polygons, min_size=1, max_size=4),
    margin=margins,
    radius=st.floats(0.5, 60.0),
    cx=st.floats(-60, 60),
    cy=st.floats(-60, 60),
    a0=st.floats(-math.pi, math.pi),
    sweep=st.floats(-2 * math.pi, 2 * math.pi),
    chord=st.sampled_from([0.001, 0.01, 0.1]),
)
def test_arcs_agree_with_the_reference(polys, margin, radius, cx, cy, a0, sweep, chord) -> None:
    fast, ref = Verifier(polys, margin, chord), ShapelyVerifier(polys, margin, chord)
    _agree(fast, ref, Arc((cx, cy), radius, a0, sweep))


@settings(max_examples=300, deadline=None)
@given(
    polys=st.lists(polygons, min_size=1, max_size=4),
    margin=margins,
    ax=st.floats(-80, 80),
    ay=st.floats(-80, 80),
    bx=st.floats(-80, 80),
    by=st.floats(-80, 80),
    point=st.booleans(),
)
def test_lines_and_points_agree_with_the_reference(polys, margin, ax, ay, bx, by, point) -> None:
    fast, ref = Verifier(polys, margin, 0.01), ShapelyVerifier(polys, margin, 0.01)
    seg = Line((ax, ay), (ax, ay) if point else (bx, by))
    _agree(fast, ref, seg)
    p = (ax, ay)
    a, b = fast.point_clear(p), ref.point_clear(p)
    if a != b:
        assert not a
        assert ref.point_clearance(p) <= max(ref._d, 0.0) + 10 * SLIVER


@settings(max_examples=200, deadline=None)
@given(
    margin=st.sampled_from([2.0, 0.5]),
    off=st.floats(-1e-6, 1e-6),
    y=st.floats(-5.0, 15.0),
    along=st.booleans(),
)
def test_borderline_lines_decide_conservatively(margin, off, y, along) -> None:
    """Lines at the threshold distance (± 1 µm) from a square's edge or its corner."""
    sq = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    fast, ref = Verifier([sq], margin, 0.01), ShapelyVerifier([sq], margin, 0.01)
    x = 10.0 + margin - 1e-7 + off
    seg = Line((x, y), (x, y + 3.0)) if along else Line((x, y), (x + 5.0, y - 4.0))
    _agree(fast, ref, seg)


def test_inside_a_hole_and_around_the_obstacle() -> None:
    holed = _holed(0.0, 0.0, 20.0)  # hole: the square of half-width 12
    fast = Verifier([holed], 2.0, 0.01)
    assert fast.segment_clear(Line((-5.0, 0.0), (5.0, 0.0)))  # 7 m from the hole's walls
    assert not fast.segment_clear(Line((-11.0, 0.0), (5.0, 0.0)))  # 1 m from a wall
    assert fast.segment_clear(Arc((0.0, 0.0), 5.0, 0.0, 2 * math.pi))
    assert not fast.segment_clear(Arc((0.0, 0.0), 10.5, 0.0, 0.3))
    # an arc whose region (30 to 30.0375 m from the centre there) holds a small obstacle
    # whole, 1 cm from the region's edges: only the containment test can see it
    tiny = Polygon([(30.01, 0.0), (30.02, 0.0), (30.02, 0.005)])
    arc = Arc((0.0, 0.0), 30.0, -0.1, 0.2)
    for v in (Verifier([tiny], 0.001, 0.1), ShapelyVerifier([tiny], 0.001, 0.1)):
        assert not v.segment_clear(arc)


def test_zero_margin_allows_touching_but_not_entering() -> None:
    sq = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    for v in (Verifier([sq], 0.0, 0.01), ShapelyVerifier([sq], 0.0, 0.01)):
        assert v.segment_clear(Line((-5.0, 0.0), (15.0, 0.0)))  # along the edge
        assert v.segment_clear(Line((10.0, 10.0), (10.0, 10.0)))  # on the corner
        assert not v.segment_clear(Line((-5.0, 1.0), (15.0, 1.0)))
        assert not v.segment_clear(Line((5.0, 5.0), (5.0, 5.0)))
        assert v.point_clear((5.0, 5.0))  # no margin: any start is allowed
        r = 5 * math.sqrt(2) - 0.05
        assert v.segment_clear(Arc((-5.0, -5.0), r, 0.0, math.pi / 2))
        assert not v.segment_clear(Arc((-5.0, -5.0), r + 0.2, 0.0, math.pi / 2))


def test_without_obstacles_everything_is_clear() -> None:
    v = Verifier([], 2.0, 0.01)
    assert v.segment_clear(Line((0.0, 0.0), (1.0, 1.0)))
    assert v.segment_clear(Arc((0.0, 0.0), 3.0, 0.0, 1.0))
    assert v.point_clear((0.0, 0.0))
    assert v.first_blocked(FlyablePath((Line((0.0, 0.0), (1.0, 0.0)),))) is None
