"""Loading, converting and writing scenario files (uavfleet.scenario.load / schema)."""

from __future__ import annotations

import json
import math
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.errors import ScenarioError
from uavfleet.scenario import (
    dump_scenario,
    load_scenario,
    parse_scenario,
    scenario_to_dict,
    scenario_to_yaml,
)
from uavfleet.scenario.load import degrees_exact, format_loc
from uavfleet.scenario.schema import (
    IGNORED_KEYS,
    AssignmentModel,
    AvoidanceModel,
    PlanningModel,
    SimModel,
)
from uavfleet.world import (
    DEFAULT_TURN_RATE_RAD_S,
    AssignmentConfig,
    AvoidanceConfig,
    Origin,
    PlanningConfig,
    SimConfig,
    TaskAddedEvent,
    UAVLostEvent,
    VehicleKind,
)

ROOT = Path(__file__).parent.parent
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))


def minimal(**over: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "schema_version": 1,
        "name": "mini",
        "uavs": [{"id": "u1", "position": [0, 0], "speed_mps": 5}],
        "tasks": [{"id": "t1", "position": [10, 0]}],
    }
    d.update(over)
    return d


def problems(data: Any) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(data)
    return [str(p) for p in ei.value.problems]


# -- conversion --------------------------------------------------------------------------


def test_minimal_file_gets_documented_defaults() -> None:
    s = parse_scenario(minimal())
    assert s.margin_m == 2.0
    assert s.sim == SimConfig() and s.planning == PlanningConfig()
    assert s.assignment == AssignmentConfig() and s.avoidance == AvoidanceConfig()
    u = s.uavs[0]
    assert u.kind is VehicleKind.FIXED_WING
    assert u.max_turn_rate_rad_s == DEFAULT_TURN_RATE_RAD_S[VehicleKind.FIXED_WING]
    assert u.heading_rad == 0.0 and u.capabilities == frozenset()
    assert s.origin is None and s.area_m is None and s.description == ""


def test_multirotor_default_turn_rate_and_degrees_to_radians() -> None:
    s = parse_scenario(
        minimal(
            uavs=[
                {"id": "a", "position": [0, 0], "speed_mps": 3, "kind": "multirotor"},
                {
                    "id": "b",
                    "position": [5, 5],
                    "speed_mps": 3,
                    "heading_deg": 90,
                    "max_turn_rate_dps": 30,
                },
            ]
        )
    )
    assert s.uavs[0].max_turn_rate_rad_s == DEFAULT_TURN_RATE_RAD_S[VehicleKind.MULTIROTOR]
    assert s.uavs[1].heading_rad == pytest.approx(math.pi / 2)
    assert s.uavs[1].max_turn_rate_rad_s == pytest.approx(math.pi / 6)
    assert s.uavs[1].min_turn_radius_m == pytest.approx(3 / (math.pi / 6))


@pytest.mark.parametrize(
    ("model", "config"),
    [
        (AssignmentModel, AssignmentConfig),
        (PlanningModel, PlanningConfig),
        (AvoidanceModel, AvoidanceConfig),
        (SimModel, SimConfig),
    ],
)
def test_config_sections_mirror_the_dataclasses(model: Any, config: Any) -> None:
    ignored = {k for _, k in IGNORED_KEYS} if model is AssignmentModel else set()
    names = [k for k in model.model_fields if k not in ignored]
    assert names == [f.name for f in fields(config)]
    default = config()
    m = model()
    for name in names:
        assert getattr(m, name) == getattr(default, name), name


def test_an_old_file_setting_assignment_budget_s_loads_with_a_warning() -> None:
    """``assignment.budget_s`` is read by nothing: a file that sets it loads (warned), runs
    as without it, and is written back without it."""
    plain = parse_scenario(minimal())
    with pytest.warns(FutureWarning, match=r"assignment\.budget_s is ignored"):
        old = parse_scenario(minimal(assignment={"budget_s": 0.05}))
    assert old == plain
    assert "budget_s" not in scenario_to_dict(old, full=True)["assignment"]
    with pytest.raises(ScenarioError, match=r"assignment\.budget_s"):
        parse_scenario(minimal(assignment={"budget_s": "soon"}))  # still a number


def test_events_origin_and_config_are_converted() -> None:
    s = parse_scenario(
        minimal(
            origin={"lat_deg": 36.37, "lon_deg": 127.36},
            events=[
                {"at_s": 80, "type": "uav_lost", "uav": "u1"},
                {"at_s": 40, "type": "task_added", "task": {"id": "t2", "position": [3, 4]}},
            ],
            sim={"dt_s": 0.05, "sensing": False},
            assignment={"character_costs": {"camera": 5}},
        )
    )
    assert s.origin == Origin(36.37, 127.36, 0.0)
    assert s.events == (
        UAVLostEvent(80.0, "u1"),
        TaskAddedEvent(40.0, s.task("t2")),
    )
    assert s.task("t2").position == (3.0, 4.0)
    assert s.sim.dt_s == 0.05 and s.sim.sensing is False
    assert dict(s.assignment.character_costs) == {"camera": 5.0}


# -- structural errors -------------------------------------------------------------------


def test_unknown_keys_get_a_hint_at_every_level() -> None:
    got = problems(
        minimal(
            margn_m=2,
            uavs=[{"id": "u1", "position": [0, 0], "speed_mps": 5, "headng_deg": 3}],
            sim={"sensor_rang_m": 3},
            zzz=1,
        )
    )
    assert "margn_m: unknown key; did you mean 'margin_m'?" in got
    assert "uavs[0] (u1).headng_deg: unknown key; did you mean 'heading_deg'?" in got
    assert "sim.sensor_rang_m: unknown key; did you mean 'sensor_range_m'?" in got
    assert any(p.startswith("zzz: unknown key (known keys: schema_version, name") for p in got)


def test_type_errors_are_all_reported_at_once() -> None:
    got = problems(
        minimal(
            uavs=[{"id": "u1", "position": [0, True], "speed_mps": "5", "kind": "blimp"}],
            tasks=[{"id": "t1", "position": [1, 2, 3]}, {"position": [1, 2]}],
            area_m=[0, 0, 10],
        )
    )
    paths = {p.split(":")[0] for p in got}
    assert paths == {
        "uavs[0] (u1).position[1]",
        "uavs[0] (u1).speed_mps",
        "uavs[0] (u1).kind",
        "tasks[0] (t1).position",
        "tasks[1].id",
        "area_m",
    }


def test_booleans_and_strings_are_not_numbers() -> None:
    got = problems(minimal(margin_m=True, sim={"dt_s": "0.1", "sensing": 1}))
    assert "margin_m: expected a number, got True" in got
    assert "sim.dt_s: expected a number, got '0.1'" in got
    assert "sim.sensing: expected true or false, got 1" in got


def test_non_finite_numbers_are_rejected() -> None:
    got = problems(minimal(margin_m=math.inf, tasks=[{"id": "t", "position": [math.nan, 0]}]))
    assert "margin_m: must be a finite number, got inf" in got
    assert "tasks[0] (t).position[0]: must be a finite number, got nan" in got


def test_wrong_schema_version_stops_early() -> None:
    got = problems({"schema_version": 7, "whatever": 1})
    assert got == ["schema_version: unsupported version 7; this uavfleet reads schema_version 1"]


def test_top_level_must_be_a_mapping() -> None:
    assert problems([1, 2]) == ["expected a mapping of keys, got a list"]


def test_event_needs_its_own_keys() -> None:
    got = problems(
        minimal(
            events=[
                {"at_s": 1, "type": "uav_lost", "task": {"id": "x", "position": [0, 0]}},
                {"at_s": 1, "type": "task_added", "uav": "u1"},
            ]
        )
    )
    assert "events[0].uav: required for type 'uav_lost'" in got
    assert "events[0].task: not allowed for type 'uav_lost'" in got
    assert "events[1].task: required for type 'task_added'" in got
    assert "events[1].uav: not allowed for type 'task_added'" in got


def test_format_loc() -> None:
    assert format_loc(("uavs", 2, "speed_mps")) == "uavs[2].speed_mps"
    assert format_loc(("obstacles", 0, "polygon", 3, 1)) == "obstacles[0].polygon[3][1]"
    assert format_loc(()) == ""


# -- files -------------------------------------------------------------------------------


def test_json_and_yaml_load_alike(tmp_path: Path) -> None:
    data = minimal(margin_m=1.5)
    (tmp_path / "a.json").write_text(json.dumps(data))
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(data))
    (tmp_path / "noext").write_text(json.dumps(data))
    a = load_scenario(tmp_path / "a.json")
    assert a == load_scenario(tmp_path / "a.yaml") == load_scenario(tmp_path / "noext")
    assert a.margin_m == 1.5


def test_file_errors_are_scenario_errors(tmp_path: Path) -> None:
    cases = {
        "missing.yaml": None,
        "empty.yaml": "",
        "latin1.yaml": b"name: caf\xe9\n",
        "bad.json": '{"schema_version": 1,\n "name": }',
        "dup.json": '{"name": "a", "name": "b"}',
        "bad.yaml": "name: [unclosed\nmargin_m: 2\n",
    }
    msgs = {}
    for name, content in cases.items():
        p = tmp_path / name
        if isinstance(content, bytes):
            p.write_bytes(content)
        elif content is not None:
            p.write_text(content)
        with pytest.raises(ScenarioError) as ei:
            load_scenario(p)
        assert ei.value.source == str(p)
        msgs[name] = str(ei.value.problems[0])
    assert msgs["missing.yaml"] == "file not found"
    assert msgs["empty.yaml"] == "the file is empty"
    assert msgs["latin1.yaml"].startswith("not UTF-8 text")
    assert msgs["bad.json"].startswith("JSON syntax error at line 2, column 10")
    assert msgs["dup.json"] == "JSON: duplicate key 'name'"
    assert msgs["bad.yaml"].startswith("YAML syntax error at line 2")


def test_yaml_problems_carry_line_numbers_in_file_order(tmp_path: Path) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(
        "schema_version: 1\n"
        "name: lines\n"
        "uavs:\n"
        "  - id: u1\n"
        "    position: [0, 0]\n"
        "    speed_mps: -2\n"
        "tasks:\n"
        "  - {id: t1, position: [5, 5], type: camera}\n"
        "sim:\n"
        "  dt_s: 0\n"
    )
    with pytest.raises(ScenarioError) as ei:
        load_scenario(p)
    assert [str(x) for x in ei.value.problems] == [
        "uavs[0] (u1).speed_mps: must be > 0 m/s, got -2 (line 6)",
        "tasks[0] (t1).type: no UAV has capability 'camera' (UAV capabilities: none) (line 8)",
        "sim.dt_s: must be > 0 s, got 0 (line 10)",
    ]


# -- round trips -------------------------------------------------------------------------


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenarios_round_trip(path: Path, tmp_path: Path) -> None:
    s = load_scenario(path)
    assert parse_scenario(scenario_to_dict(s)) == s
    assert parse_scenario(scenario_to_dict(s, full=True)) == s
    assert parse_scenario(yaml.safe_load(scenario_to_yaml(s))) == s
    out = tmp_path / "copy.yaml"
    dump_scenario(s, out)
    assert load_scenario(out) == s
    j = tmp_path / "copy.json"
    j.write_text(json.dumps(scenario_to_dict(s)))
    assert load_scenario(j) == s


finite = st.floats(-1e4, 1e4, allow_nan=False)
pos = st.floats(0.01, 1e3, allow_nan=False)


@st.composite
def file_dicts(draw: st.DrawFn) -> dict[str, Any]:
    n = draw(st.integers(1, 4))
    uavs = []
    for i in range(n):
        u: dict[str, Any] = {
            "id": f"u{i}",
            "position": [draw(finite), draw(finite)],
            "heading_deg": draw(st.floats(-720, 720, allow_nan=False)),
            "speed_mps": draw(pos),
            "kind": draw(st.sampled_from(["fixed_wing", "multirotor"])),
        }
        if draw(st.booleans()):
            u["max_turn_rate_dps"] = draw(pos)
        if draw(st.booleans()):
            u["capabilities"] = ["camera"]
        if u["kind"] == "fixed_wing" and draw(st.booleans()):
            rate = math.radians(u.get("max_turn_rate_dps", 40.0))
            radius = u["speed_mps"] / rate * draw(st.floats(1.01, 3))
            if radius <= 1e5:
                u["min_turn_radius_m"] = radius
        uavs.append(u)
    caps = any("capabilities" in u for u in uavs)
    tasks = [
        {
            "id": f"t{i}",
            "position": [draw(finite), draw(finite)],
            **({"type": "camera"} if caps and draw(st.booleans()) else {}),
        }
        for i in range(draw(st.integers(0, 4)))
    ]
    d: dict[str, Any] = {
        "schema_version": 1,
        "name": draw(st.text(min_size=1, max_size=10)),
        "margin_m": draw(st.floats(0, 10)),
        "uavs": uavs,
        "tasks": tasks,
        # obstacles far outside the region where points are drawn
        "obstacles": [
            {"id": "far", "polygon": [[2e4, 2e4], [2e4 + 10, 2e4], [2e4, 2e4 + draw(pos)]]}
        ],
        "sim": {"dt_s": draw(st.floats(0.001, 1)), "seed": draw(st.integers(0, 2**31))},
        "avoidance": {"candidates": draw(st.integers(1, 50))},
        "planning": {"flyable": draw(st.booleans())},
    }
    if draw(st.booleans()):
        d["events"] = [
            {"at_s": draw(st.floats(0, 1e3)), "type": "uav_lost", "uav": "u0"},
            {"at_s": 3.5, "type": "task_added", "task": {"id": "added", "position": [1, 2]}},
        ]
    if draw(st.booleans()):
        d["origin"] = {"lat_deg": draw(st.floats(-90, 90)), "lon_deg": draw(st.floats(-180, 180))}
    return d


@settings(max_examples=100, deadline=None)
@given(file_dicts())
def test_parse_to_dict_round_trips(data: dict[str, Any]) -> None:
    s = parse_scenario(data)
    d = scenario_to_dict(s)
    assert parse_scenario(d) == s
    assert parse_scenario(yaml.safe_load(scenario_to_yaml(s))) == s
    assert parse_scenario(json.loads(json.dumps(d))) == s


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_degrees_exact_inverts_radians(deg: float) -> None:
    rad = math.radians(deg)
    back = degrees_exact(rad)
    assert math.radians(back) == rad
    assert abs(back - deg) <= 1e-9 * max(1.0, abs(deg))


def test_degrees_exact_prefers_short_numbers() -> None:
    assert degrees_exact(math.radians(90)) == 90.0
    assert degrees_exact(math.radians(28.6)) == 28.6
    assert degrees_exact(math.radians(-135.25)) == -135.25


@pytest.mark.parametrize("name", ["\x85", "a\u2028b", "x\u2029", "caf\u00e9"])
def test_yaml_keeps_line_break_like_characters(name: str) -> None:
    s = parse_scenario(
        {
            "schema_version": 1,
            "name": name,
            "margin_m": 0.0,
            "uavs": [{"id": "u0", "position": [0, 0], "heading_deg": 0, "speed_mps": 1}],
            "tasks": [],
        }
    )
    assert parse_scenario(yaml.safe_load(scenario_to_yaml(s))).name == name
