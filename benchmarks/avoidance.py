"""The potential-field avoider (compiled, and its numpy reference) against ORCA (pyrvo 0.4.3,
RVO2) on the same scenarios.

Scenarios: rings of 8, 16 and 24 agents swapping through the centre, random crossings (16
agents from random points of a circle to random points across it, seeded), two
perpendicular streams of three agents crossing, and a pop-up box appearing on the line
ahead of one agent. Metrics, identical for every method: minimum UAV-UAV distance over all
ticks (required: ``SEP``), time to goal (median, max over agents that arrived), deadlocks
(agents not at their goal by the time limit, four times the straight-line time), obstacle
intrusions (agent-ticks whose path entered the pop-up as drawn) and compute per agent-step
(µs of process CPU time: median, 90th percentile and max over agent-steps; ORCA steps all
agents at once, each of its steps counts as that many agent-steps of a equal share). CPU
time rather than wall time because the host is shared: waiting for a core is not compute.

The compiled avoider flies every run twice: one call per agent, and one batched call per
tick for all agents (``command_many``, the simulator's way; it flies the same tracks).
The batched run's ticks are then replayed both ways (``replayed``: each call the least of
three repeats, the garbage collector paused), which measures the avoider's own compute
apart from the collector's pauses and the host's noise. The
reference is timed on every ``REF_EVERY``-th of
the same situations (it is ~50x slower) and its command is compared with the compiled one
(``mismatch``: decisions that differ; they are tested equal, so its flying outcome is the
compiled one's). ORCA is holonomic and has no acceleration or turn-rate limits: it is
compared with the multirotor model (same top speed). The fixed-wing rows (constant
airspeed, 40 deg/s) are potential field only: ORCA cannot fly a vehicle that never slows
down. ORCA runs plain and with the usual deterministic symmetry-breaking perturbation of the
preferred velocity (0.05 m/s in a fixed direction per agent, drawn from a seeded
generator), since exactly symmetric rings deadlock it.

Integrated figure: a generated mission of 50 UAVs, 200 tasks, 80 obstacles and 10 pop-ups
flown by the simulator for ``INTEGRATED_S`` simulated seconds; the avoider's batched calls are
timed (process CPU) and set against the CPU of the whole run less planning and assignment
(the tick): per agent-step median and max, and the avoidance share of a tick.

Where an agent-step's time goes (ring of 24 multirotors, every situation of a run replayed,
process CPU, means, on the shared 2-core host at load average 20-30, which inflates
them; not measured on a quiet machine). Before the kernel's short cuts: one call 36 µs, of which the
kernel 15 µs and Python 20 µs (the neighbour tuples flattened to one float vector, the
preview back to tuples, the :class:`Command`, the numba dispatch); the batched call 29 µs,
kernel 15 µs and Python 14 µs (the head row, profile and obstacle-table look-ups, the
preview and the :class:`Command` of each situation). Inside the kernel, for a decision
that scores its candidates: screening and the nominal path 2.7 µs, building the 34
multirotor candidates 5.3 µs, the attraction and progress terms 2.8 µs, the neighbour
prefilter 4 µs, the candidate x neighbour x sample loop the rest (10-14 µs); a tick that
scoring would leave on the nominal command (28 % of the ring's) still cost 10 µs. Now such
ticks are proved quiet before any candidate is built (2 µs), and candidates are scored in
the order of a lower bound of their total, stopping once the bound is beyond the best
total's tie threshold: a scoring decision's kernel time drops from 16 to 11 µs in the
ring (fixed-wings, 12 candidates, gain little). What is left per agent-step is about half
Python (the situation objects in, the preview and :class:`Command` out) and half
the candidates' construction and attraction, which every decision needs.

The batched call in the closed loop (ring of 24 multirotors, process CPU, medians per
agent-step, load average about 5): the pass over the situations 1.4 µs, the input arrays
0.3 µs, the kernel 12.6 µs, the previews and commands 9.4 µs, most of it the garbage
collector's young-generation pass, which started inside the call about every tick (the
call creates what survives a tick: 22 preview tuples and a :class:`Command` per agent;
the closed loop keeps the commands). The harness also built one ``Neighbour`` per
ordered pair (552 a tick), the bulk of that young generation; it now builds one per agent
and tick, and the collector's share of the batched CPU in this ring fell from 48 to 23 %
(the ``less GC passes`` row gives the batched figure without those passes; its note the
collector's share, which the rare full passes of a growing heap dominate). The call's
fixed cost (stacked profiles, output buffers and constant inputs kept as one object per
batch of profiles; obstacle tables found by content when a pop-up comes back as a new
polygon; a batch's joined tables kept) fell from 17.5 to 10.9 µs for one agent far from
anything. Closed loop before and after these changes, interleaved runs of the two trees
(3 each, medians, load average 3-7): multirotor ring-24 35-52 -> 23-25 µs, random-16
27-31 -> 22-24 µs, crossing-6 27-36 -> 25-28 µs; fixed-wing ring-24 31 -> 17-20 µs,
random-16 21-23 -> 16-19 µs. The pop-up rows stay 3-4x the others: one agent pays a
whole call (inputs, dispatch, outputs: about 11 µs replayed) and, in the closed loop,
shapely's reads of a polygon that is new every tick and caches cooled by the harness's
geometry work between calls.

The previews (a tuple of 22 ``(x, y)`` tuples per multirotor decision) were most of what
a batched call left for the collector: about 650 on its young-generation counter for a
tick of 25, against a threshold of 700. A decision's preview is now one lazy
:class:`~uavfleet.avoidance.preview.Preview` over a read-only copy of the batch's output
(two tracked objects per decision, about 126 on the counter). Interleaved runs of the
dense rows before and after (5 each, medians of the runs' medians, load average 4-7,
``batched per tick``): multirotor ring-24 25.4 -> 20.1 µs, random-16 28.9 -> 27.6 µs;
fixed-wing ring-24 24.0 -> 18.0 µs, random-16 20.3 -> 18.0 µs; the collector's share
of the batched CPU in the multirotor ring-24 40-53 -> 24-28 %, random-16 15-42 -> 3 %,
fixed-wing ring-24 22-50 -> 8-10 % (fixed-wing random-16 stays at 40-50 %: the rare full
passes of the run's growing heap). Per-run medians spread by +-5 µs at this load, more
than what is left to gain in Python.

The kernel's own waste (see :mod:`uavfleet.avoidance.potential_field`): about 30 small
allocations per decision, now one scratch per batched call, and a multirotor's headings and
speeds copied into all 34 candidates' rows, now stored once per offset and per level; a
multirotor offset's three speed levels are integrated side by side. Same commands bit for
bit. Interleaved runs of the tree before and after (``batched per tick`` medians of 3 runs
each, load average 4-7; the host's speed drifts between runs, so only the pairs compare):
multirotor ring-24 17.8 -> 14.3 and 18.5 -> 16.3 µs, random-16 20.0 -> 18.5 and 21.8 ->
19.6 µs; the fixed-wings (12 candidates, no copied rows) unchanged within the noise (ring-24
13.3 -> 13.4 and 14.3 -> 15.5 µs, random-16 13.5 -> 13.5 and 15.6 -> 15.2 µs). Replayed,
the kernel's share per multirotor agent-step is about 8 µs and the Python around it 3-4 µs;
the rest of a closed-loop agent-step follows the work between ticks and the host's load.

Run: ``make bench`` (installs pyrvo with --no-deps) or ``python benchmarks/avoidance.py``
(``--quick``: rings of 8 and 16 and the crossings only, and no integrated run).
"""

from __future__ import annotations

import gc
import math
import statistics
import sys
import time
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString

from uavfleet.avoidance.base import Crowd, Situation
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
from uavfleet.avoidance.potential_field_reference import ReferencePotentialFieldAvoider
from uavfleet.world import Command

DT = 0.1
SEP = 2.0
MARGIN = 1.0
GOAL_R = 2.0
REF_EVERY = 25
CLOCK = time.process_time


def random_crossings(n: int, radius_m: float, make: SpecFactory, seed: int) -> list[Agent]:
    """``n`` agents from random points of a circle to random points across it (within 60
    degrees of the antipode), starts at least 8 m apart."""
    rng = np.random.default_rng(seed)
    out: list[Agent] = []
    starts: list[tuple[float, float]] = []
    while len(out) < n:
        a = float(rng.uniform(0.0, 2.0 * math.pi))
        p = (radius_m * math.cos(a), radius_m * math.sin(a))
        if any(math.dist(p, q) < 8.0 for q in starts):
            continue
        b = a + math.pi + float(rng.uniform(-math.pi / 3.0, math.pi / 3.0))
        g = (radius_m * math.cos(b), radius_m * math.sin(b))
        starts.append(p)
        out.append(Agent(make(f"r{len(out)}", p, math.atan2(g[1] - p[1], g[0] - p[0])), (p, g)))
    return out


def scenarios(make: SpecFactory, quick: bool) -> list[tuple[str, list[Agent], list[TimedObstacle]]]:
    out: list[tuple[str, list[Agent], list[TimedObstacle]]] = []
    for n in (8, 16) if quick else (8, 16, 24):
        out.append((f"ring-{n}", ring(n, 100.0 if n < 16 else 150.0, make), []))
    out.append(("random-16", random_crossings(16, 100.0, make, seed=3), []))
    out.append(("crossing-6", crossing(200.0, make), []))
    if not quick:
        spec = make("p0", (-100.0, 0.0), 0.0)
        t_pop = 45.0 / spec.speed_mps
        pop = [TimedObstacle("pop", box(0.0, 0.0, 20.0, 20.0), appears_s=t_pop)]
        out.append(("pop-up", [Agent(spec, ((-100.0, 0.0), (100.0, 0.0)))], pop))
    return out


def t_limit(agents: Sequence[Agent]) -> float:
    longest = max(math.dist(a.path[0], a.path[-1]) / a.spec.speed_mps for a in agents)
    return 4.0 * longest


def timing(samples: Sequence[float]) -> tuple[float, float, float]:
    """Median, 90th percentile and max (µs) of per-agent-step times (s)."""
    if not samples:
        return (math.nan, math.nan, math.nan)
    us = np.asarray(samples) * 1e6
    return (float(np.median(us)), float(np.percentile(us, 90)), float(us.max()))


def row(
    method: str,
    name: str,
    arrival: Sequence[float],
    sep: float,
    intr: int,
    times: tuple[float, float, float],
    note: str = "",
) -> tuple[object, ...]:
    done = [a for a in arrival if math.isfinite(a)]
    med = statistics.median(done) if done else math.nan
    mx = max(done) if done else math.nan
    return (method, name, sep, med, mx, len(arrival) - len(done), intr, *times, note)


def _same(a: Command, b: Command) -> bool:
    def close(u: float, v: float) -> bool:
        return math.isclose(u, v, rel_tol=1e-9, abs_tol=1e-12)

    return (
        close(a.turn_rate_rad_s, b.turn_rate_rad_s)
        and close(a.speed_mps, b.speed_mps)
        and len(a.preview) == len(b.preview)
        and all(
            math.isclose(p, q, rel_tol=1e-9, abs_tol=1e-9)
            for pa, pb in zip(a.preview, b.preview, strict=True)
            for p, q in zip(pa, pb, strict=True)
        )
    )


class Paired:
    """Flies the compiled avoider; times it on every call and the reference on every
    ``every``-th call (same situation), counting commands that differ."""

    def __init__(self, every: int) -> None:
        self.fast = PotentialFieldAvoider()
        self.ref = ReferencePotentialFieldAvoider()
        self.every = every
        self.calls = 0
        self.mismatch = 0
        self.t_fast: list[float] = []
        self.t_ref: list[float] = []

    def command(self, situation: Situation) -> Command:
        t0 = CLOCK()
        cmd = self.fast.command(situation)
        t1 = CLOCK()
        self.t_fast.append(t1 - t0)
        if self.calls % self.every == 0:
            t2 = CLOCK()
            ref = self.ref.command(situation)
            self.t_ref.append(CLOCK() - t2)
            self.mismatch += not _same(cmd, ref)
        self.calls += 1
        return cmd


class Collector:
    """Process CPU spent in the garbage collector's passes while ``on`` (a ``gc`` callback:
    a pass that starts inside a timed call is charged to it)."""

    def __init__(self) -> None:
        self.on = False
        self.total = 0.0
        self._t0 = 0.0

    def __call__(self, phase: str, info: dict[str, int]) -> None:
        if not self.on:
            return
        if phase == "start":
            self._t0 = CLOCK()
        else:
            self.total += CLOCK() - self._t0


COLLECTOR = Collector()


class PairedBatch(Paired):
    """Flies the compiled avoider one batched call per tick (the agent-step's time is an
    equal share of the call) and checks every ``every``-th situation against the
    reference; keeps each tick's situations for :func:`replayed`. ``t_less_gc``: the same
    shares less the collector's passes that ran inside the call."""

    def __init__(self, every: int) -> None:
        super().__init__(every)
        self.ticks: list[tuple[list[Situation], Crowd | None]] = []
        self.t_less_gc: list[float] = []
        self.gc_s = 0.0
        if COLLECTOR not in gc.callbacks:
            gc.callbacks.append(COLLECTOR)

    def command_many(self, situations: Sequence[Situation], crowd: Crowd | None) -> list[Command]:
        self.ticks.append((list(situations), crowd))
        COLLECTOR.total = 0.0
        COLLECTOR.on = True
        t0 = CLOCK()
        cmds = self.fast.command_many(situations, crowd)
        cpu = CLOCK() - t0
        COLLECTOR.on = False
        n = len(situations)
        self.t_fast += [cpu / n] * n
        self.t_less_gc += [(cpu - COLLECTOR.total) / n] * n
        self.gc_s += COLLECTOR.total
        for sit, cmd in zip(situations, cmds, strict=True):
            if self.calls % self.every == 0:
                self.mismatch += not _same(cmd, self.ref.command(sit))
                self.t_ref.append(0.0)
            self.calls += 1
        return cmds


REPLAYS = 3


def replayed(
    ticks: Sequence[tuple[list[Situation], Crowd | None]],
) -> tuple[list[float], list[float]]:
    """The avoider's own CPU per agent-step on the recorded ticks, one call per agent and
    one batched call per tick: each the least of ``REPLAYS`` repeats, with the garbage
    collector paused (in the closed loop its pauses, set off by the objects the calls
    create but paid for the run's whole heap, land in whichever call crosses its
    threshold: the batched call, which creates a tick's objects at once, about every
    tick)."""
    av = PotentialFieldAvoider()
    single: list[float] = []
    batch: list[float] = []
    gc.collect()
    gc.disable()
    try:
        for sits, crowd in ticks:
            for sit in sits:
                best = math.inf
                for _ in range(REPLAYS):
                    t0 = CLOCK()
                    av.command(sit)
                    best = min(best, CLOCK() - t0)
                single.append(best)
            best = math.inf
            for _ in range(REPLAYS):
                t0 = CLOCK()
                av.command_many(sits, crowd)
                best = min(best, CLOCK() - t0)
            batch += [best / len(sits)] * len(sits)
    finally:
        gc.enable()
    return single, batch


def run_pf(
    name: str, agents: list[Agent], obstacles: list[TimedObstacle], kind: str
) -> list[tuple[object, ...]]:
    pair = Paired(REF_EVERY)
    kw = dict(
        obstacles=obstacles,
        dt_s=DT,
        t_max_s=t_limit(agents),
        separation_m=SEP,
        margin_m=MARGIN,
        goal_radius_m=GOAL_R,
    )
    r = run(agents, pair, **kw)  # type: ignore[arg-type]
    batch = PairedBatch(REF_EVERY)
    rb = run(agents, batch, batch=True, **kw)  # type: ignore[arg-type]
    out = (r.arrival_s, r.min_separation_m, r.intrusions)
    outb = (rb.arrival_s, rb.min_separation_m, rb.intrusions)
    rs, rbt = replayed(batch.ticks)
    return [
        row(f"potential field ({kind})", name, *out, timing(pair.t_fast)),
        row(
            "  batched per tick",
            name,
            *outb,
            timing(batch.t_fast),
            f"{batch.mismatch}/{len(batch.t_ref)} differ",
        ),
        row(
            "  batched, less GC passes",
            name,
            *outb,
            timing(batch.t_less_gc),
            f"collector {100.0 * batch.gc_s / max(sum(batch.t_fast), 1e-12):.0f} % of batched",
        ),
        row("  replayed, one call each", name, *outb, timing(rs), "least of 3, no GC"),
        row("  replayed, batched", name, *outb, timing(rbt), "least of 3, no GC"),
        row(
            f"  reference ({kind})",
            name,
            *out,
            timing(pair.t_ref),
            f"{pair.mismatch}/{len(pair.t_ref)} differ",
        ),
    ]


def run_orca(
    name: str, agents: list[Agent], obstacles: list[TimedObstacle], perturb: float, label: str
) -> tuple[object, ...]:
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
    compute: list[float] = []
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
        t0 = CLOCK()
        sim.do_step()
        compute += [(CLOCK() - t0) / len(ids)] * len(ids)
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
    return row(label, name, arrival, min_sep, intr, timing(compute))


INTEGRATED_S = 15.0
"""Simulated seconds of the integrated 50-UAV run."""


class TimedBatch:
    """Wraps the simulator's avoider: process CPU of each call and its situation count."""

    def __init__(self, inner: PotentialFieldAvoider) -> None:
        self.inner = inner
        self.calls: list[tuple[float, int]] = []

    def command(self, situation: Situation) -> Command:
        t0 = CLOCK()
        cmd = self.inner.command(situation)
        self.calls.append((CLOCK() - t0, 1))
        return cmd

    def command_many(
        self, situations: Sequence[Situation], crowd: Crowd | None = None
    ) -> list[Command]:
        t0 = CLOCK()
        cmds = self.inner.command_many(situations, crowd)
        self.calls.append((CLOCK() - t0, len(situations)))
        return cmds


class TimedCPU:
    """Wraps a component and adds up the process CPU of some of its methods."""

    def __init__(self, inner: object, method: str) -> None:
        self.inner, self.method, self.total = inner, method, 0.0

    def __getattr__(self, name: str) -> object:
        attr = getattr(self.inner, name)
        if name != self.method:
            return attr

        def timed(*a: object, **k: object) -> object:
            t0 = CLOCK()
            try:
                return attr(*a, **k)  # type: ignore[operator]
            finally:
                self.total += CLOCK() - t0

        return timed


def integrated() -> dict[str, float]:
    """The 50-UAV mission (module doc): avoidance per agent-step and its share of a tick."""
    import dataclasses

    from uavfleet import api
    from uavfleet.scenario.generate import generate_scenario
    from uavfleet.sim import components

    s = generate_scenario(50, 200, 80, 10, seed=1)
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=INTEGRATED_S))
    parts = components.build(s, seed=1)
    assert isinstance(parts.avoider, PotentialFieldAvoider)
    avoid = TimedBatch(parts.avoider)
    plan = TimedCPU(parts.planner, "plan")
    assign = TimedCPU(parts.assigner, "assign")
    sim = api.simulator(
        s,
        seed=1,
        components=parts.replace(planner=plan, assigner=assign, avoider=avoid),  # type: ignore[arg-type]
    )
    c0 = CLOCK()
    tr = sim.run()
    cpu = CLOCK() - c0
    ticks = max(1, len(tr.times) - 1)
    per = [t / n for t, n in avoid.calls if n]
    steps = sum(n for _, n in avoid.calls)
    tick_cpu = (cpu - plan.total - assign.total) / ticks
    avoid_cpu = sum(t for t, _ in avoid.calls) / ticks
    return {
        "ticks": ticks,
        "steps": steps,
        "us_med": 1e6 * statistics.median(per) if per else math.nan,
        "us_max": 1e6 * max(per) if per else math.nan,
        "tick_ms": 1e3 * tick_cpu,
        "avoid_ms": 1e3 * avoid_cpu,
        "share": 100.0 * avoid_cpu / tick_cpu,
    }


def main(argv: Sequence[str] = ()) -> int:
    quick = "--quick" in argv
    try:
        import pyrvo  # noqa: F401

        have_orca = True
    except ImportError:
        print("pyrvo not installed (make bench installs it): ORCA rows skipped")
        have_orca = False
    PotentialFieldAvoider()  # load the compiled kernel before anything is timed
    rows: list[tuple[object, ...]] = []
    for name, agents, obs in scenarios(multirotor, quick):
        rows += run_pf(name, agents, obs, "multirotor")
        if have_orca:
            rows.append(run_orca(name, agents, obs, 0.0, "ORCA"))
            rows.append(run_orca(name, agents, obs, 0.05, "ORCA + 0.05 m/s perturbation"))
    for name, agents, obs in scenarios(fixed_wing, quick):
        rows += run_pf(name, agents, obs, "fixed-wing")
    head = (
        f"{'method':<30} {'scenario':<11} {'min sep m':>9} {'t goal med s':>12} "
        f"{'t goal max s':>12} {'deadlocks':>9} {'intrusions':>10} "
        f"{'µs med':>8} {'µs p90':>8} {'µs max':>8}  reference vs compiled"
    )
    print(
        f"required separation {SEP} m, margin {MARGIN} m, dt {DT} s; "
        "µs: process CPU time per agent-step"
    )
    print(head)
    print("-" * len(head))
    for m, n, sep, med, mx, dl, intr, t50, t90, tmax, note in rows:
        print(
            f"{m:<30} {n:<11} {sep:>9.2f} {med:>12.1f} {mx:>12.1f} {dl:>9d} {intr:>10d} "
            f"{t50:>8.1f} {t90:>8.1f} {tmax:>8.0f}  {note}"
        )
    if not quick:
        m = integrated()
        print(
            f"\nintegrated: 50 UAVs x 200 tasks x 80 obstacles x 10 pop-ups, {INTEGRATED_S:.0f} s "
            f"simulated ({m['ticks']:.0f} ticks, {m['steps']:.0f} agent-steps decided by the "
            "avoider; process CPU)"
        )
        print(
            f"avoider per agent-step: median {m['us_med']:.1f} µs, max {m['us_max']:.1f} µs "
            "(each batched call's equal share)"
        )
        print(
            f"tick (all but planning and assignment): {m['tick_ms']:.2f} ms, of which "
            f"avoidance {m['avoid_ms']:.2f} ms ({m['share']:.0f} %)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
