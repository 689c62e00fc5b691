"""What the live map shows, kept as plain JSON-ready values, fed tick by tick.

A :class:`LiveFeed` is written by one producer (a simulation replay, the ground station's
loop) through :meth:`LiveFeed.update` and read by any number of web clients through
:meth:`LiveFeed.full` (everything, once, when a page connects) and :meth:`LiveFeed.delta`
(what changed since that client's last message: positions, paths, link states, and only
the new track points and log lines). All methods are thread-safe: the producer and the web
server run in different threads.

Coordinates are display coordinates: local east-north metres, or ``[lon, lat]`` degrees
when the scenario has an ``origin:`` and is drawn geodetically (``frame == "lonlat"``).
Headings are sent as degrees counter-clockwise from east, the scenario's convention.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from uavfleet.sim import events as ev
from uavfleet.sim.trace import TraceEvent
from uavfleet.world import Scenario

LOG_LINES = 500
"""Event-log lines kept (the oldest are dropped; a client that fell behind gets a full
snapshot again)."""

TRACK_STEP_M = 2.0
"""A track point is kept when the UAV has moved this far since the last one kept (m in the
local frame), so a long mission's track stays small."""

State = tuple[float, float, float, float]
"""x (m), y (m), heading (rad CCW from east), speed (m/s)."""


def _describe(e: TraceEvent) -> str:
    d = e.data
    t = e.type
    if t == ev.TASK_ASSIGNED:
        return f"{d.get('uav')} assigned {d.get('task')}"
    if t == ev.TASK_COMPLETED:
        return f"{d.get('uav')} completed {d.get('task')}"
    if t == ev.PATH_PLANNED:
        length = d.get("length_m")
        size = f", {length:.0f} m" if isinstance(length, int | float) else ""
        return f"{d.get('uav')} planned to {d.get('task')} ({d.get('status')}{size})"
    if t == ev.UAV_LOST:
        return f"{d.get('uav')} link lost"
    if t == ev.UAV_REJOINED:
        return f"{d.get('uav')} link back"
    if t == ev.OBSTACLE_DETECTED:
        return f"{d.get('uav')} detected {d.get('obstacle')}"
    if t == ev.ASSIGNMENT_HELD:
        return f"assignment held ({d.get('trigger')})"
    keys = ", ".join(f"{k}={v}" for k, v in d.items() if not isinstance(v, list | dict))
    return keys


class LiveFeed:
    """The live map's model: a static layer from the scenario, a dynamic one from ticks."""

    def __init__(self, scenario: Scenario, *, geodetic: bool | None = None) -> None:
        from uavfleet.geometry import geometry_of

        self._lock = threading.Lock()
        self._origin = None
        use_geo = scenario.origin is not None if geodetic is None else geodetic
        if use_geo and scenario.origin is not None:
            from uavfleet.io.geo import GeoOrigin

            o = scenario.origin
            self._origin = GeoOrigin(o.lat_deg, o.lon_deg, o.alt_m)
        self.scenario = scenario
        margins = geometry_of(scenario).merged
        self._static: dict[str, Any] = {
            "name": scenario.name,
            "frame": "lonlat" if self._origin is not None else "local",
            "origin": None
            if self._origin is None
            else [self._origin.lat_deg, self._origin.lon_deg],
            "margin_m": scenario.margin_m,
            "obstacles": [
                {"id": o.id, "rings": [self._ring(o.polygon), *map(self._ring, o.holes)]}
                for o in scenario.obstacles
            ],
            "margins": [
                [self._ring(p.exterior.coords), *(self._ring(h.coords) for h in p.interiors)]
                for p in margins
            ],
            "popups": {
                q.id: {"rings": [self._ring(q.polygon)], "appears_s": q.appears_s}
                for q in scenario.popups
            },
            "tasks": [{"id": t.id, "p": self._pt(t.position)} for t in scenario.tasks],
            "uav_ids": [u.id for u in scenario.uavs],
        }
        self._static["bounds"] = self._bounds(scenario)
        self.t_s = 0.0
        self.version = 0
        self.finished: str | None = None
        self._uavs: dict[str, dict[str, Any]] = {
            u.id: {
                "p": self._pt(u.position),
                "heading_deg": math.degrees(u.heading_rad) % 360.0,
                "speed_mps": u.speed_mps,
                "link": "alive",
                "task": None,
                "path": [],
            }
            for u in scenario.uavs
        }
        self._tracks: dict[str, list[list[float]]] = {u.id: [] for u in scenario.uavs}
        self._last_kept: dict[str, tuple[float, float]] = {}
        self._done: dict[str, str] = {}
        self._added: dict[str, list[float]] = {}
        self._known: dict[str, list[list[list[float]]]] = {}
        self._assignment: dict[str, str | None] = {u.id: None for u in scenario.uavs}
        self._log: list[dict[str, Any]] = []
        self._log_base = 0  # index of self._log[0] in the whole log

    # -- coordinates ----------------------------------------------------------------------

    def _pt(self, p: Sequence[float]) -> list[float]:
        if self._origin is None:
            return [round(float(p[0]), 3), round(float(p[1]), 3)]
        lat, lon = self._origin.point_to_geodetic(float(p[0]), float(p[1]))
        return [round(lon, 8), round(lat, 8)]

    def _ring(self, pts: Any) -> list[list[float]]:
        arr = np.asarray(list(pts), dtype=float)
        if len(arr) == 0:
            return []
        if self._origin is None:
            return [[round(float(x), 3), round(float(y), 3)] for x, y in arr[:, :2]]
        lat, lon, _ = self._origin.to_geodetic(arr[:, 0], arr[:, 1])
        return [[round(float(b), 8), round(float(a), 8)] for a, b in zip(lat, lon, strict=True)]

    def _bounds(self, s: Scenario) -> list[float]:
        if s.area_m is not None:
            x0, y0, x1, y1 = s.area_m
        else:
            xs = [p[0] for o in s.obstacles for p in o.polygon] + [u.position[0] for u in s.uavs]
            ys = [p[1] for o in s.obstacles for p in o.polygon] + [u.position[1] for u in s.uavs]
            xs += [t.position[0] for t in s.tasks]
            ys += [t.position[1] for t in s.tasks]
            pad = max(10.0, 0.05 * max(max(xs) - min(xs), max(ys) - min(ys)))
            x0, y0, x1, y1 = min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad
        a, b = self._pt((x0, y0)), self._pt((x1, y1))
        return [min(a[0], b[0]), min(a[1], b[1]), max(a[0], b[0]), max(a[1], b[1])]

    # -- the producer side ----------------------------------------------------------------

    def update(
        self,
        t_s: float,
        states: Mapping[str, State],
        events: Sequence[TraceEvent] = (),
        links: Mapping[str, str] | None = None,
    ) -> None:
        """One tick: each UAV's state (local frame), the events since the last tick, and
        optionally each link's state (``alive`` / ``lost`` / ``rejoined``) as the ground
        station sees it (otherwise derived from ``UAVLost`` / ``UAVRejoined`` events)."""
        with self._lock:
            self.t_s = float(t_s)
            for e in events:
                self._event(e)
            for uid, (x, y, h, v) in states.items():
                if uid not in self._uavs or not (math.isfinite(x) and math.isfinite(y)):
                    continue
                u = self._uavs[uid]
                u["p"] = self._pt((x, y))
                u["heading_deg"] = round(math.degrees(h) % 360.0, 2)
                u["speed_mps"] = round(float(v), 3)
                last = self._last_kept.get(uid)
                if last is None or math.hypot(x - last[0], y - last[1]) >= TRACK_STEP_M:
                    self._last_kept[uid] = (x, y)
                    self._tracks[uid].append(u["p"])
            for uid, link in (links or {}).items():
                if uid in self._uavs:
                    self._uavs[uid]["link"] = link
            self.version += 1

    def _event(self, e: TraceEvent) -> None:
        d = e.data
        uid = d.get("uav")
        if e.type == ev.TASK_ASSIGNED and uid in self._uavs:
            self._uavs[uid]["task"] = d.get("task")
            self._assignment[uid] = d.get("task")
        elif e.type == ev.ASSIGNMENT_HELD and isinstance(d.get("assignment"), dict):
            for u, task in d["assignment"].items():
                if u in self._uavs:
                    self._assignment[u] = task
                    self._uavs[u]["task"] = task
        elif e.type == ev.PATH_PLANNED and uid in self._uavs:
            self._uavs[uid]["path"] = self._ring(d.get("path") or [])
        elif e.type == ev.TASK_COMPLETED and uid is not None:
            self._done[str(d.get("task"))] = str(uid)
            if uid in self._uavs:
                self._uavs[uid]["path"] = []
        elif e.type == ev.TASK_ADDED and d.get("position") is not None:
            self._added[str(d.get("task"))] = self._pt(d["position"])
        elif e.type in (ev.OBSTACLE_DETECTED, ev.OBSTACLE_APPEARED) and d.get("polygon"):
            if e.type == ev.OBSTACLE_DETECTED or d.get("obstacle") not in self._known:
                self._known[str(d.get("obstacle"))] = [self._ring(d["polygon"])]
        elif e.type == ev.UAV_LOST and uid in self._uavs:
            self._uavs[uid]["link"] = "lost"
        elif e.type == ev.UAV_REJOINED and uid in self._uavs:
            self._uavs[uid]["link"] = "rejoined"
        elif e.type in (ev.MISSION_COMPLETED, ev.MISSION_TIMED_OUT, ev.MISSION_STOPPED):
            self.finished = e.type
        if e.type != ev.PATH_PLANNED or d.get("status") not in ("exact", "found"):
            self._log.append({"t_s": round(e.t_s, 2), "type": e.type, "text": _describe(e)})
        if len(self._log) > LOG_LINES:
            drop = len(self._log) - LOG_LINES
            del self._log[:drop]
            self._log_base += drop

    # -- the web side ---------------------------------------------------------------------

    def static(self) -> dict[str, Any]:
        """The map that does not change (sent once per page)."""
        return self._static

    def _dynamic(self) -> dict[str, Any]:
        return {
            "t_s": round(self.t_s, 3),
            "version": self.version,
            "finished": self.finished,
            "uavs": {k: dict(v) for k, v in self._uavs.items()},
            "assignment": dict(self._assignment),
            "tasks_done": dict(self._done),
            "tasks_added": dict(self._added),
            "popups_known": dict(self._known),
        }

    def full(self) -> tuple[dict[str, Any], dict[str, int]]:
        """Everything a new page needs, and the cursor to pass to :meth:`delta` next."""
        with self._lock:
            msg = self._dynamic()
            msg["kind"] = "full"
            msg["static"] = self._static
            msg["tracks"] = {k: list(v) for k, v in self._tracks.items()}
            msg["log"] = list(self._log)
            cursor = {k: len(v) for k, v in self._tracks.items()}
            cursor["__log__"] = self._log_base + len(self._log)
            cursor["__version__"] = self.version
            return msg, cursor

    def delta(self, cursor: dict[str, int]) -> tuple[dict[str, Any] | None, dict[str, int]]:
        """What changed since ``cursor`` (``None`` when nothing did), and the new cursor.
        A client so far behind that log lines it never saw were dropped gets a full
        snapshot instead."""
        with self._lock:
            if cursor.get("__version__") == self.version:
                return None, cursor
            if cursor.get("__log__", 0) < self._log_base:
                pass  # fall through to a full snapshot below, outside the lock
            else:
                msg = self._dynamic()
                msg["kind"] = "delta"
                msg["track_add"] = {
                    k: v[cursor.get(k, 0) :]
                    for k, v in self._tracks.items()
                    if len(v) > cursor.get(k, 0)
                }
                start = cursor.get("__log__", 0) - self._log_base
                msg["log_add"] = self._log[start:]
                new = {k: len(v) for k, v in self._tracks.items()}
                new["__log__"] = self._log_base + len(self._log)
                new["__version__"] = self.version
                return msg, new
        return self.full()
