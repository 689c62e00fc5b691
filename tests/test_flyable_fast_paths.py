"""The flyable planner's quick paths give the plans of the plain ones, bit for bit: the
compiled segment checks against the shapely reference, and the free-line screen of the
per-width polyline queries against asking the polyline planner every time, the candidates
checked shortest first against checking them in order (the same pick), on random maps
with random poses (run-outs and pop-up obstacles included). Also: the screen never calls
free what the map's index or the polyline planner would not."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavfleet.planning import IntersectionPlanner
from uavfleet.planning._verify import FreeScreen, ShapelyVerifier
from uavfleet.planning.flyable import FlyablePlanner, FlyableResult
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points


class _Reference(FlyablePlanner):
    """The planner as it was: shapely checks, every polyline query asked, the plain
    rounding, the candidates checked in order."""

    verifier_type = ShapelyVerifier
    quick_screen = False
    fast_rounding = False
    ordered_checks = False


def _same(a: FlyableResult, b: FlyableResult) -> None:
    assert a.status is b.status
    assert a.path == b.path  # the same floats in every segment
    for f in ("length", "lower_bound", "clearance_m"):
        x, y = getattr(a, f), getattr(b, f)
        assert x == y or (math.isinf(x) and math.isinf(y)), f
    assert (a.variant, a.reason, a.candidates) == (b.variant, b.reason, b.candidates)


def _case(seed: int, queries: int = 6):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 25))
    obs = random_obstacles(n, rng)
    side = map_side(n)
    radius = float(rng.uniform(2.0, 25.0))
    margin = float(rng.choice([0.0, 1.0, 2.0, 5.0]))
    qs = list(
        zip(
            random_points(queries, rng, side),
            [float(h) for h in rng.uniform(-math.pi, math.pi, size=queries)],
            random_points(queries, rng, side),
            strict=True,
        )
    )
    popup = random_obstacles(1, rng)[0]
    return obs, radius, margin, qs, popup


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 100_000), exhaustive=st.booleans())
def test_plans_equal_the_reference(seed: int, exhaustive: bool) -> None:
    obs, radius, margin, qs, popup = _case(seed)
    fast = FlyablePlanner(obs, margin_m=margin, turn_radius_m=radius, exhaustive=exhaustive)
    ref = _Reference(obs, margin_m=margin, turn_radius_m=radius, exhaustive=exhaustive)
    for step in range(2):
        if step == 1:  # a pop-up: both rebuild what they keep
            fast.add_obstacle("popup", popup)
            ref.add_obstacle("popup", popup)
        for s, h, g in qs:
            _same(fast.plan(s, h, g), ref.plan(s, h, g))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 100_000), grow=st.sampled_from([0.0, 1.0, 10.0]))
def test_screen_is_one_sided(seed: int, grow: float) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 20))
    obs = random_obstacles(n, rng)
    side = map_side(n)
    planner = IntersectionPlanner(obs, margin_m=2.0 + grow)
    m = planner.obstacle_map
    screen = FreeScreen(m.local_polygons, m.origin, m.local_limit_m)
    pts = random_points(30, rng, side)
    # points on and near the inflated boundaries too, where one-sidedness matters
    for poly in m.polygons[:3]:
        xy = np.asarray(poly.exterior.coords)[:4]
        pts += [(float(x), float(y)) for x, y in xy]
        pts += [(float(x) + 1e-10, float(y)) for x, y in xy]
    saw_free = False
    for p in pts:
        if screen.clearly_free(p):
            saw_free = True
            assert m.index.is_free(p), p
    for a, b in zip(pts[::2], pts[1::2], strict=False):
        if screen.clearly_free(a, b):
            r = planner.plan(a, b)
            assert r.ok and r.path == (a, b), (a, b)
    assert saw_free or n > 15


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 100_000), chord=st.sampled_from([0.001, 0.01, 0.5]))
def test_polyline_array_is_the_polyline(seed: int, chord: float) -> None:
    obs, radius, margin, qs, _ = _case(seed, queries=3)
    planner = FlyablePlanner(obs, margin_m=margin, turn_radius_m=radius)
    for s, h, g in qs:
        r = planner.plan(s, h, g)
        if r.path is not None:
            a = np.asarray(r.path.polyline(chord), dtype=np.float64)
            b = r.path.polyline_array(chord)
            assert a.shape == b.shape and np.array_equal(a, b)


def _densify_loop(path, step):
    """The samples of ``_densify`` one by one (its former loop)."""
    pts, seg = [path[0]], [0]
    for k in range(len(path) - 1):
        a, b = path[k], path[k + 1]
        n = max(1, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / step))
        for m in range(1, n + 1):
            f = m / n
            pts.append((a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])))
            seg.append(k if m < n else k + 1)
    return np.asarray(pts, dtype=np.float64), seg


@settings(max_examples=200, deadline=None)
@given(
    path=st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), min_size=2, max_size=8),
    step=st.sampled_from([0.3, 1.0, 57.0, 1e5]),
)
def test_densify_gives_the_loops_samples(path, step) -> None:
    from uavfleet.planning.flyable import _densify

    a, sa = _densify(path, step)
    b, sb = _densify_loop(path, step)
    assert np.array_equal(a, b) and sa == sb
