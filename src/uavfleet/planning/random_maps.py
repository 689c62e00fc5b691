"""Seeded random obstacle maps for tests and benchmarks: buildings and no-fly zones.

Coordinates in metres, local east-north frame, inside the square ``[0, side]²`` where
``side = spacing * sqrt(n)`` keeps the density constant as ``n`` grows. Same ``rng``
state, same map.
"""

from __future__ import annotations

import math

import numpy as np

from uavfleet.world import Point, Ring


def _building(rng: np.random.Generator, cx: float, cy: float) -> Ring:
    w, h = rng.uniform(5.0, 30.0, size=2)
    a = rng.uniform(0.0, math.pi)
    shape = rng.integers(0, 4)
    if shape == 0:  # L-shaped
        pts = [(0, 0), (w, 0), (w, h / 2), (w / 2, h / 2), (w / 2, h), (0, h)]
    elif shape == 1:  # U-shaped, opening up
        pts = [(0, 0), (w, 0), (w, h), (0.7 * w, h), (0.7 * w, 0.3 * h)]
        pts += [(0.3 * w, 0.3 * h), (0.3 * w, h), (0, h)]
    else:
        pts = [(0, 0), (w, 0), (w, h), (0, h)]
    c, s = math.cos(a), math.sin(a)
    return tuple(
        (cx + (x - w / 2) * c - (y - h / 2) * s, cy + (x - w / 2) * s + (y - h / 2) * c)
        for x, y in pts
    )


def _no_fly_zone(rng: np.random.Generator, cx: float, cy: float) -> Ring:
    k = int(rng.integers(5, 10))
    r = rng.uniform(8.0, 25.0)
    ang = np.sort(rng.uniform(0.0, 2 * math.pi, size=k))
    rad = r * rng.uniform(0.6, 1.0, size=k)
    return tuple(
        (cx + float(q * math.cos(t)), cy + float(q * math.sin(t)))
        for q, t in zip(rad, ang, strict=True)
    )


def map_side(n: int, spacing: float = 60.0) -> float:
    """Side (m) of the square map holding ``n`` obstacles."""
    return spacing * math.sqrt(max(n, 1))


def random_obstacles(
    n: int, rng: np.random.Generator, spacing: float = 60.0, nfz_share: float = 0.25
) -> list[Ring]:
    """``n`` obstacles: buildings (rectangles, L and U shapes, rotated) and no-fly zones
    (star-shaped polygons), centres uniform in the map square. They may overlap."""
    side = map_side(n, spacing)
    out: list[Ring] = []
    for _ in range(n):
        cx, cy = rng.uniform(0.0, side, size=2)
        if rng.uniform() < nfz_share:
            out.append(_no_fly_zone(rng, float(cx), float(cy)))
        else:
            out.append(_building(rng, float(cx), float(cy)))
    return out


def random_points(n: int, rng: np.random.Generator, side: float) -> list[Point]:
    """``n`` points uniform in ``[0, side]²`` (m)."""
    xy = rng.uniform(0.0, side, size=(n, 2))
    return [(float(x), float(y)) for x, y in xy]
