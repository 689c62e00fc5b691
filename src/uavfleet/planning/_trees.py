"""The intersection planner's many-query mechanism: the completed visibility graph with
Dijkstra trees per destination, behind :meth:`IntersectionPlanner.lengths`.

See :mod:`uavfleet.planning.intersection` for when it is used. Lengths in metres, the
obstacle map's local frame. The graph holds every bitangent pair of live corners with its
segment test (the reduced visibility graph); corner ids are append-only (see
:mod:`uavfleet.planning._corners`), so after a map change the graph and the per-point
visible sets are repaired, not rebuilt: dead pairs dropped, free pairs crossing an added
polygon blocked, blocked pairs crossing a removed one re-tested, the new corners' pairs
added on the next :meth:`CompletedGraph.complete`. Trees are cached per destination point
and survive map changes that free no segment (a pop-up joining the map): a vertex whose
tree path is intact keeps its value, the others are searched again from the intact ones,
and the new corners' edges are inserted with their improvements spread (see
:meth:`CompletedGraph._refresh`); a change that frees a segment drops them.

One module of ~500 lines on purpose: the graph, the per-point visible sets, the trees and
their repair share one set of caches keyed by corner id, and every map change must repair
all of them consistently in one place; the compiled loops they call are in
:mod:`uavfleet.planning._kernel`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Polygon

from uavfleet.planning import _kernel as kern
from uavfleet.planning._common import ANGLE_EPS, BoolArray, FloatArray, IntArray
from uavfleet.planning._corners import Corners
from uavfleet.world import Point

_PAIR_BLOCK = 2_000_000  # vertex pairs per numpy block when completing the graph
_KEY = 1 << 31  # a pair hi > lo of vertex ids as the key hi * _KEY + lo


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


class CompletedGraph:
    """The completed (reduced) visibility graph over ``corners`` and the Dijkstra trees
    of the destinations asked so far (module doc)."""

    def __init__(self, corners: Corners) -> None:
        self.c = corners
        self.active = False  # used by ``lengths`` (then kept and used from then on)
        self.built = False  # completed at least once (then kept and repaired)
        # bitangent pairs hi > lo among the corner ids below ``_g_n``, whether each is free
        self._g_n = 0
        self._g_hi: IntArray = np.zeros(0, dtype=np.int64)
        self._g_lo: IntArray = np.zeros(0, dtype=np.int64)
        self._g_free: BoolArray = np.zeros(0, dtype=bool)
        self._trees: dict[Point, FloatArray] = {}
        # per tree: each vertex's next vertex towards the point (-1 the point, -2 none)
        self._pred: dict[Point, IntArray] = {}
        # after map changes that only took free space away: the trees are kept and
        # repaired on the next use (``_refresh``); the pairs that went free -> blocked
        self._stale = False
        self._cut: list[IntArray] = []
        # per destination point: its tangent candidates (corner ids) and which it sees
        self._pvis: dict[Point, tuple[IntArray, BoolArray]] = {}
        # the free edges as CSR (indptr, indices, lengths) over ``n`` vertices, until the
        # graph changes
        self._csr: tuple[int, IntArray, IntArray, FloatArray] | None = None
        # per origin point: the corners it sees along a tangent and their distances
        # (:meth:`_seen_from`), until the corners change
        self._seen: dict[Point, tuple[IntArray, FloatArray]] = {}
        # every kept tree as one row of a table, and each tree's row (:meth:`tree_table`),
        # until a tree is added, repaired or dropped
        self._table: tuple[FloatArray, dict[Point, int]] | None = None
        kern.warm_up()

    def _crossing(self, geoms: list[object], u: IntArray, w: IntArray) -> BoolArray:
        """Which segments ``xy[u]-xy[w]`` intersect any of ``geoms``."""
        return _crossing_xy(geoms, self.c.xy[u], self.c.xy[w])

    def repair(self, removed: list[Polygon], added: list[object], first_new: int) -> None:
        """Follow a map change (module doc); ``added`` are the eroded new polygons.

        When no segment between old vertices (or from a cached point) went from
        blocked to free, as when a pop-up joins the map, merged with others or not, every
        old edge left was an edge before: the trees are kept and repaired on their next
        use (:meth:`_refresh`); otherwise (a removal) they are dropped."""
        self._seen.clear()
        freed = self._repair_point_vis(removed, added, first_new)
        if self.built:
            freed |= self._repair_graph(removed, added)
        if freed:
            self._drop_trees()
        elif self._trees:
            self._stale = True
        else:
            self._cut.clear()

    def _drop_trees(self) -> None:
        self._table = None
        self._trees.clear()
        self._pred.clear()
        self._stale = False
        self._cut.clear()

    def _repair_graph(self, removed: list[Polygon], added: list[object]) -> bool:
        """Keep the completed graph exact after a map change: pairs with a dead end go,
        free pairs crossing an added polygon become blocked (recorded for the trees'
        repair), blocked pairs crossing a removed one are tested again. Pairs of the new
        vertices wait for the next :meth:`complete`. Returns whether a pair went from
        blocked to free."""
        alive = self.c.alive
        live = alive[self._g_hi] & alive[self._g_lo]
        hi, lo, free = self._g_hi[live], self._g_lo[live], self._g_free[live]
        fr = np.nonzero(free)[0]
        cut = fr[self._crossing(added, hi[fr], lo[fr])]
        free[cut] = False
        self._cut.append(hi[cut] * _KEY + lo[cut])
        bl = np.nonzero(~free)[0]
        k = bl[self._crossing(list(removed), hi[bl], lo[bl])]
        freed = False
        if len(k):
            again = self.c.grid.free(self.c.xy[hi[k]], self.c.xy[lo[k]])
            free[k] = again
            freed = bool(again.any())
        self._g_hi, self._g_lo, self._g_free = hi, lo, free
        self._csr = None
        return freed

    def complete(self, activate: bool = True) -> None:
        """Add every bitangent pair of the live vertices not covered yet (ids >= ``_g_n``)
        with its segment test, vectorised; the graph then holds all visibility edges
        that can lie on a shortest path (the reduced visibility graph). ``activate``:
        ``lengths`` uses it from now on (else it is only built ahead, see
        :meth:`IntersectionPlanner.prepare`)."""
        self.active = self.active or activate
        self.built = True
        n_all = len(self.c.xy)
        if self._g_n == n_all:
            return
        new = np.nonzero(self.c.alive[self._g_n :])[0].astype(np.int64) + self._g_n
        live = np.nonzero(self.c.alive)[0].astype(np.int64)
        X, Y, upx, upy, unx, uny = self.c.cols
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
        fresh = self.c.grid.free(self.c.xy[fresh_hi], self.c.xy[fresh_lo])
        self._g_hi, self._g_lo = hi, lo
        self._g_free = np.concatenate([self._g_free, fresh])
        self._g_n = n_all
        self._csr = None
        if self._trees:
            self._stale = True  # new vertices: the trees learn their values on next use

    def _graph_edges(self) -> tuple[IntArray, IntArray, FloatArray]:
        """Free edges of the completed graph, both directions, with lengths (m)."""
        hi, lo = self._g_hi[self._g_free], self._g_lo[self._g_free]
        w = np.maximum(np.hypot(*(self.c.xy[hi] - self.c.xy[lo]).T), 1e-300)
        return np.concatenate([hi, lo]), np.concatenate([lo, hi]), np.concatenate([w, w])

    def _visible_vertices(self, p: FloatArray) -> tuple[IntArray, FloatArray]:
        """Live vertices the free point ``p`` sees along a segment tangent at the vertex,
        and their distances (m). Cached per point (see ``_repair_point_vis``)."""
        key = (float(p[0]), float(p[1]))
        hit = self._pvis.get(key)
        if hit is None:
            cand = self.c.seen_from_point(p)
            free = self.c.grid.free(np.broadcast_to(p, (len(cand), 2)), self.c.xy[cand])
            hit = (cand, free)
            self._pvis[key] = hit
        cand, free = hit
        ids = cand[free]
        return ids, np.hypot(*(self.c.xy[ids] - p).T)

    def _repair_point_vis(
        self, removed: list[Polygon], added: list[object], first_new: int
    ) -> bool:
        """Keep the per-point visible sets exact after a map change, all points together:
        dead candidates go, free segments crossing an added polygon become blocked, blocked
        ones crossing a removed polygon are tested again, and the new vertices tangent from
        the point are tested and appended. Returns whether a segment went from blocked
        to free."""
        if not self._pvis:
            return False
        keys = list(self._pvis)
        alive = self.c.alive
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
        a, c = pts[who], self.c.xy[cand]
        fr = np.nonzero(free)[0]
        free[fr[_crossing_xy(added, a[fr], c[fr])]] = False
        bl = np.nonzero(~free)[0]
        k2 = bl[_crossing_xy(list(removed), a[bl], c[bl])]
        freed = False
        if len(k2):
            again = self.c.grid.free(a[k2], c[k2])
            free[k2] = again
            freed = bool(again.any())
        # the new vertices each point sees along a tangent segment
        new = np.arange(first_new, len(self.c.xy), dtype=np.int64)
        new = new[alive[new]]
        ncand = np.zeros(0, dtype=np.int64)
        nwho = np.zeros(0, dtype=np.int64)
        if len(new):
            X, Y, upx, upy, unx, uny = (col[new] for col in self.c.cols)
            dx = X[None, :] - pts[:, 0:1]
            dy = Y[None, :] - pts[:, 1:2]
            thr = ANGLE_EPS * np.sqrt(dx * dx + dy * dy)
            ok = ~_separates(dx, dy, thr, upx, upy, unx, uny)
            r, q = np.nonzero(ok)
            nwho, ncand = r.astype(np.int64), new[q]
        nfree = self.c.grid.free(pts[nwho], self.c.xy[ncand])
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
        return freed

    def trim_point_vis(self, keep: list[Point]) -> None:
        """Bound the per-point cache: once it holds far more points than the last call
        asked for, forget the points that call did not use."""
        if len(self._pvis) > 4 * max(len(keep), 256):
            wanted = set(keep)
            self._pvis = {k: v for k, v in self._pvis.items() if k in wanted}

    def _csr_graph(self) -> tuple[int, IntArray, IntArray, FloatArray]:
        """The free edges of the completed graph, both directions, as CSR over every
        vertex id (kept until the graph changes)."""
        n = len(self.c.xy)
        if self._csr is None or self._csr[0] != n:
            r, c, w = self._graph_edges()
            order = np.argsort(r, kind="stable")
            indptr = np.searchsorted(r[order], np.arange(n + 1)).astype(np.int64)
            self._csr = (
                n,
                indptr,
                np.ascontiguousarray(c[order], dtype=np.int64),
                np.ascontiguousarray(w[order]),
            )
        return self._csr

    def _visible_many(self, points: list[Point]) -> None:
        """Fill the per-point visible sets (see :meth:`_visible_vertices`) of the points
        not cached yet: their tangent corners in one compiled call, their segments in one
        segment test."""
        new = [p for p in points if p not in self._pvis]
        if not new:
            return
        pts = np.asarray(new, dtype=np.float64).reshape(-1, 2)
        ids, at = self.seen_many(pts)
        owner = np.repeat(np.arange(len(new)), np.diff(at))
        free = self.c.grid.free(pts[owner], self.c.xy[ids])
        for k, p in enumerate(new):
            self._pvis[p] = (ids[at[k] : at[k + 1]], free[at[k] : at[k + 1]])

    def _point_edges(self, points: list[Point]) -> tuple[IntArray, IntArray, FloatArray]:
        """Each point's edges to the vertices it sees, flat (point ``k``'s at
        ``ids[at[k]:at[k + 1]]``) with their lengths (m, at least 1e-300)."""
        self._visible_many(points)
        at = np.zeros(len(points) + 1, dtype=np.int64)
        parts, dists = [], []
        for k, p in enumerate(points):
            ids, dist = self._visible_vertices(np.asarray(p, dtype=float))
            parts.append(ids)
            dists.append(np.maximum(dist, 1e-300))
            at[k + 1] = at[k] + len(ids)
        if not points:
            return at, np.zeros(0, dtype=np.int64), np.zeros(0)
        return at, np.concatenate(parts).astype(np.int64), np.concatenate(dists)

    def has_tree(self, p: Point) -> bool:
        """Whether the point ``p`` (local frame) has a kept tree."""
        return p in self._trees

    def trees_for(self, points: list[Point]) -> FloatArray:
        """Rows ``[k, v]``: shortest length (m) from vertex ``v`` to ``points[k]`` over the
        completed graph (inf if unreachable). Computed by the compiled Dijkstra
        (:func:`uavfleet.planning._kernel.point_trees`, one per point without a cached
        tree) over the graph's CSR kept between calls; cached until the map changes.
        :meth:`trees_reference` is scipy's answer it must equal."""
        self._ensure_trees(points)
        n = len(self.c.xy)
        return np.stack([self._trees[p] for p in points]) if points else np.zeros((0, n))

    def _ensure_trees(self, points: list[Point]) -> None:
        """Repair the kept trees if stale, then search the trees of ``points`` not kept."""
        if self._stale:
            self._refresh()
        missing = [p for p in dict.fromkeys(points) if p not in self._trees]
        if missing:
            self._table = None
            n = len(self.c.xy)
            out = np.full((len(missing), n), np.inf)
            pred = np.full((len(missing), n), -2, dtype=np.int64)
            self._search(missing, out, pred, np.zeros(out.shape, dtype=np.bool_))
            for k, p in enumerate(missing):
                self._trees[p] = out[k]
                self._pred[p] = pred[k]

    def tree_table(self, points: list[Point]) -> tuple[FloatArray, IntArray]:
        """:meth:`trees_for` without copying the rows at every call: a table holding
        every kept tree as a row (the same numbers; kept until a tree is added, repaired
        or dropped) and the row of each of ``points``."""
        self._ensure_trees(points)
        if self._table is None:
            keys = list(self._trees)
            n = len(self.c.xy)
            table = np.stack([self._trees[p] for p in keys]) if keys else np.zeros((0, n))
            self._table = (table, {p: k for k, p in enumerate(keys)})
        table, row = self._table
        return table, np.fromiter((row[p] for p in points), dtype=np.int64, count=len(points))

    def _search(
        self,
        points: list[Point],
        out: FloatArray,
        pred: IntArray,
        keep: BoolArray,
        new: BoolArray | None = None,
    ) -> None:
        """:func:`uavfleet.planning._kernel.point_trees` for ``points`` (rows of ``out``
        and ``pred``, in place; ``keep``: the values already exact without the ``new``
        vertices)."""
        n, indptr, indices, weights = self._csr_graph()
        at, ids, dist0 = self._point_edges(points)
        if new is None:
            new = np.zeros(n, dtype=np.bool_)
        kern.point_trees(indptr, indices, weights, n, at, ids, dist0, out, pred, keep, new)

    def refresh(self) -> None:
        """Repair the kept trees now if map changes left them stale (:meth:`_refresh`),
        rather than in the next :meth:`trees_for`."""
        if self._stale:
            self._refresh()

    def _refresh(self) -> None:
        """Repair the cached trees after map changes that freed no segment (see
        :meth:`repair`): every old edge left was an edge before, so without the new
        vertices a vertex whose path to the point is still intact (every vertex alive,
        every segment free) keeps its value, and only
        the other old ones are searched again, from the intact ones; then the new
        vertices join (:func:`uavfleet.planning._kernel.point_trees`)."""
        self._stale = False
        self._table = None
        pts = list(self._trees)
        cut = np.unique(np.concatenate(self._cut)) if self._cut else np.zeros(0, np.int64)
        self._cut.clear()
        if not pts:
            return
        n = len(self.c.xy)
        t = len(pts)
        out = np.full((t, n), np.inf)
        pred = np.full((t, n), -2, dtype=np.int64)
        known = np.zeros((t, n), dtype=np.bool_)
        vis = np.zeros((t, n), dtype=np.bool_)
        for k, p in enumerate(pts):
            row = self._trees[p]
            out[k, : len(row)] = row
            pred[k, : len(row)] = self._pred[p]
            known[k, : len(row)] = True
            vis[k, self._visible_vertices(np.asarray(p, dtype=float))[0]] = True
        v = np.arange(n, dtype=np.int64)[None, :]
        has = pred >= 0
        keys = np.where(has, np.maximum(v, pred) * _KEY + np.minimum(v, pred), -1)
        bad = ~known | ~self.c.alive[None, :]
        bad |= has & np.isin(keys, cut)
        bad |= (pred == -1) & ~vis
        keep = ~kern.tree_affected(pred, bad)
        first_new = min(len(r) for r in self._trees.values())
        new = np.zeros(n, dtype=np.bool_)
        new[first_new:] = self.c.alive[first_new:]
        self._search(pts, out, pred, keep, new)
        for k, p in enumerate(pts):
            self._trees[p] = out[k]
            self._pred[p] = pred[k]

    def trees_reference(self, points: list[Point]) -> FloatArray:
        """:meth:`trees_for` by scipy (one multi-source Dijkstra over the graph with the
        points as extra nodes whose edges only leave them), uncached, for tests."""
        n = len(self.c.xy)
        r0, c0, w0 = self._graph_edges()
        rows, cols, ws = [r0], [c0], [w0]
        for k, p in enumerate(points):
            ids, dist = self._visible_vertices(np.asarray(p, dtype=float))
            rows.append(np.full(len(ids), n + k, dtype=np.int64))
            cols.append(ids)
            ws.append(np.maximum(dist, 1e-300))
        m = n + len(points)
        graph = coo_matrix(
            (np.concatenate(ws), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m)
        ).tocsr()
        # directed: edges leave a point's node but never enter one, so no tree runs
        # through another point
        dist = np.atleast_2d(dijkstra(graph, directed=True, indices=np.arange(n, m)))
        return np.asarray(dist[:, :n]).reshape(len(points), n)

    def seen_many(self, points: FloatArray) -> tuple[IntArray, IntArray]:
        """:meth:`Corners.seen_from_point` of every point in one compiled call: point
        ``k``'s (row ``k`` of the ``(n, 2)`` array) tangent corners at
        ``ids[at[k]:at[k + 1]]``."""
        X, Y, upx, upy, unx, uny = self.c.cols
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        ids, at = kern.seen_many(
            np.ascontiguousarray(pts[:, 0]),
            np.ascontiguousarray(pts[:, 1]),
            X,
            Y,
            upx,
            upy,
            unx,
            uny,
            self.c.alive,
            ANGLE_EPS,
        )
        return np.asarray(ids, dtype=np.int64), np.asarray(at, dtype=np.int64)

    def via_trees_many(
        self, points: Sequence[FloatArray], trees: FloatArray, rows: Sequence[IntArray]
    ) -> list[FloatArray]:
        """For each free point ``p`` and its rows ``r`` of ``trees``: ``min over the
        vertices v that p sees of |p - v| + trees[r[k], v]`` for every k (m), ``inf`` if
        none is finite. One compiled call for all the points
        (:func:`uavfleet.planning._kernel.via_trees`): each row takes its best candidate
        not known to be blocked and segment-tests it (once per point and vertex), until
        its best is free, so only a few segments near each optimum are ever tested.
        :meth:`via_trees_reference` is the plain definition it must equal."""
        if not len(points):
            return []
        rat = np.zeros(len(rows) + 1, dtype=np.int64)
        rat[1:] = np.cumsum([len(r) for r in rows])
        flat = (
            np.concatenate([np.asarray(r, dtype=np.int64) for r in rows])
            if rat[-1]
            else np.zeros(0, dtype=np.int64)
        )
        out = self.via_trees_flat(np.asarray(points, dtype=np.float64), trees, rat, flat)
        return [np.asarray(out[rat[k] : rat[k + 1]]) for k in range(len(rows))]

    def _seen_from(self, pts: FloatArray) -> tuple[IntArray, IntArray, FloatArray]:
        """:meth:`seen_many` of the points (``(n, 2)``) with each corner's distance (m),
        flat; kept per point until the corners change (an assignment asks from the same
        UAV positions several times in one event)."""
        keys = [(x, y) for x, y in pts.tolist()]
        seen = self._seen
        if len(seen) > 8192:
            seen.clear()
        miss = list(dict.fromkeys(p for p in keys if p not in seen))
        if miss:
            new = np.asarray(miss, dtype=np.float64).reshape(-1, 2)
            X, Y, upx, upy, unx, uny = self.c.cols
            # the distances as |p - v| in the reference (np.hypot of the same differences)
            ids, at, dc = kern.seen_many_dist(
                np.ascontiguousarray(new[:, 0]),
                np.ascontiguousarray(new[:, 1]),
                X,
                Y,
                upx,
                upy,
                unx,
                uny,
                self.c.alive,
                ANGLE_EPS,
            )
            cut = at.tolist()
            for q, p in enumerate(miss):
                seen[p] = (ids[cut[q] : cut[q + 1]], dc[cut[q] : cut[q + 1]])
            if miss == keys:  # all new (the first ask from these points): as computed
                return ids, at, dc
        parts = [seen[p] for p in keys]
        at = np.zeros(len(keys) + 1, dtype=np.int64)
        np.cumsum([len(i) for i, _ in parts], out=at[1:])
        if not at[-1]:
            return np.zeros(0, dtype=np.int64), at, np.zeros(0)
        ids = np.concatenate([i for i, _ in parts])
        return ids, at, np.concatenate([d for _, d in parts])

    def via_trees_flat(
        self, points: FloatArray, trees: FloatArray, rat: IntArray, flat: IntArray
    ) -> FloatArray:
        """:meth:`via_trees_many` with the rows flat: point ``k``'s (row ``k`` of the
        ``(n, 2)`` array) rows of ``trees`` are ``flat[rat[k]:rat[k + 1]]``; the answers
        come back flat in the same order (m)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not len(pts):
            return np.zeros(0)
        ids, at, dc = self._seen_from(pts)
        g = self.c.grid
        out, tick = kern.via_trees(
            np.ascontiguousarray(pts[:, 0]),
            np.ascontiguousarray(pts[:, 1]),
            at,
            ids,
            np.ascontiguousarray(dc),
            self.c.cols[0],
            self.c.cols[1],
            np.ascontiguousarray(trees, dtype=np.float64),
            np.ascontiguousarray(rat, dtype=np.int64),
            np.ascontiguousarray(flat, dtype=np.int64),
            g.ax,
            g.ay,
            g.bx,
            g.by,
            g.x0,
            g.y0,
            g.inv,
            g.nx,
            g.ny,
            g.start,
            g.items,
            g.stamp,
            g.tick,
        )
        g.tick = int(tick) + 1
        return np.asarray(out)

    def via_trees_reference(
        self, points: Sequence[FloatArray], trees: FloatArray, rows: Sequence[IntArray]
    ) -> list[FloatArray]:
        """:meth:`via_trees_many` by its definition, for tests: every tangent vertex of
        each point segment-tested with shapely (the Blocker's predicate), then the
        minimum of ``|p - v| + trees[r, v]`` over the free ones."""
        outs: list[FloatArray] = []
        for p, r in zip(points, rows, strict=True):
            cand = self.c.seen_from_point(p)
            free = self.c.blocker.segments_free(np.broadcast_to(p, (len(cand), 2)), self.c.xy[cand])
            vis = cand[free]
            if len(vis) == 0 or len(r) == 0:
                outs.append(np.full(len(r), np.inf))
                continue
            val = trees[np.ix_(r, vis)] + np.hypot(*(self.c.xy[vis] - p).T)[None, :]
            outs.append(val.min(axis=1))
        return outs
