"""Geometry core: inflation by the safety margin, merging, and a queryable obstacle index.

>>> from uavfleet.geometry import ObstacleMap
>>> m = ObstacleMap({"box": [(0, 0), (10, 0), (10, 10), (0, 10)]}, margin=2.0)
>>> m.index.is_free((11.0, 5.0)), m.index.is_free((13.0, 5.0))
(False, True)
>>> m.index.segment_free((-5, -5), (-5, 15)), m.index.segment_free((-5, 5), (15, 5))
(True, False)
"""

from uavfleet.geometry.index import DEFAULT_TOL, Hit, ObstacleIndex
from uavfleet.geometry.inflate import (
    DEFAULT_QUAD_SEGS,
    inflate,
    inflate_one,
    inflation_radius,
    merge,
    polygons_of,
)
from uavfleet.geometry.margin import DEFAULT_MARGIN_M, MarginGeometry, geometry_of
from uavfleet.geometry.obstacle_map import Component, ObstacleMap, as_polygon

__all__ = [
    "DEFAULT_MARGIN_M",
    "DEFAULT_QUAD_SEGS",
    "DEFAULT_TOL",
    "Component",
    "Hit",
    "MarginGeometry",
    "ObstacleIndex",
    "ObstacleMap",
    "as_polygon",
    "geometry_of",
    "inflate",
    "inflate_one",
    "inflation_radius",
    "merge",
    "polygons_of",
]
