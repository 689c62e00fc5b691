"""What must hold over seeded random missions from the generator (pop-ups, moving threats,
scheduled losses and new tasks): no intrusion, separation kept, every reachable task
done, a lost UAV's task taken over, same seed same trace."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from uavfleet import api
from uavfleet.scenario.generate import generate_scenario
from uavfleet.scenario.validate import validate_scenario
from uavfleet.sim import events as ev
from uavfleet.sim.fairness import fair_popups
from uavfleet.world import Task, TaskAddedEvent, UAVLostEvent

CASES = [(11, "fixed_wing", 3), (12, "fixed_wing", 3), (13, "fixed_wing", 3), (14, "fixed_wing", 3)]
CASES += [(22, "fixed_wing", 5), (23, "multirotor", 5), (24, "multirotor", 5)]


def mission(case: tuple[int, str, int]):  # type: ignore[no-untyped-def]
    seed, kind, n = case
    s = generate_scenario(
        uavs=n, tasks=2 * n, obstacles=6, popups=3, seed=seed, moving_fraction=0.34, kind=kind
    )
    s = fair_popups(s, seed=seed)
    # a scheduled loss and a new task, placed where a task already is (known free space)
    late = Task("late", s.tasks[0].position)
    s = dataclasses.replace(s, events=(UAVLostEvent(12.0, s.uavs[0].id), TaskAddedEvent(8.0, late)))
    validate_scenario(s)
    return s


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[1]}-{c[2]}-s{c[0]}")
def run(request):  # type: ignore[no-untyped-def]
    s = mission(request.param)
    return s, api.simulate(s)


def test_no_position_or_swept_segment_inside_an_obstacle(run):  # type: ignore[no-untyped-def]
    s, tr = run
    assert tr.summary["obstacle_intrusions"] == 0
    for j, uid in enumerate(tr.uav_ids):
        pts = tr.states[:, j, :2]
        ok = tr.alive[:, j]
        for o in s.obstacles:
            poly = o.shape()
            for k in np.flatnonzero(ok[1:] & ok[:-1]) + 1:
                seg = LineString([pts[k - 1], pts[k]])
                inter = poly.intersection(seg)
                assert inter.length < 1e-6, (uid, o.id, tr.times[k])
        for p in s.popups:
            for k in np.flatnonzero(ok):
                t = tr.times[k]
                if t < p.appears_s:
                    continue
                assert not p.shape_at(t).contains(Point(pts[k])), (uid, p.id, t)


def test_separation_kept(run):  # type: ignore[no-untyped-def]
    s, tr = run
    n = len(tr.uav_ids)
    for a in range(n):
        for b in range(a + 1, n):
            both = tr.alive[:, a] & tr.alive[:, b]
            d = np.hypot(*(tr.states[both, a, :2] - tr.states[both, b, :2]).T)
            if len(d):
                assert d.min() >= s.sim.separation_m - 1e-9
    assert not list(tr.events_of(ev.SEPARATION_LOST))


def test_every_reachable_task_done_and_lost_task_taken_over(run):  # type: ignore[no-untyped-def]
    s, tr = run
    summ = tr.summary
    assert summ["mission_completed"], summ
    done = {e.data["task"] for e in tr.events_of(ev.TASK_COMPLETED)}
    unreachable = set(summ["tasks_unreachable"])
    every = {t.id for t in s.tasks} | {"late"}
    assert done | unreachable == every and not (done & unreachable)
    lost = next(tr.events_of(ev.UAV_LOST))
    if lost.data["task"] is not None:
        assert lost.data["task"] in done | unreachable
    assert lost.data["uav"] not in {
        e.data["uav"] for e in tr.events_of(ev.TASK_COMPLETED) if e.t_s > lost.t_s
    }


def test_same_seed_same_trace(run):  # type: ignore[no-untyped-def]
    s, tr = run
    assert api.simulate(s).fingerprint() == tr.fingerprint()
    # nothing here draws from the run's seed (a perfect world, the negotiation): another
    # seed must fly the same mission, or the seed leaks into what should not depend on it
    assert s.environment == type(s.environment)() and s.assignment.algorithm == "negotiation"
    assert api.simulate(s, seed=s.sim.seed + 1).fingerprint() == tr.fingerprint()
