"""The simulation's section of ``paper.md`` (§7, Figs. 5-6): negotiations, their compute
and every mission event's against the tick, tasks per UAV."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from uavfleet.reproduce.constants import PAPER
from uavfleet.reproduce.facts import (
    assignment_facts,
    event_computes,
    tasks_completed_by,
)
from uavfleet.reproduce.runs import ScenarioRun
from uavfleet.reproduce.text import _ids, _m, _md_table, _ms, _ordinal, _rel, _same, _split


def _simulation_md(run: ScenarioRun, root: Path) -> tuple[str, list[str]]:
    tr = run.trace
    s = tr.summary
    f = assignment_facts(tr)
    done = tasks_completed_by(tr)
    ids = _ids(tr)
    sc = tr.scenario
    n_obst = len(sc.obstacles) if sc is not None else 0
    margin = sc.margin_m if sc is not None else None
    swaps = ", ".join(_ordinal(k) for k in f.swaps) or "none"
    paper_swaps = ", ".join(_ordinal(k) for k in PAPER["sim_swaps_at"])
    tick_ms = None if f.tick_s is None else 1000.0 * f.tick_s
    in_flight = f.in_flight_max_ms
    first_ms = f.compute_ms[0] if f.compute_ms else None
    below = "yes" if in_flight is not None and tick_ms is not None and in_flight < tick_ms else "no"
    events = event_computes(tr)
    flight_events = [e for e in events if e.assignment != 1]
    ev_max = max((e.total_ms for e in flight_events), default=None)
    ev_below = "yes" if ev_max is not None and tick_ms is not None and ev_max < tick_ms else "no"
    over = [e for e in flight_events if tick_ms is not None and e.total_ms >= tick_ms]
    rows = [
        ["UAVs", str(PAPER["sim_uavs"]), str(len(ids)), _same(PAPER["sim_uavs"], len(ids))],
        [
            "obstacles",
            str(PAPER["sim_obstacles"]),
            str(n_obst),
            _same(PAPER["sim_obstacles"], n_obst),
        ],
        ["tasks", str(PAPER["sim_tasks"]), str(f.tasks), _same(PAPER["sim_tasks"], f.tasks)],
        [
            "obstacle margin",
            _m(PAPER["sim_margin_m"]),
            _m(margin),
            _same(PAPER["sim_margin_m"], margin),
        ],
        [
            "negotiations held",
            str(PAPER["sim_assignments"]),
            str(f.count),
            _same(PAPER["sim_assignments"], f.count),
        ],
        [
            "negotiations during the mission (peaks in Fig. 6)",
            str(PAPER["sim_fig6_peaks"]),
            str(f.during_mission),
            _same(PAPER["sim_fig6_peaks"], f.during_mission),
        ],
        [
            "negotiations that swapped a held task",
            f"{len(PAPER['sim_swaps_at'])} ({paper_swaps})",
            f"{len(f.swaps)} ({swaps})",
            _same(tuple(PAPER["sim_swaps_at"]), f.swaps),
        ],
        [
            "maximum negotiation compute",
            f"{1000 * PAPER['sim_max_assignment_s']:.2f} ms (0.9 s)",
            _ms(f.max_ms),
            "differs",
        ],
        [
            "compute of the first negotiation (before the mission)",
            f"{1000 * PAPER['sim_max_assignment_s']:.2f} ms (0.9 s)",
            _ms(first_ms),
            _same(1000 * PAPER["sim_max_assignment_s"], first_ms),
        ],
        [
            "slowest negotiation",
            _ordinal(PAPER["sim_max_assignment_k"]),
            _ordinal(f.max_k) if f.max_k is not None else "—",
            _same(PAPER["sim_max_assignment_k"], f.max_k),
        ],
        [
            "maximum compute of a negotiation during the mission",
            "below the iteration time",
            f"{_ms(in_flight)} (tick {tick_ms:g} ms: below = {below})"
            if tick_ms is not None
            else _ms(in_flight),
            "same" if below == "yes" else "differs",
        ],
        [
            "maximum compute of a mission event during the mission (negotiation with its cost "
            "queries, and the paths planned)",
            "below the iteration time",
            f"{_ms(ev_max)} (tick {tick_ms:g} ms: below = {ev_below})"
            if tick_ms is not None
            else _ms(ev_max),
            "same" if ev_below == "yes" else "differs",
        ],
        [
            "tasks completed",
            str(PAPER["sim_tasks"]),
            str(s.get("tasks_completed")),
            _same(PAPER["sim_tasks"], s.get("tasks_completed")),
        ],
        ["mission time", "≥ 185 s (Fig. 5)", f"{float(s.get('makespan_s', 0.0)):g} s", "differs"],
        [
            "minimum clearance to obstacles",
            "not reported",
            _m(s.get("min_obstacle_clearance_m")),
            "—",
        ],
        ["obstacle intrusions", "none shown", str(s.get("obstacle_intrusions")), "—"],
    ]
    paper_tpu: Mapping[str, Sequence[int]] = PAPER["sim_tasks_per_uav"]
    tpu_rows = []
    paper_names = list(paper_tpu)
    for i in range(max(len(paper_names), len(ids))):
        pn = paper_names[i] if i < len(paper_names) else ""
        pt = paper_tpu.get(pn, ())
        uid = ids[i] if i < len(ids) else ""
        ours = done.get(uid, [])
        tpu_rows.append(
            [
                pn,
                ", ".join(f"task {t}" for t in pt),
                str(len(pt)) if pn else "",
                uid,
                ", ".join(ours),
                str(len(ours)) if uid else "",
            ]
        )
    paper_split = _split([len(v) for v in paper_tpu.values()])
    our_split = _split([len(done.get(u, [])) for u in ids])
    times = ", ".join(f"{t:g}" for t in run.snapshot_times_s)
    if run.snapshot_times_are_paper:
        snap_note = f"Snapshots at the paper's times, t = {times} s."
    else:
        snap_note = (
            f"Snapshots at t = {times} s: our mission lasts "
            f"{float(tr.times[-1] - tr.times[0]):g} s, shorter than the paper's 185 s, so the "
            "panels are at the same fractions of our mission (10/185, 60/185, 120/185 and the "
            "end) as the paper's t = 10, 60, 120, 185 s."
        )
    text = [
        f"## {run.spec.title} ({run.spec.paper_ref})",
        "",
        f"Scenario `{run.scenario_file.name}`, seed {tr.seed}; run directory "
        f"[`{run.spec.key}/`]({run.spec.key}/) "
        f"([report]({_rel(run, 'report.html', root)})).",
        "",
        _md_table(("quantity", "paper", "uavfleet", "comparison"), rows),
        f"Tasks per UAV: paper {paper_split}, uavfleet {our_split} "
        f"({_same(paper_split, our_split)}).",
        "",
        _md_table(
            ("paper UAV", "paper tasks", "paper count", "uavfleet UAV", "uavfleet tasks", "count"),
            tpu_rows,
        ),
        f"![Fig. 5: snapshots]({_rel(run, 'snapshots.png', root)})",
        "",
        snap_note,
        "",
        f"![Fig. 6: compute time against mission time]({_rel(run, 'timing.png', root)})",
        "",
        "Compute time against mission time (the paper's Fig. 6): negotiations on top, every "
        "path plan below.",
        "",
        "Compute of each mission event against the simulator's tick (the paper's iteration "
        "time), from the trace: the negotiation's measured time spans the whole assignment, "
        "path-length (cost) queries to the planner included; the paths planned for the new "
        "assignment at the same mission time are added.",
        "",
        _md_table(
            (
                "event",
                "t (s)",
                "trigger",
                "negotiation incl. cost queries (ms)",
                "paths planned",
                "planning (ms)",
                "total (ms)",
                "tick (ms)",
                "share of tick",
            ),
            [
                [
                    f"negotiation {e.assignment}" if e.assignment is not None else "replan",
                    f"{e.t_s:g}",
                    e.trigger or "—",
                    "—" if e.assignment_ms is None else f"{e.assignment_ms:.2f}",
                    str(e.plans),
                    f"{e.plans_ms:.2f}",
                    f"{e.total_ms:.2f}",
                    "—" if tick_ms is None else f"{tick_ms:g}",
                    "—" if not tick_ms else f"{100 * e.total_ms / tick_ms:.0f} %",
                ]
                for e in events
            ],
        ),
    ]
    notes = [
        (
            f"**Negotiations.** uavfleet held {f.count} negotiations for {f.tasks} tasks, "
            f"the paper {PAPER['sim_assignments']} for {PAPER['sim_tasks']}: one when the "
            "mission starts and one after every completed task but the last. A held, "
            f"unfinished task changed hands in {len(f.swaps)} of ours ({swaps}) and in "
            f"{len(PAPER['sim_swaps_at'])} of the paper's ({paper_swaps}); which tasks are "
            "swapped, and when, depends on where the tasks and obstacles are, and the paper "
            "does not publish its layout."
        ),
        (
            f"**Compute time.** Our slowest negotiation took {_ms(f.max_ms)}, the paper's "
            f"{PAPER['sim_max_assignment_s']} s; "
            + (
                "both were the 1st; "
                if f.max_k == PAPER["sim_max_assignment_k"]
                else f"ours was the {_ordinal(f.max_k or 0)} (the 1st took {_ms(first_ms)}), "
                "theirs the 1st; "
            )
            + "the first negotiation also fills the path-cost cache before the UAVs set off. "
            + "The gap is the machine and the implementation (ours: Python with vectorised "
            "shapely and cached path costs; the paper does not describe its own); only the "
            "ratio to the iteration time compares. Counting everything an event computes "
            "(the negotiation, the cost queries it makes to the planner, and the paths planned "
            f"after it), our slowest event during the mission took {_ms(ev_max)} against a "
            f"{'—' if tick_ms is None else f'{tick_ms:g} ms'} tick"
            + (
                ": below it, as the paper claims for its own."
                if ev_below == "yes"
                else f": {len(over)} of {len(flight_events)} in-flight events reached a tick "
                "or more, so on this machine the paper's claim does not hold for them."
            )
            + " The simulator's own work per tick (vehicles, avoidance) is not in these "
            "times, and the check for tasks no UAV can reach, which reads the same cached "
            "costs right after the negotiation, is not timed."
        ),
        (
            f"**Tasks per UAV** are {our_split} against the paper's {paper_split}"
            + (
                ""
                if our_split == paper_split
                else " (the same split, by other UAVs)"
                if sorted(our_split.split("/")) == sorted(paper_split.split("/"))
                else ""
            )
            + ". Our task numbers name our own task points, so task 4 here is not the "
            "paper's task 4; only the counts compare."
        ),
    ]
    return ("\n".join(text), notes)
