"""Flyable plans in the simulator: fixed-wings fly lines and arcs of their turn radius.

Frame and units: local east-north plane, metres, seconds, radians (CCW from east).

With ``planning.flyable`` (the default), a fixed-wing UAV whose vehicle flies the turn-rate
command (the kinematic model; see :func:`flies_commands`) is planned with
:class:`~uavfleet.planning.flyable.FlyablePlanner` from its current position **and
heading** (mission start, task change, a pop-up that blocks the rest of its path, and after
an avoidance detour) and follows the plan with
:class:`~uavfleet.vehicles.arc_guidance.ArcTracker` instead of vertex chasing.
:class:`FlyablePlans` holds one planner per turn radius, fed the same known obstacles as the
run's polyline planner; :class:`ArcFollower` is the follower the simulator keeps per UAV.

The avoidance layer still gets its turn: each tick the tracker's command is the *nominal*
command of the avoider's :class:`~uavfleet.avoidance.base.Situation` and the waypoint is a
point of the plan ahead (``carrot``), so the potential field scores its candidates against
staying on the plan. The avoider is consulted when something the plan does not account
for is near (another UAV that may come within ``influence_m`` over the avoider's horizon,
:func:`watch_m`; an obstacle the planner does not know) or
the aircraft is off its plan by more than the tracking allowance; otherwise the tracker's
command is flown as is (the plan was verified against the known obstacles with the margin,
and the potential field's constant-turn-rate roll-out of the nominal command would only
second-guess the arcs). After a detour (the aircraft ends up off the plan by more than the
allowance) the UAV is replanned from its pose.

Tracking allowance (the margin budget): the kinematic fixed-wing flies exact arcs at the
commanded turn rate, and the tracker's feed-forward is the path's own heading change over
the coming tick, so the only error left is a tick that straddles a line/arc junction:
``(v dt)^2 / (2 R) + 1 cm`` (:func:`tracking_allowance_m`, tested on random plans in
``tests/test_flyable.py``). The flown clearance to known obstacles is therefore at least
``margin_m`` minus that allowance wherever the avoider did not have to intervene (the sweep
in ``tests/test_sim_flyable.py`` checks it on dense maps).

A JSBSim aircraft (``dynamics: jsbsim``) must roll into each bank and wanders in speed and
height: it is tracked with the lead, lookahead and bank authority of
:mod:`uavfleet.vehicles.aircraft` (the tracker may command up to the
``BANK_AUTHORITY_DEG`` turn rate, while plans use the ``MAX_BANK_DEG`` radius), keeps
within its aircraft's measured tracking bound of the plan, and its plans keep that bound
beyond the margin (:func:`planning_reserve_m`: a planner at ``margin_m + reserve``; the
holding circles likewise), so its flown clearance is at least ``margin_m`` itself.

In wind (:class:`~uavfleet.sim.vehicles.WindVehicle`, which flies the commanded course
rate over the ground with its nose crabbed into the wind it estimates), the plans are
ground paths: each kinematic fixed-wing is planned with the radius it can hold over the
ground, ``R_g = (V + W_max)^2 / (V w_max)`` (:func:`~uavfleet.planning.wind.
ground_turn_radius_m`: its spec in the run carries it, see
:func:`~uavfleet.sim.disturbances.planning_scenario`), and the vehicle states its own
allowance (:func:`~uavfleet.sim.disturbances.wind_tracking_allowance_m`: gusts), which the
planners keep beyond the margin.

Holding (no task, or waiting for a plan): a fixed-wing with flyable plans circles on a
verified circle tangent to its pose (:meth:`FlyablePlans.hold`: 1.5, 1.25 or 1 turn radii,
left or right, the first that keeps the margin), flown by the tracker like a plan; where
none is clear, such a circle after a clear straight run-out of 1, 2 or 4 turn radii; where
none of those is clear either it loiters as before (a left circle of 1.5 turn radii, steered by
the avoider near obstacles).

Where no flyable plan exists from the pose (``cannot_round``; a start inside the margin
after a detour; see the planner's statuses), the UAV holds on a verified circle and tries
again from headings 30 degrees apart, up to a full turn (``PathPlanned`` without a path,
``retry_s``); without a clear holding circle, or after that turn, it falls back to the run's
polyline planner from the nearest free point, as every UAV did before (the ``PathPlanned``
event's ``flyable`` holds the flyable status), and tries a flyable plan again every
``R / v`` seconds (:data:`~uavfleet.sim.tasking.FLYABLE_RETRIES` times in all).

The assignment's costs for fixed-wings with flyable plans come from
:mod:`uavfleet.sim.flyable_costs` (the UAV-to-task leg from the UAV's pose and heading).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from shapely.geometry import Polygon

from uavfleet.planning.dubins import Arc, FlyablePath, Line
from uavfleet.planning.flyable import FlyablePlanner, FlyableResult
from uavfleet.planning.wind import wind_bound_mps
from uavfleet.sim.hold_screen import surely_blocked, surely_clear
from uavfleet.vehicles import aircraft as _aircraft
from uavfleet.vehicles.arc_guidance import ArcTracker
from uavfleet.world import Command, Dynamics, Point, Scenario, UAVSpec, UAVState, VehicleKind

if TYPE_CHECKING:
    from uavfleet.planning._verify import ShapelyVerifier
    from uavfleet.sim.disturbances import Disturbances

CHORD_FRACTION = 0.005
"""Chords of the plan's polyline (events, blocking checks) stay within this fraction of the
turn radius of the arcs (at most 5 cm): a faithful drawing, a few dozen points a turn."""


HOLD_RADII = (1.5, 1.25, 1.0)
HOLD_RUNOUTS = (1.0, 2.0, 4.0)
"""Straight run-outs (turn radii) tried before a holding circle when none is clear from the
pose (:meth:`FlyablePlans.hold`)."""
"""Radii of the holding circles tried (turn radii): the loiter's 1.5 first."""


def flies_commands(driver: object) -> bool:
    """Whether a vehicle driver flies the turn-rate command it is given (a simulated model)
    rather than steering for the waypoint with an autopilot of its own (a MAVLink vehicle):
    only the former can fly arcs on their curvature. Drivers say so with a
    ``follows_turn_rate`` attribute (default: no)."""
    return bool(getattr(driver, "follows_turn_rate", False))


def tracking_allowance_m(spec: UAVSpec, dt_s: float) -> float:
    """How far (m) the kinematic fixed-wing may stray from a flyable plan it tracks:
    ``(v dt)^2 / (2 R) + 0.01`` (see the module doc)."""
    r = max(spec.min_turn_radius_m, 1e-6)
    return (spec.speed_mps * dt_s) ** 2 / (2.0 * r) + 0.01


def watch_m(scenario: Scenario, specs: Sequence[UAVSpec], disturbances: Disturbances) -> float:
    """How close (m) another UAV must be for a UAV on a flyable plan or a holding circle
    to ask the avoider: ``influence_m`` plus the separation (and its navigation allowance)
    plus what two UAVs can fly towards each other over the avoider's horizon (twice the
    fleet's top ground speed, airspeed plus the wind bound; for a fixed-wing the horizon
    the avoider rolls out, ``1.25 / w_max + margin / v``). Asked only within
    ``influence_m``, two of the paper's 2 m/s aircraft crossing in wind met the avoider
    1.5 s before they met each other and passed 1.9 m apart of 2 m: too late for aircraft
    that cannot stop."""
    d = disturbances
    wind_mps = wind_bound_mps(d.config.wind) if d.wind is not None else 0.0
    separation_m = scenario.sim.separation_m + d.separation_allowance_m
    margin_m = scenario.margin_m + d.navigation_allowance_m
    av = scenario.avoidance
    v_top, t_top = 0.0, max(av.horizon_s, 2.0)
    for sp in specs:
        v_top = max(v_top, sp.speed_mps + wind_mps)
        if sp.kind is VehicleKind.FIXED_WING and sp.speed_mps > 0.0:
            t_top = max(t_top, 1.25 / sp.max_turn_rate_rad_s + margin_m / sp.speed_mps)
    return av.influence_m + separation_m + 2.0 * v_top * t_top


def planning_reserve_m(spec: UAVSpec) -> float:
    """How far (m) beyond the margin ``spec``'s flyable plans keep from obstacles: a JSBSim
    aircraft's tracking bound (:func:`uavfleet.vehicles.aircraft.planning_reserve_m`), 0
    for the kinematic model (whose allowance, :func:`tracking_allowance_m`, is
    centimetres)."""
    if spec.dynamics is not Dynamics.JSBSIM:
        return 0.0
    return _aircraft.planning_reserve_m(spec.aircraft, spec.min_turn_radius_m)


def tracking_spec(spec: UAVSpec) -> UAVSpec:
    """The spec the arc tracker steers ``spec`` with: a JSBSim aircraft may turn at the
    rate of the autopilot's bank authority (``BANK_AUTHORITY_DEG``) to close an error;
    any other vehicle as is."""
    if spec.dynamics is not Dynamics.JSBSIM or spec.speed_mps <= 0.0:
        return spec
    rate = _aircraft.turn_rate_rad_s(spec.speed_mps, _aircraft.BANK_AUTHORITY_DEG)
    return replace(spec, max_turn_rate_rad_s=max(rate, spec.max_turn_rate_rad_s))


def _first_clear_circle(v: ShapelyVerifier, r0: float, p: Point, heading_rad: float) -> Arc | None:
    """The first full turn tangent to the pose (``p`` m, heading rad) of ``HOLD_RADII``
    times ``r0`` (m), to the left, then to the right, that ``v`` finds clear (the distance
    screens first); None when none is."""
    for k in HOLD_RADII:
        r = k * r0
        for side in (1.0, -1.0):
            cx = p[0] - side * r * math.sin(heading_rad)
            cy = p[1] + side * r * math.cos(heading_rad)
            arc = Arc((cx, cy), r, math.atan2(p[1] - cy, p[0] - cx), side * 2.0 * math.pi)
            if surely_clear(v, arc) or (not surely_blocked(v, arc) and v.segment_clear(arc)):
                return arc
    return None


class FlyablePlans:
    """One :class:`FlyablePlanner` per turn radius (m) over the run's known obstacles
    (``obstacles``: id -> raw polygon, m) with ``margin_m`` (m); pop-ups join every planner
    with :meth:`add_obstacle`."""

    def __init__(
        self, obstacles: Mapping[str, Polygon], margin_m: float, *, enabled: bool = True
    ) -> None:
        self.enabled = bool(enabled)
        self.margin_m = float(margin_m)
        self._obstacles: dict[str, Polygon] = dict(obstacles)
        self._planners: dict[tuple[float, float], FlyablePlanner] = {}

    @classmethod
    def of(cls, scenario: Scenario) -> FlyablePlans:
        """The plans of ``scenario``: its known obstacles, margin and ``planning.flyable``."""
        return cls(
            {o.id: o.shape() for o in scenario.obstacles},
            scenario.margin_m,
            enabled=scenario.planning.flyable,
        )

    def applies(self, spec: UAVSpec, driver: object) -> bool:
        """Whether ``spec`` gets flyable plans: flyable planning on, a fixed-wing, a driver
        that flies commands (:func:`flies_commands`)."""
        return (
            self.enabled
            and spec.kind is VehicleKind.FIXED_WING
            and spec.min_turn_radius_m > 0.0
            and flies_commands(driver)
        )

    def planner(self, radius_m: float, reserve_m: float = 0.0) -> FlyablePlanner:
        """The planner for turn radius ``radius_m`` (m) at the margin plus ``reserve_m``
        (m), built on first use."""
        key = (radius_m, reserve_m)
        p = self._planners.get(key)
        if p is None:
            p = FlyablePlanner(dict(self._obstacles), self.margin_m + reserve_m, radius_m)
            self._planners[key] = p
        return p

    def prepare(self, specs: Iterable[UAVSpec]) -> None:
        """Build the planner of every one of ``specs`` (the fleet's fixed-wings with flyable
        plans) with all its widths (:meth:`FlyablePlanner.prepare`), before the run's clock
        starts rather than inside its first assignment event."""
        for spec in specs:
            self.planner(spec.min_turn_radius_m, planning_reserve_m(spec)).prepare()

    def add_obstacle(self, oid: str, polygon: Polygon) -> None:
        """A static pop-up joins the map of every planner (and of those built later)."""
        self._obstacles[oid] = polygon
        for p in self._planners.values():
            p.add_obstacle(oid, polygon)

    def hold(self, spec: UAVSpec, position: Point, heading_rad: float) -> FlyablePath | None:
        """A holding circle for ``spec`` from the pose (m, rad): the first of the circles
        tangent to it (radius ``HOLD_RADII`` turn radii, to the left, then to the right)
        that keeps the margin (plus :func:`planning_reserve_m`) from every known obstacle
        (checked like the planner's arcs), as one full turn; where none does, a clear
        straight run-out (``HOLD_RUNOUTS``) and the first such circle at its end (the path's
        last segment is the circle); None when none does."""
        r0 = spec.min_turn_radius_m
        v = self.planner(r0, planning_reserve_m(spec)).verifier
        arc = _first_clear_circle(v, r0, position, heading_rad)
        if arc is not None:
            return FlyablePath((arc,))
        # none from the pose: straight on first (a clear run-out of ``HOLD_RUNOUTS`` turn
        # radii), then the circles tangent at its end
        c, sn = math.cos(heading_rad), math.sin(heading_rad)
        for d in HOLD_RUNOUTS:
            end = (position[0] + d * r0 * c, position[1] + d * r0 * sn)
            run = Line((float(position[0]), float(position[1])), end)
            if not v.segment_clear(run):
                break  # a longer run-out crosses the same obstacle
            arc = _first_clear_circle(v, r0, end, heading_rad)
            if arc is not None:
                return FlyablePath((run, arc))
        return None

    def plan(
        self, spec: UAVSpec, position: Point, heading_rad: float, goal: Point
    ) -> FlyableResult:
        """A flyable path for ``spec`` from the pose (m, rad) to ``goal`` (m), keeping the
        margin plus :func:`planning_reserve_m`."""
        planner = self.planner(spec.min_turn_radius_m, planning_reserve_m(spec))
        return planner.plan(position, heading_rad, goal)


def densify(path: FlyablePath, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points of ``path`` (``(n, 2)``, m) and their arc lengths (``(n,)``, m): every line's
    ends, and each arc as chords within ``CHORD_FRACTION * radius_m`` (at most 5 cm).

    One pass of numpy over all the arcs' chord points: each arc's arc lengths as
    ``np.linspace`` makes them (``i * (length / n)``, the last one ``length``), its angles
    and points as :meth:`~uavfleet.planning.dubins.Arc.points_at` computes them, element by
    element the same operations, so the same floats as :func:`densify_reference` (the
    segment-by-segment reference, ``tests/test_sim_flyable_densify.py``)."""
    err = min(0.05, max(1e-3, CHORD_FRACTION * radius_m))
    segs = path.segments
    off = path.offset_list()  # arc length at each segment's start: the sums in order
    ss_l = [0.0]
    pts_l = [path.start]
    arcs: list[tuple[int, int, Arc, float]] = []  # (first row, points, arc, its start s)
    for k, g in enumerate(segs):
        if isinstance(g, Arc):
            n = max(1, math.ceil(abs(g.sweep) / g.chord_angle(err)))
            arcs.append((len(ss_l), n, g, off[k]))
            ss_l.extend([0.0] * n)
            pts_l.extend([(0.0, 0.0)] * n)
        else:
            ss_l.append(off[k] + g.length)
            pts_l.append(g.end)
    pts = np.array(pts_l, dtype=np.float64)
    ss = np.array(ss_l, dtype=np.float64)
    if not arcs:
        return pts, ss
    ns = np.array([n for _, n, _, _ in arcs])
    per = np.array(
        [(g.length / n, g.length, g.start_angle, g.direction, g.radius, *g.center, s0)
         for _, n, g, s0 in arcs]
    )  # fmt: skip
    step, length, a0, d, rad, cx, cy, s0 = np.repeat(per, ns, axis=0).T
    first = np.cumsum(ns) - ns  # each arc's first chord point, in the arcs' rows
    idx = np.arange(1, len(step) + 1) - np.repeat(first, ns)
    u = idx * step + 0.0  # ``np.linspace(0, L, n + 1)[1:]``: its formula, its last value L
    ends = first + ns - 1
    u[ends] = length[ends]
    ang = a0 + d * np.clip(u, 0.0, length) / rad
    rows = np.repeat(np.array([r for r, _, _, _ in arcs]), ns) + idx - 1
    pts[rows, 0] = cx + rad * np.cos(ang)
    pts[rows, 1] = cy + rad * np.sin(ang)
    ss[rows] = s0 + u
    return pts, ss


def densify_reference(path: FlyablePath, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`densify` segment by segment (the reference its tests compare it with)."""
    err = min(0.05, max(1e-3, CHORD_FRACTION * radius_m))
    pts: list[np.ndarray] = [np.array([path.start], dtype=np.float64)]
    ss: list[np.ndarray] = [np.zeros(1)]
    s0 = 0.0
    for g in path.segments:
        if isinstance(g, Arc):
            n = max(1, math.ceil(abs(g.sweep) / g.chord_angle(err)))
            u = np.linspace(0.0, g.length, n + 1)[1:]
            pts.append(g.points_at(u))
            ss.append(s0 + u)
        else:
            pts.append(np.array([g.end], dtype=np.float64))
            ss.append(np.array([s0 + g.length]))
        s0 += g.length
    return np.concatenate(pts), np.concatenate(ss)


@dataclass(frozen=True)
class ArcFollower:
    """A flyable plan being flown: the tracker (progress ``s`` along the path, m) and the
    plan's points with their arc lengths (see :func:`densify`). Frozen: :meth:`command`
    returns the next follower."""

    tracker: ArcTracker
    points: np.ndarray
    s_of_points: np.ndarray

    @classmethod
    def start(cls, path: FlyablePath, spec: UAVSpec) -> ArcFollower:
        """Fly ``path`` from its start; a JSBSim aircraft with the lead and lookahead of
        :mod:`uavfleet.vehicles.aircraft` (see the module doc)."""
        radius = spec.min_turn_radius_m
        pts, ss = densify(path, radius)
        if spec.dynamics is Dynamics.JSBSIM:
            tracker = ArcTracker.start(
                path,
                spec,
                radius,
                lookahead_radii=_aircraft.TRACKER_LOOKAHEAD_R,
                lead_s=_aircraft.TRACKER_LEAD_S,
            )
        else:
            tracker = ArcTracker.start(path, spec, radius)
        return cls(tracker, pts, ss)

    @property
    def path(self) -> FlyablePath:
        return self.tracker.path

    @property
    def done(self) -> bool:
        """The progress reached the end of the plan."""
        return self.tracker.done

    @property
    def goal(self) -> Point:
        return self.path.end

    def polyline(self) -> tuple[Point, ...]:
        """The whole plan as points (m)."""
        return tuple((float(x), float(y)) for x, y in self.points)

    def rest(self, position: Point) -> list[Point]:
        """``position`` (m) and the plan's points beyond the current progress: what is
        left to fly (for blocking checks)."""
        i = int(np.searchsorted(self.s_of_points, self.tracker.s, side="right"))
        return [position, *((float(x), float(y)) for x, y in self.points[i:])]

    def remaining_m(self, position: Point) -> float:
        """Distance (m) left: from ``position`` back to the plan, then along it."""
        at = self.__dict__.get("_at_s")  # the plan's point at the progress, if known
        x, y = at if at is not None else self.path.pose_at(self.tracker.s)[:2]
        return math.hypot(position[0] - x, position[1] - y) + self.path.length - self.tracker.s

    def off_track_m(self, position: Point) -> float:
        """Distance (m) from ``position`` to the plan near the current progress."""
        return abs(self.tracker.locate(position).cross_track_m)

    def carrot(self, speed_mps: float, horizon_s: float) -> Point:
        """The plan's point ``speed * horizon`` (m) beyond the progress (its end at most):
        the waypoint the avoider scores its candidates against (already known when this
        follower came from :func:`~uavfleet.sim.fleet_tracker.command_many` with the same speed and horizon)."""
        known = self.__dict__.get("_carrot")
        if known is not None and known[0] == speed_mps and known[1] == horizon_s:
            return known[2]  # type: ignore[no-any-return]
        x, y, _ = self.path.pose_at(self.tracker.s + speed_mps * max(horizon_s, 1e-3))
        return (x, y)

    def command(
        self, spec: UAVSpec, state: UAVState, dt_s: float
    ) -> tuple[ArcFollower, Command, float]:
        """The follower after the vehicle reached ``state``, the tracker's command for the
        next tick of ``dt_s`` (s), and how far (m) the vehicle is from the plan's point at
        the new progress (its cross-track error, without a second projection)."""
        tr, cmd = self.tracker.command(tracking_spec(spec), state, dt_s)
        x, y, _ = tr.path.pose_at(tr.s)
        off = math.hypot(state.position[0] - x, state.position[1] - y)
        return ArcFollower(tr, self.points, self.s_of_points), cmd, off
