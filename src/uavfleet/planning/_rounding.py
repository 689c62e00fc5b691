"""The flyable planner's corner rounding with less Python: the floats of
:func:`uavfleet.planning.flyable.round_polyline`, bit for bit.

:func:`round_fast` runs the same steps as ``round_polyline`` (the start turn, the corners'
tangent lengths, the merges and drops; see :mod:`uavfleet.planning.flyable`, step 3) with
the same arithmetic in the same order, but computes the start turn's circle once per call
(and its tangent once per first waypoint), rounds the corners inline instead of through
:func:`~uavfleet.planning.dubins.corner_arc`, :class:`~uavfleet.planning.dubins.Arc`'s
point properties and :func:`~uavfleet.planning.dubins.path_from`, and builds the segments
without the frozen dataclasses' per-field ``__init__``. ``round_polyline`` stays the
reference: ``tests/test_flyable_rounding.py`` compares the two on random polylines and
poses, and the planner's own comparison tests run through this one. Lengths in metres,
angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from uavfleet.planning.dubins import TINY, TWO_PI, Arc, FlyablePath, Line, line_intersection
from uavfleet.world import Point

MAX_ROUNDING_STEPS = 200


def distinct(verts: list[Point]) -> list[Point]:
    """``verts`` without points within 1e-9 m of the one before (the last one is kept, its
    too-close predecessor dropped), so every corner has two legs of positive length."""
    out: list[Point] = []
    for q in verts:
        if out and math.hypot(q[0] - out[-1][0], q[1] - out[-1][1]) <= TINY:
            if len(out) > 1:
                out[-1] = q
            continue
        out.append(q)
    return out


def _line(a: Point, b: Point) -> Line:
    g = object.__new__(Line)
    g.__dict__.update(a=a, b=b)
    return g


def _arc(center: Point, radius: float, start_angle: float, sweep: float) -> Arc:
    g = object.__new__(Arc)
    g.__dict__.update(center=center, radius=radius, start_angle=start_angle, sweep=sweep)
    return g


def _path(segs: list[Line | Arc], lengths: list[float]) -> FlyablePath:
    """``path_from(segs)`` given each segment's ``length`` (the property's float): the
    segments longer than ``TINY`` (the first one when none is), with the path's length
    (their sum, in order) already known."""
    kept = [g for g, n in zip(segs, lengths, strict=True) if n > TINY]
    total: float = 0  # as ``sum`` starts
    for n in lengths:
        if n > TINY:
            total = total + n
    if not kept and segs:
        kept = [segs[0]]
        total = 0 + lengths[0]
    path = FlyablePath(tuple(kept))
    object.__setattr__(path, "_length", float(total))  # what ``length`` caches
    return path


def _assemble(arc0: Arc, arc0_length: float, verts: list[Point], radius: float) -> FlyablePath:
    """``flyable._assemble``: the start turn, then a line and the tangent arc of every
    corner of ``verts`` (each arc as ``corner_arc`` builds it), and the line to the end."""
    segs: list[Line | Arc] = [arc0]
    lengths = [arc0_length]
    cur = verts[0]
    hypot, atan2, sin, cos, tan = math.hypot, math.atan2, math.sin, math.cos, math.tan
    limit = math.pi - 1e-6
    for i in range(1, len(verts) - 1):
        prev, corner, nxt = verts[i - 1], verts[i], verts[i + 1]
        ux, uy = corner[0] - prev[0], corner[1] - prev[1]
        vx, vy = nxt[0] - corner[0], nxt[1] - corner[1]
        nu, nv = hypot(ux, uy), hypot(vx, vy)
        if nu <= 0.0 or nv <= 0.0:
            continue
        ux, uy, vx, vy = ux / nu, uy / nu, vx / nv, vy / nv
        theta = atan2(ux * vy - uy * vx, ux * vx + uy * vy)
        if abs(theta) < TINY or abs(theta) > limit:
            continue
        t = radius * tan(0.5 * abs(theta))
        ax, ay = corner[0] - t * ux, corner[1] - t * uy
        d = 1.0 if theta > 0.0 else -1.0
        h = atan2(uy, ux)
        c = (ax - d * radius * sin(h), ay + d * radius * cos(h))
        a0 = atan2(ay - c[1], ax - c[0])
        arc_start = (c[0] + radius * cos(a0), c[1] + radius * sin(a0))
        a1 = a0 + theta
        arc_end = (c[0] + radius * cos(a1), c[1] + radius * sin(a1))
        segs.append(_line(cur, arc_start))
        lengths.append(hypot(arc_start[0] - cur[0], arc_start[1] - cur[1]))
        segs.append(_arc(c, radius, a0, theta))
        lengths.append(radius * abs(theta))
        cur = arc_end
    last = verts[-1]
    segs.append(_line(cur, last))
    lengths.append(hypot(last[0] - cur[0], last[1] - cur[1]))
    return _path(segs, lengths)


def round_fast(
    start: Point,
    heading: float,
    polyline: Sequence[Point],
    radius: float,
    direction: float,
) -> tuple[FlyablePath | None, str]:
    """:func:`uavfleet.planning.flyable.round_polyline`'s answer (the same path, floats and
    reason), computed with less Python (module doc)."""
    pts = [(float(x), float(y)) for x, y in polyline]
    if len(pts) < 2 or math.hypot(pts[-1][0] - start[0], pts[-1][1] - start[1]) <= TINY:
        seg = _line(start, start)
        return _path([seg], [math.hypot(start[0] - start[0], start[1] - start[1])]), ""
    pts = pts[1:]  # the waypoints after the start
    hypot, atan2, tan = math.hypot, math.atan2, math.tan
    # the start turn's circle (``turn_center``) and the start's polar angle on it
    c = (
        start[0] - direction * radius * math.sin(heading),
        start[1] + direction * radius * math.cos(heading),
    )
    cx, cy = c
    phi0 = atan2(start[1] - cy, start[0] - cx)
    target: Point | None = None
    turn: tuple[float, Point] | None = None
    for _ in range(MAX_ROUNDING_STEPS):
        if pts[0] is not target:  # ``start_turn`` onto the line through ``pts[0]``
            target = pts[0]
            dx, dy = target[0] - cx, target[1] - cy
            dist = hypot(dx, dy)
            if dist < radius * (1.0 + 1e-12):
                turn = None
            else:
                t = math.sqrt(max(0.0, dist * dist - radius * radius))
                phi = atan2(dy, dx) - direction * atan2(t, radius)
                sweep = (direction * (phi - phi0)) % TWO_PI
                if sweep > TWO_PI - 1e-9:
                    sweep = 0.0
                sw = direction * sweep
                end = phi0 + sw
                turn = (sw, (cx + radius * math.cos(end), cy + radius * math.sin(end)))
        if turn is None:
            if len(pts) > 1:
                pts = pts[1:]  # aim past a waypoint inside the turning circle
                continue
            return None, "goal inside the turning circle"
        sw, exit_p = turn
        verts = distinct([exit_p, *pts])
        n = len(verts)
        if n < 2:
            return _path([_arc(c, radius, phi0, sw)], [radius * abs(sw)]), ""
        theta = [0.0]
        for i in range(1, n - 1):
            p, q, r = verts[i - 1], verts[i], verts[i + 1]
            ux, uy = q[0] - p[0], q[1] - p[1]
            vx, vy = r[0] - q[0], r[1] - q[1]
            theta.append(atan2(ux * vy - uy * vx, ux * vx + uy * vy))
        theta.append(0.0)
        if any(abs(t) > math.pi - 1e-6 for t in theta):
            return None, "a corner reverses the direction"
        tl = [radius * tan(0.5 * abs(t)) for t in theta]
        bad = None
        for j in range(n - 1):
            a, b = verts[j], verts[j + 1]
            if tl[j] + tl[j + 1] > hypot(b[0] - a[0], b[1] - a[1]) * (1.0 + 1e-12) + 1e-9:
                bad = j
                break
        if bad is None:
            return _assemble(_arc(c, radius, phi0, sw), radius * abs(sw), verts, radius), ""
        nxt, why = next_waypoints(pts, verts, theta, bad)
        if nxt is None:
            return None, why
        pts = nxt
    return None, "rounding did not settle"


TOO_CLOSE = "corners too close for the turn radius"


def next_waypoints(
    pts: list[Point], verts: list[Point], theta: list[float], bad: int
) -> tuple[list[Point] | None, str]:
    """The rounding's repair where corner ``bad`` does not fit (``verts``: the start
    turn's exit point, then the waypoints ``pts``; ``theta``: the turn at each vertex):
    the waypoints to try next, or None and why there are none. The one step that
    ``round_polyline`` and :func:`round_fast` share."""
    n = len(verts)
    if bad == 0:  # the first corner does not fit after the start turn: aim past it
        return pts[1:], ""
    if bad == n - 2:  # the last corner does not fit before the goal: aim past it
        return pts[: n - 3] + pts[n - 2 :], ""
    t1, t2 = theta[bad], theta[bad + 1]
    if t1 * t2 <= 0.0:
        # an S-bend too short for two turns: drop the smaller turn (the line then cuts
        # that corner; the verification decides whether it keeps the margin)
        if len(pts) <= 2:
            return None, TOO_CLOSE
        drop = bad if abs(t1) <= abs(t2) else bad + 1  # index in verts
        return [*pts[: drop - 1], *pts[drop:]], ""
    if abs(t1 + t2) >= math.pi - 1e-3:
        return None, TOO_CLOSE
    a, b = verts[bad - 1], verts[bad]
    c, d = verts[bad + 2], verts[bad + 1]
    try:
        w, s, t = line_intersection(b, (b[0] - a[0], b[1] - a[1]), d, (d[0] - c[0], d[1] - c[1]))
    except ZeroDivisionError:
        return None, TOO_CLOSE
    if s < 0.0 or t < 0.0:
        return None, TOO_CLOSE
    # verts[bad] is pts[bad - 1] (verts[0] is the exit point)
    return [*pts[: bad - 1], w, *pts[bad + 1 :]], ""
