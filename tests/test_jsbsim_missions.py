"""Whole missions flown by JSBSim aircraft: generated kilometre-scale maps of light
aircraft (a small sweep here; ``benchmarks/flyable.py --jsbsim-seeds N`` runs the larger
one), the shipped scenario, and determinism.

Checked per mission: every task done, zero intrusions into known obstacles, and the flown
clearance at least ``margin_m`` itself, with no margin breach: each aircraft's plans keep
its tracking bound beyond the margin (``tracking_r`` turn radii, the cross-track bound the
JSBSim tracking tests hold each aircraft to), so its wander stays outside the margin.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("jsbsim")

from uavfleet import api
from uavfleet.scenario.generate_aircraft import generate_aircraft_scenario
from uavfleet.sim import Trace
from uavfleet.sim.engine import Simulator
from uavfleet.sim.vehicles import make_driver
from uavfleet.vehicles.jsbsim_model import JSBSimDriver
from uavfleet.world import Dynamics, Scenario

ROOT = Path(__file__).parent.parent


def _fly(sc: Scenario) -> Trace:
    """The simulator's own driver choice: each UAV's JSBSim aircraft."""
    sim = Simulator(sc)
    assert all(isinstance(u.driver, JSBSimDriver) for u in sim.uavs.values())
    return sim.run()


def _check(sc: Scenario, tr: Trace) -> None:
    s = tr.summary
    assert s["mission_completed"] is True, s
    assert s["tasks_completed"] == len(sc.tasks) and s["tasks_open"] == []
    assert s["obstacle_intrusions"] == 0
    assert s["margin_breaches"] == 0, s
    assert s["min_obstacle_clearance_m"] >= sc.margin_m, s


def test_generated_maps_are_scaled_to_the_aircraft_and_seeded() -> None:
    a, b = generate_aircraft_scenario(3), generate_aircraft_scenario(3)
    assert a == b != generate_aircraft_scenario(4)
    r = a.uavs[0].min_turn_radius_m
    assert r == pytest.approx(45.0**2 / (9.80665 * 0.5773502691896257), rel=1e-9)
    assert all(u.dynamics is Dynamics.JSBSIM and u.aircraft == "c172x" for u in a.uavs)
    assert a.margin_m == pytest.approx(r / 3, abs=0.1)
    assert a.area_m is not None and a.area_m[2] > 10 * r  # kilometres


@pytest.mark.parametrize("seed", [0, 1])
def test_jsbsim_missions_keep_the_margin_and_finish(seed: int) -> None:
    sc = generate_aircraft_scenario(seed)
    _check(sc, _fly(sc))


@pytest.mark.parametrize(("seed", "aircraft", "speed"), [(2, "J3Cub", 30.0)])
def test_four_aircraft_of_another_type_keep_the_margin(
    seed: int, aircraft: str, speed: float
) -> None:
    """A case of the benchmark sweep (4 aircraft, 5 tasks): its own tracking bound."""
    sc = generate_aircraft_scenario(seed, uavs=4, tasks=5, aircraft=aircraft, speed_mps=speed)
    _check(sc, _fly(sc))


def test_shipped_jsbsim_scenario_flies() -> None:
    sc = api.load_scenario(ROOT / "scenarios" / "jsbsim_fixed_wing.yaml")
    assert {u.aircraft for u in sc.uavs} == {"c172x", "J3Cub"}
    _check(sc, _fly(sc))


def test_same_seed_same_jsbsim_mission() -> None:
    """Twice the same trace, and the same as with the drivers built by hand."""
    sc = generate_aircraft_scenario(5, uavs=2, tasks=3, obstacles=6)
    a = _fly(sc).fingerprint()
    assert a == _fly(sc).fingerprint()
    drivers = {u.id: make_driver(u, sc.origin) for u in sc.uavs}
    assert api.simulate(sc, drivers=drivers).fingerprint() == a
