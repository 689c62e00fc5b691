"""`uavfleet reproduce`: the three paper scenarios rerun once (module fixture), then every
file checked, and every number of paper.md parsed back and compared with what the run
directories hold (read back from disk, recomputed here by plain loops where it matters)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from shapely.geometry import Point, Polygon

from uavfleet import reproduce as rp
from uavfleet.cli import run
from uavfleet.errors import InputError
from uavfleet.sim.trace import Trace, TraceEvent, read_run
from uavfleet.viz.pixels import near_colour, pixel_of, render_rgb

pytest.importorskip("matplotlib")

COMMON = ("trajectory.csv", "events.jsonl", "summary.json", "scenario.yaml")
PICTURES = ("mission.png", "timing.png")
OWN = {
    rp.SIMULATION: ("snapshots.png",),
    rp.FLIGHT_NOFLY: ("table2.md",),
    rp.FLIGHT_POPUPS: ("detours.png",),
}


@pytest.fixture(scope="module")
def repro(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    seen: dict[str, list[tuple[float, str]]] = {}

    def progress(key: str, frac: float, stage: str) -> None:
        seen.setdefault(key, []).append((frac, stage))

    result = rp.reproduce(out, progress=progress)
    return result, seen


@pytest.fixture(scope="module")
def paper_md(repro) -> str:
    return repro[0].paper_md.read_text(encoding="utf-8")


def _events(run_dir: Path) -> list[dict]:
    lines = (run_dir / "events.jsonl").read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def _summary(run_dir: Path) -> dict:
    return json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))


def _section(md: str, title_start: str) -> str:
    """The text of the ``## `` section whose title starts with ``title_start``."""
    parts = re.split(r"^## ", md, flags=re.M)
    for p in parts:
        if p.startswith(title_start):
            return p
    raise AssertionError(f"no section {title_start!r}")


def _tables(text: str) -> list[list[list[str]]]:
    """Every Markdown table of ``text`` as rows of cells (the header first, no rule row)."""
    tables: list[list[list[str]]] = []
    cur: list[list[str]] = []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            if all(re.fullmatch(r"-+", c) for c in cells):
                continue
            cur.append(cells)
        elif cur:
            tables.append(cur)
            cur = []
    return tables


def _table_with(text: str, first_header: str, *also: str) -> list[list[str]]:
    for t in _tables(text):
        if t[0][0] == first_header and all(h in t[0] for h in also):
            return t
    raise AssertionError(f"no table with header {first_header!r} {also}")


def _kv(table: list[list[str]]) -> dict[str, dict[str, str]]:
    head = table[0]
    return {r[0]: dict(zip(head, r, strict=True)) for r in table[1:]}


def _is_blank(path: Path) -> bool:
    with Image.open(path) as im:
        a = np.asarray(im.convert("RGB"), dtype=np.int64)
    ink = (a < 235).any(axis=-1).mean()
    packed = (a[..., 0] << 16) | (a[..., 1] << 8) | a[..., 2]
    colours = len(np.unique(packed))
    return bool(ink < 0.02 or colours < 8)


# -- the files ----------------------------------------------------------------------------


def test_every_file_exists_and_is_not_trivial(repro):
    result, _ = repro
    assert [r.spec.key for r in result.runs] == list(rp.SCENARIO_KEYS)
    for r in result.runs:
        assert r.run_dir == result.out / r.spec.key
        for name in (*COMMON, *PICTURES, "report.html", *OWN[r.spec.key]):
            p = r.run_dir / name
            assert p.is_file(), p
            assert r.files[name] == p
            assert p.stat().st_size > 300, p
        rows = (r.run_dir / "trajectory.csv").read_text().splitlines()
        assert len(rows) > 100
        page = (r.run_dir / "report.html").read_text(encoding="utf-8")
        assert page.count("data:image/png;base64,") >= 3  # map, snapshots, timing
    assert result.paper_md == result.out / "paper.md"
    assert result.paper_md.stat().st_size > 3000
    fig3 = result.out / "planning" / "candidates.png"
    assert result.planning is not None and result.planning.figure == fig3
    assert fig3.is_file() and not _is_blank(fig3)


def test_pictures_have_their_size_and_are_not_blank(repro):
    result, _ = repro
    for r in result.runs:
        for name in (*PICTURES, *[n for n in OWN[r.spec.key] if n.endswith(".png")]):
            p = r.run_dir / name
            with Image.open(p) as im:
                assert im.format == "PNG"
                w, h = im.size
            assert w >= 800 and h >= 600, (p, im.size)
            assert not _is_blank(p), p
    with Image.open(result.out / rp.SIMULATION / "snapshots.png") as im:
        assert im.size == (2 * 700 + 160, 2 * 560)


def test_progress_is_monotone_and_reaches_the_end(repro):
    _, seen = repro
    assert set(seen) == set(rp.SCENARIO_KEYS)
    for key, steps in seen.items():
        fracs = [f for f, _ in steps]
        assert fracs == sorted(fracs), key
        assert fracs[-1] == 1.0 and 0.0 <= fracs[0] < 0.5
        assert {"simulating", "report"} <= {s for _, s in steps}
    # the simulation's share is measured in tasks done (0.55 of the scenario's work
    # without an animation), not in mission time against t_max_s
    for key, steps in seen.items():
        total = _summary(repro[0].out / key)["tasks_total"]
        sim = {round(f, 9) for f, s in steps if s == "simulating"}
        assert sim <= {round(0.55 * k / total, 9) for k in range(total + 1)}, (key, sim)
        assert len(sim) > 1


def test_paper_md_links_only_relative_files_that_exist(repro, paper_md):
    result, _ = repro
    links = re.findall(r"\]\(([^)]+)\)", paper_md)
    assert len(links) >= 12
    for link in links:
        assert not link.startswith("/") and "://" not in link, link
        assert (result.out / link).exists(), link
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", paper_md)
    assert {Path(i).name for i in images} >= {
        "snapshots.png",
        "timing.png",
        "mission.png",
        "detours.png",
        "candidates.png",
    }
    assert str(result.out) not in paper_md
    # nothing said about code the project has no source for
    assert "authors' code" not in paper_md


# -- the simulation: negotiations, compute time, tasks per UAV ---------------------------


def test_simulation_numbers_are_the_runs(repro, paper_md):
    result, _ = repro
    d = result.out / rp.SIMULATION
    summary = _summary(d)
    events = _events(d)
    negs = [e for e in events if e["type"] == "AssignmentHeld"]
    sec = _section(paper_md, "Simulation")
    rows = _kv(_table_with(sec, "quantity", "paper", "uavfleet"))

    assert rows["negotiations held"]["paper"] == "10"
    assert rows["negotiations held"]["uavfleet"] == str(summary["assignments"]) == str(len(negs))
    assert rows["tasks"]["uavfleet"] == str(summary["tasks_total"])
    assert rows["negotiations during the mission (peaks in Fig. 6)"]["uavfleet"] == str(
        len(negs) - 1
    )
    ms = [float(e["compute_ms"]) for e in negs]
    assert rows["maximum negotiation compute"]["paper"].startswith("900.00 ms")
    assert rows["maximum negotiation compute"]["uavfleet"] == (
        f"{summary['assignment_ms']['max']:.2f} ms"
    )
    assert math.isclose(max(ms), summary["assignment_ms"]["max"], rel_tol=1e-3)
    first = rows["compute of the first negotiation (before the mission)"]
    assert first["uavfleet"] == f"{ms[0]:.2f} ms" and first["paper"].startswith("900.00 ms")
    slowest = 1 + int(np.argmax(ms))
    assert rows["slowest negotiation"]["uavfleet"].startswith(str(slowest))
    in_flight = rows["maximum compute of a negotiation during the mission"]["uavfleet"]
    assert in_flight.startswith(f"{max(ms[1:]):.2f} ms")
    assert rows["tasks completed"]["uavfleet"] == str(summary["tasks_completed"])
    assert rows["mission time"]["uavfleet"] == f"{summary['makespan_s']:g} s"
    assert rows["obstacle intrusions"]["uavfleet"] == str(summary["obstacle_intrusions"])
    clear = summary["min_obstacle_clearance_m"]
    assert rows["minimum clearance to obstacles"]["uavfleet"] == f"{clear:.2f} m"
    for k, r in rows.items():
        if r["comparison"] == "same":
            assert r["paper"] == r["uavfleet"] or k.startswith("maximum compute"), k

    tpu = _table_with(sec, "paper UAV", "uavfleet tasks")
    ours = {r[3]: r for r in tpu[1:]}
    assert set(ours) == set(summary["tasks_per_uav"])
    for uav, tasks in summary["tasks_per_uav"].items():
        assert ours[uav][4] == ", ".join(tasks)
        assert ours[uav][5] == str(len(tasks))
    assert [r[0] for r in tpu[1:]] == ["UAV #1", "UAV #2", "UAV #3"]
    assert tpu[3][1] == "task 1, task 2, task 3, task 10"
    split = "/".join(str(len(summary["tasks_per_uav"][u])) for u in sorted(ours))
    assert f"Tasks per UAV: paper 3/3/4, uavfleet {split}" in sec


def test_event_compute_table_is_the_trace_against_the_tick(repro, paper_md):
    result, _ = repro
    d = result.out / rp.SIMULATION
    events = _events(d)
    tick_ms = 1000.0 * read_run(d).scenario.sim.dt_s
    # plain sums per mission time, from events.jsonl
    neg: dict[float, dict] = {e["t_s"]: e for e in events if e["type"] == "AssignmentHeld"}
    plans: dict[float, list[float]] = {}
    for e in events:
        if e["type"] == "PathPlanned":
            plans.setdefault(e["t_s"], []).append(float(e["compute_ms"]))
    times = sorted({*neg, *plans})
    sec = _section(paper_md, "Simulation")
    table = _table_with(sec, "event", "negotiation incl. cost queries (ms)", "share of tick")
    body = table[1:]
    assert len(body) == len(times)
    totals = {}
    for row, t in zip(body, times, strict=True):
        r = dict(zip(table[0], row, strict=True))
        assert r["t (s)"] == f"{t:g}"
        n = neg.get(t)
        total = sum(plans.get(t, []))
        if n is not None:
            assert r["event"] == f"negotiation {n['k']}"
            assert r["negotiation incl. cost queries (ms)"] == f"{n['compute_ms']:.2f}"
            total += float(n["compute_ms"])
        assert r["paths planned"] == str(len(plans.get(t, [])))
        assert r["planning (ms)"] == f"{sum(plans.get(t, [])):.2f}"
        assert r["total (ms)"] == f"{total:.2f}"
        assert r["tick (ms)"] == f"{tick_ms:g}"
        if n is None or n["k"] != 1:
            totals[t] = total
    rows = _kv(_table_with(sec, "quantity", "paper", "uavfleet"))
    key = next(k for k in rows if k.startswith("maximum compute of a mission event"))
    worst = max(totals.values())
    below = "yes" if worst < tick_ms else "no"
    assert rows[key]["uavfleet"] == f"{worst:.2f} ms (tick {tick_ms:g} ms: below = {below})"
    assert rows[key]["comparison"] == ("same" if below == "yes" else "differs")


def test_paper_md_has_the_planner_gap_table(repro, paper_md):
    from uavfleet import api
    from uavfleet.planning import IntersectionPlanner, PaperPlanner
    from uavfleet.reproduce import planners

    result, _ = repro
    sec = _section(paper_md, "Path planning")
    table = _table_with(sec, "map", "length ratio, median", "time ratio paper/exact")
    rows = [dict(zip(table[0], r, strict=True)) for r in table[1:]]
    assert len(rows) == 1 + len(planners.RANDOM_MAPS)
    cmp = result.planning
    assert cmp is not None
    for r, g in zip(rows, cmp.rows, strict=True):
        assert r["map"] == g.map and r["detours"] == str(g.detours)
        assert float(r["length ratio, median"]) >= 1.0 - 1e-9
        assert float(r["length ratio, max"]) >= float(r["length ratio, median"])
        assert float(r["time ratio paper/exact"]) > 0
        assert int(r["paper longer"]) <= g.detours
    # the paper map's row recomputed by a plain loop over fresh planners
    sc = api.load_scenario(result.runs[0].scenario_file)
    obs = {o.id: o.shape() for o in sc.obstacles}
    paper = PaperPlanner(obs, margin_m=sc.margin_m)
    exact = IntersectionPlanner(obs, margin_m=sc.margin_m)
    x0, y0, x1, y1 = sc.area_m
    qs = planners.free_queries(paper, (x0, y0), (x1, y1), planners.QUERIES, planners.QUERY_SEED)
    ratios = []
    for a, b in qs:
        q = exact.plan(a, b)
        if len(q.path) > 2:
            ratios.append(paper.plan(a, b).length / q.length)
    first = rows[0]
    assert first["pairs"] == str(len(qs)) and first["detours"] == str(len(ratios))
    assert first["length ratio, median"] == f"{np.median(ratios):.4f}"
    assert first["length ratio, max"] == f"{max(ratios):.4f}"
    assert first["paper longer"] == str(sum(x > 1 + 1e-9 for x in ratios))
    assert first["dead ends (exact fallback)"] == "0"
    assert "Fig. 3 redrawn on the paper simulation's map" in sec


def test_simulation_snapshot_times_follow_the_paper(repro, paper_md):
    result, _ = repro
    r = next(r for r in result.runs if r.spec.key == rp.SIMULATION)
    t_end = float(r.trace.times[-1])
    if t_end >= 185.0:
        assert r.snapshot_times_s == (10.0, 60.0, 120.0, 185.0)
    else:
        want = tuple(round(t * t_end / 185.0, 1) for t in (10.0, 60.0, 120.0, 185.0))
        assert r.snapshot_times_s == pytest.approx(want, abs=0.051)
        assert not r.snapshot_times_are_paper
        label = ", ".join(f"{t:g}" for t in r.snapshot_times_s)
        assert f"Snapshots at t = {label} s" in paper_md
        assert "same fractions" in paper_md


# -- Table 2 ------------------------------------------------------------------------------


def test_table2_rows_match_the_assignment_events(repro, paper_md):
    result, _ = repro
    d = result.out / rp.FLIGHT_NOFLY
    events = _events(d)
    negs = [e for e in events if e["type"] == "AssignmentHeld"]
    sec = _section(paper_md, "Flight test 1")
    table = _table_with(sec, "Step", "paper UAV #1")
    head = table[0]
    uavs = head[5:]
    assert uavs == sorted(negs[0]["assignment"])
    body = table[1:]
    assert len(body) == max(6, len(negs))
    for i, row in enumerate(body):
        assert row[0] == f"Step {i + 1}"
        if i < 6:
            assert tuple(row[1:4]) == rp.PAPER["table2"][i]
        if i >= len(negs):
            assert row[4:] == [""] * (1 + len(uavs))
            continue
        e = negs[i]
        assert row[4] == f"{e['t_s']:.1f}"
        for u, cell in zip(uavs, row[5:], strict=True):
            task = e["assignment"].get(u)
            if task is None:
                assert cell in ("Finish", "—", "lost")
            else:
                assert cell == task
    # the last step: nothing open is left unassigned, so idle UAVs show Finish
    last = negs[-1]
    for u, cell in zip(uavs, body[len(negs) - 1][5:], strict=True):
        if last["assignment"].get(u) is None:
            assert cell == "Finish"
    rows = _kv(_table_with(sec, "quantity", "paper", "uavfleet"))
    assert rows["assignment steps (negotiations)"]["uavfleet"] == str(len(negs))
    assert rows["assignment steps (negotiations)"]["paper"] == "6"
    done: dict[str, list[str]] = {u: [] for u in uavs}
    for e in events:
        if e["type"] == "TaskCompleted":
            done[e["uav"]].append(e["task"])
    idle = [u for u in uavs if not done[u]]
    assert rows["UAVs that completed no task"]["uavfleet"] == (", ".join(idle) or "none")
    per_uav = _kv(_table_with(sec, "UAV", "tasks completed"))
    for u in uavs:
        assert per_uav[u]["tasks completed"] == (", ".join(done[u]) or "none")
    table2_md = (d / "table2.md").read_text(encoding="utf-8")
    assert len(re.findall(r"^\| Step \d+ \|", table2_md, flags=re.M)) == len(negs)


def test_handovers_of_the_papers_table2():
    uavs = ["UAV #1", "UAV #2", "UAV #3"]
    got = rp.handovers(rp.PAPER["table2"], uavs)
    assert got == [
        (2, "TASK 3", "UAV #3", "UAV #1"),
        (2, "TASK 5", "UAV #2", "UAV #3"),
        (3, "TASK 3", "UAV #1", "UAV #3"),
        (3, "TASK 6", "UAV #2", "UAV #1"),
        (5, "TASK 2", "UAV #3", "UAV #1"),
        (5, "TASK 4", "UAV #2", "UAV #3"),
    ]
    assert rp.handovers([("a", "Finish"), ("Finish", "a")], ["u", "v"]) == [(2, "a", "u", "v")]


# -- pop-up detours -----------------------------------------------------------------------


def _clearance_oracle(run_dir: Path) -> dict[str, float]:
    """Closest approach (m) of any UAV to each pop-up at its position at each tick, by a
    plain loop over trajectory.csv rows."""
    trace = read_run(run_dir)
    assert trace.scenario is not None
    best = {p.id: math.inf for p in trace.scenario.popups}
    rows = (run_dir / "trajectory.csv").read_text().splitlines()[1:]
    for line in rows:
        t, _uav, x, y, *_ = line.split(",")
        for p in trace.scenario.popups:
            if float(t) + 1e-9 < p.appears_s:
                continue
            d = Polygon(p.polygon_at(float(t))).distance(Point(float(x), float(y)))
            best[p.id] = min(best[p.id], d)
    return best


def test_popup_numbers_are_the_runs(repro, paper_md):
    result, _ = repro
    d = result.out / rp.FLIGHT_POPUPS
    summary = _summary(d)
    events = _events(d)
    sec = _section(paper_md, "Flight test 2")
    rows = _kv(_table_with(sec, "quantity", "paper", "uavfleet"))
    popup_ids = {e["obstacle"] for e in events if e["type"] == "ObstacleAppeared"}
    detected = {}
    for e in events:
        if e["type"] == "ObstacleDetected":
            detected.setdefault(e["obstacle"], e)
    replans = [e for e in events if e["type"] == "PathPlanned" and e.get("reason") == "popup"]
    intr = [e for e in events if e["type"] == "ObstacleIntrusion" and e["obstacle"] in popup_ids]
    assert rows["pop-up threats"]["paper"] == "4"
    assert rows["pop-up threats"]["uavfleet"] == str(len(popup_ids))
    assert rows["pop-ups sensed"]["uavfleet"] == f"{len(detected)} of {len(popup_ids)}"
    assert rows["replans after a detection"]["uavfleet"] == str(len(replans))
    assert rows["pop-up intrusions"]["uavfleet"] == str(len(intr))
    assert rows["all intrusions (no-fly zone and pop-ups)"]["uavfleet"] == str(
        summary["obstacle_intrusions"]
    )
    assert rows["minimum clearance to any obstacle"]["uavfleet"] == (
        f"{summary['min_obstacle_clearance_m']:.2f} m"
    )
    assert rows["tasks completed"]["uavfleet"] == (
        f"{summary['tasks_completed']} of {summary['tasks_total']}"
    )

    oracle = _clearance_oracle(d)
    per = _kv(_table_with(sec, "pop-up", "sensed at (s)"))
    assert set(per) == popup_ids
    for pid, r in per.items():
        e = detected.get(pid)
        assert r["sensed at (s)"] == ("—" if e is None else f"{e['t_s']:.1f}")
        assert r["by"] == ("—" if e is None else e["uav"])
        assert float(r["min clearance (m)"]) == pytest.approx(oracle[pid], abs=0.006)
        n = sum(1 for x in intr if x["obstacle"] == pid)
        assert r["intrusions"] == str(n)
        mine = [x for x in replans if e is not None and abs(x["t_s"] - e["t_s"]) < 1e-9]
        if mine:
            assert r["reaction"].startswith("replan")
            assert r["detour"].count(" m") == len(mine)
        elif e is not None and e.get("moving"):
            assert r["reaction"].startswith("avoidance")
    lowest = min(oracle.values())
    assert rows["minimum clearance to a pop-up"]["uavfleet"].startswith(f"{lowest:.2f} m")


def test_detour_figure_marks_each_detection_where_the_uav_was(repro):
    from uavfleet.viz._common import TraceView
    from uavfleet.viz.detours import detour_figure, popup_detours

    result, _ = repro
    trace = next(r.trace for r in result.runs if r.spec.key == rp.FLIGHT_POPUPS)
    fig = detour_figure(trace)
    img = render_rgb(fig)
    ax = fig.axes[0]
    colours = TraceView(trace).colours
    dets = [d for d in popup_detours(trace) if d.detector_position is not None]
    assert dets
    for d in dets:
        assert d.detected_by is not None and d.detector_position is not None
        row, col = pixel_of(ax, *d.detector_position, img.shape[0])
        assert near_colour(img, row, col, colours[d.detected_by], tol=40, radius=3), d.popup


# -- small pure parts ---------------------------------------------------------------------


def _neg(t: float, k: int, assignment: dict) -> TraceEvent:
    return TraceEvent(
        t, "AssignmentHeld", {"k": k, "compute_ms": float(k), "assignment": assignment}
    )


def test_assignment_facts_counts_swaps_of_held_unfinished_tasks():
    events = (
        _neg(0.0, 1, {"a": "t1", "b": "t2"}),
        TraceEvent(5.0, "TaskCompleted", {"uav": "a", "task": "t1"}),
        _neg(5.0, 2, {"a": "t3", "b": "t2"}),  # a finished t1: not a swap
        TraceEvent(7.0, "TaskCompleted", {"uav": "b", "task": "t2"}),
        _neg(7.0, 3, {"a": "t4", "b": "t3"}),  # a gave up t3 unfinished: a swap
        _neg(8.0, 4, {"a": None, "b": "t4"}),  # b gave up t3 for t4: a swap
    )
    trace = Trace(
        scenario=None,
        seed=0,
        times=np.array([0.0, 8.0]),
        uav_ids=("a", "b"),
        states=np.zeros((2, 2, 4)),
        alive=np.ones((2, 2), dtype=bool),
        events=events,
    )
    f = rp.assignment_facts(trace)
    assert f.count == 4 and f.during_mission == 3
    assert f.swaps == (3, 4)
    assert f.max_ms == 4.0 and f.max_k == 4 and f.in_flight_max_ms == 4.0


def test_event_computes_sum_what_each_mission_time_computed():
    def plan(t: float, ms: float) -> TraceEvent:
        return TraceEvent(t, "PathPlanned", {"uav": "a", "compute_ms": ms})

    events = (
        TraceEvent(0.0, "AssignmentHeld", {"k": 1, "trigger": "mission_start", "compute_ms": 9.0}),
        plan(0.0, 1.0),
        plan(0.0, 2.0),
        TraceEvent(3.0, "AssignmentHeld", {"k": 2, "trigger": "task_completed", "compute_ms": 4.0}),
        plan(5.0, 0.5),  # a replan without a negotiation (a pop-up)
    )
    trace = Trace(
        scenario=None,
        seed=0,
        times=np.array([0.0, 5.0]),
        uav_ids=("a",),
        states=np.zeros((2, 1, 4)),
        alive=np.ones((2, 1), dtype=bool),
        events=events,
    )
    got = rp.event_computes(trace)
    assert [(e.t_s, e.assignment, e.plans) for e in got] == [
        (0.0, 1, 2),
        (3.0, 2, 0),
        (5.0, None, 1),
    ]
    assert [e.total_ms for e in got] == [12.0, 4.0, 0.5]
    assert got[0].trigger == "mission_start" and got[2].assignment_ms is None


def test_remaining_path_length():
    from uavfleet.viz.detours import _remaining

    pts, length = _remaining(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), (5.0, 1.0))
    assert length == pytest.approx(1.0 + 5.0 + 10.0)
    assert pts[0] == (5.0, 1.0) and pts[1] == pytest.approx((5.0, 0.0)) and pts[-1] == (10, 10)


# -- determinism, animation, README images, CLI -------------------------------------------


def _strip_ms(text: str) -> str:
    return re.sub(r'"[a-z_]*_ms": [0-9.eE+-]+', '"_ms": 0', text)


def test_rerun_with_animation_gives_the_same_files(repro, tmp_path, paper_md):
    result, _ = repro
    again = rp.run_paper_scenario(rp.FLIGHT_POPUPS, tmp_path, animate=True, animation_max_frames=3)
    first = result.out / rp.FLIGHT_POPUPS
    for name in ("trajectory.csv", "scenario.yaml", "mission.png", "detours.png"):
        assert (again.run_dir / name).read_bytes() == (first / name).read_bytes(), name
    assert _strip_ms((again.run_dir / "events.jsonl").read_text()) == _strip_ms(
        (first / "events.jsonl").read_text()
    )
    with Image.open(again.run_dir / "animation.gif") as im:
        assert im.n_frames == 3
    assert 'id="img-animation"' in (again.run_dir / "report.html").read_text(encoding="utf-8")
    md = rp.render_paper_md([again], tmp_path)
    assert _section(md, "Flight test 2") == _section(paper_md, "Flight test 2")


def test_readme_images_are_small(tmp_path):
    paths = rp.write_readme_images(tmp_path)
    assert [p.name for p in paths] == [
        "paper_simulation.png",
        "paper_simulation_frame.png",
        "paper_simulation_snapshots.png",
        "paper_planning_candidates.png",
        "fixed_wing_flyable.png",
    ]
    for p in paths:
        assert p.stat().st_size <= 200_000, p
        assert not _is_blank(p), p
    for p in paths[:2]:
        with Image.open(p) as im:
            assert im.size == rp.README_IMAGE_SIZE
    w, h = rp.FIXED_WING_PANEL_SIZE
    with Image.open(paths[-1]) as im:
        assert im.size == (2 * w, h)  # polylines beside flyable plans


def test_bad_out_and_scenarios_are_input_errors(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match=r"out: .* not a directory"):
        rp.reproduce(f)
    with pytest.raises(InputError, match="scenario"):
        rp.reproduce(tmp_path / "o", scenarios=("nope",))
    with pytest.raises(InputError, match="not found"):
        rp.run_paper_scenario(rp.SIMULATION, tmp_path / "o", scenario_dir=tmp_path)


def test_cli_help_and_bad_out(tmp_path, capsys):
    assert run(["reproduce", "--help"]) == 0
    out = capsys.readouterr().out
    for opt in ("--out", "--quiet", "--animate", "--scenario"):
        assert opt in out
    f = tmp_path / "a-file"
    f.write_text("not a directory")
    assert run(["reproduce", "--out", str(f), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "out:" in err and "not a directory" in err and "Traceback" not in err
    assert run(["reproduce", "--out", str(tmp_path / "x"), "--scenario", "nope"]) == 2
