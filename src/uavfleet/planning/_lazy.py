"""The intersection planner's single-query mechanism: lazy A* over the corners.

See :mod:`uavfleet.planning.intersection` for the procedure and why it is exact. Lengths
in metres, the obstacle map's local frame.

Where the time goes (profiled with cProfile on generated maps, 2 m margin; a query
closes a median of 18 corners at 200 obstacles and 70-77 at 1000, up to ~1 250, and pops a
few times more open-list entries). In the pure-Python planner, a warm query on 200
obstacles spent about 45 % of its time in shapely segment tests (STRtree queries, ~0.1 ms
each, 0.5 ms for long lines at 1000 obstacles), 30 % in numpy candidate filters over every
corner (0.3 ms per expansion at 17 000 corners) and the rest in Python bookkeeping. Each
fix moved the time to the next item:

1. segment tests walk a uniform grid of obstacle edges and stop at the first edge met
   (a few µs): the candidate scans over all corners became most of the time;
2. bands of candidates (below) read a few hundred corners per expansion instead of all:
   the Python loop (heap operations and one kernel dispatch per pop, ~10 µs each) became
   most of the time;
3. the whole loop is compiled (:func:`uavfleet.planning._kernel.search`): what is left
   is the compiled work itself, about half candidate bands and half segment tests, plus
   ~0.1 ms of Python around a query (endpoint checks, the path).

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

import math

import numpy as np

from uavfleet.planning import _kernel as kern
from uavfleet.planning._common import ANGLE_EPS
from uavfleet.planning._corners import Corners
from uavfleet.world import Point

START = -1
# Bands of candidates (module doc): band k holds the candidates of a node x with
# ``f < g(x) + d(x) + s * BAND_GROWTH**k`` (and not in an earlier band), where d(x) is
# x's distance to the goal and ``s = BAND_SHARE * d(x) + BAND_M``.
BAND_SHARE = 0.02
BAND_M = 1.0
BAND_GROWTH = 4.0


_warm = False


def warm_up() -> None:
    """Load the compiled search once per process (from numba's cache, or compiling it),
    so that the first query is not charged for it."""
    global _warm
    if _warm:
        return
    from shapely.geometry import box

    corners = Corners(1e-7)
    corners.sync([box(0.0, 0.0, 1.0, 1.0)])
    search(corners, (-1.0, 0.5), (2.0, 0.5), math.inf)
    _warm = True


class Timeout(Exception):
    """The search's deadline passed."""


def search(
    corners: Corners, start: Point, goal: Point, deadline: float
) -> tuple[float, int, int, dict[int, int]]:
    """Lazy A* from the free point ``start`` to the free point ``goal``
    (:func:`uavfleet.planning._kernel.search`). Returns the length (inf if none), the
    last corner before the goal (``START`` for the straight line), the number of closed
    corners and the parent map (closed corner -> corner or ``START``). :class:`Timeout`
    once ``deadline`` (``time.perf_counter``) has passed."""
    X, Y, upx, upy, unx, uny = corners.cols
    e, c = corners.grid, corners.points
    status, length, last, n_closed, e.tick, par = kern.search(
        float(start[0]), float(start[1]), float(goal[0]), float(goal[1]),
        X, Y, upx, upy, unx, uny, corners.alive,
        e.ax, e.ay, e.bx, e.by, e.x0, e.y0, e.inv, e.nx, e.ny, e.start, e.items, e.stamp, e.tick,
        c.x0, c.y0, c.inv, c.nx, c.ny, c.start, c.items,
        ANGLE_EPS, BAND_SHARE, BAND_M, BAND_GROWTH, min(deadline, 1e300),
    )  # fmt: skip
    if status == 1:
        raise Timeout
    n = len(X)
    done = np.nonzero(par[:n] >= 0)[0]
    ups = par[done]
    parent = {START: START}
    parent.update(zip(done.tolist(), np.where(ups == n, START, ups).tolist(), strict=True))
    last = START if last == n else int(last)
    return (float(length) if math.isfinite(length) else math.inf), last, int(n_closed), parent
