"""The flyable planner's segment check against a slow oracle (dense samples of the arc or
line and shapely distances): it never passes a segment that comes closer than the margin,
and it is conservative by no more than its chord error."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, MultiPoint, Polygon

from uavfleet.planning.dubins import Arc, Line
from uavfleet.planning.flyable import Verifier

MARGIN = 2.0


def _polygon(cx: float, cy: float, r: float, k: int, seed: int) -> Polygon:
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0, 2 * math.pi, size=k))
    rad = r * rng.uniform(0.4, 1.0, size=k)
    return Polygon(np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], axis=1)).convex_hull


def _oracle_distance(seg: Arc | Line, poly: Polygon, n: int = 20_000) -> float:
    pts = seg.points_at(np.linspace(0.0, seg.length, n))
    return float(MultiPoint([tuple(p) for p in pts]).distance(poly))


@settings(max_examples=150, deadline=None)
@given(
    radius=st.floats(1.0, 60.0),
    a0=st.floats(-math.pi, math.pi),
    sweep=st.floats(-2 * math.pi + 0.01, 2 * math.pi - 0.01),
    ox=st.floats(-80, 80),
    oy=st.floats(-80, 80),
    size=st.floats(1.0, 30.0),
    k=st.integers(3, 8),
    seed=st.integers(0, 1000),
)
def test_arc_check_is_conservative_and_tight(radius, a0, sweep, ox, oy, size, k, seed) -> None:
    if abs(sweep) < 1e-3:
        return
    poly = _polygon(ox, oy, size, k, seed)
    v = Verifier([poly], MARGIN, chord_error_m=0.01)
    arc = Arc((0.0, 0.0), radius, a0, sweep)
    d = _oracle_distance(arc, poly)
    ok = v.segment_clear(arc)
    if d < MARGIN - 1e-6:
        assert not ok, f"passed an arc {d:.6f} m from the obstacle"
    # samples are at most (spacing / 2)^2 / (2 R) + spacing / 2 off the true closest point
    spacing = arc.length / 20_000
    slack = 0.01 + spacing + 1e-6
    if d > MARGIN + slack:
        assert ok, f"refused an arc {d:.6f} m from the obstacle"


@settings(max_examples=100, deadline=None)
@given(
    ax=st.floats(-50, 50),
    ay=st.floats(-50, 50),
    bx=st.floats(-50, 50),
    by=st.floats(-50, 50),
    ox=st.floats(-60, 60),
    oy=st.floats(-60, 60),
    size=st.floats(1.0, 30.0),
    seed=st.integers(0, 1000),
)
def test_line_check_matches_the_distance(ax, ay, bx, by, ox, oy, size, seed) -> None:
    poly = _polygon(ox, oy, size, 6, seed)
    v = Verifier([poly], MARGIN, chord_error_m=0.01)
    line = Line((ax, ay), (bx, by))
    d = (
        LineString([line.a, line.b]).distance(poly)
        if line.length > 0
        else poly.distance(MultiPoint([line.a]))
    )
    ok = v.segment_clear(line)
    if d < MARGIN - 1e-6:
        assert not ok
    if d > MARGIN + 1e-6:
        assert ok


def test_zero_margin_allows_touching_but_not_entering() -> None:
    sq = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    v = Verifier([sq], 0.0, chord_error_m=0.01)
    assert v.segment_clear(Line((-5.0, 0.0), (15.0, 0.0)))  # along the edge
    assert not v.segment_clear(Line((-5.0, 1.0), (15.0, 1.0)))
    # an arc grazing the corner from outside (centre at (-5, -5), radius 5*sqrt(2) - 0.05)
    r = 5 * math.sqrt(2) - 0.05
    assert v.segment_clear(Arc((-5.0, -5.0), r, 0.0, math.pi / 2))
    assert not v.segment_clear(Arc((-5.0, -5.0), r + 0.2, 0.0, math.pi / 2))
