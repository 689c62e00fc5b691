"""Reading and writing scenario files: YAML or JSON in, frozen core values out.

``load_scenario(path)`` reads, parses (:mod:`~uavfleet.scenario.schema`), converts to a
:class:`~uavfleet.world.Scenario` (degrees → radians, lists → tuples) and validates
(:mod:`~uavfleet.scenario.validate`). Problems are collected in two stages: structure
and types first (every such problem at once), then, on a well-formed file, every
semantic problem at once. Any failure is a :class:`~uavfleet.errors.ScenarioError`
naming the file and the field paths; for YAML files each problem also gives its line.

A schema_version other than 1 stops reading at once: the rest of the file has a
meaning this reader does not know. Duplicate keys in a mapping are errors (PyYAML
would silently keep the last one).

``scenario_to_dict`` is the inverse: ``parse_scenario(scenario_to_dict(s)) == s`` for
every scenario that came from a file (headings and turn rates are written as the
shortest decimal degrees that convert back to the same radians).
"""

from __future__ import annotations

import difflib
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from uavfleet.errors import Problem, ScenarioError
from uavfleet.io.files import atomic_write_text as write_atomic
from uavfleet.io.geo import GeoOrigin
from uavfleet.scenario.schema import (
    SCHEMA_VERSION,
    AssignmentModel,
    AvoidanceModel,
    EventModel,
    PlanningModel,
    ScenarioModel,
    SimModel,
    TaskModel,
    keys_of,
    model_at,
)
from uavfleet.scenario.validate import check_scenario
from uavfleet.world import (
    DEFAULT_ACCEL_MPS2,
    DEFAULT_TURN_RATE_RAD_S,
    AssignmentConfig,
    AvoidanceConfig,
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

# -- reading -----------------------------------------------------------------------------


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate keys in a mapping."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node)
        try:
            first = seen.get(key)
        except TypeError:
            continue  # unhashable key: the constructor below reports it
        if first is not None:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"duplicate key {key!r} (first at line {first})",
                key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node)


_UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
    _construct_mapping,
)


def _is_json(path: Path, text: str) -> bool:
    ext = path.suffix.lower()
    if ext == ".json":
        return True
    if ext in (".yaml", ".yml"):
        return False
    return text.lstrip().startswith("{")


def _json_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def read_data(path: str | os.PathLike[str]) -> tuple[Any, str, bool]:
    """The parsed contents of a YAML or JSON file, its text and whether it is JSON.

    Raises :class:`ScenarioError` for a missing/unreadable file or a syntax error.
    """
    p = Path(path)
    src = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError([Problem("", "file not found")], source=src) from None
    except IsADirectoryError:
        raise ScenarioError([Problem("", "is a directory, not a file")], source=src) from None
    except PermissionError:
        raise ScenarioError([Problem("", "permission denied")], source=src) from None
    except UnicodeDecodeError as exc:
        msg = f"not UTF-8 text (byte {exc.start})"
        raise ScenarioError([Problem("", msg)], source=src) from None
    except OSError as exc:
        msg = f"cannot read: {exc.strerror or exc}"
        raise ScenarioError([Problem("", msg)], source=src) from None
    as_json = _is_json(p, text)
    if as_json:
        try:
            data = json.loads(text, object_pairs_hook=_json_pairs)
        except json.JSONDecodeError as exc:
            msg = f"JSON syntax error at line {exc.lineno}, column {exc.colno}: {exc.msg}"
            raise ScenarioError([Problem("", msg)], source=src) from None
        except ValueError as exc:
            raise ScenarioError([Problem("", f"JSON: {exc}")], source=src) from None
    else:
        try:
            data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
        except yaml.MarkedYAMLError as exc:
            raise ScenarioError([Problem("", _yaml_message(exc))], source=src) from None
        except yaml.YAMLError as exc:
            raise ScenarioError([Problem("", f"YAML error: {exc}")], source=src) from None
    if data is None:
        raise ScenarioError([Problem("", "the file is empty")], source=src)
    return data, text, as_json


def _yaml_message(exc: yaml.MarkedYAMLError) -> str:
    mark = exc.problem_mark or exc.context_mark
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    what = exc.problem or exc.context or "invalid YAML"
    if exc.context and exc.problem:
        ctx = exc.context
        cm = exc.context_mark
        if cm is not None and (mark is None or cm.line != mark.line):
            ctx += f" started at line {cm.line + 1}"
        what = f"{exc.problem} ({ctx})"
    kind = (
        "YAML error" if isinstance(exc, yaml.constructor.ConstructorError) else "YAML syntax error"
    )
    return f"{kind}{where}: {what}"


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read, parse and validate a scenario file (YAML or JSON, by extension or content)."""
    data, text, as_json = read_data(path)
    try:
        return parse_scenario(data, source=str(path))
    except ScenarioError as exc:
        if as_json:
            raise
        lines = _yaml_lines(text)
        located = [_with_line(p, lines) for p in exc.problems]
        order = sorted(range(len(located)), key=lambda i: (located[i][1], i))
        problems = [located[i][0] for i in order]
        raise ScenarioError(problems, exc.source) from None


def _yaml_lines(text: str) -> dict[str, int]:
    """Field path → 1-based line of its key (mappings) or item (sequences)."""
    out: dict[str, int] = {}
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return out

    def walk(node: yaml.Node, prefix: str) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = str(k.value)
                path = f"{prefix}.{key}" if prefix else key
                out.setdefault(path, k.start_mark.line + 1)
                walk(v, path)
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                path = f"{prefix}[{i}]"
                out.setdefault(path, v.start_mark.line + 1)
                walk(v, path)

    if root is not None:
        walk(root, "")
    return out


def _with_line(p: Problem, lines: Mapping[str, int]) -> tuple[Problem, int]:
    """The problem with the line of its field (or of the nearest enclosing one) appended,
    and that line (0 when unknown, so file-level problems sort first)."""
    path = p.path
    while path:
        if path in lines:
            return Problem(p.path, f"{p.message} (line {lines[path]})"), lines[path]
        cut = max(path.rfind("."), path.rfind("["))
        path = path[:cut] if cut > 0 else ""
    return p, 0


def parse_scenario(data: Mapping[str, Any], source: str | None = None) -> Scenario:
    """Parse an already-loaded mapping (as from YAML/JSON) into a validated Scenario."""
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
    return scenario


# -- pydantic errors → Problem(path, message) -------------------------------------------


def format_loc(loc: tuple[int | str, ...]) -> str:
    """``('uavs', 2, 'speed_mps')`` → ``uavs[2].speed_mps``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 40 else r[:37] + "..."


_SHAPES = {
    "position": "[x, y]",
    "velocity_mps": "[vx, vy]",
    "area_m": "[xmin, ymin, xmax, ymax]",
}


def _shape_name(loc: tuple[int | str, ...]) -> str:
    for part in reversed(loc):
        if isinstance(part, str):
            if part in ("polygon", "holes"):
                return "[x, y]"
            return _SHAPES.get(part, "")
    return ""


def problems_of(exc: ValidationError) -> list[Problem]:
    """Map pydantic errors to problems with file field paths and plain messages."""
    out: list[Problem] = []
    seen: set[tuple[str, str]] = set()
    for err in exc.errors():
        loc = tuple(err["loc"])
        kind = err["type"]
        inp = err.get("input")
        ctx = err.get("ctx") or {}
        path = format_loc(loc)
        if kind == "extra_forbidden":
            key = str(loc[-1]) if loc else ""
            parent = model_at(loc[:-1])
            known = keys_of(parent) if parent is not None else []
            close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
            if close:
                msg = f"unknown key; did you mean '{close[0]}'?"
            elif known:
                msg = f"unknown key (known keys: {', '.join(known)})"
            else:
                msg = "unknown key"
        elif kind == "missing":
            if loc and isinstance(loc[-1], int):
                shape = _shape_name(loc)
                path = format_loc(loc[:-1])
                msg = f"too few numbers, expected {shape}" if shape else "missing item"
            elif loc == ("schema_version",):
                msg = f"required (this uavfleet reads schema_version {SCHEMA_VERSION})"
            else:
                msg = "required"
        elif kind in ("too_short", "too_long") and "actual_length" in ctx:
            shape = _shape_name(loc)
            n = ctx.get("actual_length")
            if shape:
                msg = f"expected {shape}, got {n} number{'s' if n != 1 else ''}"
            else:
                msg = f"{err['msg'].lower()}"
        elif kind in ("float_type", "float_parsing"):
            msg = f"expected a number, got {_short(inp)}"
        elif kind in ("int_type", "int_parsing", "int_from_float"):
            msg = f"expected an integer, got {_short(inp)}"
        elif kind == "bool_type":
            msg = f"expected true or false, got {_short(inp)}"
        elif kind == "string_type":
            hint = f" (quote it: '{inp}')" if isinstance(inp, int | float) else ""
            msg = f"expected a string, got {_short(inp)}{hint}"
        elif kind == "string_too_short":
            msg = "must not be empty"
        elif kind == "finite_number":
            msg = f"must be a finite number, got {_short(inp)}"
        elif kind in ("list_type", "tuple_type"):
            shape = _shape_name(loc) if kind == "tuple_type" else ""
            msg = f"expected a list{' ' + shape if shape else ''}, got {_short(inp)}"
        elif kind in ("model_type", "dict_type", "model_attributes_type"):
            msg = f"expected a mapping of keys, got {_short(inp)}"
        elif kind in ("literal_error", "enum"):
            msg = f"must be one of {ctx.get('expected', '?')}, got {_short(inp)}"
        elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(kind, "<=")
            bound = next(iter(ctx.values()), "?")
            msg = f"must be {op} {bound}, got {_short(inp)}"
        else:
            msg = str(err["msg"])
            msg = msg[:1].lower() + msg[1:]
        if (path, msg) not in seen:
            seen.add((path, msg))
            out.append(Problem(path, msg))
    return out


# -- model → core values -----------------------------------------------------------------


def _xy(p: tuple[float, float]) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


# -- geodetic files (``coordinates: geodetic``) -------------------------------------------


def _geodetic_points(m: ScenarioModel) -> list[tuple[str, tuple[float, float]]]:
    """Every (field path, [lat, lon] pair) a geodetic file gives, in file order."""
    out: list[tuple[str, tuple[float, float]]] = []

    def ring(path: str, pts: list[tuple[float, float]]) -> None:
        out.extend((f"{path}[{k}]", p) for k, p in enumerate(pts))

    for i, o in enumerate(m.obstacles):
        ring(f"obstacles[{i}].polygon", o.polygon)
        for j, h in enumerate(o.holes):
            ring(f"obstacles[{i}].holes[{j}]", h)
    for i, q in enumerate(m.popups):
        ring(f"popups[{i}].polygon", q.polygon)
    out.extend((f"uavs[{i}].position", u.position) for i, u in enumerate(m.uavs))
    out.extend((f"tasks[{i}].position", t.position) for i, t in enumerate(m.tasks))
    out.extend(
        (f"events[{i}].task.position", e.task.position)
        for i, e in enumerate(m.events)
        if e.task is not None
    )
    return out


def geodetic_problems(m: ScenarioModel) -> list[Problem]:
    """What stops a ``coordinates: geodetic`` file from being converted (none for local
    files): a missing origin, or pairs that are not a latitude and a longitude."""
    if m.coordinates != "geodetic":
        return []
    if m.origin is None:
        return [
            Problem(
                "coordinates",
                "geodetic coordinates need an origin: {lat_deg, lon_deg, alt_m} "
                "(the point the local frame is centred on)",
            )
        ]
    problems: list[Problem] = []
    for path, (lat, lon) in _geodetic_points(m):
        if not -90.0 <= lat <= 90.0:
            problems.append(Problem(path, f"latitude {lat:g} is outside [-90, 90] ([lat, lon])"))
        elif not -180.0 <= lon <= 360.0:
            problems.append(Problem(path, f"longitude {lon:g} is outside [-180, 360] ([lat, lon])"))
    return problems


class _ToLocal:
    """Point conversion for :func:`from_model`: identity for local files; for geodetic
    files [lat_deg, lon_deg] → (east, north) m about the origin (pymap3d, WGS-84)."""

    def __init__(self, m: ScenarioModel) -> None:
        self.origin: GeoOrigin | None = None
        if m.coordinates == "geodetic" and m.origin is not None:
            o = m.origin
            self.origin = GeoOrigin(float(o.lat_deg), float(o.lon_deg), float(o.alt_m))

    def point(self, p: tuple[float, float]) -> tuple[float, float]:
        if self.origin is None:
            return _xy(p)
        return self.origin.point_to_local(float(p[0]), float(p[1]))

    def ring(self, pts: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
        if self.origin is None or not pts:
            return tuple(_xy(q) for q in pts)
        e, n, _ = self.origin.to_local([p[0] for p in pts], [p[1] for p in pts])
        return tuple((float(x), float(y)) for x, y in zip(e, n, strict=True))


def _task(t: TaskModel, conv: _ToLocal | None = None) -> Task:
    pos = conv.point(t.position) if conv is not None else _xy(t.position)
    return Task(id=t.id, position=pos, type=t.type)


def _event(
    i: int, e: EventModel, problems: list[Problem], conv: _ToLocal | None = None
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


def from_model(m: ScenarioModel) -> tuple[Scenario, list[Problem]]:
    """Convert a parsed file to core values; also returns conversion problems (events).

    A ``coordinates: geodetic`` file must have passed :func:`geodetic_problems`."""
    problems: list[Problem] = []
    conv = _ToLocal(m)
    uavs = tuple(
        UAVSpec(
            id=u.id,
            position=conv.point(u.position),
            heading_rad=math.radians(u.heading_deg),
            speed_mps=float(u.speed_mps),
            kind=u.kind,
            max_turn_rate_rad_s=(
                math.radians(u.max_turn_rate_dps)
                if u.max_turn_rate_dps is not None
                else DEFAULT_TURN_RATE_RAD_S[u.kind]
            ),
            max_accel_mps2=(
                float(u.max_accel_mps2) if u.max_accel_mps2 is not None else DEFAULT_ACCEL_MPS2
            ),
            capabilities=frozenset(u.capabilities),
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
                velocity_mps=_xy(q.velocity_mps),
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
            budget_s=float(a.budget_s),
        ),
        planning=PlanningConfig(algorithm=p.algorithm, budget_s=float(p.budget_s)),
        avoidance=AvoidanceConfig(**{k: getattr(v, k) for k in AvoidanceModel.model_fields}),
        sim=SimConfig(**{k: getattr(s, k) for k in SimModel.model_fields}),
        schema_version=m.schema_version,
    )
    return scenario, problems


# -- core values → file ------------------------------------------------------------------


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
    "dump_scenario",
    "format_loc",
    "load_scenario",
    "parse_scenario",
    "problems_of",
    "read_data",
    "scenario_to_dict",
    "scenario_to_yaml",
    "write_atomic",
]
