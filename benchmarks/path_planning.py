"""Path planning among polygons: uavfleet's planners (the exact intersection planner, the
visibility graph and the paper's Algorithm 1 as printed) against networkx A* over a
prebuilt reduced visibility graph, extremitypathfinder and pyvisgraph, in the same run,
on seeded maps of 10, 50, 200 and 1000 obstacles (buildings and no-fly zones, 2 m margin,
overlapping margins merged), 100 start/goal pairs each.

The networkx peer is the plain approach: the reduced visibility graph (convex corners,
bitangent free edges; uavfleet's visibility-graph planner builds it) loaded into a
networkx graph once; a query connects start and goal to the corners they see (tangent
filter in numpy, segment tests as one vectorised shapely batch) and runs
``networkx.astar_path`` with the Euclidean heuristic.

Columns: preprocessing (s; ours includes inflating and merging, the peers get the merged
inflated polygons for free), median, p99 and max query (ms, first pass over the pairs),
warm median, p99 and max (ms, the same pairs again; only the intersection planner keeps
state between queries, so the others' warm figures are their first pass), the p99 of the
warm queries' CPU time (ms: on a loaded machine the wall-clock tail is mostly the time
the process waited for a core), first plan after adding one pop-up obstacle (ms: change + query; the peers and
the visibility graph rebuild), optimality gap against the best valid length found by any
planner (0 when below a relative 1e-9), and invalid paths (a segment entering an inflated obstacle by more than 1 µm, or
no path where one exists). Each planner runs in its own process with a time limit.
Below each table: the paper's Algorithm 1 against the exact planner on the same pairs
(length ratio over the pairs that need a detour, median and max, and the median time
ratio).

    python benchmarks/path_planning.py [--sizes 10,50,200,1000] [--pairs 100]
        [--prep-limit 120] [--oracle-limit 600]
"""

from __future__ import annotations

import argparse
import itertools
import math
import multiprocessing as mp
import os
import queue
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _maps import BenchMap, bench_map
from uavfleet.geometry import ObstacleIndex
from uavfleet.planning import IntersectionPlanner, PaperPlanner, VisibilityGraphPlanner

OURS = {
    "intersection": IntersectionPlanner,
    "visibility_graph": VisibilityGraphPlanner,
    "paper": PaperPlanner,
}
KINDS = [
    "intersection",
    "visibility_graph",
    "networkx",
    "paper",
    "extremitypathfinder",
    "pyvisgraph",
]
Path_ = list[tuple[float, float]]
Solve = Callable[[tuple[float, float], tuple[float, float]], tuple[Path_, float | None]]


def _plen(path: Path_) -> float:
    return float(sum(math.dist(a, b) for a, b in itertools.pairwise(path)))


def _ours(kind: str, bm: BenchMap) -> tuple[Solve, Callable[[], Solve]]:
    p = OURS[kind](bm.obstacles, margin_m=bm.margin)

    def solve(a: tuple[float, float], b: tuple[float, float]) -> tuple[Path_, float | None]:
        r = p.plan(a, b)
        return (list(r.path), r.length) if r.ok else ([], None)

    def change() -> Solve:
        p.add_obstacle(*bm.popup)
        return solve

    return solve, change


def _networkx(bm: BenchMap, after: bool = False) -> Solve:
    """A* (networkx) over the prebuilt reduced visibility graph of the map (module doc)."""
    import networkx as nx

    from uavfleet.geometry import ObstacleMap

    m = ObstacleMap(bm.obstacles, margin=bm.margin)
    if after:
        m.add(*bm.popup)
    vg = VisibilityGraphPlanner(m)
    xy = vg._vs.xy
    graph = nx.Graph()
    graph.add_weighted_edges_from(
        zip(vg._ei.tolist(), vg._ej.tolist(), vg._ew.tolist(), strict=True)
    )

    def solve(a: tuple[float, float], b: tuple[float, float]) -> tuple[Path_, float | None]:
        if vg._blocker.segment_free(a, b):
            return [a, b], math.dist(a, b)
        ends = {"s": a, "g": b}
        for name, p in ends.items():
            ids, dist = vg._sees(p)
            graph.add_weighted_edges_from(
                (name, k, d) for k, d in zip(ids.tolist(), dist.tolist(), strict=True)
            )

        def at(k: Any) -> tuple[float, float]:
            return ends[k] if isinstance(k, str) else (float(xy[k, 0]), float(xy[k, 1]))

        try:
            nodes = nx.astar_path(graph, "s", "g", heuristic=lambda u, v: math.dist(at(u), at(v)))
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            return [], None
        finally:
            for name in ends:
                if name in graph:
                    graph.remove_node(name)
        pts = [at(k) for k in nodes]
        return pts, _plen(pts)

    return solve


def _epf(polys: tuple[Any, ...]) -> Solve:
    from extremitypathfinder import PolygonEnvironment
    from shapely.geometry.polygon import orient

    b = np.array([q.bounds for q in polys])
    x0, y0 = b[:, 0].min() - 100, b[:, 1].min() - 100
    x1, y1 = b[:, 2].max() + 100, b[:, 3].max() + 100
    boundary = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    holes = [list(orient(q, sign=-1.0).exterior.coords)[:-1] for q in polys]
    env = PolygonEnvironment()
    env.store(boundary, holes, validate=False)
    env.prepare()

    def solve(a: tuple[float, float], b: tuple[float, float]) -> tuple[Path_, float | None]:
        path, length = env.find_shortest_path(a, b)
        if not path or length is None:
            return [], None
        pts = [(float(x), float(y)) for x, y in path]
        return pts, _plen(pts)

    return solve


def _pvg(polys: tuple[Any, ...]) -> Solve:
    import pyvisgraph as vg

    shapes = [[vg.Point(x, y) for x, y in list(q.exterior.coords)[:-1]] for q in polys]
    g = vg.VisGraph()
    g.build(shapes, workers=1, status=False)

    def solve(a: tuple[float, float], b: tuple[float, float]) -> tuple[Path_, float | None]:
        path = g.shortest_path(vg.Point(*a), vg.Point(*b))
        pts = [(float(p.x), float(p.y)) for p in path]
        if len(pts) < 2:
            return [], None
        return pts, _plen(pts)

    return solve


def _child(kind: str, bm: BenchMap, out: Any) -> None:
    import warnings

    warnings.simplefilter("ignore")
    try:
        t0 = time.perf_counter()
        if kind in OURS:
            solve, change = _ours(kind, bm)
        elif kind == "networkx":
            solve = _networkx(bm)

            def change() -> Solve:
                return _networkx(bm, after=True)

        else:
            make = _epf if kind == "extremitypathfinder" else _pvg
            solve = make(bm.polygons)

            def change() -> Solve:
                return make(bm.polygons_after)

        out.put(("prep", time.perf_counter() - t0))
        paths, lengths, times, cpu = [], [], [], []
        for a, b in bm.pairs:
            t, c = time.perf_counter(), time.process_time()
            path, length = solve(a, b)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            paths.append(path)
            lengths.append(length)
        warm = None
        if kind == "intersection":
            warm, cpu = [], []
            for a, b in bm.pairs:
                t, c = time.perf_counter(), time.process_time()
                solve(a, b)
                warm.append(time.perf_counter() - t)
                cpu.append(time.process_time() - c)
        t = time.perf_counter()
        solve2 = change()
        after_path, after_len = solve2(*bm.pairs[0])
        after_s = time.perf_counter() - t
        out.put(("done", (paths, lengths, times, warm, cpu, after_path, after_len, after_s)))
    except Exception as exc:
        out.put(("error", f"{type(exc).__name__}: {str(exc)[:80]}"))


def run_one(kind: str, bm: BenchMap, prep_limit: float, total_limit: float) -> dict[str, Any]:
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    proc = ctx.Process(target=_child, args=(kind, bm, q), daemon=True)
    proc.start()
    res: dict[str, Any] = {"kind": kind}
    try:
        tag, val = q.get(timeout=prep_limit)
        if tag == "error":
            res["note"] = f"failed: {val}"
            return res
        res["prep"] = val
        tag, val = q.get(timeout=total_limit)
        if tag == "error":
            res["note"] = f"failed after preprocessing: {val}"
            return res
        keys = ("paths", "lengths", "times", "warm", "cpu", "apath", "alen", "after")
        res.update(zip(keys, val, strict=True))
    except queue.Empty:
        stage = "preprocessing" if "prep" not in res else "queries"
        lim = prep_limit if stage == "preprocessing" else total_limit
        res["note"] = f"did not finish {stage} in {lim:.0f} s"
    finally:
        if proc.is_alive():
            proc.terminate()
        proc.join(5)
    return res


def _valid(idx: ObstacleIndex, path: Path_) -> bool:
    p = np.asarray(path, dtype=float)
    return len(p) >= 2 and bool(idx.segments_free(p[:-1], p[1:]).all())


def report(bm: BenchMap, results: list[dict[str, Any]]) -> None:
    idx = ObstacleIndex(bm.polygons, tol=1e-6)
    idx_after = ObstacleIndex(bm.polygons_after, tol=1e-6)
    n_pairs = len(bm.pairs)
    best = np.full(n_pairs, np.inf)
    for r in results:
        for k, (p, ln) in enumerate(zip(r.get("paths", []), r.get("lengths", []), strict=True)):
            if ln is not None and p[0] == bm.pairs[k][0] and _valid(idx, p):
                best[k] = min(best[k], ln)
    best_after = min(
        (r["alen"] for r in results if r.get("alen") is not None and _valid(idx_after, r["apath"])),
        default=math.inf,
    )
    nv = sum(len(q.exterior.coords) - 1 for q in bm.polygons)
    print(f"\n### {bm.n} obstacles ({len(bm.polygons)} merged polygons, {nv} vertices), ", end="")
    print(f"{n_pairs} pairs, margin {bm.margin} m\n")
    head = "| planner | prep s | query median ms | p99 | max | warm median ms | p99 | max | "
    head += (
        "warm CPU p99 ms | first plan after +1 obstacle ms | max gap % | invalid paths | notes |"
    )
    print(head)
    print("|" + "---|" * 13)
    for r in results:
        if "times" not in r:
            prep = f"{r['prep']:.2f}" if "prep" in r else "—"
            dashes = " — |" * 10
            print(f"| {r['kind']} | {prep} |{dashes} {r.get('note', '')} |")
            continue
        t = np.asarray(r["times"]) * 1e3
        wt = np.asarray(r["warm"] or r["times"]) * 1e3
        warm = f"{np.median(wt):.2f} | {np.percentile(wt, 99):.2f} | {wt.max():.2f}"
        warm += f" | {np.percentile(np.asarray(r['cpu']) * 1e3, 99):.2f}"
        gaps, invalid = [], 0
        for k, (p, ln) in enumerate(zip(r["paths"], r["lengths"], strict=True)):
            if ln is None:
                invalid += int(np.isfinite(best[k]))
                continue
            if not _valid(idx, p):
                invalid += 1
                continue
            gaps.append((ln - best[k]) / best[k])
        a_ok = r["alen"] is not None and _valid(idx_after, r["apath"])
        invalid += 0 if a_ok else 1
        if a_ok and np.isfinite(best_after):
            gaps.append((r["alen"] - best_after) / best_after)
        worst = max(gaps) if gaps else math.nan
        gap = "—" if not gaps else "0" if worst < 1e-9 else f"{worst * 100:.3g}"
        print(
            f"| {r['kind']} | {r['prep']:.2f} | {np.median(t):.2f} | {np.percentile(t, 99):.2f} "
            f"| {t.max():.2f} | {warm} | {r['after'] * 1e3:.1f} | {gap} | {invalid} / {n_pairs + 1} "
            f"| {r.get('note', '')} |"
        )
    by = {r["kind"]: r for r in results}
    _paper_vs_exact(bm, by.get("paper", {}), by.get("intersection", {}))
    ours = by.get("intersection", {})
    if "after" in ours:
        for peer in ("extremitypathfinder", "pyvisgraph", "visibility_graph", "networkx"):
            pr = by.get(peer, {})
            if "prep" in pr and "times" in pr:
                ratio = (pr["prep"] + float(np.median(pr["times"]))) / ours["after"]
                print(f"\nfirst plan after a change: {peer} (prep + median query) is ", end="")
                print(f"{ratio:.0f}x the intersection planner's change + query", end="")
            elif "note" in pr:
                print(f"\nfirst plan after a change: {peer} {pr['note']}", end="")
        warm = np.asarray(ours["warm"])
        stats = (np.median, lambda a: np.percentile(a, 99), np.max)
        for peer in ("networkx", "extremitypathfinder", "pyvisgraph", "visibility_graph"):
            pr = by.get(peer, {})
            if "times" in pr:
                t = np.asarray(pr["times"])
                ratios = " / ".join(f"{float(f(t)) / float(f(warm)):.1f}x" for f in stats)
                print(
                    f"\nwarm queries (median / p99 / max): {peer} takes {ratios} "
                    "the intersection planner's time",
                    end="",
                )
        print()


def _paper_vs_exact(bm: BenchMap, paper: dict[str, Any], exact: dict[str, Any]) -> None:
    """The paper's Algorithm 1 against the exact planner on the pairs that need a detour
    (the exact path has a bend): length ratio median/max and the median time ratio."""
    if "lengths" not in paper or "lengths" not in exact:
        return
    ratios, times = [], []
    for k in range(len(bm.pairs)):
        lp, le = paper["lengths"][k], exact["lengths"][k]
        if lp is None or le is None or len(exact["paths"][k]) <= 2 or le <= 0:
            continue
        ratios.append(lp / le)
        times.append(paper["times"][k] / max(exact["times"][k], 1e-9))
    if not ratios:
        return
    print(
        f"\npaper's Algorithm 1 vs exact on {len(ratios)} detours: length ratio median "
        f"{np.median(ratios):.4f}, max {max(ratios):.4f}; time ratio median "
        f"{np.median(times):.2f}",
        end="",
    )


def paper_map_table(n_pairs: int, seed: int) -> None:
    """The paper's Algorithm 1 against the exact planner on the paper simulation's map
    (scenarios/paper_simulation.yaml: ten obstacles, 2 m margin), in this process."""
    from uavfleet import api
    from uavfleet.reproduce.planners import free_queries, gap_row

    sc = api.load_scenario(Path(__file__).resolve().parents[1] / "scenarios/paper_simulation.yaml")
    obs = {o.id: o.shape() for o in sc.obstacles}
    x0, y0, x1, y1 = sc.area_m or (0.0, 0.0, 120.0, 120.0)
    qs = free_queries(PaperPlanner(obs, margin_m=sc.margin_m), (x0, y0), (x1, y1), n_pairs, seed)
    g = gap_row(sc.name, obs, sc.margin_m, qs)
    print(
        f"\n### The paper's map: {g.obstacles} obstacles, {g.queries} pairs, margin {g.margin_m} m\n"
    )
    print("| planner pair | detours | paper longer | length ratio median | max | ", end="")
    print("paper median ms | exact median ms | time ratio | dead ends |")
    print("|" + "---|" * 9)
    print(
        f"| paper / intersection | {g.detours} | {g.longer} | {g.median_ratio:.4f} | "
        f"{g.max_ratio:.4f} | {g.paper_ms:.2f} | {g.exact_ms:.2f} | {g.time_ratio:.2f} | "
        f"{g.fallbacks} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,50,200,1000")
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--prep-limit", type=float, default=120.0, help="s, peers")
    ap.add_argument("--oracle-limit", type=float, default=600.0, help="s, visibility graph")
    ap.add_argument("--query-limit", type=float, default=300.0, help="s, all queries")
    ap.add_argument("--planners", default=",".join(KINDS))
    args = ap.parse_args()
    kinds = args.planners.split(",")
    print("## Path planning: uavfleet vs extremitypathfinder and pyvisgraph")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"seed {args.seed}; times are wall-clock on a shared machine (load average "
        f"{load:.1f} on {os.cpu_count()} cores at the start): read the ratios of one run"
    )
    if "paper" in kinds:
        paper_map_table(args.pairs, args.seed)
    for n in (int(s) for s in args.sizes.split(",")):
        bm = bench_map(n, seed=args.seed, n_pairs=args.pairs)
        results = []
        for kind in kinds:
            lim = args.oracle_limit if kind in ("visibility_graph", "networkx") else args.prep_limit
            results.append(run_one(kind, bm, lim, args.query_limit))
        report(bm, results)
        sys.stdout.flush()


if __name__ == "__main__":
    main()
