"""Fixed-wings on flyable plans in the simulator (uavfleet.sim.flyable and its use by the
engine and the tasking): plans from the pose and heading, arcs in the events, pop-up
replans, holding circles, fallbacks, and the seeded sweep over dense maps that the
polyline plans fail (zero intrusions, flown clearance >= margin - tracking allowance,
every task done)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from uavfleet import api
from uavfleet.environment import EnvironmentConfig, NavigationConfig
from uavfleet.planning.dubins import Arc
from uavfleet.planning.flyable import FlyablePlanner
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import events as ev
from uavfleet.sim.flyable import (
    ArcFollower,
    FlyablePlans,
    densify,
    flies_commands,
    tracking_allowance_m,
)
from uavfleet.sim.vehicles import SimulatedVehicle
from uavfleet.world import (
    Obstacle,
    PlanningConfig,
    PopUp,
    Scenario,
    SimConfig,
    Task,
    UAVSpec,
    VehicleKind,
)

W = math.radians(30.0)  # turn rate of the test aircraft: R = 10 m / 0.5236 rad/s = 19.1 m


def box(oid: str, x0: float, y0: float, x1: float, y1: float) -> Obstacle:
    return Obstacle(oid, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def scenario(flyable: bool = True, **kw: object) -> Scenario:
    base: dict[str, object] = {
        "name": "fly",
        "margin_m": 3.0,
        "uavs": (UAVSpec("u1", (0.0, 0.0), math.pi / 2, 10.0, max_turn_rate_rad_s=W),),
        "tasks": (Task("t1", (150.0, 0.0)),),
        "obstacles": (box("wall", 60.0, -40.0, 70.0, 40.0),),
        "planning": PlanningConfig(flyable=flyable),
        "sim": SimConfig(dt_s=0.1, t_max_s=200.0, task_radius_m=2.0),
    }
    base.update(kw)
    return Scenario(**base)  # type: ignore[arg-type]


def plans(trace: object) -> list[ev.TraceEvent]:  # type: ignore[name-defined]
    return list(trace.events_of(ev.PATH_PLANNED))  # type: ignore[attr-defined]


def headings(path: list[list[float]]) -> np.ndarray:
    p = np.asarray(path)
    d = np.diff(p, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


# -- the pieces -------------------------------------------------------------------------


def test_who_gets_flyable_plans() -> None:
    plans_on = FlyablePlans({}, 2.0)
    fw = UAVSpec("f", (0.0, 0.0), 0.0, 10.0)
    mr = UAVSpec("m", (0.0, 0.0), 0.0, 5.0, kind=VehicleKind.MULTIROTOR)
    sim = SimulatedVehicle(fw)
    assert flies_commands(sim) and not flies_commands(object())
    assert plans_on.applies(fw, sim)
    assert not plans_on.applies(mr, SimulatedVehicle(mr))  # multirotors keep polylines
    assert not plans_on.applies(fw, object())  # a vehicle with its own autopilot
    assert not FlyablePlans({}, 2.0, enabled=False).applies(fw, sim)


def test_densified_plan_is_faithful_and_ordered() -> None:
    r = 19.0
    res = FlyablePlanner([[(60, -40), (70, -40), (70, 40), (60, 40)]], 3.0, r).plan(
        (0.0, 0.0), math.pi / 2, (150.0, 0.0)
    )
    assert res.ok and res.path is not None
    pts, ss = densify(res.path, r)
    assert np.all(np.diff(ss) > 0) and ss[-1] == pytest.approx(res.path.length)
    exact, _ = res.path.sample(ss)
    np.testing.assert_allclose(pts, exact, atol=1e-9)  # the points lie on the path
    # chords stay within 0.5 % of R of the arcs: mid-chord points are that close
    mid = 0.5 * (pts[1:] + pts[:-1])
    on, _ = res.path.sample(0.5 * (ss[1:] + ss[:-1]))
    assert float(np.max(np.hypot(*(mid - on).T))) <= 0.005 * r + 1e-9
    f = ArcFollower.start(res.path, UAVSpec("u", (0, 0), 0.0, 10.0, max_turn_rate_rad_s=10 / r))
    assert f.rest((0.0, 0.0))[1:] == list(f.polyline()[1:])
    assert f.remaining_m((0.0, 0.0)) == pytest.approx(res.path.length)


def test_holding_circle_keeps_the_margin_or_is_refused() -> None:
    spec = UAVSpec("u", (0.0, 0.0), 0.0, 10.0, max_turn_rate_rad_s=W)
    r = spec.min_turn_radius_m

    def strip(y0: float, y1: float) -> Polygon:
        return Polygon([(-300, y0), (300, y0), (300, y1), (-300, y1)])

    north = strip(3 * r + 4, 3 * r + 10)
    plans_ = FlyablePlans({"n": north}, 3.0)
    # heading east, a wall 3 R + 4 m to the north: the first candidate (1.5 R to the
    # left) reaches 3 R north, 4 m from the wall, more than the 3 m margin
    c = plans_.hold(spec, (0.0, 0.0), 0.0)
    assert c is not None and isinstance(c.segments[0], Arc)
    assert c.segments[0].sweep > 0 and c.segments[0].radius == pytest.approx(1.5 * r)
    assert LineString(c.polyline(0.001)).distance(north) >= 3.0 - 1e-6
    # 2 R further north no left circle fits: the first clear one turns right
    c2 = plans_.hold(spec, (0.0, 2.0 * r), 0.0)
    assert c2 is not None and isinstance(c2.segments[0], Arc) and c2.segments[0].sweep < 0
    assert LineString(c2.polyline(0.001)).distance(north) >= 3.0 - 1e-6
    # walls 2 R + 1 m to either side: even the tightest circles come within 1 m
    boxed = FlyablePlans(
        {"n": strip(2 * r + 1, 2 * r + 9), "s": strip(-2 * r - 9, -2 * r - 1)}, 3.0
    )
    assert boxed.hold(spec, (0.0, 0.0), 0.0) is None


# -- in the simulator -------------------------------------------------------------------


def test_fixed_wing_is_planned_from_its_pose_with_arcs_and_flies_them() -> None:
    tr = api.simulate(scenario())
    s = tr.summary
    assert s["mission_completed"] and s["obstacle_intrusions"] == 0
    first = plans(tr)[0]
    d = first.data
    assert d["planner"] == "flyable" and d["status"] == "found"
    assert d["path"][0] == [0.0, 0.0]
    h = headings(d["path"])
    assert abs(h[0] - math.pi / 2) < 0.11  # leaves along its heading (north), not east
    # curvature-bounded: between chords the heading turns no more than on a circle of R
    r = 10.0 / W
    seg = np.hypot(*np.diff(np.asarray(d["path"]), axis=0).T)
    half = np.arcsin(np.minimum(1.0, seg / (2 * r)))  # half the angle a chord subtends
    assert np.all(np.abs(np.diff(h)) <= half[1:] + half[:-1] + 1e-6)
    assert d["length_m"] >= d["lower_bound_m"] - 1e-6
    # flown within the tracking allowance of the plan until the task is done
    path = LineString(d["path"])
    done_t = next(e.t_s for e in tr.events_of(ev.TASK_COMPLETED))
    track = tr.track("u1")[: round(done_t / 0.1)]
    worst = max(path.distance(LineString([p, p])) for p in map(tuple, track))
    spec = scenario().uavs[0]
    assert worst <= tracking_allowance_m(spec, 0.1) + 0.005 * r
    assert s["min_obstacle_clearance_m"] >= 3.0 - tracking_allowance_m(spec, 0.1)


def test_flyable_off_and_multirotors_keep_polylines() -> None:
    tr = api.simulate(scenario(flyable=False))
    d = plans(tr)[0].data
    assert d["status"] == "exact" and "planner" not in d and len(d["path"]) <= 6
    mr = UAVSpec("u1", (0.0, 0.0), math.pi / 2, 5.0, kind=VehicleKind.MULTIROTOR)
    tr2 = api.simulate(scenario(uavs=(mr,)))
    assert all(e.data["status"] == "exact" for e in plans(tr2))
    assert tr2.summary["mission_completed"]


def test_same_seed_same_flyable_run() -> None:
    # navigation noise draws from the run's seed, so the seed is not inert here
    env = EnvironmentConfig(navigation=NavigationConfig(position_sigma_m=0.3, correlation_s=2.0))
    sc = scenario(environment=env)
    a, b = api.simulate(sc, seed=4), api.simulate(sc, seed=4)
    assert a.fingerprint() == b.fingerprint()
    assert api.simulate(sc, seed=5).fingerprint() != a.fingerprint()


def test_a_popup_on_the_plan_is_replanned_from_the_pose_and_heading() -> None:
    sc = scenario(
        obstacles=(),
        popups=(PopUp("p", ((70.0, -15.0), (80.0, -15.0), (80.0, 15.0), (70.0, 15.0)), 1.0),),
        sim=SimConfig(dt_s=0.1, t_max_s=200.0, task_radius_m=2.0, sensing=False),
    )
    tr = api.simulate(sc)
    assert tr.summary["mission_completed"] and tr.summary["obstacle_intrusions"] == 0
    again = [e for e in plans(tr) if e.data["reason"] == "popup"]
    assert again and again[0].data["planner"] == "flyable"
    t = again[0].t_s
    k = round(t / 0.1)
    x, y, h, _ = tr.states[k, 0]
    assert again[0].data["path"][0] == pytest.approx([x, y], abs=1e-5)
    h0 = headings(again[0].data["path"])[0]
    # leaves along its heading (the first chord of a turn is half a chord angle off)
    assert abs(math.remainder(h0 - h, 2 * math.pi)) < 0.11
    pop = Polygon(sc.popups[0].polygon)
    assert LineString(again[0].data["path"]).distance(pop) >= 3.0 - 1e-6


def test_a_fixed_wing_without_a_flyable_route_falls_back_to_a_polyline() -> None:
    """Starting 3.5 m from a wall (margin 3 m) and heading straight at it, no turn of 19 m
    and no run-out keeps the margin (nothing can: it will touch the wall): the flyable
    planner says so, the UAV gets a polyline like before, and the event says why."""
    sc = scenario(
        uavs=(UAVSpec("u1", (0.0, 0.0), 0.0, 10.0, max_turn_rate_rad_s=W),),
        obstacles=(box("wall", 3.5, -100.0, 10.0, 100.0),),
        tasks=(Task("t1", (-60.0, 0.0)),),
    )
    tr = api.simulate(sc)
    first = plans(tr)[0].data
    assert first["flyable"] == "cannot_round"
    assert first["status"] == "exact" and "planner" not in first
    # no holding circle fits there either: it flies the polyline and tries again one turn
    # radius further on (R / v = 1.9 s), where a flyable plan exists
    again = plans(tr)[1]
    assert again.t_s == pytest.approx(10.0 / W / 10.0, abs=0.1)
    assert again.data["reason"] == "retry" and again.data["planner"] == "flyable"
    assert tr.summary["mission_completed"]


# -- the sweep: dense maps, many fixed-wings ---------------------------------------------

DENSE = {"uavs": 3, "tasks": 5, "obstacles": 10, "popups": 0}
DENSE_KW = {"speed_mps": 15.0, "max_turn_rate_dps": 15.0, "obstacle_size_m": 40.0}
# R = 15 / 0.2618 = 57 m among 24-56 m buildings 3 m apart beyond their 2 m margins


def dense(seed: int, flyable: bool) -> Scenario:
    s = generate_scenario(**DENSE, seed=seed, **DENSE_KW, sim=SimConfig(t_max_s=400.0))
    return replace(s, planning=replace(s.planning, flyable=flyable))


def flown_ok(s: Scenario) -> tuple[bool, str]:
    """The issue's "done when" on one mission: no intrusion into a known obstacle, flown
    clearance >= margin_m - the tracking allowance, every task done."""
    m = api.simulate(s).summary
    allowance = tracking_allowance_m(s.uavs[0], s.sim.dt_s)
    ok = (
        m["obstacle_intrusions"] == 0
        and m["min_obstacle_clearance_m"] >= s.margin_m - allowance
        and m["mission_completed"]
    )
    why = (
        f"intrusions {m['obstacle_intrusions']}, clearance {m['min_obstacle_clearance_m']:.4f} "
        f"(>= {s.margin_m - allowance:.4f}), tasks {m['tasks_completed']}/{m['tasks_total']}"
    )
    return ok, why


@pytest.mark.parametrize("seed", range(6))
def test_dense_fixed_wing_missions_keep_the_margin_and_finish(seed: int) -> None:
    ok, why = flown_ok(dense(seed, flyable=True))
    assert ok, why


def test_polyline_plans_fail_the_same_check_on_a_dense_map() -> None:
    """The same check on polylines (flyable off): the aircraft overshoots corners and the
    flown clearance drops below the margin less the allowance (the issue's report)."""
    ok, why = flown_ok(dense(2, flyable=False))
    assert not ok, why


@pytest.mark.parametrize(
    ("seed", "aircraft"), [(0, "c172x"), (1, "c172p"), (2, "J3Cub"), (3, "c172x")]
)
def test_kilometre_scale_aircraft_maps_flown_kinematically_keep_the_margin(
    seed: int, aircraft: str
) -> None:
    """The benchmark sweep's maps (scaled to each aircraft's turn radius, 4 aircraft),
    flown by the kinematic model on flyable plans: the same check (JSBSim flies them in
    tests/test_jsbsim_missions.py)."""
    from uavfleet.scenario.generate_aircraft import generate_aircraft_scenario
    from uavfleet.vehicles.aircraft import AIRCRAFT
    from uavfleet.world import Dynamics

    t = AIRCRAFT[aircraft]
    sc = generate_aircraft_scenario(
        seed,
        uavs=4,
        tasks=5,
        aircraft=aircraft,
        speed_mps=0.5 * (t.min_speed_mps + t.max_speed_mps),
    )
    kin = replace(
        sc, uavs=tuple(replace(u, dynamics=Dynamics.KINEMATIC, aircraft=None) for u in sc.uavs)
    )
    ok, why = flown_ok(kin)
    assert ok, why
