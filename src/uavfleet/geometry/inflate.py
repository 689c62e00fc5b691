"""Inflating obstacles by the safety margin and merging what overlaps.

The inflated polygon is built here, not by GEOS ``buffer``: GEOS rounds the number of
chords per round join, so one chord can span up to 1.5 x (90° / ``quad_segs``) and cut
inside the margin disc by more than any fixed radius correction allows (2.4 % of the
margin at some corner angles with ``1 / cos(pi / 16)``). Here every edge is offset by
exactly ``margin`` (a half-strip on the free side) and every convex corner gets a fan
whose chords are all **tangent to the margin circle** (none spans more than
``90° / quad_segs``, so its vertices lie at most ``margin / cos(pi / (4 * quad_segs))``
out, 1.9 % at the default ``quad_segs=4``). The union of the obstacle, the half-strips
and the fans contains the exact Minkowski sum (obstacle ⊕ disc of radius ``margin``):
every point on or outside the inflated boundary keeps at least ``margin`` from the
obstacle, for every corner angle, and straight edges keep exactly ``margin``. A convex
obstacle (the common case) needs no union: its inflated ring is the fans' outer
vertices in order. Mitre joins would turn acute corners into long spikes; square joins
overshoot by 41 %.

A non-convex obstacle without holes needs no union either. Orient the obstacle
counter-clockwise; every strip and fan is a simple polygon, and the sum of their
boundaries, all turning the same way, is the obstacle's boundary plus one closed chain:
the strips' outer edges joined by the fans' outer vertices at convex corners and by a
detour through the corner itself at reflex ones (the strips' radial ends, which the
neighbouring pieces do not cancel there). That chain winds around a point as many times
as there are pieces holding it, plus one inside the obstacle, so never negatively: the
inflated polygon is exactly the set of points it winds around, which is GEOS's zero
buffer of the self-intersecting ring (positive winding kept), about twice as fast as the
union of the pieces. The result is checked (every boundary point ``margin`` away, no
gross over-cover), and the union of the pieces stays as the fallback, and for obstacles
with holes.

Overlapping inflated polygons are merged with ``unary_union`` so no dead-end slivers
remain where margins overlap. A merged polygon may enclose pockets of free space: they
are kept as holes (interior rings), so what lies inside a pocket stays reachable from
inside it only.

Point contacts. Where two parts touch in a single point (two obstacles meeting at a
corner, a self-touching obstacle repaired into two parts, a hole touching its shell),
free space is pinched to zero width. The convention is that **a point contact blocks
passage**: :func:`close_pinches` adds a small bridge (the convex hull of the boundary
points at ``PINCH_BRIDGE_M`` around the contact, so no new convex corner appears) that
fuses the parts, whatever the alignment of a query.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from uavfleet.errors import InputError

DEFAULT_QUAD_SEGS = 4
# Half-size (m) of the bridge closing a point contact (see the module doc); enlarged up
# to ``PINCH_BRIDGE_MAX_M`` where the parts meet at such sharp angles that the bridge's
# neck would be thinner than ``PINCH_NECK_TOLS`` x the index tolerance.
PINCH_BRIDGE_M = 1e-4
PINCH_BRIDGE_MAX_M = 1e-2
PINCH_NECK_TOLS = 20.0


def inflation_radius(margin: float, quad_segs: int = DEFAULT_QUAD_SEGS) -> float:
    """Largest distance (m) of an inflated corner vertex from its obstacle: the margin
    over ``cos`` of half the widest chord angle (straight edges keep exactly ``margin``)."""
    if margin <= 0.0:
        return 0.0
    return margin / math.cos(math.pi / (4 * quad_segs))


def polygons_of(geom: BaseGeometry) -> list[Polygon]:
    """The non-empty polygons of a (multi)polygon or collection, in a deterministic order."""
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [_without_slivers(geom)] if geom.area > 0.0 else []
    if isinstance(geom, MultiPolygon):
        parts = list(geom.geoms)
    else:
        parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon | MultiPolygon)]
        flat: list[Polygon] = []
        for g in parts:
            flat.extend(polygons_of(g))
        parts = flat
    polys = [
        _without_slivers(p)
        for p in parts
        if isinstance(p, Polygon) and not p.is_empty and p.area > 0.0
    ]
    return sorted(polys, key=lambda p: (p.bounds[0], p.bounds[1], p.bounds[2], p.bounds[3]))


# A hole whose area is below this share of its squared perimeter is a rounding sliver
# of a union (about 1e-16), not a pocket: a real pocket 1 µm wide and 10 m long is 2.5e-8.
# So is a hole whose perimeter is below 1e-9 of the polygon's.
SLIVER_RATIO = 1e-10


def _without_slivers(p: Polygon) -> Polygon:
    """``p`` without the zero-width holes a union can leave where pieces share an edge
    (filling one only ever blocks more, never less)."""
    if not p.interiors:
        return p
    tiny = 1e-9 * p.exterior.length  # or a speck of rounding, whatever its shape
    keep = [
        r for r in p.interiors if r.length > tiny and Polygon(r).area > SLIVER_RATIO * r.length**2
    ]
    return p if len(keep) == len(p.interiors) else Polygon(p.exterior, keep)


def _ring_points(ring: BaseGeometry) -> list[tuple[float, float]]:
    """A ring's vertices without the closing duplicate and without repeated points."""
    out: list[tuple[float, float]] = []
    for x, y in ring.coords[:-1]:
        if not out or (x, y) != out[-1]:
            out.append((x, y))
    while len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def _offset_pieces(
    polygon: Polygon, d: float, quad_segs: int
) -> tuple[Polygon | None, _Pieces, list[tuple[float, float]]]:
    """The pieces whose union is ``polygon`` inflated by ``d`` (m) (module doc): either
    the finished polygon (convex obstacles) or the half-strips and corner fans, one
    piece per edge.

    Plain Python over the vertices: obstacles have a handful of them, where numpy's
    per-call overhead would dominate."""
    poly = orient(polygon, sign=1.0)  # material on the left of every ring
    step = math.pi / (2 * quad_segs)
    cos, sin, atan2 = math.cos, math.sin, math.atan2
    parts: list[_RingParts] = []  # per ring: the data of its pieces
    outline: list[tuple[float, float]] = []  # the corner vertices, convex obstacles
    traced: list[tuple[float, float]] = []  # the pieces' outer chain (module doc)
    all_convex = not poly.interiors
    for ring in [poly.exterior, *poly.interiors]:
        x = _ring_points(ring)
        n = len(x)
        if n < 3:
            continue
        # edge i: x[i] -> x[i + 1]; unit direction, free-side normal, offset end points
        us, a_off, b_off = [], [], []
        for i in range(n):
            (x0, y0), (x1, y1) = x[i], x[(i + 1) % n]
            length = math.hypot(x1 - x0, y1 - y0)
            ux, uy = (x1 - x0) / length, (y1 - y0) / length
            us.append((ux, uy))
            a_off.append((x0 + d * uy, y0 - d * ux))  # right of the edge: the free side
            b_off.append((x1 + d * uy, y1 - d * ux))
        turns = []
        for i in range(n):
            (px, py), (ux, uy) = us[i - 1], us[i]
            turns.append(atan2(px * uy - py * ux, px * ux + py * uy))  # at x[i], left > 0
            if abs(turns[i]) <= 1e-12:
                # straight on: both strips share one offset point, or the union leaves
                # a zero-width crack between them
                a_off[i] = b_off[i - 1] if i > 0 else a_off[i]
        if abs(turns[0]) <= 1e-12:
            a_off[0] = b_off[n - 1]
        fans: dict[int, list[tuple[float, float]]] = {}
        for i in range(n):
            (px, py) = us[i - 1]
            th = turns[i]
            if th < -1e-12:
                all_convex = False
            if abs(th) > math.pi - 1e-9:  # the ring doubles back: a spike's tip, round it
                th, all_convex = math.pi, False
            if th <= 1e-12:
                # straight or reflex: the half-strips cover it; the chain goes through
                # the corner itself (the strips' radial ends)
                if th >= -1e-12:
                    traced.append(a_off[i])
                else:
                    traced.extend((b_off[i - 1], x[i], a_off[i]))
                continue
            k = max(1, math.ceil(th / step - 1e-9))
            phi = th / k
            r = d / cos(phi / 2)
            ang0 = atan2(-px, py)  # the previous edge's free-side normal (py, -px)
            cx, cy = x[i]
            mids = [
                (cx + r * cos(ang0 + (j + 0.5) * phi), cy + r * sin(ang0 + (j + 0.5) * phi))
                for j in range(k)
            ]
            outline.extend(mids)
            traced.extend(mids)
            fans[i] = mids
        parts.append((x, a_off, b_off, fans))
    if all_convex and len(outline) >= 3:
        whole = shapely.polygons(np.asarray(outline, dtype=float))  # faster than Polygon()
        if whole.is_valid and whole.covers(poly):
            return whole, _Pieces(poly, []), []
    return None, _Pieces(poly, parts), [] if poly.interiors else traced


_XY = tuple[float, float]
# one ring's corners, offset edge ends (a: start, b: end) and fans by corner
_RingParts = tuple[list[_XY], list[_XY], list[_XY], dict[int, list[_XY]]]


class _Pieces:
    """The obstacle and its half-strip-and-fan pieces, made into shapely polygons only if
    asked for (:func:`offset_polygon` needs them only as a fallback)."""

    def __init__(self, poly: Polygon, parts: list[_RingParts]) -> None:
        self.poly, self.parts = poly, parts

    def polygons(self) -> list[BaseGeometry]:
        # one piece per edge: its half-strip and the fan at its end (the fan turning by
        # at most 180°), so the union has half as many pieces
        rings: list[list[_XY]] = []
        for x, a_off, b_off, fans in self.parts:
            n = len(x)
            for i in range(n):
                j = (i + 1) % n
                if j in fans:
                    rings.append([x[i], x[j], a_off[j], *reversed(fans[j]), a_off[i]])
                else:
                    rings.append([x[i], x[j], b_off[i], a_off[i]])
        if not rings:
            return [self.poly]
        sizes = [len(q) + 1 for q in rings]
        coords = np.array([p for q in rings for p in (*q, q[0])], dtype=float)
        lr = shapely.linearrings(coords, indices=np.repeat(np.arange(len(rings)), sizes))
        return [self.poly, *shapely.polygons(lr).tolist()]


def offset_polygon(polygon: Polygon, d: float, quad_segs: int = DEFAULT_QUAD_SEGS) -> BaseGeometry:
    """``polygon`` (valid) inflated by ``d`` > 0 (m): contains every point within ``d``
    of it, corner vertices at most ``inflation_radius(d, quad_segs)`` out (module doc)."""
    whole, lazy, traced = _offset_pieces(polygon, d, quad_segs)
    if whole is not None:
        return whole
    if len(traced) >= 3:
        out = _winding_region(traced)
        if _keeps(out, polygon, d) and _not_over(out, polygon, d, quad_segs):
            return out
    pieces = lazy.polygons()
    out = shapely.unary_union(pieces)
    if _keeps(out, polygon, d):
        return out
    # GEOS's one-shot union can lose a piece on near-degenerate input (spikes turning
    # by almost 180°); one piece at a time is slower and has not failed
    out = pieces[0]
    for q in pieces[1:]:
        out = shapely.union(out, q)
    if _keeps(out, polygon, d):
        return out
    # last resort: a GEOS buffer whose radius covers its widest chord (1.5 x 90° / q)
    out = polygon.buffer(d / math.cos(0.75 * math.pi / (2 * quad_segs)) * 1.01, quad_segs=quad_segs)
    if _keeps(out, polygon, d):
        return out
    raise InputError("an obstacle polygon is too degenerate to be inflated by the margin")


def _winding_region(chain: list[tuple[float, float]]) -> BaseGeometry:
    """The points around which the closed ``chain`` winds at least once (it never winds
    negatively: module doc), i.e. GEOS's reading of a self-intersecting ring (a zero
    buffer keeps the areas of positive winding)."""
    return shapely.buffer(shapely.polygons(np.asarray(chain, dtype=float)), 0.0)


def _not_over(grown: BaseGeometry, polygon: Polygon, d: float, quad_segs: int) -> bool:
    """A guard against a gross over-cover: ``grown`` has no more area than the polygon,
    its edges' strips and one full corner polygon of radius ``inflation_radius``."""
    r = inflation_radius(d, quad_segs)
    bound = (
        polygon.area
        + polygon.length * d
        + 4 * quad_segs * r * r * math.tan(math.pi / (4 * quad_segs))
    )
    return bool(grown.area <= bound * (1.0 + 1e-9))


def _keeps(grown: BaseGeometry, polygon: Polygon, d: float) -> bool:
    """Whether ``grown`` holds ``polygon`` with every boundary point ``d`` (m) away."""
    if grown.is_empty or not grown.contains(polygon.representative_point()):
        return False
    return bool(float(polygon.distance(grown.boundary)) >= d * (1.0 - 1e-12))


def _linework(geom: BaseGeometry) -> list[list[tuple[float, float]]]:
    """The vertex chains of the zero-area parts (spikes, points) of a repaired obstacle."""
    if geom.is_empty or isinstance(geom, Polygon | MultiPolygon):
        return []
    if hasattr(geom, "geoms"):
        return [c for g in geom.geoms for c in _linework(g)]
    return [[(float(x), float(y)) for x, y in geom.coords]]


def offset_linework(chain: Sequence[tuple[float, float]], d: float, quad_segs: int) -> BaseGeometry:
    """A point or polyline inflated by ``d`` > 0 (m): a strip of half-width ``d`` along
    every segment and, at every vertex, a regular polygon circumscribing the disc."""
    nside = 4 * quad_segs
    r = d / math.cos(math.pi / nside)
    ring = [
        (
            r * math.cos((j + 0.5) * 2 * math.pi / nside),
            r * math.sin((j + 0.5) * 2 * math.pi / nside),
        )
        for j in range(nside)
    ]
    pieces: list[BaseGeometry] = [Polygon([(x + dx, y + dy) for dx, dy in ring]) for x, y in chain]
    for (x0, y0), (x1, y1) in itertools.pairwise(chain):
        length = math.hypot(x1 - x0, y1 - y0)
        if length > 0:
            nx, ny = d * (y1 - y0) / length, -d * (x1 - x0) / length
            pieces.append(
                Polygon(
                    [(x0 + nx, y0 + ny), (x1 + nx, y1 + ny), (x1 - nx, y1 - ny), (x0 - nx, y0 - ny)]
                )
            )
    return shapely.unary_union(pieces)


def _pinch_points(polys: Sequence[Polygon]) -> list[tuple[float, float]]:
    """Points where two of the (interior-disjoint) ``polys`` touch, or two rings of one
    polygon touch (a hole meeting its shell or another hole)."""
    found: list[tuple[float, float]] = []

    def take(g: BaseGeometry) -> None:
        for part in getattr(g, "geoms", [g]):
            if isinstance(part, Point) and not part.is_empty:
                found.append((float(part.x), float(part.y)))

    if len(polys) > 1:
        tree = shapely.STRtree(list(polys))
        left, right = tree.query(list(polys), predicate="intersects")
        for i, j in zip(left.tolist(), right.tolist(), strict=True):
            if i < j:
                take(shapely.intersection(polys[i], polys[j]))
    for p in polys:
        if not p.interiors:
            continue
        rings = [p.exterior, *p.interiors]
        rtree = shapely.STRtree(rings)
        left, right = rtree.query(rings, predicate="intersects")
        for i, j in zip(left.tolist(), right.tolist(), strict=True):
            if i < j:
                take(shapely.intersection(rings[i], rings[j]))
    return sorted(set(found))


def _bridge(c: tuple[float, float], lines: BaseGeometry, tol: float) -> Polygon:
    """The small convex patch that closes the point contact at ``c`` (module doc)."""
    delta = PINCH_BRIDGE_M
    centre = Point(c)
    while True:
        circle = centre.buffer(delta, quad_segs=16).exterior
        cut = np.asarray(shapely.get_coordinates(shapely.intersection(lines, circle)))
        hull = shapely.convex_hull(shapely.multipoints(np.vstack([cut, [c]])))
        ok = isinstance(hull, Polygon) and hull.area > 0.0
        if ok and centre.distance(hull.exterior) >= PINCH_NECK_TOLS * tol:
            return hull
        if delta >= PINCH_BRIDGE_MAX_M:
            return hull if ok else centre.buffer(delta, quad_segs=4)
        delta *= 10.0


def close_pinches(polys: Sequence[Polygon], tol: float = 1e-7) -> list[Polygon]:
    """``polys`` (interior-disjoint) with every point contact fused by a bridge, so a
    point contact blocks passage (module doc); unchanged when there is none."""
    points = _pinch_points(polys)
    if not points:
        return list(polys)
    lines = shapely.union_all([p.boundary for p in polys])
    bridges = [_bridge(c, lines, tol) for c in points]
    return polygons_of(shapely.unary_union([*polys, *bridges]))


def inflate_one(
    polygon: Polygon, margin: float, quad_segs: int = DEFAULT_QUAD_SEGS, tol: float = 1e-7
) -> Polygon | MultiPolygon:
    """One obstacle inflated by ``margin`` (m) (see the module doc). An invalid polygon
    is repaired first and **every** part is kept: parts that touch in a point are fused
    (a point contact blocks passage); parts apart come back as a MultiPolygon."""
    poly = shapely.make_valid(polygon) if not polygon.is_valid else polygon
    parts = polygons_of(poly)
    if margin > 0.0:
        # spikes and points a repair splits off are part of the obstacle: inflated too
        grown = [offset_polygon(p, margin, quad_segs) for p in parts]
        grown += [offset_linework(c, margin, quad_segs) for c in _linework(poly)]
        parts = polygons_of(shapely.unary_union(grown)) if len(grown) > 1 else grown
        parts = [q for g in parts for q in polygons_of(g)]
    elif len(parts) > 1:
        parts = polygons_of(shapely.unary_union(parts))
    if not parts:
        raise InputError("an obstacle polygon with zero area cannot be inflated by a zero margin")
    parts = close_pinches(parts, tol)
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


def merge(polygons: Iterable[BaseGeometry], tol: float = 1e-7) -> list[Polygon]:
    """Union of already-inflated polygons, split into disjoint polygons (holes kept),
    point contacts fused (a point contact blocks passage, see the module doc)."""
    polys = [p for p in polygons if not p.is_empty]
    if not polys:
        return []
    merged = polygons_of(shapely.unary_union(polys))
    return [shapely.remove_repeated_points(p) for p in close_pinches(merged, tol)]


def inflate(
    polygons: Sequence[Polygon], margin: float, quad_segs: int = DEFAULT_QUAD_SEGS
) -> list[Polygon]:
    """Inflate every polygon by ``margin`` (m) and merge overlaps (see the module doc)."""
    return merge(inflate_one(p, margin, quad_segs) for p in polygons)
