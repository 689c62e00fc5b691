"""The obstacles near each UAV of a tick, as its avoider should see them: the static ones
within what the vehicle can cover over the avoider's horizon plus the influence distance
and the margin, in the geometry's order, then the pop-ups the UAV knows that are as near.

A piece of the tick (:mod:`uavfleet.sim.flight`), given the run's geometry, its safety
monitor (whose compiled edge tables measure the distances) and its knowledge of pop-ups.
It owns one cache: per UAV, its last query for the static obstacles. Distances to a
polygon are 1-Lipschitz, so a query that found every obstacle at least ``slack`` (m) from
the reach's edge (either side) answers again, exactly, while the UAV is less than
``slack`` (less the change of its reach) from where it was asked.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import shapely
from shapely.geometry import Point

from uavfleet.avoidance.base import ObstacleView
from uavfleet.geometry import MarginGeometry
from uavfleet.sim.knowledge import Knowledge, PopUpTrack
from uavfleet.sim.safety import SafetyMonitor
from uavfleet.sim.state import UAVRecord
from uavfleet.world import Scenario, UAVState

XY = tuple[float, float]

_NEAR_WINDOW = 0.5
"""How far beyond its reach (a share of it) a UAV's query for the static obstacles near it
looks without the compiled tables, to know how far it may fly before the answer can change."""
_REUSE_TOL_M = 1e-6
"""The slack (m) a reused answer keeps from any obstacle's crossing of a UAV's reach: far
above the rounding of GEOS' distances."""


class Nearby:
    """The obstacles near each UAV of a run's ticks (see the module doc)."""

    def __init__(
        self,
        scenario: Scenario,
        geometry: MarginGeometry,
        safety: SafetyMonitor,
        knowledge: Knowledge,
    ) -> None:
        self.scenario = scenario
        self.safety = safety
        self.knowledge = knowledge
        self.static_views = [
            ObstacleView(id=oid, polygon=poly, known=True) for oid, poly in geometry.raw.items()
        ]
        self.static_tree = geometry.raw_tree
        self._static_polys = np.asarray(self.static_tree.geometries, dtype=object)
        self._cache: dict[
            str, tuple[float, float, float, float, tuple[int, ...], tuple[ObstacleView, ...]]
        ] = {}
        """Per UAV, its last query for the static obstacles near it: position (m), reach
        (m), slack (m), the obstacles' indices and their views (see :meth:`near`)."""

    def near(
        self,
        alive: Sequence[UAVRecord],
        states: Mapping[str, UAVState],
        views: Sequence[tuple[PopUpTrack, ObstacleView]],
    ) -> list[tuple[ObstacleView, ...]]:
        """Per UAV, the obstacles its avoider should see: within what the vehicle can cover
        over the horizon plus the influence distance and the margin (the avoider filters
        finer); static ones in index order, then the pop-ups it knows. A UAV seeing the
        same static obstacles as at its last tick gets the same tuple back (the avoider
        caches its tables by identity).

        The static ones are decided by one spatial query for the UAVs that need it, and
        for the others from their last query: the distance to a polygon is 1-Lipschitz, so
        from a query at ``p0`` with reach ``r0`` that found every obstacle at least
        ``slack`` (m) away from the reach's edge (either side), no obstacle can cross the
        edge while the UAV is less than ``slack - |r - r0|`` from ``p0``: the same set,
        exactly (``_REUSE_TOL_M`` below any disagreement of GEOS' distance and its
        ``dwithin`` predicate)."""
        av = self.scenario.avoidance
        pad, inf_m, margin = max(av.horizon_s, 2.0), av.influence_m, self.scenario.margin_m
        pos = [states[u.id].position for u in alive]
        reach = [states[u.id].speed_mps * pad + inf_m + margin for u in alive]
        static: list[tuple[ObstacleView, ...]] = [()] * len(alive)
        if self.static_views:
            cache = self._cache
            need: list[int] = []
            for i, u in enumerate(alive):
                last = cache.get(u.id)
                if last is None:
                    need.append(i)
                    continue
                x0, y0, r0, slack, _, tup = last
                p = pos[i]
                if math.hypot(p[0] - x0, p[1] - y0) + abs(reach[i] - r0) < slack:
                    static[i] = tup
                else:
                    need.append(i)
            if need:
                self._query(alive, need, pos, reach, static)
        if not views:
            return static
        # each known pop-up's distance to every UAV in one GEOS call (the floats of one
        # ``polygon.distance(Point(p))`` per UAV), then per UAV the ones it knows within reach
        pts = shapely.points(np.array(pos, dtype=np.float64).reshape(-1, 2))
        ids = [u.id for u in alive]
        cols: list[ObstacleView] = []
        hits: list[np.ndarray] = []  # per column: the UAVs that know it and have it in reach
        r = np.array(reach, dtype=np.float64)
        for tr, v in views:
            everyone = self.knowledge.knows_all(tr)
            who = None if everyone else [self.knowledge.knows(uid, tr) for uid in ids]
            if everyone or any(who or ()):
                hit = shapely.distance(v.polygon, pts) <= r
                cols.append(v)
                hits.append(hit if who is None else hit & np.array(who, dtype=np.bool_))
        if not cols:
            return static
        table = np.stack(hits, axis=1)
        out = list(static)
        for i in np.flatnonzero(table.any(axis=1)).tolist():  # the UAVs with a pop-up near
            out[i] = static[i] + tuple(cols[k] for k in np.flatnonzero(table[i]).tolist())
        return out

    def near_one_by_one(
        self,
        alive: Sequence[UAVRecord],
        states: Mapping[str, UAVState],
        views: Sequence[tuple[PopUpTrack, ObstacleView]],
    ) -> list[tuple[ObstacleView, ...]]:
        """:meth:`near`'s pop-ups the obvious way (one distance per UAV and known pop-up),
        after its static obstacles: the oracle the tests hold :meth:`near` to."""
        av = self.scenario.avoidance
        pad, inf_m, margin = max(av.horizon_s, 2.0), av.influence_m, self.scenario.margin_m
        static = Nearby.near(self, alive, states, ())  # the static ones, as near finds them
        out = []
        for i, u in enumerate(alive):
            reach = states[u.id].speed_mps * pad + inf_m + margin
            known = [v for tr, v in views if self.knowledge.knows(u.id, tr)]
            p = Point(states[u.id].position)
            out.append(static[i] + tuple(v for v in known if v.polygon.distance(p) <= reach))
        return out

    def _query(
        self,
        alive: Sequence[UAVRecord],
        need: Sequence[int],
        pos: Sequence[XY],
        reach: Sequence[float],
        static: list[tuple[ObstacleView, ...]],
    ) -> None:
        """The static obstacles within ``reach[i]`` of ``pos[i]`` for each UAV ``i`` in
        ``need`` (into ``static``), and each one's slack for :meth:`near`: from every
        obstacle's distance (one compiled call over the safety monitor's edge tables), or
        without those tables from one query for the obstacles within the reach and a
        window beyond, and their distances."""
        r = np.array([reach[i] for i in need], dtype=np.float64)
        table = self.safety.raw_clearances([pos[i] for i in need])
        found: list[tuple[int, ...]]
        if table is not None and table.shape[1] == len(self.static_views):
            # every obstacle's distance, compiled: the slack is the nearest edge crossing
            slacks = (np.abs(table - r[:, None]).min(axis=1) - _REUSE_TOL_M).tolist()
            found = [tuple(np.flatnonzero(table[k] <= r[k]).tolist()) for k in range(len(need))]
        else:  # the obstacles within the reach and a window beyond, from the index
            window = _NEAR_WINDOW * r
            pts = shapely.points([pos[i] for i in need])
            hit = self.static_tree.query(pts, predicate="dwithin", distance=r + window)
            gaps = shapely.distance(self._static_polys[hit[1]], pts[hit[0]])
            by_uav: list[list[tuple[int, float]]] = [[] for _ in need]
            for k, j, d in zip(hit[0].tolist(), hit[1].tolist(), gaps.tolist(), strict=True):
                by_uav[k].append((j, d))
            slacks, found = [], []
            for k, near in enumerate(by_uav):
                rk = float(r[k])
                slacks.append(min([float(window[k]), *(abs(d - rk) for _, d in near)]))
                slacks[-1] -= _REUSE_TOL_M
                found.append(tuple(sorted(j for j, d in near if d <= rk)))
        for k, i in enumerate(need):
            ri, slack, idx = float(r[k]), slacks[k], found[k]
            if slack <= 0.0:  # an obstacle on the edge: the predicate decides, as it did
                got = self.static_tree.query(Point(pos[i]), predicate="dwithin", distance=ri)
                idx = tuple(sorted(got.tolist()))
            uid = alive[i].id
            last = self._cache.get(uid)
            if last is not None and last[4] == idx:
                tup = last[5]
            else:
                tup = tuple(self.static_views[j] for j in idx)
            self._cache[uid] = (pos[i][0], pos[i][1], ri, slack, idx, tup)
            static[i] = tup
