"""The run's disturbances (uavfleet.sim.disturbances) and detection in sensing
(uavfleet.sim.knowledge): position broadcasts are delayed exactly, lost at the stated
rate (binomial bounds) and dead-reckoned from the last one received; streams depend on
the seed and the UAV, not on who else asks; a detection probability of 0 never detects."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from uavfleet.environment import (
    CommsConfig,
    DetectionConfig,
    EnvironmentConfig,
    NavigationConfig,
    SeedTree,
    WindConfig,
)
from uavfleet.sim.disturbances import Disturbances, PositionLinks, PositionReport, report
from uavfleet.sim.knowledge import Knowledge
from uavfleet.world import PopUp, SimConfig, UAVState

IDS = ("a", "b", "c")


def reports(t: float) -> list[PositionReport]:
    """Each UAV at x = 10 t + i, flying east at 10 m/s."""
    return [PositionReport(u, t, (10.0 * t + i, float(i)), (10.0, 0.0)) for i, u in enumerate(IDS)]


def links(loss: float, latency: float, seed: int = 1) -> PositionLinks:
    return PositionLinks(CommsConfig(loss, latency), IDS, SeedTree(seed), reports(0.0))


@pytest.mark.parametrize("latency_ticks", [0, 1, 3, 7])
def test_reports_arrive_exactly_latency_late(latency_ticks: int) -> None:
    dt = 0.1
    pl = links(0.0, latency_ticks * dt)
    for k in range(30):
        t = k * dt
        pl.broadcast(t, reports(t))
        got = pl.known("a", t)
        assert set(got) == {"b", "c"}
        pos, vel, age = got["b"]
        sent = max(0, k - latency_ticks) * dt
        assert age == pytest.approx(t - sent, abs=1e-9)
        # dead reckoning from the report sent at `sent` lands on the truth (constant velocity)
        assert pos == pytest.approx((10.0 * t + 1, 1.0), abs=1e-9)
        assert vel == (10.0, 0.0)


def test_total_loss_leaves_only_the_start_positions() -> None:
    pl = links(1.0, 0.0)
    for k in range(50):
        pl.broadcast(k * 0.1, reports(k * 0.1))
    assert pl.dropped == pl.sent == 50 * 6
    _, _, age = pl.known("c", 4.9)["a"]
    assert age == pytest.approx(4.9)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.01, 0.99), st.integers(0, 2**32))
def test_loss_rate_within_binomial_bounds(loss: float, seed: int) -> None:
    pl = links(loss, 0.0, seed)
    for k in range(300):
        pl.broadcast(k * 0.1, reports(k * 0.1))
    lo, hi = stats.binom.interval(1 - 1e-6, pl.sent, loss)
    assert lo <= pl.dropped <= hi


def test_a_lost_uav_sends_nothing_and_receives_nothing() -> None:
    pl = links(0.0, 0.0)
    pl.broadcast(1.0, [p for p in reports(1.0) if p.sender != "b"])
    assert pl.known("a", 1.0)["b"][2] == pytest.approx(1.0)  # still the start report
    assert pl.known("a", 1.0)["c"][2] == 0.0
    assert pl.known("b", 1.0)["a"][2] == pytest.approx(1.0)


def start_states() -> list[UAVState]:
    return [UAVState(u, 0.0, (float(i), 0.0), 0.0, 10.0) for i, u in enumerate(IDS)]


def test_everything_off_draws_nothing_and_changes_nothing() -> None:
    d = Disturbances(EnvironmentConfig(), start_states(), seed=5)
    assert d.wind is d.navigation is d.detectors is d.positions is None
    s = start_states()[1]
    assert d.believed(s) is s
    assert d.detects("a")
    assert d.advance_wind(0.1, {"a": 10.0}) == {}


def test_streams_depend_on_seed_and_uav_not_on_the_rest_of_the_fleet() -> None:
    env = EnvironmentConfig(
        wind=WindConfig(speed_mps=3.0, gust_mps=1.0),
        navigation=NavigationConfig(position_sigma_m=1.0, heading_sigma_deg=2.0),
    )
    full = Disturbances(env, start_states(), seed=9)
    alone = Disturbances(env, [start_states()[2]], seed=9)
    other = Disturbances(env, start_states(), seed=10)
    for _ in range(20):
        wf = full.advance_wind(0.1, dict.fromkeys(IDS, 10.0))
        wa = alone.advance_wind(0.1, {"c": 10.0})
        wo = other.advance_wind(0.1, dict.fromkeys(IDS, 10.0))
        assert wf["c"] == wa["c"]
        assert wf["c"] != wo["c"]
        sc = start_states()[2]
        assert full.believed(sc) == alone.believed(sc)
        assert full.believed(sc) != other.believed(sc)
        full.advance_navigation(0.1)
        alone.advance_navigation(0.1)
        other.advance_navigation(0.1)


def test_report_velocity_is_course_times_ground_speed() -> None:
    r = report(UAVState("x", 2.0, (1.0, 2.0), math.pi / 2, 4.0))
    assert r.velocity == pytest.approx((0.0, 4.0))
    assert r.at(3.0) == pytest.approx((1.0, 6.0))


@pytest.mark.parametrize("share", [True, False])
def test_detection_probability_zero_never_detects(share: bool) -> None:
    popup = PopUp("p", ((5.0, -1.0), (7.0, -1.0), (6.0, 1.0)), appears_s=0.0)
    kn = Knowledge([popup], SimConfig(sensor_range_m=20.0, share_detections=share))
    kn.appear(0.0, "p")
    d = Disturbances(EnvironmentConfig(detection=DetectionConfig(0.0)), start_states(), seed=3)
    for k in range(1000):
        got = list(kn.sense(k * 0.1, {u: (0.0, 0.0) for u in IDS}, d.detects))
        assert got == []
    assert not kn.tracks["p"].known


def test_detection_probability_is_drawn_per_uav_per_tick() -> None:
    """With p = 0.2 and one UAV in range, the first detection comes on a geometric tick."""
    popup = PopUp("p", ((5.0, -1.0), (7.0, -1.0), (6.0, 1.0)), appears_s=0.0)
    firsts = []
    for seed in range(300):
        kn = Knowledge([popup], SimConfig(sensor_range_m=20.0))
        kn.appear(0.0, "p")
        d = Disturbances(EnvironmentConfig(detection=DetectionConfig(0.2)), start_states(), seed)
        for k in range(10_000):
            if list(kn.sense(k * 0.1, {"a": (0.0, 0.0)}, d.detects)):
                firsts.append(k + 1)
                break
    mean = sum(firsts) / len(firsts)
    assert len(firsts) == 300
    assert 4.0 < mean < 6.2  # 1 / 0.2 = 5 ticks; sd of the mean about 0.26
