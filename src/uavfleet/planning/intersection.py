"""The paper's intersection-based planner (§4, Algorithm 1), made exact and incremental.

Lengths in metres, local east-north frame. Obstacles are inflated by the margin and
merged by :class:`~uavfleet.geometry.ObstacleMap`; free means "not deeper than ``tol``
inside an inflated polygon" (see :mod:`uavfleet.planning._common`).

The procedure
-------------
A* over path vertices with ``f = g + h`` (Eqs. 3-4): ``g`` the length flown from the start,
``h`` the straight distance to the goal. Expanding a node ``x``:

1. *DrawLine* (Eq. 2): test the segment ``x → goal``. If it is free, the goal is the only
   successor of ``x``: no path from ``x`` to the goal is shorter than the straight line.
2. Otherwise the line hits an obstacle, and the candidate waypoints are the obstacle
   corners the path can pass on either side. The paper takes the two tangent points of
   the first obstacle hit; here the candidates are **every corner that can follow x on a
   taut path**: convex vertices ``c`` with segment ``x-c`` tangent at both ends, on the
   side that makes the path wrap around ``x``'s obstacle (turn towards it) — a superset of
   the first-hit obstacle's two tangent points, computed with a few numpy operations.
3. Candidates are evaluated **lazily**: they enter the open list with their ``f`` before
   anyone checks that ``x`` sees them; the segment test runs only when a candidate is
   popped (batched with the next few of the same expansion). Only candidates with
   ``f <= L*`` (the optimal length) are ever tested, which is what keeps a query cheap.

Why it is exact
---------------
(a) *The successor sets contain every shortest path.* A shortest path among polygons is a
polyline whose interior vertices are convex obstacle vertices; at each of them the path is
taut (it turns towards the obstacle and both adjacent segments are tangent there, or a
local shortcut would exist), and its last segment reaches the goal. So consecutive
vertices ``v_i, v_{i+1}`` are bitangent and satisfy the turn condition w.r.t. ``v_{i-1}``,
and if ``v_k`` sees the goal the straight segment is the rest of that path (rule 1 only
discards continuations that are not shorter). Concave obstacles, merged margins and holes
need no special case: their convex corners (of the outer ring and of holes) are vertices.
Candidates hidden behind a second obstacle are no longer missed, because candidates are not
restricted to the first obstacle hit.
(b) *Lazy A* is exact.* The heuristic is the Euclidean distance, consistent on any graph
whose edge costs are Euclidean lengths. Entries are popped in non-decreasing ``f``; an entry
``(x → c)`` whose segment is blocked is dropped, a free one closes ``c`` if it is still
open. By consistency, the first free entry popped for ``c`` carries the least ``g`` over all
closed predecessors, exactly as in eager A* over the same (visibility) graph; the first goal
entry popped is therefore optimal. Ties between equal-length predecessors cannot hide a
continuation: a path that is not taut at ``c`` is strictly longer than one that is.
(c) *Connectivity.* A goal in a different free region (inside a pocket the start is not in)
returns NO_PATH before any search; otherwise exhausting the open list proves no path exists.

Incremental repair
------------------
The planner caches, across queries, (i) the bitangent candidate lists of every vertex it
has expanded and (ii) the outcome of every vertex-to-vertex segment test. Vertex ids are
append-only. After ``add_obstacle`` the map re-merges only the touched components; here the
swallowed components' vertices die, the new ones are appended, cached *free* segments are
re-tested against the new polygon only, and cached candidate lists are extended by the new
vertices. After ``remove_obstacle`` cached *blocked* segments that crossed the removed
component are forgotten (they may be free now). Nothing else is recomputed.

Many queries: ``lengths`` answers large matrices on maps up to ``GRAPH_MAX_VERTICES``
live vertices from per-destination Dijkstra trees over the completed visibility graph
(every bitangent pair tested once, then repaired on map changes as above: dead pairs
dropped, free pairs crossing an added polygon blocked, blocked pairs crossing a removed one
re-tested, the new vertices' pairs added on the next call); the trees are cached per
destination until the map changes. Larger maps (or few pairs) keep one lazy A* per pair,
sharing each origin's visible set and the caches above.

Tolerance: the tangency and turn tests use an angular slack of 1e-9 (sine), erring towards
keeping a candidate; validity is decided by the segment test, shared with the oracle.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Polygon

from uavfleet.errors import InputError
from uavfleet.planning._common import (
    ANGLE_EPS,
    Blocker,
    BoolArray,
    EditableMap,
    FloatArray,
    IntArray,
    ObstaclesLike,
    Regions,
    as_obstacle_map,
    as_point,
    convex_vertices,
    dedup_path,
    material_side,
    polyline_length,
    screen,
    tangent_at,
    unit,
    world_path,
)
from uavfleet.planning.base import PLANNERS, PlanResult, PlanStatus
from uavfleet.world import Point

_START = -1
_M = 1 << 31  # pair code: min(u, w) * _M + max(u, w)
_GOAL, _BATCH = 0, 1
_PAIR_BLOCK = 2_000_000  # vertex pairs per numpy block when completing the graph

# ``lengths`` switches from one lazy A* per pair to cached per-destination Dijkstra trees
# over the completed (bitangent) visibility graph when the map has at most this many live
# vertices (measured: completing the graph costs about 0.25 s at 1 800 vertices, 2.2 s at
# 4 500 and ~60 s at 22 000, i.e. 1 000 generated obstacles) ...
GRAPH_MAX_VERTICES = 6_000
# ... and, the first time (while nothing is completed yet), at least this many pairs need
# a search (each lazy A* costs ~0.5 ms on an 80-obstacle map).
GRAPH_MIN_PAIRS = 256


class _Timeout(Exception):
    pass


def _separates(
    dx: FloatArray,
    dy: FloatArray,
    thr: FloatArray,
    upx: FloatArray | float,
    upy: FloatArray | float,
    unx: FloatArray | float,
    uny: FloatArray | float,
) -> BoolArray:
    """Whether lines of direction (dx, dy) (``thr`` = slack x length) separate a vertex's
    two neighbours (unit directions ``up``, ``un``): then they are not tangent there."""
    a1 = dx * upy - dy * upx
    a2 = dx * uny - dy * unx
    return np.asarray(((a1 > thr) & (a2 < -thr)) | ((a1 < -thr) & (a2 > thr)))


def _crossing_xy(geoms: list[object], a: FloatArray, c: FloatArray) -> BoolArray:
    """Which segments ``a[k]-c[k]`` (``(n, 2)`` arrays, m) intersect any of ``geoms``."""
    out = np.zeros(len(a), dtype=bool)
    if not geoms or len(a) == 0:
        return out
    b = np.asarray(shapely.bounds(np.array(geoms, dtype=object)))
    lo, hi = b[:, :2].min(axis=0), b[:, 2:].max(axis=0)
    near = (
        (np.minimum(a[:, 0], c[:, 0]) <= hi[0])
        & (np.maximum(a[:, 0], c[:, 0]) >= lo[0])
        & (np.minimum(a[:, 1], c[:, 1]) <= hi[1])
        & (np.maximum(a[:, 1], c[:, 1]) >= lo[1])
    )
    k = np.nonzero(near)[0]
    if len(k):
        tree = shapely.STRtree(geoms)
        lines = shapely.linestrings(np.stack([a[k], c[k]], axis=1))
        hit = tree.query(lines, predicate="intersects")[0]
        out[k[hit]] = True
    return out


_TOPK = 8  # candidates segment-tested per open row and round in _via_trees_many


@dataclass
class _TreeJob:
    """One point's lazy minimum over its visible vertices (``_via_trees_many``)."""

    p: FloatArray
    cand: IntArray  # the vertices p sees (tangent test passed)
    val: FloatArray  # rows x candidates: |p - v| + tree[row, v]; inf once v is blocked
    state: npt.NDArray[np.int8]  # per candidate: 0 untested, 1 free, -1 blocked
    rows: IntArray  # rows still open
    out: FloatArray  # the answer per row


@dataclass
class _StartCache:
    xy: FloatArray
    cand: IntArray
    vis: dict[int, bool]


class _Batch:
    """The candidates of one expansion, sorted by f; ``k`` is the next one to pop."""

    __slots__ = ("f", "ids", "k", "kind", "u")

    def __init__(self, u: int, ids: IntArray, f: FloatArray, kind: int) -> None:
        self.u, self.ids, self.f, self.k, self.kind = u, ids, f, 0, kind


class IntersectionPlanner(EditableMap):
    """Exact, lazy, intersection-driven shortest paths (m) among ``obstacles`` inflated by
    ``margin`` (m), with cheap map changes (see the module doc).

    ``obstacles``: polygons as ``[(x, y), ...]`` or shapely Polygons, a mapping id → polygon,
    or an :class:`~uavfleet.geometry.ObstacleMap` (used as is, with its own margin).
    ``lookahead``: how many pending candidates of one expansion are segment-tested together.
    """

    name = "intersection"

    def __init__(
        self,
        obstacles: ObstaclesLike = (),
        margin: float = 2.0,
        lookahead: int = 8,
        *,
        graph_max_vertices: int = GRAPH_MAX_VERTICES,
        graph_min_pairs: int = GRAPH_MIN_PAIRS,
    ) -> None:
        self.obstacle_map = as_obstacle_map(obstacles, margin)
        self.lookahead = max(1, int(lookahead))
        self.graph_max_vertices = int(graph_max_vertices)
        self.graph_min_pairs = int(graph_min_pairs)
        # the completed visibility graph (see ``lengths``): bitangent pairs hi > lo among
        # the vertex ids below ``_g_n``, whether each is free; trees per destination point
        self._g_active = False
        self._lazy_pairs = 0  # pairs answered by per-pair A* in lengths(), over all calls
        self._g_n = 0
        self._g_hi: IntArray = np.zeros(0, dtype=np.int64)
        self._g_lo: IntArray = np.zeros(0, dtype=np.int64)
        self._g_free: BoolArray = np.zeros(0, dtype=bool)
        self._g_csr: csr_matrix | None = None
        self._trees: dict[Point, FloatArray] = {}
        # per destination point: its tangent candidates (vertex ids) and which it sees,
        # repaired on map changes like the graph (see ``_repair_point_vis``)
        self._pvis: dict[Point, tuple[IntArray, BoolArray]] = {}
        self._blocker = Blocker(self.obstacle_map.tol)
        self._xy: FloatArray = np.zeros((0, 2))
        self._up: FloatArray = np.zeros((0, 2))
        self._un: FloatArray = np.zeros((0, 2))
        self._alive: BoolArray = np.zeros(0, dtype=bool)
        self._cols: tuple[FloatArray, ...] = ()
        self._comps: dict[int, tuple[Polygon, IntArray]] = {}
        self._vis_yes: set[int] = set()
        self._vis_no: set[int] = set()
        self._cands: dict[int, IntArray] = {}
        self._regions = Regions()
        self._version = -1
        self._sync()

    # -- keeping up with the map ----------------------------------------------------------
    def _sync(self) -> None:
        m = self.obstacle_map
        if m.version == self._version:
            return
        polys = list(m.local_polygons)
        current = {id(p): p for p in polys}
        removed: list[Polygon] = []
        for key in list(self._comps):
            poly, ids = self._comps[key]
            if current.get(key) is not poly:
                self._alive[ids] = False
                removed.append(poly)
                del self._comps[key]
        added = [p for p in polys if id(p) not in self._comps]
        first_new = len(self._xy)
        xs, ups, uns = [self._xy], [self._up], [self._un]
        n = first_new
        for p in added:
            vs = convex_vertices(p, 0)
            self._comps[id(p)] = (p, np.arange(n, n + len(vs), dtype=np.int64))
            n += len(vs)
            xs.append(vs.xy)
            ups.append(vs.up)
            uns.append(vs.un)
        self._xy = np.concatenate(xs)
        self._up = np.concatenate(ups)
        self._un = np.concatenate(uns)
        self._alive = np.concatenate([self._alive, np.ones(n - first_new, dtype=bool)])
        self._cols = tuple(np.ascontiguousarray(a) for a in (*self._xy.T, *self._up.T, *self._un.T))
        self._blocker.rebuild(polys)
        self._regions = Regions.of(polys)
        if self._version >= 0:
            shrunk = [self._blocker.shrunk(p) for p in added]
            self._repair(removed, shrunk, first_new)
            self._repair_point_vis(removed, shrunk, first_new)
            if self._g_active:
                self._repair_graph(removed, shrunk)
        self._version = m.version

    def _pair_arrays(self, codes: set[int]) -> tuple[IntArray, IntArray, IntArray]:
        c = np.fromiter(codes, dtype=np.int64, count=len(codes))
        return c, c // _M, c % _M

    def _crossing(self, geoms: list[object], u: IntArray, w: IntArray) -> BoolArray:
        """Which segments ``xy[u]-xy[w]`` intersect any of ``geoms``."""
        return _crossing_xy(geoms, self._xy[u], self._xy[w])

    def _repair(self, removed: list[Polygon], added: list[object], first_new: int) -> None:
        alive = self._alive
        if self._vis_yes:
            c, u, w = self._pair_arrays(self._vis_yes)
            live = alive[u] & alive[w]
            now_blocked = np.zeros(len(c), dtype=bool)
            now_blocked[live] = self._crossing(added, u[live], w[live])
            self._vis_yes = set(c[live & ~now_blocked].tolist())
            self._vis_no.update(c[live & now_blocked].tolist())
        if self._vis_no:
            c, u, w = self._pair_arrays(self._vis_no)
            live = alive[u] & alive[w]
            maybe_free = np.zeros(len(c), dtype=bool)
            maybe_free[live] = self._crossing(list(removed), u[live], w[live])
            self._vis_no = set(c[live & ~maybe_free].tolist())
        new = np.arange(first_new, len(self._xy), dtype=np.int64)
        keys = [k for k in self._cands if alive[k]]
        self._cands = {k: v[alive[v]] for k, v in ((k, self._cands[k]) for k in keys)}
        if len(new) and keys:
            ks = np.asarray(keys, dtype=np.int64)
            d = self._xy[new][None, :, :] - self._xy[ks][:, None, :]
            dx, dy, length = unit(d)
            ok = tangent_at(dx, dy, self._up[ks][:, None, :], self._un[ks][:, None, :])
            ok &= tangent_at(dx, dy, self._up[new][None, :, :], self._un[new][None, :, :])
            ok &= length > 0
            for r, k in enumerate(keys):
                extra = new[ok[r]]
                if len(extra):
                    self._cands[k] = np.concatenate([self._cands[k], extra])

    # -- the completed visibility graph (many-to-many lengths) ----------------------------
    def _repair_graph(self, removed: list[Polygon], added: list[object]) -> None:
        """Keep the completed graph exact after a map change: pairs with a dead end go,
        free pairs crossing an added polygon become blocked, blocked pairs crossing a
        removed one are tested again. Pairs of the new vertices wait for the next
        :meth:`_complete_graph`. The trees are dropped (distances changed)."""
        alive = self._alive
        live = alive[self._g_hi] & alive[self._g_lo]
        hi, lo, free = self._g_hi[live], self._g_lo[live], self._g_free[live]
        fr = np.nonzero(free)[0]
        free[fr[self._crossing(added, hi[fr], lo[fr])]] = False
        bl = np.nonzero(~free)[0]
        k = bl[self._crossing(list(removed), hi[bl], lo[bl])]
        if len(k):
            free[k] = self._blocker.segments_free(self._xy[hi[k]], self._xy[lo[k]])
        self._g_hi, self._g_lo, self._g_free = hi, lo, free
        self._g_csr = None
        self._trees.clear()

    def _complete_graph(self) -> None:
        """Add every bitangent pair of the live vertices not covered yet (ids >= ``_g_n``)
        with its segment test, vectorised; the graph then holds all visibility edges
        that can lie on a shortest path (the reduced visibility graph)."""
        self._g_active = True
        n_all = len(self._xy)
        if self._g_n == n_all:
            return
        new = np.nonzero(self._alive[self._g_n :])[0].astype(np.int64) + self._g_n
        live = np.nonzero(self._alive)[0].astype(np.int64)
        X, Y, upx, upy, unx, uny = self._cols
        his: list[IntArray] = []
        los: list[IntArray] = []
        step = max(1, _PAIR_BLOCK // max(len(live), 1))
        for a in range(0, len(new), step):
            rows = new[a : a + step]
            # each unordered pair once (lo < hi): only columns below the block's last row
            cols = live[: int(np.searchsorted(live, rows[-1]))]
            dx = X[cols][None, :] - X[rows][:, None]
            dy = Y[cols][None, :] - Y[rows][:, None]
            thr = ANGLE_EPS * np.sqrt(dx * dx + dy * dy)
            # tangent at the row vertex, then at the survivors. Coincident vertices (zero
            # length) stay: a free zero-length edge.
            ok = cols[None, :] < rows[:, None]
            ok &= ~_separates(
                dx,
                dy,
                thr,
                upx[rows][:, None],
                upy[rows][:, None],
                unx[rows][:, None],
                uny[rows][:, None],
            )
            r, c = np.nonzero(ok)
            w = cols[c]
            keep = ~_separates(dx[r, c], dy[r, c], thr[r, c], upx[w], upy[w], unx[w], uny[w])
            his.append(rows[r[keep]])
            los.append(w[keep])
        hi = np.concatenate([self._g_hi, *his])
        lo = np.concatenate([self._g_lo, *los])
        fresh_hi = np.concatenate(his) if his else np.zeros(0, dtype=np.int64)
        fresh_lo = np.concatenate(los) if los else np.zeros(0, dtype=np.int64)
        fresh = self._blocker.segments_free(self._xy[fresh_hi], self._xy[fresh_lo])
        self._g_hi, self._g_lo = hi, lo
        self._g_free = np.concatenate([self._g_free, fresh])
        self._g_n = n_all
        self._g_csr = None
        self._trees.clear()

    def _graph_edges(self) -> tuple[IntArray, IntArray, FloatArray]:
        """Free edges of the completed graph, both directions, with lengths (m)."""
        hi, lo = self._g_hi[self._g_free], self._g_lo[self._g_free]
        w = np.maximum(np.hypot(*(self._xy[hi] - self._xy[lo]).T), 1e-300)
        return np.concatenate([hi, lo]), np.concatenate([lo, hi]), np.concatenate([w, w])

    def _visible_vertices(self, p: FloatArray) -> tuple[IntArray, FloatArray]:
        """Live vertices the free point ``p`` sees along a segment tangent at the vertex,
        and their distances (m). Cached per point (see ``_repair_point_vis``)."""
        key = (float(p[0]), float(p[1]))
        hit = self._pvis.get(key)
        if hit is None:
            cand = self._seen_from_point(p)
            free = self._blocker.segments_free(np.broadcast_to(p, (len(cand), 2)), self._xy[cand])
            hit = (cand, free)
            self._pvis[key] = hit
        cand, free = hit
        ids = cand[free]
        return ids, np.hypot(*(self._xy[ids] - p).T)

    def _repair_point_vis(
        self, removed: list[Polygon], added: list[object], first_new: int
    ) -> None:
        """Keep the per-point visible sets exact after a map change, all points together:
        dead candidates go, free segments crossing an added polygon become blocked, blocked
        ones crossing a removed polygon are tested again, and the new vertices tangent from
        the point are tested and appended."""
        if not self._pvis:
            return
        keys = list(self._pvis)
        alive = self._alive
        cands, frees, owner = [], [], []
        for k, key in enumerate(keys):
            cand, free = self._pvis[key]
            live = alive[cand]
            cands.append(cand[live])
            frees.append(free[live])
            owner.append(np.full(int(live.sum()), k, dtype=np.int64))
        cand = np.concatenate(cands)
        free = np.concatenate(frees)
        who = np.concatenate(owner)
        pts = np.asarray(keys, dtype=float)
        a, c = pts[who], self._xy[cand]
        fr = np.nonzero(free)[0]
        free[fr[_crossing_xy(added, a[fr], c[fr])]] = False
        bl = np.nonzero(~free)[0]
        k2 = bl[_crossing_xy(list(removed), a[bl], c[bl])]
        if len(k2):
            free[k2] = self._blocker.segments_free(a[k2], c[k2])
        # the new vertices each point sees along a tangent segment
        new = np.arange(first_new, len(self._xy), dtype=np.int64)
        new = new[alive[new]]
        ncand = np.zeros(0, dtype=np.int64)
        nwho = np.zeros(0, dtype=np.int64)
        if len(new):
            X, Y, upx, upy, unx, uny = (col[new] for col in self._cols)
            dx = X[None, :] - pts[:, 0:1]
            dy = Y[None, :] - pts[:, 1:2]
            thr = ANGLE_EPS * np.sqrt(dx * dx + dy * dy)
            ok = ~_separates(dx, dy, thr, upx, upy, unx, uny)
            r, q = np.nonzero(ok)
            nwho, ncand = r.astype(np.int64), new[q]
        nfree = self._blocker.segments_free(pts[nwho], self._xy[ncand])
        cand = np.concatenate([cand, ncand])
        free = np.concatenate([free, nfree])
        who = np.concatenate([who, nwho])
        order = np.argsort(who, kind="stable")
        cand, free, who = cand[order], free[order], who[order]
        cuts = np.searchsorted(who, np.arange(len(keys) + 1))
        self._pvis = {
            key: (cand[cuts[k] : cuts[k + 1]], free[cuts[k] : cuts[k + 1]])
            for k, key in enumerate(keys)
        }

    def _trim_point_vis(self, keep: list[Point]) -> None:
        """Bound the per-point cache: once it holds far more points than the last call
        asked for, forget the points that call did not use."""
        if len(self._pvis) > 4 * max(len(keep), 256):
            wanted = set(keep)
            self._pvis = {k: v for k, v in self._pvis.items() if k in wanted}

    def _trees_for(self, points: list[Point]) -> FloatArray:
        """Rows ``[k, v]``: shortest length (m) from vertex ``v`` to ``points[k]`` over the
        completed graph (inf if unreachable). Computed by one multi-source Dijkstra for
        the points without a cached tree; cached until the map changes."""
        n = len(self._xy)
        missing = [p for p in dict.fromkeys(points) if p not in self._trees]
        if missing:
            r0, c0, w0 = self._graph_edges()
            rows, cols, ws = [r0], [c0], [w0]
            for k, p in enumerate(missing):
                ids, dist = self._visible_vertices(np.asarray(p, dtype=float))
                rows.append(np.full(len(ids), n + k, dtype=np.int64))
                cols.append(ids)
                ws.append(np.maximum(dist, 1e-300))
            m = n + len(missing)
            graph = coo_matrix(
                (np.concatenate(ws), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m)
            ).tocsr()
            # directed: edges leave a destination node but never enter one, so no tree
            # runs through another destination
            dist = np.atleast_2d(dijkstra(graph, directed=True, indices=np.arange(n, m)))
            for k, p in enumerate(missing):
                self._trees[p] = np.ascontiguousarray(dist[k, :n])
        return np.stack([self._trees[p] for p in points]) if points else np.zeros((0, n))

    def _via_trees_many(
        self, points: Sequence[FloatArray], trees: FloatArray, rows: Sequence[IntArray]
    ) -> list[FloatArray]:
        """For each free point ``p`` and its rows ``r`` of ``trees``: ``min over the
        vertices v that p sees of |p - v| + trees[r[k], v]`` for every k (m), gathering
        only the columns of the vertices p sees. Lazy: each round takes every
        row's best candidate not known to be blocked and segment-tests the untested ones,
        those of all the points together in one call; a row is done when its best candidate
        is visible (every better one was tested blocked), so only a few segments near the
        optimum are ever tested."""
        outs = [np.full(len(r), np.inf) for r in rows]
        jobs: list[_TreeJob] = []
        for p, r, out in zip(points, rows, outs, strict=True):
            cand = self._seen_from_point(p)
            if len(cand) == 0 or len(r) == 0:
                continue
            val = trees[np.ix_(r, cand)] + np.hypot(*(self._xy[cand] - p).T)[None, :]
            state = np.zeros(len(cand), dtype=np.int8)
            jobs.append(_TreeJob(p, cand, val, state, np.arange(len(r)), out))
        while jobs:
            batch: list[tuple[_TreeJob, IntArray]] = []
            for job in jobs:
                sub = job.val if len(job.rows) == len(job.val) else job.val[job.rows]
                best = np.argmin(sub, axis=1)
                bval = sub[np.arange(len(job.rows)), best]
                fin = np.isfinite(bval)
                rows, best, bval = job.rows[fin], best[fin], bval[fin]
                done = job.state[best] == 1
                job.out[rows[done]] = bval[done]
                job.rows = rows[~done]
                if not len(job.rows):
                    continue
                # each open row's TOPK best candidates (its best among them, untested)
                rem = sub[fin][~done]
                if rem.shape[1] > _TOPK:
                    top = np.argpartition(rem, _TOPK - 1, axis=1)[:, :_TOPK]
                    picks = top[np.isfinite(np.take_along_axis(rem, top, axis=1))]
                else:
                    picks = np.nonzero(np.isfinite(rem).any(axis=0))[0]
                test = np.unique(picks)
                batch.append((job, test[job.state[test] == 0]))
            if not batch:
                break
            free = self._blocker.segments_free(
                np.concatenate([np.broadcast_to(job.p, (len(test), 2)) for job, test in batch]),
                np.concatenate([self._xy[job.cand[test]] for job, test in batch]),
            )
            at = 0
            for job, test in batch:
                f = free[at : at + len(test)]
                at += len(test)
                job.state[test] = np.where(f, 1, -1)
                job.val[:, test[~f]] = np.inf
            jobs = [job for job, _ in batch]
        return outs

    def _use_graph(self, pairs: int) -> bool:
        """Trees for ``pairs`` searched pairs instead of one lazy A* each (module doc):
        once the pairs searched so far, these included, reach ``graph_min_pairs`` (a
        mission asks for a few dozen at every event, and the graph, once completed, is
        kept across them)."""
        if int(self._alive.sum()) > self.graph_max_vertices:
            return False
        return self._g_active or self._lazy_pairs + pairs >= self.graph_min_pairs

    # -- geometry helpers -----------------------------------------------------------------
    def _candidates(self, x: int) -> IntArray:
        """Vertices bitangent with vertex ``x`` (cached until the map changes)."""
        hit = self._cands.get(x)
        if hit is None:
            X, Y, upx, upy, unx, uny = self._cols
            dx, dy = X - X[x], Y - Y[x]
            thr = ANGLE_EPS * np.sqrt(dx * dx + dy * dy)
            # tangent at x (cheap, x's neighbours fixed), then at the survivors
            ok = ~_separates(dx, dy, thr, upx[x], upy[x], unx[x], uny[x])
            ok &= self._alive & (thr > 0)
            idx = np.nonzero(ok)[0]
            dx, dy, thr = dx[idx], dy[idx], thr[idx]
            keep = ~_separates(dx, dy, thr, upx[idx], upy[idx], unx[idx], uny[idx])
            hit = idx[keep].astype(np.int64)
            self._cands[x] = hit
        return hit

    def _seen_from_point(self, p: FloatArray) -> IntArray:
        """Live vertices whose segment to the free point ``p`` is tangent at the vertex."""
        X, Y, upx, upy, unx, uny = self._cols
        dx, dy = X - p[0], Y - p[1]
        thr = ANGLE_EPS * np.sqrt(dx * dx + dy * dy)
        ok = ~_separates(dx, dy, thr, upx, upy, unx, uny) & self._alive
        return np.nonzero(ok)[0].astype(np.int64)

    def _vertex_vis(self, u: int, ws: list[int]) -> list[bool]:
        """Segment tests vertex ``u`` → each of ``ws``, through the cross-query cache."""
        codes = [min(u, w) * _M + max(u, w) for w in ws]
        unknown = [
            i for i, c in enumerate(codes) if c not in self._vis_yes and c not in self._vis_no
        ]
        if unknown:
            tgt = self._xy[[ws[i] for i in unknown]]
            free = self._blocker.segments_free(np.broadcast_to(self._xy[u], tgt.shape), tgt)
            for i, f in zip(unknown, free.tolist(), strict=True):
                (self._vis_yes if f else self._vis_no).add(codes[i])
        return [c in self._vis_yes for c in codes]

    # -- the search -----------------------------------------------------------------------
    def _start_cache(self, s: Point) -> _StartCache:
        """What a start point sees: its tangent candidates and their segment tests so far
        (shared by every query from the same point)."""
        sp = np.asarray(s, dtype=float)
        cand = self._seen_from_point(sp)
        if len(cand):
            cand = cand[np.any(self._xy[cand] != sp, axis=1)]
        return _StartCache(sp, cand, {})

    def _search(self, start: _StartCache, goal: Point, deadline: float) -> tuple[float, int, int]:
        """Lazy A* from ``start`` to ``goal`` (see the module doc). Returns the length (inf
        if none), the last vertex before the goal and the number of closed vertices; the
        parent map is left in ``self._last_parent``."""
        xy = self._xy
        sp = start.xy
        gp = np.asarray(goal, dtype=float)
        closed = np.zeros(len(xy), dtype=bool)
        gcost: dict[int, float] = {_START: 0.0}
        parent: dict[int, int] = {_START: _START}
        self._last_parent = parent
        heap: list[tuple[float, int, int, int]] = []
        batches: list[_Batch] = []
        start_vis = start.vis
        seq = 0
        ub = np.inf

        def pos(node: int) -> FloatArray:
            return sp if node == _START else xy[node]

        def expand(x: int) -> None:
            nonlocal ub, seq
            px = pos(x)
            gx = gcost[x]
            # DrawLine (Eq. 2): a free line to the goal is the only continuation worth having
            if self._blocker.segment_free((float(px[0]), float(px[1])), goal):
                fg = gx + float(np.hypot(*(gp - px)))
                if fg < ub:
                    ub = fg
                    heapq.heappush(heap, (fg, seq, _GOAL, x))
                    seq += 1
                return
            if x == _START:
                cand = start.cand
            else:
                cand = self._candidates(x)
                cand = cand[~closed[cand]]
                if len(cand):
                    d = px - pos(parent[x])
                    norm = float(np.hypot(d[0], d[1]))
                    if norm > 0:
                        side = material_side(d[0] / norm, d[1] / norm, self._up[x], self._un[x])
                        if side != 0.0:
                            cx, cy, _ = unit(xy[cand] - px)
                            turn = (d[0] * cy - d[1] * cx) / norm * side
                            cand = cand[turn >= -ANGLE_EPS]
            if len(cand) == 0:
                return
            q = xy[cand]
            f = gx + np.hypot(*(q - px).T) + np.hypot(*(q - gp).T)  # Eq. 4: g + h
            keep = f < ub
            cand, f = cand[keep], f[keep]
            if len(cand) == 0:
                return
            order = np.argsort(f, kind="stable")
            batches.append(_Batch(x, cand[order], f[order], _BATCH))
            heapq.heappush(heap, (float(f[order[0]]), seq, _BATCH, len(batches) - 1))
            seq += 1

        def visible(u: int, ids: IntArray, k: int) -> bool:
            """Segment test u → ids[k], batched with the next few open candidates."""
            w = int(ids[k])
            more = [w] + [int(v) for v in ids[k + 1 : k + self.lookahead] if not closed[v]]
            if u == _START:
                if w not in start_vis:
                    fresh = [v for v in more if v not in start_vis]
                    pts = xy[fresh]
                    free = self._blocker.segments_free(np.broadcast_to(sp, pts.shape), pts)
                    start_vis.update(zip(fresh, free.tolist(), strict=True))
                return start_vis[w]
            return self._vertex_vis(u, more)[0]

        expand(_START)
        pops = 0
        n_closed = 0
        while heap:
            pops += 1
            if pops % 64 == 0 and time.perf_counter() >= deadline:
                raise _Timeout
            f, _, kind, payload = heapq.heappop(heap)
            if kind == _GOAL:
                return f, payload, n_closed
            b = batches[payload]
            u, ids, fs, k = b.u, b.ids, b.f, b.k
            b.k = k + 1
            if k + 1 < len(ids):
                heapq.heappush(heap, (float(fs[k + 1]), seq, _BATCH, payload))
                seq += 1
            w = int(ids[k])
            if closed[w] or not visible(u, ids, k):
                continue
            closed[w] = True
            n_closed += 1
            gcost[w] = gcost[u] + float(np.hypot(*(xy[w] - pos(u))))
            parent[w] = u
            expand(w)
        return np.inf, _START, n_closed

    def _path(self, s: Point, g: Point, last: int) -> tuple[Point, ...]:
        parent = self._last_parent
        chain = []
        node = last
        while node != _START:
            chain.append(node)
            node = parent[node]
        chain.reverse()
        mid = [(float(self._xy[k, 0]), float(self._xy[k, 1])) for k in chain]
        return dedup_path((s, *mid, g))

    # -- public queries -------------------------------------------------------------------
    def plan(self, start: Point, goal: Point, budget_s: float | None = None) -> PlanResult:
        """Shortest free path from ``start`` to ``goal`` (m); TIMEOUT once ``budget_s``
        (s) is spent. See :class:`~uavfleet.planning.base.PlanResult`."""
        t0 = time.perf_counter()
        m = self.obstacle_map
        s_w = as_point(start, "start")
        g_w = as_point(goal, "goal")
        if budget_s is not None and not budget_s == budget_s:  # NaN
            raise InputError("budget_s: must be a number of seconds, got NaN")
        s, g = m.to_local(s_w, "start"), m.to_local(g_w, "goal")
        self._sync()
        deadline = t0 + budget_s if budget_s is not None else float("inf")

        def done(status: PlanStatus, path: tuple[Point, ...] = (), n: int = 0) -> PlanResult:
            length = polyline_length(path) if path else float("inf")  # local: precise
            out = world_path(m, path, s_w, g_w)
            return PlanResult(status, out, length, n, time.perf_counter() - t0)

        early = screen(self._blocker, self._regions, s, g, deadline)
        if early is not None:
            return done(*early)
        try:
            dist, last, n = self._search(self._start_cache(s), g, deadline)
        except _Timeout:
            return done(PlanStatus.TIMEOUT)
        if not np.isfinite(dist):
            return done(PlanStatus.NO_PATH, n=n)
        return done(PlanStatus.EXACT, self._path(s, g, last), n)

    def lengths(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> npt.NDArray[np.float64]:
        """Matrix ``[i, j]`` of shortest lengths (m) origin i → destination j; inf where
        there is no path or an endpoint is not free.

        Shared work: endpoint and region checks once per point and the straight lines of
        each origin in one vectorised test. The pairs whose straight line is blocked are
        then answered in one of two exact ways:

        * *trees* (maps of at most ``graph_max_vertices`` live vertices, once at least
          ``graph_min_pairs`` pairs needed a search, over all calls so far): the
          visibility graph is completed (every bitangent vertex pair tested, vectorised;
          kept and repaired on map changes like the other caches), each destination gets
          a reverse Dijkstra tree over it (cached per destination point until the map
          changes, so tasks that persist across events reuse theirs), and each origin
          costs ``min over the vertices v it sees of |o - v| + tree_j(v)``, one visibility
          test per origin and a numpy minimum per row;
        * *per pair* (large maps, where the full graph is too costly, or few pairs): the
          lazy A* of :meth:`plan`, sharing each origin's visible set and the cross-query
          caches; it tests only candidates inside the pair's ellipse ``f <= L*``."""
        m = self.obstacle_map
        os_ = [
            m.to_local(as_point(p, f"origins[{k}]"), f"origins[{k}]") for k, p in enumerate(origins)
        ]
        ds = [
            m.to_local(as_point(p, f"destinations[{k}]"), f"destinations[{k}]")
            for k, p in enumerate(destinations)
        ]
        self._sync()
        out = np.full((len(os_), len(ds)), np.inf)
        if not os_ or not ds:
            return out
        d_ok = np.array([self._blocker.point_free(d) for d in ds], dtype=bool)
        d_reg = np.array([self._regions.locate(d) for d in ds])
        dxy = np.asarray(ds, dtype=float)
        # the straight lines of every origin, in one segment test
        wants: list[tuple[int, IntArray]] = []
        for i, o in enumerate(os_):
            if not self._blocker.point_free(o):
                continue
            want = np.nonzero(d_ok & (d_reg == self._regions.locate(o)))[0]
            if len(want):
                wants.append((i, want))
        if not wants:
            return out
        oxy = np.asarray(os_, dtype=float)
        starts = np.concatenate([np.broadcast_to(oxy[i], (len(w), 2)) for i, w in wants])
        ends = np.concatenate([dxy[w] for _, w in wants])
        free_all = self._blocker.segments_free(starts, ends)
        todo: list[tuple[int, IntArray]] = []
        at = 0
        for i, want in wants:
            direct = free_all[at : at + len(want)]
            at += len(want)
            out[i, want[direct]] = np.hypot(*(dxy[want[direct]] - oxy[i]).T)
            rest = want[~direct]
            if len(rest):
                todo.append((i, rest))
        if not todo:
            return out
        if self._use_graph(sum(len(r) for _, r in todo)):
            self._complete_graph()
            cols = sorted({int(j) for _, r in todo for j in r.tolist()})
            trees = self._trees_for([ds[j] for j in cols])
            self._trim_point_vis([ds[j] for j in cols])
            row_of = np.full(len(ds), -1, dtype=np.int64)
            row_of[cols] = np.arange(len(cols))
            got = self._via_trees_many(
                [oxy[i] for i, _ in todo], trees, [row_of[rest] for _, rest in todo]
            )
            for (i, rest), row in zip(todo, got, strict=True):
                out[i, rest] = row
            return out
        self._lazy_pairs += sum(len(r) for _, r in todo)
        for i, rest in todo:
            sc = self._start_cache(os_[i])
            for j in rest.tolist():
                out[i, j] = self._search(sc, ds[j], float("inf"))[0]
        return out


PLANNERS.register("intersection")(IntersectionPlanner)
