"""Writing scenario files: core values → plain dicts → YAML.

``scenario_to_dict`` is the inverse of loading: ``parse_scenario(scenario_to_dict(s)) == s``
for every scenario that came from a file (headings and turn rates are written as the
shortest decimal degrees that convert back to the same radians).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from typing import Any

import yaml

from uavfleet.io.files import atomic_write_text as write_atomic
from uavfleet.scenario.schema import (
    AssignmentModel,
    AvoidanceModel,
    CommsModel,
    DetectionModel,
    NavigationModel,
    PlanningModel,
    SimModel,
    WindModel,
)
from uavfleet.world import DEFAULT_ACCEL_MPS2, Dynamics, Scenario, Task, UAVLostEvent


def degrees_exact(rad: float) -> float:
    """The shortest decimal degrees ``d`` with ``math.radians(d) == rad`` (if any)."""
    d = math.degrees(rad)
    if not math.isfinite(d):
        return d
    for digits in range(0, 17):
        c = round(d, digits)
        if math.radians(c) == rad:
            return c + 0.0
    c = d
    for _ in range(4):
        for cand in (math.nextafter(c, math.inf), math.nextafter(c, -math.inf)):
            if math.radians(cand) == rad:
                return cand
        c = math.nextafter(c, math.inf)
    return d


def _pt(p: tuple[float, float]) -> list[float]:
    return [float(p[0]), float(p[1])]


def _ring(r: tuple[tuple[float, float], ...]) -> list[list[float]]:
    return [_pt(p) for p in r]


def _task_dict(t: Task) -> dict[str, Any]:
    d: dict[str, Any] = {"id": t.id, "position": _pt(t.position)}
    if t.type is not None:
        d["type"] = t.type
    return d


def _section(value: Any, model: Any, full: bool) -> dict[str, Any]:
    default = model()
    out: dict[str, Any] = {}
    for k in model.model_fields:
        if not hasattr(value, k):  # one of IGNORED_KEYS: read from files, never written
            continue
        x = getattr(value, k)
        if isinstance(x, Mapping):
            x = {kk: x[kk] for kk in sorted(x)}
        if full or x != getattr(default, k):
            out[k] = x
    return out


def scenario_to_dict(s: Scenario, *, full: bool = False) -> dict[str, Any]:
    """The file form of ``s`` (plain dicts, lists, str, float, int, bool).

    Config keys equal to their defaults are left out unless ``full``.
    """
    d: dict[str, Any] = {"schema_version": s.schema_version, "name": s.name}
    if s.description:
        d["description"] = s.description
    if s.origin is not None:
        d["origin"] = {
            "lat_deg": s.origin.lat_deg,
            "lon_deg": s.origin.lon_deg,
            "alt_m": s.origin.alt_m,
        }
    if s.area_m is not None:
        d["area_m"] = [float(v) for v in s.area_m]
    d["margin_m"] = s.margin_m
    d["obstacles"] = []
    for o in s.obstacles:
        od: dict[str, Any] = {"id": o.id, "polygon": _ring(o.polygon)}
        if o.holes:
            od["holes"] = [_ring(h) for h in o.holes]
        for key in ("floor_m", "ceiling_m"):
            if getattr(o, key) is not None:
                od[key] = getattr(o, key)
        d["obstacles"].append(od)
    d["popups"] = []
    for q in s.popups:
        pd: dict[str, Any] = {"id": q.id, "appears_s": q.appears_s, "polygon": _ring(q.polygon)}
        if q.moving:
            pd["velocity_mps"] = _pt(q.velocity_mps)
        d["popups"].append(pd)
    d["uavs"] = []
    for u in s.uavs:
        ud: dict[str, Any] = {
            "id": u.id,
            "position": _pt(u.position),
            "heading_deg": degrees_exact(u.heading_rad),
            "speed_mps": u.speed_mps,
            "kind": u.kind.value,
            "max_turn_rate_dps": degrees_exact(u.max_turn_rate_rad_s),
        }
        if u.max_accel_mps2 != DEFAULT_ACCEL_MPS2:
            ud["max_accel_mps2"] = u.max_accel_mps2
        if u.capabilities:
            ud["capabilities"] = sorted(u.capabilities)
        if u.turn_radius_m is not None:
            ud["min_turn_radius_m"] = u.turn_radius_m
        if u.dynamics is not Dynamics.KINEMATIC:
            ud["dynamics"] = u.dynamics.value
        if u.aircraft is not None:
            ud["aircraft"] = u.aircraft
        d["uavs"].append(ud)
    d["tasks"] = [_task_dict(t) for t in s.tasks]
    events: list[dict[str, Any]] = []
    for e in s.events:
        if isinstance(e, UAVLostEvent):
            events.append({"at_s": e.at_s, "type": "uav_lost", "uav": e.uav})
        else:
            events.append({"at_s": e.at_s, "type": "task_added", "task": _task_dict(e.task)})
    if events:
        d["events"] = events
    for key, model in (
        ("assignment", AssignmentModel),
        ("planning", PlanningModel),
        ("avoidance", AvoidanceModel),
        ("sim", SimModel),
    ):
        sec = _section(getattr(s, key), model, full)
        if sec:
            d[key] = sec
    env: dict[str, Any] = {}
    for key, sub in (
        ("wind", WindModel),
        ("navigation", NavigationModel),
        ("comms", CommsModel),
        ("detection", DetectionModel),
    ):
        sec = _section(getattr(s.environment, key), sub, full)
        if sec:
            env[key] = sec
    if env:
        d["environment"] = env
    return d


class _Dumper(yaml.SafeDumper):
    """Block style for structure, flow style for points and lists of points (polygons)."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    def numbers(xs: list[Any]) -> bool:
        return len(xs) <= 4 and all(isinstance(x, int | float) for x in xs)

    flow = numbers(data) or (
        bool(data) and all(isinstance(x, list) and len(x) == 2 and numbers(x) for x in data)
    )
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


def scenario_to_yaml(s: Scenario, *, full: bool = False) -> str:
    """The scenario as YAML text (see :func:`scenario_to_dict`).

    Non-ASCII text is written as is, unless it holds a character YAML reads as a line
    break (NEL, LINE/PARAGRAPH SEPARATOR): PyYAML would fold it into a space, so such a
    file is written with escapes instead and still reads back exactly."""
    data = scenario_to_dict(s, full=full)
    unsafe = any(c in json.dumps(data, ensure_ascii=False) for c in "\x85\u2028\u2029")
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=not unsafe, width=100)


def dump_scenario(s: Scenario, path: str | os.PathLike[str], *, full: bool = False) -> None:
    """Write ``s`` as YAML to ``path`` (atomically; see :func:`write_atomic`)."""
    write_atomic(path, scenario_to_yaml(s, full=full))


__all__ = [
    "degrees_exact",
    "dump_scenario",
    "scenario_to_dict",
    "scenario_to_yaml",
    "write_atomic",
]
