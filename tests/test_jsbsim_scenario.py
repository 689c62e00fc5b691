"""Scenario files with JSBSim UAVs: ``dynamics: jsbsim`` and ``aircraft:``, validated
against the catalogue and what the jsbsim package ships, the turn rate taken from the
aircraft (a disagreeing file value refused, naming the field), round trips through the
writer, and the simulator's driver choice."""

from __future__ import annotations

import math
import os
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.errors import ScenarioError
from uavfleet.scenario import parse_scenario
from uavfleet.scenario.load import scenario_to_dict
from uavfleet.sim.vehicles import SimulatedVehicle, make_driver
from uavfleet.vehicles import aircraft as ac
from uavfleet.world import Dynamics, UAVSpec, VehicleKind


def _doc(**uav: Any) -> dict[str, Any]:
    u = {"id": "a", "position": [0.0, 0.0], "speed_mps": 50.0, **uav}
    return {
        "schema_version": 1,
        "name": "j",
        "margin_m": 50.0,
        "uavs": [u],
        "tasks": [{"id": "t", "position": [3000.0, 0.0]}],
    }


def _problems(**uav: Any) -> dict[str, str]:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_doc(**uav))
    return {p.path: p.message for p in err.value.problems}


def test_default_is_kinematic() -> None:
    u = parse_scenario(_doc()).uavs[0]
    assert u.dynamics is Dynamics.KINEMATIC and u.aircraft is None
    assert isinstance(make_driver(u), SimulatedVehicle)


@pytest.mark.parametrize("name", sorted(ac.AIRCRAFT))
def test_turn_rate_comes_from_the_aircraft(name: str) -> None:
    t = ac.AIRCRAFT[name]
    v = 0.5 * (t.min_speed_mps + t.max_speed_mps)
    u = parse_scenario(_doc(dynamics="jsbsim", aircraft=name, speed_mps=v)).uavs[0]
    assert u.dynamics is Dynamics.JSBSIM and u.aircraft == name
    g, phi = 9.80665, math.radians(30.0)
    assert u.min_turn_radius_m == pytest.approx(v * v / (g * math.tan(phi)), rel=1e-12)
    # a file value that agrees (to 1 %) is accepted as given
    dps = math.degrees(g * math.tan(phi) / v) * 1.005
    u2 = parse_scenario(
        _doc(dynamics="jsbsim", aircraft=name, speed_mps=v, max_turn_rate_dps=dps)
    ).uavs[0]
    assert math.degrees(u2.max_turn_rate_rad_s) == pytest.approx(dps)


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(sorted(ac.AIRCRAFT)), f=st.floats(0.0, 1.0), dps=st.floats(0.1, 90))
def test_a_disagreeing_turn_rate_is_refused_naming_the_field(
    name: str, f: float, dps: float
) -> None:
    t = ac.AIRCRAFT[name]
    v = t.min_speed_mps + f * (t.max_speed_mps - t.min_speed_mps)
    w = math.degrees(ac.turn_rate_rad_s(v))
    doc = _doc(dynamics="jsbsim", aircraft=name, speed_mps=v, max_turn_rate_dps=dps)
    if abs(dps - w) <= 0.0099 * w:
        parse_scenario(doc)
    elif abs(dps - w) > 0.0101 * w:
        with pytest.raises(ScenarioError) as err:
            parse_scenario(doc)
        (p,) = err.value.problems
        assert p.path == "uavs[0].max_turn_rate_dps"
        assert "turns as its aircraft does" in p.message and name in p.message
        assert "(a)" in (p.where or "")


def test_bad_jsbsim_uavs_name_field_and_uav() -> None:
    assert (
        "unknown aircraft 'c172'"
        in _problems(dynamics="jsbsim", aircraft="c172")["uavs[0].aircraft"]
    )
    assert (
        "did you mean 'J3Cub'"
        in _problems(dynamics="jsbsim", aircraft="j3cub", speed_mps=30)["uavs[0].aircraft"]
    )
    assert "required for dynamics: jsbsim" in _problems(dynamics="jsbsim")["uavs[0].aircraft"]
    assert "only for dynamics: jsbsim" in _problems(aircraft="c172x")["uavs[0].aircraft"]
    assert (
        "fixed-wing"
        in _problems(dynamics="jsbsim", aircraft="c172x", kind="multirotor")["uavs[0].kind"]
    )
    msg = _problems(dynamics="jsbsim", aircraft="J3Cub", speed_mps=80)["uavs[0].speed_mps"]
    assert "22-40 m/s" in msg and "80" in msg
    assert "must be one of" in _problems(dynamics="jsb")["uavs[0].dynamics"]
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_doc(dynamics="jsbsim", aircraft="nope"))
    assert "uavs[0] (a).aircraft" in str(err.value)


def test_shipped_but_untuned_aircraft_is_named_as_such() -> None:
    pytest.importorskip("jsbsim")
    msg = _problems(dynamics="jsbsim", aircraft="c310")["uavs[0].aircraft"]
    assert "ships with JSBSim but our autopilot is not tuned for it" in msg


def test_scenario_with_jsbsim_uavs_round_trips() -> None:
    s = parse_scenario(_doc(dynamics="jsbsim", aircraft="J3Cub", speed_mps=30.0))
    d = scenario_to_dict(s)
    assert d["uavs"][0]["dynamics"] == "jsbsim" and d["uavs"][0]["aircraft"] == "J3Cub"
    assert parse_scenario(d) == s
    k = scenario_to_dict(parse_scenario(_doc()))
    assert "dynamics" not in k["uavs"][0] and "aircraft" not in k["uavs"][0]


# -- against the jsbsim package itself -------------------------------------------------------


def test_catalogue_is_what_the_package_ships() -> None:
    jsbsim = pytest.importorskip("jsbsim")
    root = os.path.join(jsbsim.get_default_root_dir(), "aircraft")
    listed = {n for n in os.listdir(root) if os.path.isfile(os.path.join(root, n, f"{n}.xml"))}
    assert ac.shipped() == frozenset(listed)
    assert set(ac.AIRCRAFT) <= listed


@pytest.mark.parametrize("name", sorted(ac.AIRCRAFT))
def test_every_catalogue_aircraft_trims_across_its_speed_range(name: str) -> None:
    """The speed range validation allows is one JSBSim trims (its ends and middle), and the
    trimmed aircraft's own turn radius is the one the scenario gets."""
    pytest.importorskip("jsbsim")
    from uavfleet.vehicles.jsbsim_model import JSBSimAircraft

    t = ac.AIRCRAFT[name]
    for v in (t.min_speed_mps, 0.5 * (t.min_speed_mps + t.max_speed_mps), t.max_speed_mps):
        a = JSBSimAircraft("a", name, (0.0, 0.0), 0.0, v, ac.CRUISE_ALTITUDE_M)
        assert a.turn_radius_m == pytest.approx(ac.turn_radius_m(v), rel=1e-12)
        assert a.airspeed_mps == pytest.approx(v, rel=0.02)


def test_a_jsbsim_uav_gets_a_jsbsim_driver_at_its_start() -> None:
    pytest.importorskip("jsbsim")
    from uavfleet.vehicles.jsbsim_model import JSBSimDriver

    spec = parse_scenario(
        _doc(dynamics="jsbsim", aircraft="c172x", position=[1200.0, -300.0], heading_deg=45.0)
    ).uavs[0]
    drv = make_driver(spec)
    assert isinstance(drv, JSBSimDriver)
    assert drv.spec is spec  # the scenario's UAV: capabilities, id, turn rate
    s = drv.state()
    assert s.position == pytest.approx((1200.0, -300.0), abs=0.5)
    assert s.heading_rad == pytest.approx(math.radians(45.0), abs=0.01)
    assert drv.aircraft.turn_radius_m == pytest.approx(spec.min_turn_radius_m, rel=1e-12)


def test_spec_defaults_keep_code_built_scenarios_kinematic() -> None:
    u = UAVSpec("u", (0.0, 0.0), 0.0, 10.0)
    assert u.dynamics is Dynamics.KINEMATIC and u.kind is VehicleKind.FIXED_WING


def test_a_disagreeing_turn_radius_is_refused_naming_the_field() -> None:
    msg = _problems(dynamics="jsbsim", aircraft="c172x", min_turn_radius_m=200.0)[
        "uavs[0].min_turn_radius_m"
    ]
    assert "turns on 441.6 m" in msg and "200" in msg
    r = 50.0**2 / (9.80665 * math.tan(math.radians(30.0)))
    u = parse_scenario(_doc(dynamics="jsbsim", aircraft="c172x", min_turn_radius_m=r)).uavs[0]
    assert u.min_turn_radius_m == pytest.approx(r)
