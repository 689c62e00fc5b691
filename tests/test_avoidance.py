"""The potential-field avoider: closed-loop safety, no deadlocks, determinism, and the
corrected Eqs. 6-7 on hand-made situations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from uavfleet.avoidance import AVOIDERS, Avoider, Neighbour, ObstacleView, Situation
from uavfleet.avoidance.harness import (
    Agent,
    TimedObstacle,
    box,
    crossing,
    fixed_wing,
    head_on,
    multirotor,
    ring,
    run,
)
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.avoidance.potential_field_reference import signed_clearance
from uavfleet.vehicles.guidance import heading_command
from uavfleet.vehicles.kinematics import initial_state
from uavfleet.world import UAVState

SEP = 2.0


def test_registered_and_conforms() -> None:
    av = AVOIDERS.get("potential_field")()
    assert isinstance(av, PotentialFieldAvoider)
    assert isinstance(av, Avoider)


@pytest.mark.parametrize("make", [fixed_wing, multirotor], ids=["fixed_wing", "multirotor"])
def test_head_on_pair_keeps_separation_and_arrives(make) -> None:
    agents = head_on(160.0, make)
    plain = run(agents, None, t_max_s=60.0, separation_m=SEP)
    assert plain.min_separation_m < SEP  # without avoidance they collide: the test can fail
    r = run(agents, PotentialFieldAvoider(), t_max_s=80.0, separation_m=SEP)
    assert r.min_separation_m >= SEP
    assert r.deadlocked == 0


def test_head_on_both_turn_right() -> None:
    """The deliberate tie-break: in exactly symmetric head-on geometry each turns right."""
    agents = head_on(60.0)
    r = run(agents, PotentialFieldAvoider(), t_max_s=3.0, separation_m=SEP)
    for cmds in r.commands:
        first = next(c for c in cmds if abs(c.turn_rate_rad_s) > 1e-9)
        assert first.turn_rate_rad_s < 0.0
    # mirror symmetry kept: a's track is b's rotated by 180 degrees
    assert np.allclose(r.tracks[0], -r.tracks[1], atol=1e-6)


@pytest.mark.parametrize(
    ("n", "make", "radius"),
    [(8, fixed_wing, 100.0), (6, multirotor, 50.0)],
    ids=["fixed_wing-8", "multirotor-6"],
)
def test_ring_swap_no_loss_of_separation_no_deadlock(n, make, radius) -> None:
    agents = ring(n, radius, make)
    r = run(agents, PotentialFieldAvoider(), t_max_s=150.0, separation_m=SEP)
    assert r.min_separation_m >= SEP
    assert r.deadlocked == 0, r.arrival_s


@pytest.mark.parametrize(
    ("n", "radius"),
    [(8, 50.0), (16, 60.0), (24, 150.0)],
    ids=["multirotor-8", "multirotor-16", "multirotor-24"],
)
def test_multirotor_ring_crowds_never_deadlock(n, radius) -> None:
    """Packed multirotor rings used to end with several UAVs hovering for ever; the
    progress term and the sideways right-hand lean make them circulate and pass."""
    agents = ring(n, radius, multirotor)
    r = run(agents, PotentialFieldAvoider(), t_max_s=120.0, separation_m=SEP)
    assert r.min_separation_m >= SEP
    assert r.deadlocked == 0, r.arrival_s
    straight = 2.0 * radius / agents[0].spec.speed_mps
    assert max(r.arrival_s) < 2.0 * straight  # not by luck after a long wander


@pytest.mark.parametrize("make", [fixed_wing, multirotor], ids=["fixed_wing", "multirotor"])
def test_two_streams_crossing(make) -> None:
    agents = crossing(200.0, make)
    straight = 200.0 / agents[0].spec.speed_mps
    plain = run(agents, None, t_max_s=0.75 * straight, separation_m=SEP)
    assert plain.min_separation_m < SEP
    r = run(agents, PotentialFieldAvoider(), t_max_s=4.0 * straight, separation_m=SEP)
    assert r.min_separation_m >= SEP
    assert r.deadlocked == 0, r.arrival_s


def test_hovering_standoff_is_broken_by_moving_right() -> None:
    """Two multirotors hovering nose to nose, each with its goal behind the other: hovering
    on is never chosen; both move off, each to its own right (rules of the air), and the
    decisions are mirror images of each other."""
    cmds = []
    for me, other, heading in (((-3.0, 0.0), (3.0, 0.0), 0.0), ((3.0, 0.0), (-3.0, 0.0), math.pi)):
        spec = multirotor("me", me, heading)
        goal = (-me[0] * 20.0, 0.0)
        sit = Situation(
            state=UAVState("me", 0.0, me, heading, 0.0),
            spec=spec,
            waypoint=goal,
            neighbours=(Neighbour("other", other, (0.0, 0.0)),),
            margin_m=1.0,
            separation_m=SEP,
        )
        av = PotentialFieldAvoider()
        cmd = av.command(sit)
        cmds.append(cmd)
        assert cmd.speed_mps > 0.0
        end = np.asarray(cmd.preview[-1]) - np.asarray(me)
        ahead = np.array([math.cos(heading), math.sin(heading)])
        right = np.array([ahead[1], -ahead[0]])
        assert float(end @ right) > 2.0  # steps aside to its right ...
        assert float(end @ ahead) > -1.0  # ... instead of backing away
        assert min(math.dist(p, other) for p in cmd.preview) >= SEP
    assert cmds[0].speed_mps == pytest.approx(cmds[1].speed_mps)
    assert cmds[0].turn_rate_rad_s == pytest.approx(cmds[1].turn_rate_rad_s)


coords = st.floats(-40.0, 40.0)


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(["fixed_wing", "multirotor"]),
    heading=st.floats(-math.pi, math.pi),
    wp=st.tuples(coords, coords),
    nbs=st.lists(st.tuples(coords, coords, st.floats(-8, 8), st.floats(-8, 8)), max_size=3),
    obs=st.lists(
        st.tuples(coords, coords, st.floats(2.0, 12.0), st.booleans(), st.floats(-5, 5)),
        max_size=3,
    ),
)
def test_quiet_short_cut_decides_like_full_scoring(kind, heading, wp, nbs, obs) -> None:
    """The short cut (nominal path only when nothing but known obstacles is in range) and
    the per-call caches never change a decision: compared with full scoring of every
    candidate, over random situations, many of them near the range bounds."""
    make = fixed_wing if kind == "fixed_wing" else multirotor
    spec = make("me", (0.0, 0.0), heading)
    views = []
    for i, (x, y, size, known, vx) in enumerate(obs):
        poly = box(x * 2.0, y * 2.0, size, size)
        if poly.distance(Point(0.0, 0.0)) < 3.0:
            continue
        views.append(ObstacleView(f"o{i}", poly, (vx, 0.0) if not known else (0.0, 0.0), known))
    sit = Situation(
        state=UAVState("me", 0.0, (0.0, 0.0), heading, spec.speed_mps * 0.5),
        spec=spec,
        waypoint=wp if math.hypot(*wp) > 1.0 else None,
        obstacles=tuple(views),
        neighbours=tuple(
            Neighbour(f"n{i}", (x * 2.0, y * 2.0), (vx, vy))
            for i, (x, y, vx, vy) in enumerate(nbs)
            if math.hypot(x, y) > 2.0
        ),
        margin_m=1.0,
        separation_m=SEP,
    )
    fast = PotentialFieldAvoider()
    full = PotentialFieldAvoider(shortcut=False)
    a = fast.command(sit)
    a2 = fast.command(sit)  # warm caches
    b = full.command(sit)
    assert a == a2
    assert a.turn_rate_rad_s == b.turn_rate_rad_s
    assert a.speed_mps == b.speed_mps
    assert np.allclose(a.preview, b.preview, atol=1e-9)


@pytest.mark.parametrize("make", [fixed_wing, multirotor], ids=["fixed_wing", "multirotor"])
def test_popup_on_the_line_ahead_is_avoided(make) -> None:
    spec = make("a", (-100.0, 0.0), 0.0)
    agent = Agent(spec, ((-100.0, 0.0), (100.0, 0.0)))
    # appears when the vehicle is about 45 m short of it (at 10 m/s or 5 m/s)
    t_pop = 4.5 if spec.speed_mps == 10.0 else 7.0
    pop = [TimedObstacle("p", box(0.0, 0.0, 20.0, 20.0), appears_s=t_pop)]
    plain = run([agent], None, obstacles=pop, t_max_s=40.0)
    assert plain.intrusions > 0
    r = run([agent], PotentialFieldAvoider(), obstacles=pop, t_max_s=90.0, margin_m=1.0)
    assert r.intrusions == 0
    assert r.min_clearance_m >= 1.0  # the margin is kept too
    assert r.deadlocked == 0


def test_moving_threat_crossing_is_avoided() -> None:
    agent = Agent(fixed_wing("a", (-100.0, 0.0), 0.0), ((-100.0, 0.0), (100.0, 0.0)))
    # an 8 m/s threat crossing the line so that it meets the UAV at the origin at t = 10 s
    thr = [TimedObstacle("t", box(0.0, -80.0, 10.0, 10.0), velocity=(0.0, 8.0))]
    plain = run([agent], None, obstacles=thr, t_max_s=30.0)
    assert plain.intrusions > 0
    r = run([agent], PotentialFieldAvoider(), obstacles=thr, t_max_s=60.0, margin_m=1.0)
    assert r.intrusions == 0
    assert r.min_clearance_m >= 1.0
    assert r.deadlocked == 0


def _situation(**kw) -> Situation:
    spec = fixed_wing("me", (0.0, 0.0), 0.0)
    base = dict(
        state=initial_state(spec),
        spec=spec,
        waypoint=(200.0, 30.0),
        dt_s=0.1,
        margin_m=1.0,
        separation_m=SEP,
    )
    base.update(kw)
    return Situation(**base)


def test_far_obstacles_leave_plain_guidance() -> None:
    far = ObstacleView("far", box(0.0, 300.0, 20.0, 20.0))
    nb = Neighbour("n", (-150.0, -150.0), (0.0, -10.0))
    sit = _situation(obstacles=(far,), neighbours=(nb,))
    cmd = PotentialFieldAvoider().command(sit)
    plain = heading_command(sit.spec, sit.state, (200.0, 30.0))
    assert cmd.turn_rate_rad_s == plain.turn_rate_rad_s
    assert cmd.speed_mps == plain.speed_mps


def test_deterministic_same_input_same_command() -> None:
    obs = (ObstacleView("p", box(25.0, 2.0, 8.0, 8.0)),)
    nbs = (Neighbour("n", (40.0, -3.0), (-10.0, 0.0)),)
    sit = _situation(obstacles=obs, neighbours=nbs)
    a = PotentialFieldAvoider().command(sit)
    b = PotentialFieldAvoider().command(sit)
    c = AVOIDERS.get("potential_field")().command(sit)
    assert a == b == c
    agents = ring(4, 80.0)
    r1 = run(agents, PotentialFieldAvoider(), t_max_s=20.0)
    r2 = run(agents, PotentialFieldAvoider(), t_max_s=20.0)
    assert np.array_equal(r1.tracks, r2.tracks)


def test_obstacle_dead_ahead_makes_it_turn_and_never_picks_a_blocked_candidate() -> None:
    av = PotentialFieldAvoider()
    sit = _situation(waypoint=(200.0, 0.0), obstacles=(ObstacleView("p", box(18.0, 0.0, 10, 10)),))
    cmd = av.command(sit)
    assert abs(cmd.turn_rate_rad_s) > 0.1
    s = av.last_scores
    assert s is not None
    best = int(np.argmin(s.total))
    assert s.hard[best] == 0.0 and np.any(s.hard > 0.0)  # the straight candidates are blocked
    poly = box(18.0, 0.0, 10, 10)
    assert all(poly.distance(Point(p)) >= 1.0 for p in cmd.preview)


def test_eq6_attraction_prefers_progress_toward_the_waypoint() -> None:
    av = PotentialFieldAvoider()
    # a neighbour off to the side, within range, switches on full scoring (the attraction
    # term does not depend on it); without anything in range the avoider takes the quiet
    # short cut and leaves no scores
    nb = Neighbour("n", (0.0, -30.0), (0.0, 0.0))
    for wp, sign in (((150.0, 60.0), 1.0), ((150.0, -60.0), -1.0)):
        av.command(_situation(waypoint=wp, neighbours=(nb,)))
        s = av.last_scores
        assert s is not None
        att = s.attraction[1:]  # the spread candidates, most right-turning first
        # the best candidate turns toward the waypoint; the worst turns away
        turns = np.linspace(-1, 1, len(att))
        assert math.copysign(1.0, turns[int(np.argmin(att))]) == sign
        assert math.copysign(1.0, turns[int(np.argmax(att))]) == -sign
        assert np.all((att >= 0.0) & (att < 1.0))


def test_eq7_repulsion_larger_toward_than_away_and_decays_with_distance() -> None:
    av = PotentialFieldAvoider()

    def repulsion(heading: float, dist: float) -> float:
        """Eq. 7 on the nominal (straight) candidate, obstacle face ``dist`` m east."""
        spec = fixed_wing("me", (0.0, 0.0), heading)
        sit = Situation(
            state=UAVState("me", 0.0, (0.0, 0.0), heading, spec.speed_mps),
            spec=spec,
            waypoint=(500.0 * math.cos(heading), 500.0 * math.sin(heading)),
            obstacles=(ObstacleView("o", box(dist + 5.0, 0.0, 10.0, 10.0)),),
            margin_m=0.0,
        )
        av.command(sit)
        if av.last_scores is None:  # the quiet short cut: nothing in range
            return 0.0
        return float(av.last_scores.obstacle[0])  # candidate 0: the nominal command

    # the straight candidate flies ~18 m in the horizon: closest approach dist - 18
    toward, away = repulsion(0.0, 22.0), repulsion(math.pi, 8.0)
    assert toward > away > 0.0
    assert repulsion(0.0, 20.0) > repulsion(0.0, 25.0) > repulsion(0.0, 30.0) > 0.0
    assert repulsion(0.0, 40.0) == 0.0  # out of range: no repulsion at all


def test_moving_threat_uses_relative_velocity() -> None:
    """A threat beside the track moving away repels less than the same one closing in."""
    av = PotentialFieldAvoider()

    def rep(vy: float) -> float:
        sit = _situation(
            waypoint=(300.0, 0.0),
            obstacles=(ObstacleView("t", box(20.0, 12.0, 6.0, 6.0), velocity=(0.0, vy)),),
        )
        av.command(sit)
        assert av.last_scores is not None
        return float(av.last_scores.obstacle[0])

    assert rep(-6.0) > rep(0.0) > rep(6.0)


ring_pts = st.lists(
    st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=3, max_size=8, unique=True
)


@settings(max_examples=60, deadline=None)
@given(pts=ring_pts, q=st.lists(st.tuples(st.floats(-30, 30), st.floats(-30, 30)), max_size=10))
def test_signed_clearance_matches_shapely(pts, q) -> None:
    poly = Polygon(pts).convex_hull
    if not isinstance(poly, Polygon) or poly.area < 1e-3:
        return
    poly = poly.difference(Point(poly.centroid).buffer(0.2 * math.sqrt(poly.area)))
    if not isinstance(poly, Polygon):
        return
    from uavfleet.avoidance.potential_field_reference import _edge_table

    a, b = _edge_table([ObstacleView("o", poly)])
    qs = np.array([*q, (0.0, 0.0)], dtype=float)
    sd, n = signed_clearance(qs[:, None, :], a, b)
    for i, p in enumerate(qs):
        sp = Point(p)
        d = poly.exterior.distance(sp)
        d = min([d] + [r.distance(sp) for r in poly.interiors])
        inside = poly.contains(sp)
        if d < 1e-9:
            continue
        assert sd[i, 0] == pytest.approx(-d if inside else d, abs=1e-9)
        assert float(np.hypot(*n[i, 0])) == pytest.approx(d, abs=1e-9)
