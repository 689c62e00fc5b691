"""The safety monitor of a run: what was flown against what should have been kept.

It measures, per tick and UAV, the swept segment against the raw (not inflated) obstacles
and the pop-ups that have appeared (intrusions), the clearance at the end of the segment
(its minimum, and margin breaches: clearance below ``margin_m``), and the separation of
every pair of UAVs. It owns its counters and the "currently inside" sets that make an
intrusion, a breach or a separation loss count once per episode; it is given positions
and pop-up shapes as values and returns the events it decided, never calling back into
the simulator.

Cost: :meth:`SafetyMonitor.flown_many` measures the UAVs of a tick with a handful of
vectorised spatial-index queries (nearest obstacle, segments entering one, obstacles
within the margin) instead of several shapely calls per UAV, and only the UAVs that a
lower bound of their clearance (the last one measured, less the distance flown since)
does not already decide; :meth:`separation`
screens all pairs with numpy; both decide exactly as the per-UAV forms (the pairs and
points near a threshold are measured again the per-UAV way).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import cast

import numpy as np
import numpy.typing as npt
import shapely
from numba import njit
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from uavfleet.geometry import MarginGeometry
from uavfleet.geometry.clearance import polygon_edges, signed_clearance
from uavfleet.sim import events as ev
from uavfleet.sim._arrays import xy_array
from uavfleet.sim.trace import TraceEvent

XY = tuple[float, float]

BREACH_TOL_M = 1e-6
"""Flown clearance below ``margin_m - BREACH_TOL_M`` (m) counts as a margin breach."""

_PAIRS_BY_LOOP = 16
"""Up to this many UAVs, :meth:`SafetyMonitor.separation` loops over the pairs directly."""
_LIPSCHITZ_SLACK_M = 1e-6
"""Lower bounds of a clearance from a measured one are taken this much (m) lower, far above
shapely's rounding of a distance."""
_KERNEL_TOL_M = 1e-6
"""Clearances from the compiled edge tables are taken this much (m) lower before they
decide anything: far above the difference of their rounding and GEOS'."""
_SCREEN_REL, _SCREEN_ABS = 1e-9, 1e-9
"""numpy's and math's hypot differ by an ulp at most: pairs within these of a threshold
are measured again."""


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
        self._poly_array = np.asarray(self._polys, dtype=object)
        # every raw polygon's edge table, stacked (rows starts[j]:starts[j + 1]): the
        # compiled screen of the UAVs the anchors leave undecided (see flown_many)
        tables = [polygon_edges(p)[0] for p in self._polys if not p.is_empty]
        self._edges: npt.NDArray[np.float64] | None = None
        self._starts = np.zeros(1, dtype=np.int64)
        if tables and len(tables) == len(self._polys):
            self._edges = np.ascontiguousarray(np.concatenate(tables))
            self._starts = np.cumsum([0, *(len(t) for t in tables)]).astype(np.int64)
        self.measured = 0
        """UAV-ticks :meth:`flown_many` measured against the static obstacles (the others
        its clearance bounds decided)."""
        self._anchors: dict[str, tuple[float, float, float]] = {}
        """Per UAV, a point (m) where :meth:`flown_many` measured its clearance (m) to the
        static obstacles: a lower bound of it nearby (see there)."""
        self._pair_buf: tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]] | None = None
        """The separation screen's output buffers (one slot per pair of the fleet)."""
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
            out += self._popup(t, uid, pid, shape, seg, b)
        self.min_clearance_m = min(self.min_clearance_m, clear)
        out += self._margin(t, uid, b, popups)
        return out

    def _popup(
        self, t: float, uid: str, pid: str, shape: Polygon, seg: BaseGeometry, b: XY
    ) -> list[TraceEvent]:
        """The intrusion into pop-up ``pid`` of the swept ``seg`` ending at ``b``, if one
        begins (an episode ends when the segment stays out)."""
        if shape.intersects(seg) and not shape.exterior.contains(seg):
            depth = shape.intersection(seg)
            if not depth.is_empty and (depth.length > 1e-9 or shape.contains(Point(b))):
                return self._intrusion(t, uid, pid, b)
        self._intruding.discard((uid, pid))
        return []

    def flown_many(
        self,
        t: float,
        uids: Sequence[str],
        a: npt.ArrayLike,
        b: npt.ArrayLike,
        popups: Mapping[str, Polygon],
    ) -> list[TraceEvent]:
        """:meth:`flown` for every UAV of a tick at once: ``uids[i]`` flew from ``a[i]`` to
        ``b[i]`` (``(n, 2)`` arrays, m). The same counters and events, in the same order,
        as one :meth:`flown` call per UAV in ``uids`` order."""
        n = len(uids)
        if n == 0:
            return []
        if not self._polys or self._raw.origin != (0.0, 0.0):
            pa = np.asarray(a, dtype=np.float64).reshape(-1, 2)
            pb = np.asarray(b, dtype=np.float64).reshape(-1, 2)
            out: list[TraceEvent] = []
            for i, uid in enumerate(uids):
                ai = (float(pa[i, 0]), float(pa[i, 1]))
                bi = (float(pb[i, 0]), float(pb[i, 1]))
                out += self.flown(t, uid, ai, bi, popups)
            return out
        # Distance to the nearest raw obstacle is 1-Lipschitz: from the clearance measured
        # at an anchor, ``c0 - |p - anchor|`` bounds it from below anywhere. Only the UAVs
        # whose bounds do not already decide are measured (and anchored again); the outcome
        # is the same as measuring all: a UAV skipped could not lower the minimum, be within
        # the margin or enter an obstacle on its segment.
        limit = self.margin_m - BREACH_TOL_M
        floor = max(self.min_clearance_m, limit)
        anchors = self._anchors
        need: list[int] = []
        pal, pbl = _pairs(a), _pairs(b)
        for i, uid in enumerate(uids):
            anc = anchors.get(uid)
            if anc is None:
                need.append(i)
                continue
            (ax, ay), (bx, by), (x0, y0, c0) = pal[i], pbl[i], anc
            c0 -= _LIPSCHITZ_SLACK_M
            if c0 - math.hypot(bx - x0, by - y0) <= floor or c0 - math.hypot(
                ax - x0, ay - y0
            ) <= math.hypot(bx - ax, by - ay):
                need.append(i)
        if need and self._edges is not None:
            need = self._screen(need, uids, pal, pbl, floor)
        if not need and not popups and not (self.margin_m > 0 and self._breaching):
            return []  # the bounds decided every UAV: nothing to measure or report
        pa, pb = xy_array(pal), xy_array(pbl)
        close: dict[int, dict[str, float]] = {}  # per UAV with one, the obstacles within
        blocked = np.zeros(0, dtype=np.int64)
        self.measured += len(need)
        if need:
            sel = np.array(need, dtype=np.int64)
            polys = self._poly_array
            pts = shapely.points(pb[sel])
            # clearance: the nearest raw obstacle's distance (any of equally near ones)
            near = self._tree.query_nearest(pts, all_matches=False)
            clear = np.full(len(sel), math.inf)
            clear[near[0]] = shapely.distance(polys[near[1]], pts[near[0]])
            self.min_clearance_m = min(self.min_clearance_m, float(clear.min()))
            for k, c in zip(need, clear.tolist(), strict=True):
                anchors[uids[k]] = (pbl[k][0], pbl[k][1], c)
            # intrusions: only segments the index finds not free can enter an obstacle
            blocked = sel[~self._raw.segments_free(pa[sel], pb[sel])]
            # margins: every (UAV, obstacle) pair within the limit, nearest first per UAV
            if self.margin_m > 0:
                hit = self._tree.query(pts, predicate="dwithin", distance=limit)
                if hit.shape[1]:
                    order = np.lexsort((hit[1], hit[0]))
                    ui, oi = hit[0][order], hit[1][order]
                    dd = shapely.distance(polys[oi], pts[ui])
                    for u, o, d in zip(sel[ui].tolist(), oi.tolist(), dd.tolist(), strict=True):
                        close.setdefault(u, {})[self._ids[o]] = d
        out = []
        blocked_set = set(blocked.tolist())
        gaps, reach, hot = self._popup_gaps(pb, pa, popups, limit)
        breaching = {k[0] for k in self._breaching} if self._breaching else set()
        pids = list(popups.items())
        margin = self.margin_m > 0
        # the UAVs the loop can act for (a blocked segment, a pop-up within reach or the
        # limit, an obstacle within the limit, a breach or intrusion of its own going on):
        # the others pass every test below without an event or a change (each touches its own)
        who = breaching | {k[0] for k in self._intruding} if self._intruding else breaching
        todo = blocked_set.union(close, hot)
        if who:
            todo.update(i for i, uid in enumerate(uids) if uid in who)
        for i in sorted(todo):
            uid = uids[i]
            bi = (pbl[i][0], pbl[i][1])
            if i in blocked_set:
                ai = (pal[i][0], pal[i][1])
                for j in self._raw.blocking(ai, bi):
                    out += self._intrusion(t, uid, self._ids[j], bi)
            cl = close.get(i) or {}
            if pids:
                row, near = gaps[i].tolist(), reach[i].tolist()
                if True in near:  # a segment that may enter a pop-up: measured the per-UAV way
                    seg: BaseGeometry | None = None
                    for k, (pid, shape) in enumerate(pids):
                        if near[k]:
                            if seg is None:
                                ai = (pal[i][0], pal[i][1])
                                seg = LineString([ai, bi]) if ai != bi else Point(bi)
                            out += self._popup(t, uid, pid, shape, seg, bi)
                        elif self._intruding:  # farther than the segment is long: out of it
                            self._intruding.discard((uid, pid))
                elif self._intruding:
                    for pid, _ in pids:
                        self._intruding.discard((uid, pid))
                # a UAV with no breach going on and nothing within the limit has no margin
                # event (a screen: the events read the distances, pop-ups' after the static
                # ones', and decide)
                if margin and (
                    uid in breaching or min(row) < limit or (cl and min(cl.values()) < limit)
                ):
                    cl.update(zip(popups, row, strict=True))
                    out += self._margin_events(t, uid, bi, cl)
            elif margin and (uid in breaching or (cl and min(cl.values()) < limit)):
                out += self._margin_events(t, uid, bi, cl)
        return out

    def _popup_gaps(
        self,
        pb: npt.NDArray[np.float64],
        pa: npt.NDArray[np.float64],
        popups: Mapping[str, Polygon],
        limit: float,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_], list[int]]:
        """Per UAV and pop-up (in ``popups``' order), the distance (m) of the segment's end
        ``pb[i]`` to the pop-up (GEOS, one call per pop-up: the per-UAV calls' floats), and
        whether the swept segment from ``pa[i]`` may reach it (the distance is 1-Lipschitz:
        an end farther from it than the segment is long, plus ``_LIPSCHITZ_SLACK_M``, keeps
        the whole segment out); and the UAVs with a pop-up it may reach or nearer than
        ``limit`` (m). Lowers the minimum clearance by the nearest of them."""
        if not popups:
            return np.zeros((len(pb), 0)), np.zeros((len(pb), 0), dtype=np.bool_), []
        pts = shapely.points(pb)
        cols = np.stack([shapely.distance(shape, pts) for shape in popups.values()], axis=1)
        length = np.hypot(pb[:, 0] - pa[:, 0], pb[:, 1] - pa[:, 1])
        reach = cols <= (length + _LIPSCHITZ_SLACK_M)[:, None]
        self.min_clearance_m = min(self.min_clearance_m, float(cols.min()))
        hot: list[int] = np.flatnonzero(reach.any(axis=1) | (cols.min(axis=1) < limit)).tolist()
        return cols, reach, hot

    def raw_clearances(self, xy: npt.ArrayLike) -> npt.NDArray[np.float64] | None:
        """Each point's (``(n, 2)``, m) distance (m, 0 inside) to each raw obstacle, in the
        geometry's order, from the compiled edge tables (within rounding of GEOS'); None
        without them."""
        if self._edges is None:
            return None
        pts = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
        out = np.empty((len(pts), len(self._starts) - 1))
        _clearance_table(self._edges, self._starts, pts, out)
        return out

    def _screen(
        self,
        need: list[int],
        uids: Sequence[str],
        pal: Sequence[Sequence[float]],
        pbl: Sequence[Sequence[float]],
        floor: float,
    ) -> list[int]:
        """Of the UAVs ``need`` (indices) that the anchors did not decide, those still to be
        measured with GEOS: the compiled clearance at the segment's end (less
        ``_KERNEL_TOL_M``) decides the others as an anchor would, and anchors them (it is a
        lower bound of the clearance there): above ``floor`` (m) and above the segment's
        length, the UAV cannot lower the minimum, be within the margin or have entered an
        obstacle on its way."""
        assert self._edges is not None
        xy = np.array([pbl[i] for i in need], dtype=np.float64).reshape(-1, 2)
        low = np.empty(len(need))
        _clearances(self._edges, self._starts, xy, low)
        keep: list[int] = []
        for i, c in zip(need, low.tolist(), strict=True):
            c -= _KERNEL_TOL_M
            (ax, ay), (bx, by) = pal[i], pbl[i]
            if c > floor and c > math.hypot(bx - ax, by - ay):
                self._anchors[uids[i]] = (bx, by, c)
            else:
                keep.append(i)
        return keep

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
        return self._margin_events(t, uid, p, close)

    def _margin_events(
        self, t: float, uid: str, p: XY, close: Mapping[str, float]
    ) -> list[TraceEvent]:
        """The breaches that begin and end for ``uid`` at ``p`` given the distances (m) to
        the obstacles within the limit (``close``, in the order to report them)."""
        margin = self.margin_m
        limit = margin - BREACH_TOL_M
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
        ids = list(positions)
        if len(ids) <= _PAIRS_BY_LOOP:
            return self._separation_lean(t, ids, positions)
        # a compiled screen of every pair; the pairs that can decide something (the
        # closest, those near or below the limit, those in a loss) are measured again with
        # math.hypot, so the outcome is exactly the loop's
        n = len(ids)
        pts = np.array([positions[u] for u in ids], dtype=np.float64)
        buf = self._pair_buf
        if buf is None or len(buf[0]) != n * (n - 1) // 2:  # the fleet's size changes rarely
            size = n * (n - 1) // 2
            buf = self._pair_buf = (np.empty(size, np.int64), np.empty(size, np.int64))
        ia, ib = buf
        lim = self.separation_m * (1.0 + _SCREEN_REL) + _SCREEN_ABS
        m = _screen_pairs(pts, lim, _SCREEN_REL, _SCREEN_ABS, ia, ib)
        check = list(zip(ia[:m].tolist(), ib[:m].tolist(), strict=True))
        if self._sep_lost:
            at = {u: k for k, u in enumerate(ids)}
            known = set(check)
            for a, b in self._sep_lost:
                ka, kb = at.get(a), at.get(b)
                if ka is not None and kb is not None and ka < kb and (ka, kb) not in known:
                    check.append((ka, kb))
            check.sort()  # the pairs' order, as the loop visits them
        out: list[TraceEvent] = []
        for i, j in check:
            a, b = ids[i], ids[j]
            out += self._pair(t, a, b, positions[a], positions[b])
        return out

    def _separation_lean(
        self, t: float, ids: Sequence[str], positions: Mapping[str, XY]
    ) -> list[TraceEvent]:
        """:meth:`_separation_loop` measuring every pair the same way but handing on only
        the pairs that can decide something (below the limit or the minimum so far, or in
        a loss): the same events and counters, bit for bit."""
        out: list[TraceEvent] = []
        lim, lost = self.separation_m, self._sep_lost
        pts = [positions[u] for u in ids]
        for i, a in enumerate(ids):
            ax, ay = pts[i]
            for j in range(i + 1, len(ids)):
                bx, by = pts[j]
                d = math.hypot(ax - bx, ay - by)
                if d < lim or d < self.min_separation_m or (lost and (a, ids[j]) in lost):
                    out += self._pair(t, a, ids[j], pts[i], pts[j])
        return out

    def _separation_loop(
        self, t: float, ids: Sequence[str], positions: Mapping[str, XY]
    ) -> list[TraceEvent]:
        out: list[TraceEvent] = []
        for i, a in enumerate(ids):
            for b in ids[i + 1 :]:
                out += self._pair(t, a, b, positions[a], positions[b])
        return out

    def _pair(self, t: float, a: str, b: str, pa: XY, pb: XY) -> list[TraceEvent]:
        d = math.hypot(pa[0] - pb[0], pa[1] - pb[1])
        self.min_separation_m = min(self.min_separation_m, d)
        key = (a, b)
        if d < self.separation_m:
            if key not in self._sep_lost:
                self._sep_lost.add(key)
                data = {"uavs": [a, b], "distance_m": round(d, 6)}
                return [TraceEvent(t, ev.SEPARATION_LOST, data)]
        else:
            self._sep_lost.discard(key)
        return []


def _pairs(points: npt.ArrayLike) -> list[list[float]]:
    """``(n, 2)`` points (an array or a sequence of pairs, m) as lists of Python floats."""
    if isinstance(points, np.ndarray) or not isinstance(points, Sequence):
        got: list[list[float]] = np.asarray(points, dtype=np.float64).reshape(-1, 2).tolist()
        return got
    return [[float(x), float(y)] for x, y in cast(Sequence[Sequence[float]], points)]


@njit(cache=True)
def _screen_pairs(xy, lim, rel, tol, ia, ib):  # type: ignore[no-untyped-def]
    """The pairs ``i < j`` of the points ``xy`` (m) within ``lim`` (m) of each other or
    about as close as the closest pair (within ``rel`` of it, plus ``tol`` m), into
    ``ia``, ``ib`` in the loop's order; returns how many. On squared distances (a few ulps
    from the hypot's squares, far inside ``rel``: a screen, not a measurement)."""
    n = xy.shape[0]
    lo2 = math.inf
    for i in range(n):
        xi, yi = xy[i, 0], xy[i, 1]
        for j in range(i + 1, n):
            dx, dy = xi - xy[j, 0], yi - xy[j, 1]
            d2 = dx * dx + dy * dy
            if d2 < lo2:
                lo2 = d2
    top = math.sqrt(lo2) * (1.0 + rel) + tol
    top2, lim2 = top * top, lim * lim
    m = 0
    for i in range(n):
        xi, yi = xy[i, 0], xy[i, 1]
        for j in range(i + 1, n):
            dx, dy = xi - xy[j, 0], yi - xy[j, 1]
            d2 = dx * dx + dy * dy
            if d2 <= top2 or d2 < lim2:
                ia[m] = i
                ib[m] = j
                m += 1
    return m


@njit(cache=True)
def _clearances(E, starts, xy, out):  # type: ignore[no-untyped-def]
    """Per point of ``xy`` (m), its distance to the nearest polygon of the stacked edge
    table ``E`` (polygon ``j``: rows ``starts[j]:starts[j + 1]``), 0 inside one."""
    for i in range(xy.shape[0]):
        best = math.inf
        for j in range(starts.shape[0] - 1):
            d = signed_clearance(E, starts[j], starts[j + 1], xy[i, 0], xy[i, 1], 0.0, 0.0)
            best = min(best, max(d, 0.0))
        out[i] = best


@njit(cache=True)
def _clearance_table(E, starts, xy, out):  # type: ignore[no-untyped-def]
    """``out[i, j]``: the distance (m) of point ``xy[i]`` to polygon ``j`` of the stacked
    edge table ``E`` (rows ``starts[j]:starts[j + 1]``), 0 inside it."""
    for i in range(xy.shape[0]):
        for j in range(starts.shape[0] - 1):
            d = signed_clearance(E, starts[j], starts[j + 1], xy[i, 0], xy[i, 1], 0.0, 0.0)
            out[i, j] = max(d, 0.0)
