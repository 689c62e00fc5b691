"""Curvature-bounded paths: straight lines and circular arcs, and the Dubins pieces that
join them (a start turn from a pose onto a tangent line, a corner rounded by a tangent arc).

Frame and units: local east-north plane, metres, radians; headings and angles are
counter-clockwise from east (+x). An :class:`Arc` with a positive ``sweep`` turns left
(counter-clockwise), a negative one turns right.

A :class:`FlyablePath` is a sequence of segments, each starting where the previous one ends
(position continuous); the planner in :mod:`uavfleet.planning.flyable` also makes the heading
continuous (every line tangent to the arcs it meets), so the curvature is piecewise constant:
0 on lines, ``±1/radius`` on arcs.

>>> p = FlyablePath((Line((0.0, 0.0), (10.0, 0.0)), Arc((10.0, 5.0), 5.0, -math.pi / 2, math.pi)))
>>> x, y, heading = p.pose_at(p.length)
>>> round(p.length, 3), round(x, 3), round(y, 3), round(abs(heading), 4)  # heading ±pi: west
(25.708, 10.0, 10.0, 3.1416)
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uavfleet.world import Point

FloatArray = npt.NDArray[np.float64]

TWO_PI = 2.0 * math.pi
# Arc sweeps and lengths below this (rad, m) are no turn at all.
TINY = 1e-9


def wrap(a: float) -> float:
    """``a`` (rad) wrapped to ``[-pi, pi)``."""
    return (a + math.pi) % TWO_PI - math.pi


@dataclass(frozen=True)
class Line:
    """The straight segment from ``a`` to ``b`` (m)."""

    a: Point
    b: Point

    @property
    def length(self) -> float:
        return math.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1])

    @property
    def start(self) -> Point:
        return self.a

    @property
    def end(self) -> Point:
        return self.b

    @property
    def heading(self) -> float:
        """Direction of travel (rad); 0 for a zero-length line."""
        return math.atan2(self.b[1] - self.a[1], self.b[0] - self.a[0])

    @property
    def start_heading(self) -> float:
        return self.heading

    @property
    def end_heading(self) -> float:
        return self.heading

    @property
    def curvature(self) -> float:
        """Signed curvature (1/m): 0."""
        return 0.0

    def points_at(self, s: FloatArray) -> FloatArray:
        """Points ``(n, 2)`` (m) at arc lengths ``s`` (m, clipped to the segment)."""
        n = self.length
        f = np.clip(s, 0.0, n) / n if n > 0 else np.zeros_like(s)
        return np.stack(
            [self.a[0] + f * (self.b[0] - self.a[0]), self.a[1] + f * (self.b[1] - self.a[1])],
            axis=-1,
        )

    def headings_at(self, s: FloatArray) -> FloatArray:
        return np.full(np.shape(s), self.heading)

    def pose(self, s: float) -> tuple[float, float, float]:
        """``(x, y, heading)`` (m, m, rad) at arc length ``s`` (m, clipped): one point of
        :meth:`points_at` without the arrays."""
        n = self.length
        f = min(max(s, 0.0), n) / n if n > 0 else 0.0
        return (
            self.a[0] + f * (self.b[0] - self.a[0]),
            self.a[1] + f * (self.b[1] - self.a[1]),
            self.heading,
        )


@dataclass(frozen=True)
class Arc:
    """A circular arc around ``center`` (m) of ``radius`` (m), from polar angle
    ``start_angle`` (rad) through the signed angle ``sweep`` (rad; > 0 counter-clockwise,
    a left turn; < 0 clockwise, a right turn)."""

    center: Point
    radius: float
    start_angle: float
    sweep: float

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    @property
    def direction(self) -> float:
        """+1 for a left (counter-clockwise) turn, -1 for a right turn (the sign of
        ``sweep``, so a zero sweep ``-0.0`` is a right turn)."""
        return math.copysign(1.0, self.sweep)

    def _at(self, angle: float) -> Point:
        return (
            self.center[0] + self.radius * math.cos(angle),
            self.center[1] + self.radius * math.sin(angle),
        )

    @property
    def start(self) -> Point:
        return self._at(self.start_angle)

    @property
    def end(self) -> Point:
        return self._at(self.start_angle + self.sweep)

    @property
    def start_heading(self) -> float:
        return wrap(self.start_angle + self.direction * 0.5 * math.pi)

    @property
    def end_heading(self) -> float:
        return wrap(self.start_angle + self.sweep + self.direction * 0.5 * math.pi)

    @property
    def curvature(self) -> float:
        """Signed curvature (1/m): ``+1/radius`` turning left, ``-1/radius`` turning right."""
        return self.direction / self.radius

    def angles_at(self, s: FloatArray) -> FloatArray:
        """Polar angles (rad) of the points at arc lengths ``s`` (m, clipped)."""
        return np.asarray(
            self.start_angle + self.direction * np.clip(s, 0.0, self.length) / self.radius,
            dtype=np.float64,
        )

    def points_at(self, s: FloatArray) -> FloatArray:
        ang = self.angles_at(s)
        return np.stack(
            [
                self.center[0] + self.radius * np.cos(ang),
                self.center[1] + self.radius * np.sin(ang),
            ],
            axis=-1,
        )

    def headings_at(self, s: FloatArray) -> FloatArray:
        h = self.angles_at(s) + self.direction * 0.5 * math.pi
        return np.asarray((h + math.pi) % TWO_PI - math.pi, dtype=np.float64)

    def pose(self, s: float) -> tuple[float, float, float]:
        """``(x, y, heading)`` (m, m, rad) at arc length ``s`` (m, clipped): one point of
        :meth:`points_at` without the arrays."""
        d = self.direction
        ang = self.start_angle + d * min(max(s, 0.0), self.length) / self.radius
        return (
            self.center[0] + self.radius * math.cos(ang),
            self.center[1] + self.radius * math.sin(ang),
            wrap(ang + d * 0.5 * math.pi),
        )

    def chord_angle(self, max_error_m: float) -> float:
        """The largest angular step (rad) whose chord stays within ``max_error_m`` (m) of
        the arc (sagitta ``radius (1 - cos(step / 2))``), at most 10 degrees."""
        if self.radius <= max_error_m:
            return math.radians(10.0)
        return min(math.radians(10.0), 2.0 * math.acos(1.0 - max_error_m / self.radius))


Segment = Line | Arc


@dataclass(frozen=True)
class FlyablePath:
    """Segments flown in order; ``segments[i].end == segments[i + 1].start``."""

    segments: tuple[Segment, ...]

    @property
    def length(self) -> float:
        """Total length (m) (computed once per path)."""
        n = self.__dict__.get("_length")
        if n is None:
            n = float(sum(g.length for g in self.segments))
            object.__setattr__(self, "_length", n)  # a cache, not a field
        return n

    @property
    def start(self) -> Point:
        return self.segments[0].start

    @property
    def end(self) -> Point:
        return self.segments[-1].end

    @property
    def start_heading(self) -> float:
        return self.segments[0].start_heading

    @property
    def end_heading(self) -> float:
        return self.segments[-1].end_heading

    @property
    def arcs(self) -> tuple[Arc, ...]:
        return tuple(g for g in self.segments if isinstance(g, Arc))

    def offsets(self) -> FloatArray:
        """Arc length (m) at the start of each segment, and the total: ``(len + 1,)``
        (computed once per path; read-only)."""
        off = self.__dict__.get("_offsets")
        if off is None:
            off = np.concatenate([[0.0], np.cumsum([g.length for g in self.segments])])
            off.setflags(write=False)
            object.__setattr__(self, "_offsets", off)  # a cache, not a field
        return off

    def offset_list(self) -> list[float]:
        """:meth:`offsets` as a list of floats (computed once per path; do not change it):
        a scalar query's Python reads it without numpy's per-call cost."""
        off: list[float] | None = self.__dict__.get("_offset_list")
        if off is None:
            off = [float(x) for x in self.offsets()]
            object.__setattr__(self, "_offset_list", off)  # a cache, not a field
        return off

    def packed(self) -> tuple[FloatArray, FloatArray]:
        """The path as a table for compiled code (computed once per path; read-only): one
        row per segment (see :mod:`uavfleet.vehicles._arc_kernel`: ``kind``, a line's
        ends or an arc's centre, radius, start angle and sweep, then its ``length``,
        ``curvature`` and a line's heading or an arc's direction, each as the Python
        properties give it), and :meth:`offsets`."""
        got = self.__dict__.get("_packed")
        if got is None:
            rows = []
            for g in self.segments:
                if isinstance(g, Arc):
                    c = g.center
                    row = (1.0, *c, g.radius, g.start_angle, g.sweep, g.length, g.curvature)
                    rows.append((*row, g.direction))
                else:
                    rows.append((0.0, *g.a, *g.b, 0.0, g.length, g.curvature, g.heading))
            tab = np.array(rows, dtype=np.float64).reshape(len(rows), 9)
            tab.setflags(write=False)
            got = (tab, self.offsets())
            object.__setattr__(self, "_packed", got)  # a cache, not a field
        return got

    def locate(self, s: float) -> tuple[int, float]:
        """The segment holding arc length ``s`` (m, clipped to the path) and the arc length
        within it."""
        off = self.offset_list()
        s = min(max(s, 0.0), off[-1])
        i = bisect.bisect_right(off, s) - 1  # numpy's searchsorted(side="right") - 1
        i = min(max(i, 0), len(self.segments) - 1)
        return i, s - off[i]

    def pose_at(self, s: float) -> tuple[float, float, float]:
        """``(x, y, heading)`` (m, m, rad) at arc length ``s`` (m, clipped to the path)."""
        i, u = self.locate(s)
        return self.segments[i].pose(u)

    def curvature_at(self, s: float) -> float:
        """Signed curvature (1/m) at arc length ``s`` (m)."""
        return self.segments[self.locate(s)[0]].curvature

    def sample(self, s: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Points ``(n, 2)`` (m) and headings ``(n,)`` (rad) at arc lengths ``s`` (m)."""
        ss = np.clip(np.atleast_1d(np.asarray(s, dtype=np.float64)), 0.0, self.length)
        off = self.offsets()
        idx = np.clip(np.searchsorted(off, ss, side="right") - 1, 0, len(self.segments) - 1)
        pts = np.empty((len(ss), 2))
        hd = np.empty(len(ss))
        for i in np.unique(idx):
            m = idx == i
            g = self.segments[int(i)]
            pts[m] = g.points_at(ss[m] - off[i])
            hd[m] = g.headings_at(ss[m] - off[i])
        return pts, hd

    def polyline(self, max_error_m: float = 0.01) -> tuple[Point, ...]:
        """Vertices (m) for drawing: every line's ends and each arc as chords within
        ``max_error_m`` (m) of it."""
        out: list[Point] = [self.start]
        for g in self.segments:
            if isinstance(g, Arc):
                n = max(1, math.ceil(abs(g.sweep) / g.chord_angle(max_error_m)))
                pts = g.points_at(np.linspace(0.0, g.length, n + 1)[1:])
                out.extend((float(x), float(y)) for x, y in pts)
            else:
                out.append(g.end)
        return tuple(out)

    def polyline_array(self, max_error_m: float = 0.01) -> FloatArray:
        """:meth:`polyline` as an ``(n, 2)`` array (the same floats), built without the
        per-point tuples."""
        parts: list[FloatArray] = [np.asarray([self.start], dtype=np.float64)]
        for g in self.segments:
            if isinstance(g, Arc):
                n = max(1, math.ceil(abs(g.sweep) / g.chord_angle(max_error_m)))
                parts.append(g.points_at(np.linspace(0.0, g.length, n + 1)[1:]))
            else:
                parts.append(np.asarray([g.end], dtype=np.float64))
        return np.concatenate(parts)

    def joints(self) -> list[tuple[float, float]]:
        """At each junction between consecutive segments: the position gap (m) and the
        heading jump (rad, wrapped) (both 0 on a tangent-continuous path)."""
        out: list[tuple[float, float]] = []
        for g, h in zip(self.segments, self.segments[1:], strict=False):
            gap = math.hypot(g.end[0] - h.start[0], g.end[1] - h.start[1])
            out.append((gap, abs(wrap(h.start_heading - g.end_heading))))
        return out


def turn_center(position: Point, heading: float, radius: float, direction: float) -> Point:
    """Center (m) of the turning circle of ``radius`` (m) through ``position`` along
    ``heading`` (rad): on the left for ``direction`` +1, on the right for -1."""
    return (
        position[0] - direction * radius * math.sin(heading),
        position[1] + direction * radius * math.cos(heading),
    )


def start_turn(
    position: Point, heading: float, radius: float, direction: float, target: Point
) -> tuple[Arc, Point] | None:
    """The shortest turn of ``radius`` (m) in ``direction`` (+1 left, -1 right) from the pose
    (``position``, ``heading``) onto a straight line through ``target`` (m): the arc and the
    point where it leaves the circle (the line then runs from there to ``target``).

    None when ``target`` lies inside the turning circle (no tangent exists on that side)."""
    c = turn_center(position, heading, radius, direction)
    dx, dy = target[0] - c[0], target[1] - c[1]
    d = math.hypot(dx, dy)
    if d < radius * (1.0 + 1e-12):
        return None
    t = math.sqrt(max(0.0, d * d - radius * radius))
    phi = math.atan2(dy, dx) - direction * math.atan2(t, radius)
    phi0 = math.atan2(position[1] - c[1], position[0] - c[0])
    sweep = (direction * (phi - phi0)) % TWO_PI
    if sweep > TWO_PI - 1e-9:
        sweep = 0.0
    arc = Arc(c, radius, phi0, direction * sweep)
    return arc, arc.end


def corner_arc(prev: Point, corner: Point, nxt: Point, radius: float) -> tuple[Arc, float] | None:
    """The arc of ``radius`` (m) tangent to both legs ``prev → corner → nxt`` (m) and its
    tangent length (m, from ``corner`` back along the incoming leg and on along the outgoing
    one). None when the legs are collinear (no turn) or the corner is a reversal."""
    ux, uy = corner[0] - prev[0], corner[1] - prev[1]
    vx, vy = nxt[0] - corner[0], nxt[1] - corner[1]
    nu, nv = math.hypot(ux, uy), math.hypot(vx, vy)
    if nu <= 0.0 or nv <= 0.0:
        return None
    ux, uy, vx, vy = ux / nu, uy / nu, vx / nv, vy / nv
    theta = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
    if abs(theta) < TINY or abs(theta) > math.pi - 1e-6:
        return None
    t = radius * math.tan(0.5 * abs(theta))
    a = (corner[0] - t * ux, corner[1] - t * uy)
    d = 1.0 if theta > 0.0 else -1.0
    c = turn_center(a, math.atan2(uy, ux), radius, d)
    return Arc(c, radius, math.atan2(a[1] - c[1], a[0] - c[0]), theta), t


def turn_angle(prev: Point, corner: Point, nxt: Point) -> float:
    """Signed turn (rad, > 0 left) at ``corner`` of the polyline ``prev → corner → nxt``."""
    ux, uy = corner[0] - prev[0], corner[1] - prev[1]
    vx, vy = nxt[0] - corner[0], nxt[1] - corner[1]
    return math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)


def line_intersection(p1: Point, d1: Point, p2: Point, d2: Point) -> tuple[Point, float, float]:
    """Where the lines ``p1 + s d1`` and ``p2 + t d2`` meet, and ``(s, t)``; raises
    ZeroDivisionError when they are parallel."""
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(den) < 1e-15:
        raise ZeroDivisionError("parallel lines")
    wx, wy = p2[0] - p1[0], p2[1] - p1[1]
    s = (wx * d2[1] - wy * d2[0]) / den
    t = (wx * d1[1] - wy * d1[0]) / den
    return (p1[0] + s * d1[0], p1[1] + s * d1[1]), s, t


def path_from(segments: Sequence[Segment]) -> FlyablePath:
    """A :class:`FlyablePath` of the non-degenerate ``segments`` (length above 1e-9 m)."""
    segs = tuple(g for g in segments if g.length > TINY)
    if not segs and segments:
        segs = (segments[0],)
    return FlyablePath(segs)
