"""The flyable planner's segment checks: lines, arcs and points against the raw obstacles.

:class:`ShapelyVerifier` is the reference: a line must stay ``margin`` away (shapely
``dwithin`` through an ``STRtree``), an arc is checked as thin polygons that contain it
(:meth:`ShapelyVerifier.arc_region`). :class:`Verifier`, the one the planner uses, gives
the same verdicts through the compiled loops of :mod:`uavfleet.planning._flyable_kernel`
(edges of the polygons, bounding boxes first), except that it refuses what the reference
passes with less than ``SLIVER`` (1e-9 m) to spare; ``tests/test_flyable_kernel.py``
compares the two on random lines, arcs, points and polygons. Lengths in metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import shapely
from shapely import STRtree
from shapely.geometry import LineString, Polygon
from shapely.geometry import Point as ShPoint

from uavfleet.planning import _flyable_kernel as _k
from uavfleet.planning.dubins import TINY, Arc, FlyablePath, Line, Segment
from uavfleet.world import Point

_TOL = 1e-7  # m: what a check may graze (as the polyline planners' tolerance)
# How deep (m) inside an inflated polygon a point must lie for the screen to call it
# blocked without the map's index: far beyond the tolerance the index erodes the polygons
# by (its mitred joins reach at most a few tolerances inwards) and GEOS's rounding.
DEEP_M = 1e-6
DEEP_TOLS = 1000.0


class ShapelyVerifier:
    """Checks lines and arcs against raw obstacle polygons: a geometry is clear when it
    stays at least ``margin`` (m, less ``tol``) from every polygon. Arcs are checked as a
    polygon containing them (chords within ``chord_error_m`` of the arc). With
    ``margin <= 0`` only the interiors are forbidden (touching is allowed)."""

    def __init__(self, polygons: Sequence[Polygon], margin: float, chord_error_m: float) -> None:
        self.polygons = tuple(polygons)
        self.margin = float(margin)
        self.chord_error_m = float(chord_error_m)
        self._d = self.margin - _TOL
        if self._d > 0.0:
            self._geoms: tuple[object, ...] = self.polygons
        else:  # no margin: only the interiors are forbidden (touching is allowed)
            self._geoms = tuple(shapely.buffer(np.array(self.polygons, dtype=object), -_TOL))
        self._tree = STRtree(list(self._geoms))

    def clear(self, g: object) -> bool:
        """Whether the shapely geometry ``g`` keeps the margin (m)."""
        if not self._geoms:
            return True
        if self._d > 0.0:
            hits = self._tree.query(g, predicate="dwithin", distance=self._d)
        else:
            hits = self._tree.query(g, predicate="intersects")
        return len(hits) == 0

    def arc_region(self, arc: Arc) -> list[Polygon]:
        """Polygons (pieces of at most 90°) that contain ``arc``: between its inscribed
        chords (radius ``r``) and the circumscribed polyline (radius ``r / cos(δ/2)``)."""
        step = arc.chord_angle(self.chord_error_m)
        pieces = max(1, math.ceil(abs(arc.sweep) / (0.5 * math.pi)))
        out: list[Polygon] = []
        cx, cy = arc.center
        for k in range(pieces):
            a0 = arc.start_angle + arc.sweep * k / pieces
            sw = arc.sweep / pieces
            n = max(1, math.ceil(abs(sw) / step))
            ang = a0 + sw * np.linspace(0.0, 1.0, n + 1)
            r_out = arc.radius / math.cos(0.5 * abs(sw) / n)
            outer = np.stack([cx + r_out * np.cos(ang), cy + r_out * np.sin(ang)], axis=1)
            inner = np.stack(
                [cx + arc.radius * np.cos(ang[::-1]), cy + arc.radius * np.sin(ang[::-1])], axis=1
            )
            out.append(Polygon(np.concatenate([outer, inner])))
        return out

    def segment_clear(self, seg: Segment) -> bool:
        if isinstance(seg, Line):
            if seg.length <= TINY:
                return self.clear(ShPoint(seg.a))
            return self.clear(LineString([seg.a, seg.b]))
        return all(self.clear(p) for p in self.arc_region(seg))

    def first_blocked(self, path: FlyablePath) -> int | None:
        """Index of the first segment that comes closer than the margin, or None."""
        for i, seg in enumerate(path.segments):
            if not self.segment_clear(seg):
                return i
        return None

    def clearance(self, path: FlyablePath, chord_m: float = 0.01) -> float:
        """Least distance (m) from ``path`` (arcs as chords within ``chord_m``) to a polygon."""
        if not self.polygons:
            return math.inf
        pts = path.polyline_array(chord_m)
        g: object = (
            shapely.linestrings(pts) if len(pts) > 1 and path.length > TINY else ShPoint(pts[0])
        )
        near = self._tree.query_nearest(g, all_matches=False)
        return float(shapely.distance(g, self.polygons[int(near[0])]))

    def point_clearance(self, p: Point) -> float:
        """Least distance (m) from ``p`` to a polygon (inf without polygons)."""
        if not self.polygons:
            return math.inf
        g = ShPoint(p)
        near = self._tree.query_nearest(g, all_matches=False)
        return float(shapely.distance(g, self.polygons[int(near[0])]))

    def point_clear(self, p: Point) -> bool:
        """Whether ``p`` keeps the margin: not closer than ``margin - tol`` (m) to a
        polygon (the planner's test of its start and goal)."""
        return not self.point_clearance(p) < self._d


def _rings(g: object) -> list[np.ndarray]:
    """Every ring (closed coordinate arrays) of the polygon or multipolygon ``g``."""
    out: list[np.ndarray] = []
    for part in shapely.get_parts(np.array([g], dtype=object)):
        if part.is_empty or part.geom_type != "Polygon":
            continue
        out.append(np.asarray(part.exterior.coords, dtype=np.float64)[:, :2])
        out.extend(np.asarray(r.coords, dtype=np.float64)[:, :2] for r in part.interiors)
    return out


class Verifier(ShapelyVerifier):
    """:class:`ShapelyVerifier`'s checks through compiled loops (module doc): the same
    verdicts, except within ``SLIVER`` (1e-9 m) of the threshold, where these refuse.
    ``clearance`` and ``point_clearance`` (reported distances) stay the reference's."""

    def __init__(self, polygons: Sequence[Polygon], margin: float, chord_error_m: float) -> None:
        super().__init__(polygons, margin, chord_error_m)
        self._lim = (self._d if self._d > 0.0 else 0.0) + _k.SLIVER
        self._edges = _k.edges_of([_rings(g) for g in self._geoms])
        self._raw_edges = (
            self._edges if self._d > 0.0 else _k.edges_of([_rings(g) for g in self.polygons])
        )

    def segment_clear(self, seg: Segment) -> bool:
        if not self._geoms:
            return True
        if isinstance(seg, Line):
            (ax, ay), (bx, by) = seg.a, seg.b
            if seg.length <= TINY:  # checked as the point, as the reference does
                bx, by = ax, ay
            return not _k.line_blocked(
                float(ax), float(ay), float(bx), float(by), self._lim, *self._edges
            )
        cx, cy = seg.center
        step = seg.chord_angle(self.chord_error_m)
        return not _k.arc_blocked(
            float(cx),
            float(cy),
            float(seg.radius),
            float(seg.start_angle),
            float(seg.sweep),
            step,
            self._lim,
            *self._edges,
        )

    def point_clear(self, p: Point) -> bool:
        if not self.polygons or self._d <= 0.0:
            return True  # a distance is never below a negative threshold
        d = _k.point_distance(float(p[0]), float(p[1]), *self._raw_edges)
        return bool(d > self._d + _k.SLIVER)


class FreeScreen:
    """A quick, one-sided test against the inflated polygons of a polyline planner's map
    (``local``: its merged inflated polygons in the local frame of ``origin``): a point or
    segment it calls *clearly free* stays more than ``SLIVER`` away from every one of them,
    so it is free for the map's index and the planner's blocker too (both test the same
    polygons eroded by the map's tolerance); a point it calls *clearly blocked*
    (:meth:`states`) lies deeper inside one than those erode it; anything else is left to
    those."""

    def __init__(
        self, local: Sequence[Polygon], origin: Point, local_limit_m: float, tol: float = 1e-7
    ) -> None:
        self.origin = (float(origin[0]), float(origin[1]))
        self.limit = float(local_limit_m)
        self.deep = max(DEEP_M, DEEP_TOLS * float(tol))
        self._edges = _k.edges_of([_rings(g) for g in local])
        self._empty = len(local) == 0

    def states(self, pts: npt.ArrayLike) -> npt.NDArray[np.int8]:
        """Per point of the ``(n, 2)`` array ``pts`` (m): 1 when clearly free (as
        :meth:`clearly_free`), 0 when clearly blocked (inside a polygon, more than
        ``deep`` m from its boundary: inside the polygon eroded by the map's tolerance,
        which the index tests), -1 when only the map's index can say."""
        a = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        x = a[:, 0] - self.origin[0]
        y = a[:, 1] - self.origin[1]
        if self._empty:
            out = np.ones(len(a), dtype=np.int8)
        else:
            out = _k.points_state(
                np.ascontiguousarray(x), np.ascontiguousarray(y), _k.SLIVER, self.deep,
                *self._edges,
            )  # fmt: skip
        out[~(np.maximum(np.abs(x), np.abs(y)) <= self.limit)] = -1
        return out

    def state(self, p: Point) -> int:
        """:meth:`states` of the one point ``p`` (m), without the arrays."""
        x, y = float(p[0]) - self.origin[0], float(p[1]) - self.origin[1]
        if not max(abs(x), abs(y)) <= self.limit:
            return -1
        if self._empty:
            return 1
        return int(_k.point_state(x, y, _k.SLIVER, self.deep, *self._edges))

    def route(self, a: Point, b: Point) -> tuple[int, int, int]:
        """``(state(a), state(b), line)`` in one compiled call, ``line`` 1 when
        :meth:`clearly_free` ``(a, b)``, 0 when :meth:`clearly_blocked`, -1 otherwise."""
        ox, oy = self.origin
        ax, ay = float(a[0]) - ox, float(a[1]) - oy
        bx, by = float(b[0]) - ox, float(b[1]) - oy
        lim = self.limit
        in_a = max(abs(ax), abs(ay)) <= lim
        in_b = max(abs(bx), abs(by)) <= lim
        if self._empty:
            return (1 if in_a else -1), (1 if in_b else -1), (1 if in_a and in_b else -1)
        code = _k.route_states(ax, ay, bx, by, _k.SLIVER, self.deep, *self._edges)
        sa, sb, line = code // 9 - 1, (code // 3) % 3 - 1, code % 3 - 1
        if not (in_a and in_b):
            line = -1
        return (sa if in_a else -1), (sb if in_b else -1), line

    def clearly_blocked(self, a: Point, b: Point) -> bool:
        """Whether the segment ``ab`` (m) has a point clearly blocked (as :meth:`states`
        0: deep inside a polygon, so inside the polygons the map's index and the
        planner's blocker test): then the planner's straight-line test fails too. False
        also when it cannot tell (or a point lies beyond the map's local range)."""
        ox, oy = self.origin
        ax, ay = float(a[0]) - ox, float(a[1]) - oy
        bx, by = float(b[0]) - ox, float(b[1]) - oy
        if self._empty or not max(abs(ax), abs(ay), abs(bx), abs(by)) <= self.limit:
            return False
        return bool(_k.segment_deep(ax, ay, bx, by, _k.SLIVER, self.deep, *self._edges))

    def clearly_free(self, a: Point, b: Point | None = None) -> bool:
        """Whether the point ``a`` (or the segment ``ab``) is clearly free; False also when
        a point lies beyond the map's local range (the planner then says why)."""
        ox, oy = self.origin
        ax, ay = float(a[0]) - ox, float(a[1]) - oy
        bx, by = (ax, ay) if b is None else (float(b[0]) - ox, float(b[1]) - oy)
        if not max(abs(ax), abs(ay), abs(bx), abs(by)) <= self.limit:
            return False
        if self._empty:
            return True
        return not _k.line_blocked(ax, ay, bx, by, _k.SLIVER, *self._edges)
