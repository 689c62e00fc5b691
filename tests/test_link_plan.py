"""QGroundControl .plan files: our writer, our reader, and MAVSDK's plan importer."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import pytest

from uavfleet.errors import ScenarioError
from uavfleet.io.geo import GeoOrigin
from uavfleet.link.qgc_plan import QGCPlan, parse_plan, plan_from_local
from uavfleet.world import Obstacle

pytest.importorskip("pymap3d")

ORIGIN = GeoOrigin(47.3968, 8.5430, 400.0)
PATH = [(0.0, 0.0), (150.0, 40.0), (300.0, 300.0), (-120.0, 250.0), (-200.0, -80.0)]
ZONES = [
    Obstacle("nfz-west", ((-400.0, 0.0), (-300.0, 0.0), (-300.0, 200.0), (-400.0, 200.0))),
    Obstacle("tower", ((50.0, 100.0), (80.0, 100.0), (65.0, 130.0))),
]


def make_plan() -> QGCPlan:
    plan = plan_from_local(ORIGIN, PATH, alt_m=120.0, obstacles=ZONES, acceptance_m=5.0)
    return QGCPlan(plan.waypoints, plan.home, plan.no_fly, ((47.3970, 8.5431, 50.0),), 15.0)


def test_plan_structure() -> None:
    doc = json.loads(make_plan().to_json())
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and doc["groundStation"] == "uavfleet"
    items = doc["mission"]["items"]
    # a takeoff to the first waypoint's height, the waypoints, then return to launch
    assert len(items) == len(PATH) + 2
    assert {it["type"] for it in items} == {"SimpleItem"}
    assert items[0]["command"] == 22 and items[0]["params"][6] == 120.0
    assert {it["command"] for it in items[1:-1]} == {16} and {it["frame"] for it in items} == {3}
    assert items[-1]["command"] == 20
    assert [it["doJumpId"] for it in items] == list(range(1, len(PATH) + 3))
    assert doc["mission"]["plannedHomePosition"] == [47.3968, 8.543, 400.0]
    polys = doc["geoFence"]["polygons"]
    assert [p["inclusion"] for p in polys] == [False, False]
    assert len(polys[0]["polygon"]) == 4 and len(polys[1]["polygon"]) == 3
    assert doc["rallyPoints"]["points"] == [[47.397, 8.5431, 50.0]]


def test_waypoints_land_where_the_local_path_is() -> None:
    plan = make_plan()
    for wp, (x, y) in zip(plan.waypoints, PATH, strict=True):
        e, n = ORIGIN.point_to_local(wp.lat_deg, wp.lon_deg)
        assert math.dist((e, n), (x, y)) < 0.01  # 1e-8 deg rounding is about 1 mm
        assert wp.alt_m == 120.0 and wp.acceptance_m == 5.0
    ring = plan.no_fly[0]
    e, n = ORIGIN.point_to_local(ring[2][0], ring[2][1])
    assert math.dist((e, n), (-300.0, 200.0)) < 0.01


def test_write_read_round_trip() -> None:
    plan = make_plan()
    assert parse_plan(plan.to_json()) == plan
    for takeoff in (True, False):
        for end in ("rtl", "loiter", "none"):
            p = dataclasses.replace(plan, takeoff=takeoff, end=end)
            assert parse_plan(p.to_json()) == p


def test_loiter_end_circles_the_last_waypoint() -> None:
    plan = dataclasses.replace(make_plan(), end="loiter")
    last = plan.to_dict()["mission"]["items"][-1]
    assert last["command"] == 17
    assert last["params"][4:] == [plan.waypoints[-1].lat_deg, plan.waypoints[-1].lon_deg, 120.0]
    with pytest.raises(ValueError, match="end"):
        dataclasses.replace(plan, end="land").to_dict()


def test_takeoff_and_rtl_are_only_accepted_at_the_ends() -> None:
    doc = make_plan().to_dict()
    items = doc["mission"]["items"]
    items[0], items[2] = items[2], items[0]  # a takeoff in the middle
    with pytest.raises(ScenarioError, match=r"mission.items\[2\].command"):
        parse_plan(json.dumps(doc))


def test_bad_plans_name_the_field() -> None:
    doc = make_plan().to_dict()
    del doc["geoFence"]
    doc["mission"]["items"][3]["params"][4] = 123.0
    doc["mission"]["items"][4]["command"] = 178
    with pytest.raises(ScenarioError) as info:
        parse_plan(json.dumps(doc), "x.plan")
    text = str(info.value)
    assert "geoFence: missing" in text
    assert "mission.items[3].params[4]: latitude 123.0" in text
    assert "mission.items[4].command" in text
    with pytest.raises(ScenarioError, match="fileType"):
        parse_plan('{"fileType": "Mission"}')


def test_mavsdk_imports_our_plan(mavsdk_mission_raw: Any) -> None:
    plan = make_plan()
    data = mavsdk_mission_raw.import_qgroundcontrol_mission_from_string(plan.to_json())
    items = data.mission_items
    # firmwareType ArduPilot: MAVSDK puts the planned home first, as ArduPilot numbers it 0
    home, takeoff, *wps, rtl = items
    assert abs(home.x - plan.home[0] * 1e7) <= 1 and abs(home.y - plan.home[1] * 1e7) <= 1
    assert takeoff.command == 22 and rtl.command == 20
    assert len(wps) == len(PATH) and {it.command for it in wps} == {16}
    for it, wp in zip(wps, plan.waypoints, strict=True):
        # MAVSDK converts degrees to 1e-7 deg integers itself: equal within one unit (~1 cm)
        assert abs(it.x - wp.lat_deg * 1e7) <= 1 and abs(it.y - wp.lon_deg * 1e7) <= 1
        assert it.z == pytest.approx(120.0) and it.frame in (3, 6)
    # each no-fly polygon becomes its vertices as exclusion-fence items (MAV_CMD 5002)
    fence = data.geofence_items
    assert len(fence) == 4 + 3
    assert {it.command for it in fence} == {5002}
    assert len(data.rally_items) == 1


def test_mavsdk_refuses_a_plan_without_geofence(mavsdk_mission_raw: Any) -> None:
    from mavsdk.plugins.mission_raw import MissionRawError

    doc = make_plan().to_dict()
    del doc["geoFence"]
    with pytest.raises(MissionRawError):
        mavsdk_mission_raw.import_qgroundcontrol_mission_from_string(json.dumps(doc))
