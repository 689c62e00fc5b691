"""Shared machinery of the planners: input conversion, the candidate vertices of the
inflated map with their tangent geometry, the segment checker and the free-space regions.

Frame and units: the local east-north frame of :mod:`uavfleet.world`, metres. The
planners work in the obstacle map's local frame (:attr:`ObstacleMap.origin`, so maps far
from (0, 0) keep their tolerances): points are translated on the way in
(:meth:`ObstacleMap.to_local`, an :class:`InputError` for a point too far from the map)
and paths on the way out (:func:`world_path`).

Semantics (the same as :class:`uavfleet.geometry.ObstacleIndex`): a point or segment is
free when it does not reach deeper than ``tol`` into the interior of any inflated
polygon; running along an edge or through a vertex is free. Internally each polygon is
eroded by ``tol`` once and "blocked" means "intersects the eroded polygon".

Candidate vertices. A shortest path among polygons is a polyline whose interior
vertices are *convex* vertices of the obstacles (the obstacle's interior angle there is
below 180°), and every segment of it is *tangent* at each obstacle vertex it ends on
(both ring neighbours of that vertex lie on one side of the segment's line). Rings are
oriented so the obstacle material is always on the left (exterior counter-clockwise,
holes clockwise); a vertex is convex when its ring turns left there.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Point as ShPoint
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from uavfleet.errors import InputError
from uavfleet.geometry import ObstacleMap
from uavfleet.geometry.obstacle_map import PolygonLike
from uavfleet.planning._endpoints import as_point as as_point  # re-exported
from uavfleet.planning._endpoints import local_endpoints as local_endpoints
from uavfleet.planning.base import PlanStatus
from uavfleet.world import Point

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

ObstaclesLike = ObstacleMap | Mapping[str, PolygonLike] | Iterable[PolygonLike]

# Angular slack (sine of the angle) of the tangency and tautness tests. They only prune
# candidates, so erring towards "keep" is always safe: the segment check decides.
ANGLE_EPS = 1e-9
# Consecutive ring points closer than this (m) are one point.
DEDUP_M = 1e-9


def checked_polygon(p: object, where: str) -> Polygon:
    if isinstance(p, Polygon):
        poly = p
    else:
        try:
            pts = [as_point(q, where) for q in p]  # type: ignore[attr-defined]
        except TypeError:
            raise InputError(f"{where}: expected a polygon or a list of (x, y)") from None
        if len(pts) < 3:
            raise InputError(f"{where}: a polygon needs at least 3 vertices, got {len(pts)}")
        poly = Polygon(pts)
    if poly.is_empty:
        raise InputError(f"{where}: empty polygon")
    coords = np.asarray(shapely.get_coordinates(poly))
    if not np.isfinite(coords).all():
        raise InputError(f"{where}: coordinates must be finite")
    if poly.area <= 0.0:
        raise InputError(f"{where}: polygon has zero area")
    return poly


def margin_keyword(margin_m: float, margin: float | None, owner: str) -> float:
    """The margin (m) a planner was given: ``margin_m``, or the deprecated keyword
    ``margin`` (a :class:`FutureWarning`; it is removed in the next release)."""
    if margin is None:
        return margin_m
    warnings.warn(
        f"{owner}: the keyword 'margin' is deprecated, use 'margin_m' (m)",
        FutureWarning,
        stacklevel=3,
    )
    return margin


def as_obstacle_map(obstacles: ObstaclesLike, margin_m: float) -> ObstacleMap:
    """An :class:`ObstacleMap` from polygons ([(x, y), ...] or shapely), a mapping
    id → polygon, inflated by ``margin_m`` (m), or an existing map (used as is: its own
    margin applies)."""
    if isinstance(obstacles, ObstacleMap):
        return obstacles
    if not (isinstance(margin_m, int | float) and math.isfinite(margin_m) and margin_m >= 0):
        raise InputError(f"margin_m: must be a finite number >= 0 (m), got {margin_m!r}")
    if isinstance(obstacles, Polygon):
        obstacles = [obstacles]
    if isinstance(obstacles, Mapping):
        items = {str(k): checked_polygon(v, f"obstacles[{k!r}]") for k, v in obstacles.items()}
        return ObstacleMap(items, margin=float(margin_m))
    polys = [checked_polygon(p, f"obstacles[{i}]") for i, p in enumerate(obstacles)]
    return ObstacleMap(polys, margin=float(margin_m))


def world_path(m: ObstacleMap, path: Sequence[Point], s: Point, g: Point) -> tuple[Point, ...]:
    """A path found in the map's local frame back in world coordinates, with the exact
    world start ``s`` and goal ``g`` at its ends (empty stays empty)."""
    if not path:
        return ()
    if m.origin == (0.0, 0.0):
        return dedup_path((s, *path[1:-1], g))
    return dedup_path((s, *(m.to_world(q) for q in path[1:-1]), g))


def dedup_path(path: Sequence[Point]) -> tuple[Point, ...]:
    """``path`` without consecutive repeated vertices (first and last kept)."""
    out: list[Point] = []
    for q in path:
        if not out or out[-1] != q:
            out.append(q)
    if len(out) == 1 and len(path) > 1:
        out.append(path[-1])
    return tuple(out)


def polyline_length(path: Sequence[Point]) -> float:
    """Length (m) of the polyline through ``path``."""
    if len(path) < 2:
        return 0.0
    a = np.asarray(path, dtype=float)
    return float(np.hypot(*(a[1:] - a[:-1]).T).sum())


def _ring_vertices(coords: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Ring points without closing duplicate and repeats, with their previous/next points."""
    pts = coords[:-1] if len(coords) > 1 and np.array_equal(coords[0], coords[-1]) else coords
    keep: list[FloatArray] = []
    for q in pts:
        if not keep or math.dist(keep[-1], q) > DEDUP_M:
            keep.append(q)
    while len(keep) > 1 and math.dist(keep[0], keep[-1]) <= DEDUP_M:
        keep.pop()
    x = np.asarray(keep, dtype=float).reshape(-1, 2)
    return x, np.roll(x, 1, axis=0), np.roll(x, -1, axis=0)


class EditableMap:
    """``add_obstacle``/``remove_obstacle`` for a planner over :attr:`obstacle_map`: the map
    changes, then the planner's ``_sync`` brings its own caches up to the map's version
    (a local repair or a rebuild, the planner's choice)."""

    obstacle_map: ObstacleMap

    def _sync(self) -> None:
        raise NotImplementedError

    def add_obstacle(self, oid: str, polygon: PolygonLike) -> None:
        """Add (or replace) a raw obstacle, inflated by the map's margin."""
        self.obstacle_map.add(oid, checked_polygon(polygon, f"obstacle {oid!r}"))
        self._sync()

    def remove_obstacle(self, oid: str) -> None:
        """Remove obstacle ``oid``."""
        if oid not in self.obstacle_map:
            raise InputError(f"obstacle {oid!r}: not on the map")
        self.obstacle_map.remove(oid)
        self._sync()


@dataclass
class VertexSet:
    """Convex vertices of oriented rings: positions ``xy`` and unit vectors towards the
    previous and next ring points ``up``/``un`` (all ``(n, 2)``)."""

    xy: FloatArray
    up: FloatArray
    un: FloatArray

    @staticmethod
    def empty() -> VertexSet:
        z = np.zeros((0, 2))
        return VertexSet(z, z.copy(), z.copy())

    def __len__(self) -> int:
        return len(self.xy)


def convex_vertices(polygon: Polygon, _key: object = None) -> VertexSet:
    """The convex vertices (free-space corners) of one inflated polygon, holes included.
    A second argument is ignored (it once labelled each vertex's component, which nothing
    read); callers may drop it."""
    poly = orient(polygon, sign=1.0)
    rings = [poly.exterior, *poly.interiors]
    xs, ups, uns = [], [], []
    for ring in rings:
        x, p, n = _ring_vertices(np.asarray(ring.coords, dtype=float))
        if len(x) < 3:
            continue
        ep, en = p - x, n - x
        lp = np.hypot(ep[:, 0], ep[:, 1])
        ln = np.hypot(en[:, 0], en[:, 1])
        ep /= lp[:, None]
        en /= ln[:, None]
        # left turn at x (material on the left): cross(x - p, n - x) > 0, i.e. the sine
        # cross(-ep, en) of the turning angle is positive
        turn = en[:, 0] * ep[:, 1] - en[:, 1] * ep[:, 0]
        convex = turn > 1e-12
        xs.append(x[convex])
        ups.append(ep[convex])
        uns.append(en[convex])
    if not xs:
        return VertexSet.empty()
    xy = np.concatenate(xs)
    return VertexSet(xy, np.concatenate(ups), np.concatenate(uns))


def concat(sets: Sequence[VertexSet]) -> VertexSet:
    sets = [s for s in sets if len(s)]
    if not sets:
        return VertexSet.empty()
    return VertexSet(
        np.concatenate([s.xy for s in sets]),
        np.concatenate([s.up for s in sets]),
        np.concatenate([s.un for s in sets]),
    )


def _cross(ax: FloatArray, ay: FloatArray, bx: FloatArray, by: FloatArray) -> FloatArray:
    return np.asarray(ax * by - ay * bx, dtype=float)


def tangent_at(
    dx: FloatArray, dy: FloatArray, up: FloatArray, un: FloatArray, eps: float = ANGLE_EPS
) -> BoolArray:
    """Whether the lines of direction (``dx``, ``dy``) (unit vectors) through vertices with
    neighbour directions ``up``/``un`` are tangent there (both neighbours on one side)."""
    a1 = _cross(dx, dy, up[..., 0], up[..., 1])
    a2 = _cross(dx, dy, un[..., 0], un[..., 1])
    crossing = ((a1 > eps) & (a2 < -eps)) | ((a1 < -eps) & (a2 > eps))
    return np.asarray(~crossing)


def material_side(dx: float, dy: float, up: FloatArray, un: FloatArray) -> float:
    """+1 if the obstacle at a vertex lies left of a tangent line of direction (dx, dy),
    -1 if right, 0 if undecided."""
    s = float(dx * up[1] - dy * up[0]) + float(dx * un[1] - dy * un[0])
    if s > ANGLE_EPS:
        return 1.0
    if s < -ANGLE_EPS:
        return -1.0
    return 0.0


def unit(d: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit components and lengths of an ``(n, 2)`` array of vectors (zero stays zero)."""
    length = np.hypot(d[..., 0], d[..., 1])
    safe = np.where(length > 0, length, 1.0)
    return d[..., 0] / safe, d[..., 1] / safe, length


# Slack (m) of the disk tests in :meth:`Blocker.segments_free`: only a segment clearly
# inside an eroded polygon's inscribed disk or clearly outside its enclosing disk is
# decided without the exact shapely predicate.
DISK_SLACK_M = 1e-6


def _disks(g: object) -> tuple[float, float, float, float]:
    """``(cx, cy, r, R)`` (m) of a geometry: a disk of radius ``r`` around ``c`` inside it
    (``r = -1`` if none is known) and one of radius ``R`` containing it (``R = -1`` if it
    is empty)."""
    geom = g
    if shapely.is_empty(geom):
        return 0.0, 0.0, -1.0, -1.0
    coords = np.asarray(shapely.get_coordinates(geom))
    parts = list(getattr(geom, "geoms", [geom]))
    big = max(parts, key=lambda q: float(q.area))
    r = -1.0
    try:
        circle = shapely.maximum_inscribed_circle(big)
        cc = np.asarray(shapely.get_coordinates(circle))
        c = cc[0]
        if shapely.contains_xy(geom, float(c[0]), float(c[1])):
            r = float(shapely.distance(ShPoint(c), shapely.boundary(geom)))
    except shapely.errors.GEOSException:  # pragma: no cover - degenerate geometry
        c = coords.mean(axis=0)
    big_r = float(np.max(np.hypot(coords[:, 0] - c[0], coords[:, 1] - c[1])))
    return float(c[0]), float(c[1]), r, big_r


class Blocker:
    """Segment and point checks against eroded polygons (see the module doc), with the
    eroded copies cached per polygon object so a map change erodes only what changed."""

    chunk = 4_000  # lines per vectorised block (keeps the per-pair arrays in cache)

    def __init__(self, tol: float) -> None:
        self.tol = tol
        self._shrunk: dict[int, tuple[Polygon, object]] = {}
        # the disks of an eroded polygon (see ``_disks``), computed when first needed
        self._disk_of: dict[int, tuple[float, float, float, float]] = {}
        self._polys: list[Polygon] = []
        self._disks_ready = True
        self._tree: shapely.STRtree | None = None
        self._geoms: list[object] = []
        self._garr: npt.NDArray[np.object_] = np.zeros(0, dtype=object)
        self._cx: FloatArray = np.zeros(0)
        self._cy: FloatArray = np.zeros(0)
        self._r2: FloatArray = np.zeros(0)
        self._big2: FloatArray = np.zeros(0)

    def _entry(self, poly: Polygon) -> tuple[Polygon, object]:
        hit = self._shrunk.get(id(poly))
        if hit is None or hit[0] is not poly:
            g = shapely.buffer(poly, -self.tol, join_style="mitre")
            shapely.prepare(g)
            hit = (poly, g)
            self._shrunk[id(poly)] = hit
            self._disk_of.pop(id(poly), None)
        return hit

    def shrunk(self, poly: Polygon) -> object:
        return self._entry(poly)[1]

    def rebuild(self, polygons: Sequence[Polygon]) -> None:
        live = {id(p) for p in polygons}
        entries = [self._entry(p) for p in polygons]
        geoms = [e[1] for e in entries]
        self._shrunk = {k: v for k, v in self._shrunk.items() if k in live}
        self._disk_of = {k: v for k, v in self._disk_of.items() if k in live}
        self._polys = list(polygons)
        self._geoms = geoms
        self._garr = np.array(geoms, dtype=object)
        self._disks_ready = False  # the batch test computes them when it first runs
        self._tree = shapely.STRtree(geoms) if geoms else None

    def _ensure_disks(self) -> None:
        """The disks of every polygon for the batch test (a maximum inscribed circle each,
        the costly part of preparing a map, so only when a batch test needs them)."""
        if self._disks_ready:
            return
        for p, g in zip(self._polys, self._geoms, strict=True):
            if id(p) not in self._disk_of:
                self._disk_of[id(p)] = _disks(g)
        disk = np.array([self._disk_of[id(p)] for p in self._polys], dtype=float).reshape(-1, 4)
        self._cx, self._cy = disk[:, 0].copy(), disk[:, 1].copy()
        # squared radii with the slack: decided inside below r2, outside above big2
        r = disk[:, 2] - DISK_SLACK_M
        self._r2 = np.where(r > 0, r * r, -1.0)
        self._big2 = np.where(disk[:, 3] >= 0, (disk[:, 3] + DISK_SLACK_M) ** 2, -1.0)
        self._disks_ready = True

    def point_free(self, p: Point) -> bool:
        if self._tree is None:
            return True
        return len(self._tree.query(ShPoint(p), predicate="intersects")) == 0

    def points_free(self, pts: FloatArray) -> BoolArray:
        """Vectorised :meth:`point_free` over an ``(n, 2)`` array."""
        free = np.ones(len(pts), dtype=bool)
        if len(pts) and self._tree is not None:
            free[self._tree.query(shapely.points(pts), predicate="intersects")[0]] = False
        return free

    def segment_free(self, a: Point, b: Point) -> bool:
        if self._tree is None:
            return True
        if a == b:
            return self.point_free(a)
        line = shapely.linestrings([a, b])
        return len(self._tree.query(line, predicate="intersects")) == 0

    def segments_free(self, a: FloatArray, b: FloatArray) -> BoolArray:
        """Vectorised :meth:`segment_free` over ``(n, 2)`` arrays."""
        n = len(a)
        free = np.ones(n, dtype=bool)
        if n == 0 or self._tree is None:
            return free
        chunk = self.chunk
        for lo in range(0, n, chunk):
            pa, pb = a[lo : lo + chunk], b[lo : lo + chunk]
            lines = shapely.linestrings(np.stack([pa, pb], axis=1))
            if len(lines) < 32:
                idx = self._tree.query(lines, predicate="intersects")
                free[lo + idx[0]] = False
                continue
            self._ensure_disks()
            # many lines: bounding boxes from the tree; pairs decided by the polygon's
            # disks (a segment through the inscribed disk is blocked, one missing the
            # enclosing disk is not); the rest with the predicate, the (prepared) polygon
            # first, which is faster than preparing every line
            li, gi = self._tree.query(lines)
            ax, ay = pa[:, 0][li], pa[:, 1][li]
            d = pb - pa
            dd = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
            dx, dy, ddl = d[:, 0][li], d[:, 1][li], np.where(dd > 0, dd, 1.0)[li]
            ex, ey = self._cx[gi] - ax, self._cy[gi] - ay
            t = np.clip((ex * dx + ey * dy) / ddl, 0.0, 1.0)
            ex -= t * dx
            ey -= t * dy
            dist2 = ex * ex + ey * ey
            inside = dist2 < self._r2[gi]
            sure = np.zeros(len(lines), dtype=bool)
            sure[li[inside]] = True
            amb = ~inside & (dist2 <= self._big2[gi]) & ~sure[li]
            li, gi = li[amb], gi[amb]
            hit = shapely.intersects(self._garr[gi], lines[li])
            free[lo + li[hit]] = False
            free[lo + np.nonzero(sure)[0]] = False
        return free


@dataclass
class Regions:
    """Connected regions of free space: outside every polygon (-1) or inside one hole
    (pocket) of a merged polygon. Two free points are connected iff they share a region
    (a hole touching its own shell in a single point is treated as closed)."""

    holes: list[Polygon] = field(default_factory=list)
    tree: shapely.STRtree | None = None

    @staticmethod
    def of(polygons: Sequence[Polygon]) -> Regions:
        holes = [Polygon(r) for p in polygons for r in p.interiors]
        holes = [h for h in holes if h.area > 0]
        return Regions(holes, shapely.STRtree(holes) if holes else None)

    def locate(self, p: Point) -> int:
        if self.tree is None:
            return -1
        hits = self.tree.query(ShPoint(p), predicate="intersects")
        if len(hits) == 0:
            return -1
        return int(min(hits, key=lambda i: (self.holes[int(i)].area, int(i))))

    def locate_many(self, pts: FloatArray) -> IntArray:
        """Vectorised :meth:`locate` over an ``(n, 2)`` array."""
        out = np.full(len(pts), -1, dtype=np.int64)
        if self.tree is None or not len(pts):
            return out
        pi, hi = self.tree.query(shapely.points(pts), predicate="intersects")
        if len(pi):
            area = np.array([h.area for h in self.holes])[hi]
            order = np.lexsort((hi, area, pi))  # per point: smallest hole, then lowest id
            pi, hi = pi[order], hi[order]
            first = np.ones(len(pi), dtype=bool)
            first[1:] = pi[1:] != pi[:-1]
            out[pi[first]] = hi[first]
        return out


def screen(
    blocker: Blocker,
    regions: Regions,
    s: Point,
    g: Point,
    deadline: float,
    ends_free: bool = False,
    line_blocked: bool = False,
) -> tuple[PlanStatus, tuple[Point, ...]] | None:
    """The answers every planner gives before searching (local frame): an endpoint not
    free (not asked with ``ends_free``: the caller has the map's index say so), the budget
    already spent, a free straight line (not asked with ``line_blocked``: the caller found
    the line blocked), or endpoints in different free regions; ``None`` when a search is
    needed."""
    if not ends_free and not blocker.point_free(s):
        return PlanStatus.INVALID_START, ()
    if not ends_free and not blocker.point_free(g):
        return PlanStatus.INVALID_GOAL, ()
    if time.perf_counter() >= deadline:
        return PlanStatus.TIMEOUT, ()
    if s == g or (not line_blocked and blocker.segment_free(s, g)):
        return PlanStatus.EXACT, (s, g)
    if regions.locate(s) != regions.locate(g):
        return PlanStatus.NO_PATH, ()
    return None
