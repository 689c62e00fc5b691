"""The flight tests' sections of ``paper.md`` (§8): Table 2 with the no-fly zone (Figs. 8-9)
and the pop-up detours (Fig. 10)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from uavfleet.reproduce.constants import PAPER
from uavfleet.reproduce.facts import (
    assignment_facts,
    handovers,
    table2,
    tasks_completed_by,
)
from uavfleet.reproduce.runs import ScenarioRun
from uavfleet.reproduce.text import _ids, _m, _md_table, _ms, _rel, _same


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
    f = assignment_facts(tr)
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
