"""The core's vocabulary: frozen values describing a scenario and the state of a mission.

Every quantity is SI in a local east-north frame: metres, seconds, metres per second,
radians (headings counter-clockwise from +x, i.e. east). Degrees, latitude/longitude
and NED conventions live only at the edges (scenario files, MAVLink, plots).
Values are immutable; the simulator produces new ones instead of mutating these.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType

from shapely.geometry import Polygon

from uavfleet.environment import EnvironmentConfig

Point = tuple[float, float]
Ring = tuple[Point, ...]


def natural_key(name: str) -> tuple[object, ...]:
    """Sort key putting ``uav2`` before ``uav10``: runs of digits compare as numbers (the
    name itself breaks ties, so ``uav01`` and ``uav1`` keep a fixed order).

    >>> sorted(["uav10", "uav2", "uav1"], key=natural_key)
    ['uav1', 'uav2', 'uav10']
    """
    parts = re.split(r"(\d+)", name)
    return (*(int(t) if i % 2 else t for i, t in enumerate(parts)), name)


class VehicleKind(StrEnum):
    """How a vehicle moves: fixed-wing aircraft never stop; multirotors can hover."""

    FIXED_WING = "fixed_wing"
    MULTIROTOR = "multirotor"


class Dynamics(StrEnum):
    """What flies a vehicle in simulation: uavfleet's kinematic model, or JSBSim (a shipped
    light aircraft under uavfleet's autopilot, :mod:`uavfleet.vehicles.jsbsim_model`)."""

    KINEMATIC = "kinematic"
    JSBSIM = "jsbsim"


@dataclass(frozen=True)
class Obstacle:
    """A known obstacle or no-fly zone, as drawn (the margin is applied by the geometry core).

    ``floor_m`` / ``ceiling_m``: the zone's altitude limits (m above home) where the source
    gives them (an imported airspace); ``None`` means from the ground / without a top. The
    planner is 2-D and treats every obstacle as blocking at every altitude (the safe side);
    the limits are kept so exports and a future 3-D planner do not lose them.
    """

    id: str
    polygon: Ring
    holes: tuple[Ring, ...] = ()
    floor_m: float | None = None
    ceiling_m: float | None = None

    def shape(self) -> Polygon:
        """The obstacle as a shapely polygon (m)."""
        return Polygon(self.polygon, self.holes)


@dataclass(frozen=True)
class PopUp:
    """An obstacle or threat unknown at mission start.

    It exists from ``appears_s`` on; with a non-zero ``velocity_mps`` it translates
    at that constant velocity from its drawn position at ``appears_s``.
    """

    id: str
    polygon: Ring
    appears_s: float
    velocity_mps: Point = (0.0, 0.0)

    @property
    def moving(self) -> bool:
        return self.velocity_mps != (0.0, 0.0)

    def polygon_at(self, t_s: float) -> Ring:
        """The drawn polygon translated to time ``t_s`` (s); the drawn one before it appears."""
        dt = max(0.0, t_s - self.appears_s)
        vx, vy = self.velocity_mps
        return tuple((x + vx * dt, y + vy * dt) for x, y in self.polygon)

    def shape_at(self, t_s: float) -> Polygon:
        return Polygon(self.polygon_at(t_s))


# Defaults per kind: turn rate (rad/s) and, for multirotors, acceleration (m/s^2).
DEFAULT_TURN_RATE_RAD_S = {
    VehicleKind.FIXED_WING: math.radians(40.0),
    VehicleKind.MULTIROTOR: math.radians(180.0),
}
DEFAULT_ACCEL_MPS2 = 2.0


@dataclass(frozen=True)
class UAVSpec:
    """A vehicle at mission start.

    ``speed_mps`` is the constant airspeed of a fixed-wing aircraft and the top speed of a
    multirotor. ``max_turn_rate_rad_s`` bounds the yaw rate (a fixed-wing's minimum turn
    radius is ``speed_mps / max_turn_rate_rad_s``). ``turn_radius_m`` (m): the file's
    ``min_turn_radius_m`` where it gives one, a fixed-wing's declared tightest turn (never
    below ``speed_mps / max_turn_rate_rad_s``, checked by validation); ``None``: that ratio.

    ``dynamics``: what flies it in simulation; with :attr:`Dynamics.JSBSIM`, ``aircraft``
    names the JSBSim model (:data:`uavfleet.vehicles.aircraft.AIRCRAFT`) and the turn rate
    is the aircraft's (``g tan(30°) / speed_mps``, checked by validation).
    """

    id: str
    position: Point
    heading_rad: float
    speed_mps: float
    kind: VehicleKind = VehicleKind.FIXED_WING
    max_turn_rate_rad_s: float = DEFAULT_TURN_RATE_RAD_S[VehicleKind.FIXED_WING]
    max_accel_mps2: float = DEFAULT_ACCEL_MPS2
    capabilities: frozenset[str] = frozenset()
    turn_radius_m: float | None = None
    dynamics: Dynamics = Dynamics.KINEMATIC
    aircraft: str | None = None

    @property
    def min_turn_radius_m(self) -> float:
        """Radius of the tightest turn at full speed (m): ``turn_radius_m`` when given, else
        ``speed_mps / max_turn_rate_rad_s``; 0 for a multirotor."""
        if self.kind is VehicleKind.MULTIROTOR:
            return 0.0
        if self.turn_radius_m is not None:
            return self.turn_radius_m
        return self.speed_mps / self.max_turn_rate_rad_s


@dataclass(frozen=True)
class Task:
    """A waypoint that at least one UAV must pass within ``sim.task_radius_m``.

    ``type`` names a capability the visiting UAV must have (``None``: any UAV).
    """

    id: str
    position: Point
    type: str | None = None


@dataclass(frozen=True)
class UAVLostEvent:
    """Scheduled: the UAV stops responding at ``at_s`` (its task is renegotiated)."""

    at_s: float
    uav: str


@dataclass(frozen=True)
class TaskAddedEvent:
    """Scheduled: a new task becomes known at ``at_s``."""

    at_s: float
    task: Task


ScheduledEvent = UAVLostEvent | TaskAddedEvent


def _frozen_map(m: Mapping[str, float] | None = None) -> Mapping[str, float]:
    return MappingProxyType(dict(m or {}))


@dataclass(frozen=True)
class AssignmentConfig:
    """``assignment:`` section. Eq. 1: ``J = w_d * J_dist + w_c * J_character``.

    ``cost`` selects the distance oracle: ``planner`` (path length around the known
    obstacles) or ``euclidean``. ``character_costs`` maps a task type to the extra
    character cost a capable UAV pays for it (m-equivalent, multiplied by ``w_c``).
    """

    algorithm: str = "negotiation"
    w_d: float = 1.0
    w_c: float = 1.0
    cost: str = "planner"
    character_costs: Mapping[str, float] = field(default_factory=_frozen_map)


@dataclass(frozen=True)
class PlanningConfig:
    """``planning:`` section: the path planner and its time budget per query (s).

    ``flyable``: fixed-wing UAVs get flyable plans (lines and arcs of their minimum turn
    radius that keep the margin, :mod:`uavfleet.planning.flyable`, flown on the curvature
    by :mod:`uavfleet.vehicles.arc_guidance`); false: polylines from ``algorithm`` for
    every UAV. Multirotors always get polylines.
    """

    algorithm: str = "intersection"
    budget_s: float = 2.0
    flyable: bool = True


@dataclass(frozen=True)
class AvoidanceConfig:
    """``avoidance:`` section: the potential-field parameters of paper §5 (Eqs. 5-7).

    ``horizon_s``: look-ahead of each candidate path; ``candidates``: number of
    turn-rate samples; ``c_obstacle``: the margin constant of Eq. 7; ``w_*``: weights of
    the waypoint, obstacle and UAV terms; ``influence_m``: distance beyond which an
    obstacle or UAV does not repel.
    """

    algorithm: str = "potential_field"
    horizon_s: float = 2.0
    candidates: int = 11
    c_obstacle: float = 0.1
    w_waypoint: float = 1.0
    w_obstacle: float = 1.0
    w_uav: float = 1.0
    influence_m: float = 15.0


@dataclass(frozen=True)
class SimConfig:
    """``sim:`` section.

    ``dt_s``: tick; ``t_max_s``: end of simulated time; ``task_radius_m``: a task is done
    when a UAV passes this close; ``separation_m``: required UAV-UAV distance;
    ``sensor_range_m``: pop-ups closer than this are detected (``sensing: false`` makes
    every pop-up known at ``appears_s``); ``share_detections``: a detection is known to
    every UAV at once (they replan and avoid it); when false, only the UAVs that sensed a
    pop-up themselves react to it (the planner's map is still the ground station's fused
    one, so later plans of any UAV avoid a reported static pop-up); ``stall_timeout_s``: a UAV that makes no progress to its task for this
    long reports it unreachable.
    """

    dt_s: float = 0.1
    t_max_s: float = 900.0
    task_radius_m: float = 2.0
    separation_m: float = 2.0
    sensor_range_m: float = 20.0
    sensing: bool = True
    share_detections: bool = True
    stall_timeout_s: float = 60.0
    seed: int = 0


@dataclass(frozen=True)
class Origin:
    """Where the local frame's (0, 0) sits on the earth: WGS-84 latitude and longitude
    (degrees, north and east positive) and ellipsoidal height (m). Stored with a scenario;
    conversions live at the edges (``uavfleet.io``)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A whole mission description (schema_version 1), validated."""

    name: str
    margin_m: float
    uavs: tuple[UAVSpec, ...]
    tasks: tuple[Task, ...]
    obstacles: tuple[Obstacle, ...] = ()
    popups: tuple[PopUp, ...] = ()
    events: tuple[ScheduledEvent, ...] = ()
    area_m: tuple[float, float, float, float] | None = None
    description: str = ""
    origin: Origin | None = None
    assignment: AssignmentConfig = field(default_factory=AssignmentConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)
    avoidance: AvoidanceConfig = field(default_factory=AvoidanceConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    schema_version: int = 1

    def uav(self, uav_id: str) -> UAVSpec:
        for u in self.uavs:
            if u.id == uav_id:
                return u
        raise KeyError(uav_id)

    def task(self, task_id: str) -> Task:
        for t in self.tasks:
            if t.id == task_id:
                return t
        for e in self.events:
            if isinstance(e, TaskAddedEvent) and e.task.id == task_id:
                return e.task
        raise KeyError(task_id)


@dataclass(frozen=True)
class Command:
    """What a vehicle holds for the next tick: turn rate (rad/s, CCW positive) and speed
    (m/s); ``preview`` is the path it expects to fly (m, for plots): ``(x, y)`` points, a
    tuple or an immutable sequence equal to (and hashed as) that tuple (the avoider's
    :class:`uavfleet.avoidance.preview.Preview`). Produced by guidance and avoidance,
    consumed by the kinematics and vehicle drivers."""

    turn_rate_rad_s: float
    speed_mps: float
    preview: Sequence[Point] = ()


@dataclass(frozen=True)
class UAVState:
    """One vehicle at one instant: position (m), heading (rad, CCW from east), speed (m/s)."""

    id: str
    t_s: float
    position: Point
    heading_rad: float
    speed_mps: float
    alive: bool = True
