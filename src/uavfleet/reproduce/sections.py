"""The sections of ``paper.md``, one per paper scenario: our numbers beside the paper's,
each returned with the notes that explain the differences."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from uavfleet.reproduce.constants import PAPER
from uavfleet.reproduce.facts import (
    event_computes,
    handovers,
    negotiation_facts,
    table2,
    tasks_completed_by,
)
from uavfleet.reproduce.planners import FIG3_GOAL, FIG3_START, PlannerComparison
from uavfleet.reproduce.runs import ScenarioRun
from uavfleet.reproduce.text import _ids, _m, _md_table, _ms, _ordinal, _rel, _same, _split


def _simulation_md(run: ScenarioRun, root: Path) -> tuple[str, list[str]]:
    tr = run.trace
    s = tr.summary
    f = negotiation_facts(tr)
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
    flight_events = [e for e in events if e.negotiation != 1]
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
            str(PAPER["sim_negotiations"]),
            str(f.count),
            _same(PAPER["sim_negotiations"], f.count),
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
            f"{1000 * PAPER['sim_max_negotiation_s']:.2f} ms (0.9 s)",
            _ms(f.max_ms),
            "differs",
        ],
        [
            "compute of the first negotiation (before the mission)",
            f"{1000 * PAPER['sim_max_negotiation_s']:.2f} ms (0.9 s)",
            _ms(first_ms),
            _same(1000 * PAPER["sim_max_negotiation_s"], first_ms),
        ],
        [
            "slowest negotiation",
            _ordinal(PAPER["sim_max_negotiation_k"]),
            _ordinal(f.max_k) if f.max_k is not None else "—",
            _same(PAPER["sim_max_negotiation_k"], f.max_k),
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
                    f"negotiation {e.negotiation}" if e.negotiation is not None else "replan",
                    f"{e.t_s:g}",
                    e.trigger or "—",
                    "—" if e.negotiation_ms is None else f"{e.negotiation_ms:.2f}",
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
            f"the paper {PAPER['sim_negotiations']} for {PAPER['sim_tasks']}: one when the "
            "mission starts and one after every completed task but the last. A held, "
            f"unfinished task changed hands in {len(f.swaps)} of ours ({swaps}) and in "
            f"{len(PAPER['sim_swaps_at'])} of the paper's ({paper_swaps}); which tasks are "
            "swapped, and when, depends on where the tasks and obstacles are, and the paper "
            "does not publish its layout."
        ),
        (
            f"**Compute time.** Our slowest negotiation took {_ms(f.max_ms)}, the paper's "
            f"{PAPER['sim_max_negotiation_s']} s; "
            + (
                "both were the 1st; "
                if f.max_k == PAPER["sim_max_negotiation_k"]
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


def _nofly_md(run: ScenarioRun, root: Path) -> tuple[str, list[str]]:
    tr = run.trace
    s = tr.summary
    rows2 = table2(tr)
    ids = _ids(tr)
    paper_rows: Sequence[Sequence[str]] = PAPER["table2"]
    n = max(len(paper_rows), len(rows2))
    body = []
    for i in range(n):
        p = paper_rows[i] if i < len(paper_rows) else ("",) * 3
        if i < len(rows2):
            _step, t, cells = rows2[i]
            ours = [f"{t:.1f}", *cells]
        else:
            ours = ["", *[""] * len(ids)]
        body.append([f"Step {i + 1}", *p, *ours])
    header = (
        "Step",
        "paper UAV #1",
        "paper UAV #2",
        "paper UAV #3",
        "uavfleet t (s)",
        *ids,
    )
    done = tasks_completed_by(tr)
    idle = [u for u in ids if not done.get(u)]
    f = negotiation_facts(tr)
    paper_uavs = [f"UAV #{i + 1}" for i in range(len(paper_rows[0]))]
    paper_ho = handovers(paper_rows, paper_uavs)
    our_ho = handovers([c for _, _, c in rows2], ids)

    def ho_text(hs: Sequence[tuple[int, str, str, str]]) -> str:
        if not hs:
            return "0"
        return f"{len(hs)} (" + "; ".join(f"{t} {a}→{b} at step {k}" for k, t, a, b in hs) + ")"

    rows = [
        ["UAVs", str(PAPER["nofly_uavs"]), str(len(ids)), _same(PAPER["nofly_uavs"], len(ids))],
        [
            "check points",
            str(PAPER["nofly_tasks"]),
            str(f.tasks),
            _same(PAPER["nofly_tasks"], f.tasks),
        ],
        [
            "assignment steps (negotiations)",
            str(len(paper_rows)),
            str(len(rows2)),
            _same(len(paper_rows), len(rows2)),
        ],
        [
            "UAVs that completed no task",
            ", ".join(PAPER["nofly_idle_uavs"]),
            ", ".join(idle) or "none",
            _same(len(PAPER["nofly_idle_uavs"]), len(idle)),
        ],
        [
            "tasks completed",
            str(PAPER["nofly_tasks"]),
            str(s.get("tasks_completed")),
            _same(PAPER["nofly_tasks"], s.get("tasks_completed")),
        ],
        [
            "tasks handed from one UAV to another",
            str(len(paper_ho)),
            str(len(our_ho)),
            _same(len(paper_ho), len(our_ho)),
        ],
        ["maximum negotiation compute", "not reported", _ms(f.max_ms), "—"],
        [
            "minimum clearance to the no-fly zone",
            "not reported",
            _m(s.get("min_obstacle_clearance_m")),
            "—",
        ],
        ["no-fly-zone intrusions", "none shown", str(s.get("obstacle_intrusions")), "—"],
    ]
    done_rows = [[u, ", ".join(done.get(u, [])) or "none", str(len(done.get(u, [])))] for u in ids]
    text = [
        f"## {run.spec.title} ({run.spec.paper_ref})",
        "",
        f"Scenario `{run.scenario_file.name}`, seed {tr.seed}; run directory "
        f"[`{run.spec.key}/`]({run.spec.key}/) "
        f"([report]({_rel(run, 'report.html', root)}), [Table 2]({_rel(run, 'table2.md', root)})).",
        "",
        _md_table(("quantity", "paper", "uavfleet", "comparison"), rows),
        "Table 2 beside ours: one step per negotiation; a cell is the task the UAV flies to "
        "after it, *Finish* when no task is left for it.",
        "",
        _md_table(header, body),
        f"Hand-overs in the paper's table: {ho_text(paper_ho)}. In ours: {ho_text(our_ho)}.",
        "",
        "Tasks each UAV completed (uavfleet):",
        "",
        _md_table(("UAV", "tasks completed", "count"), done_rows),
        f"![Fig. 8: flight test with a no-fly zone]({_rel(run, 'mission.png', root)})",
        "",
    ]
    notes = [
        (
            "**Table 2.** The paper's check points and launch positions are only drawn in "
            "Fig. 8, not published, so ours are our own, and the steps (which UAV takes which "
            "check point, and when) follow from them. We held "
            f"{len(rows2)} negotiations for {f.tasks} check points; the paper lists "
            f"{len(paper_rows)} steps (its text says all tasks were done at a 7th). In both, "
            "tasks change hands while the UAVs fly: the negotiation reruns after every "
            f"completion from the UAVs' new positions ({len(paper_ho)} hand-overs in the "
            f"paper's table, {len(our_ho)} in ours). "
            + (
                f"In the paper UAV #2 never completed a task; here {', '.join(idle)} did not."
                if idle
                else "In the paper UAV #2 never completed a task (it was outbid at every "
                "step); with our layout every UAV is the cheapest bidder for some check point "
                "at least once."
            )
        ),
    ]
    return ("\n".join(text), notes)


def _popups_md(run: ScenarioRun, root: Path) -> tuple[str, list[str]]:
    from uavfleet.viz.detours import popup_detours

    tr = run.trace
    s = tr.summary
    sc = tr.scenario
    dets = popup_detours(tr)
    ids = _ids(tr)
    sensed = [d for d in dets if d.detected_s is not None]
    n_rep = sum(len(d.replans) for d in dets)
    intr = sum(d.intrusions for d in dets)
    clear = [d.min_clearance_m for d in dets if d.min_clearance_m is not None]
    margin = sc.margin_m if sc is not None else None
    n_nofly = len(sc.obstacles) if sc is not None else 0
    rows = [
        [
            "UAVs",
            str(PAPER["popups_uavs"]),
            str(len(ids)),
            _same(PAPER["popups_uavs"], len(ids)),
        ],
        [
            "pop-up threats",
            str(PAPER["popups_threats"]),
            str(len(dets)),
            _same(PAPER["popups_threats"], len(dets)),
        ],
        [
            "known no-fly zones",
            str(PAPER["popups_nofly_zones"]),
            str(n_nofly),
            _same(PAPER["popups_nofly_zones"], n_nofly),
        ],
        ["pop-ups sensed", "not reported", f"{len(sensed)} of {len(dets)}", "—"],
        ["replans after a detection", "not reported", str(n_rep), "—"],
        [
            "minimum clearance to a pop-up",
            "not reported",
            f"{_m(min(clear) if clear else None)} (margin {_m(margin)})",
            "—",
        ],
        [
            "minimum clearance to any obstacle",
            "not reported",
            _m(s.get("min_obstacle_clearance_m")),
            "—",
        ],
        [
            "pop-up intrusions",
            "none shown in Fig. 10",
            str(intr),
            "same" if intr == 0 else "differs",
        ],
        [
            "all intrusions (no-fly zone and pop-ups)",
            "none shown in Fig. 10",
            str(s.get("obstacle_intrusions")),
            "same" if s.get("obstacle_intrusions") == 0 else "differs",
        ],
        [
            "tasks completed",
            "all",
            f"{s.get('tasks_completed')} of {s.get('tasks_total')}",
            "same" if s.get("tasks_completed") == s.get("tasks_total") else "differs",
        ],
    ]
    prow = []
    for d in dets:
        detour = ", ".join(f"{r.uav} {r.detour_m:+.2f} m" for r in d.replans) or "—"
        prow.append(
            [
                d.popup,
                f"{d.appears_s:g}",
                "yes" if d.moving else "no",
                "—" if d.detected_s is None else f"{d.detected_s:.1f}",
                d.detected_by or "—",
                "—" if d.distance_at_detection_m is None else f"{d.distance_at_detection_m:.1f}",
                d.handled_by,
                detour,
                "—" if d.min_clearance_m is None else f"{d.min_clearance_m:.2f}",
                d.closest_uav or "—",
                str(d.intrusions),
            ]
        )
    header = (
        "pop-up",
        "appears (s)",
        "moving",
        "sensed at (s)",
        "by",
        "range when sensed (m)",
        "reaction",
        "detour",
        "min clearance (m)",
        "closest UAV",
        "intrusions",
    )
    rng = sc.sim.sensor_range_m if sc is not None else None
    text = [
        f"## {run.spec.title} ({run.spec.paper_ref})",
        "",
        f"Scenario `{run.scenario_file.name}`, seed {tr.seed}; run directory "
        f"[`{run.spec.key}/`]({run.spec.key}/) "
        f"([report]({_rel(run, 'report.html', root)})).",
        "",
        _md_table(("quantity", "paper", "uavfleet", "comparison"), rows),
        "Each pop-up: when it appeared and was first sensed, by which UAV and from how far, how "
        "the fleet reacted, the length each replan added over the rest of the path it replaced, "
        "and the closest any UAV came to the pop-up's polygon (at its position at the time).",
        "",
        _md_table(header, prow),
        f"![Fig. 10: pop-up detours]({_rel(run, 'detours.png', root)})",
        "",
        "Stars: where each pop-up was first sensed (the UAV's position; the dotted line runs "
        "to the pop-up). Grey dashed: the path a replan abandoned; dotted in the UAV's "
        "colour: the path that replaced it.",
        "",
    ]
    notes = [
        (
            "**Pop-ups.** The paper shows Fig. 10 without numbers, so the rows above have "
            "nothing to compare with but the picture: no intrusion and every task done. Our "
            "threat shapes and times are our own. A UAV senses a pop-up within "
            f"{f'{rng:g} m' if rng is not None else 'its sensor range'} in every direction "
            "(the paper does not say how its UAVs sense a pop-up); a static pop-up "
            "joins the planner's map and every UAV whose remaining path crosses its margin "
            "replans, while a moving one is left to the potential-field avoidance layer "
            "(paper §6). A pop-up that no remaining path crosses needs no replan, which is why "
            f"{len(sensed) - sum(1 for d in sensed if d.replans)} of the {len(sensed)} sensed "
            "pop-ups caused none."
        ),
    ]
    return ("\n".join(text), notes)


def _planning_md(cmp: PlannerComparison, root: Path) -> tuple[str, list[str]]:
    """The path-planning section: the paper's Algorithm 1 against the exact planner."""
    rows = [
        [
            r.map,
            str(r.obstacles),
            str(r.queries),
            str(r.detours),
            str(r.longer),
            f"{r.median_ratio:.4f}",
            f"{r.max_ratio:.4f}",
            f"{r.paper_ms:.2f}",
            f"{r.exact_ms:.2f}",
            f"{r.time_ratio:.2f}",
            str(r.fallbacks),
        ]
        for r in cmp.rows
    ]
    gap = 100 * (cmp.fig3_paper_m / cmp.fig3_exact_m - 1) if cmp.fig3_exact_m > 0 else 0.0
    text = [
        "## Path planning (§4, Algorithm 1, Fig. 3)",
        "",
        "The same start/goal pairs (both ends free; the table counts only the *detours*, "
        "pairs whose straight line is blocked) through the paper's Algorithm 1 as printed "
        "(`planning.algorithm: paper`) and through uavfleet's exact planner "
        "(`intersection`, the default). Length ratio: the paper's path over the shortest "
        "one; times: median compute per query, measured in this run.",
        "",
        _md_table(
            (
                "map",
                "obstacles",
                "pairs",
                "detours",
                "paper longer",
                "length ratio, median",
                "length ratio, max",
                "paper median (ms)",
                "exact median (ms)",
                "time ratio paper/exact",
                "dead ends (exact fallback)",
            ),
            rows,
        ),
    ]
    if cmp.figure is not None:
        rel = Path(os.path.relpath(cmp.figure, root)).as_posix()
        text += [
            f"![Fig. 3: candidate paths and the chosen path]({rel})",
            "",
        ]
    text += [
        f"Fig. 3 redrawn on the paper simulation's map, from {FIG3_START} to {FIG3_GOAL}: "
        f"the paper's procedure put {cmp.fig3_candidates} candidate segments in its open "
        f"list and expanded {cmp.fig3_expanded} waypoints for a {cmp.fig3_paper_m:.2f} m "
        f"path; the exact planner closed {cmp.fig3_closed} corners for {cmp.fig3_exact_m:.2f} m "
        f"({gap:.1f} % shorter than the paper's).",
        "",
    ]
    notes = [
        (
            "**Path planning.** The paper's waypoints are the two ends of the obstacle edge "
            'the line to the goal crosses first (its "boundary point[s] of [the] detected '
            'edge"), searched by A* with Eqs. 3-4; its paths therefore pass the front '
            "corners of each obstacle, and walk round rounded margins corner by corner, where "
            "the shortest path runs straight to a tangent corner. Where Algorithm 1 is silent "
            "we read it so that every path stays admissible: a candidate hidden behind another "
            "obstacle is replaced by the ends of the edge that hides it, an expanded waypoint "
            "is never expanded again (no cycles), and a dead end would be answered by the "
            'exact planner (counted above). The paper claims A* over these nodes finds "the '
            'globally optimal path"; over its own nodes it does, but those nodes do not '
            "always contain the shortest path, which is the length gap in the table."
        ),
    ]
    return ("\n".join(text), notes)
