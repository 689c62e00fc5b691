"""The planners' allowance beyond the margin in an imperfect world gives way to the tasks:
a task the margin itself allows is never made unreachable by it."""

from __future__ import annotations

import dataclasses

import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavfleet import api
from uavfleet.environment import CommsConfig, EnvironmentConfig, NavigationConfig, WindConfig
from uavfleet.geometry.inflate import offset_polygon
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.disturbances import planning_allowance_m, planning_scenario, task_room_m

WORLD = EnvironmentConfig(
    wind=WindConfig(speed_mps=5.0, from_deg=270.0, gust_mps=1.5),
    navigation=NavigationConfig(position_sigma_m=1.0, heading_sigma_deg=2.0, correlation_s=5.0),
    comms=CommsConfig(loss=0.1, latency_s=0.2),
)


def _outside(scenario, margin: float) -> list[bool]:  # type: ignore[no-untyped-def]
    """Whether each task lies outside every obstacle inflated by ``margin`` as the
    planners inflate it (the slow, direct check)."""
    grown = [
        offset_polygon(shapely.Polygon(o.polygon, o.holes), margin) for o in scenario.obstacles
    ]
    return [all(not g.intersects(shapely.Point(t.position)) for g in grown) for t in scenario.tasks]


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), multirotor=st.booleans())
def test_the_allowance_never_shuts_a_task_the_margin_allows(seed: int, multirotor: bool) -> None:
    s = generate_scenario(
        4,
        10,
        8,
        0,
        seed,
        kind="multirotor" if multirotor else "fixed_wing",
        speed_mps=8.0 if multirotor else 15.0,
        margin=5.0,
    )
    s = dataclasses.replace(s, environment=WORLD)
    plans = planning_scenario(s)
    extra = plans.margin_m - s.margin_m
    assert -1e-9 <= extra <= planning_allowance_m(WORLD) + 1e-9
    assert extra == pytest.approx(min(planning_allowance_m(WORLD), max(0.0, task_room_m(s))))
    bare, wide = _outside(s, s.margin_m), _outside(s, plans.margin_m)
    assert all(w for b, w in zip(bare, wide, strict=True) if b)


def test_a_task_near_a_wall_is_flown_in_an_imperfect_world() -> None:
    """A generated multirotor map with a task 7.6 m from a wall (margin 5 m, allowance
    5.3 m): every run left it undone, declared unreachable at the start, before the
    allowance gave way to it."""
    s = generate_scenario(
        4, 10, 8, 2, 31, kind="multirotor", speed_mps=8.0, margin=5.0, name="near-wall"
    )
    s = dataclasses.replace(s, environment=WORLD)
    assert task_room_m(s) < planning_allowance_m(WORLD)  # the case this test is about
    trace = api.simulate(s, seed=1)
    summary = trace.summary
    assert summary["tasks_completed"] == summary["tasks_total"] == 10
    assert summary["obstacle_intrusions"] == 0
