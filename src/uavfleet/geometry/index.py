"""An obstacle index built once and queried many times.

Semantics and tolerance: a point or segment is *free* when it does not reach deeper than
``tol`` metres into the interior of any indexed polygon. Touching a boundary, running
along an edge or through a vertex is free; entering the interior is not. Internally each
polygon is eroded by ``tol`` (``buffer(-tol)``) once, and "enters the interior" means
"intersects the eroded polygon". The default ``tol`` (1e-7 m) is far above double
rounding at UTM-size coordinates (about 1e-10 m at 500 km) and far below any gap worth
flying through.

Queries use shapely's STRtree over prepared geometries, and the batch forms
(``are_free``, ``segments_free``) are vectorised over numpy arrays.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from shapely import STRtree
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from uavfleet.world import Point as XY

DEFAULT_TOL = 1e-7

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


class ObstacleIndex:
    """Read-only spatial index over (already inflated and merged) obstacle polygons."""

    def __init__(self, polygons: Iterable[Polygon], tol: float = DEFAULT_TOL) -> None:
        self._polys: tuple[Polygon, ...] = tuple(polygons)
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
        """The indexed polygons, in index order."""
        return self._polys

    def __len__(self) -> int:
        return len(self._polys)

    # -- points ---------------------------------------------------------------------------
    def is_free(self, p: XY) -> bool:
        """True when ``p`` lies outside every obstacle or on a boundary (within ``tol``)."""
        hits = self._tree.query(Point(p), predicate="intersects")
        return len(hits) == 0

    def are_free(self, points: npt.ArrayLike) -> BoolArray:
        """Vectorised :meth:`is_free` for an ``(n, 2)`` array of points."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        free = np.ones(len(pts), dtype=bool)
        if len(pts) and len(self._polys):
            idx = self._tree.query(shapely.points(pts), predicate="intersects")
            free[idx[0]] = False
        return free

    def containing(self, p: XY) -> int | None:
        """Index of the obstacle whose interior holds ``p`` (beyond ``tol``), else None."""
        hits = self._tree.query(Point(p), predicate="intersects")
        return int(min(hits)) if len(hits) else None

    def clearance(self, p: XY) -> float:
        """Distance (m) from ``p`` to the nearest obstacle; 0 inside one; inf on an empty map."""
        if not self._polys:
            return float("inf")
        pt = Point(p)
        i = self._tree_full.query_nearest(pt, all_matches=False)
        return float(self._polys[int(i[0])].distance(pt))

    # -- segments -------------------------------------------------------------------------
    def segment_free(self, a: XY, b: XY) -> bool:
        """True when the segment ``a``-``b`` does not enter any obstacle's interior."""
        if not self._polys:
            return True
        hits = self._tree.query(LineString([a, b]), predicate="intersects")
        return len(hits) == 0

    def segments_free(self, a: npt.ArrayLike, b: npt.ArrayLike) -> BoolArray:
        """Vectorised :meth:`segment_free` for ``(n, 2)`` arrays of start and end points."""
        pa = np.asarray(a, dtype=float).reshape(-1, 2)
        pb = np.asarray(b, dtype=float).reshape(-1, 2)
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
        return sorted(int(i) for i in self._tree.query(LineString([a, b]), predicate="intersects"))

    def first_hit(self, a: XY, b: XY) -> Hit | None:
        """The first obstacle the segment from ``a`` to ``b`` enters, and where; None if free.

        The entry point lies on the obstacle's boundary; ties between obstacles entered at
        the same distance go to the lower index.
        """
        cand = self.blocking(a, b)
        if not cand:
            return None
        line = LineString([a, b])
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
                    best = Hit(index=i, point=(float(pt.x), float(pt.y)), distance=float(d))
        if best is None:  # numerically degenerate: entered, but no part found
            i = cand[0]
            best = Hit(index=i, point=(float(a[0]), float(a[1])), distance=0.0)
        return best


def index_of(polygons: Sequence[Polygon], tol: float = DEFAULT_TOL) -> ObstacleIndex:
    """Build an :class:`ObstacleIndex` (convenience)."""
    return ObstacleIndex(polygons, tol)
