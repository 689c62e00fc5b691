"""The disturbance models against their theory: turbulence and navigation errors have the
stated standard deviation and correlation whatever the step, the channel loses the stated
fraction (binomial bounds) and delays exactly, and one seed gives one stream per name."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from uavfleet.environment import (
    CommsConfig,
    DetectionConfig,
    Detector,
    EnvironmentConfig,
    LossyChannel,
    NavigationConfig,
    NavigationNoise,
    SeedTree,
    WindConfig,
    WindField,
    config_problems,
)


@pytest.mark.parametrize(
    ("from_deg", "east", "north"),
    [(270.0, 1.0, 0.0), (90.0, -1.0, 0.0), (0.0, 0.0, -1.0), (180.0, 0.0, 1.0)],
)
def test_wind_blows_away_from_where_it_comes_from(
    from_deg: float, east: float, north: float
) -> None:
    vx, vy = WindConfig(speed_mps=5.0, from_deg=from_deg).steady_mps
    assert (vx, vy) == pytest.approx((5 * east, 5 * north), abs=1e-12)


@pytest.mark.parametrize("dt", [0.05, 0.5])
def test_turbulence_has_the_stated_sigma_and_correlation_at_any_step(dt: float) -> None:
    cfg = WindConfig(speed_mps=3.0, from_deg=270.0, gust_mps=1.5, length_scale_m=100.0)
    wind = WindField(cfg, ["u1"], SeedTree(11))
    v = 20.0
    xs = np.array([wind.step(dt, {"u1": v})["u1"] for _ in range(40_000)])
    gust = xs - np.array(cfg.steady_mps)
    assert gust.std(axis=0) == pytest.approx([1.5, 1.5], rel=0.06)
    a = math.exp(-dt * v / 100.0)
    for k in (0, 1):
        r = np.corrcoef(gust[:-1, k], gust[1:, k])[0, 1]
        assert r == pytest.approx(a, abs=0.02)
    assert gust.mean(axis=0) == pytest.approx([0.0, 0.0], abs=0.15)


def test_white_navigation_noise_is_uncorrelated_and_correlated_noise_is_not() -> None:
    ids = ["u1"]
    white = NavigationNoise(
        NavigationConfig(position_sigma_m=1.0, heading_sigma_deg=2.0), ids, SeedTree(3)
    )
    slow = NavigationNoise(
        NavigationConfig(position_sigma_m=1.0, heading_sigma_deg=2.0, correlation_s=5.0),
        ids,
        SeedTree(3),
    )

    def series(n: NavigationNoise) -> np.ndarray:
        out = []
        for _ in range(20_000):
            n.step(0.1)
            (x, y), h = n.believed("u1", (0.0, 0.0), 0.0)
            out.append((x, y, h))
        return np.array(out)

    w, s = series(white), series(slow)
    assert w[:, :2].std(axis=0) == pytest.approx([1.0, 1.0], rel=0.05)
    assert math.degrees(w[:, 2].std()) == pytest.approx(2.0, rel=0.05)
    assert abs(np.corrcoef(w[:-1, 0], w[1:, 0])[0, 1]) < 0.03
    assert np.corrcoef(s[:-1, 0], s[1:, 0])[0, 1] == pytest.approx(math.exp(-0.1 / 5.0), abs=0.01)


@settings(deadline=None, max_examples=30)
@given(st.floats(0.01, 0.9), st.integers(0, 2**32))
def test_channel_loses_the_stated_fraction(p: float, seed: int) -> None:
    ch: LossyChannel[int] = LossyChannel(CommsConfig(loss=p), SeedTree(seed).rng("comms"))
    n = 2000
    kept = sum(ch.send(0.0, i) for i in range(n))
    lo, hi = stats.binom.ppf([1e-6, 1 - 1e-6], n, 1 - p)
    assert lo <= kept <= hi
    assert ch.dropped == n - kept and ch.sent == n


def test_channel_delays_exactly_and_keeps_order() -> None:
    ch: LossyChannel[str] = LossyChannel(CommsConfig(latency_s=0.2), SeedTree(1).rng("c"))
    ch.send(1.0, "a")
    ch.send(1.0, "b")
    ch.send(1.1, "c")
    assert ch.deliver(1.19) == []
    assert ch.deliver(1.2) == ["a", "b"]
    assert ch.in_flight == 1 and ch.deliver(5.0) == ["c"]


def test_detector_probability() -> None:
    d = Detector(DetectionConfig(probability=0.9), SeedTree(5).rng("detection"))
    n = 5000
    hits = sum(d.detects() for _ in range(n))
    lo, hi = stats.binom.ppf([1e-6, 1 - 1e-6], n, 0.9)
    assert lo <= hits <= hi
    assert all(Detector(DetectionConfig(), np.random.default_rng(0)).detects() for _ in range(10))


def test_seed_tree_streams_depend_on_seed_and_name_only() -> None:
    a, b = SeedTree(42), SeedTree(42)
    b.rng("x")  # another creation order
    assert a.rng("wind/uav1").random(5).tolist() == b.rng("wind/uav1").random(5).tolist()
    assert a.rng("wind/uav1").random() != a.rng("wind/uav2").random()
    assert SeedTree(42).rng("n").random() != SeedTree(43).rng("n").random()
    with pytest.raises(ValueError):
        SeedTree(-1)


def test_everything_is_off_by_default_and_bad_values_name_the_field() -> None:
    assert not EnvironmentConfig().enabled
    assert EnvironmentConfig(comms=CommsConfig(loss=0.1)).enabled
    bad = EnvironmentConfig(wind=WindConfig(speed_mps=float("nan")), comms=CommsConfig(loss=1.5))
    fields = [f for f, _ in config_problems(bad)]
    assert fields == ["environment.wind.speed_mps", "environment.comms.loss"]
    assert config_problems(EnvironmentConfig()) == []
