"""A small closed loop for avoidance experiments, without the mission simulator.

N agents, each with a path (its last vertex is the goal), fly
follower → nominal guidance → avoider → kinematics every tick, among obstacles that may
pop up (exist from ``appears_s``) and move (constant velocity from ``appears_s``). Agents
that reach their goal wait there (a fixed-wing loiters on a circle, a multirotor hovers)
and keep avoiding. The result holds the safety figures measured on every tick (positions
and the swept path between ticks): used by the tests and by ``benchmarks/avoidance.py``.

Units: metres, seconds, radians; local east-north frame. Deterministic: no randomness, the
agents are processed in the given order and all move simultaneously.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import shapely
from shapely.affinity import translate
from shapely.geometry import LineString, Polygon

from uavfleet.avoidance.base import Avoider, Crowd, Neighbour, ObstacleView, Situation, commands
from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.vehicles.guidance import PathFollower, heading_command
from uavfleet.vehicles.kinematics import initial_state, loiter_command, step, sweep, velocity
from uavfleet.world import AvoidanceConfig, Command, Point, UAVSpec, UAVState, VehicleKind

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Agent:
    """One vehicle and the path it should follow (vertex 0 is its start, the last its goal)."""

    spec: UAVSpec
    path: tuple[Point, ...]


@dataclass(frozen=True)
class TimedObstacle:
    """An obstacle (``polygon`` as drawn at ``appears_s``, m) that exists from ``appears_s``
    on and moves at ``velocity`` (m/s); ``known``: the agents' paths already avoid it."""

    id: str
    polygon: Polygon
    appears_s: float = 0.0
    velocity: Point = (0.0, 0.0)
    known: bool = False

    def at(self, t_s: float) -> Polygon:
        dt = max(0.0, t_s - self.appears_s)
        return translate(self.polygon, self.velocity[0] * dt, self.velocity[1] * dt)


@dataclass(frozen=True)
class Run:
    """What happened: ``arrival_s[i]`` (inf when agent i never reached its goal),
    ``min_separation_m`` over all pairs and ticks, ``min_clearance_m`` from any obstacle as
    drawn (after it appeared), ``intrusions`` (agent-ticks whose swept path entered an
    obstacle as drawn), ``tracks`` ``(N, ticks + 1, 2)`` m, and the avoider's wall time per
    agent-step (s)."""

    arrival_s: tuple[float, ...]
    min_separation_m: float
    min_clearance_m: float
    intrusions: int
    tracks: FloatArray
    commands: tuple[tuple[Command, ...], ...]
    step_compute_s: tuple[float, ...] = field(repr=False)

    @property
    def arrived(self) -> int:
        return sum(1 for a in self.arrival_s if math.isfinite(a))

    @property
    def deadlocked(self) -> int:
        return len(self.arrival_s) - self.arrived


def run(
    agents: Sequence[Agent],
    avoider: Avoider | None,
    *,
    obstacles: Sequence[TimedObstacle] = (),
    dt_s: float = 0.1,
    t_max_s: float = 120.0,
    separation_m: float = 2.0,
    margin_m: float = DEFAULT_MARGIN_M,
    goal_radius_m: float = 2.0,
    config: AvoidanceConfig | None = None,
    sensor_range_m: float = math.inf,
    clock: Callable[[], float] = time.perf_counter,
    batch: bool = False,
) -> Run:
    """Fly ``agents`` until all reached their goals (then one more second) or ``t_max_s``.

    ``avoider=None`` flies plain guidance (no avoidance), for comparison. Obstacles and
    other agents farther than ``sensor_range_m`` are not shown to the avoider. ``batch``:
    decide every agent of a tick in one ``command_many`` call when the avoider has one
    (with a :class:`~uavfleet.avoidance.base.Crowd` table when every agent sees every
    other); each agent-step is then charged an equal share of the call."""
    cfg = config or AvoidanceConfig()
    n = len(agents)
    states = [initial_state(a.spec) for a in agents]
    followers = [PathFollower.start(a.path, goal_radius_m) for a in agents]
    arrival = [math.inf] * n
    tracks = [[s.position] for s in states]
    cmds: list[list[Command]] = [[] for _ in agents]
    compute: list[float] = []
    min_sep = math.inf
    min_clear = math.inf
    intrusions = 0
    ticks = math.ceil(t_max_s / dt_s - 1e-9)
    end_tick = ticks
    everyone = math.isinf(sensor_range_m)
    for tick in range(ticks):
        t = tick * dt_s
        live = [o for o in obstacles if o.appears_s <= t + 1e-9]
        shapes = [o.at(t) for o in live]
        views = [
            ObstacleView(o.id, sh, o.velocity, o.known) for o, sh in zip(live, shapes, strict=True)
        ]
        # every agent as the others see it, once per tick (shared by the situations, as
        # the simulator shares them)
        seen = (
            [Neighbour(o.id, o.position, velocity(o)) for o in states]
            if avoider is not None
            else []
        )
        new_states: list[UAVState] = []
        tick_cmds: list[Command | None] = [None] * n
        sits: list[Situation] = []
        for i, (ag, s) in enumerate(zip(agents, states, strict=True)):
            followers[i] = followers[i].update(s.position)
            f = followers[i]
            if f.done and not math.isfinite(arrival[i]):
                arrival[i] = t
            waypoint: Point | None
            if f.done:
                nominal = loiter_command(ag.spec, s, f.path[-1])
                waypoint = None
            else:
                waypoint = f.target
                nominal = heading_command(ag.spec, s, waypoint, stop_at_target=f.is_final)
            if avoider is None:
                cmd = nominal
            else:
                sit = Situation(
                    state=s,
                    spec=ag.spec,
                    waypoint=waypoint,
                    obstacles=tuple(
                        v
                        for v in views
                        if v.polygon.distance(shapely.Point(s.position)) <= sensor_range_m
                    ),
                    neighbours=(
                        (*seen[:i], *seen[i + 1 :])
                        if everyone
                        else tuple(
                            nb
                            for j, nb in enumerate(seen)
                            if j != i and math.dist(nb.position, s.position) <= sensor_range_m
                        )
                    ),
                    dt_s=dt_s,
                    margin_m=margin_m,
                    separation_m=separation_m,
                    config=cfg,
                    nominal=nominal,
                )
                if batch:
                    sits.append(sit)
                    continue
                t0 = clock()
                cmd = avoider.command(sit)
                compute.append(clock() - t0)
            tick_cmds[i] = cmd
        if sits:
            crowd = None
            if everyone:
                crowd = Crowd(
                    np.array([[*nb.position, *nb.velocity] for nb in seen]).reshape(-1, 4),
                    np.arange(n, dtype=np.int64),
                )
            t0 = clock()
            got = commands(avoider, sits, crowd) if avoider is not None else []
            share = (clock() - t0) / len(sits)
            compute += [share] * len(sits)
            tick_cmds = list(got)
        for i, (ag, s) in enumerate(zip(agents, states, strict=True)):
            decided = tick_cmds[i]
            assert decided is not None
            cmd = decided
            cmds[i].append(cmd)
            swept = sweep(ag.spec, s, cmd, dt_s, 4)
            line = LineString(swept)
            for sh in shapes:
                if line.intersects(sh) and not line.touches(sh):
                    intrusions += 1
                    break
            new_states.append(step(ag.spec, s, cmd, dt_s))
        states = new_states
        t1 = t + dt_s
        pts = np.array([s.position for s in states])
        for i in range(n):
            tracks[i].append(states[i].position)
        if n > 1:
            d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
            d[np.diag_indices(n)] = math.inf
            min_sep = min(min_sep, float(d.min()))
        cur = [o.at(t1) for o in obstacles if o.appears_s <= t1 + 1e-9]
        if cur:
            dist = shapely.distance(np.array(cur, dtype=object)[:, None], shapely.points(pts))
            min_clear = min(min_clear, float(np.min(dist)))
        if all(math.isfinite(a) for a in arrival) and end_tick == ticks:
            end_tick = tick + round(1.0 / dt_s)
        if tick >= end_tick:
            break
    return Run(
        arrival_s=tuple(arrival),
        min_separation_m=min_sep,
        min_clearance_m=min_clear,
        intrusions=intrusions,
        tracks=np.array(tracks, dtype=np.float64),
        commands=tuple(tuple(c) for c in cmds),
        step_compute_s=tuple(compute),
    )


# -- scenarios shared by tests and benchmarks ----------------------------------------------


def fixed_wing(uid: str, position: Point, heading: float, speed: float = 10.0) -> UAVSpec:
    """A fixed-wing spec with the default 40 deg/s turn-rate limit."""
    return UAVSpec(uid, position, heading, speed, VehicleKind.FIXED_WING, math.radians(40.0))


def multirotor(uid: str, position: Point, heading: float, speed: float = 5.0) -> UAVSpec:
    """A multirotor spec: 180 deg/s yaw rate, 2 m/s^2."""
    return UAVSpec(uid, position, heading, speed, VehicleKind.MULTIROTOR, math.radians(180.0), 2.0)


SpecFactory = Callable[[str, Point, float], UAVSpec]


def ring(n: int, radius_m: float, make: SpecFactory = fixed_wing) -> list[Agent]:
    """``n`` agents evenly on a circle, each flying through the centre to the antipode."""
    out = []
    for i in range(n):
        a = 2.0 * math.pi * i / n
        p = (radius_m * math.cos(a), radius_m * math.sin(a))
        out.append(Agent(make(f"u{i}", p, a + math.pi), (p, (-p[0], -p[1]))))
    return out


def head_on(distance_m: float, make: SpecFactory = fixed_wing) -> list[Agent]:
    """Two agents flying at each other along the x axis, each to the other's start."""
    a, b = (-distance_m / 2.0, 0.0), (distance_m / 2.0, 0.0)
    return [Agent(make("a", a, 0.0), (a, b)), Agent(make("b", b, math.pi), (b, a))]


def crossing(
    distance_m: float, make: SpecFactory = fixed_wing, per_stream: int = 3, spacing_m: float = 20.0
) -> list[Agent]:
    """Two perpendicular streams of ``per_stream`` agents side by side (``spacing_m`` apart),
    one flying east and one flying north, crossing around the origin; each agent flies
    ``distance_m``."""
    h = distance_m / 2.0
    offs = [(j - (per_stream - 1) / 2.0) * spacing_m for j in range(per_stream)]
    out = [Agent(make(f"e{j}", (-h, o), 0.0), ((-h, o), (h, o))) for j, o in enumerate(offs)]
    out += [
        Agent(make(f"n{j}", (o, -h), 0.5 * math.pi), ((o, -h), (o, h))) for j, o in enumerate(offs)
    ]
    return out


def box(cx: float, cy: float, w: float, h: float) -> Polygon:
    """An axis-aligned rectangle centred at (cx, cy) (m)."""
    return Polygon(
        [
            (cx - w / 2, cy - h / 2),
            (cx + w / 2, cy - h / 2),
            (cx + w / 2, cy + h / 2),
            (cx - w / 2, cy + h / 2),
        ]
    )
