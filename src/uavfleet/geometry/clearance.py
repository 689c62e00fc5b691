# mypy: allow-untyped-defs
"""Clearance of points to polygon boundaries, compiled: the one clearance engine for code
that asks "how far is this point from that obstacle, and on which side" many times per
call (the potential-field avoider scores every sample of every candidate path with it).

A polygon (exterior and holes) becomes an *edge table* once (:func:`polygon_edges`),
rows ``(ax, ay, dx, dy, 1 / |d|^2, dx / dy)`` (m; ``dx / dy`` is 0 for horizontal edges),
one per boundary edge, ring after ring; several polygons' tables may be stacked and
addressed by row ranges ``e0:e1``. On such a table:

* :func:`signed_clearance`: the signed distance (m) from a point to the boundary,
  negative inside (even-odd rule over all rings, so a hole is outside), 0 on it;
* :func:`nearest_vector`: the vector (m) from a point to its nearest boundary point (ties:
  the first edge within a relative tolerance);
* :func:`signed_clearances`: :func:`signed_clearance` of many points (numpy in, numpy out).

Both take an offset ``(ox, oy)`` or none: a moving obstacle is its table shifted, without
rebuilding it. Caveat: the even-odd crossing test of a point exactly level (to rounding)
with a vertex compares the point's offset coordinate with the unshifted edge direction, so
there the shifted table and the translated polygon may disagree on the side (a
measure-zero case, decided alike by the avoider's numpy reference). The arithmetic is the plain one (projection clamped to the edge, squared
distances compared, one square root at the end), so a caller that needs decisions equal to
a numpy formulation of the same expressions gets them bit for bit; tested against shapely.

Compiled functions calling these from another module are cached by numba with their own
file's timestamp: after editing this file, clear the callers' ``__pycache__`` (numba does
not track a callee's changes across modules).

Frame and units: any planar frame, metres.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import shapely
from numba import njit
from shapely.geometry import Polygon

FloatArray = npt.NDArray[np.float64]

EDGE_COLUMNS = 6
"""Columns of an edge table: ``ax, ay, dx, dy, 1 / |d|^2, dx / dy``."""


@njit(cache=True)
def ring_edges(r):
    """Edge rows ``(n, 6)`` of one closed ring ``r`` ``(n + 1, 2)`` (m) and its bounding
    box ``x0, y0, x1, y1``."""
    n = r.shape[0] - 1
    rows = np.empty((n, 6))
    box = np.empty(4)
    box[0] = r[0, 0]
    box[1] = r[0, 1]
    box[2] = r[0, 0]
    box[3] = r[0, 1]
    for i in range(n):
        ax = r[i, 0]
        ay = r[i, 1]
        dx = r[i + 1, 0] - ax
        dy = r[i + 1, 1] - ay
        rows[i, 0] = ax
        rows[i, 1] = ay
        rows[i, 2] = dx
        rows[i, 3] = dy
        rows[i, 4] = 1.0 / max(dx * dx + dy * dy, 1e-300)
        rows[i, 5] = dx / dy if dy != 0.0 else 0.0
        box[0] = min(box[0], r[i + 1, 0])
        box[1] = min(box[1], r[i + 1, 1])
        box[2] = max(box[2], r[i + 1, 0])
        box[3] = max(box[3], r[i + 1, 1])
    return rows, box


def polygon_edges(poly: Polygon) -> tuple[FloatArray, tuple[float, float, float, float]]:
    """``poly``'s edge table (exterior, then each hole) and bounding box ``(x0, y0, x1,
    y1)`` (m). Raises ``ValueError`` for an empty polygon (it has no boundary)."""
    if poly.is_empty:
        raise ValueError("an empty polygon has no edges")
    if shapely.get_num_interior_rings(poly) == 0:
        rows, box = ring_edges(shapely.get_coordinates(poly))
        x0, y0, x1, y1 = box.tolist()
        return rows, (x0, y0, x1, y1)
    rings = [poly.exterior, *poly.interiors]
    parts = [ring_edges(np.asarray(r.coords, dtype=np.float64))[0] for r in rings]
    x0, y0, x1, y1 = poly.bounds
    return np.concatenate(parts), (float(x0), float(y0), float(x1), float(y1))


@njit(cache=True)
def signed_clearance(E, e0, e1, x, y, ox, oy):
    """Signed distance (m, negative inside, even-odd) from ``(x, y)`` to the boundary made
    of edge rows ``e0:e1`` of table ``E``, the edges shifted by ``(ox, oy)``."""
    best = math.inf
    odd = False
    for e in range(e0, e1):
        ax = E[e, 0] + ox
        ay = E[e, 1] + oy
        dx = E[e, 2]
        dy = E[e, 3]
        qax = x - ax
        qay = y - ay
        u = (qax * dx + qay * dy) * E[e, 4]
        if u < 0.0:
            u = 0.0
        elif u > 1.0:
            u = 1.0
        ex = u * dx - qax
        ey = u * dy - qay
        d2 = ex * ex + ey * ey
        if d2 < best:
            best = d2
        if ((qay < 0.0) != (qay < dy)) and (qax < qay * E[e, 5]):
            odd = not odd
    sd = math.sqrt(best)
    return -sd if odd else sd


@njit(cache=True)
def _edge_vector(E, e, x, y):
    """Vector (m) from ``(x, y)`` to the nearest point of edge row ``e``."""
    dx = E[e, 2]
    dy = E[e, 3]
    qax = x - E[e, 0]
    qay = y - E[e, 1]
    u = min(max((qax * dx + qay * dy) * E[e, 4], 0.0), 1.0)
    return u * dx - qax, u * dy - qay


@njit(cache=True)
def nearest_vector(E, e0, e1, x, y, tie):
    """Vector (m) from ``(x, y)`` to the nearest boundary point of edge rows ``e0:e1``
    (ties: the first edge whose squared distance is within ``tie * max(1, min)`` of the
    minimum)."""
    m = math.inf
    for e in range(e0, e1):
        ex, ey = _edge_vector(E, e, x, y)
        m = min(m, ex * ex + ey * ey)
    thr = m + tie * max(1.0, m)
    for e in range(e0, e1):  # the same values again: the first edge within the tolerance
        ex, ey = _edge_vector(E, e, x, y)
        if ex * ex + ey * ey <= thr:
            return ex, ey
    return 0.0, 0.0


@njit(cache=True)
def _signed_many(E, xy, out):
    for i in range(xy.shape[0]):
        out[i] = signed_clearance(E, 0, E.shape[0], xy[i, 0], xy[i, 1], 0.0, 0.0)


@njit(cache=True)
def _nearest_many(E, xy, tie, out):
    for i in range(xy.shape[0]):
        vx, vy = nearest_vector(E, 0, E.shape[0], xy[i, 0], xy[i, 1], tie)
        out[i, 0] = vx
        out[i, 1] = vy


def signed_clearances(edges: FloatArray, points: npt.ArrayLike) -> FloatArray:
    """:func:`signed_clearance` (m) of each of ``points`` ``(n, 2)`` to the whole table."""
    xy = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.empty(len(xy))
    _signed_many(np.ascontiguousarray(edges, dtype=np.float64), xy, out)
    return out


def nearest_vectors(edges: FloatArray, points: npt.ArrayLike, tie: float = 1e-12) -> FloatArray:
    """:func:`nearest_vector` (m) of each of ``points`` ``(n, 2)`` to the whole table."""
    xy = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.empty((len(xy), 2))
    _nearest_many(np.ascontiguousarray(edges, dtype=np.float64), xy, tie, out)
    return out
