"""Self-touching obstacles and point contacts.

Regressions: repairing a self-touching obstacle kept only its largest part (the rest
vanished from the map), and at margin 0 whether two free regions touching in one point
were connected depended on the query's alignment (a line exactly through the contact
passed, any other query went around). The convention now, everywhere: **a point contact
between obstacles blocks passage**.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from uavfleet.geometry import ObstacleMap, inflate_one
from uavfleet.planning import PLANNERS, PlanStatus, make_planner

NAMES = PLANNERS.names()

# one ring visiting (10, 10) twice: two squares touching at that vertex
FIGURE_EIGHT = [(0, 0), (10, 0), (10, 10), (20, 10), (20, 20), (10, 20), (10, 10), (0, 10)]
# a triangle with a zero-width spike out to (3, 0)
SPIKED = [(1.0, 0.0), (3.0, 0.0), (1.0, 0.0), (0.5, 0.8), (0.0, 0.0)]


def box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


# -- every part kept ----------------------------------------------------------------------


@pytest.mark.parametrize("margin", [0.0, 1.0])
def test_a_self_touching_obstacle_keeps_every_part(margin: float) -> None:
    m = ObstacleMap({"eight": FIGURE_EIGHT}, margin=margin)
    for centre in [(5.0, 5.0), (15.0, 15.0)]:
        assert not m.index.is_free(centre), centre
    grown = inflate_one(Polygon(FIGURE_EIGHT), margin)
    assert grown.area >= 200.0 - 1e-9  # both squares


@pytest.mark.parametrize("name", NAMES)
def test_planners_go_around_both_parts_of_a_self_touching_obstacle(name: str) -> None:
    p = make_planner(name, [FIGURE_EIGHT], margin_m=0.0)
    for a, b in [((-5.0, 5.0), (25.0, 5.0)), ((15.0, 5.0), (15.0, 25.0))]:
        r = p.plan(a, b)
        assert r.ok
        line = LineString(r.path)
        for part in (box(0, 0, 10, 10), box(10, 10, 20, 20)):
            assert line.intersection(Polygon(part).buffer(-1e-6)).length == 0.0


def test_a_spike_split_off_by_the_repair_keeps_its_margin() -> None:
    m = ObstacleMap({"s": SPIKED}, margin=1.0)
    assert not m.index.is_free((3.5, 0.0))  # 0.5 m from the spike's tip
    assert not m.index.is_free((2.5, 0.9))  # 0.9 m above the spike
    assert m.index.is_free((4.1, 0.0))


# -- point contacts block -----------------------------------------------------------------


def corner_pair() -> list[list[tuple[float, float]]]:
    return [box(0, 0, 10, 10), box(10, 10, 20, 20)]  # touching at (10, 10)


def test_the_segment_checker_blocks_a_point_contact() -> None:
    m = ObstacleMap(corner_pair(), margin=0.0)
    assert len(m.polygons) == 1  # fused into one obstacle
    assert not m.index.segment_free((20.0, 0.0), (0.0, 20.0))  # exactly through it
    assert not m.index.segment_free((19.0, 0.0), (0.0, 21.0))  # next to it
    assert not m.index.is_free((10.0, 10.0))
    # a free segment near, not through, is still free
    assert m.index.segment_free((10.5, 0.0), (10.5, 9.5))


@pytest.mark.parametrize("name", NAMES)
def test_every_alignment_goes_around_a_point_contact(name: str) -> None:
    p = make_planner(name, corner_pair(), margin_m=0.0)
    vg = make_planner("visibility_graph", corner_pair(), margin_m=0.0)
    rng = np.random.default_rng(7)
    c = (10.0, 10.0)
    n = 0
    for k in range(60):
        # from below-right to above-left of the contact, some exactly through it
        t = float(rng.uniform(0.05, 0.95)) if k % 3 else 0.5
        d = float(rng.uniform(2.0, 9.0))
        a = (c[0] + d * math.cos(-math.pi * t / 2), c[1] + d * math.sin(-math.pi * t / 2))
        b = (2 * c[0] - a[0], 2 * c[1] - a[1])  # exactly opposite: the line passes c
        if k % 2:
            b = (b[0] - float(rng.uniform(0, 1)), b[1] + float(rng.uniform(0, 1)))
        r = p.plan(a, b)
        assert r.status is PlanStatus.EXACT
        assert LineString(r.path).distance(Point(c)) > 1e-5, (a, b, r.path)
        best = vg.plan(a, b).length
        if getattr(p, "shortest", True):
            assert r.length == pytest.approx(best, rel=1e-9)
        else:  # the paper's Algorithm 1 may be longer, never shorter
            assert r.length >= best * (1 - 1e-9)
        assert p.lengths([a], [b])[0, 0] == pytest.approx(r.length, rel=1e-9)
        n += 1
    assert n == 60


@pytest.mark.parametrize("name", NAMES)
def test_a_hole_touching_its_shell_is_closed_for_every_alignment(name: str) -> None:
    shell = box(0, 0, 40, 40)
    hole = [(0.0, 20.0), (20.0, 10.0), (20.0, 30.0)]  # touches the shell at (0, 20)
    poly = Polygon(shell, [hole])
    assert poly.is_valid
    p = make_planner(name, [poly], margin_m=0.0)
    inside = (10.0, 20.0)
    # exactly through the contact, and off it: both closed
    assert p.plan((-5.0, 20.0), inside).status is PlanStatus.NO_PATH
    assert p.plan((-5.0, 21.0), inside).status is PlanStatus.NO_PATH
    assert np.isinf(p.lengths([(-5.0, 20.0)], [inside])).all()
    # inside the pocket: still fine
    assert p.plan(inside, (15.0, 22.0)).ok


@pytest.mark.parametrize("name", NAMES)
def test_a_vertex_touching_an_edge_blocks(name: str) -> None:
    # a triangle's apex touching the middle of a square's bottom edge
    tri = [(5.0, 0.0), (0.0, -8.0), (10.0, -8.0)]
    p = make_planner(name, [box(0, 0, 10, 10), tri], margin_m=0.0)
    a, b = (1.0, -1.0), (9.0, -1.0)  # in the two notches either side of the apex
    r = p.plan(a, b)
    assert r.ok and LineString(r.path).distance(Point(5.0, 0.0)) > 1e-5
    assert r.length > 10.0
