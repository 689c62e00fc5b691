"""Compiled inner loops of the intersection planner: segment tests against a uniform grid
of obstacle edges, and the candidate corners of one expansion.

Lengths in metres, the planner's local frame. Written as plain loops over flat arrays so
numba compiles them (``cache=True``: compiled once per machine, then loaded; compiling
from scratch takes tens of seconds, once).

One module of ~900 lines on purpose: these are the planner's only compiled loops, they
share one grid layout (``grid_count``/``grid_fill``, read by ``seg_blocked`` and
``candidates_band``), ``search`` and ``via_trees`` call the segment test, and the tree
kernels (``seen_many``, ``via_trees``, ``point_trees``, ``tree_affected``) must agree with
the single-query ones on tangency and visibility, so each is read beside the code it must
agree with; the Python around them lives in ``_corners``, ``_lazy`` and ``_trees``.

Segment test (``seg_blocked`` / ``segs_blocked``). The edges are those of the *eroded*
polygons of :class:`uavfleet.planning._common.Blocker` (every ring, holes included). A
segment whose two endpoints are free (outside every eroded polygon: the start, the goal
and the corners of the inflated polygons all are) is blocked iff it meets one of those
edges, closed segments, touching included: exactly ``intersects(eroded polygon)``, the
Blocker's predicate, for such endpoints. Each edge is registered in every grid cell its
bounding box overlaps; a segment visits, column by column, every cell its own extent in
that column overlaps. Both covers are padded by ``PAD`` cell sizes, so every edge a segment
meets shares a visited cell with it; a per-call stamp skips edges already tested. The
first edge met ends the walk.

Candidates (``candidates``): the tangency, tautness and ``f < ub`` filters of
:mod:`uavfleet.planning.intersection`, in one pass over the corners; ``candidates_band``
the same over one band of ``f`` (see :mod:`uavfleet.planning._lazy`).
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np
from numba import njit, objmode

PAD = 1e-6  # cover padding, in cell sizes


@njit(cache=True)
def _cell(v):
    """``floor(v)`` as an integer, ``v`` first clamped to a range that cannot overflow."""
    return math.floor(min(max(v, -2.0), 4.0e9))


@njit(cache=True)
def grid_count(ax, ay, bx, by, x0, y0, inv, nx, ny):
    """Cells ``[i0, i1] x [j0, j1]`` per edge and the number of edges per cell."""
    n = len(ax)
    box = np.empty((n, 4), dtype=np.int64)
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for e in range(n):
        lo_x = (min(ax[e], bx[e]) - x0) * inv - PAD
        hi_x = (max(ax[e], bx[e]) - x0) * inv + PAD
        lo_y = (min(ay[e], by[e]) - y0) * inv - PAD
        hi_y = (max(ay[e], by[e]) - y0) * inv + PAD
        i0 = max(0, min(nx - 1, _cell(lo_x)))
        i1 = max(0, min(nx - 1, _cell(hi_x)))
        j0 = max(0, min(ny - 1, _cell(lo_y)))
        j1 = max(0, min(ny - 1, _cell(hi_y)))
        box[e, 0], box[e, 1], box[e, 2], box[e, 3] = i0, i1, j0, j1
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                count[i * ny + j + 1] += 1
    return box, count


@njit(cache=True)
def grid_fill(box, start, nx, ny):
    """The edge ids of every cell, cell ``c``'s at ``items[start[c]:start[c + 1]]``."""
    items = np.empty(start[-1], dtype=np.int64)
    at = start[:-1].copy()
    for e in range(len(box)):
        for i in range(box[e, 0], box[e, 1] + 1):
            for j in range(box[e, 2], box[e, 3] + 1):
                c = i * ny + j
                items[at[c]] = e
                at[c] += 1
    return items


@njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _on(ax, ay, bx, by, cx, cy):
    """``c`` (collinear with ``a-b``) within the segment's bounding box."""
    return min(ax, bx) <= cx <= max(ax, bx) and min(ay, by) <= cy <= max(ay, by)


@njit(cache=True)
def _meets(px, py, qx, qy, ax, ay, bx, by):
    """Whether the closed segments ``p-q`` and ``a-b`` share a point."""
    d1 = _orient(px, py, qx, qy, ax, ay)
    d2 = _orient(px, py, qx, qy, bx, by)
    if (d1 > 0.0 and d2 > 0.0) or (d1 < 0.0 and d2 < 0.0):
        return False
    d3 = _orient(ax, ay, bx, by, px, py)
    d4 = _orient(ax, ay, bx, by, qx, qy)
    if (d3 > 0.0 and d4 > 0.0) or (d3 < 0.0 and d4 < 0.0):
        return False
    if d1 != 0.0 or d2 != 0.0 or d3 != 0.0 or d4 != 0.0:
        return True
    # collinear: overlapping extents
    return (
        _on(px, py, qx, qy, ax, ay)
        or _on(px, py, qx, qy, bx, by)
        or _on(ax, ay, bx, by, px, py)
        or _on(ax, ay, bx, by, qx, qy)
    )


@njit(cache=True)
def seg_blocked(px, py, qx, qy, ax, ay, bx, by, x0, y0, inv, nx, ny, start, items, stamp, tick):
    """Whether the segment ``p-q`` meets an edge (module doc). ``stamp`` (per edge) and
    ``tick`` (unique to this call) skip edges already tested."""
    lo_x = (min(px, qx) - x0) * inv - PAD
    hi_x = (max(px, qx) - x0) * inv + PAD
    if hi_x < 0.0 or lo_x > nx:
        return False
    i0 = max(0, _cell(lo_x))
    i1 = min(nx - 1, _cell(hi_x))
    dx = qx - px
    for i in range(i0, i1 + 1):
        # the segment's y-extent over the column [i, i + 1] (grid units)
        if dx != 0.0:
            xa = max(min(px, qx), x0 + i / inv)
            xb = min(max(px, qx), x0 + (i + 1) / inv)
            ya = py + (xa - px) / dx * (qy - py)
            yb = py + (xb - px) / dx * (qy - py)
        else:
            ya, yb = py, qy
        lo_y = (min(ya, yb) - y0) * inv - PAD
        hi_y = (max(ya, yb) - y0) * inv + PAD
        if hi_y < 0.0 or lo_y > ny:
            continue
        j0 = max(0, _cell(lo_y))
        j1 = min(ny - 1, _cell(hi_y))
        for j in range(j0, j1 + 1):
            c = i * ny + j
            for k in range(start[c], start[c + 1]):
                e = items[k]
                if stamp[e] == tick:
                    continue
                stamp[e] = tick
                if _meets(px, py, qx, qy, ax[e], ay[e], bx[e], by[e]):
                    return True
    return False


@njit(cache=True)
def segs_blocked(p, q, ax, ay, bx, by, x0, y0, inv, nx, ny, start, items, stamp, tick):
    """:func:`seg_blocked` for every row of the ``(n, 2)`` arrays ``p``, ``q``; ticks
    ``tick + 1 .. tick + n`` are used."""
    n = len(p)
    out = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        out[k] = seg_blocked(
            p[k, 0],
            p[k, 1],
            q[k, 0],
            q[k, 1],
            ax,
            ay,
            bx,
            by,
            x0,
            y0,
            inv,
            nx,
            ny,
            start,
            items,
            stamp,
            tick + 1 + k,
        )
    return out


@njit(cache=True)
def _separates(dx, dy, thr, upx, upy, unx, uny):
    a1 = dx * upy - dy * upx
    a2 = dx * uny - dy * unx
    return (a1 > thr and a2 < -thr) or (a1 < -thr and a2 > thr)


@njit(cache=True)
def candidates(
    px,
    py,
    x,
    X,
    Y,
    UPX,
    UPY,
    UNX,
    UNY,
    alive,
    closed,
    ddx,
    ddy,
    side,
    gx,
    goal_x,
    goal_y,
    ub,
    eps,
):
    """Candidate successors of the node at ``(px, py)`` and their ``f`` (m).

    ``x``: the node's corner id, or -1 for the start (a free point: only tangency at the
    candidate, and no candidate at the point itself; -2: the point itself kept). For a corner: tangent at both ends,
    not closed, and, when ``side`` is not 0, turning towards the corner's obstacle
    relative to the incoming unit direction ``(ddx, ddy)``. Every kept candidate has
    ``f = gx + |p - c| + |c - goal| < ub``."""
    n = len(X)
    ids = np.empty(n, dtype=np.int64)
    fs = np.empty(n, dtype=np.float64)
    m = 0
    for c in range(n):
        if not alive[c] or closed[c]:
            continue
        dx = X[c] - px
        dy = Y[c] - py
        length = math.sqrt(dx * dx + dy * dy)
        thr = eps * length
        if x >= 0:
            if not thr > 0.0:
                continue
            if _separates(dx, dy, thr, UPX[x], UPY[x], UNX[x], UNY[x]):
                continue
        elif x == -1 and dx == 0.0 and dy == 0.0:
            continue
        if _separates(dx, dy, thr, UPX[c], UPY[c], UNX[c], UNY[c]):
            continue
        if side != 0.0 and length > 0.0:
            turn = (ddx * dy - ddy * dx) / length * side
            if turn < -eps:
                continue
        f = gx + length + math.hypot(X[c] - goal_x, Y[c] - goal_y)
        if f < ub:
            ids[m] = c
            fs[m] = f
            m += 1
    return ids[:m], fs[:m]


@njit(cache=True)
def candidates_band(
    px,
    py,
    x,
    X,
    Y,
    UPX,
    UPY,
    UNX,
    UNY,
    alive,
    closed,
    ddx,
    ddy,
    side,
    gx,
    goal_x,
    goal_y,
    f_lo,
    f_hi,
    ub,
    eps,
    x0,
    y0,
    inv,
    nx,
    ny,
    start,
    items,
):
    """:func:`candidates` restricted to ``f_lo <= f < min(f_hi, ub)``, reading only the
    cells of the corner grid (``x0, y0, inv, nx, ny, start, items``, as for edges) that
    meet the ellipse ``|p - c| + |c - goal| < f_hi - gx`` (column by column: the
    ellipse's y-extent over each column, padded). When the ellipse's bounding box covers
    the whole grid, ``f_hi`` is lifted (every ``f >= f_lo`` is taken) and
    ``full`` is returned True: no later band is needed."""
    top = min(f_hi, ub)
    ids = np.empty(0, dtype=np.int64)
    fs = np.empty(0, dtype=np.float64)
    mx = my = hx = hy = b = ux = uy = 0.0
    qa = qb = qc = x_top = 0.0
    lo_x = hi_x = lo_y = hi_y = 0.0
    ex, ey = goal_x - px, goal_y - py
    dist = math.sqrt(ex * ex + ey * ey)
    a = 0.5 * (f_hi - gx)
    full = not (a < math.inf)
    if not full:
        if 2.0 * a <= dist:
            return ids, fs, False
        c2 = 0.25 * dist * dist
        b = math.sqrt(max(a * a - c2, 0.0))
        ux, uy = (ex / dist, ey / dist) if dist > 0.0 else (1.0, 0.0)
        hx = math.sqrt(a * a * ux * ux + b * b * uy * uy)
        hy = math.sqrt(a * a * uy * uy + b * b * ux * ux)
        mx, my = px + 0.5 * ex, py + 0.5 * ey
        lo_x = (mx - hx - x0) * inv - PAD
        hi_x = (mx + hx - x0) * inv + PAD
        lo_y = (my - hy - y0) * inv - PAD
        hi_y = (my + hy - y0) * inv + PAD
        full = lo_x <= 0.0 and lo_y <= 0.0 and hi_x >= nx and hi_y >= ny
    if full:
        top = ub
        i0, i1 = 0, nx - 1
    else:
        if hi_x < 0.0 or lo_x > nx or hi_y < 0.0 or lo_y > ny:
            return ids, fs, False
        i0 = max(0, _cell(lo_x))
        i1 = min(nx - 1, _cell(hi_x))
        # the ellipse s^2/a^2 + t^2/b^2 <= 1 (s along u, t across) over vertical lines:
        # A qy^2 + B qy + C <= 0 with q = point - centre
        b = max(b, 1e-9 * a + 1e-12)
        ia2, ib2 = 1.0 / (a * a), 1.0 / (b * b)
        qa = uy * uy * ia2 + ux * ux * ib2
        qb = 2.0 * ux * uy * (ia2 - ib2)
        qc = ux * ux * ia2 + uy * uy * ib2
        x_top = ux * uy * (a * a - b * b) / hy if hy > 0.0 else 0.0
    m = 0
    for i in range(i0, i1 + 1):
        if full:
            j0, j1 = 0, ny - 1
        else:
            # the ellipse's y-extent over the column (centre frame): at both ends of the
            # column (clamped into the ellipse) and at its top/bottom points if inside
            xa = max(x0 + i / inv - mx, -hx)
            xb = min(x0 + (i + 1) / inv - mx, hx)
            if xa > xb:
                continue
            y_lo, y_hi = math.inf, -math.inf
            for qx in (xa, xb):
                bb = qb * qx
                disc = max(bb * bb - 4.0 * qa * (qc * qx * qx - 1.0), 0.0)
                r = math.sqrt(disc)
                y_lo = min(y_lo, (-bb - r) / (2.0 * qa))
                y_hi = max(y_hi, (-bb + r) / (2.0 * qa))
            if xa <= x_top <= xb:
                y_hi = hy
            if xa <= -x_top <= xb:
                y_lo = -hy
            lo = (my + y_lo - y0) * inv - PAD
            hi = (my + y_hi - y0) * inv + PAD
            if hi < 0.0 or lo > ny:
                continue
            j0 = max(0, _cell(lo))
            j1 = min(ny - 1, _cell(hi))
        kk0, kk1 = start[i * ny + j0], start[i * ny + j1 + 1]
        if m + kk1 - kk0 > len(ids):
            grow = max(2 * len(ids), m + kk1 - kk0)
            ids2 = np.empty(grow, dtype=np.int64)
            fs2 = np.empty(grow, dtype=np.float64)
            ids2[:m] = ids[:m]
            fs2[:m] = fs[:m]
            ids, fs = ids2, fs2
        for k in range(kk0, kk1):
            c = items[k]
            if not alive[c] or closed[c]:
                continue
            dx = X[c] - px
            dy = Y[c] - py
            length = math.sqrt(dx * dx + dy * dy)
            hx_, hy_ = X[c] - goal_x, Y[c] - goal_y
            f = gx + length + math.sqrt(hx_ * hx_ + hy_ * hy_)
            if f < f_lo or not f < top:
                continue
            thr = eps * length
            if x >= 0:
                if not thr > 0.0:
                    continue
                if _separates(dx, dy, thr, UPX[x], UPY[x], UNX[x], UNY[x]):
                    continue
            elif x == -1 and dx == 0.0 and dy == 0.0:
                continue
            if _separates(dx, dy, thr, UPX[c], UPY[c], UNX[c], UNY[c]):
                continue
            if side != 0.0 and length > 0.0:
                turn = (ddx * dy - ddy * dx) / length * side
                if turn < -eps:
                    continue
            ids[m] = c
            fs[m] = f
            m += 1
    return ids[:m], fs[:m], full


@njit(cache=True)
def _material_side(dx, dy, upx, upy, unx, uny, eps):
    """+1 if the obstacle at a corner lies left of a line of direction (dx, dy), -1 if
    right, 0 if undecided (as :func:`uavfleet.planning._common.material_side`)."""
    s = (dx * upy - dy * upx) + (dx * uny - dy * unx)
    if s > eps:
        return 1.0
    if s < -eps:
        return -1.0
    return 0.0


@njit(cache=True)
def _grow_i(a, need):
    if need <= len(a):
        return a
    b = np.empty(max(need, 2 * len(a)), dtype=a.dtype)
    b[: len(a)] = a
    return b


@njit(cache=True)
def search(
    sx, sy, gx, gy, X, Y, UPX, UPY, UNX, UNY, alive,
    ax, ay, bx, by, ex0, ey0, einv, enx, eny, estart, eitems, stamp, tick,
    cx0, cy0, cinv, cnx, cny, cstart, citems,
    eps, share, metres, growth, deadline,
):  # fmt: skip
    """The lazy A* of :mod:`uavfleet.planning._lazy`, compiled: from the free point
    ``(sx, sy)`` (node ``n`` = ``len(X)``) to the free point ``(gx, gy)`` over the corners,
    candidates in bands of ``f`` from the corner grid, segment tests on the edge grid.
    ``deadline``: ``time.perf_counter`` value, checked every 64 pops (from the first).

    Returns ``(status, length, last, n_closed, tick, parent)``: status 0 done (length inf
    if there is no path), 1 timed out; ``last`` the node before the goal; ``parent[w]``
    the node ``w`` was closed from (-1: not closed)."""
    n = len(X)
    S = n
    closed = np.zeros(n + 1, dtype=np.bool_)
    gcost = np.zeros(n + 1)
    parent = np.full(n + 1, -1, dtype=np.int64)
    ndx = np.zeros(n + 1)
    ndy = np.zeros(n + 1)
    nside = np.zeros(n + 1)
    ndist = np.zeros(n + 1)
    px_ = np.empty(n + 1)
    py_ = np.empty(n + 1)
    px_[:n] = X
    py_[:n] = Y
    px_[S] = sx
    py_[S] = sy
    # batches: candidates pool[lo:hi] (sorted by f) of node u, next one at k
    pool_i = np.empty(1024, dtype=np.int64)
    pool_f = np.empty(1024)
    used = 0
    b_u = np.empty(256, dtype=np.int64)
    b_k = np.empty(256, dtype=np.int64)
    b_hi = np.empty(256, dtype=np.int64)
    nb = 0
    kmax = 1 << 16
    heap = [(0.0, 0, -1, 0)]  # (f, seq, kind, payload): kind 0 goal, 1 batch, 2 band
    heapq.heappop(heap)
    seq = 0
    ub = math.inf
    n_closed = 0
    closed_c = closed[:n]
    # expansion of node x: DrawLine, else its first band; band k of x: generate, then
    # schedule band k + 1
    todo_x = S
    todo_k = -1  # -1: expand todo_x; >= 0: band todo_k of todo_x; -2: nothing
    pops = 0
    while True:
        if todo_k != -2:
            x = todo_x
            px, py = px_[x], py_[x]
            g = gcost[x]
            if todo_k == -1:
                dist = math.sqrt((gx - px) ** 2 + (gy - py) ** 2)
                tick += 1
                if not seg_blocked(
                    px, py, gx, gy, ax, ay, bx, by, ex0, ey0, einv, enx, eny, estart, eitems,
                    stamp, tick,
                ):  # fmt: skip
                    fg = g + dist
                    if fg < ub:
                        ub = fg
                        heapq.heappush(heap, (fg, seq, 0, x))
                        seq += 1
                    todo_k = -2
                    continue
                ddx = ddy = side = 0.0
                if x != S:
                    u = parent[x]
                    dx, dy = px - px_[u], py - py_[u]
                    norm = math.sqrt(dx * dx + dy * dy)
                    if norm > 0.0:
                        ddx, ddy = dx / norm, dy / norm
                        side = _material_side(ddx, ddy, UPX[x], UPY[x], UNX[x], UNY[x], eps)
                ndx[x], ndy[x], nside[x], ndist[x] = ddx, ddy, side, dist
                todo_k = 0
            k = todo_k
            dist = ndist[x]
            slack = (share * dist + metres) * growth**k
            f_lo = -math.inf if k == 0 else g + dist + slack / growth
            f_hi = g + dist + slack
            ids, fs, full = candidates_band(
                px, py, x if x != S else -1, X, Y, UPX, UPY, UNX, UNY, alive, closed_c,
                ndx[x], ndy[x], nside[x], g, gx, gy, f_lo, f_hi, ub, eps,
                cx0, cy0, cinv, cnx, cny, cstart, citems,
            )  # fmt: skip
            m = len(ids)
            if m:
                order = np.argsort(fs, kind="mergesort")
                pool_i = _grow_i(pool_i, used + m)
                if len(pool_f) < len(pool_i):
                    f2 = np.empty(len(pool_i))
                    f2[:used] = pool_f[:used]
                    pool_f = f2
                pool_i[used : used + m] = ids[order]
                pool_f[used : used + m] = fs[order]
                if nb == len(b_u):
                    b_u = _grow_i(b_u, nb + 1)
                    b_k = _grow_i(b_k, nb + 1)
                    b_hi = _grow_i(b_hi, nb + 1)
                b_u[nb], b_k[nb], b_hi[nb] = x, used, used + m
                heapq.heappush(heap, (pool_f[used], seq, 1, nb))
                seq += 1
                nb += 1
                used += m
            if not full and f_hi < ub:
                heapq.heappush(heap, (f_hi, seq, 2, x * kmax + k + 1))
                seq += 1
            todo_k = -2
        if len(heap) == 0:
            return 0, math.inf, S, n_closed, tick, parent
        pops += 1
        if pops % 64 == 1:  # from the first pop: loads the object-mode call early
            with objmode(now="float64"):
                now = time.perf_counter()
            if now >= deadline:
                return 1, math.inf, S, n_closed, tick, parent
        f, _, kind, payload = heapq.heappop(heap)
        if kind == 0:
            return 0, f, payload, n_closed, tick, parent
        if kind == 2:
            todo_x, todo_k = payload // kmax, payload % kmax
            continue
        u = b_u[payload]
        ux, uy = px_[u], py_[u]
        limit = heap[0][0] if len(heap) else math.inf
        k = b_k[payload]
        hi = b_hi[payload]
        free = False
        while k < hi and pool_f[k] <= limit:
            w = pool_i[k]
            if not closed[w]:
                tick += 1
                if not seg_blocked(
                    ux, uy, X[w], Y[w], ax, ay, bx, by, ex0, ey0, einv, enx, eny, estart,
                    eitems, stamp, tick,
                ):  # fmt: skip
                    free = True
                    break
            k += 1
        if free:
            w = pool_i[k]
            k += 1
        b_k[payload] = k
        if k < hi:
            heapq.heappush(heap, (pool_f[k], seq, 1, payload))
            seq += 1
        if free:
            closed[w] = True
            n_closed += 1
            gcost[w] = gcost[u] + math.sqrt((X[w] - ux) ** 2 + (Y[w] - uy) ** 2)
            parent[w] = u
            todo_x, todo_k = w, -1


@njit(cache=True)
def seen_many(px, py, X, Y, UPX, UPY, UNX, UNY, alive, eps):
    """:func:`candidates` of many free points at once (``x = -2``: a corner at the point
    itself kept, no turn or ``f`` filter): the corner ids each point ``k`` sees along a
    segment tangent at the corner, point ``k``'s at ``ids[at[k]:at[k + 1]]``."""
    n = len(X)
    m = len(px)
    at = np.zeros(m + 1, dtype=np.int64)
    ids = np.empty(max(16, n), dtype=np.int64)
    q = 0
    for k in range(m):
        ids = _grow_i(ids, q + n)
        for c in range(n):
            if alive[c] and _tangent_from_point(
                px[k], py[k], X[c], Y[c], UPX[c], UPY[c], UNX[c], UNY[c], eps
            ):
                ids[q] = c
                q += 1
        at[k + 1] = q
    return ids[:q], at


@njit(cache=True)
def seen_many_dist(px, py, X, Y, UPX, UPY, UNX, UNY, alive, eps):
    """:func:`seen_many` with each corner's distance (m) from its point,
    ``hypot(X[c] - px[k], Y[c] - py[k])``: the same float numpy's ``hypot`` gives for the
    same differences (both are the C library's ``hypot``), flat like ``ids``."""
    ids, at = seen_many(px, py, X, Y, UPX, UPY, UNX, UNY, alive, eps)
    dc = np.empty(len(ids))
    for k in range(len(px)):
        for q in range(at[k], at[k + 1]):
            c = ids[q]
            dc[q] = math.hypot(X[c] - px[k], Y[c] - py[k])
    return ids, at, dc


@njit(cache=True)
def _tangent_from_point(px, py, cx, cy, upx, upy, unx, uny, eps):
    """Whether the segment from the point ``p`` to the corner ``c`` is tangent at ``c``
    (the test :func:`candidates` applies for ``x = -2``)."""
    dx = cx - px
    dy = cy - py
    a1 = dx * upy - dy * upx
    a2 = dx * uny - dy * unx
    # _separates needs a1 and a2 of strict opposite signs (thr >= 0, or NaN: no), and
    # then both beyond thr; eps (|dx| + |dy|) (1 + 1e-12) bounds the computed thr from
    # above (a few roundings of a length no longer than |dx| + |dy|), so the square root
    # is taken only where the answer is close
    if not ((a1 > 0.0 and a2 < 0.0) or (a1 < 0.0 and a2 > 0.0)):
        return True
    if min(abs(a1), abs(a2)) > eps * (abs(dx) + abs(dy)) * (1.0 + 1e-12):
        return False
    thr = eps * math.sqrt(dx * dx + dy * dy)
    return not _separates(dx, dy, thr, upx, upy, unx, uny)


@njit(cache=True)
def via_trees(
    px,
    py,
    at,
    cand,
    dc,
    X,
    Y,
    trees,
    rat,
    rows,
    ax,
    ay,
    bx,
    by,
    x0,
    y0,
    inv,
    nx,
    ny,
    start,
    items,
    stamp,
    tick,
):
    """For each free point ``k`` (at ``px[k], py[k]``) and each of its tree rows ``r`` in
    ``rows[rat[k]:rat[k + 1]]``: ``min over the candidates c that the point sees of
    trees[r, cand[c]] + dc[c]`` (m; its candidates ``cand[at[k]:at[k + 1]]`` with their
    distances ``dc``, corner ``v`` at ``X[v], Y[v]``), ``inf`` if none is finite.

    Lazy and exact: a row takes its best candidate not known to be blocked and
    segment-tests it (once per point and candidate, remembered for its other rows), until
    the best is free; so only the few segments near each optimum are tested. A candidate
    found blocked leaves the point's packed list, so the rows after it scan only the rest
    (about 70 % of the candidates are blocked on the generated maps). Returns the answers
    (flat like ``rows``) and the last segment-test tick used."""
    out = np.full(len(rows), np.inf)
    width = 0
    for k in range(len(px)):
        width = max(width, at[k + 1] - at[k])
    # the point's candidates not known to be blocked, packed: their index, vertex id and
    # distance; a blocked one is swapped out, so later scans skip it (the minimum over
    # the rest is the same number whichever of equal values a scan meets first)
    live = np.empty(width, dtype=np.int64)
    lv = np.empty(width, dtype=np.int64)
    ld = np.empty(width)
    state = np.zeros(width, dtype=np.int8)  # 0 untested, 1 free
    for k in range(len(px)):
        c0, c1 = at[k], at[k + 1]
        nl = c1 - c0
        if nl == 0:
            continue
        for c in range(nl):
            live[c] = c
            lv[c] = cand[c0 + c]
            ld[c] = dc[c0 + c]
            state[c] = 0
        for q in range(rat[k], rat[k + 1]):
            tr = trees[rows[q]]
            while True:
                bp = -1
                bv = math.inf
                for p in range(nl):
                    v = tr[lv[p]] + ld[p]
                    if v < bv:
                        bv = v
                        bp = p
                if bp < 0:
                    break
                c = live[bp]
                if state[c] == 0:
                    tick += 1
                    if seg_blocked(
                        px[k],
                        py[k],
                        X[lv[bp]],
                        Y[lv[bp]],
                        ax,
                        ay,
                        bx,
                        by,
                        x0,
                        y0,
                        inv,
                        nx,
                        ny,
                        start,
                        items,
                        stamp,
                        tick,
                    ):
                        nl -= 1
                        live[bp], lv[bp], ld[bp] = live[nl], lv[nl], ld[nl]
                        continue
                    state[c] = 1
                out[q] = bv
                break
    return out, tick


@njit(cache=True)
def _heap_push(hk, hv, size, key, v):
    """Push ``(key, v)`` on the binary min-heap ``hk, hv`` of ``size`` entries."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if hk[parent] <= key:
            break
        hk[i] = hk[parent]
        hv[i] = hv[parent]
        i = parent
    hk[i] = key
    hv[i] = v
    return size + 1


@njit(cache=True)
def _heap_pop(hk, hv, size):
    """Remove the least entry of the heap; returns it and the new size."""
    key, v = hk[0], hv[0]
    size -= 1
    lk, lv = hk[size], hv[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and hk[c + 1] < hk[c]:
            c += 1
        if hk[c] >= lk:
            break
        hk[i] = hk[c]
        hv[i] = hv[c]
        i = c
    if size > 0:
        hk[i] = lk
        hv[i] = lv
    return key, v, size


@njit(cache=True)
def point_trees(indptr, indices, weights, n, at, ids, dist0, out, pred, keep, new):
    """Dijkstra to each point ``k`` over the graph on ``n`` vertices (CSR ``indptr,
    indices, weights``, m) that the point joins by edges to ``ids[at[k]:at[k + 1]]`` of
    lengths ``dist0``: row ``k`` of ``out`` becomes the shortest length (m) from every
    vertex to point ``k`` (inf if unreachable) and of ``pred`` each vertex's next vertex
    on it (-1: the point itself, -2: none), in place. A binary heap in arrays, lazy
    deletion.

    Repair after a map change: vertices with ``keep[k, v]`` are exact for the graph
    without the ``new`` vertices (their row values stay; the other old ones start
    unknown). First the unknown old vertices are searched from the kept ones (settled
    from the start) with the new vertices left out; then the new vertices' edges are
    inserted: each new vertex takes its best value through its neighbours, and every
    improvement spreads in increasing order (a vertex of the reduced graph can get
    shorter through a new corner even when free space only shrank). Each value is the
    least ``value[u] + w(u, v)`` over the neighbours, the same sums in the same floats
    as any exact Dijkstra, so with nothing kept and nothing new the rows equal scipy's
    bit for bit."""
    m = len(at) - 1
    cap = len(indices) + len(ids) + 1
    hk = np.empty(cap, dtype=np.float64)
    hv = np.empty(cap, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    for k in range(m):
        d = out[k]
        pr = pred[k]
        size = 0
        for v in range(n):
            done[v] = keep[k, v] or new[v]
            if not keep[k, v]:
                d[v] = np.inf
                pr[v] = -2
        for q in range(at[k], at[k + 1]):
            v = ids[q]
            if not done[v] and dist0[q] < d[v]:
                d[v] = dist0[q]
                pr[v] = -1
                size = _heap_push(hk, hv, size, dist0[q], v)
        for v in range(n):
            if done[v] and d[v] < np.inf:
                for e in range(indptr[v], indptr[v + 1]):
                    u = indices[e]
                    if done[u]:
                        continue
                    nd = d[v] + weights[e]
                    if nd < d[u]:
                        d[u] = nd
                        pr[u] = v
                        size = _heap_push(hk, hv, size, nd, u)
        while size > 0:
            key, v, size = _heap_pop(hk, hv, size)
            if done[v] or key > d[v]:
                continue
            done[v] = True
            for e in range(indptr[v], indptr[v + 1]):
                u = indices[e]
                if done[u]:
                    continue
                nd = key + weights[e]
                if nd < d[u]:
                    d[u] = nd
                    pr[u] = v
                    size = _heap_push(hk, hv, size, nd, u)
        # the new vertices' edges: their values, then every improvement they bring
        for q in range(at[k], at[k + 1]):
            v = ids[q]
            if dist0[q] < d[v]:  # a new vertex, or an old one the point sees anew
                d[v] = dist0[q]
                pr[v] = -1
                if not new[v]:
                    size = _heap_push(hk, hv, size, d[v], v)
        for x in range(n):
            if not new[x]:
                continue
            for e in range(indptr[x], indptr[x + 1]):
                u = indices[e]
                if not new[u] and d[u] + weights[e] < d[x]:
                    d[x] = d[u] + weights[e]
                    pr[x] = u
            if d[x] < np.inf:
                size = _heap_push(hk, hv, size, d[x], x)
        while size > 0:
            key, v, size = _heap_pop(hk, hv, size)
            if key > d[v]:
                continue
            for e in range(indptr[v], indptr[v + 1]):
                u = indices[e]
                nd = key + weights[e]
                if nd < d[u]:
                    d[u] = nd
                    pr[u] = v
                    size = _heap_push(hk, hv, size, nd, u)


@njit(cache=True)
def tree_affected(pred, bad):
    """``[k, v]``: whether vertex ``v``'s path in tree ``k`` (``pred``, as left by
    :func:`point_trees`) meets a ``bad`` vertex (``v`` itself or one further along)."""
    t, n = pred.shape
    out = np.zeros((t, n), dtype=np.bool_)
    state = np.zeros(n, dtype=np.int8)  # 0 unknown, 1 intact, 2 affected
    chain = np.empty(n, dtype=np.int64)
    for k in range(t):
        state[:] = 0
        for v in range(n):
            s = 0
            x = v
            while state[x] == 0:
                if bad[k, x]:
                    state[x] = 2
                    break
                p = pred[k, x]
                if p < 0:
                    state[x] = 1
                    break
                chain[s] = x
                s += 1
                x = p
            r = state[x]
            for i in range(s):
                state[chain[i]] = r
        for v in range(n):
            out[k, v] = state[v] == 2
    return out


def warm_up() -> None:
    """Load (or compile, once per machine) the kernels of the many-query mechanism, so
    the first assignment event does not pay for it."""
    z = np.zeros(1)
    zi = np.zeros(1, dtype=np.int64)
    at = np.array([0, 1], dtype=np.int64)
    seen_many(z, z, z, z, z, z, z, z, np.ones(1, dtype=np.bool_), 1e-9)
    seen_many_dist(z, z, z, z, z, z, z, z, np.ones(1, dtype=np.bool_), 1e-9)
    point_trees(
        np.zeros(2, dtype=np.int64),
        zi[:0],
        z[:0],
        1,
        at,
        zi,
        np.ones(1),
        np.zeros((1, 1)),
        np.zeros((1, 1), dtype=np.int64),
        np.zeros((1, 1), dtype=np.bool_),
        np.zeros(1, dtype=np.bool_),
    )
    tree_affected(np.full((1, 1), -1, dtype=np.int64), np.zeros((1, 1), dtype=np.bool_))
    via_trees(
        z,
        z,
        at,
        zi,
        z,
        z,
        z,
        np.zeros((1, 1)),
        at,
        zi,
        z[:0],
        z[:0],
        z[:0],
        z[:0],
        0.0,
        0.0,
        1.0,
        1,
        1,
        np.zeros(2, dtype=np.int64),
        zi[:0],
        zi[:0],
        0,
    )
