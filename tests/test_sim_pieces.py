"""The simulator's pieces on their own: the safety monitor against a brute-force count,
the typed summary's JSON form, who knows which pop-up, and the tasking with a loop of its
own."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import shapely.affinity
from shapely.geometry import Point

from uavfleet import api
from uavfleet.geometry import MarginGeometry
from uavfleet.sim import events as ev
from uavfleet.sim.knowledge import Knowledge
from uavfleet.sim.safety import SafetyMonitor
from uavfleet.sim.summary import MissionSummary
from uavfleet.world import Obstacle, PopUp, SimConfig

WALL = Obstacle("wall", ((0.0, 0.0), (10.0, 0.0), (10.0, 2.0), (0.0, 2.0)))


@pytest.mark.parametrize("seed", range(5))
def test_separation_losses_are_counted_once_per_episode(seed: int):
    rng = np.random.default_rng(seed)
    mon = SafetyMonitor(MarginGeometry({}, margin_m=0.0), separation_m=2.0)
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
    mon = SafetyMonitor(MarginGeometry({WALL.id: WALL.shape()}, margin_m=1.5), separation_m=2.0)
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
            if k not in ("assignment_ms", "planning_ms", "tasks_per_uav")
        },
        assignment_ms=_stats(s["assignment_ms"]),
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


def _random_obstacles(rng: np.random.Generator, n: int) -> list[Obstacle]:
    out = []
    for i in range(n):
        cx, cy = rng.uniform(0, 100, 2)
        w, h = rng.uniform(2, 15, 2)
        out.append(
            Obstacle(
                f"o{i}",
                (
                    (cx, cy),
                    (cx + w, cy),
                    (cx + w, cy + h),
                    (cx + w / 2, cy + h * 1.5),
                    (cx, cy + h),
                ),
            )
        )
    return out


@pytest.mark.parametrize(("seed", "step_m"), [(s, 3.0) for s in range(6)] + [(6, 0.4), (7, 0.4)])
def test_flown_many_decides_like_one_flown_call_per_uav(seed: int, step_m: float):
    """The vectorised tick measurement (nearest obstacle, entering segments, obstacles in
    the margin, all UAVs at once; UAVs whose clearance bound decides are not measured)
    gives the per-UAV calls' events in their order, and the same counters, over random
    walks that enter, graze and leave obstacles and margins."""
    rng = np.random.default_rng(seed)
    obstacles = _random_obstacles(rng, int(rng.integers(10, 25)))
    pops = _random_obstacles(rng, 2)
    margin = float(rng.choice([0.0, 1.0, 3.0]))
    one = SafetyMonitor(
        MarginGeometry({o.id: o.shape() for o in obstacles}, margin_m=margin), separation_m=2.0
    )
    many = SafetyMonitor(
        MarginGeometry({o.id: o.shape() for o in obstacles}, margin_m=margin), separation_m=2.0
    )
    n = int(rng.integers(8, 30))
    ids = [f"u{i}" for i in range(n)]
    pos = rng.uniform(0, 100, (n, 2))
    kinds: set[str] = set()
    ticks = 60 if step_m >= 1.0 else 400
    for k in range(ticks):
        new = pos + rng.normal(0, step_m, (n, 2))
        if k % 7 == 0:
            new[0] = pos[0]  # a UAV holding still: a point, not a segment
        t = 0.1 * (k + 1)
        popups = {}
        if seed % 2 and k > 10:  # pop-ups, one of them moving across the field
            popups = {"p0": pops[0].shape(), "p1": shapely.affinity.translate(pops[1].shape(), k)}
        want = []
        for i, u in enumerate(ids):
            want += one.flown(t, u, tuple(map(float, pos[i])), tuple(map(float, new[i])), popups)
        got = many.flown_many(t, ids, pos, new, popups)
        assert [(e.t_s, e.type, e.data) for e in got] == [(e.t_s, e.type, e.data) for e in want]
        kinds |= {e.type for e in want}
        pos = new
    for attr in ("intrusions", "breaches", "min_clearance_m"):
        assert getattr(many, attr) == getattr(one, attr), attr
    assert many._breaching == one._breaching and many._intruding == one._intruding
    assert ev.OBSTACLE_INTRUSION in kinds and (margin == 0 or ev.MARGIN_BREACHED in kinds)
    assert 0 < many.measured < n * ticks  # the bounds skipped some UAV-ticks, not all


@pytest.mark.parametrize("seed", range(6))
def test_separation_screened_by_numpy_decides_like_the_pair_loop(seed: int):
    """Above a few UAVs the pairs are screened with numpy, below by a lean loop, and only
    those that can decide something are measured the loop's way: the same losses in the
    same order, the same minimum, bit for bit, including pairs exactly at the limit."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(9, 60)) if seed % 2 else int(rng.integers(3, 17))
    ids = [f"u{i}" for i in range(n)]
    fast = SafetyMonitor(MarginGeometry({}, margin_m=0.0), separation_m=2.0)
    slow = SafetyMonitor(MarginGeometry({}, margin_m=0.0), separation_m=2.0)
    pos = rng.uniform(0, 12 if seed % 2 else 6 * n, (n, 2))  # small fleets: sparse, too
    lost, above = 0, False
    for k in range(80):
        pos = pos + rng.normal(0, 0.4, (n, 2))
        if k % 5 == 0:  # a pair exactly at the limit
            pos[1] = pos[0] + (2.0, 0.0)
        alive = [i for i in range(n) if (i + k) % 11 != 0]  # some UAVs drop out and back
        positions = {ids[i]: (float(pos[i, 0]), float(pos[i, 1])) for i in alive}
        got = fast.separation(0.1 * k, positions)
        want = slow._separation_loop(0.1 * k, list(positions), positions)
        assert [e.data for e in got] == [e.data for e in want]
        assert fast.min_separation_m == slow.min_separation_m
        assert fast._sep_lost == slow._sep_lost
        lost += len(want)
        above |= slow.min_separation_m > 2.0
    assert lost > 10 if seed % 2 else (lost > 0 and above)  # losses, a minimum above limit


def _tasking(path: str = "scenarios/paper_simulation.yaml", planner=None, flyable=True):  # type: ignore[no-untyped-def]
    """A :class:`Tasking` on a shipped scenario with a recorded schedule instead of a loop
    (``flyable=False``: its fixed-wings ask the polyline ``planner``)."""
    from dataclasses import replace

    from uavfleet.sim.components import build
    from uavfleet.sim.state import UAVRecord
    from uavfleet.sim.tasking import Tasking
    from uavfleet.sim.vehicles import SimulatedVehicle

    sc = api.load_scenario(path)
    sc = replace(sc, planning=replace(sc.planning, flyable=flyable))
    comp = build(sc, planner=planner)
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
    (held,) = [e for e in events if e.type == ev.ASSIGNMENT_HELD]
    assert held.data["triggers"] == ["mission_start", "uav_lost"]
    assigned = {e.data["uav"]: e.data["task"] for e in events if e.type == ev.TASK_ASSIGNED}
    planned = {e.data["uav"]: e.data["task"] for e in events if e.type == ev.PATH_PLANNED}
    assert assigned and assigned == planned
    assert {u.id: u.task for u in uavs.values() if u.task} == assigned
    assert all(uavs[uid].follower is not None for uid in assigned)
    assert tk.assignments == 1 and tk.open == {t.id for t in sc.tasks}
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


class _TimingOut:
    """A planner whose budget always runs out (the next ``n_timeouts`` calls), then plans
    a straight line."""

    def __init__(self, n_timeouts: int) -> None:
        from uavfleet.geometry import ObstacleMap

        self.obstacle_map = ObstacleMap(margin=0.0)
        self.left = n_timeouts
        self.calls = 0

    def plan(self, start, goal, budget_s=None):  # type: ignore[no-untyped-def]
        from uavfleet.planning.base import PlanResult, PlanStatus

        self.calls += 1
        if self.left > 0:
            self.left -= 1
            return PlanResult(PlanStatus.TIMEOUT)
        return PlanResult(PlanStatus.EXACT, (start, goal), math.dist(start, goal))

    def lengths(self, origins, goals, budget_s=None):  # type: ignore[no-untyped-def]
        return np.array([[math.dist(o, g) for g in goals] for o in origins])

    def add_obstacle(self, oid, polygon):  # type: ignore[no-untyped-def]
        pass

    def remove_obstacle(self, oid):  # type: ignore[no-untyped-def]
        pass


def test_tasking_keeps_a_timed_out_task_and_retries_it_through_the_loop():
    from uavfleet.sim.tasking import PLAN_RETRY_S

    planner = _TimingOut(n_timeouts=1)
    _sc, tk, uavs, events, asked = _tasking(planner=planner, flyable=False)
    tk.request_negotiation(0.0, "mission_start")
    tk.negotiate(0.0)
    retries = [a for a in asked if a[1] == "replan"]
    (t, _, (uid, tid)) = retries[0]  # the first plan timed out, the others did not
    assert len(retries) == 1 and t == PLAN_RETRY_S and tk.plan_timeouts == 1
    u = uavs[uid]
    assert u.task == tid and u.follower is None and u.loiter_center is not None
    tk.replan(t, uid, tid)  # the loop hands the retry back
    assert u.follower is not None and u.loiter_center is None
    assert [e.data["reason"] for e in events if e.type == ev.PATH_PLANNED][-1] == "retry"
    calls = planner.calls
    tk.replan(t, uid, tid)  # it has a path now: nothing to retry
    assert planner.calls == calls


@pytest.mark.parametrize("seed", range(4))
def test_anyone_within_screens_like_the_loop_over_neighbours(seed: int):
    """The loitering UAV's 'anyone close?' test, screened with numpy over the fleet, says what
    the loop over its neighbours says, also for UAVs exactly at the influence distance."""
    from uavfleet.avoidance.base import Neighbour
    from uavfleet.sim.flight import Flight
    from uavfleet.sim.state import dist

    rng = np.random.default_rng(seed)
    r = 15.0
    hits = 0
    for _ in range(200):
        n = int(rng.integers(1, 40))
        pts = rng.uniform(0, 80, (n, 2))
        if n > 1 and rng.random() < 0.3:
            pts[1] = pts[0] + (r, 0.0)  # exactly at the distance: not closer
        seen = [
            Neighbour(f"u{j}", (float(x), float(y)), (0.0, 0.0)) for j, (x, y) in enumerate(pts)
        ]
        xy = np.array([s.position for s in seen])
        close = Flight._close_pairs(xy, r)
        for i in range(n):
            want = any(dist(o.position, seen[i].position) < r for j, o in enumerate(seen) if j != i)
            assert Flight._anyone_within(i, seen, xy, r) == want
            assert Flight._anyone_within(i, seen, xy, r, close[i]) == want
            hits += want
    assert hits > 100


def _sense_one_by_one(k: Knowledge, t: float, positions, detects):  # type: ignore[no-untyped-def]
    """The sensing oracle: one shapely distance per UAV and pop-up."""
    if not k.cfg.sensing:
        return
    for tr in k.tracks.values():
        if not tr.appeared:
            continue
        shape = tr.popup.shape_at(t)
        for uid, pos in positions.items():
            if tr.known and (k.cfg.share_detections or uid in tr.seen_by):
                continue
            if shape.distance(Point(pos)) <= k.cfg.sensor_range_m and (
                detects is None or detects(uid)
            ):
                yield k._learn(t, tr, uid)


@pytest.mark.parametrize(("seed", "share"), [(s, s % 2 == 0) for s in range(6)])
def test_sensing_in_one_call_per_popup_detects_like_one_call_per_uav(seed: int, share: bool):
    """Sensing measures every UAV against a pop-up in one vectorised call: the same
    detections in the same order, the same draws of the detection probability, as the
    UAV-by-UAV loop, over random walks past static and moving pop-ups."""
    rng = np.random.default_rng(seed)
    pops = [
        PopUp(
            f"p{j}",
            tuple(
                (float(cx + dx), float(cy + dy)) for dx, dy in ((-3, -3), (3, -3), (3, 3), (-3, 3))
            ),
            appears_s=float(rng.uniform(0, 5)),
            velocity_mps=(float(rng.choice([0.0, 1.0])), 0.0),
        )
        for j, (cx, cy) in enumerate(rng.uniform(10, 90, (4, 2)))
    ]
    cfg = SimConfig(sensor_range_m=8.0, share_detections=share)
    fast, slow = Knowledge(pops, cfg), Knowledge(pops, cfg)
    n = int(rng.integers(10, 40))
    pos = rng.uniform(0, 100, (n, 2))
    draws = np.random.default_rng(seed + 100).random(100000).tolist()
    got_draws: list[str] = []
    want_draws: list[str] = []
    found = 0
    for k in range(100):
        t = 0.1 * k
        for p in pops:
            if p.appears_s <= t and not fast.tracks[p.id].appeared:
                fast.appear(t, p.id)
                slow.appear(t, p.id)
        pos = pos + rng.normal(0, 1.0, (n, 2))
        positions = {f"u{i}": (float(x), float(y)) for i, (x, y) in enumerate(pos)}

        def draw(log: list[str]):  # type: ignore[no-untyped-def]
            return lambda uid: (log.append(uid), draws[len(log)] < 0.7)[1]

        got = list(fast.sense(t, positions, draw(got_draws)))
        want = list(_sense_one_by_one(slow, t, positions, draw(want_draws)))
        assert [(d.t_s, d.track.popup.id, d.uav, d.first) for d in got] == [
            (d.t_s, d.track.popup.id, d.uav, d.first) for d in want
        ]
        found += len(want)
    assert got_draws == want_draws and found > 0
    # exactly at the sensor range counts as in range
    edge = PopUp("e", ((20.0, -1.0), (22.0, -1.0), (22.0, 1.0), (20.0, 1.0)), appears_s=0.0)
    k = Knowledge([edge], cfg)
    k.appear(0.0, "e")
    at_range = {"a": (12.0, 0.0), "b": (11.0, 0.0)}
    assert [d.uav for d in k.sense(0.0, at_range)] == ["a"]


@pytest.mark.parametrize("seed", range(4))
def test_compiled_clearance_screen_is_geos_distance(seed: int):
    """The compiled clearance that screens the UAVs for the safety monitor equals GEOS'
    distance to the nearest obstacle (0 inside; a hole is outside) far within the
    tolerance it is taken lower by, at random points in, near and far from obstacles."""
    from uavfleet.sim import safety

    rng = np.random.default_rng(seed)
    polys = [o.shape() for o in _random_obstacles(rng, int(rng.integers(3, 12)))]
    ring = Point(50, 50).buffer(20).difference(Point(50, 50).buffer(8))
    polys.append(ring)  # an obstacle with a hole
    mon = SafetyMonitor(MarginGeometry({f"o{i}": p for i, p in enumerate(polys)}, 2.0), 2.0)
    assert mon._edges is not None
    xy = np.concatenate([rng.uniform(-10, 110, (400, 2)), [[50.0, 50.0], [50.0, 31.0]]])
    got = np.empty(len(xy))
    safety._clearances(mon._edges, mon._starts, xy, got)
    want = np.array([min(p.distance(Point(x, y)) for p in polys) for x, y in xy])
    assert np.max(np.abs(got - want)) < 1e-3 * safety._KERNEL_TOL_M
    assert (want == 0).any() and (want > 0).any()
