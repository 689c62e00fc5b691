"""Scenario files: the schema (pydantic, at the edge), loading and writing, semantic
validation and a seeded random generator. The core receives frozen
:class:`~uavfleet.world.Scenario` values only.

>>> from uavfleet.scenario import parse_scenario
>>> s = parse_scenario({"schema_version": 1, "name": "tiny",
...                     "uavs": [{"id": "u1", "position": [0, 0], "speed_mps": 5}],
...                     "tasks": [{"id": "t1", "position": [10, 0]}]})
>>> s.uavs[0].speed_mps, s.margin_m
(5.0, 2.0)
"""

from uavfleet.scenario.load import (
    dump_scenario,
    load_scenario,
    parse_scenario,
    scenario_to_dict,
    scenario_to_yaml,
    write_atomic,
)
from uavfleet.scenario.schema import SCHEMA_VERSION, ScenarioModel
from uavfleet.scenario.validate import check_scenario, validate_scenario

__all__ = [
    "SCHEMA_VERSION",
    "ScenarioModel",
    "check_scenario",
    "dump_scenario",
    "load_scenario",
    "parse_scenario",
    "scenario_to_dict",
    "scenario_to_yaml",
    "validate_scenario",
    "write_atomic",
]
