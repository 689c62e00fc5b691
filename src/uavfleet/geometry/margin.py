"""One obstacle geometry per run: the static obstacles as drawn, and inflated by the
safety margin once.

A :class:`MarginGeometry` holds a scenario's static obstacles by id, the one margin
``margin_m`` (m) and, built lazily and once, what every reader of that geometry needs:
the inflated and merged map (:attr:`map`, exactly what the planners search), a private
copy of it for a planner that adds pop-ups (:meth:`planner_map`, no second inflation),
the merged polygons to draw (:attr:`merged`), an index and a tree over the raw polygons
(the safety monitor's intrusions and clearance, the avoider's view of known obstacles),
and :meth:`grow`, the inflation by the same margin of a shape that appears later (a
moving pop-up's margin as drawn, a pop-up a plug-in planner's map does not keep; a pop-up
the planner's map keeps is read back from it, :meth:`ObstacleMap.inflated`).

:func:`geometry_of` gives the same object for the same scenario object, so validation,
the planner, the simulator and the drawing code of one run share it.

>>> g = MarginGeometry({"box": [(0, 0), (10, 0), (10, 10), (0, 10)]}, margin_m=2.0)
>>> g.map.index.is_free((11.0, 5.0)), g.raw_index.clearance((11.0, 5.0))
(False, 1.0)
>>> g.planner_map() is g.map, len(g.merged)
(False, 1)
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable, Mapping
from functools import cached_property
from typing import TYPE_CHECKING

import shapely
from shapely.geometry import MultiPolygon, Polygon

from uavfleet.geometry.index import ObstacleIndex
from uavfleet.geometry.inflate import inflate_one
from uavfleet.geometry.obstacle_map import ObstacleMap, PolygonLike, as_polygon

if TYPE_CHECKING:
    from uavfleet.world import Scenario

DEFAULT_MARGIN_M = 2.0
"""The safety margin (m) a scenario keeps when it names none; the one default."""

RAW_TOL_M = 1e-9
"""Tolerance (m) of the index over the raw polygons (intrusions are measured, not planned)."""


class MarginGeometry:
    """The static obstacles of a run (id -> polygon, m) and their inflation by
    ``margin_m`` (m), each built once (see the module doc). Treat it as read-only: the
    planner gets :meth:`planner_map`, never :attr:`map` itself."""

    def __init__(
        self, obstacles: Mapping[str, PolygonLike] | Iterable[PolygonLike], margin_m: float
    ) -> None:
        items = (
            list(obstacles.items())
            if isinstance(obstacles, Mapping)
            else [(f"obstacle{i}", p) for i, p in enumerate(obstacles)]
        )
        self.raw: dict[str, Polygon] = {oid: as_polygon(p) for oid, p in items}
        self.margin_m = float(margin_m)

    @classmethod
    def of(cls, scenario: Scenario) -> MarginGeometry:
        """A new geometry of ``scenario``'s static obstacles and ``margin_m``."""
        return cls({o.id: o.shape() for o in scenario.obstacles}, scenario.margin_m)

    @cached_property
    def map(self) -> ObstacleMap:
        """The obstacles inflated by the margin and merged, as the planners see them."""
        return ObstacleMap(self.raw, margin=self.margin_m)

    def planner_map(self) -> ObstacleMap:
        """A copy of :attr:`map` that a planner may change (pop-ups join it)."""
        return self.map.copy()

    @property
    def merged(self) -> tuple[Polygon, ...]:
        """The merged inflated polygons in world coordinates (m): what is drawn."""
        return self.map.polygons

    @property
    def raw_polygons(self) -> tuple[Polygon, ...]:
        """The obstacles as drawn, in the given order."""
        return tuple(self.raw.values())

    @cached_property
    def raw_index(self) -> ObstacleIndex:
        """An index over the raw polygons, in the given order (intrusions, clearance)."""
        return ObstacleIndex(self.raw_polygons, tol=RAW_TOL_M)

    @cached_property
    def raw_tree(self) -> shapely.STRtree:
        """An STRtree over the raw polygons in world coordinates, in the given order."""
        return shapely.STRtree(list(self.raw_polygons))

    def grow(self, shape: Polygon) -> Polygon | MultiPolygon:
        """``shape`` (a pop-up's footprint now) inflated by the same margin (m)."""
        return inflate_one(shape, self.margin_m)


_BY_SCENARIO: dict[int, tuple[weakref.ref[Scenario], MarginGeometry]] = {}


def geometry_of(scenario: Scenario) -> MarginGeometry:
    """The one :class:`MarginGeometry` of ``scenario`` (the same object for the same
    scenario object while it lives; a changed copy of a scenario is a new object)."""
    key = id(scenario)
    hit = _BY_SCENARIO.get(key)
    if hit is not None and hit[0]() is scenario:
        return hit[1]
    g = MarginGeometry.of(scenario)
    _BY_SCENARIO[key] = (weakref.ref(scenario), g)
    weakref.finalize(scenario, _BY_SCENARIO.pop, key, None)
    return g
