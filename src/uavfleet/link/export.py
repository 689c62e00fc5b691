"""Mission export from a run directory: one QGroundControl ``.plan`` per UAV, and uploading
each UAV's mission, no-fly fence and rally point over MAVLink.

What a UAV's plan holds (read from the trace, never recomputed): the tasks it completed, in
order, plus the task it was flying to when the run ended if nobody finished it; for each,
the vertices of the last ``PathPlanned`` path toward it (the point it planned from left
out: the vehicle is already there). Home and the rally point are the UAV's start. The
``geoFence`` holds every static obstacle and pop-up as an exclusion polygon (moving
threats cannot be fenced). Positions are converted from the local east-north frame about
``origin`` with pymap3d.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

from uavfleet.errors import InputError
from uavfleet.io.geo import GeoOrigin
from uavfleet.link.mission_protocol import (
    FENCE,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MISSION,
    RALLY,
    MissionItem,
    waypoint_items,
)
from uavfleet.link.qgc_plan import (
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    TAKEOFF_PITCH_DEG,
    QGCPlan,
    plan_from_local,
)
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace
from uavfleet.world import Obstacle, Point

MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
MAV_CMD_NAV_RALLY_POINT = 5100


@dataclass(frozen=True)
class UAVMission:
    """One UAV's flown plan in the local frame: ``tasks`` in order, ``path_m`` the
    waypoints (east, north m), ``task_index[i]`` the waypoint index of ``tasks[i]``."""

    uav: str
    home_m: Point
    tasks: tuple[str, ...]
    path_m: tuple[Point, ...]
    task_index: tuple[int, ...]


def missions_from_trace(trace: Trace) -> dict[str, UAVMission]:
    """Every UAV's task sequence and path waypoints, from the trace's events."""
    out: dict[str, UAVMission] = {}
    completed: dict[str, str] = {}
    done_order: dict[str, list[str]] = {u: [] for u in trace.uav_ids}
    held: dict[str, str | None] = {u: None for u in trace.uav_ids}
    paths: dict[tuple[str, str], list[list[float]]] = {}
    frozen: dict[tuple[str, str], list[list[float]]] = {}
    for e in trace.events:
        d = e.data
        if e.type == ev.PATH_PLANNED and d.get("path"):
            paths[(d["uav"], d["task"])] = d["path"]
        elif e.type == ev.TASK_ASSIGNED:
            held[d["uav"]] = d["task"]
        elif e.type == ev.TASK_COMPLETED:
            completed[d["task"]] = d["uav"]
            done_order.setdefault(d["uav"], []).append(d["task"])
            key = (d["uav"], d["task"])
            if key in paths:
                frozen[key] = paths[key]
            for u, t in held.items():
                if t == d["task"]:
                    held[u] = None
        elif e.type in (ev.UAV_LOST,):
            held[d["uav"]] = None
    for j, uid in enumerate(trace.uav_ids):
        seq = list(done_order.get(uid, []))
        last = held.get(uid)
        if last is not None and last not in completed and last not in seq:
            seq.append(last)
            if (uid, last) in paths:
                frozen[(uid, last)] = paths[(uid, last)]
        home = _start(trace, j)
        pts: list[Point] = []
        index: list[int] = []
        tasks: list[str] = []
        for tid in seq:
            path = frozen.get((uid, tid))
            if not path:
                continue
            pts.extend((float(x), float(y)) for x, y in path[1:] or path)
            tasks.append(tid)
            index.append(len(pts) - 1)
        out[uid] = UAVMission(uid, home, tuple(tasks), tuple(pts), tuple(index))
    return out


def _start(trace: Trace, j: int) -> Point:
    alive = trace.alive[:, j]
    if alive.any():
        k = int(alive.argmax())
        x, y = trace.states[k, j, 0], trace.states[k, j, 1]
        return (float(x), float(y))
    if trace.scenario is not None:
        uid = trace.uav_ids[j]
        for u in trace.scenario.uavs:
            if u.id == uid:
                return u.position
    return (0.0, 0.0)


def fence_obstacles(trace: Trace) -> list[Obstacle]:
    """The scenario's obstacles and static pop-ups (the no-fly zones of the fence)."""
    sc = trace.scenario
    if sc is None:
        return []
    zones = list(sc.obstacles)
    zones += [Obstacle(p.id, p.polygon) for p in sc.popups if not p.moving]
    return zones


def origin_for(trace: Trace, override: GeoOrigin | None) -> GeoOrigin:
    """``override`` if given, else the run's scenario origin; InputError if neither."""
    if override is not None:
        return override
    sc = trace.scenario
    if sc is not None and sc.origin is not None:
        return GeoOrigin.of(sc.origin)
    raise InputError(
        "the run's scenario has no origin: give --origin LAT,LON (the point of the local "
        "frame's (0, 0)) to place the plans on the earth"
    )


def plans_from_trace(
    trace: Trace, origin: GeoOrigin, alt_m: float = 100.0, end: str = "rtl"
) -> dict[str, QGCPlan]:
    """One :class:`QGCPlan` per UAV: a takeoff, its waypoints at ``alt_m`` above home (m),
    then ``end`` (``rtl``: return to launch, ``loiter``: circle the last waypoint); the
    no-fly fence, its start as home and rally point."""
    acc = trace.scenario.sim.task_radius_m if trace.scenario is not None else 0.0
    speeds = {u.id: u.speed_mps for u in trace.scenario.uavs} if trace.scenario else {}
    zones = fence_obstacles(trace)
    plans = {}
    for uid, m in missions_from_trace(trace).items():
        p = plan_from_local(
            origin,
            m.path_m,
            alt_m,
            obstacles=zones,
            home_m=m.home_m,
            acceptance_m=acc,
            cruise_speed_mps=speeds.get(uid, 15.0),
        )
        rally = ((p.home[0], p.home[1], alt_m),)
        plans[uid] = QGCPlan(p.waypoints, p.home, p.no_fly, rally, p.cruise_speed_mps, True, end)
    return plans


# -- upload ------------------------------------------------------------------------------


@dataclass(frozen=True)
class UploadResult:
    """How one vehicle's upload went: ``ok``, items per part, resends, or the error."""

    uav: str
    ok: bool
    mission_items: int = 0
    fence_items: int = 0
    rally_items: int = 0
    resends: int = 0
    error: str = ""

    def line(self) -> str:
        if not self.ok:
            return f"{self.uav}: FAILED: {self.error}"
        return (
            f"{self.uav}: accepted: mission {self.mission_items} items, fence "
            f"{self.fence_items}, rally {self.rally_items} ({self.resends} resends)"
        )


def plan_items(
    plan: QGCPlan,
) -> tuple[list[MissionItem], list[MissionItem], list[MissionItem]]:
    """The plan as mission, fence and rally ``MissionItem`` lists (MAVLink mission protocol).

    The mission is as in the ``.plan``: a takeoff (when ``plan.takeoff``), the waypoints,
    and its end (return to launch, or loiter at the last waypoint)."""
    wps = waypoint_items(
        [(w.lat_deg, w.lon_deg, w.alt_m) for w in plan.waypoints],
        acceptance_radius_m=plan.waypoints[0].acceptance_m if plan.waypoints else 0.0,
    )
    mission: list[MissionItem] = []
    if plan.takeoff and wps:
        mission.append(
            MissionItem(
                seq=0, command=MAV_CMD_NAV_TAKEOFF, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                param1=TAKEOFF_PITCH_DEG, z=wps[0].z,
            )
        )  # fmt: skip
    mission += [replace(it, current=0) for it in wps]
    if wps and plan.end == "rtl":
        mission.append(
            MissionItem(seq=0, command=MAV_CMD_NAV_RETURN_TO_LAUNCH,
                        frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
        )  # fmt: skip
    elif wps and plan.end == "loiter":
        last = wps[-1]
        mission.append(
            MissionItem(seq=0, command=MAV_CMD_NAV_LOITER_UNLIM,
                        frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=last.x, y=last.y, z=last.z)
        )  # fmt: skip
    mission = [replace(it, seq=i, current=1 if i == 0 else 0) for i, it in enumerate(mission)]
    fence: list[MissionItem] = []
    for ring in plan.no_fly:
        for lat, lon in ring:
            fence.append(
                MissionItem(
                    seq=len(fence),
                    command=MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                    frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                    param1=float(len(ring)),
                    x=round(lat * 1e7),
                    y=round(lon * 1e7),
                    mission_type=FENCE,
                )
            )
    rally = [
        MissionItem(
            seq=i,
            command=MAV_CMD_NAV_RALLY_POINT,
            frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            x=round(lat * 1e7),
            y=round(lon * 1e7),
            z=float(alt),
            mission_type=RALLY,
        )
        for i, (lat, lon, alt) in enumerate(plan.rally)
    ]
    return mission, fence, rally


def upload_plans(
    plans: Mapping[str, QGCPlan],
    urls: Mapping[str, str],
    origin: GeoOrigin,
    key: bytes | None = None,
    timeout_s: float = 1.0,
    retries: int = 5,
    connect_timeout_s: float = 10.0,
    report: Callable[[UploadResult], None] | None = None,
    system_ids: Mapping[str, int] | None = None,
) -> list[UploadResult]:
    """Upload each UAV's plan (mission, then fence, then rally) to the vehicle at
    ``urls[uav]``; one result per vehicle, in id order (a failure does not stop the rest).
    Each link talks to the UAV's MAVLink system only: ``system_ids[uav]``, else the id's
    trailing number (``uav3`` -> 3)."""
    from uavfleet.link._mav import system_id_for
    from uavfleet.link.vehicle_link import VehicleLink

    unknown = sorted(set(urls) - set(plans))
    if unknown:
        raise InputError(
            f"--upload: no plan for {', '.join(unknown)} in the run (UAVs: {', '.join(sorted(plans))})"
        )
    results = []
    for k, uid in enumerate(sorted(urls)):
        try:
            sid = (system_ids or {}).get(uid, system_id_for(uid, k + 1))
            with VehicleLink(uid, urls[uid], origin, key=key, link_id=k, system_id=sid) as link:
                deadline = time.monotonic() + connect_timeout_s
                while link.heartbeat is None:
                    if time.monotonic() > deadline:
                        raise TimeoutError(
                            f"no heartbeat on {urls[uid]} in {connect_timeout_s:g} s"
                        )
                    link.send_heartbeat()  # a vehicle listening (udpin) learns our address
                    link.conn.select(0.1)
                    link.poll()
                mission, fence, rally = plan_items(plans[uid])
                resends = 0
                for items, mtype in ((mission, MISSION), (fence, FENCE), (rally, RALLY)):
                    rep = link.upload_mission(
                        items,
                        mtype,
                        timeout_s=timeout_s,
                        retries=retries,
                    )
                    resends += rep.resends
                res = UploadResult(uid, True, len(mission), len(fence), len(rally), resends)
        except Exception as exc:  # one vehicle's failure is its result, not the end
            res = UploadResult(uid, False, error=str(exc) or type(exc).__name__)
        results.append(res)
        if report is not None:
            report(res)
    return results


__all__: Sequence[str] = (
    "UAVMission",
    "UploadResult",
    "fence_obstacles",
    "missions_from_trace",
    "origin_for",
    "plan_items",
    "plans_from_trace",
    "upload_plans",
)
