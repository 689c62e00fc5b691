"""How the ground station turns the avoider's turn-rate command into an autopilot target."""

from __future__ import annotations

import math

import pytest

from uavfleet.avoidance import PotentialFieldAvoider
from uavfleet.avoidance.base import Neighbour, Situation
from uavfleet.link.ground_station import avoidance_target
from uavfleet.world import Command, UAVSpec, UAVState

SPEC = UAVSpec("u1", (0.0, 0.0), 0.0, 15.0, max_turn_rate_rad_s=math.radians(30))
STATE = UAVState("u1", 0.0, (0.0, 0.0), 0.0, 15.0)


def test_plain_guidance_needs_no_detour():
    cmd = PotentialFieldAvoider().command(Situation(STATE, SPEC, (500.0, 0.0), margin_m=2.0))
    assert avoidance_target(SPEC, STATE, cmd, (500.0, 0.0), 100.0) is None
    # a departing command with no preview cannot be turned into a point either
    assert avoidance_target(SPEC, STATE, Command(0.3, 15.0), (500.0, 0.0), 100.0) is None
    assert avoidance_target(
        SPEC, STATE, Command(0.3, 15.0, ((0.0, 0.0), (10.0, 0.0))), (500.0, 0.0), 100.0
    ) == pytest.approx((110.0, 0.0))


def test_head_on_traffic_sends_the_autopilot_beyond_the_avoiders_path():
    other = Neighbour("u2", (60.0, 0.0), (-15.0, 0.0))
    sit = Situation(STATE, SPEC, (500.0, 0.0), neighbours=(other,), separation_m=10.0, margin_m=2.0)
    cmd = PotentialFieldAvoider().command(sit)
    p = avoidance_target(SPEC, STATE, cmd, (500.0, 0.0), 100.0)
    assert p is not None
    end = cmd.preview[-1]
    # beyond the candidate's end, 100 m along its last direction, off the collision line
    assert math.dist(p, end) == pytest.approx(100.0)
    assert abs(p[1]) > 1.0
    # the same side the avoider turned to
    assert math.copysign(1.0, p[1]) == math.copysign(1.0, cmd.turn_rate_rad_s)
