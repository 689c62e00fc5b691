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

from uavfleet.planning.dubins import (
    TINY,
    TWO_PI,
    Arc,
    FlyablePath,
    Line,
    line_intersection,
    path_from,
)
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


class Rounded:
    """A rounding that settled (:func:`settle`): the start turn and the vertices whose
    corners it rounds, the path assembled only when asked (:meth:`path`, once), and a
    cheap ``estimate`` (m) of that path's length from the settled corners' turns and
    tangent lengths (the length in exact arithmetic: the legs, less twice each corner's
    tangent length, plus its arc), within ``slack`` (m) of the assembled float length.
    :meth:`surely_not_shorter` says, without assembling, that the path is at least so
    long; the planner skips the candidates it rules out so."""

    __slots__ = ("_args", "_inner", "_path", "_prefix", "estimate", "slack")

    def __init__(
        self,
        args: tuple[Arc, float, list[Point], float] | None,
        estimate: float,
        slack: float,
        inner: FlyablePath | None = None,
        prefix: tuple[Line, ...] = (),
    ) -> None:
        self._args = args  # ``_assemble``'s arguments, or None with ``inner`` given
        self._inner = inner
        self._prefix = prefix
        self._path: FlyablePath | None = inner if not prefix else None
        self.estimate = estimate
        self.slack = slack

    @classmethod
    def of(cls, path: FlyablePath) -> Rounded:
        """An assembled ``path`` (its estimate is its length)."""
        return cls(None, path.length, 0.0, path)

    def with_prefix(self, line: Line) -> Rounded:
        """This rounding flown after the straight run-out ``line``: the path
        ``path_from([line, *self.path().segments])``."""
        return Rounded(
            self._args,
            line.length + self.estimate,
            self.slack + 1e-6,
            self._inner,
            (line, *self._prefix),
        )

    def surely_not_shorter(self, length: float) -> bool:
        """Whether the path is surely at least ``length`` (m) long (False: it may not be)."""
        return self.estimate - self.slack >= length

    def path(self) -> FlyablePath:
        """The path (assembled on the first call)."""
        path = self._path
        if path is None:
            inner = self._inner
            if inner is None:
                assert self._args is not None
                inner = self._inner = _assemble(*self._args)
            path = path_from([*self._prefix, *inner.segments]) if self._prefix else inner
            self._path = path
        return path


def settle(
    start: Point,
    heading: float,
    polyline: Sequence[Point],
    radius: float,
    direction: float,
) -> tuple[Rounded | None, str]:
    """:func:`round_fast` without assembling the path: a :class:`Rounded` (its
    :meth:`Rounded.path` is ``round_fast``'s path, the same floats), or None and the same
    reason."""
    pts = [(float(x), float(y)) for x, y in polyline]
    if len(pts) < 2 or math.hypot(pts[-1][0] - start[0], pts[-1][1] - start[1]) <= TINY:
        seg = _line(start, start)
        path = _path([seg], [math.hypot(start[0] - start[0], start[1] - start[1])])
        return Rounded.of(path), ""
    pts = pts[1:]  # the waypoints after the start
    hypot, atan2, tan = math.hypot, math.atan2, math.tan
    limit = math.pi - 1e-6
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
            return Rounded.of(_path([_arc(c, radius, phi0, sw)], [radius * abs(sw)])), ""
        # the turns, tangent lengths and legs in one pass (the floats of ``round_fast``)
        theta = [0.0]
        tl = [0.0]
        legs = []
        px, py = verts[0]
        qx, qy = verts[1]
        ux, uy = qx - px, qy - py
        legs.append(hypot(ux, uy))
        reverses = False
        for i in range(2, n):
            rx, ry = verts[i]
            vx, vy = rx - qx, ry - qy
            th = atan2(ux * vy - uy * vx, ux * vx + uy * vy)
            if abs(th) > limit:
                reverses = True
                break
            theta.append(th)
            tl.append(radius * tan(0.5 * abs(th)))
            legs.append(hypot(vx, vy))
            qx, qy, ux, uy = rx, ry, vx, vy
        if reverses:
            return None, "a corner reverses the direction"
        theta.append(0.0)
        tl.append(0.0)
        bad = None
        for j in range(n - 1):
            if tl[j] + tl[j + 1] > legs[j] * (1.0 + 1e-12) + 1e-9:
                bad = j
                break
        if bad is None:
            arc_len = radius * abs(sw)
            turned = 0.0
            for th in theta:
                turned += abs(th)
            est = arc_len + sum(legs) - 2.0 * sum(tl) + radius * turned
            # float error of the assembled sum: far below a micrometre per segment
            slack = 1e-6 * (2 * n + 1) + 1e-12 * est
            return Rounded((_arc(c, radius, phi0, sw), arc_len, verts, radius), est, slack), ""
        nxt, why = next_waypoints(pts, verts, theta, bad)
        if nxt is None:
            return None, why
        pts = nxt
    return None, "rounding did not settle"


def round_fast(
    start: Point,
    heading: float,
    polyline: Sequence[Point],
    radius: float,
    direction: float,
) -> tuple[FlyablePath | None, str]:
    """:func:`uavfleet.planning.flyable.round_polyline`'s answer (the same path, floats and
    reason), computed with less Python (module doc)."""
    r, why = settle(start, heading, polyline, radius, direction)
    return (None if r is None else r.path()), why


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
