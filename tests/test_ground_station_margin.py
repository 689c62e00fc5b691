"""The ground station's plans keep the margin when an autopilot flies them by go-to: the
paper's two MAVLink flights (scenarios/paper_flight_*.yaml) flown through the ground
station's driver and the sim-vehicle's autopilot without the network
(:mod:`uavfleet.link.loopback`: deterministic, mission time), planned with the tracking
allowance and without it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from uavfleet import api
from uavfleet.link.ground_station import (
    TRACKING_ALLOWANCE_R,
    mission_planner,
    tracking_allowance,
)
from uavfleet.link.loopback import LoopbackLink, bind, loopback_drivers
from uavfleet.sim.trace import Trace
from uavfleet.world import UAVSpec, VehicleKind

ROOT = Path(__file__).parent.parent
FLIGHTS = ["paper_flight_popups", "paper_flight_nofly"]


def _fly(name: str, allowance_m: float) -> tuple[Trace, float]:
    sc = api.load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    drivers = loopback_drivers(sc)
    sim = api.simulator(sc, drivers=drivers, planner=mission_planner(sc, allowance_m))
    bind(sim, drivers)
    return sim.run(), sc.margin_m


@pytest.mark.parametrize("name", FLIGHTS)
def test_go_to_flight_keeps_the_margin_with_the_allowance(name: str) -> None:
    sc = api.load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    allowance = tracking_allowance(sc)
    assert allowance == pytest.approx(TRACKING_ALLOWANCE_R * sc.uavs[0].min_turn_radius_m)
    tr, margin = _fly(name, allowance)
    s = tr.summary
    assert s["mission_completed"] is True and s["tasks_open"] == []
    assert s["obstacle_intrusions"] == 0
    assert s["margin_breaches"] == 0 and s["min_obstacle_clearance_m"] >= margin, s


@pytest.mark.parametrize("name", FLIGHTS)
def test_go_to_flight_planned_at_the_margin_cuts_it(name: str) -> None:
    """Without the allowance the same flights come inside the margin (by 0.05-0.16 m): the
    check above is not vacuous."""
    tr, margin = _fly(name, 0.0)
    assert tr.summary["margin_breaches"] >= 1
    assert tr.summary["min_obstacle_clearance_m"] < margin


def test_no_allowance_for_multirotors() -> None:
    sc = api.load_scenario(ROOT / "scenarios" / "paper_flight_nofly.yaml")
    quad = tuple(
        UAVSpec(u.id, u.position, u.heading_rad, u.speed_mps, VehicleKind.MULTIROTOR)
        for u in sc.uavs
    )

    assert tracking_allowance(dataclasses.replace(sc, uavs=quad)) == 0.0
    assert mission_planner(sc, 0.0) is None


def test_loopback_link_reports_at_its_telemetry_rate() -> None:
    spec = UAVSpec("u", (0.0, 0.0), 0.0, 15.0, max_turn_rate_rad_s=0.5)
    link = LoopbackLink(spec, telemetry_hz=4.0)
    link.goto((1000.0, 0.0))
    times = {link.state(0.1 * k).t_s for k in range(1, 21)}  # type: ignore[union-attr]
    # physics at 20 Hz, telemetry every 0.25 s: 2 s of ticks give 8 or 9 distinct fixes
    assert 8 <= len(times) <= 9
    s = link.state(2.0)
    assert s is not None and s.position[0] == pytest.approx(15.0 * s.t_s, rel=1e-6)


@pytest.mark.parametrize("allowance", [True, False])
def test_go_to_flight_of_jsbsim_aircraft(allowance: bool) -> None:
    """scenarios/jsbsim_fixed_wing.yaml (two c172x and a J3Cub) flown by go-to through the
    ground station's driver and the sim-vehicle's autopilot in JSBSim: with the allowance
    (0.1 R = 44 m) the margin holds (161 m of 150 m); planned at the margin, the Cessnas
    come inside it (149.2 m)."""
    pytest.importorskip("jsbsim")
    sc = api.load_scenario(ROOT / "scenarios" / "jsbsim_fixed_wing.yaml")
    drivers = loopback_drivers(sc)
    assert all(d.link.jsbsim is not None for d in drivers.values())
    a = tracking_allowance(sc) if allowance else 0.0
    sim = api.simulator(sc, drivers=drivers, planner=mission_planner(sc, a))
    bind(sim, drivers)
    s = sim.run().summary
    assert s["mission_completed"] is True and s["tasks_open"] == []
    assert s["obstacle_intrusions"] == 0
    if allowance:
        assert s["margin_breaches"] == 0 and s["min_obstacle_clearance_m"] >= sc.margin_m, s
    else:
        assert s["margin_breaches"] >= 1 and s["min_obstacle_clearance_m"] < sc.margin_m, s
