"""The safety monitor of a run: what was flown against what should have been kept.

It measures, per tick and UAV, the swept segment against the raw (not inflated) obstacles
and the pop-ups that have appeared (intrusions), the clearance at the end of the segment
(its minimum, and margin breaches: clearance below ``margin_m``), and the separation of
every pair of UAVs. It owns its counters and the "currently inside" sets that make an
intrusion, a breach or a separation loss count once per episode; it is given positions
and pop-up shapes as values and returns the events it decided, never calling back into
the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from shapely.geometry import LineString, Point, Polygon

from uavfleet.geometry import MarginGeometry
from uavfleet.sim import events as ev
from uavfleet.sim.trace import TraceEvent

XY = tuple[float, float]

BREACH_TOL_M = 1e-6
"""Flown clearance below ``margin_m - BREACH_TOL_M`` (m) counts as a margin breach."""


class SafetyMonitor:
    """Intrusions, margin breaches, clearance and separation of one run (see module doc).

    ``geometry``: the run's static obstacles (measured as drawn) and the margin ``margin_m``
    (m) the planner keeps; ``separation_m`` (m) the distance every pair of UAVs keeps."""

    def __init__(self, geometry: MarginGeometry, separation_m: float) -> None:
        self.margin_m = geometry.margin_m
        self.separation_m = separation_m
        self._raw = geometry.raw_index
        self._ids = list(geometry.raw)
        self._polys = list(geometry.raw_polygons)
        self._tree = geometry.raw_tree
        self.min_separation_m = math.inf
        self.min_clearance_m = math.inf
        self.intrusions = 0
        self.breaches = 0
        self._intruding: set[tuple[str, str]] = set()
        self._breaching: set[tuple[str, str]] = set()
        self._sep_lost: set[tuple[str, str]] = set()

    def flown(
        self, t: float, uid: str, a: XY, b: XY, popups: Mapping[str, Polygon]
    ) -> list[TraceEvent]:
        """UAV ``uid`` flew from ``a`` to ``b`` (m), arriving at ``t`` (s); ``popups``: the
        pop-ups that have appeared, id -> shape at ``t``. Returns the new intrusions and
        margin breaches."""
        out: list[TraceEvent] = []
        seg = LineString([a, b]) if a != b else Point(b)
        # Static obstacles: the swept segment must not enter a raw obstacle.
        clear = self._raw.clearance(b)
        for i in self._raw.blocking(a, b):
            out += self._intrusion(t, uid, self._ids[i], b)
        for pid, shape in popups.items():
            clear = min(clear, shape.distance(Point(b)))
            if shape.intersects(seg) and not shape.exterior.contains(seg):
                depth = shape.intersection(seg)
                if not depth.is_empty and (depth.length > 1e-9 or shape.contains(Point(b))):
                    out += self._intrusion(t, uid, pid, b)
                    continue
            self._intruding.discard((uid, pid))
        self.min_clearance_m = min(self.min_clearance_m, clear)
        out += self._margin(t, uid, b, popups)
        return out

    def _margin(self, t: float, uid: str, p: XY, popups: Mapping[str, Polygon]) -> list[TraceEvent]:
        """A margin breach: flown clearance to a (raw) obstacle below ``margin_m``. Counted
        once per UAV and obstacle until the UAV is back outside the margin."""
        margin = self.margin_m
        if margin <= 0:
            return []
        limit = margin - BREACH_TOL_M
        pt = Point(p)
        close: dict[str, float] = {}
        if self._polys:
            for i in sorted(self._tree.query(pt, predicate="dwithin", distance=limit)):
                close[self._ids[int(i)]] = float(self._polys[int(i)].distance(pt))
        for pid, shape in popups.items():
            close[pid] = float(shape.distance(pt))
        out: list[TraceEvent] = []
        for oid, d in close.items():
            key = (uid, oid)
            if d >= limit:
                self._breaching.discard(key)
            elif key not in self._breaching:
                self._breaching.add(key)
                self.breaches += 1
                data = {
                    "uav": uid,
                    "obstacle": oid,
                    "clearance_m": round(d, 6),
                    "margin_m": margin,
                    "position": list(p),
                }
                out.append(TraceEvent(t, ev.MARGIN_BREACHED, data))
        for key in [k for k in self._breaching if k[0] == uid and k[1] not in close]:
            self._breaching.discard(key)
        return out

    def _intrusion(self, t: float, uid: str, oid: str, p: XY) -> list[TraceEvent]:
        key = (uid, oid)
        if key in self._intruding:
            return []
        self._intruding.add(key)
        self.intrusions += 1
        data = {"uav": uid, "obstacle": oid, "position": list(p)}
        return [TraceEvent(t, ev.OBSTACLE_INTRUSION, data)]

    def separation(self, t: float, positions: Mapping[str, XY]) -> list[TraceEvent]:
        """Every pair of the UAVs at ``positions`` (id -> m, in visiting order) at ``t``;
        returns the separation losses that began."""
        out: list[TraceEvent] = []
        ids = list(positions)
        for i, a in enumerate(ids):
            for b in ids[i + 1 :]:
                pa, pb = positions[a], positions[b]
                d = math.hypot(pa[0] - pb[0], pa[1] - pb[1])
                self.min_separation_m = min(self.min_separation_m, d)
                key = (a, b)
                if d < self.separation_m:
                    if key not in self._sep_lost:
                        self._sep_lost.add(key)
                        data = {"uavs": [a, b], "distance_m": round(d, 6)}
                        out.append(TraceEvent(t, ev.SEPARATION_LOST, data))
                else:
                    self._sep_lost.discard(key)
        return out
