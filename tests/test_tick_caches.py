"""The tick's short cuts give what they stand for: a pop-up track's shapes are the pop-up's
own (``PopUp.shape_at``), coordinate for coordinate, at any sequence of times; the fleet's
safety measurement is the per-UAV one's."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.sim.knowledge import PopUpTrack
from uavfleet.world import PopUp

coord = st.floats(-1e4, 1e4, allow_nan=False) | st.sampled_from([0.0, -0.0])
speed = st.sampled_from([0.0, -0.0, 1.5, -3.0]) | st.floats(-50, 50, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    x=coord,
    y=coord,
    v=st.tuples(speed, speed),
    appears=st.floats(0, 100, allow_nan=False),
    times=st.lists(st.floats(0, 200, allow_nan=False) | st.sampled_from([0.1, 0.2]), max_size=12),
)
def test_track_shapes_are_the_popups(
    x: float, y: float, v: tuple[float, float], appears: float, times: list[float]
) -> None:
    p = PopUp("p", ((x, y), (x + 10.0, y), (x + 10.0, y + 5.0), (x, y + 5.0)), appears, v)
    tr = PopUpTrack(p)
    for t in [*times, *times[::-1]]:
        got, want = tr.shape_at(t), p.shape_at(t)
        a = shapely.get_coordinates(got)
        b = shapely.get_coordinates(want)
        assert a.tobytes() == b.tobytes()  # the same floats, signed zeros too
        assert np.array_equal(np.signbit(a), np.signbit(b))


@pytest.mark.parametrize("seed", range(4))
def test_fleet_measurement_with_a_popup_named_like_an_obstacle(seed: int) -> None:
    """The fleet's measurement hands the pop-ups' distances on only where a margin event
    may follow; with a pop-up that has an obstacle's id (a scenario that was not
    validated) too, it gives the per-UAV calls' events and counters."""
    from shapely.geometry import Polygon

    from uavfleet.geometry import MarginGeometry
    from uavfleet.sim.safety import SafetyMonitor

    rng = np.random.default_rng(seed)

    def poly(spread: float) -> Polygon:
        cx, cy = rng.uniform(0, spread, 2)
        w, h = rng.uniform(2, 15, 2)
        return Polygon([(cx, cy), (cx + w, cy), (cx + w, cy + h), (cx, cy + h)])

    statics = {f"o{i}": poly(60) for i in range(6)}
    one = SafetyMonitor(MarginGeometry(statics, margin_m=3.0), separation_m=2.0)
    many = SafetyMonitor(MarginGeometry(statics, margin_m=3.0), separation_m=2.0)
    ids = [f"u{i}" for i in range(20)]
    pos = rng.uniform(0, 60, (20, 2))
    popups = {"o1": poly(60), "p": poly(60)}
    events = 0
    for k in range(80):
        new = pos + rng.normal(0, 2.0, (20, 2))
        t = 0.1 * (k + 1)
        want = []
        for i, u in enumerate(ids):
            want += one.flown(t, u, tuple(map(float, pos[i])), tuple(map(float, new[i])), popups)
        got = many.flown_many(t, ids, pos, new, popups)
        assert [(e.t_s, e.type, e.data) for e in got] == [(e.t_s, e.type, e.data) for e in want]
        events += len(want)
        pos = new
    assert events > 0
    for attr in ("intrusions", "breaches", "min_clearance_m"):
        assert getattr(many, attr) == getattr(one, attr), attr


@pytest.mark.parametrize("seed", range(4))
def test_separation_screen_of_large_fleets_decides_like_the_pair_loop(seed: int) -> None:
    """The compiled screen of every pair, on fleets up to 200 with pairs at the limit, on
    top of each other, and pairs in a loss thrown far apart (their loss must end): the pair
    loop's losses in its order, its minimum and its open losses."""
    from uavfleet.geometry import MarginGeometry
    from uavfleet.sim.safety import SafetyMonitor

    rng = np.random.default_rng(seed)
    n = int(rng.integers(17, 201))
    ids = [f"u{i}" for i in range(n)]
    fast = SafetyMonitor(MarginGeometry({}, margin_m=0.0), separation_m=2.0)
    slow = SafetyMonitor(MarginGeometry({}, margin_m=0.0), separation_m=2.0)
    pos = rng.uniform(0, 3.0 * np.sqrt(n), (n, 2))
    lost = ended = 0
    for k in range(40):
        pos = pos + rng.normal(0, 0.5, (n, 2))
        if k % 4 == 0:
            pos[1] = pos[0] + (2.0, 0.0)  # exactly at the limit
            pos[3] = pos[2]  # on top of each other
        if k % 7 == 6 and slow._sep_lost:  # a pair in a loss, far apart at once
            a = sorted(slow._sep_lost)[0][0]
            pos[ids.index(a)] += (500.0, 0.0)
            ended += 1
        positions = {u: (float(x), float(y)) for u, (x, y) in zip(ids, pos, strict=True)}
        got = fast.separation(0.1 * k, positions)
        want = slow._separation_loop(0.1 * k, ids, positions)
        assert [e.data for e in got] == [e.data for e in want]
        assert fast.min_separation_m == slow.min_separation_m
        assert fast._sep_lost == slow._sep_lost
        lost += len(want)
    assert lost > 5 and ended > 0


@pytest.mark.parametrize("seed", range(6))
def test_task_completion_bound_only_leaves_out_segments_beyond_the_radius(seed: int) -> None:
    """Task completion measures only the segments the bound does not call far: numpy's
    bound (large fleets) calls far only segments that stay farther than the radius (GEOS'
    distance), also about the bound's edge, and agrees with the loop's bound elsewhere."""
    from uavfleet.sim.tasking import _FAR_TOL_M, beyond_reach

    rng = np.random.default_rng(seed)
    r = float(rng.choice([0.5, 2.0, 10.0]))
    edge = 0
    for _ in range(60):
        n = int(rng.integers(9, 80))
        a = rng.uniform(-500, 500, (n, 2))
        b = a + rng.normal(0, 5, (n, 2))
        g = b + rng.normal(0, 3 * r, (n, 2))
        for i in range(0, n, 3):  # ends exactly at length + r (+ tol) from the task
            u = (b[i] - a[i]) / max(np.hypot(*(b[i] - a[i])), 1e-12)
            g[i] = b[i] + u * (np.hypot(*(b[i] - a[i])) + r + _FAR_TOL_M * rng.choice([0, 1, 2]))
        pts = [[(float(x), float(y)) for x, y in m] for m in (a, b, g)]
        got = beyond_reach(*pts, r)
        loop = beyond_reach(*(m[:8] for m in pts), r)  # the loop's bound
        segs = shapely.linestrings(np.stack([a, b], axis=1))
        d = shapely.distance(segs, shapely.points(g))
        for i in range(n):
            if got[i]:
                assert d[i] > r
        assert sum(x != y for x, y in zip(got[:8], loop, strict=True)) <= 1
        bound = np.hypot(*(b - g).T) - np.hypot(*(b - a).T) - r - _FAR_TOL_M
        edge += int((np.abs(bound) < 1e-9).sum())
    assert edge > 20
