"""The integrated mission simulator (paper §6, Fig. 4) on small hand-made missions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from uavfleet import api
from uavfleet.sim import events as ev
from uavfleet.world import (
    AssignmentConfig,
    Obstacle,
    PlanningConfig,
    PopUp,
    Scenario,
    SimConfig,
    Task,
    TaskAddedEvent,
    UAVLostEvent,
    UAVSpec,
    VehicleKind,
)


def uav(uid: str, x: float, y: float, heading_deg: float = 0.0, **kw: object) -> UAVSpec:
    return UAVSpec(
        id=uid,
        position=(x, y),
        heading_rad=math.radians(heading_deg),
        speed_mps=float(kw.pop("speed", 2.0)),  # type: ignore[arg-type]
        max_turn_rate_rad_s=math.radians(float(kw.pop("turn_dps", 60.0))),  # type: ignore[arg-type]
        **kw,  # type: ignore[arg-type]
    )


def box(oid: str, x0: float, y0: float, x1: float, y1: float) -> Obstacle:
    return Obstacle(oid, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def scenario(**kw: object) -> Scenario:
    base: dict[str, object] = {
        "name": "t",
        "margin_m": 1.0,
        "uavs": (uav("u1", 0, 0),),
        "tasks": (Task("t1", (30, 0)),),
        "sim": SimConfig(dt_s=0.1, t_max_s=200, task_radius_m=1.0, separation_m=2.0),
    }
    base.update(kw)
    return Scenario(**base)  # type: ignore[arg-type]


def types(trace, *names):  # type: ignore[no-untyped-def]
    return [e for e in trace.events if e.type in names]


def test_single_uav_flies_straight_to_its_task():
    tr = api.simulate(scenario())
    s = tr.summary
    assert s["mission_completed"] and s["tasks_completed"] == 1
    # 29 m to the edge of the 1 m task circle at 2 m/s, within one tick
    assert s["makespan_s"] == pytest.approx(14.5, abs=0.15)
    assert s["distance_m"]["u1"] == pytest.approx(29.0, abs=0.3)
    assert [e.type for e in tr.events][:3] == [
        ev.MISSION_STARTED,
        ev.ASSIGNMENT_HELD,
        ev.TASK_ASSIGNED,
    ]
    assert types(tr, ev.MISSION_COMPLETED)[0].data["makespan_s"] == s["makespan_s"]


def test_same_seed_same_trace_and_files(tmp_path):
    sc = scenario(
        uavs=(uav("u1", 0, 0), uav("u2", 0, 20, heading_deg=-90)),
        tasks=(Task("a", (40, 5)), Task("b", (40, 25)), Task("c", (20, 40))),
        obstacles=(box("o", 15, 5, 25, 15),),
        # the sequence planner draws random perturbations from the run's seed: not inert
        assignment=AssignmentConfig(algorithm="sequence"),
    )
    assert api.simulator(sc, seed=3).assigner.seed == 3  # type: ignore[attr-defined]
    a, b = api.simulate(sc, seed=3), api.simulate(sc, seed=3)
    assert a.fingerprint() == b.fingerprint()
    assert a.seed == 3 and a.summary["seed"] == 3
    api.write_outputs(a, tmp_path / "a", picture=False)
    api.write_outputs(b, tmp_path / "b", picture=False)
    assert (tmp_path / "a/trajectory.csv").read_bytes() == (
        tmp_path / "b/trajectory.csv"
    ).read_bytes()
    back = api.read_run(tmp_path / "a")
    assert back.uav_ids == a.uav_ids
    np.testing.assert_allclose(back.states[:, :, :2], a.states[:, :, :2], atol=1e-3)


@pytest.mark.parametrize(("flyable", "status"), [(False, "exact"), (True, "found")])
def test_detours_around_a_known_obstacle_without_intrusion(flyable: bool, status: str):
    wall = box("wall", 10, -10, 14, 10)
    tr = api.simulate(scenario(obstacles=(wall,), planning=PlanningConfig(flyable=flyable)))
    s = tr.summary
    assert s["tasks_completed"] == 1 and s["obstacle_intrusions"] == 0
    assert s["min_obstacle_clearance_m"] > 0.0
    track = tr.track("u1")
    poly = wall.shape()
    assert not any(poly.contains(Point(p)) for p in track if np.isfinite(p).all())
    # flew around it: at least to the wall's end plus the margin
    assert np.nanmax(np.abs(track[:, 1])) > 10.0
    plans = types(tr, ev.PATH_PLANNED)
    assert plans and plans[0].data["status"] == status and len(plans[0].data["path"]) >= 3


def test_lost_uav_task_goes_to_another():
    sc = scenario(
        uavs=(uav("u1", 0, 0), uav("u2", -20, 0)),
        tasks=(Task("t1", (40, 0)),),
        events=(UAVLostEvent(5.0, "u1"),),
    )
    tr = api.simulate(sc)
    s = tr.summary
    assert s["uavs_lost"] == ["u1"]
    assert s["tasks_per_uav"]["u2"] == ["t1"]
    lost = types(tr, ev.UAV_LOST)[0]
    assert lost.t_s == pytest.approx(5.0) and lost.data["task"] == "t1"
    j = tr.uav_ids.index("u1")
    assert not tr.alive[tr.at(6.0), j]


def test_task_added_mid_mission_is_done():
    sc = scenario(events=(TaskAddedEvent(3.0, Task("late", (0, 30))),))
    tr = api.simulate(sc)
    assert tr.summary["tasks_completed"] == 2
    negs = types(tr, ev.ASSIGNMENT_HELD)
    assert any(n.data["trigger"] == "task_added" for n in negs)


def test_enclosed_task_is_reported_unreachable_and_mission_ends():
    ring = Polygon(
        [(20, -10), (40, -10), (40, 10), (20, 10)], [[(25, -5), (35, -5), (35, 5), (25, 5)]]
    )
    sc = scenario(
        obstacles=(
            Obstacle(
                "ring", tuple(ring.exterior.coords)[:-1], (tuple(ring.interiors[0].coords)[:-1],)
            ),
        ),
        tasks=(Task("inside", (30, 0)), Task("outside", (0, 30))),
    )
    tr = api.simulate(sc)
    s = tr.summary
    assert s["tasks_unreachable"] == ["inside"]
    # the mission ends (nothing left to try) but is not completed: one task was not done
    assert s["tasks_completed"] == 1 and not s["mission_completed"]
    (fin,) = types(tr, ev.MISSION_FINISHED)
    assert fin.data["outcome"] == "incomplete" and fin.data["tasks_unreachable"] == ["inside"]
    assert not types(tr, ev.MISSION_COMPLETED)
    assert s["t_end_s"] < sc.sim.t_max_s


def test_popup_ahead_is_detected_and_avoided():
    pop = PopUp("threat", ((14, -4), (18, -4), (18, 4), (14, 4)), appears_s=2.0)
    sc = scenario(popups=(pop,), tasks=(Task("t1", (40, 0)),))
    tr = api.simulate(sc)
    s = tr.summary
    assert s["tasks_completed"] == 1 and s["obstacle_intrusions"] == 0
    det = types(tr, ev.OBSTACLE_DETECTED)
    assert det and det[0].data["obstacle"] == "threat" and det[0].data["uav"] == "u1"
    replans = [e for e in types(tr, ev.PATH_PLANNED) if e.data["reason"] == "popup"]
    assert replans


def test_fixed_wing_loiters_when_unassigned():
    sc = scenario(uavs=(uav("u1", 0, 0), uav("u2", 0, 20)), tasks=(Task("t1", (30, 0)),))
    tr = api.simulate(sc)
    j = tr.uav_ids.index("u2")
    track = tr.states[:, j, :2]
    speed = tr.states[:, j, 3]
    assert np.all(speed[np.isfinite(speed)] == pytest.approx(2.0))  # never stops
    # stays near its start while it has no task
    assert np.nanmax(np.hypot(track[:, 0], track[:, 1] - 20)) < 10.0


def test_multirotor_hovers_when_unassigned():
    sc = scenario(
        uavs=(
            uav("u1", 0, 0),
            uav("u2", 0, 20, kind=VehicleKind.MULTIROTOR, turn_dps=180),
        ),
        tasks=(Task("t1", (30, 0)),),
    )
    tr = api.simulate(sc)
    j = tr.uav_ids.index("u2")
    assert np.nanmax(np.abs(tr.states[:, j, :2] - np.array([0, 20]))) < 1.0


@pytest.mark.parametrize("share", [True, False])
def test_detections_shared_or_private(share):
    pop = PopUp("threat", ((14, -4), (18, -4), (18, 4), (14, 4)), appears_s=2.0)
    sim = SimConfig(
        dt_s=0.1, t_max_s=200, task_radius_m=1.0, separation_m=2.0, share_detections=share
    )
    sc = scenario(
        uavs=(uav("u1", 0, 0), uav("u2", 16, -60, heading_deg=90)),
        tasks=(Task("t1", (40, 0)), Task("t2", (16, 40))),
        popups=(pop,),
        sim=sim,
    )
    tr = api.simulate(sc)
    assert tr.summary["tasks_completed"] == 2 and tr.summary["obstacle_intrusions"] == 0
    replans = [e for e in types(tr, ev.PATH_PLANNED) if e.data["reason"] == "popup"]
    u2 = [e.t_s for e in replans if e.data["uav"] == "u2"]
    detections = [(e.data["uav"], e.t_s) for e in types(tr, ev.OBSTACLE_DETECTED)]
    assert detections[0] == ("u1", pytest.approx(2.0, abs=0.11))
    if share:  # u2 learns it from u1 and replans at once
        assert u2 == [pytest.approx(2.0, abs=0.11)] and len(detections) == 1
    else:  # u2 replans only once its own sensor (20 m) sees it: 36 m flown at 2 m/s
        assert len(u2) == 1 and u2[0] == pytest.approx(18.0, abs=0.3)
        assert detections[1][0] == "u2"


def test_popup_learned_while_the_last_vertex_is_already_reached():
    # turn radius 5.7 m: the follower accepts the final vertex 2.9 m out, the task needs
    # 1 m; a pop-up sensed in between meets a remaining path of a single point
    sc = scenario(
        uavs=(uav("u1", 0, 0, turn_dps=20),),
        popups=(PopUp("late", ((30, 15), (32, 15), (32, 17), (30, 17)), appears_s=14.0),),
    )
    tr = api.simulate(sc)
    assert tr.summary["tasks_completed"] == 1 and tr.summary["obstacle_intrusions"] == 0
    (det,) = types(tr, ev.OBSTACLE_DETECTED)
    assert det.t_s == pytest.approx(14.0, abs=0.11)
    done = types(tr, ev.TASK_COMPLETED)[0]
    assert done.t_s > det.t_s  # the pop-up was learned before the task was reached
