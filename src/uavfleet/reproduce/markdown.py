"""``paper.md``: the document that sets uavfleet's numbers beside the paper's."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from uavfleet import __version__
from uavfleet.reproduce.constants import FLIGHT_NOFLY, FLIGHT_POPUPS, SIMULATION
from uavfleet.reproduce.mavlink_flight import MavlinkFlight
from uavfleet.reproduce.planners import PlannerComparison
from uavfleet.reproduce.runs import ScenarioRun, prepare_out
from uavfleet.reproduce.section_flights import _nofly_md, _popups_md
from uavfleet.reproduce.section_mavlink import _mavlink_md
from uavfleet.reproduce.section_planning import _planning_md
from uavfleet.reproduce.section_simulation import _simulation_md
from uavfleet.reproduce.text import _rel


def render_paper_md(
    runs: Sequence[ScenarioRun],
    root: str | os.PathLike[str],
    planning: PlannerComparison | None = None,
    mavlink: MavlinkFlight | None = None,
) -> str:
    """The text of ``paper.md`` for ``runs`` and, when given, the path-planning
    comparison ``planning`` and the pop-up flight over MAVLink ``mavlink`` (links
    relative to ``root``)."""
    base = Path(root)
    parts = [
        "# uavfleet beside the paper",
        "",
        "Moon, Oh and Shim, *An Integral Framework of Task Assignment and Path Planning for "
        "Multiple Unmanned Aerial Vehicles in Dynamic Environments*: its simulation (§7) and "
        "its two flight experiments (§8) rerun with uavfleet "
        f"{__version__} by `uavfleet reproduce`.",
        "",
        "Every uavfleet number below is computed from the run directories beside this file. "
        "Measured compute times (ms) change from run to run; everything else is the same for "
        "the same scenarios and seeds. *comparison*: *same* when our value equals the "
        "paper's, *differs* otherwise (explained at the end), *—* when the paper gives no "
        "number.",
        "",
    ]
    parts += ["| scenario | paper | run | report |", "|---|---|---|---|"]
    for r in runs:
        parts.append(
            f"| {r.spec.title} | {r.spec.paper_ref} | [`{r.spec.key}/`]({r.spec.key}/) | "
            f"[report.html]({_rel(r, 'report.html', base)}) |"
        )
    parts.append("")
    notes: list[str] = []
    for r in runs:
        if r.spec.key == SIMULATION:
            body, n = _simulation_md(r, base)
        elif r.spec.key == FLIGHT_NOFLY:
            body, n = _nofly_md(r, base)
        else:
            body, n = _popups_md(r, base)
        parts.append(body)
        notes += n
    if mavlink is not None:
        simulated = next((r for r in runs if r.spec.key == FLIGHT_POPUPS), None)
        body, n = _mavlink_md(mavlink, simulated, base)
        parts.append(body)
        notes += n
    if planning is not None:
        body, n = _planning_md(planning, base)
        parts.append(body)
        notes += n
    parts += ["## Why the numbers differ", ""]
    general = [
        "**Obstacles and task points.** The paper draws its obstacles and task points but "
        "does not publish them; our scenarios place their own, of similar number, size and "
        "spread. Everything that depends on the layout (which UAV takes which task, the order, "
        "the mission time, the swaps) can only agree in kind, not in detail.",
        "**Margins.** We inflate obstacles by the margin and merge overlapping margins "
        "(buffer and union), so paths never squeeze between two obstacles whose margins "
        "touch; the paper does not say how it treats overlapping margins.",
        "**Kinematics.** Our UAVs are simulated fixed-wing aircraft: constant airspeed, a "
        "bounded turn rate, and a loiter circle when they have no task (as the paper's "
        "aircraft loiter before their first task). The paper's simulation used “simple "
        "kinematic equations” and its flight tests real aircraft outdoors, commanded over "
        "radio modems; the speeds and field sizes in our scenarios are our choice, so mission "
        "times differ.",
        "**Machine.** Compute times are measured on this machine with this Python "
        "implementation; the paper's come from its own hardware and code, so only orders of "
        "magnitude and the ratio to the iteration time compare.",
    ]
    parts += [f"- {p}" for p in [*notes, *general]]
    parts.append("")
    return "\n".join(parts)


def write_paper_md(
    out: str | os.PathLike[str],
    runs: Sequence[ScenarioRun],
    planning: PlannerComparison | None = None,
    mavlink: MavlinkFlight | None = None,
) -> Path:
    """Write ``out/paper.md`` for ``runs`` (and ``planning``, ``mavlink``) and return its
    path."""
    root = prepare_out(out)
    path = root / "paper.md"
    tmp = path.with_name(".paper.md.partial")
    try:
        tmp.write_text(render_paper_md(runs, root, planning, mavlink), encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
