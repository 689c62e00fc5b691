"""Inflating obstacles by the margin: uavfleet's chord-bounded construction against GEOS
round-join buffers with the fixed ``1 / cos(pi / 16)`` radius correction (the previous
method), in the same run, on seeded maps of 10, 200 and 1000 obstacles (2 m margin).

Columns: time to inflate every obstacle (ms, best of ``--repeat``; wall-clock on a shared
machine, so read the ratio printed below each table), time to merge them
(ms), vertices of the merged polygons, and the worst clearance of an inflated boundary
from its own obstacle, as a share of the margin (below 1: the margin is cut).

    python benchmarks/margin.py [--sizes 10,200,1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from uavfleet.geometry import inflate_one, merge, polygons_of
from uavfleet.planning.random_maps import random_obstacles

MARGIN = 2.0


def geos_round(p: Polygon, margin: float) -> BaseGeometry:
    """The previous method: a GEOS round-join buffer, radius scaled by 1 / cos(pi / 16)."""
    q = shapely.make_valid(p) if not p.is_valid else p
    return q.buffer(margin / math.cos(math.pi / 16), quad_segs=4, join_style="round")


def run(
    name: str, f: Callable[[Polygon, float], BaseGeometry], obs: list[Polygon], rep: int
) -> tuple[str, float]:
    best = math.inf
    grown: list[BaseGeometry] = []
    for _ in range(rep):
        t0 = time.perf_counter()
        grown = [f(p, MARGIN) for p in obs]
        best = min(best, time.perf_counter() - t0)
    t0 = time.perf_counter()
    merged = merge(grown)
    t_merge = time.perf_counter() - t0
    verts = sum(len(shapely.get_coordinates(p)) for p in merged)
    worst = min(
        float(shapely.make_valid(p).distance(g.boundary)) / MARGIN
        for p, g in zip(obs, grown, strict=True)
        if polygons_of(g)
    )
    return f"| {name} | {best * 1e3:.0f} | {t_merge * 1e3:.0f} | {verts} | {worst:.4f} |", best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,200,1000")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for n in [int(s) for s in args.sizes.split(",")]:
        obs = [Polygon(o) for o in random_obstacles(n, np.random.default_rng(n))]
        print(f"\n{n} obstacles, margin {MARGIN} m\n")
        print("| method | inflate (ms) | merge (ms) | vertices | worst clearance / margin |")
        print("|---|---|---|---|---|")
        ours, t_ours = run("uavfleet (tangent fans)", inflate_one, obs, args.repeat)
        geos, t_geos = run("GEOS round buffer, 1/cos(pi/16)", geos_round, obs, args.repeat)
        print(ours)
        print(geos)
        print(f"\ninflating takes {t_ours / t_geos:.1f}x GEOS's time (same run)")


if __name__ == "__main__":
    main()
