"""Mission simulation speed: simulated seconds per second, the paper's scenario and generated
missions of 3 to 200 UAVs.

Rows: the paper's simulation (``scenarios/paper_simulation.yaml``, 3 UAVs, 10 obstacles,
flown to completion) and seeded generated missions (buildings, no-fly zones, pop-ups,
moving threats) with the default stack (negotiation, intersection planner, potential
field), each simulated up to ``T_MAX`` seconds of mission (``T_MAX_LARGE`` at 100 UAVs and
more), or until it completes. Columns:
the speed-up over real time by wall clock and by process CPU time (the host is shared:
waiting for a core is not work, so the CPU figure is the steadier one), the mean wall
time per tick, the share of the wall time in each layer (avoidance decisions, path
planning, assignment events including their cost queries) and the assignment events'
compute per event (median and max, ms, from the trace's ``AssignmentHeld`` events) against
the tick (``sim.dt_s``).

Where the time goes (cProfile, ``--profile``; shared 2-core host, so shares rather than
times): before the batched tick, at 50 UAVs x 200 tasks x 80 obstacles about half of the
wall time went to assignment events (their cost queries: ``planner.lengths`` from every
UAV to every open task, since UAVs are somewhere new at every event), and of the tick,
the safety measurements (several shapely calls per UAV: 35 % of the tick), the vehicle
steps (numpy on 0-d arrays per UAV: 20 %), the avoider (each situation flattened in
Python, then one compiled call: 11 %), the obstacles near each UAV (one spatial query per
UAV: 13 %) and the task-completion tests (a shapely segment per UAV). The paper's 3-UAV
run spent 30 % of its time in the safety checks, 17 % in the vehicle steps and 16 % in
its ten assignment events. The tick now makes one call per layer for the whole fleet
(avoider batch, ``step_many``, ``SafetyMonitor.flown_many``, one spatial
query for the nearby obstacles), so what is left per UAV is Python bookkeeping (the
situation, the neighbour tuple, the follower, the nominal guidance command: the compiled
avoider itself is about 6 µs of a decision). Measured after (CPU, same run): a tick costs
1.2 ms at 3 UAVs (2.3 before), 2.8 ms at 10 (8.6 before), 11 ms at 50; at 50 UAVs about
85 % of the run is now in the assignment events: ``planner.lengths`` about 70 % of an
event, the Eq. 1 character costs and the negotiation's Python most of the rest.

Profiled again (cProfile on a host at load 20 on 2 cores: shares only). The paper's run:
the tick is about 80 % of the run, its events (assignments, plans) the rest; of the tick,
the fixed-wings' arc tracker (``sim/flyable.py``, ``vehicles/arc_guidance.py``,
``planning/dubins.py``: Python per UAV) 32 %, the vehicle step (``step_many``, some 30
numpy calls on three elements) 23 %, the safety monitor 12 %, the obstacles near each UAV
(one spatial query) 9 %, the task and progress checks 14 %. At 50 UAVs x 200 tasks x 80
obstacles the assignment events are about 77 % of the run (``planner.lengths`` 45 %, the
flyable plans at task changes 17 %); of the tick, the arc tracker 33 %, the closeness test
12 %, the task and progress checks 16 %. At 200 UAVs the events are about 90 % of the run
and the arc tracker 60 % of the tick. Cut since (each with the same runs, bit for bit):
the others' tuple built for every UAV every tick (O(n^2)) and a lossy link read twice, now
on demand once; the safety monitor measures only the UAVs its clearance bounds (the last
measured clearance less the distance flown) do not decide; sensing is one GEOS call per
pop-up; the closeness test screens the fleet once per tick; the flyable path's pose lookup
bisects a list instead of calling numpy; the vehicle step skips the form of the
displacement no vehicle needs. What is left is the assignment events (not the tick) from
10 UAVs up, and the arc tracker's Python per UAV in the tick.

An assignment event at 20 UAVs x 200 tasks x 40 obstacles (cProfile of the assigner's
calls over a 60 s run): ``lengths`` 76 % of it; inside, the lazy minimum over the
destination trees in numpy rounds (``argpartition`` per round and open row) 36 %, the
endpoint checks (one shapely query per origin and per destination, every event) 26 %;
outside, ``J_character`` filled pair by pair 8 % and the negotiation agents' bid order
(a Python loop over numpy scalars) 9 %. The trees themselves (scipy Dijkstra) only
mattered in the first event (graph completion and 200 trees) and after each pop-up (all
200 trees again). Now: the tree minimum and the tangent scans are compiled (one call per
event), the endpoint checks are one query, the trees are a compiled Dijkstra repaired
after a pop-up (only the vertices whose tree path it cut, plus the new corners) and
built with the graph when the mission is set up. Same run, process CPU per event,
median / max, before -> after: 20x200x40 35 / 246 -> 12 / 120 ms, 50x200x80 98 / 848
-> 28 / 67 ms (without the set-up step the first event of 20x200x40 still cost 215 ms:
the graph and 200 trees). The largest event left at 20x200x40 (~90 ms CPU) is the
planner catching up with a pop-up (corner table, segment grid and repairs, done in the
next query). The wall-clock figures on this shared host were 3-10x the CPU ones
(waiting for a core).

Profiled at 200 UAVs x 400 tasks x 80 obstacles (cProfile, process CPU): the negotiation's
driver was about three quarters of an event (every agent applying every bid: 200 x 200
dictionary updates per exchange); ``lengths`` most of the rest (the compiled tree minimum
and segment tests, then Python per origin). Now the driver keeps one shared claim map
(compiled), the cost rows are built as whole arrays and a pop-up's tree repair runs at
the pop-up (``costs.refresh``). Same run, CPU per event median / max, before -> after:
20x200x40 8.5 / 32 -> 6.3 / 39 ms, 50x200x80 25 / 483 -> 14 / 71, 200x400x80 172 / 524 ->
92 / 204 (load about 30 on 2 cores). What is left at 200 UAVs is ``lengths`` (the tree
minimum over about 200 x 300 blocked pairs) and, now and then, a gen-2 garbage
collection of the whole process (100-230 ms) that falls inside an event.

The fleet tick, profiled again at 50 UAVs x 200 tasks x 80 obstacles (process CPU of
each section, wrappers rather than cProfile, which inflates Python calls about threefold;
host at load ~30 on 2 cores). The simulator's ``Flight.tick`` cost 11.7 ms per tick with
the per-UAV arc tracker: the tracker 2.5 ms (21 %; ``ArcFollower.command``: projection,
pose lookups, feed-forward in Python per UAV, some 50 us each), the safety monitor
1.5 ms, the vehicle step 0.8 ms, the task checks 0.7 ms, the obstacles near each UAV
0.7 ms, the closeness tests 0.6 ms, the progress checks 0.4 ms, sensing, separation
and the avoider about 0.35 ms each, the rest the tick's own bookkeeping. Outside
``Flight.tick`` but inside this table's tick column: the flyable replans after each
assignment event (423 plans in 60 s, 5.3 ms per tick on average). Now the tracker of
every UAV on a flyable plan or holding circle is one compiled call per tick
(``vehicles/_arc_kernel.track_many``, the Python's operations in its order, the same
floats: tested): 1.1 ms per tick in the run, with ``Flight.tick`` at 10.3 ms (on 50
unchanging plans in isolation 0.3 ms against 1.8 ms for the per-UAV Python; the kernel
itself 25 us, the rest packing its arrays and building the new followers), and the
progress checks read the plan point the batch already found (0.2 ms). What is left is
others' layers (safety 1.7 ms, task checks 0.8, obstacles near 0.7, closeness 0.6,
sensing 0.45), the replans after the events (6 ms per tick), the vehicle step
(``step_many``: numpy over the fleet, then one state object per UAV; 0.8 ms) and the
tick's own bookkeeping (about 2.5 ms).

Where the tick's time goes now (``--where CASE``: each piece's process CPU per tick,
inclusive, from wrappers around its calls, median of several runs; a shared host at load
about 30 on 2 cores, so the shares are the figures to read; both trees in the same run).
Before -> after the cuts of the fixed per-tick cost (nearby obstacles reused while no
obstacle can cross the UAV's reach and measured by one compiled call; the safety
monitor's compiled screen ahead of GEOS; task completion, sensing and separation skipping
what a distance bound already decides; the fleet's neighbour tuples on first use), same
results bit for bit:

| piece (paper, 3x10x10; 665 ticks)          | µs/tick before | after | share after |
|---|---|---|---|
| arc tracker (``_fly_arcs``, incl. replans)   | 171 | 147 | 19 % |
| holding circle (``_fly_hold``)               | 16  | 14  | 2 % |
| vehicle steps (``_apply``)                   | 204 | 173 | 23 % |
| avoider batch                                | 13  | 12  | 2 % |
| nearby obstacles (``Nearby.near``)          | 81  | 35  | 5 % |
| safety (``flown_many``)                      | 93  | 50  | 7 % |
| separation                                   | 14  | 12  | 2 % |
| task completion (``check_tasks``)            | 74  | 23  | 3 % |
| progress watch (``check_progress``)          | 36  | 29  | 4 % |
| sensing, recording                           | 17  | 16  | 2 % |
| the tick in all                              | 794 | 552 | 72 % |
| assignment events (negotiation and plans)    | 181 | 182 | 24 % |
| the run, per tick                            | 998 | 763 | 100 % |

At 10 UAVs x 40 tasks x 30 obstacles x 5 pop-ups (541 ticks), before -> after, µs per
tick: tick 2161 -> 1769, separation 155 -> 30, sensing 125 -> 54, safety 285 -> 198,
nearby obstacles 145 -> 114, task completion 159 -> 100; the assignment events are 29 ->
32 % of the run, the arc tracker and holding circles 23 -> 25 %, the vehicle steps 10 ->
11 %. What is left of the paper's tick is the arc tracker and the vehicle steps (over
40 % of the run together), and the events (a quarter): the fixed cost around them is now
about a fifth of the run.

At 50 UAVs x 200 tasks x 80 obstacles x 10 pop-ups (``--where``, 600 ticks, median of 5,
both trees one after the other at load about 4.8 on 2 cores), µs of CPU per tick before ->
after the whole-fleet screens (the safety monitor's pop-up tests decided by a distance
bound from one GEOS call per pop-up, the pop-ups near each UAV likewise, the closeness
test one numpy nearest-other per tick, holding circles cleared by one distance when no
obstacle is near the ring, the vehicle step's tail in arrays, the tick's states as lists;
same runs bit for bit): the tick 6495 -> 4927 (130 -> 99 µs per UAV), safety 886 -> 356,
separation 264 -> 123, nearby obstacles 372 -> 240, task completion (with its holding
circles) 377 -> 226, holding circles 715 -> 590, vehicle steps 527 -> 442; untouched
pieces moved by up to 10 % between the runs (the avoider batch 766 -> 691, the fleet's
tracker batch 728 -> 651, sensing 297 -> 300). What is left per UAV is spread thin: the
fleet tracker's packing and new followers (about 13 µs per follower), the avoider's
situations and the potential field's Python around its compiled call (about 14 µs per
UAV), the holding circles' verifier where an obstacle is near the ring, the vehicle
state objects, and the tick's loop itself. At 200 UAVs x 400 tasks (200 ticks, median of
3, load about 5): the tick 35434 -> 28290 µs (177 -> 141 µs per UAV), task completion
2224 -> 1077, vehicle steps 2105 -> 1438, separation 1352 -> 943, the arc tracker with
its replans 5826 -> 4427; the avoider batch (8 ms, not changed here) is now its largest
piece.

The assignment events at 50 UAVs x 200 tasks x 80 obstacles x 10 pop-ups and at 200 x
400 x 80 x 10 (``--where``, median of 5, the code before and after one after the other,
twice, load 4-10 on 2 cores), µs of CPU per tick before -> after: the open tasks'
reachability 632-692 -> 115-117 and 7064-7187 -> 707-709 (it remembers why each task was
reachable, a UAV and the planning point it was reached from, while the map is unchanged,
the UAV takes part and may still do the task, and each move of that point is a segment
clear of every inflated obstacle: ``sim/reach.py``; the oracle is asked only for the
tasks without such a witness, at 3 of 153 events in the 50-UAV run), the events with
their plans 4592-4926 -> 3878-3935 and 37700-38887 -> 27621-29321, the run 9189-9624 ->
8435-8509 and 55074-56580 -> 44427-47517; same traces bit for bit (fingerprints of both
rows and of seeded missions with lost UAVs and added tasks). The assigner with its cost
queries moved by 1-8 % (1557-1672 -> 1530-1539, 18294-18804 -> 17517-17935), about the
drift of the untouched pieces between the runs: its Python per ask is smaller (the cost
cache's rows saved once per event, for the origins asked again, instead of at every
ask; the poses and the ids' sort keys looked up once), but what it spends is elsewhere:
the intersection planner's pair asks (the compiled tree minimum, the origins' visible
corners gathered in Python and the trees stacked at every ask: about half of it at 50
UAVs), the exchanges' kernel rescanning every agent's row at each of the event's asks
(about 5 per event at 200 UAVs) and the mask and Eq. 1 arithmetic over the whole UAV x
task matrix in each layer at every ask.

The vehicle steps are now one compiled call over the fleet (``vehicles/fleet_step.py``:
numpy's operations of ``kinematics.step_many_reference`` written out element by element,
its fused complex multiply included, so the same floats bit for bit; the states a fleet
was handed back are read from the last call's array). ``--where``, µs of CPU per tick,
the code before against after, back to back (load 4.5-7 on 2 cores): paper 312 -> 61
(the run 1060 -> 727; ``--only paper`` 209x -> 311x by CPU), 50x200x80x10 437 -> 170 and
650 -> 177 in two pairs, 200x400x80x10 1618 -> 653 (the untouched pieces moved by 10-18 %
between the runs of a pair). What is left of them is Python per UAV: one new state
object (the frozen dataclass, its dict, its position tuple) and the command read, about
3 µs per UAV inside a run against 1 µs in a loop on its own (the compiled step itself is
about 0.15 µs per UAV).

The fleet tick's per-UAV Python, cut again (same runs bit for bit; ``--where``, both trees
back to back on a 2-core host at load 2-5, whose speed drifted by up to 30 % between runs
even on untouched pieces): the common order of a UAV on its plan or holding circle is
decided in one loop from the fleet's tracker batch (so ``_fly_arcs`` and ``_fly_hold`` now
time only the replans, new circles and laps), ``Command``, ``Neighbour`` and ``Situation``
are built without the frozen dataclasses' per-field ``__init__`` (5 µs a ``Situation``),
pop-up shapes once per time (once for a static one; the avoider's identity caches then hit
too), the safety measurement walks a UAV's pop-ups only when its segment may reach one,
separation and closeness are compiled screens on squared distances, and task completion's
bound is numpy. µs of CPU per tick, before -> after (both before the compiled vehicle
steps): at 50 UAVs x 200 tasks the tick 3571 ->
2831 (without the vehicle steps and the avoider batch 2780 -> 2089, -25 %; a second pair
of runs, where the untouched pieces ran 18 % slower in the second, 3899 -> 3833), the
fleet batch 506 -> 432, separation 111 -> 41; at 200 UAVs x 400 tasks the tick 17118 -> 12916 (without the vehicle steps and avoider 13003 ->
9681, -26 %), separation 864 -> 162, the avoider batch 2937 -> 2097. Left per UAV: the
fleet tracker's packing and new followers (about 14 µs per UAV at 200, half of it
re-stacking the path tables when any plan changed), the situations' neighbour tuples,
task completion with its holding circles, the sensing's replans after a detection (most
of ``sensing`` at 50 UAVs: two detections, each replanning the fleet).

The next round (same traces bit for bit; the code before and after alternated, least
process CPU of ``sim.run()`` over 3-5 alternations of 2-4 runs, a quiet 2-core host whose
speed drifted by up to 1.5x between runs): paper 0.232 -> 0.190 s, 10x40x30x5 0.606 ->
0.512, 50x200x80x10 4.28 -> 3.15, 200x400x80x10 8.16 -> 6.40. The flyable planners'
wider polyline planners are built at set-up (``FlyablePlans.prepare``: 150-270 ms that
the first plan of a run spent inside its assignment event), the flyable planner builds
and checks fewer candidates (shortest first), an event keeps what the previous one found
of the open tasks, the fixed-wings' turn costs are compiled, and the tick decides a UAV
on its plan from its row of the tracker batch and measures safety only where it can
report (about 5 % of the tick). ``--where 50x200x80x10`` after, at a slow hour (the
untouched avoider batch 556 µs against 429 in the morning): the tick 3637 µs per tick
(53 %), the assigner 1447 (21 %), the flyable plans 1225 (18 %), reachability 129.
With the machine idle, ``--only 50x200x80x10`` alternated five times: old 16.2-20.5x,
new 20.6-25.3x (``x CPU``).

Run: ``make bench`` or ``python benchmarks/simulation.py`` (``--quick``: the three smaller
rows; ``--only CASE[,CASE]``: those rows, ``paper`` or ``UxTxO``; ``--compare``: each row
with the per-UAV arc tracker, then with the batched one; ``--profile CASE``: a cProfile of
one row; ``--where CASE``: the table above for one row).
"""

from __future__ import annotations

import cProfile
import dataclasses
import pstats
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from uavfleet import api
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import components, flight
from uavfleet.sim import events as ev
from uavfleet.world import Scenario

ROOT = Path(__file__).resolve().parents[1]
CASES = [(3, 10, 10, 2), (10, 40, 30, 5), (50, 200, 80, 10), (200, 400, 80, 10)]
T_MAX = 60.0
T_MAX_LARGE = 20.0
"""Mission time (s) simulated at 100 UAVs and more (the benchmark stays a few minutes)."""


class Timed:
    """Wraps a component and adds up the wall time of some of its methods."""

    def __init__(self, inner: object, *methods: str) -> None:
        self.inner, self.methods, self.total = inner, methods, 0.0
        self.cpu: list[float] = []
        """Process CPU time (s) of each call."""

    def __getattr__(self, name: str) -> object:
        attr = getattr(self.inner, name)
        if name not in self.methods:
            return attr

        def timed(*a: object, **k: object) -> object:
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                return attr(*a, **k)
            finally:
                self.total += time.perf_counter() - t0
                self.cpu.append(time.process_time() - c0)

        return timed


def case(name: str) -> Scenario:
    """``paper`` or ``UxTxO[xP]`` (UAVs, tasks, obstacles, pop-ups) as a scenario."""
    if name == "paper":
        return api.load_scenario(ROOT / "scenarios" / "paper_simulation.yaml")
    n = [int(x) for x in name.split("x")]
    u, t, o = n[:3]
    p = n[3] if len(n) > 3 else 10
    s = generate_scenario(u, t, o, p, seed=1)
    t_max = T_MAX if u < 100 else T_MAX_LARGE
    return dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=t_max))


def measure(s: Scenario) -> dict[str, float]:
    """One run of ``s``: speed-ups, tick time, layer shares, event compute."""
    parts = components.build(s, seed=1)
    avoid = Timed(parts.avoider, "command", "command_many")
    plan = Timed(parts.planner, "plan")
    assign = Timed(parts.assigner, "assign")
    sim = api.simulator(
        s,
        seed=1,
        components=parts.replace(planner=plan, assigner=assign, avoider=avoid),  # type: ignore[arg-type]
    )
    c0, t0 = time.process_time(), time.perf_counter()
    tr = sim.run()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    sim_s = float(tr.times[-1])
    ticks = max(1, len(tr.times) - 1)
    neg = [float(e.data["compute_ms"]) for e in tr.events if e.type == ev.ASSIGNMENT_HELD]
    return {
        "uavs": len(s.uavs),
        "tasks": len(s.tasks),
        "obstacles": len(s.obstacles),
        "sim_s": sim_s,
        "wall_s": wall,
        "speed_wall": sim_s / wall,
        "speed_cpu": sim_s / cpu,
        "tick_ms": 1e3 * (wall - plan.total - assign.total) / ticks,
        "avoid_pct": 100 * avoid.total / wall,
        "plan_pct": 100 * plan.total / wall,
        "assign_pct": 100 * assign.total / wall,
        "event_med_ms": statistics.median(neg) if neg else float("nan"),
        "event_max_ms": max(neg) if neg else float("nan"),
        "event_cpu_med_ms": 1e3 * statistics.median(assign.cpu) if assign.cpu else float("nan"),
        "event_cpu_max_ms": 1e3 * max(assign.cpu) if assign.cpu else float("nan"),
        "tick_cpu_ms": 1e3 * (cpu - sum(assign.cpu) - sum(plan.cpu)) / ticks,
        "tick_cpu_us_per_uav": 1e6 * (cpu - sum(assign.cpu) - sum(plan.cpu)) / ticks / len(s.uavs),
        "events": len(neg),
        "dt_ms": 1e3 * s.sim.dt_s,
        "done": tr.summary["tasks_completed"],
        "total": tr.summary["tasks_total"],
    }


WHERE = [
    ("Flight", "tick", "tick"),
    ("Flight", "_fly_arcs", "  arc tracker (incl. replans)"),
    ("Flight", "_fly_hold", "  holding circle"),
    ("Flight", "_fly_vertices", "  polyline / loiter"),
    ("flight", "commands", "  avoider batch"),
    ("Flight", "_track_all", "  arc tracker, the fleet's batch"),
    ("flight", "apply_orders", "  vehicle steps"),
    ("Nearby", "near", "  nearby obstacles"),
    ("Flight", "_sense", "  sensing"),
    ("SafetyMonitor", "flown_many", "  safety"),
    ("Flight", "_check_separation", "  separation"),
    ("Tasking", "check_tasks", "  task completion"),
    ("Tasking", "check_progress", "  progress watch"),
    ("Simulator", "_record", "recording"),
    ("Tasking", "negotiate", "assignment events (incl. plans)"),
    ("NegotiationAssigner", "assign", "  the assigner (cost queries included)"),
    ("FlyableCosts", "observe_poses", "  fixed-wings' poses for the costs"),
    ("Tasking", "_report_infeasible", "  reachability of the open tasks"),
    ("Tasking", "plan_flyable", "  flyable plans (at events and retries)"),
]
"""The pieces ``--where`` times: (class or module, attribute, label)."""


def where(name: str, reps: int = 5) -> None:
    """Each piece's process CPU per tick (inclusive) over ``reps`` runs of one row, from
    wrappers around its calls, and its share of the run (``run`` itself timed alike)."""
    from uavfleet.assignment import negotiation
    from uavfleet.sim import engine, flight, flyable_costs, nearby, safety, tasking

    owners = {
        "Flight": flight.Flight,
        "Nearby": nearby.Nearby,
        "flight": flight,
        "SafetyMonitor": safety.SafetyMonitor,
        "Tasking": tasking.Tasking,
        "Simulator": engine.Simulator,
        "NegotiationAssigner": negotiation.NegotiationAssigner,
        "FlyableCosts": flyable_costs.FlyableCosts,
    }
    spent: dict[str, int] = {}
    real: list[tuple[object, str, object]] = []

    def wrap(owner: object, attr: str, label: str) -> None:
        f = getattr(owner, attr, None)
        if f is None:  # a piece this tree does not have
            return
        real.append((owner, attr, owner.__dict__[attr] if isinstance(owner, type) else f))

        def timed(*a: object, **k: object) -> object:
            c0 = time.thread_time_ns()
            try:
                return f(*a, **k)
            finally:
                spent[label] = spent.get(label, 0) + time.thread_time_ns() - c0

        static = isinstance(owner, type) and isinstance(owner.__dict__[attr], staticmethod)
        setattr(owner, attr, staticmethod(timed) if static else timed)

    for owner, attr, label in [*WHERE, ("Simulator", "run", "run")]:
        wrap(owners[owner], attr, label)
    try:
        s = case(name)
        runs: list[dict[str, int]] = []
        for _ in range(reps):
            spent.clear()
            tr = api.simulate(s, seed=1)
            runs.append(dict(spent))
    finally:
        for owner_, attr, f in reversed(real):
            setattr(owner_, attr, f)
    ticks = max(1, len(tr.times) - 1)
    run = statistics.median(r.get("run", 0) for r in runs)
    print(f"{name}: {ticks} ticks, process CPU per tick (µs, median of {reps}), share of run")
    for _, _, label in [*WHERE, ("", "", "run")]:
        m = statistics.median(r.get(label, 0) for r in runs)
        print(f"{label:<36} {m / 1e3 / ticks:9.1f} {100 * m / run:6.1f} %")


def main(argv: Sequence[str] = ()) -> int:
    args = list(argv)
    if "--where" in args:
        api.simulate(case("3x10x10x2"), seed=1)  # load the compiled kernels first
        where(args[args.index("--where") + 1])
        return 0
    if "--profile" in args:
        name = args[args.index("--profile") + 1]
        pr = cProfile.Profile()
        pr.enable()
        measure(case(name))
        pr.disable()
        st = pstats.Stats(pr).sort_stats("cumulative")
        st.print_stats(40)
        st.print_callees(r"flight.py.*\(tick\)")  # the tick alone, without the events
        return 0
    names = ["paper"] + ["x".join(map(str, c)) for c in CASES]
    if "--quick" in args:
        names = names[:3]
    if "--only" in args:
        names = args[args.index("--only") + 1].split(",")
    # --compare: each row with the per-UAV arc tracker (the reference), then the batched one
    trackers = [False, True] if "--compare" in args else [True]
    api.simulate(case("3x10x10x2"), seed=1)  # load the compiled kernels first
    print("x real: simulated s per s of wall clock / of process CPU time; tick: all but the")
    print("assigner's and planner's calls, per tick (wall, CPU, CPU per UAV); event: assignment")
    print("compute per event, wall (from the trace) and CPU, median/max ms, against dt (ms)")
    print(
        f"{'case':<23} {'sim s':>6} {'wall s':>7} {'x wall':>7} {'x CPU':>7} "
        f"{'tick ms':>8} {'tick CPU':>8} {'µs/UAV':>7} {'avoid %':>8} {'plan %':>7} {'assign %':>9} "
        f"{'event wall':>13} {'event CPU':>13} {'dt':>4} {'done':>8}"
    )
    for name, batch in ((n, b) for n in names for b in trackers):
        flight.Flight.batch_tracker = batch
        m = measure(case(name))
        label = "paper (3x10x10)" if name == "paper" else name
        if len(trackers) > 1:
            label += " batch" if batch else " per-UAV"
        print(
            f"{label:<23} {m['sim_s']:>6.1f} {m['wall_s']:>7.2f} {m['speed_wall']:>7.1f} "
            f"{m['speed_cpu']:>7.1f} {m['tick_ms']:>8.2f} {m['tick_cpu_ms']:>8.2f} "
            f"{m['tick_cpu_us_per_uav']:>7.0f} "
            f"{m['avoid_pct']:>8.1f} {m['plan_pct']:>7.1f} {m['assign_pct']:>9.1f} "
            f"{m['event_med_ms']:>6.1f}/{m['event_max_ms']:<6.1f} "
            f"{m['event_cpu_med_ms']:>6.1f}/{m['event_cpu_max_ms']:<6.1f} {m['dt_ms']:>4.0f} "
            f"{int(m['done']):>3}/{int(m['total']):<4}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
