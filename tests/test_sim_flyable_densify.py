"""The simulator's drawing of a flyable plan (``sim.flyable.densify``: one numpy pass over
all arcs) against its segment-by-segment reference (``densify_reference``), bit for bit:
plans rounded from random polylines and poses (both start turns, many radii), holding
circles after a run-out, single segments and degenerate paths."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.planning.dubins import Arc, FlyablePath, Line
from uavfleet.planning.flyable import round_polyline
from uavfleet.sim.flyable import densify, densify_reference

coord = st.floats(-500.0, 500.0, allow_nan=False)


def _same(path: FlyablePath, radius: float) -> None:
    a, b = densify(path, radius), densify_reference(path, radius)
    assert a[0].shape == b[0].shape and a[1].shape == b[1].shape
    assert a[0].tobytes() == b[0].tobytes()
    assert a[1].tobytes() == b[1].tobytes()
    assert a[0].dtype == np.float64 and a[1].dtype == np.float64


@settings(max_examples=400, deadline=None)
@given(
    start=st.tuples(coord, coord),
    heading=st.floats(-4.0, 4.0),
    rest=st.lists(st.tuples(coord, coord), min_size=1, max_size=8),
    radius=st.sampled_from([0.1, 1.0, 3.0, 10.0, 25.0, 80.0, 400.0]),
    direction=st.sampled_from([1.0, -1.0]),
    far=st.sampled_from([0.0, 3e5]),
)
def test_densify_is_the_reference_on_rounded_plans(start, heading, rest, radius, direction, far):
    s = (start[0] + far, start[1] - far)
    poly = [s, *((x + far, y - far) for x, y in rest)]
    path, _ = round_polyline(s, heading, poly, radius, direction)
    if path is not None:
        _same(path, radius)
        _same(path, 0.5 * radius)  # a plan drawn for another radius's chords


@settings(max_examples=200, deadline=None)
@given(
    c=st.tuples(coord, coord),
    r=st.floats(0.05, 300.0),
    a0=st.floats(-7.0, 7.0),
    sweep=st.floats(-7.0, 7.0).filter(lambda v: abs(v) > 1e-9),
    run=st.floats(0.0, 200.0),
)
def test_densify_is_the_reference_on_circles_and_single_arcs(c, r, a0, sweep, run) -> None:
    arc = Arc(c, r, a0, sweep)
    _same(FlyablePath((arc,)), r)
    full = Arc(c, r, a0, math.copysign(2.0 * math.pi, sweep))
    start = full.start
    head = (start[0] - run * math.cos(full.start_heading), start[1] - run * math.sin(a0))
    _same(FlyablePath((Line(head, start), full)), r)


def test_densify_degenerate_paths() -> None:
    p = (3.0, -4.0)
    _same(FlyablePath((Line(p, p),)), 10.0)
    _same(FlyablePath((Line(p, (10.0, 2.0)), Line((10.0, 2.0), (11.0, 2.0)))), 10.0)
    pts, ss = densify(FlyablePath((Arc((0.0, 0.0), 10.0, 0.0, math.pi),)), 10.0)
    assert ss[0] == 0.0 and ss[-1] == 10.0 * math.pi and len(ss) == len(pts) > 10
    assert np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 10.0)
