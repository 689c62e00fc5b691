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
   popped. Only candidates with ``f <= L*`` (the optimal length) are ever tested, which
   is what keeps a query cheap.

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

Where it lives
--------------
The lazy A* for single queries is :mod:`uavfleet.planning._lazy`; the completed
visibility graph with Dijkstra trees behind :meth:`IntersectionPlanner.lengths` is
:mod:`uavfleet.planning._trees`; both share the corner table and the compiled segment test
of :mod:`uavfleet.planning._corners` (numba kernels in :mod:`uavfleet.planning._kernel`).

Map changes
-----------
Corner ids are append-only. After ``add_obstacle`` the map re-merges only the touched
components; the swallowed components' corners die, the new ones are appended and the
segment grid is rebuilt from the eroded polygons (cached per polygon). A single query
keeps nothing else between calls: its segment tests are cheap enough to redo. The
completed graph and the per-destination visible sets of ``lengths`` are repaired: free
pairs crossing an added polygon become blocked, blocked pairs crossing a removed one are
re-tested, the new corners' pairs are added on the next call.

Many queries: ``lengths`` answers large matrices on maps up to ``GRAPH_MAX_VERTICES``
live corners from per-destination Dijkstra trees over the completed visibility graph
(every bitangent pair tested once, then repaired on map changes as above); the trees are
cached per destination until the map changes. Larger maps (or few pairs) run one lazy A*
per pair.

Tolerance: the tangency and turn tests use an angular slack of 1e-9 (sine), erring towards
keeping a candidate; validity is decided by the segment test, shared with the oracle."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from uavfleet.errors import InputError
from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.planning import _lazy
from uavfleet.planning._common import (
    EditableMap,
    ObstaclesLike,
    Regions,
    as_obstacle_map,
    as_point,
    dedup_path,
    local_endpoints,
    margin_keyword,
    polyline_length,
    screen,
    world_path,
)
from uavfleet.planning._corners import Corners
from uavfleet.planning._reuse import Destinations, LastPoints, kept_destinations
from uavfleet.planning._trees import CompletedGraph
from uavfleet.planning.base import PLANNERS, PlanResult, PlanStatus
from uavfleet.world import Point

_START = _lazy.START

# ``lengths`` switches from one lazy A* per pair to cached per-destination Dijkstra trees
# over the completed (bitangent) visibility graph when the map has at most this many live
# vertices (measured: completing the graph costs about 0.25 s at 1 800 vertices, 2.2 s at
# 4 500 and ~60 s at 22 000, i.e. 1 000 generated obstacles) ...
GRAPH_MAX_VERTICES = 6_000
# ... and, the first time (while nothing is completed yet), at least this many pairs need
# a search (each lazy A* costs ~0.5 ms on an 80-obstacle map).
GRAPH_MIN_PAIRS = 256


class IntersectionPlanner(EditableMap):
    """Exact, lazy, intersection-driven shortest paths (m) among ``obstacles`` inflated by
    ``margin_m`` (m), with cheap map changes (see the module doc; ``margin``: its old
    name, deprecated).

    ``obstacles``: polygons as ``[(x, y), ...]`` or shapely Polygons, a mapping id → polygon,
    or an :class:`~uavfleet.geometry.ObstacleMap` (used as is, with its own margin).
    ``lookahead``: accepted for compatibility; segment tests are no longer batched (each
    costs a few µs), so it has no effect.
    """

    name = "intersection"

    def __init__(
        self,
        obstacles: ObstaclesLike = (),
        margin_m: float = DEFAULT_MARGIN_M,
        lookahead: int = 8,
        *,
        graph_max_vertices: int = GRAPH_MAX_VERTICES,
        graph_min_pairs: int = GRAPH_MIN_PAIRS,
        margin: float | None = None,
    ) -> None:
        margin_m = margin_keyword(margin_m, margin, type(self).__name__)
        self.obstacle_map = as_obstacle_map(obstacles, margin_m)
        self.lookahead = max(1, int(lookahead))
        self.graph_max_vertices = int(graph_max_vertices)
        self.graph_min_pairs = int(graph_min_pairs)
        self._lazy_pairs = 0  # pairs answered by per-pair A* in lengths(), over all calls
        self._corners = Corners(self.obstacle_map.tol)
        self._graph = CompletedGraph(self._corners)
        self._regions = Regions()
        self._last_parent: dict[int, int] = {_START: _START}
        self._version = -1
        # per point (local frame): free, and its region, on the map of ``_checks_version``
        self._checks: dict[Point, tuple[bool, int]] = {}
        self._checks_version = -1
        self._dest_memo = LastPoints()  # the last pair query's destinations (``_reuse``)
        self._sync()
        _lazy.warm_up()

    @property
    def _xy(self) -> npt.NDArray[np.float64]:
        """Corner positions (m, local frame) by id."""
        return self._corners.xy

    # -- keeping up with the map ----------------------------------------------------------
    def _sync(self) -> None:
        m = self.obstacle_map
        if m.version == self._version:
            return
        polys = list(m.local_polygons)
        removed, added, first_new = self._corners.sync(polys)
        self._regions = Regions.of(polys)
        if self._version >= 0:
            shrunk = [self._corners.blocker.shrunk(p) for p in added]
            self._graph.repair(removed, shrunk, first_new)
        self._version = m.version

    def _use_graph(self, pairs: int) -> bool:
        """Trees for ``pairs`` searched pairs instead of one lazy A* each (module doc):
        once the pairs searched so far, these included, reach ``graph_min_pairs`` (a
        mission asks for a few dozen at every event, and the graph, once completed, is
        kept across them)."""
        if int(self._corners.alive.sum()) > self.graph_max_vertices:
            return False
        return self._graph.active or self._lazy_pairs + pairs >= self.graph_min_pairs

    # -- the search -----------------------------------------------------------------------
    def _search(self, s: Point, g: Point, deadline: float) -> tuple[float, int, int]:
        """Lazy A* (:func:`uavfleet.planning._lazy.search`); the parent map is left in
        ``self._last_parent``."""
        dist, last, n, parent = _lazy.search(self._corners, s, g, deadline)
        self._last_parent = parent
        return dist, last, n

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
    def plan(
        self,
        start: Point,
        goal: Point,
        budget_s: float | None = None,
        *,
        ends_free: bool = False,
        line_blocked: bool = False,
    ) -> PlanResult:
        """Shortest free path from ``start`` to ``goal`` (m); TIMEOUT once ``budget_s``
        (s) is spent. See :class:`~uavfleet.planning.base.PlanResult`. ``ends_free``: the
        caller found both endpoints free with ``obstacle_map.index`` (the same test on the
        same eroded polygons), so they are not tested again; ``line_blocked``: the caller
        found a point of the straight line inside those polygons, so the line is not
        tested again."""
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

        early = screen(
            self._corners.blocker, self._regions, s, g, deadline, ends_free, line_blocked
        )
        if early is not None:
            return done(*early)
        try:
            dist, last, n = self._search(s, g, deadline)
        except _lazy.Timeout:
            return done(PlanStatus.TIMEOUT)
        if not np.isfinite(dist):
            return done(PlanStatus.NO_PATH, n=n)
        return done(PlanStatus.EXACT, self._path(s, g, last), n)

    def refresh(self) -> None:
        """Catch up with the map now (after a pop-up, say) instead of inside the next
        ``lengths``: the caches synced, the graph completed over the new corners and the
        kept destination trees repaired (what that query would do first when it uses the
        trees). The answers do not change; only when the work is done."""
        self._sync()
        if self._graph.active and self._use_graph(0):
            self._graph.complete()
            self._graph.refresh()

    def prepare(self, destinations: Sequence[Point], origins: int) -> None:
        """Build ahead what :meth:`lengths` from about ``origins`` points to
        ``destinations`` may use, when it could use trees for so many pairs (see
        :meth:`lengths`): the completed graph and the destinations' trees, kept and
        repaired like the rest. Whether ``lengths`` uses them stays its own decision (the
        same as without ``prepare``), so its answers are the same."""
        m = self.obstacle_map
        self._sync()
        ds = [
            m.to_local(as_point(p, f"destinations[{k}]"), f"destinations[{k}]")
            for k, p in enumerate(destinations)
        ]
        if not ds or not self._use_graph(len(ds) * int(origins)):
            return
        dxy = np.asarray(ds, dtype=float)
        free = self._corners.blocker.points_free(dxy)
        self._graph.complete(activate=False)
        self._graph.trees_for([d for d, ok in zip(ds, free.tolist(), strict=True) if ok])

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
          lazy A* of :meth:`plan`; it tests only candidates inside the pair's ellipse
          ``f <= L*``."""
        m = self.obstacle_map
        os_, ds = local_endpoints(m, origins, destinations)
        self._sync()
        out = np.full((len(os_), len(ds)), np.inf)
        if not os_ or not ds:
            return out
        dxy = np.asarray(ds, dtype=float)
        oxy = np.asarray(os_, dtype=float)
        d_ok = self._corners.blocker.points_free(dxy)
        d_reg = self._regions.locate_many(dxy)
        o_ok = self._corners.blocker.points_free(oxy)
        o_reg = self._regions.locate_many(oxy)
        # the straight lines of every origin to the destinations in its region, in one
        # segment test (pairs row by row, as the per-origin loops took them)
        ii, jj = np.nonzero(o_ok[:, None] & d_ok[None, :] & (o_reg[:, None] == d_reg[None, :]))
        if not len(ii):
            return out
        direct = self._corners.grid.free(oxy[ii], dxy[jj])  # free endpoints
        di, dj = ii[direct], jj[direct]
        out[di, dj] = np.hypot(*(dxy[dj] - oxy[di]).T)
        ti, tj = ii[~direct], jj[~direct]
        if not len(ti):
            return out
        if self._use_graph(len(ti)):
            self._graph.complete()
            cols = np.unique(tj)
            col_pts = [ds[j] for j in cols.tolist()]
            trees = self._graph.trees_for(col_pts)
            self._graph.trim_point_vis(col_pts)
            row_of = np.full(len(ds), -1, dtype=np.int64)
            row_of[cols] = np.arange(len(cols))
            # each origin's blocked pairs: ti[at[k]:at[k + 1]] (ti ascending)
            firsts = np.concatenate(([0], np.flatnonzero(ti[1:] != ti[:-1]) + 1))
            at = np.append(firsts, len(ti)).astype(np.int64)
            out[ti, tj] = self._graph.via_trees_flat(oxy[ti[firsts]], trees, at, row_of[tj])
            return out
        self._lazy_pairs += len(ti)
        for i, j in zip(ti.tolist(), tj.tolist(), strict=True):
            out[i, j] = self._search(os_[i], ds[j], float("inf"))[0]
        return out

    @property
    def searched_pairs(self) -> int:
        """Pairs :meth:`lengths` answered by one lazy A* each, over all calls (the rest
        came from the trees or a straight line)."""
        return self._lazy_pairs

    def start_trees(self, origins: Sequence[Point], destinations: Sequence[Point]) -> bool:
        """Start using the trees now if :meth:`lengths` of ``origins`` x ``destinations``
        would (its rule: at least ``graph_min_pairs`` pairs searched so far, these
        included), finding that out from as few of its blocked straight lines as it
        takes, so :meth:`lengths_masked` can answer pairs from the first query of a
        mission on. Whether the trees are in use (afterwards)."""
        self._sync()
        if self._graph.active:
            return self._use_graph(0)
        if int(self._corners.alive.sum()) > self.graph_max_vertices:
            return False
        os_, ds = local_endpoints(self.obstacle_map, origins, destinations)
        if not os_ or not ds:
            return False
        dxy = np.asarray(ds, dtype=float)
        oxy = np.asarray(os_, dtype=float)
        d_ok = self._corners.blocker.points_free(dxy)
        o_ok = self._corners.blocker.points_free(oxy)
        d_reg = self._regions.locate_many(dxy)
        o_reg = self._regions.locate_many(oxy)
        ii, jj = np.nonzero(o_ok[:, None] & d_ok[None, :] & (o_reg[:, None] == d_reg[None, :]))
        need = max(1, self.graph_min_pairs - self._lazy_pairs)
        blocked = 0
        step = max(64, 2 * need)
        for a in range(0, len(ii), step):
            i, j = ii[a : a + step], jj[a : a + step]
            blocked += int((~self._corners.grid.free(oxy[i], dxy[j])).sum())
            if blocked >= need:
                self._graph.complete()
                return True
        return False

    def lengths_masked(
        self,
        origins: Sequence[Point],
        destinations: Sequence[Point],
        mask: npt.NDArray[np.bool_],
    ) -> npt.NDArray[np.float64] | None:
        """:meth:`lengths` for the pairs where ``mask[i, j]`` only (the other entries are
        inf): the same numbers for those pairs. None while the trees are not in use (the
        full :meth:`lengths` decides when to start using them, on the pairs it counts).
        See :meth:`pair_lengths`."""
        ask = self.pair_lengths(origins, destinations)
        return None if ask is None else ask(mask)

    def _checked_points(
        self, pts: list[Point], xy: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.int64]]:
        """Whether each point (local frame) is free and its free region, kept per point
        for the current map (the tasks of one mission are asked at every event)."""
        if self._checks_version != self._version:
            self._checks.clear()
            self._checks_version = self._version
        miss = [k for k, p in enumerate(pts) if p not in self._checks]
        if miss:
            if len(self._checks) > 16_384:
                self._checks.clear()
                miss = list(range(len(pts)))
            sub = xy[miss]
            ok = self._corners.blocker.points_free(sub).tolist()
            reg = self._regions.locate_many(sub).tolist()
            for q, k in enumerate(miss):
                self._checks[pts[k]] = (bool(ok[q]), int(reg[q]))
        got = [self._checks[p] for p in pts]
        return (
            np.fromiter((a for a, _ in got), dtype=bool, count=len(got)),
            np.fromiter((b for _, b in got), dtype=np.int64, count=len(got)),
        )

    def _destinations(self, destinations: Sequence[Point]) -> Destinations:
        """:func:`~uavfleet.planning._reuse.kept_destinations` on the synced map, checked
        by :meth:`_checked_points`."""
        key = (self._version, self.obstacle_map.origin)
        return kept_destinations(
            self._dest_memo, key, self.obstacle_map, destinations, self._checked_points
        )

    def pair_lengths(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> Callable[[npt.NDArray[np.bool_]], npt.NDArray[np.float64]] | None:
        """:meth:`lengths_masked` of ``origins`` x ``destinations`` as a function of the
        mask, for asking several masks in a row (an assignment event): the endpoint and
        region checks are made once. None while the trees are not in use. After a map
        change the function checks again (it answers as a new one would).

        The trees are kept as :meth:`lengths` of the whole matrix keeps them: a
        destination without a tree gets one when any origin's straight line to it is
        blocked, asked or not (so a tree is built in the same call, and repaired after the
        same map changes, whichever pairs are asked)."""
        m = self.obstacle_map
        self._sync()
        if not self._graph.active or not self._use_graph(0):
            return None
        os_, _ = local_endpoints(m, origins, ())
        ds, dxy, d_ok, d_reg = self._destinations(destinations)
        if not os_ or not ds:
            return lambda mask: np.full((len(os_), len(ds)), np.inf)
        version = m.version
        oxy = np.asarray(os_, dtype=float)
        o_ok = self._corners.blocker.points_free(oxy)
        o_reg = self._regions.locate_many(oxy)
        sel = o_ok[:, None] & d_ok[None, :] & (o_reg[:, None] == d_reg[None, :])
        seen_any = sel.any(axis=0)
        keep = [ds[j] for j in np.flatnonzero(seen_any).tolist()]
        g = self._graph
        fresh = seen_any.copy()  # may still lack a tree (checked again at every ask)

        def ask(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
            if m.version != version:  # the map changed since: as a new one
                again = self.pair_lengths(origins, destinations)
                if again is None:
                    return self.lengths(origins, destinations)
                return again(mask)
            want = np.asarray(mask, dtype=bool).reshape(len(os_), len(ds))
            out = np.full((len(os_), len(ds)), np.inf)
            # destinations without a tree: every origin's straight line to them decides
            # whether one is built now (as the whole matrix's query would); a tree, once
            # kept, stays until the map changes, so only those without one are looked at
            left = np.flatnonzero(fresh)
            if len(left):
                fresh[left] = [not g.has_tree(ds[j]) for j in left.tolist()]
            look = sel & want
            if fresh.any():
                look |= sel & fresh[None, :]
            ii, jj = np.nonzero(look)
            if not len(ii):
                return out
            direct = self._corners.grid.free(oxy[ii], dxy[jj])
            wanted = want[ii, jj]
            di, dj = ii[direct & wanted], jj[direct & wanted]
            out[di, dj] = np.hypot(*(dxy[dj] - oxy[di]).T)
            build = np.unique(jj[~direct & fresh[jj]])
            # all their lines are tested now: the ones with a blocked line get a tree below,
            # the others never do from these origins (until a map change: asked anew)
            fresh[:] = False
            blocked = ~direct & wanted
            ti, tj = ii[blocked], jj[blocked]
            g.complete()
            if len(build):
                g.trees_for([ds[j] for j in build.tolist()])
            g.trim_point_vis(keep)
            if not len(ti):
                return out
            cols = np.unique(tj)
            trees, rows = g.tree_table([ds[j] for j in cols.tolist()])
            row_of = np.full(len(ds), -1, dtype=np.int64)
            row_of[cols] = rows
            firsts = np.concatenate(([0], np.flatnonzero(ti[1:] != ti[:-1]) + 1))
            at = np.append(firsts, len(ti)).astype(np.int64)
            out[ti, tj] = g.via_trees_flat(oxy[ti[firsts]], trees, at, row_of[tj])
            return out

        return ask


PLANNERS.register("intersection")(IntersectionPlanner)
