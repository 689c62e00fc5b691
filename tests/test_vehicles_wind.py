"""Flight in a moving air mass (uavfleet.vehicles.wind, uavfleet.sim.vehicles.WindVehicle)
against its definitions: the crab angle cancels the crosswind, a fixed-wing's ground track
is the still-air arc carried by the wind (an independent integration), no wind gives the
still-air vehicle, a multirotor holds its track at the speed it can make good, and the arc
tracker steers the ground track in a crosswind."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.planning.dubins import FlyablePath, Line
from uavfleet.sim.vehicles import SimulatedVehicle, WindVehicle
from uavfleet.vehicles.arc_guidance import ArcTracker, fly_path
from uavfleet.vehicles.kinematics import step, wrap_angle
from uavfleet.vehicles.wind import (
    air_heading_for_course,
    cross_wind,
    ground_speed_on_course,
    track_speed_limit,
)
from uavfleet.world import Command, UAVSpec, UAVState, VehicleKind

angles = st.floats(-math.pi, math.pi)


def fw(speed: float = 15.0, turn_dps: float = 28.6) -> UAVSpec:
    return UAVSpec("u", (0.0, 0.0), 0.0, speed, VehicleKind.FIXED_WING, math.radians(turn_dps))


def mr(speed: float = 8.0) -> UAVSpec:
    return UAVSpec("m", (0.0, 0.0), 0.0, speed, VehicleKind.MULTIROTOR, math.radians(180.0), 3.0)


@settings(max_examples=300, deadline=None)
@given(angles, st.floats(1.0, 50.0), angles, st.floats(0.0, 0.99))
def test_the_crab_angle_puts_the_ground_velocity_on_the_course(
    course: float, airspeed: float, wind_dir: float, ratio: float
) -> None:
    w = (ratio * airspeed * math.cos(wind_dir), ratio * airspeed * math.sin(wind_dir))
    psi = air_heading_for_course(course, airspeed, w)
    vx, vy = airspeed * math.cos(psi) + w[0], airspeed * math.sin(psi) + w[1]
    assert cross_wind(course, (vx, vy)) == pytest.approx(0.0, abs=1e-9 * airspeed)
    along = vx * math.cos(course) + vy * math.sin(course)
    assert along > 0.0
    assert along == pytest.approx(ground_speed_on_course(course, airspeed, w), rel=1e-9)
    assert abs(wrap_angle(psi - course)) <= math.pi / 2


def test_head_and_tail_winds() -> None:
    assert ground_speed_on_course(0.0, 15.0, (-5.0, 0.0)) == pytest.approx(10.0)
    assert ground_speed_on_course(0.0, 15.0, (5.0, 0.0)) == pytest.approx(20.0)
    assert ground_speed_on_course(0.0, 15.0, (0.0, 5.0)) == pytest.approx(math.sqrt(200.0))
    assert track_speed_limit(0.0, 8.0, (-8.0, 0.0)) == 0.0


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.0, 10.0),
    angles,
    st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=80),
)
def test_fixed_wing_track_is_the_still_air_arc_carried_by_the_wind(
    speed: float, wind_dir: float, turns: list[float]
) -> None:
    """Oracle: integrate the nose headings the vehicle flew through still air (the plain
    kinematics) and add wind x time; that is where the aircraft must be."""
    spec = fw()
    w = (speed * math.cos(wind_dir), speed * math.sin(wind_dir))
    v = WindVehicle(spec, w)
    v.set_wind(w, w)
    dt = 0.1
    air = UAVState("u", 0.0, spec.position, v.air_heading_rad, spec.speed_mps)
    for k, tr in enumerate(turns):
        psi0 = v.air_heading_rad
        s = v.apply(Command(tr, spec.speed_mps), None, k * dt, dt)
        w_air = wrap_angle(v.air_heading_rad - psi0) / dt
        assert abs(w_air) <= spec.max_turn_rate_rad_s * (1 + 1e-9)
        air = step(spec, air, Command(w_air, spec.speed_mps), dt)
        t = (k + 1) * dt
        expect = (air.position[0] + w[0] * t, air.position[1] + w[1] * t)
        assert s.position == pytest.approx(expect, abs=1e-6)
        vx = spec.speed_mps * math.cos(v.air_heading_rad) + w[0]
        vy = spec.speed_mps * math.sin(v.air_heading_rad) + w[1]
        assert s.speed_mps == pytest.approx(math.hypot(vx, vy))
        assert s.heading_rad == pytest.approx(math.atan2(vy, vx), abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(
    st.sampled_from(["fw", "mr"]),
    st.lists(st.tuples(st.floats(-2.0, 2.0), st.floats(0.0, 10.0)), min_size=1, max_size=60),
)
def test_no_wind_is_the_still_air_vehicle(kind: str, cmds: list[tuple[float, float]]) -> None:
    spec = fw() if kind == "fw" else mr()
    a, b = SimulatedVehicle(spec), WindVehicle(spec, (0.0, 0.0))
    for k, (tr, sp) in enumerate(cmds):
        sa = a.apply(Command(tr, sp), None, k * 0.1, 0.1)
        sb = b.apply(Command(tr, sp), None, k * 0.1, 0.1)
        assert sb.position == pytest.approx(sa.position, abs=1e-9)
        assert wrap_angle(sb.heading_rad - sa.heading_rad) == pytest.approx(0.0, abs=1e-9)
        assert sb.speed_mps == pytest.approx(sa.speed_mps, abs=1e-9)


@pytest.mark.parametrize("wind_dir_deg", [0.0, 60.0, 90.0, 135.0, 180.0, 270.0])
def test_fixed_wing_holding_a_course_flies_straight_over_the_ground(wind_dir_deg: float) -> None:
    spec = fw()
    wd = math.radians(wind_dir_deg)
    w = (5.0 * math.cos(wd), 5.0 * math.sin(wd))
    v = WindVehicle(spec, w)
    v.set_wind(w, w)
    s = v.state()
    for k in range(600):
        s = v.apply(Command(0.0, spec.speed_mps), None, k * 0.1, 0.1)
    assert s.position[1] == pytest.approx(0.0, abs=1e-6)  # on the x axis, course 0
    assert s.position[0] == pytest.approx(60.0 * ground_speed_on_course(0.0, 15.0, w), rel=1e-9)
    assert s.heading_rad == pytest.approx(0.0, abs=1e-9)
    assert v.air_heading_rad == pytest.approx(air_heading_for_course(0.0, 15.0, w), abs=1e-9)


@pytest.mark.parametrize(("wind", "expect"), [((-5.0, 0.0), 3.0), ((0.0, 6.0), math.sqrt(28.0))])
def test_multirotor_spends_speed_to_hold_its_track(
    wind: tuple[float, float], expect: float
) -> None:
    spec = mr(8.0)
    v = WindVehicle(spec, wind)
    v.set_wind(wind, wind)
    s = v.state()
    for k in range(200):
        s = v.apply(Command(0.0, 8.0), None, k * 0.1, 0.1)
    assert s.position[1] == pytest.approx(0.0, abs=1e-9)
    assert s.speed_mps == pytest.approx(expect)


def test_gusts_displace_a_multirotor_by_their_deviation_from_the_steady_wind() -> None:
    spec = mr(8.0)
    v = WindVehicle(spec, (2.0, 0.0), UAVState("m", 0.0, (0.0, 0.0), 0.0, 0.0))
    v.set_wind((2.0, 0.0), (2.0, 1.0))
    s = v.apply(Command(0.0, 0.0), None, 0.0, 0.1)  # hovering
    assert s.position == pytest.approx((0.0, 0.1))


@pytest.mark.parametrize("from_deg", [0.0, 180.0, 30.0, 300.0])
def test_arc_tracker_holds_the_ground_track_in_a_crosswind(from_deg: float) -> None:
    """The tracker steers the course over the ground: after the first turn onto the line,
    the cross-track error stays within a small bound with 5 m/s across 15 m/s."""
    spec = fw()
    to = math.radians(from_deg + 180.0)
    w = (5.0 * math.sin(to), 5.0 * math.cos(to))
    v = WindVehicle(spec, w)
    v.set_wind(w, w)
    path = FlyablePath((Line((0.0, 0.0), (1500.0, 0.0)),))
    tracker = ArcTracker.start(path, spec, spec.min_turn_radius_m)

    def vstep(state: UAVState, cmd: Command, dt: float) -> UAVState:
        return v.apply(cmd, None, state.t_s, dt)

    states, tracker = fly_path(tracker, spec, v.state(), vstep, 0.1)
    assert tracker.done
    y = np.array([s.position[1] for s in states])
    x = np.array([s.position[0] for s in states])
    assert np.abs(y[x > 200.0]).max() < 0.5
    assert np.abs(y).max() < 5.0


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
    st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
    st.tuples(st.floats(-150, 150), st.floats(-150, 150)),
    st.floats(0.1, 80.0),
)
def test_carrot_is_on_the_leg_a_lookahead_past_the_projection(
    a: tuple[float, float], b: tuple[float, float], p: tuple[float, float], look: float
) -> None:
    from uavfleet.vehicles.guidance import PathFollower

    if math.dist(a, b) < 1e-3:
        return
    f = PathFollower.start([a, b, (b[0] + 10.0, b[1])], acceptance_m=0.01)
    c = f.carrot(p, look)
    n = math.dist(a, b)
    u = ((b[0] - a[0]) / n, (b[1] - a[1]) / n)
    s_c = (c[0] - a[0]) * u[0] + (c[1] - a[1]) * u[1]
    assert cross_wind(math.atan2(u[1], u[0]), (c[0] - a[0], c[1] - a[1])) == pytest.approx(
        0.0, abs=1e-7
    )  # on the line through the leg
    assert -1e-9 <= s_c <= n + 1e-9  # and on the leg
    s_p = (p[0] - a[0]) * u[0] + (p[1] - a[1]) * u[1]
    expect = min(n, max(0.0, s_p + look))
    assert s_c == pytest.approx(expect, abs=1e-7)
