"""Compiled distance tests of the flyable planner's verifier (:mod:`uavfleet.planning._verify`).

The obstacles are flat arrays of edges (every ring of every polygon, holes included), the
edges of polygon ``k`` at ``off[k]:off[k + 1]``, with one bounding box per polygon. A query
is a point, a segment or a closed polygon (the thin polygons around an arc, built here the
way :meth:`~uavfleet.planning._verify.ShapelyVerifier.arc_region` builds them); it is
*blocked* when its distance to some polygon is at most ``lim`` (m): zero when the two meet
(an edge crosses an edge, or one contains a vertex of the other), else the least
segment-segment distance. ``lim`` is the margin plus a sliver (``SLIVER``), so a query the
shapely check passes with less than that sliver to spare may be refused here, never the
other way round. Lengths in metres; numba compiles the loops (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

Arr = npt.NDArray[np.float64]
IntArr = npt.NDArray[np.int64]
SLIVER = 1e-9  # m: how much more conservative than the shapely check these tests may be


@njit(cache=True)
def _pt_seg(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance (m) from ``p`` to the closed segment ``ab``."""
    dx = bx - ax
    dy = by - ay
    l2 = dx * dx + dy * dy
    if l2 <= 0.0:
        return math.hypot(px - ax, py - ay)
    t = ((px - ax) * dx + (py - ay) * dy) / l2
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    return math.hypot(ax + t * dx - px, ay + t * dy - py)


@njit(cache=True)
def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> int:
    v = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    if v > 0.0:
        return 1
    if v < 0.0:
        return -1
    return 0


@njit(cache=True)
def _seg_seg(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float
) -> float:
    """Distance (m) between the closed segments ``ab`` and ``cd`` (0 when they meet)."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return 0.0
    # touching, collinear or apart: the least endpoint-to-segment distance (0 when touching)
    d = _pt_seg(ax, ay, cx, cy, dx, dy)
    d = min(d, _pt_seg(bx, by, cx, cy, dx, dy))
    d = min(d, _pt_seg(cx, cy, ax, ay, bx, by))
    return min(d, _pt_seg(dx, dy, ax, ay, bx, by))


@njit(cache=True)
def _inside_edges(
    px: float, py: float, ex0: Arr, ey0: Arr, ex1: Arr, ey1: Arr, lo: int, hi: int
) -> bool:
    """Even-odd test of ``p`` against the edges ``lo:hi`` (every ring of a polygon)."""
    inside = False
    for e in range(lo, hi):
        ay = ey0[e]
        by = ey1[e]
        if (ay > py) != (by > py):
            x = ex0[e] + (py - ay) * (ex1[e] - ex0[e]) / (by - ay)
            if px < x:
                inside = not inside
    return inside


@njit(cache=True)
def _inside_ring(px: float, py: float, qx: Arr, qy: Arr) -> bool:
    """Even-odd test of ``p`` against the closed ring ``q`` (no repeated last vertex)."""
    n = len(qx)
    inside = False
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        ay = qy[i]
        by = qy[j]
        if (ay > py) != (by > py):
            x = qx[i] + (py - ay) * (qx[j] - qx[i]) / (by - ay)
            if px < x:
                inside = not inside
    return inside


@njit(cache=True)
def blocked(
    qx: Arr,
    qy: Arr,
    closed: bool,
    lim: float,
    ex0: Arr,
    ey0: Arr,
    ex1: Arr,
    ey1: Arr,
    off: IntArr,
    bb: Arr,
) -> bool:
    """Whether the query (vertices ``qx, qy``: a point, a polyline, or a closed polygon
    when ``closed``) comes within ``lim`` (m) of a polygon."""
    n = len(qx)
    if n == 0:
        return False
    qx0 = qx.min() - lim
    qy0 = qy.min() - lim
    qx1 = qx.max() + lim
    qy1 = qy.max() + lim
    m = n if (closed and n > 2) else n - 1  # query edges i -> i + 1 (mod n when closed)
    for k in range(len(off) - 1):
        if bb[k, 0] > qx1 or bb[k, 2] < qx0 or bb[k, 1] > qy1 or bb[k, 3] < qy0:
            continue
        lo = off[k]
        hi = off[k + 1]
        if hi <= lo:
            continue
        if _inside_edges(qx[0], qy[0], ex0, ey0, ex1, ey1, lo, hi):
            return True
        if closed and n > 2 and _inside_ring(ex0[lo], ey0[lo], qx, qy):
            return True
        for e in range(lo, hi):
            ax = ex0[e]
            ay = ey0[e]
            bx = ex1[e]
            by = ey1[e]
            if min(ax, bx) > qx1 or max(ax, bx) < qx0 or min(ay, by) > qy1 or max(ay, by) < qy0:
                continue
            if m == 0:
                if _pt_seg(qx[0], qy[0], ax, ay, bx, by) <= lim:
                    return True
                continue
            for i in range(m):
                j = i + 1 if i + 1 < n else 0
                if _seg_seg(qx[i], qy[i], qx[j], qy[j], ax, ay, bx, by) <= lim:
                    return True
    return False


@njit(cache=True)
def line_blocked(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    lim: float,
    ex0: Arr,
    ey0: Arr,
    ex1: Arr,
    ey1: Arr,
    off: IntArr,
    bb: Arr,
) -> bool:
    """:func:`blocked` for the segment ``ab`` (a point when ``a == b``) without arrays."""
    n = 1 if (ax == bx and ay == by) else 2
    qx = np.empty(n)
    qy = np.empty(n)
    qx[0] = ax
    qy[0] = ay
    if n == 2:
        qx[1] = bx
        qy[1] = by
    return blocked(qx, qy, False, lim, ex0, ey0, ex1, ey1, off, bb)


@njit(cache=True)
def arc_blocked(
    cx: float,
    cy: float,
    r: float,
    a0: float,
    sweep: float,
    step: float,
    lim: float,
    ex0: Arr,
    ey0: Arr,
    ex1: Arr,
    ey1: Arr,
    off: IntArr,
    bb: Arr,
) -> bool:
    """Whether the arc (centre ``cx, cy``, radius ``r``, from angle ``a0`` through
    ``sweep``) is blocked, checked as the thin polygons of ``arc_region`` (pieces of at
    most 90°, chords at most ``step`` rad apart, between the inscribed chords and the
    circumscribed polyline)."""
    pieces = max(1, math.ceil(abs(sweep) / (0.5 * math.pi)))
    for k in range(pieces):
        p0 = a0 + sweep * k / pieces
        sw = sweep / pieces
        n = max(1, math.ceil(abs(sw) / step))
        r_out = r / math.cos(0.5 * abs(sw) / n)
        qx = np.empty(2 * (n + 1))
        qy = np.empty(2 * (n + 1))
        for i in range(n + 1):
            ang = p0 + sw * (i / n)
            c = math.cos(ang)
            s = math.sin(ang)
            qx[i] = cx + r_out * c
            qy[i] = cy + r_out * s
            qx[2 * n + 1 - i] = cx + r * c
            qy[2 * n + 1 - i] = cy + r * s
        if blocked(qx, qy, True, lim, ex0, ey0, ex1, ey1, off, bb):
            return True
    return False


@njit(cache=True)
def point_distance(
    px: float, py: float, ex0: Arr, ey0: Arr, ex1: Arr, ey1: Arr, off: IntArr, bb: Arr
) -> float:
    """Least distance (m) from ``p`` to a polygon (0 inside one; inf without polygons)."""
    best = np.inf
    for k in range(len(off) - 1):
        lo = off[k]
        hi = off[k + 1]
        if hi <= lo:
            continue
        gx = max(bb[k, 0] - px, 0.0, px - bb[k, 2])
        gy = max(bb[k, 1] - py, 0.0, py - bb[k, 3])
        if math.hypot(gx, gy) >= best:
            continue
        if _inside_edges(px, py, ex0, ey0, ex1, ey1, lo, hi):
            return 0.0
        for e in range(lo, hi):
            d = _pt_seg(px, py, ex0[e], ey0[e], ex1[e], ey1[e])
            if d < best:
                best = d
    return best


@njit(cache=True)
def point_state(
    x: float,
    y: float,
    lim: float,
    deep: float,
    ex0: Arr,
    ey0: Arr,
    ex1: Arr,
    ey1: Arr,
    off: IntArr,
    bb: Arr,
) -> int:
    """1 when ``(x, y)`` lies outside every polygon and farther than ``lim`` (m) from each
    (what :func:`line_blocked` calls clear for the point), 0 when it lies inside a polygon
    farther than ``deep`` (m) from that polygon's boundary, -1 otherwise."""
    state = 1
    for k in range(len(off) - 1):
        lo = off[k]
        hi = off[k + 1]
        if hi <= lo:
            continue
        if bb[k, 0] - lim > x or bb[k, 2] + lim < x or bb[k, 1] - lim > y or bb[k, 3] + lim < y:
            continue
        if _inside_edges(x, y, ex0, ey0, ex1, ey1, lo, hi):
            for e in range(lo, hi):  # deep inside: no edge within ``deep``
                ax = ex0[e]
                ay = ey0[e]
                bx = ex1[e]
                by = ey1[e]
                if (
                    min(ax, bx) - deep > x
                    or max(ax, bx) + deep < x
                    or min(ay, by) - deep > y
                    or max(ay, by) + deep < y
                ):
                    continue
                if _pt_seg(x, y, ax, ay, bx, by) <= deep:
                    return -1
            return 0
        for e in range(lo, hi):
            ax = ex0[e]
            ay = ey0[e]
            bx = ex1[e]
            by = ey1[e]
            if (
                min(ax, bx) - lim > x
                or max(ax, bx) + lim < x
                or min(ay, by) - lim > y
                or max(ay, by) + lim < y
            ):
                continue
            if _pt_seg(x, y, ax, ay, bx, by) <= lim:
                state = -1
                break
    return state


@njit(cache=True)
def points_state(
    px: Arr,
    py: Arr,
    lim: float,
    deep: float,
    ex0: Arr,
    ey0: Arr,
    ex1: Arr,
    ey1: Arr,
    off: IntArr,
    bb: Arr,
) -> npt.NDArray[np.int8]:
    """:func:`point_state` of every point."""
    out = np.empty(len(px), dtype=np.int8)
    for i in range(len(px)):
        out[i] = point_state(px[i], py[i], lim, deep, ex0, ey0, ex1, ey1, off, bb)
    return out


@njit(cache=True)
def segment_deep(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    lim: float,
    deep: float,
    ex0: Arr,
    ey0: Arr,
    ex1: Arr,
    ey1: Arr,
    off: IntArr,
    bb: Arr,
) -> bool:
    """Whether a point of the segment ``ab`` is found inside a polygon farther than
    ``deep`` (m) from its boundary (:func:`point_state` 0): the midpoints of the pieces
    between the segment's crossings with each nearby polygon's edges are tried. True is
    certain (such a point exists); False only means none was found."""
    x0 = min(ax, bx)
    x1 = max(ax, bx)
    y0 = min(ay, by)
    y1 = max(ay, by)
    dx = bx - ax
    dy = by - ay
    for k in range(len(off) - 1):
        lo = off[k]
        hi = off[k + 1]
        if hi <= lo:
            continue
        if bb[k, 0] > x1 or bb[k, 2] < x0 or bb[k, 1] > y1 or bb[k, 3] < y0:
            continue
        ts = np.empty(hi - lo + 2)
        m = 0
        ts[m] = 0.0
        m += 1
        for e in range(lo, hi):
            cx = ex0[e]
            cy = ey0[e]
            fx = ex1[e] - cx
            fy = ey1[e] - cy
            den = dx * fy - dy * fx
            if den == 0.0:
                continue
            wx = cx - ax
            wy = cy - ay
            t = (wx * fy - wy * fx) / den
            u = (wx * dy - wy * dx) / den
            if 0.0 < t < 1.0 and 0.0 <= u <= 1.0:
                ts[m] = t
                m += 1
        ts[m] = 1.0
        m += 1
        tt = np.sort(ts[:m])  # without crossings: the whole segment, its midpoint tried
        for i in range(m - 1):
            f = 0.5 * (tt[i] + tt[i + 1])
            if point_state(ax + f * dx, ay + f * dy, lim, deep, ex0, ey0, ex1, ey1, off, bb) == 0:
                return True
    return False


@njit(cache=True)
def route_states(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    lim: float,
    deep: float,
    ex0: Arr,
    ey0: Arr,
    ex1: Arr,
    ey1: Arr,
    off: IntArr,
    bb: Arr,
) -> int:
    """:func:`point_state` of ``a`` and of ``b`` and what the segment ``ab`` is (1: not
    within ``lim`` of a polygon, as :func:`line_blocked` says; 0: :func:`segment_deep`;
    -1: neither) in one call, packed as ``9 * (sa + 1) + 3 * (sb + 1) + (line + 1)``."""
    sa = point_state(ax, ay, lim, deep, ex0, ey0, ex1, ey1, off, bb)
    sb = point_state(bx, by, lim, deep, ex0, ey0, ex1, ey1, off, bb)
    line = -1
    if not line_blocked(ax, ay, bx, by, lim, ex0, ey0, ex1, ey1, off, bb):
        line = 1
    elif segment_deep(ax, ay, bx, by, lim, deep, ex0, ey0, ex1, ey1, off, bb):
        line = 0
    return 9 * (sa + 1) + 3 * (sb + 1) + (line + 1)


def edges_of(
    rings_per_polygon: list[list[Arr]],
) -> tuple[Arr, Arr, Arr, Arr, IntArr, Arr]:
    """The flat edge arrays ``ex0, ey0, ex1, ey1``, offsets ``off`` and bounding boxes
    ``bb`` (minx, miny, maxx, maxy) of polygons given as lists of closed rings (arrays of
    shape ``(n, 2)``, first vertex repeated last)."""
    a: list[np.ndarray] = []
    b: list[np.ndarray] = []
    off = np.zeros(len(rings_per_polygon) + 1, dtype=np.int64)
    bb = np.zeros((len(rings_per_polygon), 4), dtype=np.float64)
    for k, rings in enumerate(rings_per_polygon):
        count = 0
        lo = np.array([np.inf, np.inf])
        hi = np.array([-np.inf, -np.inf])
        for ring in rings:
            if len(ring) < 2:
                continue
            a.append(ring[:-1])
            b.append(ring[1:])
            count += len(ring) - 1
            lo = np.minimum(lo, ring.min(axis=0))
            hi = np.maximum(hi, ring.max(axis=0))
        off[k + 1] = off[k] + count
        bb[k] = (lo[0], lo[1], hi[0], hi[1])
    pa = np.concatenate(a) if a else np.zeros((0, 2))
    pb = np.concatenate(b) if b else np.zeros((0, 2))
    return (
        np.ascontiguousarray(pa[:, 0], dtype=np.float64),
        np.ascontiguousarray(pa[:, 1], dtype=np.float64),
        np.ascontiguousarray(pb[:, 0], dtype=np.float64),
        np.ascontiguousarray(pb[:, 1], dtype=np.float64),
        off,
        bb,
    )
