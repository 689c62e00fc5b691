"""Planning in a steady wind: the turn radius a fixed-wing can hold over the ground, and
the travel time of paths (the time-shortest paths among polygons).

Frame and units: local east-north plane, metres, seconds, m/s, radians (CCW from east); a
wind is the air's velocity ``(east, north)`` m/s (where it blows *to*).

**Ground turn radius.** An aircraft of airspeed ``V`` whose nose turns at most at
``w_max`` (rad/s) flies, at constant bank, a circle through the *air*; over the ground the
wind drifts it into a trochoid. To fly a *ground* circle of radius ``R_g`` instead, its
course must turn at ``v_g / R_g`` (``v_g`` the ground speed) and its nose at
``psi' = v_g chi' / (V cos(delta))`` (``delta`` the crab angle; differentiate
``V a(psi) = v_g a(chi) - W`` and project on the nose's normal). ``v_g^2 / cos(delta)`` is
largest downwind, ``(V + W)^2``, so the nose's rate stays within ``w_max`` all round the
circle when

    R_g = (V + W_max)^2 / (V w_max) = R (1 + W_max / V)^2,    R = V / w_max

(:func:`ground_turn_radius_m`). The course-rate bound alone, ``R_g >= (V + W) / w_max``,
is not enough: downwind the nose would have to turn ``(V + W) / V`` times faster than it
can. ``W_max`` (:func:`wind_bound_mps`) is the steady wind plus
:data:`GUST_BOUND_SIGMAS` standard deviations of the gust: the autopilot corrects for the
wind it estimates, the headroom is what its cross-track feedback needs to fly the gusts
back to the arc.

**Travel time.** In a uniform steady wind ``W`` (``|W| < V``), a vehicle whose airspeed is
``V`` (a fixed-wing crabbing, a multirotor spending its top speed) makes good
``g(u) = W.u + sqrt(V^2 - (W x u)^2)`` along the unit direction ``u``
(:func:`ground_speeds`), so a straight displacement ``d`` takes ``t(d) = |d| / g(d/|d|)``:
the gauge of the disk of radius ``V`` centred on ``W`` (what the vehicle reaches in one
second), convex, positively homogeneous and asymmetric (``t(d) != t(-d)``), a norm that is
not symmetric. The triangle inequality holds strictly, so the argument for Euclidean
shortest paths among polygons carries over unchanged: a time-shortest path is a polyline
that bends only at convex obstacle vertices, tangent to the obstacle at each, i.e. a path
of the reduced visibility graph, with the *directed* weight ``t(d)`` on each edge.
:class:`WindTimePlanner` is that: the visibility-graph planner's graph with directed time
weights, Dijkstra over it (``scipy.sparse.csgraph``). Exact (the tests compare it with a
brute force over the full visibility graph); the turn radius is ignored, as the polyline
lengths ignore it in still air.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from uavfleet.environment import WindConfig
from uavfleet.errors import InputError
from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.planning._common import (
    ObstaclesLike,
    as_point,
    dedup_path,
    local_endpoints,
    polyline_length,
    world_path,
)
from uavfleet.planning.base import PlanResult, PlanStatus
from uavfleet.planning.visibility_graph import VisibilityGraphPlanner
from uavfleet.world import Point

FloatArray = npt.NDArray[np.float64]

GUST_BOUND_SIGMAS = 2.0
"""The gust allowed for in :func:`wind_bound_mps`, in standard deviations of the
turbulence (per axis): a 2-sigma gust is exceeded about 5 % of the time on one axis, and
then only the tracker's feedback headroom shrinks, not the nose's rate on the arc."""


def wind_bound_mps(wind: WindConfig) -> float:
    """``W_max`` (m/s): the steady wind's speed plus :data:`GUST_BOUND_SIGMAS` gust sigmas
    (0 without wind)."""
    if not wind.enabled:
        return 0.0
    return float(wind.speed_mps) + GUST_BOUND_SIGMAS * float(wind.gust_mps)


def ground_turn_radius_m(airspeed_mps: float, turn_rate_rad_s: float, wind_mps: float) -> float:
    """The tightest circle (m) an aircraft of ``airspeed_mps`` whose nose turns at most at
    ``turn_rate_rad_s`` can fly over the ground in a wind of up to ``wind_mps``:
    ``(V + W)^2 / (V w_max)`` (see the module doc); ``V / w_max`` without wind.

    >>> round(ground_turn_radius_m(15.0, 0.5, 0.0), 6), round(ground_turn_radius_m(15.0, 0.5, 5.0), 3)
    (30.0, 53.333)
    """
    v, w, wind = float(airspeed_mps), float(turn_rate_rad_s), max(0.0, float(wind_mps))
    if not (v > 0.0 and w > 0.0):
        raise InputError(f"airspeed and turn rate must be positive, got {v} m/s, {w} rad/s")
    return (v + wind) ** 2 / (v * w)


def ground_speeds(directions: FloatArray, airspeed_mps: float, wind: Point) -> FloatArray:
    """Ground speed (m/s) made good along each unit vector of ``directions`` (``(n, 2)``)
    with an airspeed of ``airspeed_mps`` in the steady ``wind``: ``W.u + sqrt(V^2 - (W x
    u)^2)``, 0 where the vehicle cannot make way along it."""
    u = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    along = u[:, 0] * wind[0] + u[:, 1] * wind[1]
    cross = u[:, 0] * wind[1] - u[:, 1] * wind[0]
    v = float(airspeed_mps)
    g = along + np.sqrt(np.maximum(0.0, v * v - cross * cross))
    return np.asarray(np.maximum(g, 0.0), dtype=np.float64)


def travel_times(displacements: FloatArray, airspeed_mps: float, wind: Point) -> FloatArray:
    """Flight time (s) of each straight displacement (``(n, 2)``, m) at ``airspeed_mps``
    in the steady ``wind``: ``|d| / g(d / |d|)``; 0 for a zero displacement, inf where the
    vehicle cannot make way."""
    d = np.asarray(displacements, dtype=np.float64).reshape(-1, 2)
    n = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(n[:, None] > 0.0, d / np.where(n > 0.0, n, 1.0)[:, None], 0.0)
        g = ground_speeds(u, airspeed_mps, wind)
        t = np.where(n > 0.0, np.where(g > 0.0, n / g, np.inf), 0.0)
    return np.asarray(t, dtype=np.float64)


def path_time_s(path: Sequence[Point], airspeed_mps: float, wind: Point) -> float:
    """Flight time (s) along the polyline ``path`` (m) at ``airspeed_mps`` in ``wind``."""
    if len(path) < 2:
        return 0.0
    p = np.asarray(path, dtype=np.float64)
    return float(travel_times(np.diff(p, axis=0), airspeed_mps, wind).sum())


class WindTimePlanner(VisibilityGraphPlanner):
    """Time-shortest paths (s) among ``obstacles`` inflated by ``margin`` (m) for a vehicle
    of ``airspeed_mps`` in the steady ``wind`` (m/s, ``|wind| < airspeed``): the reduced
    visibility graph with directed time weights (see the module doc).

    :meth:`times` is the batch query (seconds); :meth:`plan` returns the time-shortest
    path, its ``length`` in metres (over the ground) as every planner's, and
    :meth:`path_time` gives its time. ``obstacles`` may be the run planner's own
    :class:`~uavfleet.geometry.ObstacleMap` (shared: a pop-up added there is seen here,
    the graph rebuilt on the map's next version).
    """

    name = "wind_time"

    def __init__(
        self,
        obstacles: ObstaclesLike = (),
        margin: float = DEFAULT_MARGIN_M,
        *,
        airspeed_mps: float,
        wind: Point,
    ) -> None:
        v = float(airspeed_mps)
        w = (float(wind[0]), float(wind[1]))
        if not (math.isfinite(v) and v > 0.0):
            raise InputError(f"airspeed_mps: must be positive, got {airspeed_mps!r}")
        if not math.hypot(*w) < v:
            raise InputError(
                f"wind: {math.hypot(*w):.3g} m/s is not slower than the airspeed {v:.3g} m/s"
            )
        self.airspeed_mps = v
        self.wind = w
        super().__init__(obstacles, margin)

    def _times(self, a: FloatArray, b: FloatArray) -> FloatArray:
        return np.maximum(travel_times(b - a, self.airspeed_mps, self.wind), 1e-300)

    def _graph(self, pts: Sequence[Point]) -> tuple[int, object, list[bool]]:
        """The directed graph of the vertices and the endpoints ``pts`` (node ``n + k``):
        vertex edges both ways, each endpoint to and from the vertices it sees, and the
        free direct segments between endpoints, each with its own time."""
        n = len(self._vs)
        xy = self._vs.xy
        ok = [self._blocker.point_free(p) for p in pts]
        rows: list[npt.NDArray[np.int64]] = [self._ei, self._ej]
        cols: list[npt.NDArray[np.int64]] = [self._ej, self._ei]
        ws: list[FloatArray] = [self._times(xy[self._ei], xy[self._ej])]
        ws.append(self._times(xy[self._ej], xy[self._ei]))
        for k, p in enumerate(pts):
            if not ok[k]:
                continue
            vi, _ = self._sees(p)
            node = np.full(len(vi), n + k, dtype=np.int64)
            here = np.broadcast_to(np.asarray(p, dtype=np.float64), (len(vi), 2))
            rows += [node, vi]
            cols += [vi, node]
            ws += [self._times(here, xy[vi]), self._times(xy[vi], here)]
        live = [k for k in range(len(pts)) if ok[k]]
        if len(live) > 1:
            ka, kb = np.triu_indices(len(live), k=1)
            la = np.asarray(live)[ka]
            lb = np.asarray(live)[kb]
            P = np.asarray(pts, dtype=np.float64)
            free = self._blocker.segments_free(P[la], P[lb])
            la, lb = la[free], lb[free]
            rows += [n + la, n + lb]
            cols += [n + lb, n + la]
            ws += [self._times(P[la], P[lb]), self._times(P[lb], P[la])]
        m = n + len(pts)
        graph = coo_matrix(
            (np.concatenate(ws), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m)
        ).tocsr()
        return n, graph, ok

    def times(self, origins: Sequence[Point], destinations: Sequence[Point]) -> FloatArray:
        """Matrix ``[i, j]`` of least flight times (s) origin i -> destination j; inf where
        no path or an endpoint is not free (as :meth:`lengths` for metres)."""
        om = self.obstacle_map
        os_, ds = local_endpoints(om, origins, destinations)
        self._sync()
        out = np.full((len(os_), len(ds)), np.inf)
        if not os_ or not ds:
            return out
        n, graph, ok = self._graph(os_ + ds)
        src = [k for k in range(len(os_)) if ok[k]]
        if src:
            dist = dijkstra(graph, directed=True, indices=[n + k for k in src])
            for r, k in enumerate(src):
                out[k] = dist[r, n + len(os_) :]
        for k, o in enumerate(os_):
            for j, d in enumerate(ds):
                if not ok[len(os_) + j]:
                    out[k, j] = np.inf
                elif o == d and ok[k]:
                    out[k, j] = 0.0
        return out

    def plan(self, start: Point, goal: Point, budget_s: float | None = None) -> PlanResult:
        """The time-shortest free path from ``start`` to ``goal`` (m); ``length`` in m."""
        t0 = time.perf_counter()
        m = self.obstacle_map
        s_w, g_w = as_point(start, "start"), as_point(goal, "goal")
        s, g = m.to_local(s_w, "start"), m.to_local(g_w, "goal")
        self._sync()
        bad = self._validate(s, g)
        if bad is not None:
            return PlanResult(bad, (), float("inf"), 0, time.perf_counter() - t0)
        n, graph, _ = self._graph([s, g])
        dist, pred = dijkstra(graph, directed=True, indices=n, return_predecessors=True)
        if not np.isfinite(dist[n + 1]):
            return PlanResult(PlanStatus.NO_PATH, (), float("inf"), 0, time.perf_counter() - t0)
        chain = [n + 1]
        while chain[-1] != n:
            chain.append(int(pred[chain[-1]]))
        chain.reverse()
        xy = self._vs.xy
        local = dedup_path(
            tuple(
                s if k == n else g if k == n + 1 else (float(xy[k, 0]), float(xy[k, 1]))
                for k in chain
            )
        )
        out = world_path(m, local, s_w, g_w)
        return PlanResult(
            PlanStatus.EXACT, out, polyline_length(local), 0, time.perf_counter() - t0
        )

    def path_time(self, path: Sequence[Point]) -> float:
        """Flight time (s) along ``path`` (m) in this planner's wind."""
        return path_time_s(path, self.airspeed_mps, self.wind)
