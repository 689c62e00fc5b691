"""The scenario file format, schema_version 1, as pydantic models (the parsing edge).

These models check structure and types only: every key known (``extra="forbid"``),
numbers finite, points ``[x, y]``. Meaning (positive speeds, polygons that are simple,
ids that are unique, UAVs outside obstacles, ...) is checked on the core values by
:mod:`uavfleet.scenario.validate`, so a scenario built in code gets the same checks.

Units are in the key names: metres (``_m``), seconds (``_s``), metres per second
(``_mps``), degrees (``_deg``, ``_dps`` = degrees per second). Positions are in the local
east-north frame (x east, y north, m); headings are counter-clockwise from east. The
core works in radians; the conversion happens in :mod:`uavfleet.scenario.load`.

``coordinates: geodetic`` (with an ``origin:``) means every ``position``, ``polygon`` and
``holes`` pair is ``[lat_deg, lon_deg]`` instead (WGS-84), converted at load time to local
east-north metres about the origin (pymap3d, the ``geo`` extra). Everything else keeps its
unit: ``area_m`` stays metres about the origin, ``velocity_mps`` stays east/north m/s.

Defaults of the config sections are read from the core dataclasses
(:class:`~uavfleet.world.SimConfig` etc.), so the file format and the core cannot drift.
"""

from __future__ import annotations

import unicodedata
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict

from uavfleet.environment import (
    CommsConfig,
    DetectionConfig,
    NavigationConfig,
    WindConfig,
)
from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.world import (
    AssignmentConfig,
    AvoidanceConfig,
    Dynamics,
    PlanningConfig,
    SimConfig,
    VehicleKind,
)

SCHEMA_VERSION = 1

# Strict scalars: YAML ``true`` is not a number and ``"5"`` is not a speed. An int is
# still accepted where a float is expected.
Num = Annotated[float, Strict()]
Int = Annotated[int, Strict()]
Bool = Annotated[bool, Strict()]
ID_MAX_CHARS = 128
TEXT_MAX_CHARS = 100_000


def _printable(v: str) -> str:
    """Ids and capabilities end up in one-line messages, CSV cells and file names:
    no control characters (newlines, tabs, NUL) or line/paragraph separators."""
    for c in v:
        if unicodedata.category(c) in ("Cc", "Zl", "Zp"):
            raise ValueError(f"must not contain control characters, got {c!r}")
    return v


Str = Annotated[str, Strict(), Field(max_length=ID_MAX_CHARS), AfterValidator(_printable)]
Text = Annotated[str, Strict(), Field(max_length=TEXT_MAX_CHARS)]
Id = Annotated[
    str, Strict(), Field(min_length=1, max_length=ID_MAX_CHARS), AfterValidator(_printable)
]
Name = Annotated[str, Strict(), Field(min_length=1, max_length=ID_MAX_CHARS)]
XY = tuple[Num, Num]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class OriginModel(_Model):
    """``origin:`` the geodetic point of the local frame's (0, 0): degrees, degrees, m."""

    lat_deg: Num = Field(ge=-90.0, le=90.0)
    lon_deg: Num = Field(ge=-180.0, le=360.0)
    alt_m: Num = Field(0.0, ge=-11_000.0, le=100_000.0)  # ocean floor to space


class ObstacleModel(_Model):
    """``obstacles[i]``: a known obstacle or no-fly zone; vertices in m, any orientation.
    ``floor_m`` / ``ceiling_m``: optional altitude limits (m above home), kept but not
    used by the 2-D planner (the zone blocks at every altitude)."""

    id: Id
    polygon: list[XY]
    holes: list[list[XY]] = []
    floor_m: Num | None = Field(None, ge=-11_000.0, le=100_000.0)
    ceiling_m: Num | None = Field(None, ge=-11_000.0, le=100_000.0)


class PopUpModel(_Model):
    """``popups[i]``: unknown at start; exists from ``appears_s`` (s), optionally moving."""

    id: Id
    polygon: list[XY]
    appears_s: Num = 0.0
    velocity_mps: XY = (0.0, 0.0)


class UAVModel(_Model):
    """``uavs[i]``: a vehicle at mission start. ``max_turn_rate_dps`` defaults per kind;
    ``min_turn_radius_m`` (m, fixed-wings only) defaults to ``speed_mps / max_turn_rate``;
    ``dynamics: jsbsim`` flies it as the JSBSim ``aircraft`` (whose turn rate it then
    takes, see :mod:`uavfleet.vehicles.aircraft`)."""

    id: Id
    position: XY
    heading_deg: Num = 0.0
    speed_mps: Num
    kind: VehicleKind = VehicleKind.FIXED_WING
    max_turn_rate_dps: Num | None = None
    max_accel_mps2: Num | None = None
    capabilities: list[Str] = []
    min_turn_radius_m: Num | None = None
    dynamics: Dynamics = Dynamics.KINEMATIC
    aircraft: Str | None = None


class TaskModel(_Model):
    """``tasks[i]``: a waypoint to visit; ``type`` names a capability the visitor needs."""

    id: Id
    position: XY
    type: Str | None = None


class EventModel(_Model):
    """``events[i]``: ``{at_s, type: uav_lost, uav}`` or ``{at_s, type: task_added, task}``.

    One flat model (not a tagged union) so that error paths stay ``events[3].uav``;
    which keys a type needs is checked when converting.
    """

    at_s: Num
    type: Literal["uav_lost", "task_added"]
    uav: Id | None = None
    task: TaskModel | None = None


_A, _P, _V, _S = AssignmentConfig(), PlanningConfig(), AvoidanceConfig(), SimConfig()


IGNORED_KEYS: frozenset[tuple[str, str]] = frozenset({("assignment", "budget_s")})
"""``(section, key)`` pairs a file may give that no run reads (kept so older files load)."""


class AssignmentModel(_Model):
    """``assignment:`` see :class:`~uavfleet.world.AssignmentConfig`."""

    algorithm: Str = _A.algorithm
    w_d: Num = _A.w_d
    w_c: Num = _A.w_c
    cost: Literal["planner", "euclidean"] = "planner"  # = AssignmentConfig().cost (tested)
    character_costs: dict[Str, Num] = Field(default_factory=lambda: dict(_A.character_costs))
    budget_s: Num | None = None
    """Ignored (older files set it): no assigner reads a wall-clock budget; the assigners'
    work is bounded in steps. The loader accepts it with a :class:`FutureWarning`."""


class PlanningModel(_Model):
    """``planning:`` see :class:`~uavfleet.world.PlanningConfig`."""

    algorithm: Str = _P.algorithm
    budget_s: Num = _P.budget_s
    flyable: Bool = _P.flyable


class AvoidanceModel(_Model):
    """``avoidance:`` see :class:`~uavfleet.world.AvoidanceConfig`."""

    algorithm: Str = _V.algorithm
    horizon_s: Num = _V.horizon_s
    candidates: Int = _V.candidates
    c_obstacle: Num = _V.c_obstacle
    w_waypoint: Num = _V.w_waypoint
    w_obstacle: Num = _V.w_obstacle
    w_uav: Num = _V.w_uav
    influence_m: Num = _V.influence_m


class SimModel(_Model):
    """``sim:`` see :class:`~uavfleet.world.SimConfig`."""

    dt_s: Num = _S.dt_s
    t_max_s: Num = _S.t_max_s
    task_radius_m: Num = _S.task_radius_m
    separation_m: Num = _S.separation_m
    sensor_range_m: Num = _S.sensor_range_m
    sensing: Bool = _S.sensing
    share_detections: Bool = _S.share_detections
    stall_timeout_s: Num = _S.stall_timeout_s
    seed: Int = _S.seed


_W, _N, _C, _D = WindConfig(), NavigationConfig(), CommsConfig(), DetectionConfig()


class WindModel(_Model):
    """``environment.wind``: see :class:`~uavfleet.environment.WindConfig` (m/s, compass
    degrees the wind blows from, m/s, m)."""

    speed_mps: Num = _W.speed_mps
    from_deg: Num = _W.from_deg
    gust_mps: Num = _W.gust_mps
    length_scale_m: Num = _W.length_scale_m


class NavigationModel(_Model):
    """``environment.navigation``: see :class:`~uavfleet.environment.NavigationConfig`."""

    position_sigma_m: Num = _N.position_sigma_m
    heading_sigma_deg: Num = _N.heading_sigma_deg
    correlation_s: Num = _N.correlation_s


class CommsModel(_Model):
    """``environment.comms``: see :class:`~uavfleet.environment.CommsConfig`."""

    loss: Num = _C.loss
    latency_s: Num = _C.latency_s


class DetectionModel(_Model):
    """``environment.detection``: see :class:`~uavfleet.environment.DetectionConfig`."""

    probability: Num = _D.probability


class EnvironmentModel(_Model):
    """``environment:`` the disturbances (all off by default); see
    :mod:`uavfleet.environment`."""

    wind: WindModel = Field(default_factory=WindModel)
    navigation: NavigationModel = Field(default_factory=NavigationModel)
    comms: CommsModel = Field(default_factory=CommsModel)
    detection: DetectionModel = Field(default_factory=DetectionModel)


class ScenarioModel(_Model):
    """A whole scenario file (the top-level mapping)."""

    schema_version: Int
    name: Name
    description: Text = ""
    origin: OriginModel | None = None
    coordinates: Literal["local", "geodetic"] = "local"
    area_m: tuple[Num, Num, Num, Num] | None = None
    margin_m: Num = DEFAULT_MARGIN_M
    obstacles: list[ObstacleModel] = []
    popups: list[PopUpModel] = []
    uavs: list[UAVModel]
    tasks: list[TaskModel] = []
    events: list[EventModel] = []
    assignment: AssignmentModel = Field(default_factory=AssignmentModel)
    planning: PlanningModel = Field(default_factory=PlanningModel)
    avoidance: AvoidanceModel = Field(default_factory=AvoidanceModel)
    sim: SimModel = Field(default_factory=SimModel)
    environment: EnvironmentModel = Field(default_factory=EnvironmentModel)


def model_at(loc: tuple[int | str, ...]) -> type[BaseModel] | None:
    """The model class that holds the mapping at ``loc`` (a pydantic error location
    without its last element), or None if ``loc`` does not lead to a model."""
    import typing

    tp: Any = ScenarioModel
    for part in loc:
        tp = _unwrap(tp)
        if isinstance(part, int):
            args = typing.get_args(tp)
            if not args:
                return None
            tp = args[0]
        elif isinstance(tp, type) and issubclass(tp, BaseModel):
            f = tp.model_fields.get(part)
            if f is None:
                return None
            tp = f.annotation
        else:
            return None
    tp = _unwrap(tp)
    return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _unwrap(tp: Any) -> Any:
    """Strip ``X | None`` and ``Annotated[X, ...]`` down to ``X``."""
    import types
    import typing

    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def keys_of(model: type[BaseModel]) -> list[str]:
    """The keys a mapping of this model accepts, in declaration order."""
    return list(model.model_fields)
