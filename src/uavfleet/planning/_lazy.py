"""The intersection planner's single-query mechanism: lazy A* over the corners.

See :mod:`uavfleet.planning.intersection` for the procedure and why it is exact. Lengths
in metres, the obstacle map's local frame.

Where the time goes (measured on generated maps, 2 m margin): before the compiled
kernels, a warm query on 200 obstacles spent about 45 % of its time in shapely segment
tests (STRtree queries, ~0.1 ms each, 0.5 ms for long lines at 1000 obstacles), 30 % in
numpy candidate filters over every corner (0.3 ms per expansion at 17 000 corners) and the
rest in Python bookkeeping; a query closes a median of 35 (200 obstacles) to 70 (1000)
corners, up to a few hundred. Now each segment test walks a uniform grid of obstacle edges
and stops at the first edge met (a few µs), and the candidates of an expansion come from
a compiled scan of the corners, so the per-expansion cost is dominated by the heap and
the call overheads.

Bands (partial expansion). Most candidates of an expansion are never popped: only those
with ``f <= L*``. So an expansion of ``x`` generates its candidates in bands of ``f``:
band ``k`` holds those with ``f < g(x) + d(x) + s * BAND_GROWTH**k`` (``d(x)`` the
distance to the goal, ``s = BAND_SHARE * d(x) + BAND_M``) not in an earlier band, read
from a grid of the corners over the ellipse ``|x - c| + |c - goal| < f - g(x)`` only;
an entry keyed by the band's upper ``f`` stands for the rest in the open list, and
popping it generates the next band. Every candidate not yet generated has an ``f`` at
least the key of that entry, so entries still leave the open list in non-decreasing
``f`` and the search is the same A* (same closed corners, same lengths); at 1000
obstacles a band reads a few hundred corners instead of 17 000.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from uavfleet.planning import _kernel as kern
from uavfleet.planning._common import ANGLE_EPS, FloatArray, IntArray, material_side
from uavfleet.planning._corners import Corners
from uavfleet.world import Point

START = -1
_GOAL, _BATCH, _MORE = 0, 1, 2
_KMAX = 1 << 16  # band index packing: corner * _KMAX + band
# Bands of candidates (module doc): band k holds the candidates of a node x with
# ``f < g(x) + d(x) + s * BAND_GROWTH**k`` (and not in an earlier band), where d(x) is
# x's distance to the goal and ``s = BAND_SHARE * d(x) + BAND_M``.
BAND_SHARE = 0.02
BAND_M = 1.0
BAND_GROWTH = 4.0


class Timeout(Exception):
    """The search's deadline passed."""


class _Batch:
    """The candidates of one expansion, sorted by f; ``k`` is the next one to pop."""

    __slots__ = ("f", "ids", "k", "u")

    def __init__(self, u: int, ids: IntArray, f: FloatArray) -> None:
        self.u, self.ids, self.f, self.k = u, ids, f, 0


def search(
    corners: Corners, start: Point, goal: Point, deadline: float
) -> tuple[float, int, int, dict[int, int]]:
    """Lazy A* from the free point ``start`` to the free point ``goal``. Returns the length
    (inf if none), the last corner before the goal (``START`` for the straight line), the
    number of closed corners and the parent map (corner -> corner or ``START``).
    :class:`Timeout` once ``deadline`` (``time.perf_counter``) has passed."""
    xy = corners.xy
    grid = corners.grid
    X, Y, upx, upy, unx, uny = corners.cols
    alive = corners.alive
    sx, sy = start
    gx_, gy_ = goal
    closed = np.zeros(len(xy), dtype=np.bool_)
    gcost: dict[int, float] = {START: 0.0}
    parent: dict[int, int] = {START: START}
    heap: list[tuple[float, int, int, int]] = []
    batches: list[_Batch] = []
    seq = 0
    ub = math.inf

    def pos(node: int) -> tuple[float, float]:
        return (sx, sy) if node == START else (float(X[node]), float(Y[node]))

    pts = corners.points
    seg = kern.seg_blocked
    e_ax, e_ay, e_bx, e_by = grid.ax, grid.ay, grid.bx, grid.by
    e_x0, e_y0, e_inv, e_nx, e_ny = grid.x0, grid.y0, grid.inv, grid.nx, grid.ny
    e_start, e_items, e_stamp = grid.start, grid.items, grid.stamp
    # per expanded node: its incoming direction and side (the tautness test), its
    # distance to the goal and the next band to generate
    dirs: dict[int, tuple[float, float, float, float]] = {}

    def band(x: int, k: int) -> None:
        """Generate the candidates of ``x`` in band ``k`` (module doc) and, unless it was
        the last, schedule band ``k + 1`` at the band's upper ``f``."""
        nonlocal seq
        px, py = pos(x)
        g = gcost[x]
        ddx, ddy, side, dist = dirs[x]
        slack = (BAND_SHARE * dist + BAND_M) * BAND_GROWTH**k
        f_lo = -math.inf if k == 0 else g + dist + slack / BAND_GROWTH
        f_hi = g + dist + slack
        ids, f, full = kern.candidates_band(
            px, py, x, X, Y, upx, upy, unx, uny, alive, closed, ddx, ddy, side, g, gx_, gy_,
            f_lo, f_hi, ub, ANGLE_EPS,
            pts.x0, pts.y0, pts.inv, pts.nx, pts.ny, pts.start, pts.items,
        )  # fmt: skip
        if len(ids):
            order = np.argsort(f, kind="stable")
            batches.append(_Batch(x, ids[order], f[order]))
            heapq.heappush(heap, (float(f[order[0]]), seq, _BATCH, len(batches) - 1))
            seq += 1
        if not full and f_hi < ub:
            heapq.heappush(heap, (f_hi, seq, _MORE, x * _KMAX + k + 1 if x >= 0 else -(k + 1)))
            seq += 1

    def expand(x: int) -> None:
        nonlocal ub, seq
        px, py = pos(x)
        g = gcost[x]
        dist = math.hypot(gx_ - px, gy_ - py)
        # DrawLine (Eq. 2): a free line to the goal is the only continuation worth having
        grid.tick += 1
        if not seg(
            px, py, gx_, gy_, e_ax, e_ay, e_bx, e_by, e_x0, e_y0, e_inv, e_nx, e_ny,
            e_start, e_items, e_stamp, grid.tick,
        ):  # fmt: skip
            fg = g + dist
            if fg < ub:
                ub = fg
                heapq.heappush(heap, (fg, seq, _GOAL, x))
                seq += 1
            return
        ddx = ddy = side = 0.0
        if x != START:
            qx, qy = pos(parent[x])
            dx, dy = px - qx, py - qy
            norm = math.hypot(dx, dy)
            if norm > 0:
                ddx, ddy = dx / norm, dy / norm
                side = material_side(ddx, ddy, corners.up[x], corners.un[x])
        dirs[x] = (ddx, ddy, side, dist)
        band(x, 0)

    expand(START)
    pops = 0
    n_closed = 0
    while heap:
        pops += 1
        if pops % 64 == 0 and time.perf_counter() >= deadline:
            raise Timeout
        f, _, kind, payload = heapq.heappop(heap)
        if kind == _GOAL:
            return f, payload, n_closed, parent
        if kind == _MORE:
            if payload < 0:
                band(START, -payload)
            else:
                band(payload // _KMAX, payload % _KMAX)
            continue
        b = batches[payload]
        u, ids, fs, k = b.u, b.ids, b.f, b.k
        b.k = k + 1
        if k + 1 < len(ids):
            heapq.heappush(heap, (float(fs[k + 1]), seq, _BATCH, payload))
            seq += 1
        w = int(ids[k])
        if closed[w]:
            continue
        wx, wy = float(X[w]), float(Y[w])
        ux, uy = (sx, sy) if u == START else (float(X[u]), float(Y[u]))
        grid.tick += 1
        if seg(
            ux, uy, wx, wy, e_ax, e_ay, e_bx, e_by, e_x0, e_y0, e_inv, e_nx, e_ny,
            e_start, e_items, e_stamp, grid.tick,
        ):  # fmt: skip
            continue
        closed[w] = True
        n_closed += 1
        gcost[w] = gcost[u] + math.hypot(wx - ux, wy - uy)
        parent[w] = u
        expand(w)
    return math.inf, START, n_closed, parent
