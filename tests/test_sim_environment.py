"""Missions in an uncertain world (the scenario's ``environment:``, issue #14), end to end:

* determinism: the same seed gives the same trace with any disturbance on; a different
  seed gives a different trace whenever one is on, and the very same trace when all are
  off (the seed is inert in a perfect world);
* wind: a UAV flying a straight leg in a crosswind keeps its ground track (it crabs);
* navigation noise: decisions follow the believed state, the safety measurements the
  truth, and both are in the trace (and in its run directory);
* detection: with probability 0 a pop-up never becomes known by sensing.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from uavfleet import api
from uavfleet.environment import (
    CommsConfig,
    DetectionConfig,
    EnvironmentConfig,
    NavigationConfig,
    WindConfig,
)
from uavfleet.sim import events as ev
from uavfleet.sim.trace import read_run
from uavfleet.world import (
    Obstacle,
    PopUp,
    Scenario,
    SimConfig,
    Task,
    UAVSpec,
    VehicleKind,
)

WIND = WindConfig(speed_mps=3.0, from_deg=0.0, gust_mps=1.0, length_scale_m=50.0)
NAV = NavigationConfig(position_sigma_m=0.5, heading_sigma_deg=2.0, correlation_s=2.0)
COMMS = CommsConfig(loss=0.5, latency_s=1.0)
DETECT = DetectionConfig(probability=0.3)
ALL = EnvironmentConfig(wind=WIND, navigation=NAV, comms=COMMS, detection=DETECT)
ONE_AT_A_TIME = {
    "wind": EnvironmentConfig(wind=WIND),
    "gusts only": EnvironmentConfig(wind=WindConfig(gust_mps=1.0)),
    "navigation": EnvironmentConfig(navigation=NAV),
    "comms": EnvironmentConfig(comms=COMMS),
    "detection": EnvironmentConfig(detection=DETECT),
    "all": ALL,
}


def uav(
    uid: str, x: float, y: float, heading_deg: float, kind: str = "fixed_wing", caps: str = ""
) -> UAVSpec:
    k = VehicleKind(kind)
    return UAVSpec(
        id=uid,
        position=(x, y),
        heading_rad=math.radians(heading_deg),
        speed_mps=10.0 if k is VehicleKind.FIXED_WING else 6.0,
        kind=k,
        max_turn_rate_rad_s=math.radians(60.0 if k is VehicleKind.FIXED_WING else 180.0),
        capabilities=frozenset(caps.split()),
    )


def crossing(env: EnvironmentConfig, kind: str = "fixed_wing") -> Scenario:
    """Two UAVs flying head-on (each holds the only capability its first task needs), past
    a pop-up in sensing range, then on to a task behind a known block: every disturbance
    has something to act on."""
    return Scenario(
        name="crossing",
        margin_m=3.0,
        uavs=(
            uav("u1", 0.0, 0.0, 0.0, kind, "camera"),
            uav("u2", 150.0, 3.0, 180.0, kind, "lidar"),
        ),
        tasks=(
            Task("east", (160.0, 0.0), "camera"),
            Task("west", (-10.0, 3.0), "lidar"),
            Task("north", (75.0, 200.0)),
        ),
        obstacles=(
            Obstacle("block", ((60.0, 150.0), (90.0, 150.0), (90.0, 170.0), (60.0, 170.0))),
        ),
        popups=(PopUp("p", ((70.0, 18.0), (80.0, 18.0), (75.0, 28.0)), appears_s=1.0),),
        sim=SimConfig(
            dt_s=0.1, t_max_s=150.0, task_radius_m=3.0, separation_m=2.0, sensor_range_m=25.0
        ),
        environment=env,
    )


@pytest.mark.parametrize("name", sorted(ONE_AT_A_TIME))
def test_same_seed_same_trace_different_seed_different_trace(name: str) -> None:
    sc = crossing(ONE_AT_A_TIME[name])
    a, b = api.simulate(sc, seed=3), api.simulate(sc, seed=3)
    assert a.fingerprint() == b.fingerprint()
    assert a.summary == {**b.summary, "wall_s": a.summary["wall_s"], **_timings(a)}
    others = {api.simulate(sc, seed=s).fingerprint() for s in (4, 5)}
    assert a.fingerprint() not in others, f"{name}: the seed changed nothing"


def _timings(t: object) -> dict[str, object]:
    s = t.summary  # type: ignore[attr-defined]
    return {k: v for k, v in s.items() if k.endswith("_ms")}


def test_everything_off_the_seed_is_inert() -> None:
    sc = crossing(EnvironmentConfig())
    prints = {api.simulate(sc, seed=s).fingerprint() for s in (0, 1, 2, 12345)}
    assert len(prints) == 1
    assert api.simulate(sc, seed=1).believed is None


def straight_leg(env: EnvironmentConfig, kind: str) -> Scenario:
    return Scenario(
        name="leg",
        margin_m=1.0,
        uavs=(uav("u", 0.0, 0.0, 0.0, kind),),
        tasks=(Task("far", (800.0, 0.0)),),
        sim=SimConfig(dt_s=0.1, t_max_s=600.0, task_radius_m=3.0),
        environment=env,
    )


@pytest.mark.parametrize("kind", ["fixed_wing", "multirotor"])
@pytest.mark.parametrize("from_deg", [0.0, 180.0, 45.0, 300.0])
def test_straight_leg_in_a_crosswind_keeps_its_track(kind: str, from_deg: float) -> None:
    """Steady wind half the fixed-wing's airspeed (4/6 of the multirotor's): off the track
    by under 0.5 m after the first 100 m, and the task is reached."""
    speed = 5.0 if kind == "fixed_wing" else 4.0
    tr = api.simulate(straight_leg(EnvironmentConfig(wind=WindConfig(speed, from_deg)), kind))
    assert tr.summary["mission_completed"]
    xy = tr.track("u")
    xy = xy[~np.isnan(xy[:, 0])]
    assert np.abs(xy[:, 1]).max() < 3.0
    assert np.abs(xy[xy[:, 0] > 100.0, 1]).max() < 0.5


@pytest.mark.parametrize("seed", range(5))
def test_straight_leg_in_gusts_stays_within_a_bound(seed: int) -> None:
    """5 m/s of crosswind with 1.5 m/s gusts (correlated over 20 s of flight) on a 10 m/s
    aircraft: the guidance flies the leg back, within its 19 m lookahead."""
    env = EnvironmentConfig(wind=WindConfig(5.0, 0.0, gust_mps=1.5, length_scale_m=200.0))
    tr = api.simulate(straight_leg(env, "fixed_wing"), seed=seed)
    assert tr.summary["mission_completed"]
    xy = tr.track("u")
    xy = xy[~np.isnan(xy[:, 0])]
    assert np.abs(xy[xy[:, 0] > 100.0, 1]).max() < 15.0


def test_wind_changes_the_ground_speed_not_the_airspeed() -> None:
    """Tailwind: the 800 m leg takes 800 / (10 + 4) s instead of 80 s."""
    calm = api.simulate(straight_leg(EnvironmentConfig(), "fixed_wing"))
    tail = api.simulate(straight_leg(EnvironmentConfig(wind=WindConfig(4.0, 270.0)), "fixed_wing"))
    assert calm.summary["makespan_s"] == pytest.approx(800.0 / 10.0, abs=1.0)
    assert tail.summary["makespan_s"] == pytest.approx(800.0 / 14.0, abs=1.0)
    j = tail.uav_ids.index("u")
    assert np.nanmax(tail.states[:, j, 3]) == pytest.approx(14.0, abs=1e-6)


def _clearance(track: np.ndarray, poly: Polygon) -> float:
    pts = track[~np.isnan(track[:, 0])]
    return float(poly.exterior.distance(LineString(pts)))


def test_safety_is_measured_on_the_truth_and_the_belief_is_recorded(tmp_path: Path) -> None:
    """A UAV passes a wall with a slowly varying 2 m navigation error: the trace's true and
    believed tracks differ, the summary's clearance is the true track's, and the run
    directory gives both back."""
    env = EnvironmentConfig(navigation=NavigationConfig(position_sigma_m=2.0, correlation_s=30.0))
    wall = Obstacle("wall", ((40.0, 4.0), (80.0, 4.0), (80.0, 20.0), (40.0, 20.0)))
    sc = Scenario(
        name="wall",
        margin_m=1.0,
        uavs=(uav("u", 0.0, 0.0, 0.0),),
        tasks=(Task("end", (120.0, 0.0)),),
        obstacles=(wall,),
        sim=SimConfig(dt_s=0.1, t_max_s=60.0, task_radius_m=2.0),
        environment=env,
    )
    poly = wall.shape()
    differ = 0
    for seed in range(4):
        tr = api.simulate(sc, seed=seed)
        assert tr.believed is not None
        true_xy, believed_xy = tr.track("u"), tr.believed_track("u")
        assert np.nanmax(np.hypot(*(true_xy - believed_xy).T)) > 0.5
        truth_clear = _clearance(true_xy, poly)
        differ += abs(truth_clear - _clearance(believed_xy, poly)) > 0.5
        # (the summary measures the flown arcs, this the chords between samples)
        assert tr.summary["min_obstacle_clearance_m"] == pytest.approx(truth_clear, abs=0.05)
    assert differ >= 2  # the summary could not have been measured on the belief
    # the task was done where the UAV believed it passed it (within task_radius_m)
    done = next(tr.events_of(ev.TASK_COMPLETED))
    k = tr.at(done.t_s)
    near = [Point(believed_xy[i]).distance(Point(120.0, 0.0)) for i in range(max(0, k - 1), k + 1)]
    assert min(near) <= 2.0 + 1.0  # swept between samples, so within a tick's flight
    out = api.write_outputs(tr, tmp_path / "run", picture=False)
    back = read_run(out)
    assert back.believed is not None
    np.testing.assert_allclose(back.believed[:, :, :2], tr.believed[:, :, :2], atol=1e-4)
    np.testing.assert_allclose(back.states[:, :, :2], tr.states[:, :, :2], atol=1e-4)


def test_separation_is_measured_on_the_truth() -> None:
    tr = api.simulate(crossing(EnvironmentConfig(navigation=NAV)), seed=1)
    assert tr.believed is not None
    i, j = (tr.uav_ids.index(u) for u in ("u1", "u2"))
    both = tr.alive[:, i] & tr.alive[:, j]
    d = np.hypot(*(tr.states[both, i, :2] - tr.states[both, j, :2]).T)
    assert tr.summary["min_separation_m"] <= float(d.min()) + 1e-6


@pytest.mark.parametrize("kind", ["fixed_wing", "multirotor"])
def test_detection_probability_zero_the_popup_is_never_sensed(kind: str) -> None:
    seen = api.simulate(crossing(EnvironmentConfig(), kind), seed=1)
    assert any(e.data["obstacle"] == "p" for e in seen.events_of(ev.OBSTACLE_DETECTED))
    for seed in range(3):
        blind = api.simulate(
            crossing(EnvironmentConfig(detection=DetectionConfig(0.0)), kind), seed=seed
        )
        assert any(e.data["obstacle"] == "p" for e in blind.events_of(ev.OBSTACLE_APPEARED))
        assert not list(blind.events_of(ev.OBSTACLE_DETECTED))


def test_a_lower_detection_probability_detects_later_on_average() -> None:
    def first(p: float, seed: int) -> float:
        tr = api.simulate(crossing(EnvironmentConfig(detection=DetectionConfig(p))), seed=seed)
        return min((e.t_s for e in tr.events_of(ev.OBSTACLE_DETECTED)), default=math.inf)

    sure = first(1.0, 0)
    late = [first(0.05, s) for s in range(6)]
    assert all(t >= sure for t in late)
    assert np.mean([t for t in late if math.isfinite(t)] or [math.inf]) > sure


def test_environment_is_kept_by_the_run_directory(tmp_path: Path) -> None:
    sc = crossing(ALL)
    out = api.write_outputs(api.simulate(sc, seed=1), tmp_path / "r", picture=False)
    back = read_run(out)
    assert back.scenario is not None and back.scenario.environment == ALL
    assert dataclasses.replace(back.scenario, environment=ALL) == back.scenario


def test_vehicles_behind_external_drivers_get_no_simulated_disturbances() -> None:
    """A ground station hands the simulator its vehicles' drivers: the real air and the
    real navigation are theirs, so the scenario's environment adds nothing."""
    from uavfleet.sim.engine import Simulator
    from uavfleet.sim.vehicles import SimulatedVehicle

    calm = crossing(EnvironmentConfig())
    rough = crossing(ALL)

    def drivers(sc: Scenario) -> dict[str, SimulatedVehicle]:
        return {u.id: SimulatedVehicle(u) for u in sc.uavs}

    a = Simulator(calm, seed=1, drivers=drivers(calm)).run()
    b = Simulator(rough, seed=2, drivers=drivers(rough)).run()
    assert b.believed is None
    np.testing.assert_array_equal(a.states, b.states)
    assert [e.type for e in a.events] == [e.type for e in b.events]
