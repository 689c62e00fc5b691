"""The corner rounding's length estimate (``_rounding.settle``), which lets the flyable
planner skip assembling a candidate that cannot beat the best so far: on random polylines
and poses (short legs, S-bends, merged and dropped corners, repeated points, far-off
coordinates) the estimate is within its slack of the assembled path's float length, so a
candidate it calls "surely not shorter" is not shorter; the assembled path is
``round_polyline``'s, bit for bit; and a run-out before it adds the line as ``path_from``
does."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.planning._rounding import settle
from uavfleet.planning.dubins import Line, path_from
from uavfleet.planning.flyable import round_polyline

coord = st.floats(-300.0, 300.0, allow_nan=False)


def _check(start, heading, poly, radius, direction) -> bool:
    r, why = settle(start, heading, poly, radius, direction)
    ref, ref_why = round_polyline(start, heading, poly, radius, direction)
    assert why == ref_why
    assert (r is None) == (ref is None)
    if r is None:
        return False
    # the estimate before the path is assembled, then the path itself
    est, slack = r.estimate, r.slack
    path = r.path()
    assert path == ref and path.length == ref.length
    assert r.path() is path  # assembled once
    assert abs(est - path.length) <= slack
    assert r.surely_not_shorter(path.length - slack - 1e-3) or slack > 0.5
    assert not r.surely_not_shorter(path.length + 1e-9)
    assert slack < 1e-4 + 1e-11 * abs(est)  # small enough to rule candidates out
    return True


@settings(max_examples=800, deadline=None)
@given(
    start=st.tuples(coord, coord),
    heading=st.floats(-4.0, 4.0),
    rest=st.lists(st.tuples(coord, coord), min_size=0, max_size=10),
    radius=st.sampled_from([0.5, 3.0, 10.0, 25.0, 80.0]),
    direction=st.sampled_from([1.0, -1.0]),
)
def test_estimate_within_slack_on_random_polylines(start, heading, rest, radius, direction):
    _check(start, heading, [start, *rest], radius, direction)


@settings(max_examples=400, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    direction=st.sampled_from([1.0, -1.0]),
    far=st.sampled_from([0.0, 5e3, 5e5]),
)
def test_estimate_on_close_corners_far_from_the_origin(seed, direction, far) -> None:
    """Zigzags with legs about a turn radius long (merges and drops), at UTM-size
    coordinates too, where the assembled points carry the most rounding."""
    rng = np.random.default_rng(seed)
    radius = float(rng.uniform(1.0, 30.0))
    n = int(rng.integers(2, 14))
    steps = rng.normal(size=(n, 2)) * radius * rng.uniform(0.2, 4.0)
    if n > 3:
        steps[int(rng.integers(1, n))] = 0.0  # a repeated vertex
    pts = np.cumsum(steps, axis=0) + far
    poly = [(float(x), float(y)) for x, y in pts]
    h = float(rng.uniform(-math.pi, math.pi))
    _check(poly[0], h, poly, radius, direction)


def test_estimate_is_met_on_many_settled_routes() -> None:
    """The sweep above is not vacuous: most random routes settle into a path."""
    rng = np.random.default_rng(7)
    settled = 0
    for _ in range(300):
        pts = np.cumsum(rng.normal(size=(6, 2)) * 40.0, axis=0)
        poly = [(float(x), float(y)) for x, y in pts]
        settled += _check(poly[0], float(rng.uniform(-3, 3)), poly, 10.0, 1.0)
    assert settled > 150


@settings(max_examples=200, deadline=None)
@given(
    start=st.tuples(coord, coord),
    heading=st.floats(-4.0, 4.0),
    rest=st.lists(st.tuples(coord, coord), min_size=1, max_size=6),
    run=st.floats(1.0, 100.0),
)
def test_run_out_prefix_is_path_from(start, heading, rest, run) -> None:
    s1 = (start[0] + run * math.cos(heading), start[1] + run * math.sin(heading))
    poly = [s1, *rest]
    r, _ = settle(s1, heading, poly, 10.0, -1.0)
    if r is None:
        return
    pre = Line(start, s1)
    rp = r.with_prefix(pre)
    want = path_from([pre, *r.path().segments])
    assert abs(rp.estimate - want.length) <= rp.slack
    got = rp.path()
    assert got == want and got.length == want.length
