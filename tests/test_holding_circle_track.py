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

import math

from hypothesis import example, given, settings
from hypothesis import strategies as st

from uavfleet import api
from uavfleet.planning.dubins import Arc, FlyablePath
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.flyable import ArcFollower, command_many
from uavfleet.world import SimConfig, UAVState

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
