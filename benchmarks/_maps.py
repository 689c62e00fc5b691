"""Seeded benchmark maps: buildings and no-fly zones (see uavfleet.planning.random_maps),
a 2 m margin with overlapping margins merged, and free start/goal pairs outside pockets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from uavfleet.geometry import ObstacleMap
from uavfleet.planning._common import Regions
from uavfleet.planning.random_maps import map_side, random_obstacles
from uavfleet.world import Point, Ring


@dataclass(frozen=True)
class BenchMap:
    """Raw obstacles (by id), their inflated merged polygons, query pairs, and one pop-up
    obstacle (id, raw ring) that blocks the straight line of pair 0."""

    n: int
    margin: float
    obstacles: dict[str, Ring]
    polygons: tuple[Polygon, ...]
    pairs: tuple[tuple[Point, Point], ...]
    popup: tuple[str, Ring]
    polygons_after: tuple[Polygon, ...]


def bench_map(n: int, seed: int = 2024, n_pairs: int = 100, margin: float = 2.0) -> BenchMap:
    rng = np.random.default_rng(seed + n)
    obs = {f"o{k}": r for k, r in enumerate(random_obstacles(n, rng))}
    m = ObstacleMap(obs, margin=margin)
    idx = m.index
    regions = Regions.of(m.polygons)
    side = map_side(n)
    pairs: list[tuple[Point, Point]] = []
    while len(pairs) < n_pairs:
        a, b = rng.uniform(0.0, side, size=(2, 2))
        pa, pb = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
        if not (idx.is_free(pa) and idx.is_free(pb)):
            continue
        if regions.locate(pa) != -1 or regions.locate(pb) != -1:
            continue  # pockets: the peers cannot represent them
        if np.hypot(*(b - a)) < side / 4:
            continue
        pairs.append((pa, pb))
    # pop-up: a 12 m square on the midpoint of a pair's straight line, endpoints kept free
    for k in range(len(pairs)):
        a, b = np.asarray(pairs[k][0]), np.asarray(pairs[k][1])
        cx, cy = (a + b) / 2
        ring: Ring = ((cx - 6, cy - 6), (cx + 6, cy - 6), (cx + 6, cy + 6), (cx - 6, cy + 6))
        after = ObstacleMap(obs, margin=margin)
        after.add("popup", ring)
        if after.index.is_free(pairs[k][0]) and after.index.is_free(pairs[k][1]):
            pairs[0], pairs[k] = pairs[k], pairs[0]
            break
    return BenchMap(n, margin, obs, m.polygons, tuple(pairs), ("popup", ring), after.polygons)
