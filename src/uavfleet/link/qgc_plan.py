"""QGroundControl ``.plan`` files: write a mission with its no-fly zones, and read one back.

The format (``fileType: "Plan"``, ``version: 1``) holds a ``mission`` of ``SimpleItem``
items: a ``MAV_CMD_NAV_TAKEOFF`` (fixed-wing: climb at 15 deg pitch to the first
waypoint's altitude), the waypoints (``MAV_CMD_NAV_WAYPOINT``, params ``[hold_s,
acceptance_m, pass_m, yaw_deg, lat_deg, lon_deg, alt_m]``, frame
``MAV_FRAME_GLOBAL_RELATIVE_ALT``: altitude above home), then the end: return to launch
(``MAV_CMD_NAV_RETURN_TO_LAUNCH``) or circling the last waypoint
(``MAV_CMD_NAV_LOITER_UNLIM``), so that an autopilot never flies off past the last
waypoint; its ``plannedHomePosition`` ``[lat_deg, lon_deg, alt_m AMSL]``, a ``geoFence`` whose
polygons are ``[lat_deg, lon_deg]`` vertex lists (``inclusion: false`` for a no-fly zone)
and ``rallyPoints``. QGroundControl and MAVSDK's importer expect all three blocks.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from uavfleet.errors import Problem, ScenarioError
from uavfleet.io.geo import GeoOrigin
from uavfleet.world import Obstacle, Point

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
ENDS = {"rtl": MAV_CMD_NAV_RETURN_TO_LAUNCH, "loiter": MAV_CMD_NAV_LOITER_UNLIM}
"""How a mission ends: return to launch, or circle the last waypoint."""
TAKEOFF_PITCH_DEG = 15.0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_FIXED_WING = 1

LatLon = tuple[float, float]


@dataclass(frozen=True)
class PlanWaypoint:
    """A waypoint: latitude, longitude (deg), altitude above home (m), acceptance radius (m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    acceptance_m: float = 0.0
    hold_s: float = 0.0


@dataclass(frozen=True)
class QGCPlan:
    """The parts of a ``.plan`` uavfleet writes and reads.

    ``home``: (lat_deg, lon_deg, alt_m AMSL); ``no_fly``: exclusion polygons as
    (lat_deg, lon_deg) rings, closing vertex not repeated; ``rally``: (lat, lon, alt_m)."""

    waypoints: tuple[PlanWaypoint, ...]
    home: tuple[float, float, float]
    no_fly: tuple[tuple[LatLon, ...], ...] = ()
    rally: tuple[tuple[float, float, float], ...] = ()
    cruise_speed_mps: float = 15.0
    takeoff: bool = True
    end: str = "rtl"  # "rtl", "loiter" or "none"

    def to_dict(self) -> dict[str, Any]:
        if self.end not in (*ENDS, "none"):
            raise ValueError(f"end: expected 'rtl', 'loiter' or 'none', got {self.end!r}")

        def item(command: int, params: list[Any], alt: float) -> dict[str, Any]:
            return {
                "type": "SimpleItem",
                "autoContinue": True,
                "command": command,
                "doJumpId": 0,
                "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
                "params": params,
                "Altitude": alt,
                "AltitudeMode": 1,
                "AMSLAltAboveTerrain": None,
            }

        items = []
        wps = self.waypoints
        if self.takeoff and wps:
            alt = wps[0].alt_m
            items.append(item(MAV_CMD_NAV_TAKEOFF, [TAKEOFF_PITCH_DEG, 0, 0, None, 0, 0, alt], alt))
        for w in wps:
            items.append(
                item(
                    MAV_CMD_NAV_WAYPOINT,
                    [w.hold_s, w.acceptance_m, 0, None, w.lat_deg, w.lon_deg, w.alt_m],
                    w.alt_m,
                )
            )
        if self.end == "rtl" and wps:
            items.append(item(MAV_CMD_NAV_RETURN_TO_LAUNCH, [0, 0, 0, 0, 0, 0, 0], 0))
        elif self.end == "loiter" and wps:
            last = wps[-1]
            items.append(
                item(
                    MAV_CMD_NAV_LOITER_UNLIM,
                    [0, 0, 0, None, last.lat_deg, last.lon_deg, last.alt_m],
                    last.alt_m,
                )
            )
        for i, it in enumerate(items):
            it["doJumpId"] = i + 1
        return {
            "fileType": "Plan",
            "version": 1,
            "groundStation": "uavfleet",
            "mission": {
                "version": 2,
                "firmwareType": MAV_AUTOPILOT_ARDUPILOTMEGA,
                "vehicleType": MAV_TYPE_FIXED_WING,
                "cruiseSpeed": self.cruise_speed_mps,
                "hoverSpeed": 5,
                "globalPlanAltitudeMode": 1,
                "items": items,
                "plannedHomePosition": list(self.home),
            },
            "geoFence": {
                "version": 2,
                "circles": [],
                "polygons": [
                    {"inclusion": False, "version": 1, "polygon": [list(p) for p in ring]}
                    for ring in self.no_fly
                ],
            },
            "rallyPoints": {"version": 2, "points": [list(p) for p in self.rally]},
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2) + "\n"


def plan_from_local(
    origin: GeoOrigin,
    path_m: Sequence[Point],
    alt_m: float,
    obstacles: Sequence[Obstacle] = (),
    home_m: Point | None = None,
    acceptance_m: float = 0.0,
    cruise_speed_mps: float = 15.0,
) -> QGCPlan:
    """A plan through ``path_m`` (east, north m about ``origin``) at ``alt_m`` above home,
    with each obstacle's outline as a no-fly polygon. Home defaults to the first point."""
    home_xy = home_m if home_m is not None else (path_m[0] if path_m else (0.0, 0.0))
    hlat, hlon = origin.point_to_geodetic(*home_xy)
    wps = []
    for x, y in path_m:
        lat, lon = origin.point_to_geodetic(x, y)
        wps.append(PlanWaypoint(round(lat, 8), round(lon, 8), alt_m, acceptance_m))
    zones = []
    for ob in obstacles:
        lats, lons, _ = origin.to_geodetic([p[0] for p in ob.polygon], [p[1] for p in ob.polygon])
        zones.append(
            tuple((round(float(a), 8), round(float(b), 8)) for a, b in zip(lats, lons, strict=True))
        )
    return QGCPlan(
        tuple(wps),
        (round(hlat, 8), round(hlon, 8), origin.alt_m),
        tuple(zones),
        (),
        cruise_speed_mps,
    )


def _num(v: Any, path: str, problems: list[Problem]) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        problems.append(Problem(path, f"expected a finite number, got {v!r}"))
        return math.nan
    return float(v)


def parse_plan(text: str, source: str | None = None) -> QGCPlan:
    """Read a ``.plan`` (every problem reported at once with its field path).

    ``NAV_WAYPOINT`` items are the waypoints, after an optional leading ``NAV_TAKEOFF`` and
    before an optional final ``NAV_RETURN_TO_LAUNCH`` or ``NAV_LOITER_UNLIM``; other items
    (complex survey items, camera commands) are reported, since uavfleet cannot represent
    them."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(
            [Problem("", f"not valid JSON: {exc.msg} at line {exc.lineno}")], source
        ) from None
    problems: list[Problem] = []
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise ScenarioError(
            [Problem("fileType", 'not a QGroundControl plan (expected "Plan")')], source
        )
    if doc.get("version") != 1:
        problems.append(
            Problem("version", f"unsupported plan version {doc.get('version')!r}, expected 1")
        )
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise ScenarioError([*problems, Problem("mission", "missing")], source)
    wps: list[PlanWaypoint] = []
    raw_items = list(mission.get("items") or [])
    takeoff = False
    end = "none"
    for i, it in enumerate(raw_items):
        path = f"mission.items[{i}]"
        if not isinstance(it, dict) or it.get("type") != "SimpleItem":
            problems.append(Problem(path, "only SimpleItem items are supported"))
            continue
        cmd = it.get("command")
        if cmd == MAV_CMD_NAV_TAKEOFF and i == 0:
            takeoff = True
            continue
        ends = {v: k for k, v in ENDS.items()}
        if cmd in ends and i == len(raw_items) - 1:
            end = ends[cmd]
            continue
        if cmd != MAV_CMD_NAV_WAYPOINT:
            problems.append(
                Problem(
                    f"{path}.command",
                    "only NAV_WAYPOINT (16) is supported here (NAV_TAKEOFF first, "
                    f"NAV_RETURN_TO_LAUNCH or NAV_LOITER_UNLIM last), got {cmd!r}",
                )
            )
            continue
        params = it.get("params")
        if not isinstance(params, list) or len(params) != 7:
            problems.append(Problem(f"{path}.params", "expected 7 params"))
            continue
        hold, acc = (_num(params[k] or 0, f"{path}.params[{k}]", problems) for k in (0, 1))
        lat, lon, alt = (_num(params[k], f"{path}.params[{k}]", problems) for k in (4, 5, 6))
        if math.isfinite(lat) and not -90 <= lat <= 90:
            problems.append(Problem(f"{path}.params[4]", f"latitude {lat} is outside [-90, 90]"))
        wps.append(PlanWaypoint(lat, lon, alt, acc, hold))
    home_raw = mission.get("plannedHomePosition")
    if not isinstance(home_raw, list) or len(home_raw) != 3:
        problems.append(Problem("mission.plannedHomePosition", "expected [lat, lon, alt]"))
        home = (math.nan, math.nan, math.nan)
    else:
        h = [_num(v, f"mission.plannedHomePosition[{k}]", problems) for k, v in enumerate(home_raw)]
        home = (h[0], h[1], h[2])
    zones: list[tuple[LatLon, ...]] = []
    fence = doc.get("geoFence")
    if not isinstance(fence, dict):
        problems.append(Problem("geoFence", "missing"))
    else:
        for j, poly in enumerate(fence.get("polygons") or []):
            path = f"geoFence.polygons[{j}]"
            if not isinstance(poly, dict) or not isinstance(poly.get("polygon"), list):
                problems.append(Problem(path, "expected {inclusion, polygon: [[lat, lon], ...]}"))
                continue
            if poly.get("inclusion", False):
                continue  # inclusion fences are not no-fly zones
            ring = []
            for k, v in enumerate(poly["polygon"]):
                if not isinstance(v, list) or len(v) != 2:
                    problems.append(Problem(f"{path}.polygon[{k}]", "expected [lat, lon]"))
                    continue
                ring.append(
                    (
                        _num(v[0], f"{path}.polygon[{k}][0]", problems),
                        _num(v[1], f"{path}.polygon[{k}][1]", problems),
                    )
                )
            if len(ring) < 3:
                problems.append(
                    Problem(path, f"a polygon needs at least 3 points, got {len(ring)}")
                )
            zones.append(tuple(ring))
    rally: list[tuple[float, float, float]] = []
    rp = doc.get("rallyPoints")
    if not isinstance(rp, dict):
        problems.append(Problem("rallyPoints", "missing"))
    else:
        for k, p in enumerate(rp.get("points") or []):
            if not isinstance(p, list) or len(p) != 3:
                problems.append(Problem(f"rallyPoints.points[{k}]", "expected [lat, lon, alt]"))
                continue
            a, b, c = (_num(v, f"rallyPoints.points[{k}][{m}]", problems) for m, v in enumerate(p))
            rally.append((a, b, c))
    if problems:
        raise ScenarioError(problems, source)
    speed = mission.get("cruiseSpeed", 15.0)
    return QGCPlan(tuple(wps), home, tuple(zones), tuple(rally), float(speed), takeoff, end)
