"""The simulator's pieces on their own: the safety monitor against a brute-force count,
the typed summary's JSON form, who knows which pop-up, and the tasking with a loop of its
own."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from shapely.geometry import Point

from uavfleet import api
from uavfleet.sim import events as ev
from uavfleet.sim.knowledge import Knowledge
from uavfleet.sim.safety import SafetyMonitor
from uavfleet.sim.summary import MissionSummary
from uavfleet.world import Obstacle, PopUp, SimConfig

WALL = Obstacle("wall", ((0.0, 0.0), (10.0, 0.0), (10.0, 2.0), (0.0, 2.0)))


@pytest.mark.parametrize("seed", range(5))
def test_separation_losses_are_counted_once_per_episode(seed: int):
    rng = np.random.default_rng(seed)
    mon = SafetyMonitor([], margin_m=0.0, separation_m=2.0)
    track = np.cumsum(rng.normal(0, 0.6, size=(200, 2)), axis=0)
    n_events, inside, want, dmin = 0, False, 0, math.inf
    for k, (x, y) in enumerate(track):
        n_events += len(mon.separation(0.1 * k, {"a": (0.0, 0.0), "b": (float(x), float(y))}))
        d = math.hypot(x, y)
        dmin = min(dmin, d)
        now = d < 2.0
        want += int(now and not inside)
        inside = now
    assert n_events == want
    assert mon.min_separation_m == pytest.approx(dmin)


@pytest.mark.parametrize("seed", range(5))
def test_margin_breaches_and_intrusions_match_a_brute_force_count(seed: int):
    rng = np.random.default_rng(seed)
    mon = SafetyMonitor([WALL], margin_m=1.5, separation_m=2.0)
    pts = np.column_stack([rng.uniform(-3, 13, 150), rng.uniform(-3, 5, 150)])
    shape = WALL.shape()
    breaches = inside = 0
    was = False
    for k in range(1, len(pts)):
        a, b = tuple(map(float, pts[k - 1])), tuple(map(float, pts[k]))
        out = mon.flown(0.1 * k, "u", a, b, {})
        breaches += sum(e.type == ev.MARGIN_BREACHED for e in out)
        now = shape.distance(Point(b)) < 1.5 - 1e-6
        inside += int(now and not was)
        was = now
    assert breaches == inside == mon.breaches
    want = min(shape.distance(Point(p)) for p in pts[1:])
    assert mon.min_clearance_m == pytest.approx(want)


def test_the_summary_type_writes_the_same_json_as_before():
    tr = api.simulate(api.load_scenario("scenarios/paper_simulation.yaml"))
    s = tr.summary
    typed = MissionSummary(
        **{
            k: (v if not isinstance(v, list) else tuple(v))
            for k, v in s.items()
            if k not in ("negotiation_ms", "planning_ms", "tasks_per_uav")
        },
        negotiation_ms=_stats(s["negotiation_ms"]),
        planning_ms=_stats(s["planning_ms"]),
        tasks_per_uav={k: tuple(v) for k, v in s["tasks_per_uav"].items()},
    )
    assert json.dumps(typed.to_dict(), indent=2) == json.dumps(s, indent=2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        typed.seed = 3  # type: ignore[misc]


def _stats(d):  # type: ignore[no-untyped-def]
    from uavfleet.sim.summary import TimingStats

    return TimingStats(d["mean"], d["max"], d["count"])


@pytest.mark.parametrize("share", [True, False])
def test_who_knows_a_popup(share: bool):
    pop = PopUp("p", ((20.0, -1.0), (22.0, -1.0), (22.0, 1.0), (20.0, 1.0)), appears_s=0.0)
    k = Knowledge([pop], SimConfig(sensor_range_m=5.0, share_detections=share))
    appeared, det = k.appear(0.0, "p")
    assert appeared.type == ev.OBSTACLE_APPEARED and det is None  # sensing on: not known yet
    assert list(k.sense(0.0, {"a": (0.0, 0.0), "b": (40.0, 0.0)})) == []
    (d,) = list(k.sense(1.0, {"a": (16.0, 0.0), "b": (40.0, 0.0)}))
    assert d.uav == "a" and d.first and d.event().type == ev.OBSTACLE_DETECTED
    tr = k.tracks["p"]
    assert k.knows("a", tr) and k.knows("b", tr) == share
    later = list(k.sense(2.0, {"a": (16.0, 0.0), "b": (26.0, 0.0)}))
    assert [x.uav for x in later] == ([] if share else ["b"])
    assert all(not x.first for x in later)
    assert [v.id for _, v in k.views(2.0)] == ["p"]


PIECES = ("components", "knowledge", "safety", "state", "summary", "rundir", "tasking")


@pytest.mark.parametrize("piece", PIECES)
def test_pieces_never_import_the_engine(piece: str):
    """The pieces get state as values and return decisions: no import of the loop."""
    import ast
    from pathlib import Path

    import uavfleet.sim

    src = Path(uavfleet.sim.__file__).parent / f"{piece}.py"
    tree = ast.parse(src.read_text(encoding="utf-8"))
    names = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)] + [
        a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names
    ]
    assert not [m for m in names if m.startswith("uavfleet.sim.engine") or m == "uavfleet.api"]


@pytest.mark.parametrize("piece", PIECES)
def test_each_piece_imports_first_in_a_fresh_interpreter(piece: str):
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-c", f"import uavfleet.sim.{piece}"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr


def _tasking(path: str = "scenarios/paper_simulation.yaml"):  # type: ignore[no-untyped-def]
    """A :class:`Tasking` on a shipped scenario with a recorded schedule instead of a loop."""
    from uavfleet.sim.components import build
    from uavfleet.sim.state import UAVRecord
    from uavfleet.sim.tasking import Tasking
    from uavfleet.sim.vehicles import SimulatedVehicle

    sc = api.load_scenario(path)
    comp = build(sc)
    uavs = {u.id: UAVRecord(spec=u, driver=SimulatedVehicle(u)) for u in sc.uavs}
    events: list = []
    asked: list = []
    tk = Tasking(
        sc,
        uavs,
        events,
        planner=comp.planner,
        assigner=comp.assigner,
        costs=comp.costs,
        schedule=lambda t, kind, payload: asked.append((t, kind, payload)),
    )
    return sc, tk, uavs, events, asked


def test_tasking_joins_requests_into_one_negotiation_and_plans_every_assignment():
    sc, tk, uavs, events, asked = _tasking()
    tk.request_negotiation(0.0, "mission_start")
    tk.request_negotiation(0.0, "uav_lost")
    assert asked == [(0.0, "negotiate", None)]  # asked once, both triggers kept
    tk.negotiate(0.0)
    (held,) = [e for e in events if e.type == ev.NEGOTIATION_HELD]
    assert held.data["triggers"] == ["mission_start", "uav_lost"]
    assigned = {e.data["uav"]: e.data["task"] for e in events if e.type == ev.TASK_ASSIGNED}
    planned = {e.data["uav"]: e.data["task"] for e in events if e.type == ev.PATH_PLANNED}
    assert assigned and assigned == planned
    assert {u.id: u.task for u in uavs.values() if u.task} == assigned
    assert all(uavs[uid].follower is not None for uid in assigned)
    assert tk.negotiations == 1 and tk.open == {t.id for t in sc.tasks}
    tk.request_negotiation(1.0, "task_completed")  # a new request after the run is news
    assert asked[-1] == (1.0, "negotiate", None)


def test_tasking_completes_a_task_swept_over_and_releases_the_uav():
    sc, tk, uavs, events, asked = _tasking()
    tk.request_negotiation(0.0, "mission_start")
    tk.negotiate(0.0)
    u = next(u for u in uavs.values() if u.task is not None)
    tid = u.task
    assert tid is not None
    here = u.driver.state()
    there = dataclasses.replace(here, position=sc.task(tid).position)
    tk.check_tasks(5.0, [u], {u.id: here}, {u.id: there})
    assert tk.completed == {tid: u.id} and tid not in tk.open and tk.makespan == 5.0
    assert u.task is None and u.follower is None and u.loiter_center is not None
    assert asked[-1] == (5.0, "negotiate", None)
    assert events[-1].type == ev.TASK_COMPLETED


def test_tasking_marks_a_task_no_uav_can_do_unreachable_once():
    _sc, tk, uavs, events, _asked = _tasking()
    tk.request_negotiation(0.0, "mission_start")
    tk.negotiate(0.0)
    u = next(u for u in uavs.values() if u.task is not None)
    tid = u.task
    assert tid is not None
    tk.mark_unreachable(1.0, tid, None, "test")
    tk.mark_unreachable(2.0, tid, None, "test")  # already closed: nothing more
    hits = [e for e in events if e.type == ev.TASK_UNREACHABLE]
    assert [e.t_s for e in hits] == [1.0] and tid in tk.unreachable
    assert u.task is None and u.loiter_center is not None
