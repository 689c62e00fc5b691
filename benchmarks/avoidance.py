"""The potential-field avoider against ORCA (pyrvo 0.4.3, RVO2) on the same scenarios.

Scenarios: two perpendicular streams of three agents crossing, rings of 4, 8 and 16 agents
swapping through the centre, and a pop-up box appearing on the line ahead of one agent. Metrics, identical for every
method: minimum UAV-UAV distance over all ticks (required: ``SEP``), time to goal (median,
max over agents that arrived), deadlocks (agents not at their goal by the time limit, four
times the straight-line time), obstacle intrusions (agent-ticks whose path entered the
pop-up as drawn) and compute per agent-step (µs, wall time of the avoidance decision).

ORCA is holonomic and has no acceleration or turn-rate limits: it is compared with the
multirotor model (same top speed). The fixed-wing rows (constant airspeed, 40 deg/s) are
potential field only: ORCA cannot fly a vehicle that never slows down. ORCA runs plain and
with the usual deterministic symmetry-breaking perturbation of the preferred velocity
(0.05 m/s in a fixed direction per agent, drawn from a seeded generator), since exactly symmetric rings deadlock it.

Run: ``make bench`` (installs pyrvo with --no-deps) or ``python benchmarks/avoidance.py``.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString

from uavfleet.avoidance.harness import (
    Agent,
    SpecFactory,
    TimedObstacle,
    box,
    crossing,
    fixed_wing,
    multirotor,
    ring,
    run,
)
from uavfleet.avoidance.potential_field import PotentialFieldAvoider

DT = 0.1
SEP = 2.0
MARGIN = 1.0
GOAL_R = 2.0


def scenarios(make: SpecFactory) -> list[tuple[str, list[Agent], list[TimedObstacle]]]:
    out: list[tuple[str, list[Agent], list[TimedObstacle]]] = [
        ("crossing-6", crossing(200.0, make), [])
    ]
    for n in (4, 8, 16):
        out.append((f"ring-{n}", ring(n, 100.0 if n < 16 else 150.0, make), []))
    spec = make("p0", (-100.0, 0.0), 0.0)
    t_pop = 45.0 / spec.speed_mps
    pop = [TimedObstacle("pop", box(0.0, 0.0, 20.0, 20.0), appears_s=t_pop)]
    out.append(("pop-up", [Agent(spec, ((-100.0, 0.0), (100.0, 0.0)))], pop))
    return out


def t_limit(agents: Sequence[Agent]) -> float:
    longest = max(math.dist(a.path[0], a.path[-1]) / a.spec.speed_mps for a in agents)
    return 4.0 * longest


def row(method: str, name: str, arrival: Sequence[float], sep: float, intr: int, us: float):
    done = [a for a in arrival if math.isfinite(a)]
    med = statistics.median(done) if done else math.nan
    mx = max(done) if done else math.nan
    return (method, name, sep, med, mx, len(arrival) - len(done), intr, us)


def run_pf(name: str, agents: list[Agent], obstacles: list[TimedObstacle], label: str):
    r = run(
        agents,
        PotentialFieldAvoider(),
        obstacles=obstacles,
        dt_s=DT,
        t_max_s=t_limit(agents),
        separation_m=SEP,
        margin_m=MARGIN,
        goal_radius_m=GOAL_R,
    )
    us = 1e6 * float(np.mean(r.step_compute_s)) if r.step_compute_s else math.nan
    return row(label, name, r.arrival_s, r.min_separation_m, r.intrusions, us)


def run_orca(
    name: str, agents: list[Agent], obstacles: list[TimedObstacle], perturb: float, label: str
):
    import pyrvo

    sim = pyrvo.RVOSimulator()
    sim.set_time_step(DT)
    # neighbour distance, max neighbours, time horizon (agents, obstacles), radius, max speed
    sim.set_agent_defaults(15.0, 16, 3.0, 2.0, SEP / 2.0 + 0.05, agents[0].spec.speed_mps)
    ids = [sim.add_agent(tuple(a.path[0])) for a in agents]
    goals = [np.asarray(a.path[-1], dtype=float) for a in agents]
    vmax = [a.spec.speed_mps for a in agents]
    added = [False] * len(obstacles)
    # fixed per-agent directions from a seeded generator: breaks rotational symmetry too
    angles = np.random.default_rng(0).uniform(0.0, 2.0 * math.pi, len(agents))
    kick = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    arrival = [math.inf] * len(agents)
    min_sep = math.inf
    intr = 0
    compute = 0.0
    steps = 0
    ticks = math.ceil(t_limit(agents) / DT)
    for tick in range(ticks):
        t = tick * DT
        changed = False
        for k, o in enumerate(obstacles):
            if not added[k] and o.appears_s <= t + 1e-9:
                # ORCA keeps its radius from the polygon; give it the margin as well
                grown = o.polygon.buffer(MARGIN, join_style="mitre")
                ring_ = list(shapely.geometry.polygon.orient(grown, 1.0).exterior.coords)[:-1]
                sim.add_obstacle([tuple(p) for p in ring_])
                added[k] = changed = True
        if changed:
            sim.process_obstacles()
        pos = np.array([sim.get_agent_position(i).to_tuple() for i in ids])
        for j, i in enumerate(ids):
            d = goals[j] - pos[j]
            dist = float(np.hypot(*d))
            if dist <= GOAL_R and not math.isfinite(arrival[j]):
                arrival[j] = t
            v = d / dist * min(vmax[j], dist / DT) if dist > 1e-9 else np.zeros(2)
            if perturb > 0.0 and dist > GOAL_R:
                v = v + perturb * kick[j]
            sim.set_agent_pref_velocity(i, (float(v[0]), float(v[1])))
        t0 = time.perf_counter()
        sim.do_step()
        compute += time.perf_counter() - t0
        steps += len(ids)
        new = np.array([sim.get_agent_position(i).to_tuple() for i in ids])
        live = [o.polygon for k, o in enumerate(obstacles) if added[k]]
        for j in range(len(ids)):
            seg = LineString([pos[j], new[j]])
            if any(seg.intersects(p) and not seg.touches(p) for p in live):
                intr += 1
        if len(ids) > 1:
            dd = np.hypot(*(new[:, None] - new[None]).transpose(2, 0, 1))
            dd[np.diag_indices(len(ids))] = math.inf
            min_sep = min(min_sep, float(dd.min()))
        if all(math.isfinite(a) for a in arrival):
            break
    return row(label, name, arrival, min_sep, intr, 1e6 * compute / max(steps, 1))


def main() -> int:
    try:
        import pyrvo  # noqa: F401

        have_orca = True
    except ImportError:
        print("pyrvo not installed (make bench installs it): ORCA rows skipped")
        have_orca = False
    rows = []
    for name, agents, obs in scenarios(multirotor):
        rows.append(run_pf(name, agents, obs, "potential field (multirotor)"))
        if have_orca:
            rows.append(run_orca(name, agents, obs, 0.0, "ORCA"))
            rows.append(run_orca(name, agents, obs, 0.05, "ORCA + 0.05 m/s perturbation"))
    for name, agents, obs in scenarios(fixed_wing):
        rows.append(run_pf(name, agents, obs, "potential field (fixed-wing)"))
    head = (
        f"{'method':<30} {'scenario':<11} {'min sep m':>9} {'t goal med s':>12} "
        f"{'t goal max s':>12} {'deadlocks':>9} {'intrusions':>10} {'µs/agent-step':>13}"
    )
    print(f"required separation {SEP} m, margin {MARGIN} m, dt {DT} s")
    print(head)
    print("-" * len(head))
    for m, n, sep, med, mx, dl, intr, us in sorted(rows, key=lambda r: (r[1], r[0])):
        print(
            f"{m:<30} {n:<11} {sep:>9.2f} {med:>12.1f} {mx:>12.1f} {dl:>9d} {intr:>10d} {us:>13.0f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
