# mypy: allow-untyped-defs
"""The arc tracker of :mod:`uavfleet.vehicles.arc_guidance` for many vehicles in one
compiled call: the same operations in the same order as the Python of
:meth:`~uavfleet.vehicles.arc_guidance.ArcTracker.command`,
:meth:`~uavfleet.planning.dubins.FlyablePath.pose_at` and
:func:`~uavfleet.vehicles.arc_guidance.project`, so the same floats bit for bit (tested
against the Python on random paths and states in ``tests/test_arc_batch.py``).

Three things keep it exact: Python's ``max(a, b)`` and ``min(a, b)`` return their first
argument on ties (signed zeros), so :func:`_pmax` and :func:`_pmin` do too; the segment
lengths and curvatures are read from the table the Python filled (``FlyablePath.
packed``), not recomputed; and ``math.hypot`` in CPython 3.10+ is not the C library's
``hypot`` (it differs in the last bit about once in 500 calls), so :func:`py_hypot` is
CPython's algorithm (scaled sum of squares in double length, one correction step; no
fused multiply-add, which numba does not emit without ``fastmath``). The other functions
(``atan2``, ``atan``, ``cos``, ``sin``, float ``%``) are the same C library calls.

A path table (``FlyablePath.packed``): one row per segment, ``SEG_COLUMNS`` columns
``kind`` (0 line, 1 arc), then a line's ``ax, ay, bx, by, 0`` or an arc's
``cx, cy, radius, start_angle, sweep``, then ``length, curvature, heading`` (a line's
heading; an arc's direction, +1 or -1); and its offsets (arc length at each segment's
start, then the total). Many paths are stacked in one table; vehicle ``k``'s path is
rows ``at[k, 0]:at[k, 1]`` of it and offsets ``at[k, 2]:at[k, 3]``.

Frame and units: local east-north plane, metres, seconds, radians (CCW from east).
"""

from __future__ import annotations

import math

from numba import njit

SEG_COLUMNS = 9
LINE, ARC = 0.0, 1.0
_TWO_PI = 2.0 * math.pi
_DBL_MIN = 2.2250738585072014e-308


@njit(cache=True, inline="always")
def _pmax(a, b):
    return b if b > a else a


@njit(cache=True, inline="always")
def _pmin(a, b):
    return b if b < a else a


@njit(cache=True, inline="always")
def _wrap(a):
    return (a + math.pi) % _TWO_PI - math.pi


@njit(cache=True, inline="always")
def _dl_mul(x, y):
    t = x * 134217729.0  # Veltkamp split, 2**27 + 1
    xh = t - (t - x)
    xl = x - xh
    t = y * 134217729.0
    yh = t - (t - y)
    yl = y - yh
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@njit(cache=True)
def py_hypot(x, y):
    """``math.hypot(x, y)`` as CPython 3.10+ computes it (the same float; subnormal
    results aside)."""
    x = abs(x)
    y = abs(y)
    if math.isinf(x) or math.isinf(y):
        return math.inf
    if math.isnan(x) or math.isnan(y):
        return math.nan
    mx = x if x > y else y
    if mx == 0.0:
        return mx
    e = math.frexp(mx)[1]
    pre = 1.0
    if e < -1023:
        x = x / _DBL_MIN
        y = y / _DBL_MIN
        pre = _DBL_MIN
        e = math.frexp(mx / _DBL_MIN)[1]
    scale = math.ldexp(1.0, -e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for k in range(2):
        v = (x if k == 0 else y) * scale
        hi, lo = _dl_mul(v, v)
        s = csum + hi
        frac2 += hi - (s - csum)
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _dl_mul(-h, h)
    s = csum + hi
    frac2 += hi - (s - csum)
    csum = s
    frac1 += lo
    v = csum - 1.0 + (frac1 + frac2)
    h += v / (2.0 * h)
    return pre * (h / scale)


@njit(cache=True)
def _seg_pose(g, u):
    """``Line.pose`` / ``Arc.pose`` of table row ``g`` at ``u`` (m)."""
    n = g[6]
    if g[0] == LINE:
        f = _pmin(_pmax(u, 0.0), n) / n if n > 0 else 0.0
        return g[1] + f * (g[3] - g[1]), g[2] + f * (g[4] - g[2]), g[8]
    d = g[8]
    ang = g[4] + d * _pmin(_pmax(u, 0.0), n) / g[3]
    return g[1] + g[3] * math.cos(ang), g[2] + g[3] * math.sin(ang), _wrap(ang + d * 0.5 * math.pi)


@njit(cache=True)
def _pose_at(segs, off, s):
    """``FlyablePath.pose_at``: segment by ``bisect_right`` on the offsets."""
    nseg = segs.shape[0]
    s = _pmin(_pmax(s, 0.0), off[nseg])
    lo, hi = 0, nseg + 1  # bisect_right over off[0..nseg]
    while lo < hi:
        mid = (lo + hi) // 2
        if s < off[mid]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    i = min(max(i, 0), nseg - 1)
    return _seg_pose(segs[i], s - off[i])


@njit(cache=True)
def _project(segs, off, px, py, s_min, s_max):
    """``project``: arc length, point, heading and signed cross-track error."""
    nseg = segs.shape[0]
    total = off[nseg]
    s_min = _pmax(0.0, s_min)
    s_max = _pmin(total, s_max)
    found = False
    best_d = 0.0
    best_s = 0.0
    for i in range(nseg):
        g = segs[i]
        a = off[i]
        b = off[i + 1]
        if b < s_min or a > s_max:
            continue
        lo = _pmax(0.0, s_min - a)
        hi = _pmin(g[6], s_max - a)
        if g[0] == LINE:
            n = g[6]
            if n > 0.0:
                ux = (g[3] - g[1]) / n
                uy = (g[4] - g[2]) / n
                u = (px - g[1]) * ux + (py - g[2]) * uy
            else:
                u = 0.0
        else:
            ang = math.atan2(py - g[2], px - g[1])
            mid = g[4] + 0.5 * g[5]
            rel = _wrap(ang - mid) * g[8]
            u = (rel + 0.5 * abs(g[5])) * g[3]
            if not (lo <= u <= hi):  # a full turn: its start and its end are the same point
                c = 2.0 * math.pi * g[3]
                if lo <= u - c <= hi:
                    u -= c
                elif lo <= u + c <= hi:
                    u += c
        u = _pmin(_pmax(u, lo), hi)
        qx, qy, _ = _seg_pose(g, u)
        d = py_hypot(px - qx, py - qy)
        if not found or d < best_d - 1e-12:
            found = True
            best_d = d
            best_s = a + u
    s = best_s if found else s_min
    x, y, h = _pose_at(segs, off, s)
    e = math.cos(h) * (py - y) - math.sin(h) * (px - x)
    return s, h, e


@njit(cache=True)
def _heading_change(segs, off, s0, s1):
    out = 0.0
    for i in range(segs.shape[0]):
        lo = _pmax(off[i], s0)
        hi = _pmin(off[i + 1], s1)
        if hi > lo:
            out += segs[i, 7] * (hi - lo)
    return out


@njit(cache=True)
def track_many(segs, offs, at, trk, veh, dt, horizon, out):
    """Per vehicle ``k``: the tracker row ``trk[k]`` (``s, lookahead_m, heading_gain_per_s,
    back_m, window_m, lead_s``) on path ``k`` and the vehicle row ``veh[k]`` (``x, y,
    heading, speed, spec speed, turn-rate limit``) give ``out[k]``: the new progress, the
    turn-rate command, the distance (m) from the vehicle to the plan's point at the new
    progress, the point ``speed * horizon`` beyond it (x, y) (what
    ``ArcFollower.command`` then ``ArcFollower.carrot`` return) and the plan's point at
    the new progress (x, y)."""
    for k in range(trk.shape[0]):
        segs_k = segs[at[k, 0] : at[k, 1]]
        off_k = offs[at[k, 2] : at[k, 3]]
        s0 = trk[k, 0]
        px = veh[k, 0]
        py = veh[k, 1]
        heading = veh[k, 2]
        speed = veh[k, 3]
        ps, ph, pe = _project(segs_k, off_k, px, py, s0 - trk[k, 3], s0 + trk[k, 4])
        v = speed if speed > 0.0 else veh[k, 4]
        s_ff = ps + v * trk[k, 5]
        ff = _heading_change(segs_k, off_k, s_ff, s_ff + v * dt) / dt
        desired = ph - math.atan(pe / trk[k, 1])
        w = ff + trk[k, 2] * _wrap(desired - heading)
        lim = veh[k, 5]
        w = _pmax(-lim, _pmin(lim, w))
        s1 = _pmax(s0, ps)
        x, y, _ = _pose_at(segs_k, off_k, s1)
        out[k, 0] = s1
        out[k, 1] = w
        out[k, 2] = py_hypot(px - x, py - y)
        cx, cy, _ = _pose_at(segs_k, off_k, s1 + speed * horizon)
        out[k, 3] = cx
        out[k, 4] = cy
        out[k, 5] = x
        out[k, 6] = y


OUT_COLUMNS = 7
"""Columns of :func:`track_many`'s ``out``."""
