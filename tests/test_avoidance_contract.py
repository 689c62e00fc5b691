"""The Avoider contract, run over every registered avoider (built from ``(config, seed)``):
commands are finite and within the vehicle's turn-rate and speed limits, the same situation
gives the same command, an open sky steers toward the waypoint, and in closed loop
(the avoidance harness) a head-on pair keeps its separation and a box is flown around."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from uavfleet.avoidance import AVOIDERS, Neighbour, ObstacleView, Situation
from uavfleet.avoidance import harness as h
from uavfleet.sim import components
from uavfleet.world import AvoidanceConfig, UAVSpec, UAVState, VehicleKind

components.register_defaults()
NAMES = AVOIDERS.names()

coord = st.floats(-60, 60, allow_nan=False)


def _make(name: str):  # type: ignore[no-untyped-def]
    return AVOIDERS.make(name, AvoidanceConfig(algorithm=name), 0)


@st.composite
def situations(draw: st.DrawFn) -> Situation:
    kind = draw(st.sampled_from(list(VehicleKind)))
    speed = draw(st.floats(1.0, 15.0))
    spec = UAVSpec(
        "me",
        (0.0, 0.0),
        heading_rad=0.0,
        speed_mps=speed,
        kind=kind,
        max_turn_rate_rad_s=draw(st.floats(0.2, 1.5)),
    )
    state = UAVState("me", 0.0, (0.0, 0.0), draw(st.floats(-math.pi, math.pi)), speed)
    obstacles = []
    for i in range(draw(st.integers(0, 3))):
        x, y, w = draw(coord), draw(coord), draw(st.floats(1, 10))
        if abs(x) < w + 1 and abs(y) < w + 1:
            continue  # not on top of the vehicle
        box = Polygon([(x, y), (x + w, y), (x + w, y + w), (x, y + w)])
        obstacles.append(ObstacleView(f"o{i}", box, known=draw(st.booleans())))
    neighbours = tuple(
        Neighbour(f"n{i}", (draw(coord), draw(coord)), (draw(coord) / 10, draw(coord) / 10))
        for i in range(draw(st.integers(0, 3)))
    )
    wp = draw(st.one_of(st.none(), st.tuples(coord, coord)))
    return Situation(
        state=state,
        spec=spec,
        waypoint=wp,
        obstacles=tuple(obstacles),
        neighbours=neighbours,
        margin_m=draw(st.floats(0, 3)),
    )


def test_the_potential_field_is_registered():
    assert "potential_field" in NAMES


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=60, deadline=None)
@given(sit=situations())
def test_commands_are_finite_within_limits_and_repeatable(name: str, sit: Situation):
    c = _make(name).command(sit)
    assert math.isfinite(c.turn_rate_rad_s) and math.isfinite(c.speed_mps)
    assert abs(c.turn_rate_rad_s) <= sit.spec.max_turn_rate_rad_s + 1e-9
    assert -1e-9 <= c.speed_mps <= sit.spec.speed_mps + 1e-9
    assert _make(name).command(sit) == c


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_an_open_sky_steers_toward_the_waypoint(name: str, side: float):
    spec = UAVSpec("me", (0.0, 0.0), heading_rad=0.0, speed_mps=10.0)
    sit = Situation(
        state=UAVState("me", 0.0, (0.0, 0.0), 0.0, 10.0),
        spec=spec,
        waypoint=(50.0, side * 50.0),
        margin_m=2.0,
    )
    c = _make(name).command(sit)
    assert c.turn_rate_rad_s * side > 0  # turns toward the side the waypoint is on


@pytest.mark.parametrize("name", NAMES)
def test_closed_loop_head_on_keeps_separation(name: str):
    run = h.run(h.head_on(80.0), _make(name), separation_m=2.0, t_max_s=60.0)
    assert run.arrived == 2 and run.min_separation_m >= 2.0


@pytest.mark.parametrize("name", NAMES)
def test_closed_loop_flies_around_a_box_without_intrusion(name: str):
    agent = h.Agent(h.fixed_wing("a", (0.0, 0.0), 0.0), ((0.0, 0.0), (100.0, 0.0)))
    box = h.TimedObstacle("box", h.box(50.0, 0.0, 10.0, 10.0))
    run = h.run([agent], _make(name), obstacles=[box], margin_m=1.0, t_max_s=60.0)
    assert run.arrived == 1 and run.intrusions == 0
