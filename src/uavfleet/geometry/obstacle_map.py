"""A changing map: named obstacles, inflated and merged, with cheap add and remove.

The map keeps each source obstacle's own inflated polygon and the merged components
built from them. Adding an obstacle unions it only with the components it touches;
removing one re-merges only its own component. The :class:`ObstacleIndex` over the
components is rebuilt lazily after a change (an STRtree build, milliseconds for
thousands of polygons), never the inflation of the whole map.

Local frame. Far from (0, 0) (1e9 m and beyond) the float spacing exceeds the 1e-7 m
tolerance of the segment tests and GEOS drops tiny buffers, so answers would be silently
wrong. The map therefore works in a local frame: every geometry is translated by
:attr:`ObstacleMap.origin` (:func:`~uavfleet.geometry.index.origin_of`: the whole-metre
centre of the first obstacles' bounds, or (0, 0) for maps within 1e6 m of it, where
nothing changes). :attr:`local_polygons` are what the planners use; :attr:`polygons`,
:attr:`components` and :attr:`index` speak world coordinates. An obstacle or point
more than ``local_limit_m`` from the origin (7e6 m at the default tolerance, where it
would again fall below the float spacing) is rejected with an :class:`InputError`
naming it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from uavfleet.errors import InputError
from uavfleet.geometry.index import DEFAULT_TOL, ObstacleIndex, origin_of
from uavfleet.geometry.inflate import DEFAULT_QUAD_SEGS, inflate_one, merge, polygons_of
from uavfleet.world import Point

PolygonLike: TypeAlias = Polygon | Iterable[Point]

# Farthest a local coordinate may be from the origin, in units of the tolerance over
# the float epsilon: at 1e-7 m this is 7e6 m, where the spacing is 1/64 of the tolerance.
LOCAL_LIMIT_ULPS = 64.0


def as_polygon(p: PolygonLike) -> Polygon:
    """A shapely polygon from a polygon or a sequence of (x, y) vertices (m)."""
    if isinstance(p, Polygon):
        return p
    return Polygon([(float(x), float(y)) for x, y in p])


@dataclass(frozen=True)
class Component:
    """One merged, inflated polygon and the ids of the source obstacles it covers."""

    polygon: Polygon
    sources: frozenset[str]


class ObstacleMap:
    """Named obstacles inflated by ``margin`` (m), merged where margins overlap.

    ``margin`` is keyword-only and required (no default: a run's maps all take the run's
    margin, :mod:`uavfleet.geometry.margin`)."""

    def __init__(
        self,
        obstacles: Mapping[str, PolygonLike] | Iterable[PolygonLike] = (),
        *,
        margin: float,
        quad_segs: int = DEFAULT_QUAD_SEGS,
        tol: float = DEFAULT_TOL,
    ) -> None:
        if margin < 0:
            raise InputError(f"margin: must be >= 0, got {margin}")
        self.margin = float(margin)
        self.quad_segs = quad_segs
        self.tol = tol
        items = (
            list(obstacles.items())
            if isinstance(obstacles, Mapping)
            else [(f"obstacle{i}", p) for i, p in enumerate(obstacles)]
        )
        self._inflated: dict[str, BaseGeometry] = {}
        self._raw: dict[str, Polygon] = {}
        raws = [(oid, as_polygon(poly)) for oid, poly in items]
        self.origin: Point = origin_of([r for _, r in raws])
        self.local_limit_m = tol / (LOCAL_LIMIT_ULPS * 2.0**-52)
        for oid, raw in raws:
            self._raw[oid] = raw
            self._inflated[oid] = self._grow(self._local(raw, f"obstacle {oid!r}"))
        self._components: list[Component] = self._merge(self._inflated)
        self._index: ObstacleIndex | None = None
        self._world: tuple[Component, ...] | None = None
        self.version = 0

    def copy(self) -> ObstacleMap:
        """An independent map with the same obstacles, inflated polygons and components
        (nothing is inflated again; shapely geometries are immutable, so they are shared)."""
        twin = ObstacleMap.__new__(ObstacleMap)
        twin.margin, twin.quad_segs, twin.tol = self.margin, self.quad_segs, self.tol
        twin.origin, twin.local_limit_m = self.origin, self.local_limit_m
        twin._raw = dict(self._raw)
        twin._inflated = dict(self._inflated)
        twin._components = list(self._components)
        twin._index = self._index  # read-only; a change of either map drops its own
        twin._world = self._world
        twin.version = self.version
        return twin

    # -- the local frame ------------------------------------------------------------------
    def _local(self, raw: Polygon, what: str) -> Polygon:
        """``raw`` translated into the local frame; InputError if it lies too far out."""
        ox, oy = self.origin
        far = _farthest(raw, self.origin)
        if not far <= self.local_limit_m:
            raise InputError(
                f"{what}: lies {far:.3g} m from the map's reference point ({ox:g}, {oy:g}); "
                f"beyond {self.local_limit_m:.3g} m the {self.tol:g} m tolerance is below "
                "the float spacing (keep a map's obstacles and points within that distance "
                "of each other)"
            )
        if ox == 0.0 and oy == 0.0:
            return raw
        return shapely.transform(raw, lambda c: c - np.array([ox, oy]))

    def to_local(self, p: Point, name: str) -> Point:
        """World point ``p`` (m) in the local frame; InputError naming ``name`` if it lies
        more than ``local_limit_m`` from the origin."""
        ox, oy = self.origin
        x, y = float(p[0]) - ox, float(p[1]) - oy
        if not max(abs(x), abs(y)) <= self.local_limit_m:
            raise InputError(
                f"{name}: ({p[0]:g}, {p[1]:g}) lies {max(abs(x), abs(y)):.3g} m from the map's "
                f"reference point ({ox:g}, {oy:g}); beyond {self.local_limit_m:.3g} m the "
                f"{self.tol:g} m tolerance is below the float spacing"
            )
        return (x, y)

    def to_world(self, p: Point) -> Point:
        """Local point ``p`` back in world coordinates (m)."""
        return (float(p[0]) + self.origin[0], float(p[1]) + self.origin[1])

    @property
    def local_polygons(self) -> tuple[Polygon, ...]:
        """The merged inflated polygons in the local frame (stable objects until the map
        changes), in index order: what the planners work with."""
        return tuple(c.polygon for c in self._components)

    def _grow(self, raw: Polygon) -> BaseGeometry:
        """``raw`` inflated by the margin plus ``tol`` (so that what the index, which
        allows ``tol`` of depth, calls free keeps the full margin); 0 stays 0."""
        grow = self.margin + self.tol if self.margin > 0 else 0.0
        return inflate_one(raw, grow, self.quad_segs, self.tol)

    def _merge(self, inflated: Mapping[str, BaseGeometry]) -> list[Component]:
        polys = merge(inflated.values(), self.tol)
        if not polys:
            return []
        tree = shapely.STRtree(polys)
        members: list[set[str]] = [set() for _ in polys]
        for oid in sorted(inflated):
            for part in polygons_of(inflated[oid]):  # every part, each in its component
                hits = tree.query(part.representative_point(), predicate="intersects")
                if len(hits) == 0:
                    hits = tree.query(part, predicate="intersects")
                if len(hits):
                    members[int(hits[0])].add(oid)
        return [Component(p, frozenset(m)) for p, m in zip(polys, members, strict=True)]

    # -- reading --------------------------------------------------------------------------
    @property
    def components(self) -> tuple[Component, ...]:
        """The merged components in world coordinates."""
        if self.origin == (0.0, 0.0):
            return tuple(self._components)
        if self._world is None:
            shift = np.array(self.origin)
            self._world = tuple(
                Component(shapely.transform(c.polygon, lambda q: q + shift), c.sources)
                for c in self._components
            )
        return self._world

    @property
    def polygons(self) -> tuple[Polygon, ...]:
        """The merged inflated polygons in world coordinates, in index order."""
        return tuple(c.polygon for c in self.components)

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(sorted(self._raw))

    def raw(self, oid: str) -> Polygon:
        """A source obstacle as given (not inflated)."""
        return self._raw[oid]

    def inflated(self, oid: str) -> BaseGeometry:
        """Source obstacle ``oid`` inflated by the map's margin (plus ``tol``), before
        merging, in world coordinates: the polygon the map built when it was added."""
        g = self._inflated[oid]
        if self.origin == (0.0, 0.0):
            return g
        return shapely.transform(g, lambda q: q + np.array(self.origin))

    @property
    def index(self) -> ObstacleIndex:
        if self._index is None:
            self._index = ObstacleIndex(self.local_polygons, self.tol, origin=self.origin)
        return self._index

    def __contains__(self, oid: object) -> bool:
        return oid in self._raw

    def __len__(self) -> int:
        return len(self._raw)

    # -- changing -------------------------------------------------------------------------
    def add(self, oid: str, polygon: PolygonLike) -> None:
        """Add (or replace) obstacle ``oid``; only the components it touches are re-merged."""
        raw = as_polygon(polygon)
        grown = self._grow(self._local(raw, f"obstacle {oid!r}"))  # may raise: nothing changed
        if oid in self._raw:
            self.remove(oid)
        self._raw[oid] = raw
        self._inflated[oid] = grown
        touching = [c for c in self._components if c.polygon.intersects(grown)]
        keep = [c for c in self._components if not c.polygon.intersects(grown)]
        sub = {o: self._inflated[o] for c in touching for o in c.sources}
        sub[oid] = grown
        self._components = self._sorted(keep + self._merge(sub))
        self._changed()

    def remove(self, oid: str) -> None:
        """Remove obstacle ``oid``; only its own component is re-merged."""
        if oid not in self._raw:
            raise KeyError(oid)
        del self._raw[oid]
        del self._inflated[oid]
        mine = [c for c in self._components if oid in c.sources]
        keep = [c for c in self._components if oid not in c.sources]
        sub = {o: self._inflated[o] for c in mine for o in c.sources if o != oid}
        self._components = self._sorted(keep + self._merge(sub))
        self._changed()

    @staticmethod
    def _sorted(components: list[Component]) -> list[Component]:
        return sorted(components, key=lambda c: (c.polygon.bounds, sorted(c.sources)))

    def _changed(self) -> None:
        self._index = None
        self._world = None
        self.version += 1


def _farthest(poly: Polygon, origin: Point) -> float:
    """Largest coordinate offset (m) of ``poly`` from ``origin`` (inf if not finite)."""
    b = poly.bounds
    if not b or not all(map(math.isfinite, b)):
        return math.inf
    ox, oy = origin
    return float(max(abs(b[0] - ox), abs(b[2] - ox), abs(b[1] - oy), abs(b[3] - oy)))
