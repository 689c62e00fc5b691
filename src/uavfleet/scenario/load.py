"""Loading scenario files: YAML or JSON in, frozen core values out.

``load_scenario(path)`` reads (:mod:`~uavfleet.scenario.read`: size, nesting and alias
limits, safe YAML), parses (:mod:`~uavfleet.scenario.schema`), converts to a
:class:`~uavfleet.world.Scenario` (degrees → radians, lists → tuples, geodetic pairs →
local metres, :mod:`~uavfleet.scenario.geodetic`) and validates
(:mod:`~uavfleet.scenario.validate`). Problems are collected in two stages: structure
and types first (every such problem at once), then, on a well-formed file, every
semantic problem at once. Any failure is a :class:`~uavfleet.errors.ScenarioError`
naming the file and the field paths (:mod:`~uavfleet.scenario.problems`); for YAML
files each problem also gives its line.

A schema_version other than 1 stops reading at once: the rest of the file has a
meaning this reader does not know. Writing is :mod:`~uavfleet.scenario.write`.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from uavfleet.environment import (
    CommsConfig,
    DetectionConfig,
    EnvironmentConfig,
    NavigationConfig,
    WindConfig,
)
from uavfleet.errors import Problem, ScenarioError
from uavfleet.scenario.geodetic import ToLocal, geodetic_problems, xy
from uavfleet.scenario.problems import format_loc, labelled, problems_of, with_line
from uavfleet.scenario.read import read_data, yaml_lines
from uavfleet.scenario.schema import (
    SCHEMA_VERSION,
    AvoidanceModel,
    EnvironmentModel,
    EventModel,
    ScenarioModel,
    SimModel,
    TaskModel,
    UAVModel,
)
from uavfleet.scenario.validate import check_scenario
from uavfleet.scenario.write import (
    degrees_exact,
    dump_scenario,
    scenario_to_dict,
    scenario_to_yaml,
    write_atomic,
)
from uavfleet.world import (
    DEFAULT_ACCEL_MPS2,
    DEFAULT_TURN_RATE_RAD_S,
    AssignmentConfig,
    AvoidanceConfig,
    Dynamics,
    Obstacle,
    Origin,
    PlanningConfig,
    PopUp,
    Scenario,
    ScheduledEvent,
    SimConfig,
    Task,
    TaskAddedEvent,
    UAVLostEvent,
    UAVSpec,
    _frozen_map,
)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read, parse and validate a scenario file (YAML or JSON, by extension or content)."""
    data, text, as_json = read_data(path)
    try:
        return _parse(data, source=str(path))
    except ScenarioError as exc:
        if as_json:
            raise ScenarioError([labelled(p, data) for p in exc.problems], exc.source) from None
        lines = yaml_lines(text)
        located = [with_line(p, lines) for p in exc.problems]
        order = sorted(range(len(located)), key=lambda i: (located[i][1], i))
        problems = [labelled(located[i][0], data) for i in order]
        raise ScenarioError(problems, exc.source) from None


def parse_scenario(data: Mapping[str, Any], source: str | None = None) -> Scenario:
    """Parse an already-loaded mapping (as from YAML/JSON) into a validated Scenario.

    Problems name list elements by index and id (``tasks[0] (t1).position``; the
    :attr:`~uavfleet.errors.Problem.path` itself stays ``tasks[0].position``)."""
    try:
        return _parse(data, source)
    except ScenarioError as exc:
        raise ScenarioError([labelled(p, data) for p in exc.problems], exc.source) from None


def _parse(data: Mapping[str, Any], source: str | None = None) -> Scenario:
    if not isinstance(data, Mapping):
        got = type(data).__name__
        raise ScenarioError([Problem("", f"expected a mapping of keys, got a {got}")], source)
    version = data.get("schema_version")
    if isinstance(version, int) and not isinstance(version, bool) and version != SCHEMA_VERSION:
        msg = f"unsupported version {version}; this uavfleet reads schema_version {SCHEMA_VERSION}"
        raise ScenarioError([Problem("schema_version", msg)], source)
    try:
        model = ScenarioModel.model_validate(dict(data))
    except ValidationError as exc:
        raise ScenarioError(problems_of(exc), source) from None
    geo = geodetic_problems(model)
    if geo:
        raise ScenarioError(geo, source)
    scenario, problems = from_model(model)
    problems += check_scenario(scenario)
    if problems:
        raise ScenarioError(problems, source)
    if model.assignment.budget_s is not None:
        where = f"{source}: " if source else ""
        warnings.warn(
            f"{where}assignment.budget_s is ignored (no assigner reads it); remove it",
            FutureWarning,
            stacklevel=3,
        )
    return scenario


def _task(t: TaskModel, conv: ToLocal | None = None) -> Task:
    pos = conv.point(t.position) if conv is not None else xy(t.position)
    return Task(id=t.id, position=pos, type=t.type)


def _event(
    i: int, e: EventModel, problems: list[Problem], conv: ToLocal | None = None
) -> ScheduledEvent | None:
    path = f"events[{i}]"
    if e.type == "uav_lost":
        if e.task is not None:
            problems.append(Problem(f"{path}.task", "not allowed for type 'uav_lost'"))
        if e.uav is None:
            problems.append(Problem(f"{path}.uav", "required for type 'uav_lost'"))
            return None
        return UAVLostEvent(at_s=float(e.at_s), uav=e.uav)
    if e.uav is not None:
        problems.append(Problem(f"{path}.uav", "not allowed for type 'task_added'"))
    if e.task is None:
        problems.append(Problem(f"{path}.task", "required for type 'task_added'"))
        return None
    return TaskAddedEvent(at_s=float(e.at_s), task=_task(e.task, conv))


def _turn_rate(u: UAVModel) -> float:
    """The file's turn rate (rad/s); else a jsbsim UAV's aircraft's (its speed and bank
    limit), else the kind's default. A file value for a jsbsim UAV that disagrees with its
    aircraft is left as given, for validation to name."""
    if u.max_turn_rate_dps is not None:
        return math.radians(u.max_turn_rate_dps)
    if u.dynamics is Dynamics.JSBSIM and u.speed_mps > 0 and math.isfinite(u.speed_mps):
        from uavfleet.vehicles.aircraft import turn_rate_rad_s

        return turn_rate_rad_s(float(u.speed_mps))
    return DEFAULT_TURN_RATE_RAD_S[u.kind]


def _environment(e: EnvironmentModel) -> EnvironmentConfig:
    def fields(model: Any) -> dict[str, float]:
        return {k: float(getattr(model, k)) for k in type(model).model_fields}

    return EnvironmentConfig(
        wind=WindConfig(**fields(e.wind)),
        navigation=NavigationConfig(**fields(e.navigation)),
        comms=CommsConfig(**fields(e.comms)),
        detection=DetectionConfig(**fields(e.detection)),
    )


def from_model(m: ScenarioModel) -> tuple[Scenario, list[Problem]]:
    """Convert a parsed file to core values; also returns conversion problems (events).

    A ``coordinates: geodetic`` file must have passed :func:`geodetic_problems`."""
    problems: list[Problem] = []
    conv = ToLocal(m)
    uavs = tuple(
        UAVSpec(
            id=u.id,
            position=conv.point(u.position),
            heading_rad=math.radians(u.heading_deg),
            speed_mps=float(u.speed_mps),
            kind=u.kind,
            max_turn_rate_rad_s=_turn_rate(u),
            max_accel_mps2=(
                float(u.max_accel_mps2) if u.max_accel_mps2 is not None else DEFAULT_ACCEL_MPS2
            ),
            capabilities=frozenset(u.capabilities),
            turn_radius_m=(float(u.min_turn_radius_m) if u.min_turn_radius_m is not None else None),
            dynamics=u.dynamics,
            aircraft=u.aircraft,
        )
        for u in m.uavs
    )
    events = [_event(i, e, problems, conv) for i, e in enumerate(m.events)]
    a, p, v, s = m.assignment, m.planning, m.avoidance, m.sim
    scenario = Scenario(
        name=m.name,
        margin_m=float(m.margin_m),
        uavs=uavs,
        tasks=tuple(_task(t, conv) for t in m.tasks),
        obstacles=tuple(
            Obstacle(
                id=o.id,
                polygon=conv.ring(o.polygon),
                holes=tuple(conv.ring(h) for h in o.holes),
                floor_m=o.floor_m,
                ceiling_m=o.ceiling_m,
            )
            for o in m.obstacles
        ),
        popups=tuple(
            PopUp(
                id=q.id,
                polygon=conv.ring(q.polygon),
                appears_s=float(q.appears_s),
                velocity_mps=xy(q.velocity_mps),
            )
            for q in m.popups
        ),
        events=tuple(e for e in events if e is not None),
        area_m=(
            (float(m.area_m[0]), float(m.area_m[1]), float(m.area_m[2]), float(m.area_m[3]))
            if m.area_m is not None
            else None
        ),
        description=m.description,
        origin=(
            Origin(float(m.origin.lat_deg), float(m.origin.lon_deg), float(m.origin.alt_m))
            if m.origin is not None
            else None
        ),
        assignment=AssignmentConfig(
            algorithm=a.algorithm,
            w_d=float(a.w_d),
            w_c=float(a.w_c),
            cost=a.cost,
            character_costs=_frozen_map({k: float(x) for k, x in a.character_costs.items()}),
        ),
        planning=PlanningConfig(
            algorithm=p.algorithm, budget_s=float(p.budget_s), flyable=bool(p.flyable)
        ),
        avoidance=AvoidanceConfig(**{k: getattr(v, k) for k in AvoidanceModel.model_fields}),
        sim=SimConfig(**{k: getattr(s, k) for k in SimModel.model_fields}),
        environment=_environment(m.environment),
        schema_version=m.schema_version,
    )
    return scenario, problems


__all__ = [
    "degrees_exact",
    "dump_scenario",
    "format_loc",
    "from_model",
    "load_scenario",
    "parse_scenario",
    "problems_of",
    "read_data",
    "scenario_to_dict",
    "scenario_to_yaml",
    "write_atomic",
]
