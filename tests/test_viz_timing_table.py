"""Timing chart (Fig. 6) and assignment table (Table 2)."""

from __future__ import annotations

from dataclasses import replace
from html.parser import HTMLParser

import numpy as np
import pytest
from PIL import Image

from uavfleet.sim import events as ev
from uavfleet.sim.trace import TraceEvent
from uavfleet.viz._common import TraceView
from uavfleet.viz.assignment_table import (
    FINISH,
    LOST,
    UNASSIGNED,
    assignment_rows,
    assignment_table,
)
from uavfleet.viz.pixels import near_colour, pixel_of, render_rgb
from uavfleet.viz.synthetic import synthetic_trace
from uavfleet.viz.timing import ASSIGNMENT_COLOUR, EVENT_STYLES, save_timing_png, timing_figure


@pytest.fixture(scope="module")
def trace():
    return synthetic_trace()


def test_timing_png_size_and_content(trace, tmp_path):
    out = save_timing_png(trace, tmp_path / "timing.png")
    with Image.open(out) as im:
        assert im.size == (1200, 800)
        img = np.asarray(im.convert("RGB")).astype(int)
    assert (img.min(axis=-1) < 235).mean() > 0.01


def test_timing_golden_peaks_and_event_lines(trace):
    fig = timing_figure(trace)
    ax_n, ax_p = fig.axes[0], fig.axes[1]
    img = render_rgb(fig)
    h = img.shape[0]
    negs = list(trace.events_of(ev.ASSIGNMENT_HELD))
    assert len(negs) == 9
    for e in negs:
        t, m = e.t_s, float(e.data["compute_ms"])
        # the marker sits at (t, compute_ms); the stem runs down to zero below it
        assert near_colour(img, *pixel_of(ax_n, t, m, h), ASSIGNMENT_COLOUR, tol=30, radius=1)
        assert near_colour(img, *pixel_of(ax_n, t, m * 0.5, h), ASSIGNMENT_COLOUR, radius=1)
    # no peak where nothing was negotiated
    assert not near_colour(img, *pixel_of(ax_n, 15.0, 0.9, h), ASSIGNMENT_COLOUR, radius=2)
    # the pop-up at 30 s and the loss at 55 s are marked on both panels
    for t, etype in ((30.0, ev.OBSTACLE_APPEARED), (55.0, ev.UAV_LOST)):
        colour = EVENT_STYLES[etype][0]
        for ax in (ax_n, ax_p):
            lo, hi = ax.get_ylim()
            ys = np.linspace(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo), 30)
            hits = [near_colour(img, *pixel_of(ax, t, y, h), colour, tol=60, radius=1) for y in ys]
            assert np.mean(hits) > 0.3, (etype, ax.get_ylabel())
    # planning times in the planning UAV's colour
    view = TraceView(trace)
    for e in trace.events_of(ev.PATH_PLANNED):
        colour = view.colours[e.data["uav"]]
        rc = pixel_of(ax_p, e.t_s, float(e.data["compute_ms"]), h)
        assert near_colour(img, *rc, colour, tol=40, radius=1)


def test_timing_without_events_still_draws(trace):
    bare = replace(trace, events=())
    fig = timing_figure(bare)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "no assignments" in texts and "no plans recorded" in texts


# -- Table 2 -------------------------------------------------------------------------------


def test_table_of_the_synthetic_history(trace):
    table = assignment_table(trace)
    assert table.uavs == ("uav1", "uav2", "uav3")
    cells = [r.cells for r in table.rows]
    assert cells == [
        ("t1", "t4", "t7"),
        ("t2", "t4", "t7"),
        ("t2", "t5", "t7"),
        ("t2", "t5", "t8"),
        ("t3", "t5", "t8"),
        ("t3", "t5", LOST),  # uav3 lost at 55 s holding t8: t8 stays open
        ("t3", "t6", LOST),
        (UNASSIGNED, "t6", LOST),  # uav1 idle while t8 is still open
        (UNASSIGNED, UNASSIGNED, LOST),
    ]
    assert [r.step for r in table.rows] == list(range(1, 10))
    assert [r.trigger for r in table.rows][:2] == ["mission_start", "task_completed"]
    rows = assignment_rows(trace)
    assert rows[0] == ["Step", "t (s)", "trigger", "uav1", "uav2", "uav3"]
    assert rows[1] == ["Step 1", "0.0", "mission_start", "t1", "t4", "t7"]


def test_finish_when_nothing_is_left():
    # no loss: every task gets done, idle UAVs are "Finish"
    tr = synthetic_trace(lost={})
    last = assignment_table(tr).rows
    assert last[-1].cells == (FINISH, FINISH, FINISH)
    # uav3 finishes t8 at ~71 s while the others still fly: it alone is Finish
    mid = next(r for r in last if r.cells[2] == FINISH)
    assert mid.cells == ("t3", "t6", FINISH)


def test_paper_table2_reads_as_in_the_paper(trace):
    """The flight test's history (paper Table 2): three UAVs, six tasks; UAV 2 never gets to
    complete one. Built as events; the table must read as the paper's."""
    steps = [
        ({"uav1": "1", "uav2": "5", "uav3": "3"}, None),
        ({"uav1": "3", "uav2": "6", "uav3": "5"}, ("uav1", "1")),
        ({"uav1": "6", "uav2": "4", "uav3": "3"}, ("uav3", "5")),
        ({"uav1": "6", "uav2": "4", "uav3": "2"}, ("uav3", "3")),
        ({"uav1": "2", "uav2": None, "uav3": "4"}, ("uav1", "6")),
        ({"uav1": "2", "uav2": None, "uav3": None}, ("uav3", "4")),
    ]
    events = [TraceEvent(0.0, ev.MISSION_STARTED, {"tasks": ["1", "2", "3", "4", "5", "6"]})]
    for k, (assignment, done) in enumerate(steps, start=1):
        t = 10.0 * k
        if done is not None:
            events.append(TraceEvent(t, ev.TASK_COMPLETED, {"uav": done[0], "task": done[1]}))
        events.append(
            TraceEvent(t, ev.ASSIGNMENT_HELD, {"k": k, "trigger": "x", "assignment": assignment})
        )
    tr = replace(trace, scenario=None, events=tuple(events))
    cells = [r.cells for r in assignment_table(tr).rows]
    assert cells == [
        ("1", "5", "3"),
        ("3", "6", "5"),
        ("6", "4", "3"),
        ("6", "4", "2"),
        ("2", FINISH, "4"),
        ("2", FINISH, FINISH),
    ]
    # had task 4 still been open and unassigned at step 6, uav3 would be idle, not finished
    events2 = [e for e in events if not (e.type == ev.TASK_COMPLETED and e.data["task"] == "4")]
    cells2 = [r.cells for r in assignment_table(replace(tr, events=tuple(events2))).rows]
    assert cells2[-1] == ("2", UNASSIGNED, UNASSIGNED)


def test_markdown_and_html(trace):
    table = assignment_table(trace)
    md = table.to_markdown()
    lines = md.strip().splitlines()
    assert lines[0] == "| Step | t (s) | trigger | uav1 | uav2 | uav3 |"
    assert lines[1] == "|---|---|---|---|---|---|"
    assert lines[2] == "| Step 1 | 0.0 | mission_start | t1 | t4 | t7 |"
    assert len(lines) == 2 + len(table.rows)

    class Cells(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[list[str]] = []
            self.classes: list[str] = []
            self._in = False

        def handle_starttag(self, tag, attrs):
            if tag == "tr":
                self.rows.append([])
            if tag in ("td", "th"):
                self._in = True
                self.rows[-1].append("")
                cls = dict(attrs).get("class")
                if cls:
                    self.classes.append(cls)

        def handle_endtag(self, tag):
            if tag in ("td", "th"):
                self._in = False

        def handle_data(self, data):
            if self._in:
                self.rows[-1][-1] += data

    p = Cells()
    p.feed(table.to_html())
    assert p.rows == table.as_rows()
    assert p.classes.count("lost") == 4 and p.classes.count("unassigned") == 3


def test_html_escapes_ids():
    tr = synthetic_trace()
    evs = [
        TraceEvent(e.t_s, e.type, {**e.data, "trigger": "<script>"})
        if e.type == ev.ASSIGNMENT_HELD
        else e
        for e in tr.events
    ]
    html = assignment_table(replace(tr, events=tuple(evs))).to_html()
    assert "<script>" not in html and "&lt;script&gt;" in html
