"""Run directories written before the event and summary names were made assigner-neutral
(``NegotiationHeld``, ``TaskAssigned.negotiation``, ``negotiations``, ``negotiation_ms``)
still read, report and animate, in today's names.

``tests/data/run_old_names`` was written by ``write_run(synthetic_trace(dt_s=2.0), ...)``
with the old names; today's code writes the same run with the new ones.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from uavfleet.cli import run
from uavfleet.sim import events as ev
from uavfleet.sim.trace import TraceEvent, read_run, write_run
from uavfleet.viz.assignment_table import assignment_table
from uavfleet.viz.report import SECTIONS, report_sections
from uavfleet.viz.synthetic import synthetic_trace

OLD_RUN = Path(__file__).resolve().parent / "data" / "run_old_names"
OLD_WORDS = ("NegotiationHeld", '"negotiation"', '"negotiations"', '"negotiation_ms"')


def test_the_fixture_really_has_the_old_names():
    text = (OLD_RUN / "events.jsonl").read_text(encoding="utf-8")
    text += (OLD_RUN / "summary.json").read_text(encoding="utf-8")
    for w in OLD_WORDS:
        assert w in text, w
    assert "AssignmentHeld" not in text and '"assignments"' not in text


def test_today_writes_the_new_names(tmp_path: Path):
    write_run(synthetic_trace(dt_s=2.0), tmp_path)
    text = (tmp_path / "events.jsonl").read_text(encoding="utf-8")
    text += (tmp_path / "summary.json").read_text(encoding="utf-8")
    for w in OLD_WORDS:
        assert w not in text, w
    assert "AssignmentHeld" in text and '"assignments"' in text and '"assignment_ms"' in text


def test_an_old_run_reads_as_the_same_run_in_new_names(tmp_path: Path):
    old = read_run(OLD_RUN)
    write_run(synthetic_trace(dt_s=2.0), tmp_path)
    new = read_run(tmp_path)
    assert [(e.t_s, e.type, dict(e.data)) for e in old.events] == [
        (e.t_s, e.type, dict(e.data)) for e in new.events
    ]
    assert old.summary == new.summary
    assert list(old.summary) == list(new.summary)  # key order kept
    assert old.fingerprint() == new.fingerprint()
    held = [e for e in old.events if e.type == ev.ASSIGNMENT_HELD]
    assert len(held) == old.summary["assignments"] > 0
    assigned = [e for e in old.events if e.type == ev.TASK_ASSIGNED]
    assert assigned and all(
        "assignment" in e.data and "negotiation" not in e.data for e in assigned
    )
    assert len(assignment_table(old).rows) == len(held)


def test_report_and_animate_of_an_old_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    d = tmp_path / "old"
    shutil.copytree(OLD_RUN, d)
    assert run(["report", str(d), "--quiet"]) == 0
    page = (d / "report.html").read_text(encoding="utf-8")
    assert report_sections(page) == list(SECTIONS)
    n = json.loads((OLD_RUN / "summary.json").read_text(encoding="utf-8"))["negotiations"]
    assert f"({n} steps)" in page  # the assignment table found every old event
    gif = tmp_path / "a.gif"
    assert run(["animate", str(d), "--out", str(gif), "--max-frames", "2"]) == 0
    with Image.open(gif) as im:
        assert im.n_frames == 2
    capsys.readouterr()


_NAMES = st.sampled_from(["negotiation", "assignment", "k", "uav", "task", "cost_m"])


@given(
    type_=st.sampled_from(["NegotiationHeld", "AssignmentHeld", "TaskAssigned", "PathPlanned"]),
    keys=st.lists(_NAMES, unique=True, max_size=5),
)
def test_upgrade_maps_only_the_old_names(type_: str, keys: list[str]):
    data = {k: i for i, k in enumerate(keys)}
    e = TraceEvent.from_json({"t_s": 1.0, "type": type_, **data})
    assert e.type == ("AssignmentHeld" if type_ == "NegotiationHeld" else type_)
    if e.type == ev.TASK_ASSIGNED and "negotiation" in data:
        # the old field under its new name, unless the new name was already there
        assert "negotiation" not in e.data
        want = data["assignment"] if "assignment" in data else data["negotiation"]
        assert e.data["assignment"] == want
        assert len(e.data) == len(data) - ("assignment" in data)
    else:
        assert dict(e.data) == data and list(e.data) == keys


def test_upgrade_summary_keeps_order_and_values():
    old = {"seed": 1, "negotiations": 3, "negotiation_ms": {"max": 1.0}, "wall_s": 0.1}
    new = ev.upgrade_summary(old)
    assert list(new) == ["seed", "assignments", "assignment_ms", "wall_s"]
    assert list(new.values()) == list(old.values())
    assert ev.upgrade_summary(new) == new
