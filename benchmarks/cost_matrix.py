"""Many-to-many path lengths (the task assigner's cost matrix): ``planner.lengths(origins =
UAV positions, destinations = task positions)`` on generated missions
(``generate_scenario(uavs, tasks, obstacles, 10, seed)``), the intersection planner against
the visibility graph, in the same run.

Columns: build (s, constructing the planner), first (s, the first matrix), next (s, the
same tasks with every origin moved a few metres, as at the next negotiation), pop-up (s,
one obstacle added, then the matrix with moved origins), and the largest relative
difference from the visibility graph's matrix over all three (inf patterns must match).

    python benchmarks/cost_matrix.py [--obstacles 30,80,200] [--sizes 10x40,50x200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from shapely.geometry import Polygon

from uavfleet.planning import IntersectionPlanner, VisibilityGraphPlanner
from uavfleet.scenario.generate import generate_scenario

Pts = list[tuple[float, float]]


def _moved(pts: Pts, rng: np.random.Generator) -> Pts:
    return [(x + float(rng.normal()) * 3.0, y + float(rng.normal()) * 3.0) for x, y in pts]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    if not np.array_equal(np.isinf(a), np.isinf(b)):
        return float("inf")
    fin = np.isfinite(a)
    if not fin.any():
        return 0.0
    return float(np.max(np.abs(a[fin] - b[fin]) / np.maximum(np.abs(a[fin]), 1e-12)))


def run(n_obs: int, n_uav: int, n_task: int) -> list[list[str]]:
    sc = generate_scenario(n_uav, n_task, n_obs, 10, seed=1)
    obs = {o.id: o.shape() for o in sc.obstacles}
    popup: Polygon = sc.popups[0].shape_at(0.0)
    o: Pts = [u.position for u in sc.uavs]
    d: Pts = [t.position for t in sc.tasks]
    rng = np.random.default_rng(0)
    o2, o3 = _moved(o, rng), _moved(o, rng)
    rows: list[list[str]] = []
    mats: dict[str, list[np.ndarray]] = {}
    for cls in (IntersectionPlanner, VisibilityGraphPlanner):
        t0 = time.perf_counter()
        p = cls(dict(obs), margin_m=sc.margin_m)
        tb = time.perf_counter() - t0
        t0 = time.perf_counter()
        m1 = p.lengths(o, d)
        t1 = time.perf_counter() - t0
        t0 = time.perf_counter()
        m2 = p.lengths(o2, d)
        t2 = time.perf_counter() - t0
        t0 = time.perf_counter()
        p.add_obstacle("popup", popup)
        m3 = p.lengths(o3, d)
        t3 = time.perf_counter() - t0
        mats[p.name] = [m1, m2, m3]
        rows.append([p.name, str(n_obs), f"{n_uav}x{n_task}", f"{tb:.3f}", f"{t1:.3f}"])
        rows[-1] += [f"{t2:.3f}", f"{t3:.3f}"]
    ref = mats["visibility_graph"]
    for row in rows:
        err = max(_rel(r, m) for r, m in zip(ref, mats[row[0]], strict=True))
        row.append("0" if err < 1e-9 else f"{err:.1e}")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--obstacles", default="30,80,200")
    ap.add_argument("--sizes", default="10x40,50x200")
    a = ap.parse_args()
    head = ["planner", "obstacles", "matrix", "build s", "first s", "next s", "pop-up s", "rel err"]
    rows = [head]
    for n_obs in [int(x) for x in a.obstacles.split(",")]:
        for size in a.sizes.split(","):
            nu, nt = (int(x) for x in size.split("x"))
            rows += run(n_obs, nu, nt)
    widths = [max(len(r[k]) for r in rows) for k in range(len(head))]
    for k, r in enumerate(rows):
        print(" | ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
        if k == 0:
            print("-+-".join("-" * w for w in widths))


if __name__ == "__main__":
    main()
