import math

import pytest
from shapely.geometry import Point, Polygon

from uavfleet.geometry import ObstacleMap, inflate, inflation_radius

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]


def test_inflated_square_keeps_margin_everywhere():
    (poly,) = inflate([Polygon(SQUARE)], 2.0)
    raw = Polygon(SQUARE)
    # every boundary point of the inflated polygon is at least the margin away
    ring = poly.exterior
    for k in range(400):
        p = ring.interpolate(k / 400, normalized=True)
        assert raw.distance(p) >= 2.0 - 1e-9
    assert raw.distance(Point(12.0 + 0.05, 5)) > 2.0
    assert inflation_radius(2.0) == pytest.approx(2.0 / math.cos(math.pi / 16))


def test_overlapping_margins_merge():
    a = [(0, 0), (10, 0), (10, 10), (0, 10)]
    b = [(13, 0), (23, 0), (23, 10), (13, 10)]  # 3 m gap < 2 * 2 m margin
    m = ObstacleMap({"a": a, "b": b}, margin=2.0)
    assert len(m.polygons) == 1
    assert m.components[0].sources == frozenset({"a", "b"})
    m0 = ObstacleMap({"a": a, "b": b}, margin=1.0)
    assert len(m0.polygons) == 2


def test_add_remove_updates_index():
    m = ObstacleMap({"a": SQUARE}, margin=1.0)
    assert m.index.segment_free((20, -5), (20, 15))
    m.add("b", [(18, 0), (22, 0), (22, 10), (18, 10)])
    assert not m.index.segment_free((20, -5), (20, 15))
    m.remove("b")
    assert m.index.segment_free((20, -5), (20, 15))
    assert m.ids == ("a",)


def test_boundary_touch_is_free_interior_is_not():
    m = ObstacleMap({"a": SQUARE}, margin=0.0)
    idx = m.index
    assert idx.is_free((10.0, 5.0))
    assert idx.segment_free((10, -5), (10, 15))  # along an edge
    assert idx.segment_free((-5, -5), (0, 0))  # ends on a vertex
    assert not idx.segment_free((0, 0), (10, 10))  # diagonal through the interior
    hit = idx.first_hit((-5, 5), (15, 5))
    assert (
        hit is not None
        and hit.point == pytest.approx((0.0, 5.0))
        and hit.distance == pytest.approx(5.0)
    )
    assert idx.clearance((13, 5)) == pytest.approx(3.0)
