"""Inflating obstacles by the safety margin and merging what overlaps.

Join style: **round**, with the buffer radius scaled by ``1 / cos(pi / (4 * quad_segs))``.
GEOS approximates each round join by chords whose vertices lie on the circle of the
buffer radius, so the chords cut inside the true margin disc by up to
``r * (1 - cos(pi / (4 * quad_segs)))``. Scaling the radius makes the polygon
*circumscribe* the exact Minkowski sum (obstacle ⊕ disc of radius ``margin``): every
point on or outside the inflated boundary keeps at least ``margin`` from the original
obstacle, and the excess is small (1.9 % of the margin at the default ``quad_segs=4``).
Mitre joins would be exact on straight edges but turn acute corners into long spikes
(or, with a mitre limit, into bevels that cut the margin); square joins overshoot by 41 %.

Overlapping inflated polygons are merged with ``unary_union`` so no dead-end slivers
remain where margins overlap. A merged polygon may enclose pockets of free space: they
are kept as holes (interior rings), so what lies inside a pocket stays reachable from
inside it only.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from uavfleet.errors import InputError

DEFAULT_QUAD_SEGS = 4


def inflation_radius(margin: float, quad_segs: int = DEFAULT_QUAD_SEGS) -> float:
    """Buffer radius (m) whose chord approximation still keeps ``margin`` everywhere."""
    if margin <= 0.0:
        return 0.0
    return margin / math.cos(math.pi / (4 * quad_segs))


def polygons_of(geom: BaseGeometry) -> list[Polygon]:
    """The non-empty polygons of a (multi)polygon or collection, in a deterministic order."""
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        parts = list(geom.geoms)
    else:
        parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon | MultiPolygon)]
        flat: list[Polygon] = []
        for g in parts:
            flat.extend(polygons_of(g))
        parts = flat
    polys = [p for p in parts if isinstance(p, Polygon) and not p.is_empty and p.area > 0.0]
    return sorted(polys, key=lambda p: (p.bounds[0], p.bounds[1], p.bounds[2], p.bounds[3]))


def inflate_one(polygon: Polygon, margin: float, quad_segs: int = DEFAULT_QUAD_SEGS) -> Polygon:
    """One obstacle inflated by ``margin`` (m), round joins (see the module doc)."""
    poly = shapely.make_valid(polygon) if not polygon.is_valid else polygon
    r = inflation_radius(margin, quad_segs)
    grown = poly.buffer(r, quad_segs=quad_segs, join_style="round") if r > 0 else poly.buffer(0)
    if r > 0 and grown.area < poly.area:
        # GEOS returns an empty buffer for distances that are tiny relative to the
        # coordinates (1e-12 m at 2e4 m): never let an obstacle shrink or vanish.
        grown = shapely.union(grown, poly.buffer(0))
    parts = polygons_of(grown)
    if len(parts) == 1:
        return parts[0]
    merged = shapely.unary_union(parts)
    out = polygons_of(merged)
    if not out:
        raise InputError("an obstacle polygon with zero area cannot be inflated by a zero margin")
    return out[0] if len(out) == 1 else max(out, key=lambda p: p.area)


def merge(polygons: Iterable[Polygon]) -> list[Polygon]:
    """Union of already-inflated polygons, split into disjoint polygons (holes kept)."""
    polys = [p for p in polygons if not p.is_empty]
    if not polys:
        return []
    merged = shapely.unary_union(polys)
    return [shapely.remove_repeated_points(p) for p in polygons_of(merged)]


def inflate(
    polygons: Sequence[Polygon], margin: float, quad_segs: int = DEFAULT_QUAD_SEGS
) -> list[Polygon]:
    """Inflate every polygon by ``margin`` (m) and merge overlaps (see the module doc)."""
    return merge(inflate_one(p, margin, quad_segs) for p in polygons)
