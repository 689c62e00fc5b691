"""A full turn (a holding circle) is tracked from where it starts, to either side.

The projection onto an arc measures the point's polar angle the short way from the arc's
middle; on a full turn the start and the end are the same point, at half a turn from the
middle either way, so the rounding of that angle decided whether an aircraft on the start
of its circle was at the start (progress 0) or at the end (progress clipped to the end of
the tracker's window, half the circle away: a cross-track error of a diameter). The
aircraft then left every new circle at once, ran out of verified circles and loitered on
an unchecked one, into a building (the mission below, seed 0: an intrusion). The
projection now takes the turn's other end when it is the one inside the window."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from uavfleet import api
from uavfleet.planning.dubins import Arc, FlyablePath, Line
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.fleet_tracker import command_many
from uavfleet.sim.flyable import ArcFollower, FlyablePlans
from uavfleet.world import Obstacle, SimConfig, Task, TaskAddedEvent, UAVState

KW = {"speed_mps": 15.0, "max_turn_rate_dps": 15.0, "obstacle_size_m": 40.0}


def _circle(p: tuple[float, float], h: float, r: float, side: float) -> FlyablePath:
    """The full turn of radius ``r`` tangent to the pose, to the left (+1) or right (-1),
    built as the simulator's holding circles are."""
    cx, cy = p[0] - side * r * math.sin(h), p[1] + side * r * math.cos(h)
    return FlyablePath((Arc((cx, cy), r, math.atan2(p[1] - cy, p[0] - cx), side * 2 * math.pi),))


def _spec():
    s = generate_scenario(uavs=1, tasks=1, obstacles=0, popups=0, seed=0, **KW)
    return s.uavs[0]


SPEC = _spec()


@settings(max_examples=300, deadline=None)
@given(
    x=st.floats(-1e4, 1e4),
    y=st.floats(-1e4, 1e4),
    h=st.floats(-math.pi, math.pi),
    k=st.sampled_from([1.0, 1.5, 2.0]),
    side=st.sampled_from([1.0, -1.0]),
)
@example(x=616.6, y=654.44, h=1.028, k=1.5, side=-1.0)  # the mission's circle
def test_a_new_holding_circle_is_tracked_from_its_start(x, y, h, k, side) -> None:
    r = k * SPEC.min_turn_radius_m
    path = _circle((x, y), h, r, side)
    st_ = UAVState(id=SPEC.id, t_s=0.0, position=(x, y), heading_rad=h, speed_mps=SPEC.speed_mps)
    f = ArcFollower.start(path, SPEC)
    nxt, cmd, off = f.command(SPEC, st_, 0.1)
    assert off < 1e-6 * max(1.0, r)
    assert nxt.tracker.s < 1e-6 * max(1.0, r)
    assert math.copysign(1.0, cmd.turn_rate_rad_s) == side
    # the fleet's compiled tracker agrees to the bit
    (got,) = command_many([f], [SPEC], [st_], 0.1, 2.5)
    assert got[2] == off and got[0].tracker.s == nxt.tracker.s


@settings(max_examples=40, deadline=None)
@given(side=st.sampled_from([1.0, -1.0]), h=st.floats(-math.pi, math.pi))
def test_a_whole_holding_turn_stays_on_its_circle(side, h) -> None:
    """Flown point by point round the whole circle (the aircraft on the circle at each
    tick), the tracker's progress follows it and the cross-track error stays ~0."""
    r = 1.5 * SPEC.min_turn_radius_m
    path = _circle((0.0, 0.0), h, r, side)
    arc = path.segments[0]
    assert isinstance(arc, Arc)
    f = ArcFollower.start(path, SPEC)
    n = 200
    for i in range(n):
        u = arc.length * i / n
        px, py, ph = arc.pose(u)
        st_ = UAVState(id=SPEC.id, t_s=0.1 * i, position=(px, py), heading_rad=ph, speed_mps=15.0)
        f, _, off = f.command(SPEC, st_, 0.1)
        assert off < 1e-6 * r
        assert abs(f.tracker.s - u) < 1e-6 * r


def test_the_mission_that_loitered_into_a_building_keeps_its_margin() -> None:
    s = generate_scenario(
        uavs=6, tasks=12, obstacles=20, popups=0, seed=0, **KW, sim=SimConfig(t_max_s=600.0)
    )
    m = api.simulate(s).summary
    assert m["obstacle_intrusions"] == 0
    assert m["margin_breaches"] == 0
    assert m["min_obstacle_clearance_m"] >= s.margin_m
    assert m["mission_completed"]


def _channel(half_width: float, end_x: float) -> dict[str, Polygon]:
    """Two walls 5 m thick along the x axis, ``half_width`` (m) either side of it, from
    x = -500 to ``end_x`` (m): a channel that opens ahead of an aircraft flying east."""
    return {
        "north": Polygon([(-500, half_width), (end_x, half_width), (end_x, half_width + 5),
                          (-500, half_width + 5)]),
        "south": Polygon([(-500, -half_width - 5), (end_x, -half_width - 5), (end_x, -half_width),
                          (-500, -half_width)]),
    }  # fmt: skip


def test_a_hold_with_no_circle_from_the_pose_runs_out_straight_first() -> None:
    """In a channel narrower than every holding circle, the hold is the clear straight
    run-out to where the channel has opened, then a circle there; both keep the margin
    (checked against the polygons directly, chords within 1 cm)."""
    r0 = SPEC.min_turn_radius_m
    walls = _channel(0.8 * r0, 60.0)
    plans = FlyablePlans(walls, 2.0)
    path = plans.hold(SPEC, (0.0, 0.0), 0.0)
    assert path is not None
    run, circle = path.segments
    assert isinstance(run, Line) and isinstance(circle, Arc)
    assert run.length > 60.0 and circle.center[0] - circle.radius > 60.0
    assert abs(abs(circle.sweep) - 2 * math.pi) < 1e-12
    line = LineString(path.polyline(0.01))
    assert min(line.distance(w) for w in walls.values()) >= 2.0
    # no run-out helps when the channel never opens: no hold
    assert FlyablePlans(_channel(0.8 * r0, 2000.0), 2.0).hold(SPEC, (0.0, 0.0), 0.0) is None


def test_a_run_out_hold_is_flown_round_its_circle_again() -> None:
    """In the simulator: a UAV with no task in the channel flies the run-out, then laps
    round its circle, and keeps the margin."""
    r0 = SPEC.min_turn_radius_m
    walls = _channel(0.8 * r0, 60.0)
    s = generate_scenario(uavs=1, tasks=1, obstacles=0, popups=0, seed=0, **KW)
    obstacles = tuple(
        Obstacle(id=k, polygon=tuple(w.exterior.coords)[:-1]) for k, w in walls.items()
    )
    uav = dataclasses.replace(s.uavs[0], position=(0.0, 0.0), heading_rad=0.0)
    late = TaskAddedEvent(at_s=90.0, task=Task(id="late", position=(300.0, 250.0)))
    sc = dataclasses.replace(
        s, uavs=(uav,), tasks=(), events=(late,), obstacles=obstacles,
        area_m=(-600.0, -400.0, 600.0, 400.0), sim=dataclasses.replace(s.sim, t_max_s=200.0),
    )  # fmt: skip
    hold = FlyablePlans(walls, sc.margin_m).hold(uav, (0.0, 0.0), 0.0)
    assert hold is not None
    run, circle = hold.segments
    assert isinstance(circle, Arc)
    tr = api.simulate(sc)
    m = tr.summary
    assert m["obstacle_intrusions"] == 0 and m["margin_breaches"] == 0
    assert m["mission_completed"]
    xy = np.asarray(tr.track(uav.id))
    t = np.asarray(tr.times)
    on = (t > 1.2 * run.length / uav.speed_mps) & (t < 90.0)
    assert on.sum() > 500  # several laps of about 36 s
    r = np.hypot(xy[on, 0] - circle.center[0], xy[on, 1] - circle.center[1])
    assert np.all(np.abs(r - circle.radius) < 1.0)
