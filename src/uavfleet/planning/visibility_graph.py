"""The exact reference planner: shortest paths on the reduced visibility graph.

Nodes are the convex vertices of the inflated, merged obstacles (holes included); an edge
joins two vertices that see each other along a segment tangent to the obstacle at both
ends (a *bitangent*; non-tangent edges never lie on a shortest path). The graph is built
once per map (vectorised: the tangency filter in numpy, the segment tests as one shapely
STRtree batch query); a query connects start and goal to the vertices they see and runs
Dijkstra (scipy.sparse.csgraph). Lengths in metres, local east-north frame.

This planner is the oracle of the tests and a peer in the benchmarks: simple and
obviously exact, not incremental — ``add_obstacle`` / ``remove_obstacle`` rebuild the graph.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.planning._common import (
    ANGLE_EPS,
    Blocker,
    BoolArray,
    EditableMap,
    FloatArray,
    IntArray,
    ObstaclesLike,
    Regions,
    VertexSet,
    as_obstacle_map,
    as_point,
    concat,
    convex_vertices,
    dedup_path,
    local_endpoints,
    margin_keyword,
    polyline_length,
    tangent_at,
    unit,
    world_path,
)
from uavfleet.planning.base import PLANNERS, PlanResult, PlanStatus
from uavfleet.world import Point

_BLOCK = 4_000_000  # pair evaluations per numpy block


def _crossing(
    dx: FloatArray, dy: FloatArray, thr: FloatArray, up: FloatArray, un: FloatArray
) -> BoolArray:
    """Lines of direction (dx, dy) (any length, ``thr`` = slack x length) that separate a
    vertex's neighbours (directions ``up``, ``un``): not tangent there."""
    a1 = dx * up[..., 1] - dy * up[..., 0]
    a2 = dx * un[..., 1] - dy * un[..., 0]
    return np.asarray(((a1 > thr) & (a2 < -thr)) | ((a1 < -thr) & (a2 > thr)))


def bitangent_pairs(vs: VertexSet) -> tuple[IntArray, IntArray]:
    """All pairs ``i < j`` of vertices whose joining segment is tangent at both ends."""
    n = len(vs)
    rows: list[IntArray] = []
    cols: list[IntArray] = []
    x, y = vs.xy[:, 0].copy(), vs.xy[:, 1].copy()
    step = max(1, _BLOCK // max(n, 1))
    for lo in range(0, n, step):
        hi = min(n, lo + step)
        # columns j > i only; the test at i first, the test at j on its survivors
        dx = x[None, lo:] - x[lo:hi, None]
        dy = y[None, lo:] - y[lo:hi, None]
        length = np.sqrt(dx * dx + dy * dy)
        thr = ANGLE_EPS * length
        ok = ~_crossing(dx, dy, thr, vs.up[lo:hi, None, :], vs.un[lo:hi, None, :])
        ok &= np.arange(n - lo)[None, :] > np.arange(hi - lo)[:, None]
        r, c = np.nonzero(ok)
        keep = ~_crossing(dx[r, c], dy[r, c], thr[r, c], vs.up[c + lo], vs.un[c + lo])
        rows.append(r[keep] + lo)
        cols.append(c[keep] + lo)
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(rows).astype(np.int64), np.concatenate(cols).astype(np.int64)


class VisibilityGraphPlanner(EditableMap):
    """Exact shortest paths (m) among ``obstacles`` inflated by ``margin_m`` (m)
    (``margin``: its old name, deprecated).

    ``obstacles``: polygons as ``[(x, y), ...]`` or shapely Polygons, a mapping id → polygon,
    or an :class:`~uavfleet.geometry.ObstacleMap` (used as is, with its own margin).
    """

    name = "visibility_graph"

    def __init__(
        self,
        obstacles: ObstaclesLike = (),
        margin_m: float = DEFAULT_MARGIN_M,
        *,
        margin: float | None = None,
    ) -> None:
        margin_m = margin_keyword(margin_m, margin, type(self).__name__)
        self.obstacle_map = as_obstacle_map(obstacles, margin_m)
        self._version = -1
        self._build()

    # -- building -------------------------------------------------------------------------
    def _build(self) -> None:
        m = self.obstacle_map
        polys = list(m.local_polygons)
        self._blocker = Blocker(m.tol)
        self._blocker.rebuild(polys)
        self._regions = Regions.of(polys)
        self._vs = concat([convex_vertices(p) for p in polys])
        i, j = bitangent_pairs(self._vs)
        free = self._blocker.segments_free(self._vs.xy[i], self._vs.xy[j])
        self._ei, self._ej = i[free], j[free]
        d = self._vs.xy[self._ej] - self._vs.xy[self._ei]
        self._ew = np.hypot(d[:, 0], d[:, 1])
        self._version = m.version

    def _sync(self) -> None:
        if self._version != self.obstacle_map.version:
            self._build()

    # -- queries --------------------------------------------------------------------------
    def _sees(self, p: Point) -> tuple[IntArray, FloatArray]:
        """Vertices visible from the free point ``p`` (tangent at the vertex) and distances."""
        vs = self._vs
        if len(vs) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        dx, dy, length = unit(vs.xy - np.asarray(p))
        cand = np.nonzero(tangent_at(dx, dy, vs.up, vs.un))[0]
        a = np.broadcast_to(np.asarray(p, dtype=float), (len(cand), 2))
        free = self._blocker.segments_free(a, vs.xy[cand])
        idx = cand[free].astype(np.int64)
        return idx, length[idx]

    def _validate(self, start: Point, goal: Point) -> PlanStatus | None:
        if not self._blocker.point_free(start):
            return PlanStatus.INVALID_START
        if not self._blocker.point_free(goal):
            return PlanStatus.INVALID_GOAL
        return None

    def plan(self, start: Point, goal: Point, budget_s: float | None = None) -> PlanResult:
        """Shortest free path from ``start`` to ``goal`` (m); see :class:`PlanResult`."""
        t0 = time.perf_counter()
        m = self.obstacle_map
        s_w = as_point(start, "start")
        g_w = as_point(goal, "goal")
        s, g = m.to_local(s_w, "start"), m.to_local(g_w, "goal")
        self._sync()
        deadline = t0 + budget_s if budget_s is not None else float("inf")

        def done(status: PlanStatus, path: tuple[Point, ...] = ()) -> PlanResult:
            length = polyline_length(path) if path else float("inf")  # local: precise
            out = world_path(m, path, s_w, g_w)
            return PlanResult(status, out, length, 0, time.perf_counter() - t0)

        bad = self._validate(s, g)
        if bad is not None:
            return done(bad)
        if time.perf_counter() >= deadline:
            return done(PlanStatus.TIMEOUT)
        if s == g or self._blocker.segment_free(s, g):
            return done(PlanStatus.EXACT, (s, g))
        if self._regions.locate(s) != self._regions.locate(g):
            return done(PlanStatus.NO_PATH)
        si, sd = self._sees(s)
        gi, gd = self._sees(g)
        if time.perf_counter() >= deadline:
            return done(PlanStatus.TIMEOUT)
        n = len(self._vs)
        ns, ng = n, n + 1
        rows = np.concatenate([self._ei, np.full(len(si), ns), np.full(len(gi), ng)])
        cols = np.concatenate([self._ej, si, gi])
        w = np.maximum(np.concatenate([self._ew, sd, gd]), 1e-300)
        graph = coo_matrix((w, (rows, cols)), shape=(n + 2, n + 2)).tocsr()
        dist, pred = dijkstra(graph, directed=False, indices=ns, return_predecessors=True)
        if not np.isfinite(dist[ng]):
            return done(PlanStatus.NO_PATH)
        chain = [ng]
        while chain[-1] != ns:
            chain.append(int(pred[chain[-1]]))
        chain.reverse()
        path = tuple(
            s if k == ns else g if k == ng else (float(self._vs.xy[k, 0]), float(self._vs.xy[k, 1]))
            for k in chain
        )
        if time.perf_counter() >= deadline:
            return done(PlanStatus.TIMEOUT)
        return done(PlanStatus.EXACT, dedup_path(path))

    def lengths(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> npt.NDArray[np.float64]:
        """Matrix ``[i, j]`` of shortest lengths (m); inf where no path or an endpoint is
        not free. One graph holding every endpoint, one multi-source Dijkstra."""
        om = self.obstacle_map
        os_, ds = local_endpoints(om, origins, destinations)
        self._sync()
        out = np.full((len(os_), len(ds)), np.inf)
        if not os_ or not ds:
            return out
        n = len(self._vs)
        pts = os_ + ds
        ok = [self._blocker.point_free(p) for p in pts]
        rows = [self._ei]
        cols = [self._ej]
        ws = [self._ew]
        for k, p in enumerate(pts):
            if not ok[k]:
                continue
            vi, vd = self._sees(p)
            rows.append(np.full(len(vi), n + k))
            cols.append(vi)
            ws.append(vd)
        # direct endpoint-endpoint segments
        live = [k for k in range(len(pts)) if ok[k]]
        if live:
            ka, kb = np.triu_indices(len(live), k=1)
            la = np.asarray(live)[ka]
            lb = np.asarray(live)[kb]
            P = np.asarray(pts, dtype=float)
            free = self._blocker.segments_free(P[la], P[lb])
            la, lb = la[free], lb[free]
            rows.append(n + la)
            cols.append(n + lb)
            ws.append(np.hypot(*(P[lb] - P[la]).T))
        m = n + len(pts)
        graph = coo_matrix(
            (np.maximum(np.concatenate(ws), 1e-300), (np.concatenate(rows), np.concatenate(cols))),
            shape=(m, m),
        ).tocsr()
        src = [n + k for k in range(len(os_)) if ok[k]]
        if src:
            dist = dijkstra(graph, directed=False, indices=src)
            for r, k in enumerate(i for i in range(len(os_)) if ok[i]):
                out[k] = dist[r, n + len(os_) :]
        for k, o in enumerate(os_):
            for j, d in enumerate(ds):
                if o == d and ok[k]:
                    out[k, j] = 0.0
                elif not ok[len(os_) + j]:
                    out[k, j] = np.inf
        return out


PLANNERS.register("visibility_graph")(VisibilityGraphPlanner)
