"""The assignment history, one row per assignment step, like the paper's Table 2.

Each ``AssignmentHeld`` event of a trace becomes a step; each UAV a column. A cell holds
the task the UAV was given at that step, ``Finish`` when it got none because every open
task went to another UAV (nothing left for it, as in the paper), ``—`` when it got none
although some open task stayed unassigned (it could not or should not take one), and
``lost`` once the UAV was lost. Times are mission seconds.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace

FINISH = "Finish"
UNASSIGNED = "—"
LOST = "lost"


@dataclass(frozen=True)
class AssignmentRow:
    """One assignment step: its number, time (s), trigger and one cell per UAV."""

    step: int
    t_s: float
    trigger: str
    cells: tuple[str, ...]


@dataclass(frozen=True)
class AssignmentTable:
    """Steps × UAVs. ``uavs`` are the column ids (the trace's, sorted)."""

    uavs: tuple[str, ...]
    rows: tuple[AssignmentRow, ...]

    @property
    def header(self) -> tuple[str, ...]:
        return ("Step", "t (s)", "trigger", *self.uavs)

    def as_rows(self) -> list[list[str]]:
        """The table as lists of strings, the header first."""
        out = [list(self.header)]
        for r in self.rows:
            out.append([f"Step {r.step}", f"{r.t_s:.1f}", r.trigger, *r.cells])
        return out

    def to_markdown(self) -> str:
        """A GitHub-flavoured Markdown table (``|`` in cells escaped)."""
        rows = [[c.replace("|", "\\|") for c in row] for row in self.as_rows()]
        head, body = rows[0], rows[1:]
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        return "\n".join(lines) + "\n"

    def to_html(self, table_id: str = "assignment-table") -> str:
        """An HTML ``<table>``; Finish / unassigned / lost cells carry a CSS class."""
        esc = html.escape
        parts = [f'<table id="{esc(table_id)}" class="assignment">', "<thead><tr>"]
        parts += [f"<th>{esc(h)}</th>" for h in self.header]
        parts.append("</tr></thead><tbody>")
        for r in self.rows:
            parts.append("<tr>")
            parts.append(f"<th>Step {r.step}</th><td>{r.t_s:.1f}</td><td>{esc(r.trigger)}</td>")
            for c in r.cells:
                cls = {FINISH: "finish", UNASSIGNED: "unassigned", LOST: "lost"}.get(c, "task")
                parts.append(f'<td class="{cls}">{esc(c)}</td>')
            parts.append("</tr>")
        parts.append("</tbody></table>")
        return "".join(parts)


def _known_tasks(trace: Trace) -> list[tuple[str, float]]:
    """(task id, time it became known (s)) for the scenario's and the added tasks."""
    out: dict[str, float] = {}
    if trace.scenario is not None:
        for t in trace.scenario.tasks:
            out[t.id] = float("-inf")
    for e in trace.events:
        if e.type == ev.MISSION_STARTED:
            for tid in e.data.get("tasks") or []:
                out.setdefault(str(tid), float("-inf"))
        elif e.type == ev.TASK_ADDED:
            out.setdefault(str(e.data.get("task")), e.t_s)
    return list(out.items())


def assignment_table(trace: Trace) -> AssignmentTable:
    """The assignment history of ``trace`` (one row per ``AssignmentHeld``, in order)."""
    uavs = tuple(trace.uav_ids)
    known = _known_tasks(trace)
    completed: dict[str, float] = {}
    given_up: dict[str, float] = {}
    lost: dict[str, float] = {}
    for e in trace.events:
        if e.type == ev.TASK_COMPLETED:
            completed.setdefault(str(e.data.get("task")), e.t_s)
        elif e.type == ev.TASK_UNREACHABLE and e.data.get("uav") is None:
            given_up.setdefault(str(e.data.get("task")), e.t_s)
        elif e.type == ev.UAV_LOST:
            lost.setdefault(str(e.data.get("uav")), e.t_s)
    rows: list[AssignmentRow] = []
    steps = [e for e in trace.events if e.type == ev.ASSIGNMENT_HELD]
    for step, e in enumerate(steps, start=1):
        t = e.t_s
        raw: Mapping[str, Any] = e.data.get("assignment") or {}
        assignment = {str(u): (None if v is None else str(v)) for u, v in raw.items()}
        held = {v for v in assignment.values() if v is not None}
        open_tasks = {
            tid
            for tid, since in known
            if since <= t
            and not (tid in completed and completed[tid] <= t)
            and not (tid in given_up and given_up[tid] <= t)
        }
        left_over = bool(open_tasks - held)
        cells: list[str] = []
        for u in uavs:
            if u in lost and lost[u] <= t and assignment.get(u) is None:
                cells.append(LOST)
            elif assignment.get(u) is not None:
                cells.append(str(assignment[u]))
            else:
                cells.append(UNASSIGNED if left_over else FINISH)
        step_no = int(e.data.get("k", step))
        rows.append(AssignmentRow(step_no, t, str(e.data.get("trigger", "")), tuple(cells)))
    return AssignmentTable(uavs, tuple(rows))


def assignment_rows(trace: Trace) -> list[list[str]]:
    """The assignment history as lists of strings, the header first."""
    return assignment_table(trace).as_rows()


def assignment_markdown(trace: Trace) -> str:
    return assignment_table(trace).to_markdown()


def assignment_html(trace: Trace) -> str:
    return assignment_table(trace).to_html()


def cells_only(table: AssignmentTable) -> Sequence[tuple[str, ...]]:
    """Just the UAV cells of every step, for comparing with a paper table."""
    return [r.cells for r in table.rows]
