"""An obstacle index built once and queried many times.

Semantics and tolerance: a point or segment is *free* when it does not reach deeper than
``tol`` metres into the interior of any indexed polygon. Touching a boundary, running
along an edge or through a vertex is free; entering the interior is not. Internally each
polygon is eroded by ``tol`` (``buffer(-tol)``) once, and "enters the interior" means
"intersects the eroded polygon". The default ``tol`` (1e-7 m) is far above double
rounding at UTM-size coordinates (about 1e-10 m at 500 km) and far below any gap worth
flying through.

Local frame: far from (0, 0) (1e9 m and beyond) the float spacing exceeds ``tol``, so
the index works on polygons translated by an ``origin`` (see :func:`origin_of`) and
translates every query; answers are in world coordinates.

Queries use shapely's STRtree over prepared geometries, and the batch forms
(``are_free``, ``segments_free``) are vectorised over numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from shapely import STRtree
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from uavfleet.world import Point as XY

DEFAULT_TOL = 1e-7
# Maps whose coordinates all lie within this (m) of (0, 0) keep (0, 0) as their origin.
LOCAL_FRAME_FROM_M = 1e6

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class Hit:
    """Where a segment first enters an obstacle: the polygon's position in the index,
    the entry point (m) and its distance from the segment's start (m)."""

    index: int
    point: XY
    distance: float


def _parts(geom: BaseGeometry) -> list[BaseGeometry]:
    if geom.is_empty:
        return []
    if hasattr(geom, "geoms"):
        out: list[BaseGeometry] = []
        for g in geom.geoms:
            out.extend(_parts(g))
        return out
    return [geom]


def origin_of(polygons: Iterable[BaseGeometry]) -> XY:
    """A local frame's origin (m) for ``polygons``: (0, 0) for maps within
    ``LOCAL_FRAME_FROM_M`` of it, else the whole-metre centre of their bounds."""
    boxes = [p.bounds for p in polygons if not p.is_empty]
    boxes = [b for b in boxes if all(map(math.isfinite, b))]
    if not boxes:
        return (0.0, 0.0)
    x0, y0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
    x1, y1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
    if max(abs(x0), abs(y0), abs(x1), abs(y1)) <= LOCAL_FRAME_FROM_M:
        return (0.0, 0.0)
    return (float(round(x0 / 2 + x1 / 2)), float(round(y0 / 2 + y1 / 2)))


def _shift(g: BaseGeometry, dx: float, dy: float) -> BaseGeometry:
    return shapely.transform(g, lambda c: c + np.array([dx, dy]))


class ObstacleIndex:
    """Read-only spatial index over (already inflated and merged) obstacle polygons.

    ``polygons`` are in world coordinates (m), or, when ``origin`` is given, already in
    the local frame of that origin (what :class:`ObstacleMap` passes)."""

    def __init__(
        self, polygons: Iterable[Polygon], tol: float = DEFAULT_TOL, origin: XY | None = None
    ) -> None:
        given = tuple(polygons)
        if origin is None:
            origin = origin_of(given)
            self._world: tuple[Polygon, ...] | None = given
            if origin != (0.0, 0.0):
                given = tuple(_shift(p, -origin[0], -origin[1]) for p in given)
        else:
            self._world = given if origin == (0.0, 0.0) else None
        self.origin: XY = (float(origin[0]), float(origin[1]))
        self._polys: tuple[Polygon, ...] = given
        self.tol = tol
        arr = np.array(self._polys, dtype=object)
        shrunk = shapely.buffer(arr, -tol, join_style="mitre") if len(arr) else arr
        self._shrunk: tuple[BaseGeometry, ...] = tuple(shrunk)
        for g in self._shrunk:
            shapely.prepare(g)
        for p in self._polys:
            shapely.prepare(p)
        self._tree = STRtree(list(self._shrunk))
        self._tree_full = STRtree(list(self._polys))

    @property
    def polygons(self) -> tuple[Polygon, ...]:
        """The indexed polygons in world coordinates, in index order."""
        if self._world is None:
            ox, oy = self.origin
            self._world = tuple(_shift(p, ox, oy) for p in self._polys)
        return self._world

    def _loc(self, p: XY) -> XY:
        return (float(p[0]) - self.origin[0], float(p[1]) - self.origin[1])

    def _locs(self, pts: npt.ArrayLike) -> FloatArray:
        a = np.asarray(pts, dtype=float).reshape(-1, 2)
        return a - np.asarray(self.origin) if self.origin != (0.0, 0.0) else a

    def __len__(self) -> int:
        return len(self._polys)

    # -- points ---------------------------------------------------------------------------
    def is_free(self, p: XY) -> bool:
        """True when ``p`` lies outside every obstacle or on a boundary (within ``tol``)."""
        hits = self._tree.query(Point(self._loc(p)), predicate="intersects")
        return len(hits) == 0

    def are_free(self, points: npt.ArrayLike) -> BoolArray:
        """Vectorised :meth:`is_free` for an ``(n, 2)`` array of points."""
        pts = self._locs(points)
        free = np.ones(len(pts), dtype=bool)
        if len(pts) and len(self._polys):
            idx = self._tree.query(shapely.points(pts), predicate="intersects")
            free[idx[0]] = False
        return free

    def containing(self, p: XY) -> int | None:
        """Index of the obstacle whose interior holds ``p`` (beyond ``tol``), else None."""
        hits = self._tree.query(Point(self._loc(p)), predicate="intersects")
        return int(min(hits)) if len(hits) else None

    def clearance(self, p: XY) -> float:
        """Distance (m) from ``p`` to the nearest obstacle; 0 inside one; inf on an empty map."""
        if not self._polys:
            return float("inf")
        pt = Point(self._loc(p))
        i = self._tree_full.query_nearest(pt, all_matches=False)
        return float(self._polys[int(i[0])].distance(pt))

    # -- segments -------------------------------------------------------------------------
    def segment_free(self, a: XY, b: XY) -> bool:
        """True when the segment ``a``-``b`` does not enter any obstacle's interior."""
        if not self._polys:
            return True
        hits = self._tree.query(LineString([self._loc(a), self._loc(b)]), predicate="intersects")
        return len(hits) == 0

    def segments_free(self, a: npt.ArrayLike, b: npt.ArrayLike) -> BoolArray:
        """Vectorised :meth:`segment_free` for ``(n, 2)`` arrays of start and end points."""
        pa = self._locs(a)
        pb = self._locs(b)
        free = np.ones(len(pa), dtype=bool)
        if len(pa) and len(self._polys):
            lines = shapely.linestrings(np.stack([pa, pb], axis=1))
            idx = self._tree.query(lines, predicate="intersects")
            free[idx[0]] = False
        return free

    def blocking(self, a: XY, b: XY) -> list[int]:
        """Indices of every obstacle whose interior the segment ``a``-``b`` enters, sorted."""
        if not self._polys:
            return []
        line = LineString([self._loc(a), self._loc(b)])
        return sorted(int(i) for i in self._tree.query(line, predicate="intersects"))

    def first_hit(self, a: XY, b: XY) -> Hit | None:
        """The first obstacle the segment from ``a`` to ``b`` enters, and where; None if free.

        The entry point lies on the obstacle's boundary; ties between obstacles entered at
        the same distance go to the lower index.
        """
        cand = self.blocking(a, b)
        if not cand:
            return None
        line = LineString([self._loc(a), self._loc(b)])
        best: Hit | None = None
        for i in cand:
            shrunk = self._shrunk[i]
            inter = self._polys[i].intersection(line)
            for part in _parts(inter):
                if not shrunk.intersects(part):
                    continue  # a touch on the boundary, not an entry
                d = min(line.project(Point(c)) for c in part.coords)
                if best is None or d < best.distance - 1e-12:
                    pt = line.interpolate(d)
                    xy = (float(pt.x) + self.origin[0], float(pt.y) + self.origin[1])
                    best = Hit(index=i, point=xy, distance=float(d))
        if best is None:  # numerically degenerate: entered, but no part found
            i = cand[0]
            best = Hit(index=i, point=(float(a[0]), float(a[1])), distance=0.0)
        return best
