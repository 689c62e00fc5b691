"""Flyable plans in wind: the ground turn radius, the wind vehicle following ground arcs
within the stated cross-track bound, and the planning scenario of an imperfect world."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.environment import (
    EnvironmentConfig,
    NavigationConfig,
    SeedTree,
    WindConfig,
    WindField,
)
from uavfleet.planning.dubins import Arc, FlyablePath, Line
from uavfleet.planning.wind import ground_turn_radius_m, wind_bound_mps
from uavfleet.sim.disturbances import (
    STEADY_TRACKING_M,
    planning_allowance_m,
    planning_scenario,
    simulated_vehicle,
    wind_tracking_allowance_m,
)
from uavfleet.sim.flyable import flies_commands
from uavfleet.sim.vehicles import WindVehicle
from uavfleet.vehicles.arc_guidance import ArcTracker, project
from uavfleet.vehicles.wind import air_heading_for_course, ground_speed_on_course
from uavfleet.world import Scenario, Task, UAVSpec, VehicleKind

V = 15.0
TURN = math.radians(28.6)
DT = 0.1


def random_plan(rng: np.random.Generator, radius: float) -> FlyablePath:
    """Line, arc, line, arc, line: arcs of ``radius`` either way, sweeps up to a full turn."""
    segs: list[Line | Arc] = []
    x, y, h = 0.0, 0.0, float(rng.uniform(0.0, 2.0 * math.pi))
    for k in range(5):
        if k % 2 == 0:
            n = float(rng.uniform(1.0, 4.0)) * radius
            b = (x + n * math.cos(h), y + n * math.sin(h))
            segs.append(Line((x, y), b))
            x, y = b
        else:
            d = float(rng.choice([-1.0, 1.0]))
            cx, cy = x - d * radius * math.sin(h), y + d * radius * math.cos(h)
            arc = Arc(
                (cx, cy), radius, math.atan2(y - cy, x - cx), d * rng.uniform(0.3, 2 * math.pi)
            )
            segs.append(arc)
            (x, y), h = arc.end, arc.end_heading
    return FlyablePath(tuple(segs))


def fly_in_wind(wind: WindConfig, seed: int) -> tuple[float, FlyablePath, bool]:
    """Fly a random plan of the ground turn radius with the wind vehicle and the arc
    tracker; the worst cross-track error (m), the plan and whether it reached the end."""
    r_g = ground_turn_radius_m(V, TURN, wind_bound_mps(wind))
    spec = UAVSpec("u", (0.0, 0.0), 0.0, V, max_turn_rate_rad_s=TURN, turn_radius_m=r_g)
    path = random_plan(np.random.default_rng(seed), r_g)
    spec = dataclasses.replace(spec, heading_rad=path.start_heading)
    drv = simulated_vehicle(EnvironmentConfig(wind=wind), spec)
    assert isinstance(drv, WindVehicle)
    field = WindField(wind, ["u"], SeedTree(seed))
    tracker = ArcTracker.start(path, spec, r_g)
    state = drv.state()
    worst = 0.0
    for _ in range(int(3 * path.length / (V * DT)) + 200):
        tracker, cmd = tracker.command(spec, state, DT)
        if tracker.done:
            break
        drv.set_wind(wind.steady_mps, field.step(DT, {"u": V})["u"])
        state = drv.apply(cmd, None, 0.0, DT)
        worst = max(worst, abs(project(path, state.position, 0.0, path.length).cross_track_m))
    return worst, path, tracker.done


@settings(max_examples=40, deadline=None)
@given(
    speed=st.floats(0.1, 0.8 * V),
    from_deg=st.floats(0.0, 360.0),
    seed=st.integers(0, 10_000),
)
def test_ground_arcs_in_a_steady_wind_stay_within_the_bound(speed, from_deg, seed):
    wind = WindConfig(speed_mps=speed, from_deg=from_deg)
    worst, _, done = fly_in_wind(wind, seed)
    assert done
    assert worst <= STEADY_TRACKING_M


def test_ground_arcs_in_gusts_stay_within_the_tracking_allowance():
    wind = WindConfig(speed_mps=5.0, from_deg=270.0, gust_mps=1.5)
    bound = wind_tracking_allowance_m(wind)
    rng = np.random.default_rng(3)
    worst = []
    for seed in range(30):
        w = dataclasses.replace(wind, from_deg=float(rng.uniform(0.0, 360.0)))
        e, _, done = fly_in_wind(w, seed)
        assert done
        worst.append(e)
    assert max(worst) <= bound, (max(worst), bound)
    assert max(worst) > STEADY_TRACKING_M  # the gusts do push: the bound is not vacuous


def test_the_nose_rate_on_a_ground_circle_stays_within_the_limit():
    # psi' = v_g chi' / (V cos(crab)) all round a circle of the ground radius
    for w_mps in (0.0, 3.0, 7.5, 12.0):
        r_g = ground_turn_radius_m(V, TURN, w_mps)
        wind = (w_mps, 0.0)
        chis = np.linspace(-math.pi, math.pi, 3601)
        psis = np.unwrap([air_heading_for_course(c, V, wind) for c in chis])
        vg = np.array([ground_speed_on_course(c, V, wind) for c in chis])
        rate = np.diff(psis) / np.diff(chis) * (0.5 * (vg[1:] + vg[:-1]) / r_g)
        assert rate.max() <= TURN * (1 + 1e-3)
        assert rate.max() >= TURN * 0.99  # tight downwind
    # the course-rate bound alone would need the nose faster than it turns
    r_course = (V + 7.5) / TURN
    assert (V + 7.5) ** 2 / (V * r_course) > 1.4 * TURN


def test_wind_vehicle_flies_turn_rates_and_states_its_allowance():
    spec = UAVSpec("u", (0.0, 0.0), 0.0, V, max_turn_rate_rad_s=TURN)
    wind = WindConfig(speed_mps=5.0, gust_mps=1.5)
    drv = simulated_vehicle(EnvironmentConfig(wind=wind), spec)
    assert flies_commands(drv)
    assert drv.tracking_allowance_m == pytest.approx(wind_tracking_allowance_m(wind))  # type: ignore[attr-defined]
    env = EnvironmentConfig(wind=wind, navigation=NavigationConfig(position_sigma_m=1.0))
    assert simulated_vehicle(env, spec).tracking_allowance_m == pytest.approx(  # type: ignore[attr-defined]
        planning_allowance_m(env)
    )
    mr = dataclasses.replace(spec, kind=VehicleKind.MULTIROTOR)
    assert simulated_vehicle(EnvironmentConfig(wind=wind), mr).tracking_allowance_m == 0.0  # type: ignore[attr-defined]


def _scenario(env: EnvironmentConfig) -> Scenario:
    u = UAVSpec("u", (0.0, 0.0), 0.0, V, max_turn_rate_rad_s=TURN)
    return Scenario(
        name="w", margin_m=2.0, uavs=(u,), tasks=(Task("t", (50.0, 0.0)),), environment=env
    )


def test_planning_scenario_of_a_perfect_world_is_the_scenario():
    s = _scenario(EnvironmentConfig())
    assert planning_scenario(s) is s


def test_planning_scenario_in_wind_and_noise():
    wind = WindConfig(speed_mps=5.0, gust_mps=1.5)
    env = EnvironmentConfig(wind=wind, navigation=NavigationConfig(position_sigma_m=1.0))
    s = _scenario(env)
    p = planning_scenario(s)
    assert p.margin_m == pytest.approx(2.0 + 2.0 + wind_tracking_allowance_m(wind))
    assert planning_allowance_m(env) == pytest.approx(p.margin_m - 2.0)
    assert p.uavs[0].min_turn_radius_m == pytest.approx(ground_turn_radius_m(V, TURN, 8.0))
    assert p.uavs[0].min_turn_radius_m > s.uavs[0].min_turn_radius_m
    assert s.margin_m == 2.0  # the safety measurements keep the scenario's own


# -- the sweep: dense maps in wind -------------------------------------------------------

DENSE = {"uavs": 3, "tasks": 5, "obstacles": 10, "popups": 0}
DENSE_KW = {"speed_mps": 15.0, "max_turn_rate_dps": 15.0, "obstacle_size_m": 40.0}


@pytest.mark.parametrize(
    ("seed", "wind_mps", "gust_mps"), [(0, 3.0, 0.5), (2, 3.0, 0.5), (4, 5.0, 1.5)]
)
def test_dense_fixed_wing_missions_in_wind_fly_arcs_and_keep_the_margin(
    seed: int, wind_mps: float, gust_mps: float
) -> None:
    """The dense maps of ``tests/test_sim_flyable.py`` (R = 57 m in still air) in wind from
    a direction per seed: every plan a flyable one (arcs of the ground radius, no polyline
    fallback), no intrusion, no margin breach (the planners keep the tracking allowance on
    top of the margin), every task done."""
    from uavfleet import api
    from uavfleet.scenario.generate import generate_scenario
    from uavfleet.world import SimConfig

    s = generate_scenario(**DENSE, seed=seed, **DENSE_KW, sim=SimConfig(t_max_s=400.0))
    wind = WindConfig(speed_mps=wind_mps, from_deg=40.0 * seed, gust_mps=gust_mps)
    s = dataclasses.replace(s, environment=EnvironmentConfig(wind=wind))
    sim = api.simulator(s, seed=seed)
    tr = sim.run()
    m = tr.summary
    planned = [e for e in tr.events if e.type == "PathPlanned"]
    assert planned and all(e.data.get("planner") == "flyable" for e in planned)
    r_g = ground_turn_radius_m(15.0, math.radians(15.0), wind_bound_mps(wind))
    assert all(u.spec.min_turn_radius_m == pytest.approx(r_g) for u in sim.uavs.values())
    assert m["obstacle_intrusions"] == 0
    assert m["margin_breaches"] == 0, m["min_obstacle_clearance_m"]
    assert m["mission_completed"]
