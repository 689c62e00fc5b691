"""The flyable planner: lines and arcs of radius >= R, margin kept (checked with shapely
against the raw obstacles), position and heading continuous, the start pose respected,
honest statuses; the arc tracker flies the plan within a stated cross-track error."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from uavfleet.errors import InputError
from uavfleet.geometry.inflate import inflation_radius
from uavfleet.planning.dubins import Arc, FlyablePath, Line, corner_arc, start_turn, wrap
from uavfleet.planning.flyable import FlyablePlanner, FlyableStatus, round_polyline
from uavfleet.planning.intersection import IntersectionPlanner
from uavfleet.planning.random_maps import map_side, random_obstacles, random_points
from uavfleet.vehicles import kinematics
from uavfleet.vehicles.arc_guidance import ArcTracker, project
from uavfleet.world import UAVSpec, UAVState

MARGIN = 2.0


def _check_path(path: FlyablePath, start, heading, goal, radius, raw, margin) -> None:
    """The path's contract, checked independently of the planner's own verifier."""
    assert math.hypot(path.start[0] - start[0], path.start[1] - start[1]) < 1e-9
    assert math.hypot(path.end[0] - goal[0], path.end[1] - goal[1]) < 1e-9
    if path.length > 1e-9:
        assert abs(wrap(path.start_heading - heading)) < 1e-9
    for gap, jump in path.joints():
        assert gap < 1e-7
        assert jump < 1e-7
    for g in path.segments:
        if isinstance(g, Arc):
            assert g.radius >= radius * (1 - 1e-12)
    # dense samples (1 mm chords): the margin holds up to the chord error
    line = LineString(path.polyline(0.001)) if path.length > 1e-9 else None
    if line is not None:
        for q in raw:
            assert line.distance(q) >= margin - 2e-3


def test_segments_lengths_and_poses() -> None:
    arc = Arc((0.0, 0.0), 10.0, -math.pi / 2, math.pi / 2)  # from (0,-10) heading east, left
    assert arc.start == pytest.approx((0.0, -10.0))
    assert arc.end == pytest.approx((10.0, 0.0))
    assert arc.start_heading == pytest.approx(0.0)
    assert arc.end_heading == pytest.approx(math.pi / 2)
    assert arc.length == pytest.approx(5 * math.pi)
    right = Arc((0.0, 0.0), 10.0, math.pi / 2, -math.pi / 2)  # from (0,10) heading east, right
    assert right.start_heading == pytest.approx(0.0)
    assert right.curvature == pytest.approx(-0.1)
    path = FlyablePath((Line((-5.0, -10.0), (0.0, -10.0)), arc))
    pts, _ = path.sample(np.linspace(0, path.length, 50))
    # every sample of the arc part lies on the circle
    on_arc = np.linspace(0, path.length, 50) > 5.0
    assert np.allclose(np.hypot(pts[on_arc, 0], pts[on_arc, 1]), 10.0)
    # heading is the direction of motion (finite differences)
    s = np.linspace(0, path.length, 2001)
    p2, h2 = path.sample(s)
    d = np.diff(p2, axis=0)
    fd = np.arctan2(d[:, 1], d[:, 0])
    assert np.max(np.abs((fd - h2[:-1] + np.pi) % (2 * np.pi) - np.pi)) < 0.01
    poly = path.polyline(0.01)
    assert LineString(poly).length == pytest.approx(path.length, rel=1e-3)


@given(
    x=st.floats(-50, 50),
    y=st.floats(-50, 50),
    h=st.floats(-math.pi, math.pi),
    r=st.floats(1.0, 30.0),
    side=st.sampled_from([1.0, -1.0]),
    tx=st.floats(-100, 100),
    ty=st.floats(-100, 100),
)
def test_start_turn_is_tangent_and_reaches_the_line(x, y, h, r, side, tx, ty) -> None:
    res = start_turn((x, y), h, r, side, (tx, ty))
    c = (x - side * r * math.sin(h), y + side * r * math.cos(h))
    if math.hypot(tx - c[0], ty - c[1]) < r * 1.000001:
        return  # inside (or on) the circle: None is allowed there
    assert res is not None
    arc, exit_p = res
    assert arc.start == pytest.approx((x, y), abs=1e-7)
    assert abs(wrap(arc.start_heading - h)) < 1e-9 or arc.length < 1e-9
    assert arc.direction == side or arc.length < 1e-9
    # the line from the exit point to the target leaves along the arc's end heading
    if math.hypot(tx - exit_p[0], ty - exit_p[1]) > 1e-6:
        to_t = math.atan2(ty - exit_p[1], tx - exit_p[0])
        assert abs(wrap(to_t - arc.end_heading)) < 1e-6
    assert 0.0 <= abs(arc.sweep) < 2 * math.pi


@given(
    a=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    ang=st.floats(-3.0, 3.0),
    r=st.floats(0.5, 20.0),
)
def test_corner_arc_is_tangent_to_both_legs(a, ang, r) -> None:
    corner = (a[0] + 100.0, a[1])
    nxt = (corner[0] + 100.0 * math.cos(ang), corner[1] + 100.0 * math.sin(ang))
    res = corner_arc(a, corner, nxt, r)
    if res is None:  # only a (numerically) straight corner has no arc
        assert abs(ang) < 1e-8
        return
    arc, t = res
    assert t == pytest.approx(r * math.tan(abs(ang) / 2))
    assert abs(wrap(arc.start_heading - 0.0)) < 1e-9
    assert abs(wrap(arc.end_heading - ang)) < 1e-9
    # the arc's ends lie on the legs
    assert arc.start[1] == pytest.approx(a[1], abs=1e-7)
    ex, ey = arc.end
    cross = (ex - corner[0]) * math.sin(ang) - (ey - corner[1]) * math.cos(ang)
    assert abs(cross) < 1e-6


def test_square_detour_keeps_margin_radius_and_start_heading() -> None:
    sq = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    raw = [Polygon(sq)]
    for h in (0.0, math.pi / 2, -math.pi / 2, math.pi):
        p = FlyablePlanner([sq], margin_m=MARGIN, turn_radius_m=5.0)
        r = p.plan((-20.0, 5.0), h, (30.0, 5.0))
        assert r.ok, r.reason
        _check_path(r.path, (-20.0, 5.0), h, (30.0, 5.0), 5.0, raw, MARGIN)
        assert r.length >= r.lower_bound - 1e-9
        assert r.clearance_m >= MARGIN - 1e-6


def _random_case(seed: int):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 16))
    obs = random_obstacles(n, rng)
    side = map_side(n)
    radius = float(rng.uniform(2.0, 20.0))
    starts = random_points(3, rng, side)
    goals = random_points(3, rng, side)
    heads = [float(h) for h in rng.uniform(-math.pi, math.pi, size=3)]
    return obs, radius, list(zip(starts, heads, goals, strict=True))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
@example(seed=508)
def test_random_maps_paths_respect_radius_margin_and_continuity(seed: int) -> None:
    obs, radius, queries = _random_case(seed)
    raw = [Polygon(o) for o in obs]
    planner = FlyablePlanner(obs, margin_m=MARGIN, turn_radius_m=radius)
    for s, h, g in queries:
        r = planner.plan(s, h, g)
        if r.status is FlyableStatus.INVALID_START:
            assert min(Polygon(o).distance(LineString([s, s]).centroid) for o in obs) < MARGIN
            continue
        if r.status is FlyableStatus.INVALID_GOAL:
            continue
        if r.status is FlyableStatus.NO_PATH:
            assert not IntersectionPlanner(obs, margin_m=MARGIN).plan(s, g).ok
            continue
        if not r.ok:
            assert r.status is FlyableStatus.CANNOT_ROUND and r.reason
            continue
        _check_path(r.path, s, h, g, radius, raw, MARGIN)
        # the lower bound hugs the margin's polygonal corner fans, circumscribed about the
        # exact margin with vertices up to inflation_radius(m) / m out (1.9 %), so a verified
        # arc may be shorter than it by up to that ratio (seed 508: 8.8e-6 shorter, its
        # least clearance 2.017 m of 2 m)
        assert r.length >= r.lower_bound * MARGIN / inflation_radius(MARGIN)


def test_most_random_queries_are_found() -> None:
    """A planner that gave up everywhere would pass the property test; this one must not."""
    found = tried = 0
    for seed in range(12):
        obs, radius, queries = _random_case(seed)
        planner = FlyablePlanner(obs, margin_m=MARGIN, turn_radius_m=radius)
        for s, h, g in queries:
            r = planner.plan(s, h, g)
            if r.status in (FlyableStatus.INVALID_START, FlyableStatus.INVALID_GOAL):
                continue
            tried += 1
            found += r.ok
    assert tried >= 15
    assert found >= 0.8 * tried


def test_narrow_gap_is_not_cut() -> None:
    """Two walls with a 6 m gap, margin 2, radius 10: the 2 m corridor left by the margin
    cannot be entered with a 10 m turn at the required angle; whatever is returned keeps
    the margin (here the planner goes around the walls)."""
    walls = [[(-50, -1), (-3, -1), (-3, 1), (-50, 1)], [(3, -1), (50, -1), (50, 1), (3, 1)]]
    raw = [Polygon(w) for w in walls]
    p = FlyablePlanner(walls, margin_m=MARGIN, turn_radius_m=10.0)
    r = p.plan((0.0, -30.0), math.pi, (0.0, 30.0))  # heading west, goal across the wall
    if r.ok:
        _check_path(r.path, (0.0, -30.0), math.pi, (0.0, 30.0), 10.0, raw, MARGIN)
    else:
        assert r.status is FlyableStatus.CANNOT_ROUND


def test_enclosed_goal_is_no_path_and_close_start_is_invalid() -> None:
    ring = [(-20, -20), (20, -20), (20, 20), (-20, 20)]
    hole = [(-10, -10), (10, -10), (10, 10), (-10, 10)]
    p = FlyablePlanner([Polygon(ring, [hole])], margin_m=1.0, turn_radius_m=2.0)
    r = p.plan((-40.0, 0.0), 0.0, (0.0, 0.0))
    assert r.status is FlyableStatus.NO_PATH and r.path is None and "free region" in r.reason
    r = p.plan((-20.5, 0.0), 0.0, (-40.0, 0.0))
    assert r.status is FlyableStatus.INVALID_START
    r = p.plan((-40.0, 0.0), 0.0, (-20.5, 0.0))
    assert r.status is FlyableStatus.INVALID_GOAL


def test_bad_arguments_are_input_errors() -> None:
    with pytest.raises(InputError, match="turn_radius_m"):
        FlyablePlanner([], turn_radius_m=0.0)
    with pytest.raises(InputError, match="turn_radius_m"):
        FlyablePlanner([], turn_radius_m=float("nan"))
    p = FlyablePlanner([], turn_radius_m=5.0)
    with pytest.raises(InputError, match="heading_rad"):
        p.plan((0, 0), float("inf"), (10, 0))
    with pytest.raises(InputError, match="start"):
        p.plan((0, float("nan")), 0.0, (10, 0))
    with pytest.raises(InputError, match="not on the map"):
        p.remove_obstacle("nope")


def test_goal_behind_turns_around_and_same_query_same_path() -> None:
    p = FlyablePlanner([], turn_radius_m=10.0)
    r1 = p.plan((0.0, 0.0), 0.0, (-50.0, 0.0))
    r2 = p.plan((0.0, 0.0), 0.0, (-50.0, 0.0))
    assert r1.ok and r1.path == r2.path
    _check_path(r1.path, (0.0, 0.0), 0.0, (-50.0, 0.0), 10.0, [], 0.0)
    # a half turn (pi R) plus the rest: longer than the straight 50 m
    assert r1.length > 50.0 + 10.0


def test_goal_inside_both_turning_circles_uses_a_run_out() -> None:
    p = FlyablePlanner([], turn_radius_m=10.0)
    r = p.plan((0.0, 0.0), 0.0, (0.0, 1.0))  # 1 m to the left: inside the left circle
    assert r.ok
    _check_path(r.path, (0.0, 0.0), 0.0, (0.0, 1.0), 10.0, [], 0.0)


def test_round_polyline_merges_close_same_side_corners() -> None:
    # corners 1 m apart, each turning 30 degrees left: 10 m radius does not fit on 1 m
    poly = [(0.0, 0.0), (50.0, 0.0), (50.0 + math.cos(math.pi / 6), math.sin(math.pi / 6))]
    poly.append(
        (poly[-1][0] + 60 * math.cos(math.pi / 3), poly[-1][1] + 60 * math.sin(math.pi / 3))
    )
    path, why = round_polyline(poly[0], 0.0, poly, 10.0, 1.0)
    assert path is not None, why
    assert len(path.arcs) == 1
    assert path.arcs[0].sweep == pytest.approx(math.pi / 3)
    for gap, jump in path.joints():
        assert gap < 1e-9 and jump < 1e-9


def test_obstacle_added_and_removed() -> None:
    p = FlyablePlanner([], margin_m=MARGIN, turn_radius_m=5.0)
    free = p.plan((0.0, 0.0), 0.0, (100.0, 0.0))
    assert free.ok and free.length == pytest.approx(100.0)
    box = [(40.0, -10.0), (60.0, -10.0), (60.0, 10.0), (40.0, 10.0)]
    p.add_obstacle("box", box)
    r = p.plan((0.0, 0.0), 0.0, (100.0, 0.0))
    assert r.ok and r.length > 100.0
    _check_path(r.path, (0.0, 0.0), 0.0, (100.0, 0.0), 5.0, [Polygon(box)], MARGIN)
    p.remove_obstacle("box")
    assert p.plan((0.0, 0.0), 0.0, (100.0, 0.0)).length == pytest.approx(100.0)


def test_replanning_mid_flight_starts_at_the_current_pose() -> None:
    sq = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    p = FlyablePlanner([sq], margin_m=MARGIN, turn_radius_m=5.0)
    r = p.plan((-20.0, 5.0), 0.0, (30.0, 5.0))
    assert r.ok
    for s in (0.3 * r.length, 0.6 * r.length):
        x, y, h = r.path.pose_at(s)
        r2 = p.plan((x, y), h, (30.0, 5.0))
        assert r2.ok
        _check_path(r2.path, (x, y), h, (30.0, 5.0), 5.0, [Polygon(sq)], MARGIN)
        # flying on is never longer than the rest of the first plan by more than rounding
        assert r2.length <= r.length - s + 1e-6


def _fly(path: FlyablePath, spec: UAVSpec, radius: float, dt: float) -> tuple[float, bool]:
    """Fly ``path`` with the kinematic fixed-wing and the arc tracker; the largest
    cross-track error (m) sampled 8 times a tick, and whether the end was reached."""
    x, y, h = path.pose_at(0.0)
    state = UAVState(spec.id, 0.0, (x, y), h, spec.speed_mps)
    tr = ArcTracker.start(path, spec, radius)
    worst = 0.0
    for _ in range(int(path.length / (spec.speed_mps * dt)) + 400):
        tr, cmd = tr.command(spec, state, dt)
        if tr.done:
            return worst, True
        for q in kinematics.sweep(spec, state, cmd, dt, 8):
            pr = project(path, (float(q[0]), float(q[1])), tr.s - 1.0, tr.s + tr.window_m)
            worst = max(worst, abs(pr.cross_track_m))
        state = kinematics.step(spec, state, cmd, dt)
    return worst, False


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("dt", [0.1, 0.25])
def test_kinematic_fixed_wing_tracks_the_plan(seed: int, dt: float) -> None:
    """Planned with the vehicle's own minimum radius (feed-forward saturates on arcs), the
    flown track stays within ``(v dt)^2 / (2 R) + 1 cm`` of the plan: the error left by a
    tick that straddles a line/arc junction."""
    rng = np.random.default_rng(seed)
    obs = random_obstacles(12, rng)
    side = map_side(12)
    spec = UAVSpec("u", (0.0, 0.0), 0.0, 15.0, max_turn_rate_rad_s=float(rng.uniform(0.3, 1.0)))
    radius = spec.min_turn_radius_m
    planner = FlyablePlanner(obs, margin_m=MARGIN, turn_radius_m=radius)
    flown = 0
    for s, g in zip(random_points(4, rng, side), random_points(4, rng, side), strict=True):
        r = planner.plan(s, float(rng.uniform(-math.pi, math.pi)), g)
        if not r.ok:
            continue
        worst, reached = _fly(r.path, spec, radius, dt)
        assert reached
        assert worst <= (spec.speed_mps * dt) ** 2 / (2 * radius) + 0.01
        flown += 1
    assert flown >= 1


def test_tracker_recovers_from_an_offset_start() -> None:
    spec = UAVSpec("u", (0.0, 0.0), 0.0, 15.0, max_turn_rate_rad_s=0.5)
    path = FlyablePlanner([], turn_radius_m=30.0).plan((0.0, 0.0), 0.0, (400.0, 300.0)).path
    assert path is not None
    state = UAVState("u", 0.0, (0.0, 8.0), 0.3, 15.0)  # 8 m left, heading off by 0.3 rad
    tr = ArcTracker.start(path, spec, 30.0)
    errs = []
    for _ in range(400):
        tr, cmd = tr.command(spec, state, 0.1)
        if tr.done:
            break
        state = kinematics.step(spec, state, cmd, 0.1)
        errs.append(abs(tr.locate(state.position).cross_track_m))
    assert tr.done
    assert errs[0] > 5.0 and max(errs[-100:]) < 0.05


def test_unroundable_gap_falls_back_to_a_wider_route() -> None:
    """The polyline optimum threads a 2 m corridor (a 6 m gap less the margins) on a
    diagonal that a 10 m turn cannot fly; the planner must not return it, and finds the
    route around the wall's end instead (its variant says a width above 0 won)."""
    walls = [[(-200, -1), (-3, -1), (-3, 1), (-200, 1)], [(3, -1), (60, -1), (60, 1), (3, 1)]]
    raw = [Polygon(w) for w in walls]
    p = FlyablePlanner(walls, margin_m=MARGIN, turn_radius_m=10.0)
    r = p.plan((-30.0, -30.0), 0.0, (30.0, 30.0))
    assert r.ok, r.reason
    _check_path(r.path, (-30.0, -30.0), 0.0, (30.0, 30.0), 10.0, raw, MARGIN)
    assert r.lower_bound < 90.0  # through the gap
    assert max(x for x, _ in r.path.polyline()) > 60.0  # around the end
    assert "extra 0R" not in r.variant


def test_turn_radius_of_a_vehicle() -> None:
    from uavfleet.planning.flyable import turn_radius_of

    spec = UAVSpec("u", (0.0, 0.0), 0.0, 20.0, max_turn_rate_rad_s=0.5)
    assert turn_radius_of(spec) == pytest.approx(40.0)
    assert turn_radius_of(spec, 55.0) == pytest.approx(55.0)
    with pytest.raises(InputError, match=r"uavs\['u'\].min_turn_radius_m"):
        turn_radius_of(spec, -1.0)
    planner = FlyablePlanner([], turn_radius_m=30.0)
    with pytest.raises(InputError, match="exceeds"):
        planner.plan_for(spec, (0.0, 0.0), 0.0, (100.0, 0.0))
    ok = FlyablePlanner([], turn_radius_m=40.0).plan_for(spec, (0.0, 0.0), 0.0, (100.0, 0.0))
    assert ok.ok


def test_missing_jsbsim_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from uavfleet.errors import MissingExtraError
    from uavfleet.vehicles import jsbsim_model

    monkeypatch.setitem(sys.modules, "jsbsim", None)  # import fails as if not installed
    with pytest.raises(MissingExtraError, match=r"uavfleet\[jsbsim\]"):
        jsbsim_model.JSBSimAircraft()


def test_fly_path_drives_a_vehicle_step_to_the_end() -> None:
    from uavfleet.vehicles.arc_guidance import fly_path

    spec = UAVSpec("u", (0.0, 0.0), 0.0, 15.0, max_turn_rate_rad_s=0.5)
    sq = [(40.0, -10.0), (60.0, -10.0), (60.0, 10.0), (40.0, 10.0)]
    r = FlyablePlanner([sq], margin_m=MARGIN, turn_radius_m=30.0).plan(
        (0.0, 0.0), 0.0, (120.0, 0.0)
    )
    assert r.ok and r.path is not None
    tracker = ArcTracker.start(r.path, spec, 30.0)
    state = UAVState("u", 0.0, (0.0, 0.0), 0.0, 15.0)
    states, end = fly_path(
        tracker, spec, state, lambda s, c, dt: kinematics.step(spec, s, c, dt), 0.1
    )
    assert end.done
    assert states[0] == state
    # flown at 15 m/s: the flight takes the path's length (within a tick)
    assert states[-1].t_s == pytest.approx(r.length / 15.0, abs=0.15)
    assert (
        min(Polygon(sq).distance(LineString([s.position for s in states])), 99.0) >= MARGIN - 0.05
    )
    with pytest.raises(ValueError, match="dt_s"):
        fly_path(tracker, spec, state, lambda s, c, dt: s, 0.0)


def test_endpoint_just_outside_the_exact_margin_gets_a_clear_status() -> None:
    """Between the exact margin and its polygonal approximation (the round joins are drawn
    slightly wide): the polyline planner refuses the point, and so does this one, saying why."""
    sq = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    p = FlyablePlanner([sq], margin_m=MARGIN, turn_radius_m=5.0)
    # the corner fan's vertices lie outside the margin circle (its chords touch it): half-way
    # between the circle and the farthest vertex is free by the exact margin, blocked by the
    # polygon
    ring = np.asarray(p.obstacle_map.polygons[0].exterior.coords)
    fan = ring[(ring[:, 0] > 10.0) & (ring[:, 1] > 10.0)] - 10.0
    v = fan[int(np.argmax(np.hypot(*fan.T)))]
    dv = float(np.hypot(*v))
    assert dv > MARGIN * (1 + 1e-6)
    f = (MARGIN + dv) / 2 / dv
    corner_pt = (10.0 + f * float(v[0]), 10.0 + f * float(v[1]))
    assert math.hypot(corner_pt[0] - 10.0, corner_pt[1] - 10.0) > MARGIN  # outside the exact margin
    assert not p.obstacle_map.index.is_free(corner_pt)  # inside the approximation
    r = p.plan(corner_pt, 0.0, (40.0, 40.0))
    assert r.status is FlyableStatus.INVALID_START and "approximation" in r.reason
    r = p.plan((40.0, 40.0), 0.0, corner_pt)
    assert r.status is FlyableStatus.INVALID_GOAL and "approximation" in r.reason


@pytest.mark.parametrize("seed", [0, 7, 13])  # seeds whose three queries are all found
def test_same_query_same_path_whatever_was_asked_before(seed: int) -> None:
    """Determinism across cache histories: a fresh planner and one that answered other
    queries first return the same path."""
    obs, radius, queries = _random_case(seed)
    warm = FlyablePlanner(obs, margin_m=MARGIN, turn_radius_m=radius)
    for s, h, g in queries[:-1]:
        warm.plan(s, h, g)
    s, h, g = queries[-1]
    a = warm.plan(s, h, g)
    b = FlyablePlanner(obs, margin_m=MARGIN, turn_radius_m=radius).plan(s, h, g)
    assert a.ok and a.status is b.status
    assert a.path == b.path
    assert a.variant == b.variant


@settings(max_examples=200, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(-200, 200), st.floats(-200, 200)), min_size=1, max_size=7),
    h=st.floats(-math.pi, math.pi),
    r=st.floats(1.0, 40.0),
    side=st.sampled_from([1.0, -1.0]),
)
def test_rounding_any_polyline_is_tangent_continuous_with_radius_r(pts, h, r, side) -> None:
    """Whatever the polyline, a rounded path (when one is returned) starts at the pose,
    ends at the last vertex, is position- and heading-continuous, and its arcs have
    radius ``r`` and sweep less than a full turn."""
    poly = [(0.0, 0.0), *pts]
    path, why = round_polyline(poly[0], h, poly, r, side)
    if path is None:
        assert why
        return
    end = poly[-1]
    assert math.dist(path.end, end) < 1e-6
    assert math.dist(path.start, (0.0, 0.0)) < 1e-9
    if path.length > 1e-9:
        assert abs(wrap(path.start_heading - h)) < 1e-7
    for gap, jump in path.joints():
        assert gap < 1e-6 and jump < 1e-6
    for a in path.arcs:
        assert a.radius == pytest.approx(r)
        assert abs(a.sweep) < 2 * math.pi
