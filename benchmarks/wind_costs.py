"""Time costs in a steady wind: the exact least time (the visibility graph with directed
time weights, ``WindTimePlanner``) against the time along the distance-shortest path (the
visibility-graph planner's path, timed in the same wind), in the same run.

Maps: the seeded benchmark maps (``planning/random_maps.py``, 2 m margin), random pairs of
free points; per map a wind of a random direction at the given fractions of the airspeed.
Columns, per (obstacles, wind / airspeed):

* pairs: pairs with a path;
* route differs: pairs whose time-shortest route is not the distance-shortest one
  (their times differ by more than 1e-9 relative);
* time along the shortest path over the least time, ``T_d / T* - 1``: median, p95, max;
* best task changes: of the "which of 8 tasks is quickest from here" questions (one per
  origin), how often the distance-shortest-path time picks another task than the exact
  time; and how often the plain path *length* picks another one;
* ms per matrix (8 x 8), exact and distance-only (median; noisy on a shared machine).

    python benchmarks/wind_costs.py [--sizes 10,40] [--winds 0.2,0.5] [--maps 6]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from uavfleet.planning.random_maps import map_side, random_obstacles
from uavfleet.planning.visibility_graph import VisibilityGraphPlanner
from uavfleet.planning.wind import WindTimePlanner, path_time_s

V = 10.0


def one_case(n: int, frac: float, maps: int) -> dict[str, object]:
    ratios: list[float] = []
    differs = pairs = 0
    pick_time = pick_len = questions = 0
    ms_exact: list[float] = []
    ms_dist: list[float] = []
    for k in range(maps):
        rng = np.random.default_rng(1000 * n + k)
        obs = random_obstacles(n, rng)
        ang = rng.uniform(0.0, 2.0 * math.pi)
        wind = (frac * V * math.cos(ang), frac * V * math.sin(ang))
        vg = VisibilityGraphPlanner(obs, 2.0)
        wt = WindTimePlanner(vg.obstacle_map, airspeed_mps=V, wind=wind)
        side = map_side(n)
        pts = [(float(x), float(y)) for x, y in rng.uniform(0.0, side, size=(16, 2))]
        origins, tasks = pts[:8], pts[8:]
        t0 = time.perf_counter()
        exact = wt.times(origins, tasks)
        ms_exact.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        lengths = vg.lengths(origins, tasks)
        along = np.full_like(exact, np.inf)
        for i, o in enumerate(origins):
            for j, d in enumerate(tasks):
                res = vg.plan(o, d)
                if res.ok:
                    along[i, j] = path_time_s(res.path, V, wind)
        ms_dist.append((time.perf_counter() - t0) * 1e3)
        fin = np.isfinite(exact) & (exact > 0)
        pairs += int(fin.sum())
        r = along[fin] / exact[fin] - 1.0
        ratios += r.tolist()
        differs += int((r > 1e-9).sum())
        for i in range(len(origins)):
            row = fin[i]
            if not row.any():
                continue
            questions += 1
            best = int(np.argmin(np.where(row, exact[i], np.inf)))
            pick_time += int(np.argmin(np.where(row, along[i], np.inf))) != best
            pick_len += int(np.argmin(np.where(row, lengths[i], np.inf))) != best
    q = np.asarray(ratios)
    return {
        "n": n,
        "frac": frac,
        "pairs": pairs,
        "differs": differs,
        "median": float(np.median(q)) if len(q) else math.nan,
        "p95": float(np.quantile(q, 0.95)) if len(q) else math.nan,
        "max": float(q.max()) if len(q) else math.nan,
        "pick_time": pick_time,
        "pick_len": pick_len,
        "questions": questions,
        "ms_exact": float(np.median(ms_exact)),
        "ms_dist": float(np.median(ms_dist)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="10,40")
    ap.add_argument("--winds", default="0.2,0.5")
    ap.add_argument("--maps", type=int, default=6)
    a = ap.parse_args()
    print(
        "| obstacles | wind / airspeed | pairs | route differs | T_d / T* - 1 (median, p95, max) "
        "| best task changes: time along shortest, length | ms per 8x8: exact, distance-only |"
    )
    print("|---|---|---|---|---|---|---|")
    for n in (int(s) for s in a.sizes.split(",")):
        for frac in (float(s) for s in a.winds.split(",")):
            c = one_case(n, frac, a.maps)
            print(
                f"| {c['n']} | {c['frac']:.2f} | {c['pairs']} | {c['differs']} "
                f"| {100 * c['median']:.3f} %, {100 * c['p95']:.2f} %, {100 * c['max']:.2f} % "
                f"| {c['pick_time']}/{c['questions']}, {c['pick_len']}/{c['questions']} "
                f"| {c['ms_exact']:.1f}, {c['ms_dist']:.1f} |"
            )


if __name__ == "__main__":
    main()
