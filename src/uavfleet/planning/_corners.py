"""What both mechanisms of the intersection planner share: the append-only table of the
map's convex corners, and the compiled segment test against the eroded obstacle edges.

Lengths in metres, the obstacle map's local frame.

Corner ids are append-only: when the map changes, the corners of the components that
went die (``alive`` False) and those of the new components are appended, so caches keyed
by corner id (the completed graph, the per-point visible sets) stay valid and are repaired
rather than rebuilt.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from uavfleet.planning import _kernel as kern
from uavfleet.planning._common import (
    ANGLE_EPS,
    Blocker,
    BoolArray,
    FloatArray,
    IntArray,
    convex_vertices,
)

# Grid cells (m) hold about this many edges on average; at most GRID_MAX_CELLS cells.
EDGES_PER_CELL = 2.0
POINTS_PER_CELL = 2.0
GRID_MAX_CELLS = 4_000_000


class EdgeGrid:
    """The edges of the eroded polygons of a :class:`Blocker` in a uniform grid, for
    compiled segment tests between free points (see :mod:`uavfleet.planning._kernel`)."""

    def __init__(self, geoms: Sequence[object]) -> None:
        e = _edges(geoms)
        self.ax, self.ay, self.bx, self.by = (np.ascontiguousarray(e[:, k]) for k in range(4))
        self.stamp = np.zeros(len(e), dtype=np.int64)
        self.tick = 0
        if len(e) == 0:
            self.x0 = self.y0 = 0.0
            self.inv, self.nx, self.ny = 1.0, 1, 1
            self.start = np.zeros(2, dtype=np.int64)
            self.items = np.zeros(0, dtype=np.int64)
            return
        lo = np.minimum(e[:, :2], e[:, 2:]).min(axis=0)
        hi = np.maximum(e[:, :2], e[:, 2:]).max(axis=0)
        w, h = max(float(hi[0] - lo[0]), 1e-9), max(float(hi[1] - lo[1]), 1e-9)
        cells = min(GRID_MAX_CELLS, max(1.0, len(e) / EDGES_PER_CELL))
        cell = max(np.sqrt(w * h / cells), max(w, h) / np.sqrt(GRID_MAX_CELLS))
        self.x0, self.y0 = float(lo[0]), float(lo[1])
        self.inv = 1.0 / cell
        self.nx = int(w * self.inv) + 1
        self.ny = int(h * self.inv) + 1
        box, count = kern.grid_count(
            self.ax, self.ay, self.bx, self.by, self.x0, self.y0, self.inv, self.nx, self.ny
        )
        self.start = np.cumsum(count)
        self.items = kern.grid_fill(box, self.start, self.nx, self.ny)

    def blocked(self, p: tuple[float, float], q: tuple[float, float]) -> bool:
        """Whether the segment between the free points ``p`` and ``q`` is blocked."""
        self.tick += 1
        return bool(
            kern.seg_blocked(
                p[0],
                p[1],
                q[0],
                q[1],
                self.ax,
                self.ay,
                self.bx,
                self.by,
                self.x0,
                self.y0,
                self.inv,
                self.nx,
                self.ny,
                self.start,
                self.items,
                self.stamp,
                self.tick,
            )
        )

    def free(self, a: FloatArray, b: FloatArray) -> BoolArray:
        """Which segments ``a[k]-b[k]`` (``(n, 2)``, free endpoints) are free."""
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        pa = np.ascontiguousarray(np.broadcast_to(a, b.shape), dtype=np.float64)
        pb = np.ascontiguousarray(b, dtype=np.float64)
        out = kern.segs_blocked(
            pa,
            pb,
            self.ax,
            self.ay,
            self.bx,
            self.by,
            self.x0,
            self.y0,
            self.inv,
            self.nx,
            self.ny,
            self.start,
            self.items,
            self.stamp,
            self.tick,
        )
        self.tick += len(pa) + 1
        return np.asarray(~out)


def _edges(geoms: Sequence[object]) -> FloatArray:
    """``(n, 4)`` rows ``ax, ay, bx, by`` of every ring edge of the (multi)polygons, every
    part included (an eroded polygon may split into several)."""
    if not len(geoms):
        return np.zeros((0, 4))
    parts = shapely.get_parts(np.asarray(geoms, dtype=object))
    rings = shapely.get_rings(parts)
    if len(rings) == 0:
        return np.zeros((0, 4))
    coords, idx = shapely.get_coordinates(rings, return_index=True)
    coords = np.asarray(coords, dtype=float)
    same = idx[1:] == idx[:-1]
    return np.hstack([coords[:-1][same], coords[1:][same]])


class PointGrid:
    """Corner ids in a uniform grid (the layout of :class:`EdgeGrid`), for the banded
    candidate scan of :func:`uavfleet.planning._kernel.candidates_band`."""

    def __init__(self, xy: FloatArray) -> None:
        x = np.ascontiguousarray(xy[:, 0]) if len(xy) else np.zeros(1)
        y = np.ascontiguousarray(xy[:, 1]) if len(xy) else np.zeros(1)
        self.x0, self.y0 = float(x.min()), float(y.min())
        w = max(float(x.max()) - self.x0, 1e-9)
        h = max(float(y.max()) - self.y0, 1e-9)
        cells = min(GRID_MAX_CELLS, max(1.0, len(x) / POINTS_PER_CELL))
        cell = max(np.sqrt(w * h / cells), max(w, h) / np.sqrt(GRID_MAX_CELLS))
        self.inv = 1.0 / cell
        self.nx = int(w * self.inv) + 1
        self.ny = int(h * self.inv) + 1
        box, count = kern.grid_count(x, y, x, y, self.x0, self.y0, self.inv, self.nx, self.ny)
        if not len(xy):
            box, count = box[:0], np.zeros_like(count)
        self.start = np.cumsum(count)
        self.items = kern.grid_fill(box, self.start, self.nx, self.ny)


class Corners:
    """The convex corners of the map's inflated polygons (append-only ids, module doc),
    their neighbour directions, the segment checks and the segment grid."""

    def __init__(self, tol: float) -> None:
        self.blocker = Blocker(tol)
        self.grid = EdgeGrid([])
        self.points = PointGrid(np.zeros((0, 2)))
        self.xy: FloatArray = np.zeros((0, 2))
        self.up: FloatArray = np.zeros((0, 2))
        self.un: FloatArray = np.zeros((0, 2))
        self.alive: BoolArray = np.zeros(0, dtype=bool)
        self.cols: tuple[FloatArray, ...] = ()
        self.comps: dict[int, tuple[Polygon, IntArray]] = {}

    def sync(self, polys: Sequence[Polygon]) -> tuple[list[Polygon], list[Polygon], int]:
        """Follow the map's components ``polys``: returns the components that went, those
        that came, and the first new corner id."""
        current = {id(p): p for p in polys}
        removed: list[Polygon] = []
        for key in list(self.comps):
            poly, ids = self.comps[key]
            if current.get(key) is not poly:
                self.alive[ids] = False
                removed.append(poly)
                del self.comps[key]
        added = [p for p in polys if id(p) not in self.comps]
        first_new = len(self.xy)
        xs, ups, uns = [self.xy], [self.up], [self.un]
        n = first_new
        for p in added:
            vs = convex_vertices(p, 0)
            self.comps[id(p)] = (p, np.arange(n, n + len(vs), dtype=np.int64))
            n += len(vs)
            xs.append(vs.xy)
            ups.append(vs.up)
            uns.append(vs.un)
        self.xy = np.concatenate(xs)
        self.up = np.concatenate(ups)
        self.un = np.concatenate(uns)
        self.alive = np.concatenate([self.alive, np.ones(n - first_new, dtype=bool)])
        self.cols = tuple(np.ascontiguousarray(a) for a in (*self.xy.T, *self.up.T, *self.un.T))
        self.blocker.rebuild(polys)
        self.grid = EdgeGrid([self.blocker.shrunk(p) for p in polys])
        self.points = PointGrid(self.xy)
        return removed, added, first_new

    def seen_from_point(self, p: FloatArray, itself: bool = True) -> IntArray:
        """Live corners whose segment to the free point ``p`` is tangent at the corner
        (a corner at ``p`` itself only if ``itself``)."""
        X, Y, upx, upy, unx, uny = self.cols
        ids, _ = kern.candidates(
            float(p[0]),
            float(p[1]),
            -2 if itself else -1,
            X,
            Y,
            upx,
            upy,
            unx,
            uny,
            self.alive,
            np.zeros(len(X), dtype=np.bool_),
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            np.inf,
            ANGLE_EPS,
        )
        return np.asarray(ids, dtype=np.int64)
