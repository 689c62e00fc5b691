"""Task assignment: the paper's negotiation, Hungarian and the sequence planner, against
OR-Tools routing and PyVRP as quality anchors and a lower bound.

Each assigner flies a whole event-driven, constant-speed mission (``run_mission``: an event
at every task completion, all UAVs re-assigned). The anchors solve the same instance as a
static min-makespan open-route problem (UAVs start at their positions, do not return):
OR-Tools with a global span cost on the distance dimension, PyVRP with a maximum route
distance tightened by bisection (five solves sharing the time limit). Lower bound: the
larger of the farthest task's nearest-UAV time and the minimum spanning forest rooted at
the UAVs divided by the fleet's total speed.

Obstacle instances: 40 random obstacles; the all-pairs path lengths over UAV starts and
tasks come from one batch ``IntersectionPlanner.lengths`` call per instance
(``MatrixCosts``), shared by the anchors, the lower bound and every mission; only UAVs
re-planned in mid-leg need new planner queries (exact, cached, counted in the time of
the event that asked). The sequence planner runs with its defaults: a fixed step budget
per event and no time cap, so its results are deterministic; the times are wall-clock on
a shared machine and noisy.

``--dist uniform,clustered,one_base,many_tasks`` runs obstacle-free instances of each task
distribution instead (20 x 200; many_tasks 10 x 200) and prints the sequence planner's
gap to PyVRP and OR-Tools per distribution (``--anchor-s``: their time limit;
``--anchor-clock cpu`` counts PyVRP's limit in CPU seconds, so that a loaded machine does
not starve it of iterations; ``--no-ortools`` leaves OR-Tools out).

Run: ``make bench`` (installs the ``bench`` extra) or ``.venv/bin/python
benchmarks/task_assignment.py [--quick]``. Prints one table per cost model.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from uavfleet.assignment import ASSIGNERS, Agent, EuclideanCosts, run_mission
from uavfleet.assignment.base import CostOracle
from uavfleet.sim import components
from uavfleet.world import AssignmentConfig, Task

SPEED = 15.0
SCALE = 100  # integer distances for the solvers: centimetres


DISTS = ("uniform", "clustered", "one_base", "many_tasks")
DIST_SIZES = {"uniform": (20, 200), "clustered": (20, 200), "one_base": (20, 200)}
DIST_SIZES["many_tasks"] = (10, 200)  # 20 tasks per UAV
CLUSTERS = 8  # clustered: task clusters, each a normal spread of side / 25 around a centre


def instance(seed: int, n: int, m: int, side: float, free=None, dist: str = "uniform"):
    """UAVs and tasks on a ``side`` x ``side`` m square. ``dist``: ``uniform`` (and
    ``many_tasks``, a size) everything uniform; ``clustered`` tasks in ``CLUSTERS`` normal
    clusters; ``one_base`` every UAV starting from the centre (tasks uniform)."""
    rng = np.random.default_rng(seed)

    def point():
        while True:
            p = (float(rng.uniform(0, side)), float(rng.uniform(0, side)))
            if free is None or free(p):
                return p

    centres = [point() for _ in range(CLUSTERS)] if dist == "clustered" else []

    def task_point():
        if not centres:
            return point()
        while True:
            cx, cy = centres[int(rng.integers(len(centres)))]
            x, y = rng.normal((cx, cy), side / 25)
            p = (float(np.clip(x, 0, side)), float(np.clip(y, 0, side)))
            if free is None or free(p):
                return p

    base = (side / 2, side / 2)
    agents = [
        Agent(f"u{i:02d}", base if dist == "one_base" else point(), speed_mps=SPEED)
        for i in range(n)
    ]
    tasks = [Task(f"t{j:04d}", task_point()) for j in range(m)]
    return agents, tasks


def full_matrix(oracle: CostOracle, agents, tasks):
    pts = [a.position for a in agents] + [t.position for t in tasks]
    return np.asarray(oracle.costs(pts, pts), dtype=float)


def makespan_of(routes: Sequence[Sequence[int]], mat: np.ndarray, n: int) -> tuple[float, float]:
    """Routes as node indices (agents 0..n-1 start, tasks n..); (makespan s, total m)."""
    worst, total = 0.0, 0.0
    for k, r in enumerate(routes):
        d, prev = 0.0, k
        for node in r:
            d += mat[prev, node]
            prev = node
        worst = max(worst, d / SPEED)
        total += d
    return worst, total


def lower_bound(mat: np.ndarray, n: int) -> float:
    m = mat.shape[0] - n
    far = float(np.max(np.min(mat[:n, n:], axis=0))) / SPEED
    # Prim's algorithm over the tasks, all UAV starts merged into one root (dense, O(m^2))
    tt = np.where(np.isfinite(mat[n:, n:]), mat[n:, n:], np.inf)
    best = np.min(mat[:n, n:], axis=0).astype(float)  # distance of each task to the tree
    in_tree = np.zeros(m, dtype=bool)
    forest = 0.0
    for _ in range(m):
        j = int(np.argmin(np.where(in_tree, np.inf, best)))
        forest += float(best[j])
        in_tree[j] = True
        best = np.minimum(best, tt[j])
    return max(far, forest / (n * SPEED))


def ortools_solve(mat: np.ndarray, n: int, seconds: float):
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    size = mat.shape[0] + 1  # node 0: a free end depot
    big = np.zeros((size, size), dtype=np.int64)
    big[1:, 1:] = np.rint(np.where(np.isfinite(mat), mat, 1e7) * SCALE)
    big[:, 0] = 0
    rows = big.tolist()
    manager = pywrapcp.RoutingIndexManager(size, n, list(range(1, n + 1)), [0] * n)
    routing = pywrapcp.RoutingModel(manager)

    def cb(i: int, j: int) -> int:
        return rows[manager.IndexToNode(i)][manager.IndexToNode(j)]

    idx = routing.RegisterTransitCallback(cb)
    routing.SetArcCostEvaluatorOfAllVehicles(idx)
    routing.AddDimension(idx, 0, int(big.max()) * size, True, "distance")
    routing.GetDimensionOrDie("distance").SetGlobalSpanCostCoefficient(100)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(seconds * 1000))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        return None
    routes = []
    for k in range(n):
        i = routing.Start(k)
        r = []
        i = sol.Value(routing.NextVar(i))
        while not routing.IsEnd(i):
            r.append(manager.IndexToNode(i) - 1)
            i = sol.Value(routing.NextVar(i))
        routes.append(r)
    return makespan_of(routes, mat, n)


class MaxCpuTime:
    """PyVRP stopping criterion: ``seconds`` of this process's CPU time (PyVRP's own
    ``MaxRuntime`` counts wall time, which on a loaded machine buys it fewer iterations)."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.start: float | None = None

    def __call__(self, best_cost: float) -> bool:
        now = time.process_time()
        if self.start is None:
            self.start = now
        return now - self.start > self.seconds


ANCHOR_CLOCK = {"clock": "wall", "ortools": True}  # set by --anchor-clock / --no-ortools


def pyvrp_label(seconds: float) -> str:
    cpu = " CPU" if ANCHOR_CLOCK["clock"] == "cpu" else ""
    return f"PyVRP {seconds:.0f}{cpu} s"


def pyvrp_solve(mat: np.ndarray, n: int, seconds: float, lb: float):
    from pyvrp import Model
    from pyvrp.stop import MaxRuntime

    stop = MaxCpuTime if ANCHOR_CLOCK["clock"] == "cpu" else MaxRuntime

    size = mat.shape[0]
    dist = np.rint(np.where(np.isfinite(mat), mat, 1e7) * SCALE).astype(np.int64).tolist()
    steps = 5
    best: tuple[float, float] | None = None
    lo, hi = lb * SPEED, math.inf
    for step in range(steps):
        limit = None if step == 0 or not math.isfinite(hi) else (lo + hi) / 2
        model = Model()
        end_loc = model.add_location(x=0, y=0)
        locs = [model.add_location(x=0, y=0) for _ in range(size)]  # our matrix order
        end = model.add_depot(end_loc)
        starts = [model.add_depot(locs[k]) for k in range(n)]
        for k in range(n):
            kw = {} if limit is None else {"max_distance": int(limit * SCALE)}
            model.add_vehicle_type(num_available=1, start_depot=starts[k], end_depot=end, **kw)
        for c in range(n, size):
            model.add_client(locs[c])
        for a, la in enumerate(locs):
            model.add_edge(la, end_loc, distance=0)
            model.add_edge(end_loc, la, distance=0)
            row = dist[a]
            for b, lb in enumerate(locs):
                if a != b:
                    model.add_edge(la, lb, distance=row[b])
        res = model.solve(stop=stop(seconds / steps), display=False, seed=0)
        if not res.is_feasible():
            lo = limit if limit is not None else lo
            continue
        routes: list[list[int]] = [[] for _ in range(n)]
        for r in res.best.routes():
            k = r.vehicle_type()
            routes[k] = [n + int(act.idx) for act in r if act.is_client()]
        ms = makespan_of(routes, mat, n)
        if best is None or ms[0] < best[0]:
            best = ms
        hi = ms[0] * SPEED - 1.0 / SCALE
    return best


Pt = tuple[float, float]


class MatrixCosts:
    """Planner path lengths with the all-pairs matrix over the instance's points (UAV
    starts and tasks) computed once, by one batch ``planner.lengths`` call, and shared by
    the anchors, the lower bound and every mission. Only origins off those points (UAVs
    re-planned in mid-leg) still go to the planner: one batch query per ``costs`` call for
    all the new origins, to the destinations they lack, cached (``planner_calls`` counts
    the queries).
    """

    def __init__(self, planner, points: Sequence[Pt], matrix: np.ndarray | None = None) -> None:
        self.planner = planner
        self.points = [(float(x), float(y)) for x, y in points]
        self.index = {p: i for i, p in enumerate(self.points)}
        if matrix is None:
            matrix = np.asarray(planner.lengths(self.points, self.points), dtype=float)
        self.matrix = matrix
        self.extra: dict[Pt, np.ndarray] = {}  # origin off the points -> row (nan: unknown)
        self.planner_calls = 0

    def fresh(self) -> MatrixCosts:
        """The same matrix, an empty cache: one per mission."""
        return MatrixCosts(self.planner, self.points, self.matrix)

    def costs(self, origins, destinations) -> np.ndarray:
        cols = [self.index[(float(x), float(y))] for x, y in destinations]
        ops = [(float(x), float(y)) for x, y in origins]
        # origins off the points: one batch planner query for all of them, to the union
        # of the destinations they still lack
        missing: dict[Pt, None] = {}
        need: set[int] = set()
        for p in ops:
            if p in self.index:
                continue
            row = self.extra.get(p)
            if row is None:
                row = self.extra[p] = np.full(len(self.points), np.nan)
            lack = [c for c in cols if np.isnan(row[c])]
            if lack:
                missing[p] = None
                need.update(lack)
        if missing:
            self.planner_calls += 1
            want = sorted(need)
            got = np.asarray(
                self.planner.lengths(list(missing), [self.points[c] for c in want]), dtype=float
            )
            for p, r in zip(missing, got, strict=True):
                self.extra[p][want] = r
        rows = [
            self.matrix[i] if (i := self.index.get(p)) is not None else self.extra[p] for p in ops
        ]
        return np.array([r[cols] for r in rows]).reshape(len(ops), len(cols))

    def path(self, a, b) -> tuple[Pt, ...]:
        res = self.planner.plan(a, b)
        path = tuple(getattr(res, "path", ()) or ())
        return path if len(path) >= 2 else (a, b)


def run_assigners(agents, tasks, oracle_factory: Callable[[], CostOracle]):
    out = {}
    components.register_defaults()
    cfg = AssignmentConfig()
    names = {"negotiation (paper)": "negotiation", "hungarian": "hungarian", "sequence": "sequence"}
    for name, algorithm in names.items():
        t0 = time.perf_counter()
        assigner = ASSIGNERS.make(algorithm, cfg, 0)  # as a simulated run builds it (seed 0)
        res = run_mission(agents, tasks, assigner, oracle_factory(), config=cfg)
        ms = [c * 1000 for c in res.compute_s]
        out[name] = {
            "makespan": res.makespan_s,
            "distance": res.total_distance_m,
            "median_ms": statistics.median(ms),
            "max_ms": max(ms),
            "rounds": res.rounds,
            "messages": res.messages,
            "events": len(res.events),
            "done": len(res.completed),
            "wall": time.perf_counter() - t0,
        }
    return out


def table(title: str, rows: list[tuple]) -> None:
    print(f"\n### {title}\n")
    head = (
        "| size | method | makespan s | vs best anchor | vs LB | distance m "
        "| ms/event median | max | rounds | messages |"
    )
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for r in rows:
        print("| " + " | ".join(r) + " |")


def bench(
    label: str,
    sizes: Sequence[tuple[int, int]],
    make_oracle: Callable[[int, int, int], tuple[Callable, Callable | None, float]],
    anchors: Sequence[float],
    skip_long_at: int,
    seeds: int = 1,
    dist: str = "uniform",
) -> list[tuple]:
    rows: list[tuple] = []
    for n, m in sizes:
        for seed in [1000 * n + m, *range(1, seeds)]:
            rows += bench_one(label, n, m, seed, make_oracle, anchors, skip_long_at, dist)
    table(label, rows)
    if seeds > 1:
        summary(label, rows)
    return rows


def bench_one(label, n, m, seed, make_oracle, anchors, skip_long_at, dist="uniform") -> list[tuple]:
    rows: list[tuple] = []
    build, free, side = make_oracle(n, m, seed)
    agents, tasks = instance(seed, n, m, side, free, dist)
    t_prep = time.perf_counter()
    factory = build(agents, tasks)
    t_prep = time.perf_counter() - t_prep
    mat = full_matrix(factory(), agents, tasks)
    lb = lower_bound(mat, n)
    anchor_res: dict[str, tuple[float, float] | None] = {}
    for secs in anchors:
        if secs > 1 and m >= skip_long_at:
            anchor_res[f"OR-Tools {secs:.0f} s"] = None
            anchor_res[pyvrp_label(secs)] = None
            continue
        if ANCHOR_CLOCK["ortools"]:
            anchor_res[f"OR-Tools {secs:.0f} s"] = ortools_solve(mat, n, secs)
        anchor_res[pyvrp_label(secs)] = pyvrp_solve(mat, n, secs, lb)
    found = [v[0] for v in anchor_res.values() if v is not None]
    best = min(found) if found else math.nan
    ours = run_assigners(agents, tasks, factory)
    size = f"{n}×{m}"
    for name, r in ours.items():
        rows.append(
            (
                size,
                name,
                f"{r['makespan']:.1f}",
                f"{(r['makespan'] / best - 1) * 100:+.1f} %",
                f"{(r['makespan'] / lb - 1) * 100:+.1f} %",
                f"{r['distance']:.0f}",
                f"{r['median_ms']:.2f}",
                f"{r['max_ms']:.1f}",
                str(r["rounds"]),
                str(r["messages"]),
            )
        )
    for name, v in anchor_res.items():
        if v is None:
            rows.append((size, name, "skipped" if m >= skip_long_at else "no solution", *["—"] * 7))
            continue
        rows.append(
            (
                size,
                name,
                f"{v[0]:.1f}",
                f"{(v[0] / best - 1) * 100:+.1f} %",
                f"{(v[0] / lb - 1) * 100:+.1f} %",
                f"{v[1]:.0f}",
                *["(static plan)", "", "", ""],
            )
        )
    rows.append((size, "lower bound", f"{lb:.1f}", "", "", "", "", "", "", ""))
    print(f"[{label}] {size} seed {seed} done (cost matrix {t_prep:.1f} s)", flush=True)
    return rows


def summary(label: str, rows: list[tuple]) -> None:
    """Per size and method over the seeds: mean gap to the best anchor, worst gap, and the
    largest per-event time."""
    print(f"\n### {label}: over the seeds\n")
    print("| size | method | mean gap | worst gap | runs | max ms/event |")
    print("|---|---|---|---|---|---|")
    groups: dict[tuple[str, str], list[tuple]] = {}
    for r in rows:
        if r[3].endswith("%"):
            groups.setdefault((r[0], r[1]), []).append(r)
    for (size, method), rs in groups.items():
        gaps = [float(r[3].rstrip(" %")) for r in rs]
        worst_ms = [float(r[7]) for r in rs if r[7] not in ("", "—")]
        ms = f"{max(worst_ms):.1f}" if worst_ms else ""
        print(
            f"| {size} | {method} | {statistics.mean(gaps):+.1f} % | {max(gaps):+.1f} % "
            f"| {len(rs)} | {ms} |"
        )


def gap_table(rows_by_dist: dict[str, list[tuple]], anchor_s: float) -> None:
    """The sequence planner per distribution against each anchor at ``anchor_s`` (mean
    and worst over the seeds: its mission makespan over the anchor's static plan)."""
    py, ort = pyvrp_label(anchor_s), f"OR-Tools {anchor_s:.0f} s"
    print(f"\n### sequence planner vs the anchors at {anchor_s:.0f} s, per distribution\n")
    print("| distribution | size | runs | vs PyVRP mean | worst | vs OR-Tools mean | worst "
          "| ms/event median | max |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for dist, rows in rows_by_dist.items():
        by_run: dict[tuple[str, int], dict[str, tuple]] = {}
        run = -1
        for r in rows:
            if r[1] == "negotiation (paper)":
                run += 1
            by_run.setdefault((r[0], run), {})[r[1]] = r
        gaps: dict[str, list[float]] = {py: [], ort: []}
        med, mx, size = [], [], ""
        for (sz, _), named in by_run.items():
            size = sz
            ours = named.get("sequence")
            if ours is None:
                continue
            med.append(float(ours[6]))
            mx.append(float(ours[7]))
            for a in (py, ort):
                if a in named and named[a][2] not in ("skipped", "no solution"):
                    gaps[a].append((float(ours[2]) / float(named[a][2]) - 1) * 100)

        def cell(v: list[float]) -> str:
            return f"{statistics.mean(v):+.1f} % | {max(v):+.1f} %" if v else "— | —"

        print(
            f"| {dist} | {size} | {len(med)} | {cell(gaps[py])} | {cell(gaps[ort])} "
            f"| {statistics.median(med):.1f} | {max(mx):.1f} |"
        )


def warm_up() -> None:
    """One small mission per assigner first: the sequence planner's compiled kernels load
    (or compile, on a fresh checkout) on their first call in a process, about 0.15 s
    (a few seconds) that belong to no event."""
    agents, tasks = instance(0, 3, 10, 1000.0)
    components.register_defaults()
    for name in ("negotiation", "hungarian", "sequence"):
        run_mission(agents, tasks, ASSIGNERS.make(name, AssignmentConfig(), 0), EuclideanCosts())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small sizes, 1 s anchors only")
    ap.add_argument(
        "--seeds",
        type=int,
        default=1,
        help="instances per size: the benchmark's own plus seeds 1..N-1, with a summary",
    )
    ap.add_argument("--sizes", help="UAVs x tasks to run, e.g. 20x200,10x50 (default: all)")
    ap.add_argument("--no-obstacles", action="store_true", help="skip the planner-cost table")
    ap.add_argument(
        "--dist",
        help=f"task distributions, comma-separated from {','.join(DISTS)}: obstacle-free "
        "instances of each (sizes: 20x200; many_tasks 10x200) and the sequence planner's "
        "gap to the anchors per distribution, instead of the size tables",
    )
    ap.add_argument(
        "--anchor-s",
        type=float,
        default=10.0,
        help="with --dist: the anchors' time limit per instance (s) [10; 60 for the record]",
    )
    ap.add_argument(
        "--anchor-clock",
        choices=("wall", "cpu"),
        default="wall",
        help="PyVRP's time limit in wall seconds (PyVRP's MaxRuntime) or in CPU seconds of "
        "this process (fair on a loaded machine: the same work as on a quiet one)",
    )
    ap.add_argument("--no-ortools", action="store_true", help="PyVRP as the only anchor")
    args = ap.parse_args()
    ANCHOR_CLOCK["clock"] = args.anchor_clock
    ANCHOR_CLOCK["ortools"] = not args.no_ortools
    warnings.filterwarnings("ignore", module="pyvrp")  # penalty warnings while bisecting
    sizes = [(3, 10), (10, 50), (20, 200), (50, 1000)]
    anchors = [1.0, 10.0]
    obstacle_sizes = [(3, 10), (10, 50), (20, 200)]
    if args.quick:
        sizes, anchors, obstacle_sizes = sizes[:2], [1.0], obstacle_sizes[:1]
    if args.sizes:
        wanted = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
        sizes = [s for s in sizes if s in wanted] or [(n, m) for n, m in wanted]
        obstacle_sizes = [s for s in obstacle_sizes if s in wanted]
    if args.no_obstacles:
        obstacle_sizes = []
    warm_up()

    def free_space(n: int, m: int, seed: int):
        return (lambda agents, tasks: EuclideanCosts), None, 1000.0

    # no time cap: the planner's step budget decides (deterministic), and the table shows
    # the time actually taken
    if args.dist:
        dists = [d.strip() for d in args.dist.split(",") if d.strip()]
        bad = [d for d in dists if d not in DISTS]
        if bad:
            ap.error(f"--dist: unknown {', '.join(bad)} (choose from {', '.join(DISTS)})")
        by_dist = {
            d: bench(
                f"{d} (Euclidean costs)",
                [DIST_SIZES[d]],
                free_space,
                [args.anchor_s],
                10**9,
                args.seeds,
                d,
            )
            for d in dists
        }
        gap_table(by_dist, args.anchor_s)
        return
    bench("obstacle-free (Euclidean costs)", sizes, free_space, anchors, 1000, args.seeds)
    if not obstacle_sizes:
        return

    from uavfleet.planning import IntersectionPlanner
    from uavfleet.planning.random_maps import map_side, random_obstacles

    def with_obstacles(n: int, m: int, seed: int):
        count = 40
        rng = np.random.default_rng(seed)
        planner = IntersectionPlanner(random_obstacles(count, rng, spacing=150.0), margin_m=2.0)
        idx = planner.obstacle_map.index

        def build(agents, tasks):
            pts = [a.position for a in agents] + [t.position for t in tasks]
            oracle = MatrixCosts(planner, pts)  # one batch planner query per instance
            return oracle.fresh

        return build, idx.is_free, map_side(count, 150.0)

    bench(
        "40 obstacles (planner costs)",
        obstacle_sizes,
        with_obstacles,
        anchors,
        1000,
        args.seeds,
    )


if __name__ == "__main__":
    main()
