"""``uavfleet export DIR --plan / --upload``: QGroundControl plans from a run, uploads to
real MAVLink peers (our simulated vehicle), MAVSDK's plan importer as a third party."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("pymap3d")
pytest.importorskip("pymavlink")

import itertools

from uavfleet import api
from uavfleet.cli.app import run as cli
from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import free_udp_port
from uavfleet.link.export import missions_from_trace, plan_items
from uavfleet.link.mission_protocol import FENCE, MISSION, RALLY
from uavfleet.link.qgc_plan import QGCPlan, parse_plan
from uavfleet.link.sim_vehicle import SimVehicle, SimVehicleConfig
from uavfleet.sim import events as ev
from uavfleet.sim.trace import read_run

ROOT = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "nofly"
    trace = api.simulate(api.load_scenario(ROOT / "scenarios" / "paper_flight_nofly.yaml"))
    api.write_outputs(trace, out, picture=False)
    return out


def _plans(d: Path) -> dict[str, QGCPlan]:
    return {p.stem: parse_plan(p.read_text(), p.name) for p in sorted(d.glob("*.plan"))}


def test_plans_hold_each_uavs_tasks_paths_fence_and_rally(run_dir: Path, tmp_path: Path) -> None:
    assert cli(["export", str(run_dir), "--plan", "--out", str(tmp_path)]) == 0
    plans = _plans(tmp_path)
    tr = read_run(run_dir)
    assert set(plans) == set(tr.uav_ids)
    sc = tr.scenario
    assert sc is not None and sc.origin is not None
    origin = GeoOrigin(sc.origin.lat_deg, sc.origin.lon_deg, sc.origin.alt_m)
    by_uav = {u: [] for u in tr.uav_ids}  # type: dict[str, list[str]]
    for e in tr.events_of(ev.TASK_COMPLETED):
        by_uav[e.data["uav"]].append(e.data["task"])
    tasks = {t.id: t.position for t in sc.tasks}
    for uid, plan in plans.items():
        local = [origin.point_to_local(w.lat_deg, w.lon_deg) for w in plan.waypoints]
        # the task points it completed appear among its waypoints, in the order flown
        hits = [
            next(k for k, p in enumerate(local) if math.dist(p, tasks[t]) < 0.01)
            for t in by_uav[uid]
        ]
        assert hits == sorted(hits) and len(hits) == len(by_uav[uid])
        assert all(
            w.alt_m == 100.0 and w.acceptance_m == sc.sim.task_radius_m for w in plan.waypoints
        )
        # geofence: the no-fly zone, vertex by vertex
        (ring,) = plan.no_fly
        zone = [origin.point_to_local(a, b) for a, b in ring]
        assert (
            max(math.dist(p, q) for p, q in zip(zone, sc.obstacles[0].polygon, strict=True)) < 0.01
        )
        # home and rally: the UAV's start
        j = tr.uav_ids.index(uid)
        home = origin.point_to_local(plan.home[0], plan.home[1])
        assert math.dist(home, tuple(tr.states[0, j, :2])) < 0.01
        assert len(plan.rally) == 1 and plan.rally[0][:2] == plan.home[:2]
    # consecutive waypoints of a plan never cross the no-fly zone (they are planned paths)
    from shapely.geometry import LineString

    zone_poly = sc.obstacles[0].shape()
    for plan in plans.values():
        pts = [origin.point_to_local(w.lat_deg, w.lon_deg) for w in plan.waypoints]
        for a, b in itertools.pairwise(pts):
            assert not LineString([a, b]).crosses(zone_poly)


def test_missions_follow_the_trace_events(run_dir: Path) -> None:
    tr = read_run(run_dir)
    ms = missions_from_trace(tr)
    done = {e.data["task"]: e.data["uav"] for e in tr.events_of(ev.TASK_COMPLETED)}
    assert sorted(t for m in ms.values() for t in m.tasks) == sorted(done)
    for m in ms.values():
        assert all(done[t] == m.uav for t in m.tasks)
        assert list(m.task_index) == sorted(m.task_index)


def test_origin_from_option_or_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sc = api.load_scenario(ROOT / "scenarios" / "paper_simulation.yaml")
    assert sc.origin is None
    import dataclasses

    short = dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, t_max_s=30.0))
    out = tmp_path / "run"
    api.write_outputs(api.simulate(short), out, picture=False)
    assert cli(["export", str(out), "--plan"]) == 2
    err = capsys.readouterr().err
    assert "no origin" in err and "--origin" in err and "Traceback" not in err
    assert cli(["export", str(out), "--plan", "--origin", "36.37,127.36"]) == 0
    plans = _plans(out)
    assert len(plans) == 3 and all(abs(p.home[0] - 36.37) < 0.05 for p in plans.values())
    assert cli(["export", str(out)]) == 2  # nothing asked for
    assert cli(["export", str(tmp_path / "nope"), "--plan"]) == 2


@pytest.fixture
def vehicle() -> Iterator[tuple[SimVehicle, int]]:
    port = free_udp_port()
    v = SimVehicle(SimVehicleConfig(id="uav2"), f"udpout:127.0.0.1:{port}").start()
    try:
        yield v, port
    finally:
        v.close()


def test_upload_is_accepted_item_for_item(
    run_dir: Path, vehicle: tuple[SimVehicle, int], capsys: pytest.CaptureFixture[str]
) -> None:
    v, port = vehicle
    argv = ["export", str(run_dir), "--upload", f"uav2=udpin:127.0.0.1:{port}"]
    assert cli(argv) == 0
    out = capsys.readouterr().out
    assert "uav2: accepted: mission" in out
    from uavfleet.link.export import origin_for, plans_from_trace

    tr = read_run(run_dir)
    plan = plans_from_trace(tr, origin_for(tr, None))["uav2"]
    mission, fence, _rally = plan_items(plan)
    got = v.missions.missions
    assert [(i.x, i.y, i.z, i.command) for i in got[MISSION]] == [
        (i.x, i.y, i.z, i.command) for i in mission
    ]
    assert len(got[FENCE]) == len(fence) == 5 and {i.command for i in got[FENCE]} == {5002}
    assert len(got[RALLY]) == 1 and got[RALLY][0].command == 5100


def test_upload_to_a_listening_vehicle_with_udpout(run_dir: Path) -> None:
    port = free_udp_port()
    v = SimVehicle(SimVehicleConfig(id="uav1"), f"udpin:127.0.0.1:{port}").start()
    try:
        assert cli(["export", str(run_dir), "--upload", f"uav1=udpout:127.0.0.1:{port}"]) == 0
        assert len(v.missions.missions[MISSION]) >= 1
    finally:
        v.close()


def test_upload_to_nobody_fails_per_vehicle_exit_2(
    run_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uavfleet.link.export import origin_for, plans_from_trace, upload_plans

    tr = read_run(run_dir)
    origin = origin_for(tr, None)
    res = upload_plans(
        plans_from_trace(tr, origin),
        {"uav1": f"udpin:127.0.0.1:{free_udp_port()}"},
        origin,
        connect_timeout_s=0.3,
    )
    assert len(res) == 1 and not res[0].ok and "no heartbeat" in res[0].error
    argv = ["export", str(run_dir), "--upload", "uav9=udpin:127.0.0.1:9"]
    assert cli(argv) == 2
    assert "no plan for uav9" in capsys.readouterr().err


def test_mavsdk_imports_every_exported_plan(
    run_dir: Path, tmp_path: Path, mavsdk_mission_raw: Any
) -> None:
    assert cli(["export", str(run_dir), "--plan", "--out", str(tmp_path)]) == 0
    for path in sorted(tmp_path.glob("*.plan")):
        plan = parse_plan(path.read_text())
        data = mavsdk_mission_raw.import_qgroundcontrol_mission_from_string(path.read_text())
        _home, takeoff, *wps, end = data.mission_items  # ArduPilot numbering: home first
        assert takeoff.command == 22 and end.command == 20  # takeoff ... return to launch
        assert len(wps) == len(plan.waypoints)
        for it, wp in zip(wps, plan.waypoints, strict=True):
            assert abs(it.x - wp.lat_deg * 1e7) <= 1 and abs(it.y - wp.lon_deg * 1e7) <= 1
        assert len(data.geofence_items) == 5 and len(data.rally_items) == 1
        assert json.loads(path.read_text())["geoFence"]["polygons"][0]["inclusion"] is False
