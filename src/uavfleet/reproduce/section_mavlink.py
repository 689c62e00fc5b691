"""The section of ``paper.md`` on the pop-up flight flown over MAVLink (Fig. 10 through the
ground station and simulated autopilots), beside the same scenario in the simulator."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from uavfleet.reproduce.mavlink_flight import MavlinkFlight
from uavfleet.reproduce.runs import ScenarioRun
from uavfleet.reproduce.text import _m, _md_table


def _summary_cells(s: Mapping[str, Any], met: str, margin: float | None) -> list[str]:
    return [
        f"{s.get('tasks_completed')} of {s.get('tasks_total')}",
        met,
        f"{_m(s.get('min_obstacle_clearance_m'))} (margin {_m(margin)})",
        str(s.get("margin_breaches")),
        str(s.get("obstacle_intrusions")),
        f"{s.get('makespan_s')} s",
    ]


def _mavlink_md(
    flight: MavlinkFlight, simulated: ScenarioRun | None, root: Path
) -> tuple[str, list[str]]:
    """The section's Markdown and its notes for "Why the numbers differ"."""
    s = flight.summary
    sc = flight.trace.scenario
    margin = sc.margin_m if sc is not None else None
    gs = s.get("ground_station") or {}
    clock = gs.get("clock") or {}
    links: Mapping[str, Mapping[str, Any]] = gs.get("links") or {}
    met = flight.popups_met()
    quantities = [
        "tasks done",
        "pop-ups met (sensed by a UAV)",
        "minimum clearance to any obstacle",
        "margin breaches",
        "obstacle intrusions",
        "mission time",
    ]
    ours = _summary_cells(s, f"{len(met)} of {flight.popups_total()}", margin)
    header: Sequence[str] = ("quantity", "over MAVLink")
    if simulated is not None:
        from uavfleet.viz.detours import popup_detours

        dets = popup_detours(simulated.trace)
        sensed = sum(1 for d in dets if d.detected_s is not None)
        sim_cells = _summary_cells(simulated.trace.summary, f"{sensed} of {len(dets)}", margin)
        rows = [[q, a, b] for q, a, b in zip(quantities, ours, sim_cells, strict=True)]
        header = ("quantity", "over MAVLink", "simulated (above)")
    else:
        rows = [[q, a] for q, a in zip(quantities, ours, strict=True)]
    pad = [""] if simulated is not None else []
    lag = clock.get("worst_lag_s")
    rows += [
        [
            "ground-station lag behind the vehicles, worst",
            "—" if lag is None else f"{lag:.2f} s at t = {clock.get('worst_lag_at_s')} s",
            *pad,
        ],
        [
            "late ticks (their work skipped, mission time kept)",
            f"{clock.get('late_ticks')} ({clock.get('skipped_ticks')} skipped)",
            *pad,
        ],
        ["lag at the end", f"{clock.get('final_lag_s')} s", *pad],
        [
            "go-to commands sent (of which detours)",
            ", ".join(
                f"{u} {lk.get('commands_sent')} ({lk.get('detours_sent')})"
                for u, lk in links.items()
            )
            or "—",
            *pad,
        ],
        [
            "wall time",
            f"{flight.wall_s:.0f} s at {flight.rate:g}x real time",
            *pad,
        ],
    ]
    rel = Path(os.path.relpath(flight.run_dir, root)).as_posix()
    logs = Path(os.path.relpath(flight.log.parent, root)).as_posix()
    text = [
        "## The pop-up flight over MAVLink (§8, Fig. 10)",
        "",
        "The same scenario flown as the README walks through it: one `uavfleet sim-vehicle` "
        "process per UAV (a simulated fixed-wing autopilot in guided mode) and one "
        "`uavfleet ground-station` process, MAVLink 2 on loopback UDP, at "
        f"`--rate {flight.rate:g}` (mission time {flight.rate:g}x the clock). The pop-ups "
        "reach the avoider as the UAVs sense them and its detours go to the autopilots as "
        f"go-to commands. Run directory [`{rel}/`]({rel}/), the processes' logs in "
        f"[`{logs}/`]({logs}/).",
        "",
        _md_table(header, rows),
    ]
    notes = [
        "**The MAVLink flight.** It runs against the wall clock, so its numbers vary from "
        "run to run with the machine's load: when a tick's work is late the ground station "
        "skips it rather than stretch mission time (the lag rows), and the vehicles fly on "
        "their last command meanwhile, which is where its clearance can fall below the "
        "simulator's. The vehicles' telemetry arrives at its own rate and the commands are "
        "go-to points, not the simulator's heading commands, so the tracks and the mission "
        "time differ from the simulated run's."
    ]
    return ("\n".join(text), notes)
