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
one compiled pass over the corners (tens of µs at 17 000), so the per-expansion cost is
dominated by the heap and the call overheads.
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
_GOAL, _BATCH = 0, 1
_NO_DIR = (0.0, 0.0, 0.0)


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

    def expand(x: int) -> None:
        nonlocal ub, seq
        px, py = pos(x)
        g = gcost[x]
        # DrawLine (Eq. 2): a free line to the goal is the only continuation worth having
        if not grid.blocked((px, py), goal):
            fg = g + math.hypot(gx_ - px, gy_ - py)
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
        ids, f = kern.candidates(
            px, py, x, X, Y, upx, upy, unx, uny, alive, closed, ddx, ddy, side, g, gx_, gy_, ub,
            ANGLE_EPS,
        )  # fmt: skip
        if len(ids) == 0:
            return
        order = np.argsort(f, kind="stable")
        batches.append(_Batch(x, ids[order], f[order]))
        heapq.heappush(heap, (float(f[order[0]]), seq, _BATCH, len(batches) - 1))
        seq += 1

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
        ux, uy = pos(u)
        if grid.blocked((ux, uy), (wx, wy)):
            continue
        closed[w] = True
        n_closed += 1
        gcost[w] = gcost[u] + math.hypot(wx - ux, wy - uy)
        parent[w] = u
        expand(w)
    return math.inf, START, n_closed, parent
