"""Algorithm 1 of the paper as printed (§4, Eqs. 2-4, Table 1): ``planning.algorithm: paper``.

Lengths in metres, local east-north frame. Obstacles are inflated by the margin and
merged by :class:`~uavfleet.geometry.ObstacleMap`; free means "not deeper than ``tol``
inside an inflated polygon" (see :mod:`uavfleet.planning._common`). This planner is
admissible (every segment free) but not shortest; :class:`IntersectionPlanner` is the
exact default and the oracle lower bound in the tests.

The procedure, as read from the paper
-------------------------------------
A* over waypoints with ``f = g + h`` (Eqs. 3-4): ``g`` the length of the path from the
start to the waypoint (Eq. 4's sum of flown segments), ``h = |x_g - x_w|``. Expanding a
waypoint ``x_i``:

1. *DrawLine(x_g, x_i)* (Eq. 2): if the segment to the goal is free, the goal is the
   only successor.
2. Otherwise ``x_m`` is the first point where that segment enters an inflated obstacle,
   and the successors are the pair ``x_Oi1``, ``x_Oi2``: "the boundary point[s] of [the]
   detected edge", i.e. the two ends of the polygon edge the line crosses at ``x_m``.
   They enter the open list with their ``f``; the one with the lower ``f`` is the
   paper's *suboptimal* waypoint, popped first, the other its *candidate*, kept.
3. The loop ends when the goal is popped ("until the solved node reaches the goal").

Readings where the printed algorithm is ambiguous or can fail
--------------------------------------------------------------
* *The line leaves from the obstacle it is on.* From a corner ``v`` the line to the goal
  often enters ``v``'s own polygon at ``v``; the detected edge then has ``v`` as an end,
  and the pair is ``v``'s two ring neighbours (the boundary points on either side), so
  the search walks the boundary corner by corner until the goal line comes free.
* *An edge is a straight piece of boundary.* A ring vertex where the boundary runs straight
  on (collinear neighbours) ends no edge and is never a waypoint, so redundant vertices in
  the input change nothing.
* *A candidate hidden behind another obstacle.* The segment ``x_i → x_Oi`` may itself be
  blocked (by another polygon, or by a concave part of the same one); the paper never
  says. It is then replaced by the pair of the first edge that segment crosses (the same
  rule, aimed at the candidate instead of the goal), up to :data:`SUBGOAL_DEPTH` times,
  so only free segments ever enter the search: every path returned is admissible.
* *Cycles.* A waypoint is closed once popped and never expanded again (A* over a fixed
  graph: each waypoint's successors depend only on its position and the goal), so the
  search cannot cycle and ends after at most one expansion per polygon corner.
* *Dead ends.* A waypoint whose successors are all closed is dropped. If the open list
  runs dry although the goal is reachable (the paper's procedure is not complete: its
  graph may not join start and goal), the query is answered by
  :class:`IntersectionPlanner` on the same map and the search output says so
  (``fallback``); :attr:`PaperPlanner.fallbacks` counts them.
* *Statuses* are those of every planner: INVALID_START / INVALID_GOAL for endpoints that
  are not free, NO_PATH for a goal in another free region (inside a pocket), TIMEOUT
  when ``budget_s`` runs out.

Only the ends of crossed edges are ever waypoints, so paths hug the front of obstacles
and pass reflex corners where the exact planner cuts straight to a tangent corner: the
length gap against the exact planner is what `uavfleet reproduce` and
``benchmarks/path_planning.py`` report.

:meth:`PaperPlanner.search` returns the search as well (every candidate segment pushed,
the waypoints expanded, the points ``x_m``) for drawing, like the paper's Fig. 3;
:func:`exact_search` does the same for the exact planner. :meth:`PaperPlanner.plan`
records nothing.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from uavfleet.errors import InputError
from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.planning._common import (
    Blocker,
    EditableMap,
    FloatArray,
    IntArray,
    ObstaclesLike,
    Regions,
    _ring_vertices,
    as_obstacle_map,
    as_point,
    dedup_path,
    margin_keyword,
    polyline_length,
    screen,
    world_path,
)
from uavfleet.planning.base import PLANNERS, PlanResult, PlanStatus
from uavfleet.planning.intersection import _START as _EXACT_START
from uavfleet.planning.intersection import IntersectionPlanner
from uavfleet.world import Point

# How many times a blocked candidate segment is redirected to the ends of the edge it
# crosses (see the module doc) before the candidate is given up.
SUBGOAL_DEPTH = 8

_START = -1
_GOAL = -2


@dataclass
class Search:
    """What a query explored, for drawing (Fig. 3). Coordinates in metres.

    ``candidates``: every segment (from, to) that entered the open list (free by
    construction); ``tree``: the segments (parent, waypoint) of the waypoints expanded,
    in expansion order; ``hits``: the points ``x_m`` where a line first entered an
    obstacle; ``fallback``: whether the exact planner answered (dead end)."""

    result: PlanResult
    candidates: list[tuple[Point, Point]] = field(default_factory=list)
    tree: list[tuple[Point, Point]] = field(default_factory=list)
    hits: list[Point] = field(default_factory=list)
    fallback: bool = False


class _Timeout(Exception):
    pass


def _xy(a: FloatArray) -> Point:
    return (float(a[0]), float(a[1]))


class PaperPlanner(EditableMap):
    """The paper's intersection-based A* (Algorithm 1) among ``obstacles`` inflated by
    ``margin`` (m): admissible, not always shortest (see the module doc).

    ``obstacles``: polygons as ``[(x, y), ...]`` or shapely Polygons, a mapping id → polygon,
    or an :class:`~uavfleet.geometry.ObstacleMap` (used as is, with its own margin).
    """

    name = "paper"
    shortest = False  # the contract tests compare its lengths with the exact planner's

    def __init__(
        self,
        obstacles: ObstaclesLike = (),
        margin_m: float = DEFAULT_MARGIN_M,
        *,
        margin: float | None = None,
    ) -> None:
        margin_m = margin_keyword(margin_m, margin, type(self).__name__)
        self.obstacle_map = as_obstacle_map(obstacles, margin_m)
        self._blocker = Blocker(self.obstacle_map.tol)  # keeps eroded polygons across changes
        self.fallbacks = 0
        self._exact: IntersectionPlanner | None = None
        self._version = -1
        self._sync()

    # -- keeping up with the map ----------------------------------------------------------
    def _sync(self) -> None:
        m = self.obstacle_map
        if m.version == self._version:
            return
        polys = list(m.local_polygons)  # the map's local frame (far maps stay exact)
        self._blocker.rebuild(polys)
        self._regions = Regions.of(polys)
        self._shrunk = [self._blocker.shrunk(p) for p in polys]
        self._tree = shapely.STRtree(self._shrunk) if polys else None
        xs: list[FloatArray] = []
        prev: list[IntArray] = []
        nxt: list[IntArray] = []
        owner: list[IntArray] = []
        n = 0
        for k, p in enumerate(polys):
            q = orient(p, sign=1.0) if isinstance(p, Polygon) else p
            for ring in (q.exterior, *q.interiors):
                x, xp, xn = _ring_vertices(np.asarray(ring.coords, dtype=float))
                # a vertex where the ring runs straight on ends no edge: drop it
                a, b = x - xp, xn - x
                cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
                scale = np.hypot(*a.T) * np.hypot(*b.T)
                straight = (np.abs(cross) <= 1e-12 * scale) & (np.einsum("ij,ij->i", a, b) > 0)
                x = x[~straight]
                r = len(x)
                if r < 3:
                    continue
                ids = np.arange(n, n + r, dtype=np.int64)
                xs.append(x)
                prev.append(np.roll(ids, 1))
                nxt.append(np.roll(ids, -1))
                owner.append(np.full(r, k, dtype=np.int64))
                n += r
        self._vxy = np.concatenate(xs) if xs else np.zeros((0, 2))
        self._prev = np.concatenate(prev) if prev else np.zeros(0, dtype=np.int64)
        self._next = np.concatenate(nxt) if nxt else np.zeros(0, dtype=np.int64)
        self._owner = np.concatenate(owner) if owner else np.zeros(0, dtype=np.int64)
        # the polygon edges (vertex i -> next[i]) of each polygon, for the detected edge
        self._edges_of: dict[int, IntArray] = {}
        order = np.argsort(self._owner, kind="stable")
        cuts = np.searchsorted(self._owner[order], np.arange(len(polys) + 1))
        for k in range(len(polys)):
            self._edges_of[k] = order[cuts[k] : cuts[k + 1]]
        self._exact = None
        self._version = m.version

    # -- geometry -------------------------------------------------------------------------
    def _first_hit(self, p: FloatArray, q: FloatArray) -> tuple[Point, int] | None:
        """DrawLine: where the segment ``p → q`` first enters an inflated obstacle, and the
        detected edge there (the id of its first vertex); None if the segment is free (by
        the same predicate as the segment test of every planner, so only free segments
        ever enter the search)."""
        if self._tree is None:
            return None
        line = shapely.linestrings([p, q])
        hits = self._tree.query(line, predicate="intersects")
        if len(hits) == 0:
            return None
        d = q - p
        dd = float(d @ d)
        best_t, best_k = math.inf, -1
        for k in hits.tolist():
            inter = shapely.intersection(line, self._shrunk[k])
            c = np.asarray(shapely.get_coordinates(inter))
            if len(c) == 0:
                continue
            t = float(np.min((c - p) @ d)) / dd if dd > 0 else 0.0
            if t < best_t:
                best_t, best_k = t, k
        if best_k < 0:  # pragma: no cover - the tree said it intersects: never free here
            best_t, best_k = 0.0, int(hits[0])
        xm = p + max(0.0, best_t) * d
        edges = self._edges_of[best_k]
        a = self._vxy[edges]
        b = self._vxy[self._next[edges]]
        ab = b - a
        ll = np.einsum("ij,ij->i", ab, ab)
        s = np.clip(np.einsum("ij,ij->i", xm - a, ab) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
        gap = xm - (a + s[:, None] * ab)
        e = int(edges[int(np.argmin(np.einsum("ij,ij->i", gap, gap)))])
        return _xy(xm), e

    def _pair(self, e: int, here: int) -> list[int]:
        """The boundary points of detected edge ``e``; from one of its own ends the
        pair is that corner's two ring neighbours (see the module doc)."""
        a, b = e, int(self._next[e])
        if here == a:
            return [int(self._prev[a]), b]
        if here == b:
            return [a, int(self._next[b])]
        return [a, b]

    # -- the search -----------------------------------------------------------------------
    def _search(
        self, s: Point, g: Point, deadline: float, rec: Search | None
    ) -> tuple[list[Point] | None, int]:
        """Algorithm 1 from ``s`` to ``g``: the waypoints (None if the open list ran dry)
        and the number of waypoints expanded."""
        vxy = self._vxy
        sp, gp = np.asarray(s, dtype=float), np.asarray(g, dtype=float)
        closed = np.zeros(len(vxy), dtype=bool)
        gcost: dict[int, float] = {_START: 0.0}
        parent: dict[int, int] = {_START: _START}
        heap: list[tuple[float, int, int, int]] = []  # (f, seq, node, parent)
        seq = 0

        def pos(node: int) -> FloatArray:
            return sp if node == _START else gp if node == _GOAL else vxy[node]

        def push(node: int, frm: int, f: float) -> None:
            nonlocal seq
            heapq.heappush(heap, (f, seq, node, frm))
            seq += 1
            if rec is not None:
                rec.candidates.append((_xy(pos(frm)), _xy(pos(node))))

        def expand(x: int) -> None:
            px, gx = pos(x), gcost[x]
            hit = self._first_hit(px, gp)
            if hit is None:  # DrawLine: the goal is in sight
                push(_GOAL, x, gx + float(np.hypot(*(gp - px))))
                return
            if rec is not None:
                rec.hits.append(hit[0])
            todo = [(c, 0) for c in self._pair(hit[1], x)]
            seen = {x}
            while todo:
                c, depth = todo.pop(0)
                if c in seen or closed[c]:
                    continue
                seen.add(c)
                q = vxy[c]
                sub = self._first_hit(px, q)
                if sub is None:
                    dq = float(np.hypot(*(q - px)))
                    push(c, x, gx + dq + float(np.hypot(*(gp - q))))  # Eq. 4: g + h
                elif depth < SUBGOAL_DEPTH:
                    # the candidate is hidden: aim the same rule at it
                    if rec is not None:
                        rec.hits.append(sub[0])
                    todo += [(k, depth + 1) for k in self._pair(sub[1], x)]

        expand(_START)
        n = 0
        while heap:
            if time.perf_counter() >= deadline:
                raise _Timeout
            _, _, node, frm = heapq.heappop(heap)
            if node == _GOAL:
                chain = [frm]
                while chain[-1] != _START:
                    chain.append(parent[chain[-1]])
                chain.reverse()
                return [s, *(_xy(vxy[k]) for k in chain[1:]), g], n
            if closed[node]:
                continue
            closed[node] = True
            n += 1
            gcost[node] = gcost[frm] + float(np.hypot(*(vxy[node] - pos(frm))))
            parent[node] = frm
            if rec is not None:
                rec.tree.append((_xy(pos(frm)), _xy(vxy[node])))
            expand(node)
        return None, n

    def _run(
        self, start: Point, goal: Point, budget_s: float | None, rec: Search | None
    ) -> PlanResult:
        t0 = time.perf_counter()
        m = self.obstacle_map
        s_w = as_point(start, "start")
        g_w = as_point(goal, "goal")
        if budget_s is not None and not budget_s == budget_s:  # NaN
            raise InputError("budget_s: must be a number of seconds, got NaN")
        s, g = m.to_local(s_w, "start"), m.to_local(g_w, "goal")
        self._sync()
        deadline = t0 + budget_s if budget_s is not None else math.inf

        def done(status: PlanStatus, path: Sequence[Point] = (), n: int = 0) -> PlanResult:
            p = dedup_path(path) if path else ()
            length = polyline_length(p) if p else math.inf  # local: precise
            if rec is not None and m.origin != (0.0, 0.0):  # what was explored, in world
                w = m.to_world
                rec.candidates = [(w(a), w(b)) for a, b in rec.candidates]
                rec.tree = [(w(a), w(b)) for a, b in rec.tree]
                rec.hits = [w(h) for h in rec.hits]
            return PlanResult(
                status, world_path(m, p, s_w, g_w), length, n, time.perf_counter() - t0
            )

        early = screen(self._blocker, self._regions, s, g, deadline)
        if early is not None:
            return done(*early)
        try:
            path, n = self._search(s, g, deadline, rec)
        except _Timeout:
            return done(PlanStatus.TIMEOUT)
        if path is not None:
            return done(PlanStatus.EXACT, path, n)
        # a dead end of the printed procedure: the exact planner answers (module doc)
        self.fallbacks += 1
        if rec is not None:
            rec.fallback = True
        if self._exact is None:
            self._exact = IntersectionPlanner(self.obstacle_map)
        left = None if budget_s is None else max(0.0, deadline - time.perf_counter())
        r = self._exact.plan(s_w, g_w, budget_s=left)  # world in, world out
        return PlanResult(r.status, r.path, r.length, n + r.expanded, time.perf_counter() - t0)

    # -- public queries -------------------------------------------------------------------
    def plan(self, start: Point, goal: Point, budget_s: float | None = None) -> PlanResult:
        """A free path from ``start`` to ``goal`` (m) by Algorithm 1; TIMEOUT once
        ``budget_s`` (s) is spent. See :class:`~uavfleet.planning.base.PlanResult`."""
        return self._run(start, goal, budget_s, None)

    def search(self, start: Point, goal: Point, budget_s: float | None = None) -> Search:
        """:meth:`plan` with what the search explored (:class:`Search`), for drawing."""
        rec = Search(PlanResult(PlanStatus.NO_PATH))
        rec.result = self._run(start, goal, budget_s, rec)
        return rec

    def lengths(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> npt.NDArray[np.float64]:
        """Matrix ``[i, j]`` of the lengths (m) :meth:`plan` gives origin i → destination j;
        inf where there is no path or an endpoint is not free. The straight lines of all
        pairs are tested in one vectorised call; the rest is one search per pair."""
        m = self.obstacle_map
        os_ = [as_point(p, f"origins[{k}]") for k, p in enumerate(origins)]
        ds = [as_point(p, f"destinations[{k}]") for k, p in enumerate(destinations)]
        ol = [m.to_local(p, f"origins[{k}]") for k, p in enumerate(os_)]
        dl = [m.to_local(p, f"destinations[{k}]") for k, p in enumerate(ds)]
        self._sync()
        out = np.full((len(os_), len(ds)), np.inf)
        if not os_ or not ds:
            return out
        o_ok = [self._blocker.point_free(p) for p in ol]
        d_ok = [self._blocker.point_free(p) for p in dl]
        ii, jj = np.nonzero(np.outer(o_ok, d_ok))
        oxy, dxy = np.asarray(ol, dtype=float), np.asarray(dl, dtype=float)
        free = self._blocker.segments_free(oxy[ii], dxy[jj])
        out[ii[free], jj[free]] = np.hypot(*(dxy[jj[free]] - oxy[ii[free]]).T)
        for i, j in zip(ii[~free].tolist(), jj[~free].tolist(), strict=True):
            out[i, j] = self.plan(os_[i], ds[j]).length
        return out


def exact_search(planner: IntersectionPlanner, start: Point, goal: Point) -> Search:
    """:meth:`IntersectionPlanner.plan` with its search tree (each corner it closed and the
    corner it was reached from) as a :class:`Search`, for drawing beside the paper's
    (``candidates`` is the same as ``tree``: the lazy search segment-tests only what it
    closes). Reads the planner's last search; a straight line has an empty tree."""
    planner._last_parent = {_EXACT_START: _EXACT_START}
    r = planner.plan(start, goal)
    xy = planner._xy
    s = as_point(start, "start")

    m = planner.obstacle_map

    def at(k: int) -> Point:
        return s if k == _EXACT_START else m.to_world(_xy(xy[k]))

    tree = [(at(p), at(k)) for k, p in planner._last_parent.items() if k != _EXACT_START]
    return Search(r, candidates=list(tree), tree=tree)


PLANNERS.register("paper")(PaperPlanner)
