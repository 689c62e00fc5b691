"""Summaries that tell the truth (issue #11): a mission is completed only when every task
was done; a planner timeout is retried, not taken as proof that no path exists; the
measurements include mission start; margin breaches are counted; the end of the mission
is an event of its own (paper §3, case iii)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest
from shapely.geometry import Point as ShapelyPoint

from uavfleet import api
from uavfleet.planning import IntersectionPlanner, PlanResult
from uavfleet.planning.base import PlanStatus
from uavfleet.sim import events as ev
from uavfleet.world import (
    Command,
    Obstacle,
    PlanningConfig,
    Scenario,
    SimConfig,
    Task,
    UAVLostEvent,
    UAVSpec,
    VehicleKind,
)


def uav(uid: str, x: float, y: float, heading_deg: float = 0.0, **kw: object) -> UAVSpec:
    return UAVSpec(
        id=uid,
        position=(x, y),
        heading_rad=math.radians(heading_deg),
        speed_mps=2.0,
        max_turn_rate_rad_s=math.radians(60.0),
        **kw,  # type: ignore[arg-type]
    )


def scenario(**kw: object) -> Scenario:
    base: dict[str, object] = {
        "name": "t",
        "margin_m": 1.0,
        "uavs": (uav("u1", 0, 0),),
        "tasks": (Task("t1", (30, 0)),),
        "sim": SimConfig(dt_s=0.1, t_max_s=120, task_radius_m=1.0, separation_m=2.0),
        # the injected polyline planners below are what these runs test (fixed-wings
        # with flyable plans would not ask them)
        "planning": PlanningConfig(flyable=False),
    }
    base.update(kw)
    return Scenario(**base)  # type: ignore[arg-type]


class TimingOutPlanner:
    """An intersection planner whose first ``fail`` plans run out of budget."""

    def __init__(self, sc: Scenario, fail: int) -> None:
        self.inner = IntersectionPlanner(
            {o.id: o.shape() for o in sc.obstacles}, margin_m=sc.margin_m
        )
        self.obstacle_map = self.inner.obstacle_map
        self.fail = fail
        self.calls = 0

    def plan(self, start, goal, budget_s=None) -> PlanResult:  # type: ignore[no-untyped-def]
        self.calls += 1
        if self.calls <= self.fail:
            return PlanResult(PlanStatus.TIMEOUT)
        return self.inner.plan(start, goal, budget_s=budget_s)

    def lengths(self, origins: Sequence, destinations: Sequence):  # type: ignore[no-untyped-def]
        return self.inner.lengths(origins, destinations)

    def add_obstacle(self, oid, polygon) -> None:  # type: ignore[no-untyped-def]
        self.inner.add_obstacle(oid, polygon)

    def remove_obstacle(self, oid) -> None:  # type: ignore[no-untyped-def]
        self.inner.remove_obstacle(oid)


def test_all_uavs_lost_is_not_a_completed_mission():
    sc = scenario(
        uavs=(uav("u1", 0, 0), uav("u2", 0, 10)),
        tasks=(Task("a", (60, 0)), Task("b", (60, 10)), Task("c", (60, 20))),
        events=(UAVLostEvent(1.0, "u1"), UAVLostEvent(1.0, "u2")),
    )
    s = api.simulate(sc).summary
    assert s["tasks_completed"] == 0 and s["tasks_total"] == 3
    assert s["mission_completed"] is False


@pytest.mark.parametrize("fail", [1, 3])
def test_a_planner_timeout_is_retried_and_the_task_done(fail: int):
    sc = scenario()
    planner = TimingOutPlanner(sc, fail=fail)
    tr = api.simulate(sc, planner=planner)
    s = tr.summary
    assert s["tasks_unreachable"] == []
    assert s["tasks_completed"] == 1 and s["mission_completed"] is True
    assert s["planning_timeouts"] == fail
    statuses = [e.data["status"] for e in tr.events_of(ev.PATH_PLANNED)]
    assert statuses == ["timeout"] * fail + ["exact"]
    assert not list(tr.events_of(ev.TASK_UNREACHABLE))


def test_every_plan_timing_out_is_neither_unreachable_nor_completed():
    sc = scenario(
        uavs=(uav("u1", 0, 0), uav("u2", 0, 10)),
        tasks=(Task("a", (30, 0)), Task("b", (30, 10)), Task("c", (30, 20))),
        sim=SimConfig(dt_s=0.1, t_max_s=20, task_radius_m=1.0, separation_m=2.0),
    )
    tr = api.simulate(sc, planner=TimingOutPlanner(sc, fail=10**9))
    s = tr.summary
    assert s["tasks_completed"] == 0 and s["mission_completed"] is False
    assert s["tasks_unreachable"] == [] and s["tasks_open"] == ["a", "b", "c"]
    assert s["planning_timeouts"] >= 2 * 20  # retried about once a second per UAV
    assert [e.type for e in tr.events][-1] == ev.MISSION_TIMED_OUT


def test_separation_is_measured_at_mission_start():
    # 1 m apart at t = 0, flying apart at 4 m/s relative: only t = 0 is closer than 1.4 m
    sc = scenario(
        uavs=(uav("u1", 0, 0, heading_deg=-90), uav("u2", 0, 1, heading_deg=90)),
        tasks=(Task("a", (0, -30)), Task("b", (0, 31))),
    )
    tr = api.simulate(sc)
    assert tr.summary["min_separation_m"] == pytest.approx(1.0)
    lost = list(tr.events_of(ev.SEPARATION_LOST))
    assert lost and lost[0].t_s == 0.0 and lost[0].data["distance_m"] == pytest.approx(1.0)


class Pursuit:
    """An avoider that only steers for the waypoint (no field): flies the plan as drawn."""

    def command(self, situation):  # type: ignore[no-untyped-def]
        s, w = situation.state, situation.waypoint
        if w is None:
            return Command(0.0, s.speed_mps)
        want = math.atan2(w[1] - s.position[1], w[0] - s.position[0])
        err = math.atan2(math.sin(want - s.heading_rad), math.cos(want - s.heading_rad))
        rate = max(
            -situation.spec.max_turn_rate_rad_s,
            min(situation.spec.max_turn_rate_rad_s, err / situation.dt_s),
        )
        return Command(rate, s.speed_mps)


def breach_episodes(tr, obstacles: Sequence[Obstacle], margin: float) -> int:  # type: ignore[no-untyped-def]
    """Slow oracle: entries of each UAV into each obstacle's margin, from the sampled states."""
    n = 0
    for j, _uid in enumerate(tr.uav_ids):
        for o in obstacles:
            shape = o.shape()
            inside = False
            for k in range(len(tr.times)):
                if not tr.alive[k, j]:
                    continue
                d = shape.distance(ShapelyPoint(tr.states[k, j, :2]))
                now = d < margin - 1e-6
                n += int(now and not inside)
                inside = now
    return n


@pytest.mark.parametrize("planned_margin", [0.0, 0.4, 1.5, 3.2])
def test_margin_breaches_are_counted_like_an_oracle_counts_them(planned_margin: float):
    # the planner keeps ``planned_margin`` while the scenario asks for 3 m
    wall = Obstacle("wall", ((10, -10), (14, -10), (14, 8), (10, 8)))
    sc = scenario(margin_m=3.0, obstacles=(wall,), tasks=(Task("t1", (30, 0)),))
    planner = IntersectionPlanner({"wall": wall.shape()}, margin_m=planned_margin)
    tr = api.simulate(sc, planner=planner, avoider=Pursuit())
    s = tr.summary
    assert s["tasks_completed"] == 1
    want = breach_episodes(tr, [wall], 3.0)
    assert s["margin_breaches"] == want
    assert len(list(tr.events_of(ev.MARGIN_BREACHED))) == want
    assert (want > 0) == (s["min_obstacle_clearance_m"] < 3.0 - 1e-6)
    if planned_margin < 3.0:
        assert want >= 1
        e = next(tr.events_of(ev.MARGIN_BREACHED))
        assert e.data["obstacle"] == "wall" and e.data["clearance_m"] < 3.0


def test_a_start_inside_the_margin_is_a_breach():
    wall = Obstacle("wall", ((-5, 2), (5, 2), (5, 4), (-5, 4)))
    sc = scenario(margin_m=3.0, obstacles=(wall,), tasks=(Task("t1", (0, -30)),))
    sc = Scenario(**{**sc.__dict__, "uavs": (uav("u1", 0, 0, heading_deg=-90),)})
    tr = api.simulate(sc)
    first = next(tr.events_of(ev.MARGIN_BREACHED))
    assert first.t_s == 0.0 and first.data["clearance_m"] == pytest.approx(2.0)
    assert tr.summary["min_obstacle_clearance_m"] == pytest.approx(2.0)


@pytest.mark.parametrize("kind", [VehicleKind.FIXED_WING, VehicleKind.MULTIROTOR])
def test_mission_finished_is_an_event_and_uavs_are_sent_to_loiter(kind: VehicleKind):
    sc = scenario(uavs=(uav("u1", 0, 0, kind=kind), uav("u2", 0, 10, kind=kind)))
    tr = api.simulate(sc)
    types = [e.type for e in tr.events]
    assert types[-2:] == [ev.MISSION_FINISHED, ev.MISSION_COMPLETED]
    fin = tr.events[-2]
    assert fin.data["outcome"] == "completed" and fin.data["tasks_completed"] == 1
    order = "hover" if kind is VehicleKind.MULTIROTOR else "loiter"
    assert fin.data["orders"] == {"u1": order, "u2": order}
    assert fin.t_s == pytest.approx(tr.summary["t_end_s"])


def test_mission_finished_when_no_uav_is_left():
    sc = scenario(events=(UAVLostEvent(1.0, "u1"),))
    tr = api.simulate(sc)
    fin = [e for e in tr.events if e.type == ev.MISSION_FINISHED]
    assert len(fin) == 1 and fin[0].data["outcome"] == "incomplete"
    assert fin[0].data["orders"] == {} and fin[0].data["tasks_unreachable"] == ["t1"]
    assert not np.isnan(tr.summary["t_end_s"])


def test_report_and_map_show_the_margin_breaches():
    pytest.importorskip("matplotlib")
    from uavfleet.viz._common import TraceView, new_figure
    from uavfleet.viz.mission_map import MissionArtist
    from uavfleet.viz.report import render_report, report_sections

    wall = Obstacle("wall", ((10, -10), (14, -10), (14, 8), (10, 8)))
    sc = scenario(margin_m=3.0, obstacles=(wall,), tasks=(Task("t1", (30, 0)),))
    planner = IntersectionPlanner({"wall": wall.shape()}, margin_m=0.4)
    tr = api.simulate(sc, planner=planner, avoider=Pursuit())
    n = tr.summary["margin_breaches"]
    assert n >= 1
    page = render_report(tr)
    assert "safety" in report_sections(page)
    safety = page[page.index('id="safety-log"') :]
    safety = safety[: safety.index("</table>")]
    assert safety.count("<td>MarginBreached</td>") == n
    assert f"{n} margin breaches" in page
    fig = new_figure((600, 400))
    artist = MissionArtist(TraceView(tr), fig.add_subplot(1, 1, 1))
    artist.update(float(tr.times[-1]))
    assert len(artist.breaches.get_xdata()) == n
    artist.update(0.0)
    assert len(artist.breaches.get_xdata()) == 0
