"""The scenario file's ``environment:`` section: off by default, parsed into
:class:`~uavfleet.environment.EnvironmentConfig`, validated field by field (exit status 2,
the field named), written back unchanged, and summarised by ``uavfleet validate``."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.cli import run
from uavfleet.environment import (
    CommsConfig,
    DetectionConfig,
    EnvironmentConfig,
    NavigationConfig,
    WindConfig,
)
from uavfleet.errors import ScenarioError
from uavfleet.scenario import parse_scenario, scenario_to_dict, scenario_to_yaml
from uavfleet.scenario.schema import (
    CommsModel,
    DetectionModel,
    EnvironmentModel,
    NavigationModel,
    WindModel,
)


def minimal(**over: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "schema_version": 1,
        "name": "mini",
        "uavs": [
            {"id": "u1", "position": [0, 0], "speed_mps": 15},
            {"id": "u2", "position": [0, 9], "speed_mps": 8, "kind": "multirotor"},
        ],
        "tasks": [{"id": "t1", "position": [10, 0]}],
    }
    d.update(over)
    return d


def problems(data: Any) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(data)
    return [str(p) for p in ei.value.problems]


ISSUE_EXAMPLE = {
    "wind": {"speed_mps": 5, "from_deg": 270, "gust_mps": 1.5},
    "navigation": {"position_sigma_m": 1.0, "heading_sigma_deg": 2.0},
    "comms": {"loss": 0.1, "latency_s": 0.2},
    "detection": {"probability": 0.9},
}


def test_off_by_default() -> None:
    s = parse_scenario(minimal())
    assert s.environment == EnvironmentConfig()
    assert not s.environment.enabled
    assert "environment" not in scenario_to_dict(s)


def test_the_issue_example_is_parsed() -> None:
    e = parse_scenario(minimal(environment=ISSUE_EXAMPLE)).environment
    assert e.wind == WindConfig(speed_mps=5.0, from_deg=270.0, gust_mps=1.5)
    assert e.navigation == NavigationConfig(position_sigma_m=1.0, heading_sigma_deg=2.0)
    assert e.comms == CommsConfig(loss=0.1, latency_s=0.2)
    assert e.detection == DetectionConfig(probability=0.9)
    assert e.enabled


@pytest.mark.parametrize(
    ("model", "config"),
    [
        (WindModel, WindConfig),
        (NavigationModel, NavigationConfig),
        (CommsModel, CommsConfig),
        (DetectionModel, DetectionConfig),
        (EnvironmentModel, EnvironmentConfig),
    ],
)
def test_sections_mirror_the_dataclasses(model: Any, config: Any) -> None:
    assert list(model.model_fields) == [f.name for f in fields(config)]
    if model is not EnvironmentModel:
        default, m = config(), model()
        for name in model.model_fields:
            assert getattr(m, name) == getattr(default, name), name


@pytest.mark.parametrize(
    ("section", "path"),
    [
        ({"wind": {"speed_mps": -1}}, "environment.wind.speed_mps"),
        ({"wind": {"gust_mps": 60}}, "environment.wind.gust_mps"),
        ({"wind": {"from_deg": 400}}, "environment.wind.from_deg"),
        ({"wind": {"length_scale_m": 0}}, "environment.wind.length_scale_m"),
        ({"navigation": {"position_sigma_m": -0.1}}, "environment.navigation.position_sigma_m"),
        ({"navigation": {"heading_sigma_deg": 91}}, "environment.navigation.heading_sigma_deg"),
        ({"navigation": {"correlation_s": -1}}, "environment.navigation.correlation_s"),
        ({"comms": {"loss": 1.01}}, "environment.comms.loss"),
        ({"comms": {"latency_s": -0.2}}, "environment.comms.latency_s"),
        ({"detection": {"probability": 2}}, "environment.detection.probability"),
    ],
)
def test_out_of_range_values_name_their_field(section: Any, path: str) -> None:
    got = problems(minimal(environment=section))
    assert len(got) == 1 and got[0].startswith(path + ":"), got


def test_every_bad_value_is_reported_at_once() -> None:
    got = problems(minimal(environment={"comms": {"loss": 2}, "detection": {"probability": -1}}))
    assert [g.split(":")[0] for g in got] == [
        "environment.comms.loss",
        "environment.detection.probability",
    ]


def test_types_and_keys_are_strict() -> None:
    assert problems(minimal(environment={"wind": {"speed_mps": "5"}}))[0].startswith(
        "environment.wind.speed_mps"
    )
    assert problems(minimal(environment={"wind": {"speed_mps": True}}))[0].startswith(
        "environment.wind.speed_mps"
    )
    got = problems(minimal(environment={"wnd": {}}))
    assert got[0].startswith("environment.wnd: unknown key")
    assert "did you mean 'wind'" in got[0]
    assert problems(minimal(environment={"wind": {"speed_mps": float("nan")}}))


def test_wind_must_be_slower_than_every_uav() -> None:
    # 8 m/s is u2's speed: a multirotor at full speed into it would stand still
    got = problems(minimal(environment={"wind": {"speed_mps": 8}}))
    assert len(got) == 1
    assert got[0].startswith("environment.wind.speed_mps: 8 m/s is not below uavs[1] (u2)")
    parse_scenario(minimal(environment={"wind": {"speed_mps": 7.9}}))


env_values = st.fixed_dictionaries(
    {},
    optional={
        "wind": st.fixed_dictionaries(
            {},
            optional={
                "speed_mps": st.floats(0, 7.5),
                "from_deg": st.floats(-360, 360),
                "gust_mps": st.floats(0, 50),
                "length_scale_m": st.floats(1, 1e5),
            },
        ),
        "navigation": st.fixed_dictionaries(
            {},
            optional={
                "position_sigma_m": st.floats(0, 1e3),
                "heading_sigma_deg": st.floats(0, 90),
                "correlation_s": st.floats(0, 1e4),
            },
        ),
        "comms": st.fixed_dictionaries(
            {}, optional={"loss": st.floats(0, 1), "latency_s": st.floats(0, 600)}
        ),
        "detection": st.fixed_dictionaries({}, optional={"probability": st.floats(0, 1)}),
    },
)


@settings(max_examples=100, deadline=None)
@given(env_values)
def test_any_valid_section_round_trips(env: dict[str, Any]) -> None:
    s = parse_scenario(minimal(environment=env))
    d = scenario_to_dict(s)
    assert parse_scenario(d) == s
    assert parse_scenario(yaml.safe_load(scenario_to_yaml(s))) == s
    assert parse_scenario(json.loads(json.dumps(d))) == s
    assert parse_scenario(scenario_to_dict(s, full=True)) == s


def _write(tmp_path: Path, env: dict[str, Any]) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(minimal(environment=env)), encoding="utf-8")
    return p


def test_validate_summarises_the_disturbances(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(["validate", str(_write(tmp_path, ISSUE_EXAMPLE))]) == 0
    out = capsys.readouterr().out
    assert (
        "environment: wind 5 m/s from 270 deg, gusts 1.5 m/s; navigation noise 1 m, 2 deg; "
        "message loss 0.1, latency 0.2 s; detection probability 0.9"
    ) in out
    assert run(["validate", str(_write(tmp_path, {}))]) == 0
    assert "environment" not in capsys.readouterr().out


def test_validate_exits_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = _write(tmp_path, {"detection": {"probability": 1.5}})
    assert run(["validate", str(p)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert "environment.detection.probability: must be within [0, 1], got 1.5" in err
    assert "Traceback" not in err
