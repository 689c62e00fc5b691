"""A changing map: named obstacles, inflated and merged, with cheap add and remove.

The map keeps each source obstacle's own inflated polygon and the merged components
built from them. Adding an obstacle unions it only with the components it touches;
removing one re-merges only its own component. The :class:`ObstacleIndex` over the
components is rebuilt lazily after a change (an STRtree build, milliseconds for
thousands of polygons), never the inflation of the whole map.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TypeAlias

import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from uavfleet.errors import InputError
from uavfleet.geometry.index import DEFAULT_TOL, ObstacleIndex
from uavfleet.geometry.inflate import DEFAULT_QUAD_SEGS, inflate_one, merge, polygons_of
from uavfleet.world import Point

PolygonLike: TypeAlias = Polygon | Iterable[Point]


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
    """Named obstacles inflated by ``margin`` (m), merged where margins overlap."""

    def __init__(
        self,
        obstacles: Mapping[str, PolygonLike] | Iterable[PolygonLike] = (),
        margin: float = 0.0,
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
        for oid, poly in items:
            raw = as_polygon(poly)
            self._raw[oid] = raw
            self._inflated[oid] = self._grow(raw)
        self._components: list[Component] = self._merge(self._inflated)
        self._index: ObstacleIndex | None = None
        self.version = 0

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
        return tuple(self._components)

    @property
    def polygons(self) -> tuple[Polygon, ...]:
        """The merged inflated polygons, in index order."""
        return tuple(c.polygon for c in self._components)

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(sorted(self._raw))

    def raw(self, oid: str) -> Polygon:
        """A source obstacle as given (not inflated)."""
        return self._raw[oid]

    @property
    def index(self) -> ObstacleIndex:
        if self._index is None:
            self._index = ObstacleIndex(self.polygons, self.tol)
        return self._index

    def __contains__(self, oid: object) -> bool:
        return oid in self._raw

    def __len__(self) -> int:
        return len(self._raw)

    # -- changing -------------------------------------------------------------------------
    def add(self, oid: str, polygon: PolygonLike) -> None:
        """Add (or replace) obstacle ``oid``; only the components it touches are re-merged."""
        if oid in self._raw:
            self.remove(oid)
        raw = as_polygon(polygon)
        grown = self._grow(raw)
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
        self.version += 1
