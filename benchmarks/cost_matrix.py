"""Many-to-many path lengths (the task assigner's cost matrix): ``planner.lengths(origins =
UAV positions, destinations = task positions)`` on generated missions
(``generate_scenario(uavs, tasks, obstacles, 10, seed)``), the intersection planner against
the visibility graph, in the same run.

Columns: build (s, constructing the planner), first (ms, the first matrix), next (ms,
median of ``--repeats`` calls with the same tasks and every origin moved a few metres, as
at the next assignment event), pop-up (ms, median of ``--repeats`` rounds of one of the
scenario's pop-ups added, then the matrix with moved origins), and the largest relative
difference from the visibility graph's matrix over all of them (inf patterns must match).
Times are process CPU (the host is shared; waiting for a core is not work). The peer is
:class:`~uavfleet.planning.VisibilityGraphPlanner` (the reduced visibility graph, scipy's
Dijkstra from every origin, rebuilt on a map change), the oracle of the tests.

Measured (``--obstacles 40,80 --sizes 20x200,50x200 --repeats 3``; shared 2-core host
under heavy load, CPU ms per call, both planners in the same run; every matrix equal):

    obstacles  matrix   first ms (ours / peer)   next ms       pop-up ms
           40  20x200        188 / 233            9.3 / 300     48 / 518
           40  50x200        182 / 319             28 / 350     64 / 523
           80  20x200        433 / 401             15 / 400    136 / 1008
           80  50x200        476 / 663             31 / 583    102 / 1204

    python benchmarks/cost_matrix.py [--obstacles 30,80,200] [--sizes 10x40,50x200] [--repeats 5]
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


def run(n_obs: int, n_uav: int, n_task: int, repeats: int = 5) -> list[list[str]]:
    sc = generate_scenario(n_uav, n_task, n_obs, max(10, repeats), seed=1)
    obs = {o.id: o.shape() for o in sc.obstacles}
    popups: list[Polygon] = [p.shape_at(0.0) for p in sc.popups[:repeats]]
    o: Pts = [u.position for u in sc.uavs]
    d: Pts = [t.position for t in sc.tasks]
    rng = np.random.default_rng(0)
    moved = [_moved(o, rng) for _ in range(2 * repeats)]
    rows: list[list[str]] = []
    mats: dict[str, list[np.ndarray]] = {}
    for cls in (IntersectionPlanner, VisibilityGraphPlanner):
        t0 = time.process_time()
        p = cls(dict(obs), margin_m=sc.margin_m)
        tb = time.process_time() - t0
        t0 = time.process_time()
        got = [p.lengths(o, d)]
        t1 = time.process_time() - t0
        nexts, pops = [], []
        for k in range(repeats):
            t0 = time.process_time()
            got.append(p.lengths(moved[k], d))
            nexts.append(time.process_time() - t0)
        for k, poly in enumerate(popups):
            t0 = time.process_time()
            p.add_obstacle(f"popup{k}", poly)
            got.append(p.lengths(moved[repeats + k], d))
            pops.append(time.process_time() - t0)
        mats[p.name] = got
        rows.append([p.name, str(n_obs), f"{n_uav}x{n_task}", f"{tb:.3f}", f"{1e3 * t1:.1f}"])
        rows[-1] += [f"{1e3 * np.median(nexts):.1f}", f"{1e3 * np.median(pops):.1f}"]
    ref = mats["visibility_graph"]
    for row in rows:
        err = max(_rel(r, m) for r, m in zip(ref, mats[row[0]], strict=True))
        row.append("0" if err < 1e-9 else f"{err:.1e}")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--obstacles", default="30,80,200")
    ap.add_argument("--sizes", default="10x40,50x200")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    head = ["planner", "obstacles", "matrix", "build s", "first ms", "next ms", "pop-up ms"]
    head.append("rel err")
    rows = [head]
    for n_obs in [int(x) for x in a.obstacles.split(",")]:
        for size in a.sizes.split(","):
            nu, nt = (int(x) for x in size.split("x"))
            rows += run(n_obs, nu, nt, a.repeats)
    widths = [max(len(r[k]) for r in rows) for k in range(len(head))]
    for k, r in enumerate(rows):
        print(" | ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
        if k == 0:
            print("-+-".join("-" * w for w in widths))


if __name__ == "__main__":
    main()
