"""The simulator's monitor hook (what a ground station's link watchdog uses): a UAV lost and
heard again from outside the scenario, renegotiation each time, and stopping a run."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from uavfleet.scenario import load_scenario
from uavfleet.sim import events as ev
from uavfleet.sim.engine import Simulator
from uavfleet.sim.trace import Trace
from uavfleet.sim.vehicles import SimulatedVehicle
from uavfleet.world import Scenario

ROOT = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario(ROOT / "scenarios" / "paper_flight_nofly.yaml")


class Script:
    """A monitor that reports scripted news at given mission times (s), once each."""

    def __init__(self, news: Sequence[tuple[float, str, str]]) -> None:
        self.news = sorted(news)
        self.calls: list[float] = []

    def __call__(self, t_s: float) -> list[tuple[str, str]]:
        self.calls.append(t_s)
        due = [(k, a) for t, k, a in self.news if t <= t_s + 1e-9]
        self.news = [n for n in self.news if n[0] > t_s + 1e-9]
        return due


def fly(scenario: Scenario, monitor: Script | None) -> Trace:
    drivers = {u.id: SimulatedVehicle(u) for u in scenario.uavs}
    return Simulator(scenario, drivers=drivers, monitor=monitor).run()


def test_lost_then_rejoined_is_renegotiated_each_time(scenario: Scenario) -> None:
    monitor = Script([(10.0, "lost", "uav3"), (30.0, "rejoined", "uav3")])
    tr = fly(scenario, monitor)
    assert monitor.calls[:3] == [0.0, 0.1, 0.2]  # once per tick, at the tick's time
    (lost,) = tr.events_of(ev.UAV_LOST)
    assert lost.t_s == 10.0 and lost.data["uav"] == "uav3"
    held = lost.data["task"]
    assert held is not None  # it was on its way somewhere
    negs = list(tr.events_of(ev.ASSIGNMENT_HELD))
    after_loss = next(n for n in negs if n.t_s >= 10.0)
    assert after_loss.t_s == 10.0 and after_loss.data["trigger"] == "uav_lost"
    assert "uav3" not in after_loss.data["assignment"]
    # the task it held went to another UAV, which did it (or uav3 after it came back)
    taken = [
        e for e in tr.events_of(ev.TASK_ASSIGNED) if e.data["task"] == held and 10.0 <= e.t_s < 30.0
    ]
    assert taken and all(e.data["uav"] != "uav3" for e in taken)
    assert held in {e.data["task"] for e in tr.events_of(ev.TASK_COMPLETED)}
    (back,) = tr.events_of(ev.UAV_REJOINED)
    assert back.t_s == 30.0 and back.data == {"uav": "uav3"}
    rejoin_neg = next(n for n in negs if n.t_s >= 30.0)
    assert rejoin_neg.t_s == 30.0 and rejoin_neg.data["trigger"] == "uav_rejoined"
    assert "uav3" in rejoin_neg.data["assignment"]
    # the trace: uav3 absent while lost, present before and after
    j = tr.uav_ids.index("uav3")
    k_lost, k_back = tr.at(10.0), tr.at(30.0)
    assert tr.alive[: k_lost - 1, j].all()
    assert not tr.alive[k_lost + 1 : k_back - 1, j].any()
    assert np.isnan(tr.states[k_lost + 1 : k_back - 1, j]).all()
    assert tr.alive[k_back + 1 :, j].all()
    # a rejoined UAV starts where it was lost (a simulated one does not move meanwhile)
    p_lost = tr.states[k_lost - 1, j, :2]
    p_back = tr.states[k_back + 1, j, :2]
    assert np.hypot(*(p_back - p_lost)) < 2 * 15 * scenario.sim.dt_s + 1e-6
    assert tr.summary["mission_completed"] is True
    assert tr.summary["tasks_completed"] == 6 and tr.summary["obstacle_intrusions"] == 0
    assert tr.summary["uavs_lost"] == []  # back by the end


def test_lost_for_good_has_its_work_taken_over(scenario: Scenario) -> None:
    tr = fly(scenario, Script([(10.0, "lost", "uav3")]))
    assert tr.summary["mission_completed"] is True and tr.summary["uavs_lost"] == ["uav3"]
    done_by = {e.data["task"]: e.data["uav"] for e in tr.events_of(ev.TASK_COMPLETED)}
    late = [t for t, u in done_by.items() if u == "uav3"]
    assert all(e.t_s <= 10.0 for e in tr.events_of(ev.TASK_COMPLETED) if e.data["task"] in late)


def test_news_about_unknown_or_alive_uavs_changes_nothing(scenario: Scenario) -> None:
    plain = fly(scenario, None)
    noisy = fly(scenario, Script([(5.0, "rejoined", "uav1"), (6.0, "lost", "ghost")]))
    assert noisy.fingerprint() == plain.fingerprint()


def test_stop_ends_the_run_with_a_partial_trace(scenario: Scenario) -> None:
    tr = fly(scenario, Script([(5.0, "stop", "interrupted")]))
    assert tr.times[-1] == pytest.approx(5.0)
    last = tr.events[-1]
    assert last.type == ev.MISSION_STOPPED and last.data == {"reason": "interrupted"}
    assert not list(tr.events_of(ev.MISSION_TIMED_OUT))
    assert tr.summary["mission_completed"] is False and tr.summary["t_end_s"] == 5.0


def test_unknown_news_is_a_bug_in_the_monitor(scenario: Scenario) -> None:
    with pytest.raises(ValueError, match="unknown news 'exploded'"):
        fly(scenario, Script([(1.0, "exploded", "uav1")]))


def test_same_news_same_trace(scenario: Scenario) -> None:
    news = [(12.0, "lost", "uav1"), (25.0, "rejoined", "uav1")]
    assert fly(scenario, Script(news)).fingerprint() == fly(scenario, Script(news)).fingerprint()
