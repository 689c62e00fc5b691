"""The scenario fields of flyable plans: ``uavs[].min_turn_radius_m`` and ``planning.flyable``
(defaults, conversion, round trips, and bad values named by field and UAV id)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.errors import ScenarioError
from uavfleet.scenario import check_scenario, parse_scenario, scenario_to_dict
from uavfleet.world import PlanningConfig, Scenario, Task, UAVSpec, VehicleKind


def file(uav: dict[str, Any], **over: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "schema_version": 1,
        "name": "fly",
        "uavs": [{"id": "u1", "position": [0, 0], "speed_mps": 10, **uav}],
        "tasks": [{"id": "t1", "position": [100, 0]}],
    }
    d.update(over)
    return d


def problems(data: dict[str, Any]) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(data)
    return [str(p) for p in ei.value.problems]


def test_defaults_are_flyable_with_the_speed_over_turn_rate() -> None:
    s = parse_scenario(file({"max_turn_rate_dps": 20}))
    assert s.planning.flyable is True
    assert PlanningConfig().flyable is True
    u = s.uavs[0]
    assert u.turn_radius_m is None
    assert u.min_turn_radius_m == pytest.approx(10 / math.radians(20))
    assert "min_turn_radius_m" not in scenario_to_dict(s)["uavs"][0]
    assert "planning" not in scenario_to_dict(s)  # the default is not written


def test_explicit_radius_and_flyable_off_are_read_and_written_back() -> None:
    s = parse_scenario(
        file({"max_turn_rate_dps": 20, "min_turn_radius_m": 60}, planning={"flyable": False})
    )
    assert s.uavs[0].turn_radius_m == 60.0
    assert s.uavs[0].min_turn_radius_m == 60.0
    assert s.planning.flyable is False
    d = scenario_to_dict(s)
    assert d["uavs"][0]["min_turn_radius_m"] == 60.0
    assert d["planning"] == {"flyable": False}
    assert parse_scenario(d) == s


def test_radius_equal_to_speed_over_turn_rate_is_valid() -> None:
    w = math.radians(40.0)
    s = parse_scenario(file({"min_turn_radius_m": 10 / w}))
    assert s.uavs[0].min_turn_radius_m == pytest.approx(10 / w)


@pytest.mark.parametrize(
    ("uav", "expect"),
    [
        ({"min_turn_radius_m": 5}, "uavs[0] (u1).min_turn_radius_m: 5 m is below"),
        ({"min_turn_radius_m": 0}, "uavs[0] (u1).min_turn_radius_m: must be > 0 m"),
        ({"min_turn_radius_m": -3}, "uavs[0] (u1).min_turn_radius_m: must be > 0 m"),
        ({"min_turn_radius_m": 1e9}, "uavs[0] (u1).min_turn_radius_m: must be <= 100000 m"),
        ({"min_turn_radius_m": "big"}, "uavs[0] (u1).min_turn_radius_m: expected a number"),
        ({"min_turn_radius_m": True}, "uavs[0] (u1).min_turn_radius_m: expected a number"),
        (
            {"min_turn_radius_m": 20, "kind": "multirotor"},
            "uavs[0] (u1).min_turn_radius_m: only for kind: fixed_wing",
        ),
    ],
)
def test_bad_radius_names_the_field_and_the_uav(uav: dict[str, Any], expect: str) -> None:
    got = problems(file(uav))
    assert any(p.startswith(expect) for p in got), got


def test_bad_flyable_names_the_field() -> None:
    for bad in ("yes", 1, None):
        got = problems(file({}, planning={"flyable": bad}))
        assert any(p.startswith("planning.flyable: expected true or false") for p in got), got


def test_a_radius_in_code_is_checked_like_one_in_a_file() -> None:
    """A scenario built in code gets the same check; the message names the UAV (the path
    has only its index there)."""
    s = Scenario(
        name="code",
        margin_m=2.0,
        uavs=(
            UAVSpec("alpha", (0.0, 0.0), 0.0, 10.0, turn_radius_m=30.0),
            UAVSpec("bravo", (0.0, 50.0), 0.0, 10.0, max_turn_rate_rad_s=0.2, turn_radius_m=30.0),
        ),
        tasks=(Task("t1", (100.0, 0.0)),),
    )
    got = check_scenario(s)
    assert [p.path for p in got] == ["uavs[1].min_turn_radius_m"]
    assert "'bravo'" in got[0].message and "50 m" in got[0].message
    assert check_scenario(replace(s, uavs=s.uavs[:1])) == []


@settings(max_examples=60, deadline=None)
@given(
    speed=st.floats(0.5, 300.0),
    rate_dps=st.floats(1.0, 360.0),
    factor=st.floats(0.2, 5.0),
)
def test_radius_is_valid_exactly_when_not_below_speed_over_turn_rate(
    speed: float, rate_dps: float, factor: float
) -> None:
    least = speed / math.radians(rate_dps)
    radius = factor * least
    data = file(
        {"speed_mps": speed, "max_turn_rate_dps": rate_dps, "min_turn_radius_m": radius},
        tasks=[{"id": "t1", "position": [1e4, 0]}],
    )
    if radius > 1e5:
        return
    if factor >= 1.0 + 1e-6:
        s = parse_scenario(data)
        assert s.uavs[0].min_turn_radius_m == radius
        assert s.uavs[0].kind is VehicleKind.FIXED_WING
    elif factor <= 1.0 - 1e-6:
        got = problems(data)
        assert any(p.startswith("uavs[0] (u1).min_turn_radius_m:") for p in got), got
