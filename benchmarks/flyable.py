"""Flyable fixed-wing paths: uavfleet's FlyablePlanner against OMPL's DubinsStateSpace
(RRT*, a fixed wall-clock budget) in the same run, and a JSBSim aircraft flying a plan.

Maps: the seeded benchmark maps (buildings and no-fly zones, 2 m margin), query pairs
outside pockets, a random start heading per pair (seeded). Columns:

* found: queries with a verified path / queries;
* overhead vs the polyline optimum (``length / lower_bound - 1``, the exact shortest
  polyline at the margin: a lower bound for any admissible path), median / p95 / max;
* planning time (ms), median / p95;
* min clearance (m) over all found paths (the margin is 2 m: at least 2.000 means it holds);
* OMPL: RRT* over DubinsStateSpace(R), validity = outside the margin-inflated obstacles
  (states checked at 0.2 % of the space's extent), the goal pose with our path's arrival
  heading (so its optimum is no longer than ours; where ours failed, the heading of the
  polyline optimum's last leg), ``--ompl-budget`` seconds per query, on the first
  ``--ompl-queries`` pairs; its clearance is measured on the interpolated path (OMPL checks
  states at a resolution, so its paths may graze the margin between checks).

JSBSim: a c172x at 50 m/s (turn radius 441 m at 30° bank, planned with 530 m) flies a
kilometre-scale plan with the arc tracker at 10 Hz; real-time factor alone (autopilot only)
and with the guidance, cross-track error.

Missions (``--missions N`` seeds per case, 0 to skip): whole simulated fixed-wing missions
on dense generated maps (``scenario/generate.py``; the test sweep's case and a bigger one),
each seed flown with polylines (``planning.flyable: false``) and with flyable plans in the
same run. Columns: missions passing the issue's check (no intrusion into a known
obstacle, flown clearance >= margin - tracking allowance, every task done); intrusions
and margin breaches summed; the least flown clearance; makespan and distance flown to
tasks, flyable over polyline; the flyable plans' length over their polyline lower bound
(median / p95); planning ms per plan (median / p95; flyable plans include the start turn
and the verification); wall time per mission.

JSBSim missions (``--jsbsim-seeds N``, default 4): generated kilometre-scale missions of
4 aircraft (c172x, c172p and J3Cub in turn by seed), each flown with the kinematic model on
polylines and on flyable plans and with JSBSim on flyable plans, in the same run.
``--tracking``: each aircraft's cross-track error on plans at its own turn radius (the
planning reserve's measurement). ``--costs``: the assignment event with and without the
fixed-wings' flyable costs at 20 UAVs x 200 tasks. ``--plan-cost CASE``: the CPU of one
flyable plan, on the plans a simulated mission asks for (a case of
``benchmarks/simulation.py``), the planner as shipped against its reference (shapely
checks, every route and endpoint asked of the polyline planners, the plain rounding),
every result compared; the clearance is measured when first read, outside the timing, as
the simulator never reads it. At 50x200x80x10 (427 plans, load average about 6 on the
shared 2-core machine): shipped 0.91 ms median, 4.3 ms p95 (reference 2.7 / 8.4), no
result differing. Against the planner before its per-width screens, the fast rounding and
the lazy clearance, replayed alternately in one process (load 7.4): median 1.24 -> 0.82 ms,
mean 1.87 -> 1.35, p95 4.7 -> 3.6, the same results. What is left is about half the
polyline planners' exact queries (their searches and segment tests, some 2.3 a plan),
a sixth the rounding's Python, the rest the candidate loop. Since then (the candidates'
length estimates, shortest checked first, one screen call per width), alternated three
times at load about 4: median 0.88-1.27 -> 0.57-0.75 ms, mean 1.47-1.98 -> 1.00-1.47,
the same results; about half of a plan is now the polyline planner's own search. The
simulator builds the four wider planners at its set-up (``FlyablePlans.prepare``), not
in the first plan of a run as before (about 160-270 ms there).

    python benchmarks/flyable.py [--sizes 10,50] [--radii 5,15] [--queries 30]
        [--ompl-queries 10] [--ompl-budget 1.0] [--no-ompl] [--no-jsbsim] [--missions 12]
        [--jsbsim-seeds 4] [--jsbsim-uavs 4] [--jsbsim-tasks 6] [--tracking] [--costs]
        [--plan-cost 50x200x80x10]

Why one script: every table is about the same flyable plans (planner, missions, JSBSim,
costs) and its figures are only comparable within one run on this loaded machine.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import LineString, MultiPolygon
from shapely.geometry import Point as ShPoint
from shapely.prepared import prep

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _maps import BenchMap, bench_map
from uavfleet.planning import IntersectionPlanner
from uavfleet.planning._verify import ShapelyVerifier
from uavfleet.planning.flyable import FlyablePlanner, FlyableStatus
from uavfleet.world import Point


def _q(xs: list[float], p: float) -> float:
    return float(np.percentile(xs, p)) if xs else math.nan


def _ompl_solver(bm: BenchMap, radius: float, budget_s: float) -> Any:
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        return None
    ou.setLogLevel(ou.LOG_ERROR)
    inflated = prep(MultiPolygon(list(bm.polygons)).buffer(0))
    xy = np.concatenate([np.asarray(p.exterior.coords) for p in bm.polygons])
    lo, hi = float(xy.min()) - 50.0, float(xy.max()) + 50.0

    def solve(
        start: tuple[float, float], heading: float, goal: tuple[float, float], goal_heading: float
    ) -> tuple[float, list[tuple[float, float]]] | None:
        sp = ob.DubinsStateSpace(radius)
        b = ob.RealVectorBounds(2)
        b.setLow(lo)
        b.setHigh(hi)
        sp.setBounds(b)
        si = ob.SpaceInformation(sp)
        si.setStateValidityChecker(lambda s: not inflated.contains(ShPoint(s.getX(), s.getY())))
        si.setStateValidityCheckingResolution(0.002)
        si.setup()
        s0 = sp.allocState()
        s0.setX(start[0])
        s0.setY(start[1])
        s0.setYaw(heading)
        g0 = sp.allocState()
        g0.setX(goal[0])
        g0.setY(goal[1])
        g0.setYaw(goal_heading)
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(s0, g0, 1e-3)
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
        planner = og.RRTstar(si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        planner.solve(budget_s)
        if not pdef.hasExactSolution():
            return None
        path = pdef.getSolutionPath()
        length = float(path.length())
        path.interpolate(2000)
        pts = [
            (path.getState(i).getX(), path.getState(i).getY()) for i in range(path.getStateCount())
        ]
        return length, pts

    return solve


def bench_planner(
    n: int, radius: float, queries: int, ompl_queries: int, ompl_budget: float, use_ompl: bool
) -> dict[str, Any]:
    bm = bench_map(n, n_pairs=queries)
    rng = np.random.default_rng(7 + n)
    heads = rng.uniform(-math.pi, math.pi, size=queries)
    row: dict[str, Any] = {"n": n, "R": radius, "modes": {}}
    for mode, exhaustive in (("shortest", True), ("first width", False)):
        t0 = time.perf_counter()
        planner = FlyablePlanner(
            bm.obstacles, margin_m=bm.margin, turn_radius_m=radius, exhaustive=exhaustive
        )
        build = time.perf_counter() - t0
        # warm-up: the per-width polyline planners are built on first use
        planner.plan(bm.pairs[0][0], float(heads[0]), bm.pairs[0][1])
        found, over, times, clear = 0, [], [], []
        status: dict[str, int] = {}
        found_paths: list[tuple[float, float] | None] = []
        for (a, b), h in zip(bm.pairs, heads, strict=True):
            r = planner.plan(a, float(h), b)
            status[r.status.value] = status.get(r.status.value, 0) + 1
            times.append(1e3 * r.elapsed_s)
            if r.status is FlyableStatus.FOUND and r.path is not None:
                found += 1
                over.append(r.length / r.lower_bound - 1.0)
                clear.append(r.clearance_m)
                found_paths.append((r.length, r.path.end_heading))
            else:
                found_paths.append(None)
        row["modes"][mode] = {
            "build_s": build,
            "found": f"{found}/{queries}",
            "status": status,
            "over": over,
            "times": times,
            "clear": min(clear) if clear else math.nan,
        }
        if exhaustive:
            ours = found_paths
            shortest = planner
    planner = shortest
    raw = list(planner.verifier.polygons)
    solve = _ompl_solver(bm, radius, ompl_budget) if use_ompl else None
    if solve is not None:
        o_found, o_over, o_ratio, o_clear, o_times, o_only, tried = 0, [], [], [], [], 0, 0
        for k in range(min(ompl_queries, queries)):
            mine = ours[k]
            (a, b), h = bm.pairs[k], float(heads[k])
            lb = planner.plan(a, h, b).lower_bound
            if not math.isfinite(lb):
                continue
            if mine is None:  # ours failed: arrive along the last leg of the polyline optimum
                poly = IntersectionPlanner(bm.obstacles, margin_m=bm.margin).plan(a, b).path
                end_h = math.atan2(poly[-1][1] - poly[-2][1], poly[-1][0] - poly[-2][0])
            else:
                end_h = mine[1]
            tried += 1
            t = time.perf_counter()
            res = solve(a, h, b, end_h)
            o_times.append(1e3 * (time.perf_counter() - t))
            if res is None:
                continue
            o_found += 1
            o_over.append(res[0] / lb - 1.0)
            if mine is None:
                o_only += 1
            else:
                o_ratio.append(mine[0] / res[0] - 1.0)
            line = LineString(res[1])
            o_clear.append(min(line.distance(p) for p in raw))
        row["ompl"] = {
            "found": f"{o_found}/{tried}",
            "only": o_only,
            "over": o_over,
            "ours_vs": o_ratio,
            "clear": min(o_clear) if o_clear else math.nan,
            "times": o_times,
        }
    return row


def bench_jsbsim() -> dict[str, float] | None:
    try:
        import jsbsim  # noqa: F401

        from uavfleet.vehicles.arc_guidance import ArcTracker, fly_path, project
        from uavfleet.vehicles.jsbsim_model import JSBSimAircraft
        from uavfleet.world import Command
    except ImportError:
        return None
    blocks = [
        [(1500.0, -900.0), (2300.0, -900.0), (2300.0, 500.0), (1500.0, 500.0)],
        [(3300.0, -200.0), (4000.0, -200.0), (4000.0, 1600.0), (3300.0, 1600.0)],
    ]
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.6, 50.0, 1000.0)
    fdm = ac._fdm  # the bare flight model, no autopilot: the floor of what any loop costs
    t = time.perf_counter()
    for _ in range(60 * 120):
        fdm.run()
    rtf_fdm = 60.0 / (time.perf_counter() - t)
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.6, 50.0, 1000.0)
    t = time.perf_counter()
    for _ in range(60):
        ac.step(Command(0.0, 50.0), 1.0)
    rtf_alone = 60.0 / (time.perf_counter() - t)
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.6, 50.0, 1000.0)
    radius = 1.2 * ac.turn_radius_m
    res = FlyablePlanner(blocks, margin_m=100.0, turn_radius_m=radius).plan(
        ac.state.position, ac.state.heading_rad, (5500.0, 300.0)
    )
    assert res.path is not None
    spec = ac.spec
    tracker = ArcTracker.start(res.path, spec, radius, lookahead_radii=0.5, lead_s=0.5)
    t = time.perf_counter()
    states, _ = fly_path(tracker, spec, ac.state, lambda s, c, dt: ac.step(c, dt), 0.1)
    wall = time.perf_counter() - t
    s, worst = 0.0, 0.0
    for st in states:
        pr = project(res.path, st.position, s - 50.0, s + 4 * radius + 400.0)
        s = max(s, pr.s)
        worst = max(worst, abs(pr.cross_track_m))
    return {
        "R_aircraft": ac.turn_radius_m,
        "R_plan": radius,
        "path_km": res.length / 1e3,
        "flight_s": states[-1].t_s,
        "rtf_fdm": rtf_fdm,
        "rtf_alone": rtf_alone,
        "rtf_guided": states[-1].t_s / wall,
        "xtrack": worst,
    }


MISSION_CASES: dict[str, dict[str, Any]] = {
    # the test sweep's case (tests/test_sim_flyable.py): R 57 m, generator obstacle size 40 m
    "3 UAVs, 5 tasks, 10 obstacles": {"uavs": 3, "tasks": 5, "obstacles": 10},
    "6 UAVs, 12 tasks, 20 obstacles": {"uavs": 6, "tasks": 12, "obstacles": 20},
}
MISSION_KW: dict[str, Any] = {"speed_mps": 15.0, "max_turn_rate_dps": 15.0, "obstacle_size_m": 40.0}


def bench_missions(case: dict[str, Any], seeds: int) -> dict[str, Any]:
    from dataclasses import replace

    from uavfleet import api
    from uavfleet.scenario.generate import generate_scenario
    from uavfleet.sim.flyable import tracking_allowance_m
    from uavfleet.world import SimConfig

    out: dict[str, Any] = {}
    for flyable in (False, True):
        out[flyable] = {
            "ok": 0, "intr": 0, "breach": 0, "clear": [], "mk": [], "dist": [],
            "over": [], "ms": [], "wall": [], "fallbacks": 0, "plans": 0,
        }  # fmt: skip
    for seed in range(seeds):
        s = generate_scenario(
            **case, popups=0, seed=seed, **MISSION_KW, sim=SimConfig(t_max_s=600.0)
        )
        allowance = tracking_allowance_m(s.uavs[0], s.sim.dt_s)
        for flyable in (False, True):
            o = out[flyable]
            t0 = time.perf_counter()
            tr = api.simulate(replace(s, planning=replace(s.planning, flyable=flyable)))
            o["wall"].append(time.perf_counter() - t0)
            m = tr.summary
            o["ok"] += int(
                m["obstacle_intrusions"] == 0
                and m["min_obstacle_clearance_m"] >= s.margin_m - allowance
                and m["mission_completed"]
            )
            o["intr"] += m["obstacle_intrusions"]
            o["breach"] += m["margin_breaches"]
            o["clear"].append(m["min_obstacle_clearance_m"])
            o["mk"].append(m["makespan_s"])
            o["dist"].append(sum(m["distance_m"].values()))
            for e in tr.events_of("PathPlanned"):
                d = e.data
                o["plans"] += 1
                o["ms"].append(float(d["compute_ms"]))
                o["fallbacks"] += int(bool(d.get("flyable")))
                if d.get("lower_bound_m"):
                    o["over"].append(d["length_m"] / d["lower_bound_m"] - 1.0)
    return out


def print_missions(seeds: int) -> None:
    print(
        f"\nFixed-wing missions, polylines vs flyable plans, {seeds} seeds per case "
        "(v 15 m/s, R 57 m, margin 2 m, obstacle size 40 m, 3 m corridors)"
    )
    print(
        "| case | plans | missions passing | intrusions | margin breaches | least clearance (m) "
        "| makespan fly/poly median | distance fly/poly median | length over lower bound "
        "median / p95 | plan ms median / p95 | polyline fallbacks | wall s / mission |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, case in MISSION_CASES.items():
        r = bench_missions(case, seeds)
        p, f = r[False], r[True]
        mk = [b / a for a, b in zip(p["mk"], f["mk"], strict=True) if a > 0]
        di = [b / a for a, b in zip(p["dist"], f["dist"], strict=True) if a > 0]
        for label, o in (("polyline", p), ("flyable", f)):
            fly = o is f
            ratio = f"{_q(mk, 50):.2f} | {_q(di, 50):.2f}" if fly else "1 | 1"
            over = o["over"]
            length = f"{100 * _q(over, 50):.1f} % / {100 * _q(over, 95):.1f} %" if fly else "-"
            back = f"{o['fallbacks']}/{o['plans']}" if fly else "-"
            print(
                f"| {name} | {label} | {o['ok']}/{seeds} | {o['intr']} | {o['breach']} "
                f"| {min(o['clear']):.3f} | {ratio} | {length} "
                f"| {_q(o['ms'], 50):.1f} / {_q(o['ms'], 95):.1f} | {back} "
                f"| {_q(o['wall'], 50):.1f} |"
            )


JSBSIM_AIRCRAFT = (("c172x", 45.0), ("c172p", 47.5), ("J3Cub", 30.0))
"""The sweep's aircraft (each seed flies one, in turn) and airspeeds (m/s)."""


def bench_jsbsim_missions(
    seeds: int, uavs: int = 4, tasks: int = 6, obstacles: int = 12, modes: str = "all"
) -> list[dict[str, Any]] | None:
    """Generated aircraft missions (scenario.generate_aircraft: ``uavs`` aircraft of one
    type per seed, c172x / c172p / J3Cub in turn, ``tasks`` check points, ``obstacles``
    zones, maps scaled to the turn radius, margin R/3), each flown with the kinematic model
    on polylines and on flyable plans, and with JSBSim on flyable plans. Per run: tasks,
    intrusions, least clearance against its floor (the margin less the kinematic tracking
    allowance; JSBSim: the margin itself, its plans keep the aircraft's tracking bound
    beyond it), breaches, the flyable plans' length over their polyline lower bound, plan
    ms, and JSBSim's real-time factor in the mission (simulated aircraft-seconds per wall
    second, the whole mission loop included)."""
    try:
        import jsbsim  # noqa: F401
    except ImportError:
        return None
    import dataclasses

    from uavfleet import api
    from uavfleet.scenario.generate_aircraft import generate_aircraft_scenario
    from uavfleet.sim.flyable import tracking_allowance_m
    from uavfleet.world import Dynamics

    rows: list[dict[str, Any]] = []
    for seed in range(seeds):
        name, v = JSBSIM_AIRCRAFT[seed % len(JSBSIM_AIRCRAFT)]
        sc = generate_aircraft_scenario(
            seed, uavs=uavs, tasks=tasks, obstacles=obstacles, aircraft=name, speed_mps=v
        )
        kin = dataclasses.replace(
            sc,
            uavs=tuple(
                dataclasses.replace(u, dynamics=Dynamics.KINEMATIC, aircraft=None) for u in sc.uavs
            ),
        )
        poly = dataclasses.replace(kin, planning=dataclasses.replace(kin.planning, flyable=False))
        allowance = tracking_allowance_m(kin.uavs[0], sc.sim.dt_s)
        runs = (
            ("kinematic polyline", poly, allowance),
            ("kinematic flyable", kin, allowance),
            ("jsbsim flyable", sc, 0.0),
        )
        for mode, scen, allow in runs:
            if modes != "all" and modes not in mode:
                continue
            t = time.perf_counter()
            tr = api.simulate(scen)
            wall = time.perf_counter() - t
            s = tr.summary
            over, ms = [], []
            for e in tr.events_of("PathPlanned"):
                d = e.data
                ms.append(float(d["compute_ms"]))
                if d.get("lower_bound_m") and d.get("length_m"):
                    over.append(d["length_m"] / d["lower_bound_m"] - 1.0)
            rows.append(
                {
                    "seed": seed,
                    "aircraft": name,
                    "mode": mode,
                    "done": s["tasks_completed"] == len(sc.tasks) and s["mission_completed"],
                    "intrusions": s["obstacle_intrusions"],
                    "clear": s["min_obstacle_clearance_m"],
                    "floor": sc.margin_m - allow,
                    "margin": sc.margin_m,
                    "breaches": s["margin_breaches"],
                    "makespan": s["makespan_s"],
                    "over": over,
                    "ms": ms,
                    "rtf": tr.times[-1] * len(sc.uavs) / wall,
                    "wall": wall,
                }
            )
            print(
                f"  seed {seed} {name} {mode}: {wall:.1f} s wall, clearance - margin "
                f"{s['min_obstacle_clearance_m'] - sc.margin_m:+.1f} m, "
                f"{s['tasks_completed']}/{len(sc.tasks)} tasks",
                file=sys.stderr,
                flush=True,
            )
    return rows


def print_jsbsim_missions(rows: list[dict[str, Any]], label: str) -> None:
    print(f"\n{label}")
    print(
        "| aircraft | run | missions passing | tasks all done | intrusions | margin breaches "
        "| least clearance - margin (m) | floor - margin (m) | length over lower bound "
        "median / p95 | plan ms median / p95 | real-time factor median |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, _ in (*JSBSIM_AIRCRAFT, ("all", 0.0)):
        for mode in ("kinematic polyline", "kinematic flyable", "jsbsim flyable"):
            rs = [r for r in rows if r["mode"] == mode and name in ("all", r["aircraft"])]
            if not rs:
                continue
            ok = sum(r["done"] and r["intrusions"] == 0 and r["clear"] >= r["floor"] for r in rs)
            over = [x for r in rs for x in r["over"]]
            ms = [x for r in rs for x in r["ms"]]
            rtf = f"{np.median([r['rtf'] for r in rs]):.0f}x" if mode.startswith("jsbsim") else "-"
            ov = f"{100 * _q(over, 50):.1f} % / {100 * _q(over, 95):.1f} %" if over else "-"
            print(
                f"| {name} | {mode} | {ok}/{len(rs)} | {sum(r['done'] for r in rs)}/{len(rs)} "
                f"| {sum(r['intrusions'] for r in rs)} | {sum(r['breaches'] for r in rs)} "
                f"| {min(r['clear'] - r['margin'] for r in rs):+.1f} "
                f"| {max(r['floor'] - r['margin'] for r in rs):+.2f} | {ov} "
                f"| {_q(ms, 50):.1f} / {_q(ms, 95):.1f} | {rtf} |"
            )


def tracking_flight(aircraft: str, speed: float, seed: int, dt_s: float = 0.2) -> dict[str, float]:
    """One JSBSim flight of a planned path whose arcs are the aircraft's own turn radius R
    (the radius the simulator plans it with; four blocks of 2 R, margin R/3, a random start
    heading), followed as in the simulator (:class:`~uavfleet.sim.flyable.ArcFollower`: its
    lead, lookahead and bank authority) at ``dt_s``: the largest cross-track error on arcs
    (the first arc, the start turn from wings level, apart) and on lines, in turn radii."""
    import random

    from uavfleet.planning.dubins import Arc
    from uavfleet.sim.flyable import ArcFollower
    from uavfleet.vehicles.jsbsim_model import JSBSimAircraft

    rng = random.Random(seed)
    ac = JSBSimAircraft(
        "a", aircraft, (0.0, 0.0), rng.uniform(-3, 3), speed, 1000.0, bank_authority_deg=40.0
    )
    r = ac.turn_radius_m
    blocks = []
    for i in range(4):
        cx, cy = (i + 1) * 5 * r, rng.uniform(-2, 2) * r
        blocks.append([(cx - r, cy - r), (cx + r, cy - r), (cx + r, cy + r), (cx - r, cy + r)])
    spec, st = ac.spec, ac.state
    res = FlyablePlanner(blocks, margin_m=r / 3, turn_radius_m=r).plan(
        st.position, st.heading_rad, (25 * r, rng.uniform(-3, 3) * r)
    )
    out = {"start": 0.0, "arc": 0.0, "line": 0.0}
    if res.path is None:
        return out
    f = ArcFollower.start(res.path, spec)
    for _ in range(int(1.5 * res.path.length / (speed * dt_s)) + 100):
        pr = f.tracker.locate(st.position)
        i, _ = res.path.locate(pr.s)
        kind = ("start" if i == 0 else "arc") if isinstance(res.path.segments[i], Arc) else "line"
        out[kind] = max(out[kind], abs(pr.cross_track_m) / r)
        f, cmd, _ = f.command(spec, st, dt_s)
        if f.done:
            break
        st = ac.step(cmd, dt_s)
    return out


def print_tracking(seeds: int = 8) -> None:
    from uavfleet.vehicles.aircraft import AIRCRAFT

    print(
        f"\nJSBSim cross-track error on plans at the aircraft's turn radius ({seeds} flights "
        "each, 5 Hz guidance, bank authority 40 deg), largest, in turn radii"
    )
    print("| aircraft | speed (m/s) | start turn | other arcs | lines | tracking_r (reserve) |")
    print("|---|---|---|---|---|---|")
    for name, v in JSBSIM_AIRCRAFT:
        rs = [tracking_flight(name, v, k) for k in range(seeds)]
        print(
            f"| {name} | {v:g} | {max(r['start'] for r in rs):.3f} "
            f"| {max(r['arc'] for r in rs):.3f} | {max(r['line'] for r in rs):.3f} "
            f"| {AIRCRAFT[name].tracking_r:g} |"
        )


class _ShapelyChecks(FlyablePlanner):
    """The planner before its quick paths: shapely segment checks, every route asked of
    the polyline planners, the plain rounding, the candidates checked in order (the
    reference the tests compare it with)."""

    verifier_type = ShapelyVerifier
    quick_screen = False
    fast_rounding = False
    ordered_checks = False


def record_plans(name: str) -> list[tuple[dict[str, Any], Point, float, Point]]:
    """The flyable plans of the simulation case ``name`` (``benchmarks/simulation.py``,
    seed 1), in order: the planner's map (raw obstacles, margin, radius) at each call and
    its start, heading and goal."""
    import simulation
    from uavfleet import api

    calls: list[tuple[dict[str, Any], Point, float, Point]] = []
    plan = FlyablePlanner.plan

    def recording(self: FlyablePlanner, start: Point, heading: float, goal: Point) -> Any:
        key = {"raw": dict(self._raw), "margin": self.margin, "radius": self.radius}
        calls.append((key, tuple(start), float(heading), tuple(goal)))
        return plan(self, start, heading, goal)

    FlyablePlanner.plan = recording  # type: ignore[method-assign]
    try:
        api.simulate(simulation.case(name), seed=1)
    finally:
        FlyablePlanner.plan = plan  # type: ignore[method-assign]
    return calls


def bench_plan_cost(name: str, reps: int = 3) -> None:
    """Per-plan process CPU of the flyable plans of a simulated mission, replayed on
    planners warmed by one pass: the shapely reference against the planner as shipped,
    alternating plan by plan in the same run, every result compared."""
    calls = record_plans(name)
    kinds = {"reference (shapely, every route asked)": _ShapelyChecks, "shipped": FlyablePlanner}
    planners: dict[tuple[str, int], FlyablePlanner] = {}
    maps: dict[tuple[str, ...], int] = {}

    def planner(kind: str, key: dict[str, Any]) -> FlyablePlanner:
        ids = tuple(sorted(key["raw"]))
        m = maps.setdefault(ids, len(maps))
        p = planners.get((kind, m))
        if p is None:
            p = kinds[kind](key["raw"], margin_m=key["margin"], turn_radius_m=key["radius"])
            planners[(kind, m)] = p
        return p

    times: dict[str, list[float]] = {k: [] for k in kinds}
    differ = 0
    for rep in range(reps + 1):  # the first pass warms the planners
        for key, s, h, g in calls:
            out = []
            for kind in kinds:
                p = planner(kind, key)
                t0 = time.process_time()
                r = p.plan(s, h, g)
                if rep:
                    times[kind].append(time.process_time() - t0)
                out.append((r.status, r.path, r.length, r.lower_bound, r.clearance_m,
                            r.variant, r.reason, r.candidates))  # fmt: skip
            differ += rep == 1 and out[0] != out[1]
    load = os.getloadavg()[0]
    print(
        f"\nFlyable plans of the {name} simulation (seed 1): {len(calls)} plans replayed "
        f"{reps}x, per-plan process CPU, load average {load:.2f}; results that differ: {differ}"
    )
    print("| planner | median ms | mean ms | p95 ms | max ms |")
    print("|---|---|---|---|---|")
    for kind, ts in times.items():
        ms = [1e3 * t for t in ts]
        print(
            f"| {kind} | {_q(ms, 50):.2f} | {sum(ms) / len(ms):.2f} | {_q(ms, 95):.2f} "
            f"| {max(ms):.2f} |"
        )


def bench_costs(uavs: int = 20, tasks: int = 200, obstacles: int = 40, reps: int = 21) -> None:
    """The assignment event with the fixed-wings' flyable costs against plain polyline
    costs, in the same run: a generated map of ``uavs`` fixed-wings and ``tasks`` tasks,
    the cost matrix (polyline rows cached, as at every event after the first on an
    unchanged map) and a whole negotiation, median of ``reps`` (ms); and what planning
    every UAV x task leg with the flyable planner would cost (ms per leg, 20 legs)."""
    from uavfleet import api
    from uavfleet.assignment.base import Agent, AssignmentProblem
    from uavfleet.assignment.costs import PlannerCosts
    from uavfleet.assignment.negotiation import NegotiationAssigner
    from uavfleet.scenario.generate import generate_scenario
    from uavfleet.sim.flyable import FlyablePlans
    from uavfleet.sim.flyable_costs import FlyableCosts

    sc = generate_scenario(uavs, tasks, obstacles, 0, 3, margin=2.0)
    planner = api.make_planner(sc)
    plain = PlannerCosts(planner)
    fly = FlyableCosts(PlannerCosts(planner), FlyablePlans.of(sc))
    fly.observe_poses({u.position: (u, u.heading_rad) for u in sc.uavs})
    agents = tuple(Agent(u.id, u.position, speed_mps=u.speed_mps) for u in sc.uavs)
    problem = AssignmentProblem(agents, sc.tasks, sc.assignment)
    orig, dest = [a.position for a in agents], [t.position for t in sc.tasks]
    plain.costs(orig, dest), fly.costs(orig, dest)  # warm the polyline caches
    out: dict[str, list[float]] = {}
    for name, oracle in (("polyline", plain), ("flyable", fly)):
        for what, fn in (
            ("matrix", lambda o=oracle: o.costs(orig, dest)),
            ("event", lambda o=oracle: NegotiationAssigner().assign(problem, o)),
        ):
            ts = []
            for _ in range(reps):
                t = time.perf_counter()
                fn()
                ts.append((time.perf_counter() - t) * 1e3)
            out[f"{name} {what}"] = ts
    plans = FlyablePlans.of(sc)
    u = sc.uavs[0]
    t = time.perf_counter()
    for tk in sc.tasks[:20]:
        plans.plan(u, u.position, u.heading_rad, tk.position)
    per_leg = (time.perf_counter() - t) / 20 * 1e3
    print(
        f"\nAssignment costs at {uavs} fixed-wings x {tasks} tasks ({obstacles} obstacles), "
        f"ms, median of {reps} (polyline rows cached)"
    )
    print("| oracle | cost matrix | negotiation event |")
    print("|---|---|---|")
    for name in ("polyline", "flyable"):
        print(
            f"| {name} | {_q(out[name + ' matrix'], 50):.2f} | {_q(out[name + ' event'], 50):.1f} |"
        )
    print(
        f"| every leg planned flyable (estimate) | {per_leg * uavs * tasks:.0f} "
        f"({per_leg:.1f} ms a leg) | - |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="10,50")
    ap.add_argument("--radii", default="5,15")
    ap.add_argument("--queries", type=int, default=30)
    ap.add_argument("--ompl-queries", type=int, default=10)
    ap.add_argument("--ompl-budget", type=float, default=1.0)
    ap.add_argument("--no-ompl", action="store_true")
    ap.add_argument("--no-jsbsim", action="store_true")
    ap.add_argument("--missions", type=int, default=12, help="seeds per mission case (0: skip)")
    ap.add_argument("--no-planner", action="store_true", help="skip the planner tables")
    ap.add_argument(
        "--jsbsim-seeds", type=int, default=4, help="generated JSBSim missions (0: none)"
    )
    ap.add_argument("--jsbsim-uavs", type=int, default=4)
    ap.add_argument("--jsbsim-tasks", type=int, default=6)
    ap.add_argument("--jsbsim-obstacles", type=int, default=12)
    ap.add_argument(
        "--jsbsim-modes", default="all", help="all, or a part of a run's name (kinematic, jsbsim)"
    )
    ap.add_argument("--costs", action="store_true", help="only the assignment-cost table")
    ap.add_argument(
        "--plan-cost",
        metavar="CASE",
        default="",
        help="only the per-plan CPU table, on the plans of a simulation case (50x200x80x10)",
    )
    ap.add_argument(
        "--tracking", action="store_true", help="only the per-aircraft cross-track table"
    )
    args = ap.parse_args()
    if args.plan_cost:
        bench_plan_cost(args.plan_cost)
        return
    if args.costs:
        bench_costs()
        return
    if args.tracking:
        print_tracking()
        return
    if args.missions > 0:
        print_missions(args.missions)
    if not args.no_jsbsim and args.jsbsim_seeds > 0:
        ms = bench_jsbsim_missions(
            args.jsbsim_seeds, args.jsbsim_uavs, args.jsbsim_tasks, args.jsbsim_obstacles,
            args.jsbsim_modes,
        )  # fmt: skip
        if ms is not None:
            print_jsbsim_missions(
                ms,
                f"Generated aircraft missions ({args.jsbsim_seeds} seeds, {args.jsbsim_uavs} "
                f"aircraft, {args.jsbsim_tasks} tasks, {args.jsbsim_obstacles} zones, margin "
                "R/3; c172x 45 m/s R 358 m, c172p 47.5 m/s R 399 m, J3Cub 30 m/s R 159 m in turn)",
            )
    if args.no_planner:
        return
    rows = [
        bench_planner(
            int(n), float(r), args.queries, args.ompl_queries, args.ompl_budget, not args.no_ompl
        )
        for n in args.sizes.split(",")
        for r in args.radii.split(",")
    ]
    print("\nFlyable planner (margin 2 m): overhead vs the polyline optimum (a lower bound)")
    print(
        "| obstacles | R (m) | mode | found | overhead median / p95 / max "
        "| plan ms median / p95 | min clearance (m) | statuses |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        for mode, m in r["modes"].items():
            o = m["over"]
            st = ", ".join(f"{k} {v}" for k, v in sorted(m["status"].items()))
            print(
                f"| {r['n']} | {r['R']:g} | {mode} | {m['found']} | {100 * _q(o, 50):.1f} % / "
                f"{100 * _q(o, 95):.1f} % / {100 * max(o, default=math.nan):.1f} % | "
                f"{_q(m['times'], 50):.1f} / {_q(m['times'], 95):.1f} | {m['clear']:.3f} | {st} |"
            )
    if any("ompl" in r for r in rows):
        print(
            f"\nOMPL 2.0.1 RRT* on DubinsStateSpace, {args.ompl_budget:g} s a query, the same "
            "start pose and our arrival heading"
        )
        print(
            "| obstacles | R (m) | found | found where ours did not "
            "| overhead vs polyline median / max "
            "| ours vs OMPL median / max | min clearance (m) | ms median |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for r in rows:
            if "ompl" not in r:
                continue
            o = r["ompl"]
            print(
                f"| {r['n']} | {r['R']:g} | {o['found']} | {o['only']} "
                f"| {100 * _q(o['over'], 50):.1f} % / "
                f"{100 * max(o['over'], default=math.nan):.1f} % | "
                f"{100 * _q(o['ours_vs'], 50):+.1f} % / {100 * max(o['ours_vs'], default=math.nan):+.1f} % "
                f"| {o['clear']:.3f} | {_q(o['times'], 50):.0f} |"
            )
    elif not args.no_ompl:
        print("\n(OMPL not installed: pip install ompl==2.0.1 for the peer)")
    if not args.no_jsbsim:
        j = bench_jsbsim()
        if j is None:
            print("\n(jsbsim not installed: pip install -e '.[jsbsim]')")
        else:
            print("\nJSBSim c172x at 50 m/s, arc tracker at 10 Hz, autopilot 30 Hz, FDM 120 Hz")
            print(
                "| R aircraft / plan (m) | path (km) | flight (s) | real-time factor: bare FDM / "
                "with autopilot / with autopilot and tracker | max cross-track (m) |"
            )
            print("|---|---|---|---|---|")
            print(
                f"| {j['R_aircraft']:.0f} / {j['R_plan']:.0f} | {j['path_km']:.2f} | "
                f"{j['flight_s']:.0f} | {j['rtf_fdm']:.0f}x / {j['rtf_alone']:.0f}x / "
                f"{j['rtf_guided']:.0f}x | "
                f"{j['xtrack']:.1f} |"
            )


if __name__ == "__main__":
    main()
    if "ompl" in sys.modules:
        # OMPL 2.0.1's nanobind module reports reference leaks at interpreter teardown
        # (dozens of lines on stderr); the tables are printed, leave without the teardown
        sys.stdout.flush()
        os._exit(0)
