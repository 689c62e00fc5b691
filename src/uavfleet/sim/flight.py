"""One tick of flight for the whole fleet: sensing, the avoider's view, commands, vehicle
steps and the tick's safety measurements.

The :class:`~uavfleet.sim.engine.Simulator` owns the heap, the loop and the dispatch; at
each tick entry it calls :meth:`Flight.tick`. A :class:`Flight` is given the run's pieces
(the vehicle records, the knowledge of pop-ups, the tasking, the disturbances, the safety
monitor, the avoider and the shared event log) and one callback, ``on_detection``, by
which the engine hears of each pop-up a UAV sensed (what follows a detection, replans and
unreachable tasks, is the engine's dispatch). Within a tick, the order of work is fixed
(the golden runs pin it): winds, beliefs, sensing (each detection acted on before the next
is looked for), the obstacles near each UAV, each UAV's order in id order, one avoider
batch, the vehicle steps, navigation, distances, safety, task completion, the stall watch.

The tick works on the whole fleet at once where a layer allows it: one spatial query for
the obstacles near every UAV, one avoider call for every situation (when the avoider has
``command_many``), one vectorised step for the plain kinematic vehicles, one safety
measurement of all swept segments. Each gives exactly what the per-UAV calls gave (the
decisions of a tick only read the states at its start), so the golden runs are unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from uavfleet.avoidance.base import Avoider, Crowd, Neighbour, ObstacleView, Situation, commands
from uavfleet.geometry import MarginGeometry
from uavfleet.planning.dubins import FlyablePath
from uavfleet.sim import closeness
from uavfleet.sim._arrays import float_rows
from uavfleet.sim.disturbances import Disturbances, lookahead_m
from uavfleet.sim.fleet_tracker import FirstCommands, command_many
from uavfleet.sim.fleet_view import FleetView
from uavfleet.sim.flyable import ArcFollower, tracking_allowance_m, watch_m
from uavfleet.sim.knowledge import Detection, Knowledge
from uavfleet.sim.nearby import Nearby
from uavfleet.sim.safety import SafetyMonitor
from uavfleet.sim.state import UAVRecord, alive_records
from uavfleet.sim.tasking import Tasking, start_loiter
from uavfleet.sim.trace import TraceEvent
from uavfleet.sim.vehicles import apply_orders
from uavfleet.world import Command, Scenario, UAVSpec, UAVState

XY = tuple[float, float]
_Row = tuple[ArcFollower, tuple[ArcFollower, Command, float], float, bool]
"""A UAV's row of the tick's tracker batch (see :meth:`Flight._track_all`)."""


class Flight(FleetView):
    """The tick of one run (see the module doc). ``events`` is the run's event log (this
    piece appends the tick's safety events to it); ``on_detection`` is called with each
    detection, in order, while the tick senses."""

    batch_tracker = True
    """The arc tracker of every UAV on a flyable plan (or holding circle) in one compiled
    call at the start of the tick (:func:`~uavfleet.sim.fleet_tracker.command_many`); False: one
    Python call per UAV (the reference it is tested against; the same results)."""

    def __init__(
        self,
        scenario: Scenario,
        uavs: Mapping[str, UAVRecord],
        *,
        avoider: Avoider,
        geometry: MarginGeometry,
        safety: SafetyMonitor,
        knowledge: Knowledge,
        disturbances: Disturbances,
        tasking: Tasking,
        events: list[TraceEvent],
        on_detection: Callable[[Detection], None],
    ) -> None:
        self.scenario = scenario
        self.cfg = scenario.sim
        self.uavs = uavs
        self.avoider = avoider
        self.safety = safety
        self.knowledge = knowledge
        self.disturbances = disturbances
        self.tasking = tasking
        self.events = events
        self._on_detection = on_detection
        self.nearby = Nearby(scenario, geometry, safety, knowledge)
        self._view([], [], None)
        self._watch = watch_m(scenario, [u.spec for u in uavs.values()], disturbances)
        self._tracked = FirstCommands()  # this tick's tracker commands, computed together
        self._allowance: dict[int, tuple[UAVSpec, float, float]] = {}
        """Per spec (by identity: the spec, dt, its :func:`tracking_allowance_m`)."""
        self._rows: list[_Row | None] = []  # this tick's rows of the tracker batch
        self._unknown: dict[int, tuple[tuple[ObstacleView, ...], bool]] = {}
        """Per tuple of nearby obstacles (by identity): it, and whether one is unknown to
        the planner (the tuples of static obstacles come back from tick to tick)."""

    def update_beliefs(self) -> None:
        """Each live UAV's navigation solution from its true state (navigation noise on)."""
        d = self.disturbances
        if d.navigation is None:
            return
        for u in self.uavs.values():
            u.believed = d.believed(u.driver.state()) if u.alive else None

    def tick(self, t: float, dt: float) -> None:
        """One tick for every live UAV: sense, decide (every avoider situation of the tick
        in one batch call when the avoider has one), step, measure. The decisions only read
        the states at the start of the tick, so deciding them together is deciding them
        one after the other."""
        alive = alive_records(self.uavs)
        if not alive:
            return
        d = self.disturbances
        ids = [u.id for u in alive]
        truth_list = [u.driver.state() for u in alive]
        truth = dict(zip(ids, truth_list, strict=True))
        if d.wind is not None:
            d.set_winds(dt, {u.id: u.driver for u in alive})
        # decisions use what each UAV believes of itself, the measurements the truth (the
        # same states without navigation noise)
        states = truth if d.navigation is None else {u.id: u.nav_state() for u in alive}
        self._sense(t, alive, truth)
        views = self.knowledge.views(t)
        # every UAV as the others see it, built on first use in the tick; with position
        # reports lost or late (comms), each UAV has its own view of the others (``heard``)
        heard = None if d.positions is None else d.neighbours(t, states)
        near_all = self.nearby.near(alive, states, views)
        self._view(ids, [states[uid] for uid in ids], heard)
        self._tracked = (
            self._track_all(alive, states, dt) if self.batch_tracker else FirstCommands()
        )
        targets, cmds, sits, own = self._orders(t, dt, alive, near_all)
        if sits:
            crowd = (
                Crowd(_crowd_table(self._seen), np.array(own, dtype=np.int64))
                if heard is None
                else None  # the tuples differ per UAV: the avoider reads them
            )
            decided = iter(commands(self.avoider, sits, crowd))
            cmds = [c if c is not None else next(decided) for c in cmds]
        moved = apply_orders([u.driver for u in alive], cmds, targets, t, dt)
        t1 = t + dt
        d.advance_navigation(dt)
        self.update_beliefs()
        believed = {u.id: u.nav_state() for u in alive}
        before = [st.position for st in truth_list]
        after = [st.position for st in moved]
        for u, a, b in zip(alive, before, after, strict=True):
            if u.task is None or u.follower is None:  # holding: no task, or waiting for a plan
                u.loiter_distance_m += math.hypot(a[0] - b[0], a[1] - b[1])  # dist(a, b)
            else:
                u.distance_m += math.hypot(a[0] - b[0], a[1] - b[1])
        self.events += self.safety.flown_many(t1, ids, before, after, self.knowledge.shapes(t1))
        self._check_separation(t1, dict(zip(ids, after, strict=True)))
        self.tasking.check_tasks(t1, alive, states, believed)
        self.tasking.check_progress(t1, alive, believed)

    def _orders(
        self,
        t: float,
        dt: float,
        alive: Sequence[UAVRecord],
        near_all: Sequence[tuple[ObstacleView, ...]],
    ) -> tuple[list[XY | None], list[Command | None], list[Situation], list[int]]:
        """Each UAV's order of the tick (a command, or None where the avoider decides its
        situation, listed with its index). With the fleet's tracker batch, a UAV on its
        plan or holding circle that needs no replan and no new circle (the common tick) is
        decided here from its row of the batch (``_rows``), in :meth:`_fly_arcs`' and
        :meth:`_fly_hold`'s order of tests and with their values; the others (and every
        UAV without the batch: the reference) by :meth:`_order` (one call of those
        methods or :meth:`_fly_vertices`)."""
        targets: list[XY | None] = []
        cmds: list[Command | None] = []
        sits: list[Situation] = []
        own: list[int] = []
        fleet, watch = self._fleet, self._watch
        horizon = max(self.scenario.avoidance.horizon_s, 2.0)
        rows = self._rows if self.batch_tracker else [None] * len(alive)
        quick = self._heard is None and len(fleet) > closeness.LOOP_UP_TO
        crowded: list[bool] | None = None
        unknown = self._unknown
        if len(unknown) > 4096:  # tuples of ticks gone
            unknown.clear()
        situation = self._situation_of(dt)
        for i, u in enumerate(alive):
            s = fleet[i]
            near = near_all[i]
            order: Command | Situation
            target: XY | None
            row = rows[i]
            if row is not None:
                f, (f1, nominal, off_m), allow, done = row
                arcs = u.task is not None and isinstance(u.follower, ArcFollower)
                if f is not (u.follower if arcs else u.hold):
                    row = None  # (not met: the batch asked the follower this test finds)
            if row is None:
                order, target = self._order(t, dt, u, s, near)
            else:
                # an obstacle the planner does not know near (by the tuple: the nearby
                # obstacles' tuples are reused from tick to tick), else a UAV closer than
                # the watch distance (the fleet's screen once per tick, see _crowded)
                busy = False
                if near:
                    hit = unknown.get(id(near))
                    if hit is None or hit[0] is not near:
                        hit = unknown[id(near)] = (near, any(not v.known for v in near))
                    busy = hit[1]
                if busy:
                    pass
                elif quick:
                    if crowded is None:
                        self._crowded(u, watch)
                        crowded = self._close[watch]
                    busy = crowded[i]
                else:
                    busy = self._crowded(u, watch)
                # off_m > max(allow, the driver's): the driver asked only past the spec's
                off = off_m > allow and off_m > max(allow, _driver_allowance(u))
                if (off and not busy) or done:  # a replan, a new circle or another lap
                    if arcs:
                        order, target = self._fly_arcs(t, u, s, near, dt)
                    else:
                        order, target = self._fly_hold(u, s, near, dt)
                else:
                    if arcs:
                        u.follower = f1
                    else:
                        u.hold = f1
                    target = f1.carrot(s.speed_mps, horizon)
                    order = situation(u, s, target, near, i, nominal) if busy or off else nominal
            targets.append(target)
            if isinstance(order, Situation):  # decided below, with the tick's others
                cmds.append(None)
                sits.append(order)
                own.append(i)
            else:
                cmds.append(order)
        return targets, cmds, sits, own

    def _order(
        self,
        t: float,
        dt: float,
        u: UAVRecord,
        s: UAVState,
        near: tuple[ObstacleView, ...],
    ) -> tuple[Command | Situation, XY | None]:
        """One UAV's order of the tick by the methods (:meth:`_fly_vertices`,
        :meth:`_fly_arcs`, :meth:`_fly_hold`): a UAV on a polyline or loitering, every
        UAV without the fleet's tracker batch (the reference), and a follower the batch
        did not ask."""
        arcs = u.task is not None and isinstance(u.follower, ArcFollower)
        f = u.follower if arcs else u.hold
        if not (arcs or u.task is None or u.follower is None) or f is None:
            return self._fly_vertices(u, s, near, dt)
        if arcs:
            return self._fly_arcs(t, u, s, near, dt)
        return self._fly_hold(u, s, near, dt)

    def _fly_vertices(
        self,
        u: UAVRecord,
        s: UAVState,
        near: tuple[ObstacleView, ...],
        dt: float,
    ) -> tuple[Command | Situation, XY | None]:
        """One tick of a UAV on a polyline (or holding): the avoider's situation steering
        for the follower's vertex (or a loiter)."""
        target = self._target(u, s)
        if (u.task is None or u.follower is None) and u.loiter_center is not None:
            return self._loiter(u, s, near, dt), target
        return self._situation(u, s, target, near, dt), target

    def _fly_arcs(
        self,
        t: float,
        u: UAVRecord,
        s: UAVState,
        near: tuple[ObstacleView, ...],
        dt: float,
    ) -> tuple[Command | Situation, XY | None]:
        """One tick of a fixed-wing on a flyable plan (see :mod:`uavfleet.sim.flyable`): the
        arc tracker's command, through the avoider (as its nominal command, a point of the
        plan ahead as the waypoint) when another UAV is within ``influence_m``, an obstacle
        the planner does not know is near, or the aircraft is off its plan by more than the
        tracking allowance. Off the plan with nothing to avoid (after a detour), or at the
        plan's end short of the task, it is replanned from its pose first."""
        busy = self._busy(u, near)
        f = u.follower
        assert isinstance(f, ArcFollower)
        f, nominal, off_m = self._tracked.command(f, u.spec, s, dt)
        off = off_m > max(tracking_allowance_m(u.spec, dt), _driver_allowance(u))
        if (off and not busy) or f.done:
            self.tasking.plan(t, u, reason="off_track" if off else "plan_end")
            if not (u.task is not None and isinstance(u.follower, ArcFollower)):
                if (u.task is None or u.follower is None) and u.hold is not None:
                    return self._fly_hold(u, s, near, dt)
                return self._fly_vertices(u, s, near, dt)  # a polyline, or held
            f, nominal, off_m = u.follower.command(u.spec, s, dt)
            off = False
        u.follower = f
        return self._through_avoider(u, s, f, nominal, busy or off, near, dt)

    def _fly_hold(
        self,
        u: UAVRecord,
        s: UAVState,
        near: tuple[ObstacleView, ...],
        dt: float,
    ) -> tuple[Command | Situation, XY | None]:
        """One tick of a fixed-wing on its holding circle, like a plan (:meth:`_fly_arcs`):
        the circle starts over after each turn; off it with nothing to avoid, the UAV takes
        a new holding circle from its pose (or loiters as before if none is clear)."""
        busy = self._busy(u, near)
        f = u.hold
        assert f is not None
        f, nominal, off_m = self._tracked.command(f, u.spec, s, dt)
        off = off_m > max(tracking_allowance_m(u.spec, dt), _driver_allowance(u))
        if off and not busy:
            start_loiter(u, self.tasking.flyable)
            if u.hold is None:
                return self._fly_vertices(u, s, near, dt)
            f, nominal, off_m = u.hold.command(u.spec, s, dt)
            off = False
        elif f.done:  # the circle again (without the run-out it may have started with)
            lap = f.path if len(f.path.segments) == 1 else FlyablePath(f.path.segments[-1:])
            f, nominal, off_m = ArcFollower.start(lap, u.spec).command(u.spec, s, dt)
        u.hold = f
        return self._through_avoider(u, s, f, nominal, busy or off, near, dt)

    def _track_all(
        self, alive: Sequence[UAVRecord], states: Mapping[str, UAVState], dt: float
    ) -> FirstCommands:
        """The tracker's first command of the tick for every UAV that :meth:`_fly_arcs` or
        :meth:`_fly_hold` will ask (the same tests), in one call: each is a function of the
        follower, the spec and the state alone, so computing them first changes nothing.
        Also sets ``_rows``: per UAV of the tick, None, or the follower asked, the batch's
        ``(follower, command, off_m)``, the spec's tracking allowance (m, the off-track
        test reads the driver's too) and whether the new follower reached its plan's end
        (what :meth:`_orders` reads)."""
        fs, specs, sts, at = [], [], [], []
        for i, u in enumerate(alive):
            if u.task is not None and isinstance(u.follower, ArcFollower):
                f = u.follower
            elif (u.task is None or u.follower is None) and u.hold is not None:
                f = u.hold
            else:
                continue
            fs.append(f)
            specs.append(u.spec)
            sts.append(states[u.id])
            at.append(i)
        horizon = max(self.scenario.avoidance.horizon_s, 2.0)
        got = command_many(fs, specs, sts, dt, horizon) if fs else []
        rows: list[_Row | None] = [None] * len(alive)
        allowance = self._allowance
        for i, f, sp, r in zip(at, fs, specs, got, strict=True):
            allow = allowance.get(id(sp))
            if allow is None or allow[0] is not sp or allow[1] != dt:
                allow = (sp, dt, tracking_allowance_m(sp, dt))
                allowance[id(sp)] = allow
            tr = r[0].tracker
            rows[i] = (f, r, allow[2], tr.s >= tr.path.length - 1e-6)  # ArcTracker.done
        self._rows = rows
        return FirstCommands.known(fs, specs, sts, got)

    def _busy(self, u: UAVRecord, near: tuple[ObstacleView, ...]) -> bool:
        """Something a flyable plan does not account for is near: another UAV within
        :func:`~uavfleet.sim.flyable.watch_m`, or an obstacle the planner does not know."""
        return any(not v.known for v in near) or self._crowded(u, self._watch)

    def _through_avoider(
        self,
        u: UAVRecord,
        s: UAVState,
        f: ArcFollower,
        nominal: Command,
        ask: bool,
        near: tuple[ObstacleView, ...],
        dt: float,
    ) -> tuple[Command | Situation, XY | None]:
        """The tracker's ``nominal`` command, or (``ask``) the avoider's with it as the
        nominal and the plan's point ahead as the waypoint."""
        carrot = f.carrot(s.speed_mps, max(self.scenario.avoidance.horizon_s, 2.0))
        if not ask:
            return nominal, carrot
        return self._situation(u, s, carrot, near, dt, nominal=nominal), carrot

    def _loiter(
        self,
        u: UAVRecord,
        s: UAVState,
        near: tuple[ObstacleView, ...],
        dt: float,
    ) -> Command | Situation:
        """A UAV loitering about its centre: plain loiter guidance, or the avoider's
        situation when an obstacle or another UAV (within ``influence_m``) is near."""
        from uavfleet.vehicles.kinematics import loiter_command

        assert u.loiter_center is not None
        if not near and not self._crowded(u, self.scenario.avoidance.influence_m):
            return loiter_command(u.spec, s, u.loiter_center)
        return self._situation(u, s, u.loiter_center, near, dt)

    def _target(self, u: UAVRecord, s: UAVState) -> tuple[float, float] | None:
        """The path vertex to steer for (the follower skips vertices reached or passed);
        pushed about by wind or navigation noise, the point of the leg a lookahead ahead."""
        if u.follower is None or u.task is None:
            return u.loiter_center
        if isinstance(u.follower, ArcFollower):  # not reached: _fly_arcs handles those
            return u.follower.goal
        u.follower = u.follower.update(s.position)
        if not self.disturbances.steers_legs:
            return u.follower.target
        return u.follower.carrot(s.position, lookahead_m(u.spec, self.cfg.task_radius_m))

    def _sense(self, t: float, alive: Sequence[UAVRecord], states: Mapping[str, UAVState]) -> None:
        """Sensing at the UAVs' true positions, with the detection probability."""
        dist_ = self.disturbances
        draw = dist_.detects if dist_.detectors is not None else None
        for d in self.knowledge.sense(t, {u.id: states[u.id].position for u in alive}, draw):
            self._on_detection(d)

    # -- measurements -----------------------------------------------------------------------
    def check_start(self, t: float) -> None:
        """The measurements of a tick, on the states at mission start (a UAV starting too
        close to another or to an obstacle counts like one flying there)."""
        alive = alive_records(self.uavs)
        states = {u.id: u.driver.state() for u in alive}
        for u in alive:
            p = states[u.id].position
            self._check_safety(t, u, p, p)
        self._check_separation(t, {u.id: states[u.id].position for u in alive})

    def _check_safety(self, t: float, u: UAVRecord, a: XY, b: XY) -> None:
        self.events += self.safety.flown(t, u.id, a, b, self.knowledge.shapes(t))

    def _check_separation(self, t: float, positions: Mapping[str, XY]) -> None:
        """Every pair of the live UAVs at ``positions`` (id -> m, in visiting order)."""
        self.events += self.safety.separation(t, positions)


def _crowd_table(seen: Sequence[Neighbour]) -> np.ndarray:
    """``np.array([[*n.position, *n.velocity] for n in seen], dtype=np.float64)`` (the
    same floats), read in one pass."""
    return float_rows(((*n.position, *n.velocity) for n in seen), len(seen), 4)


def _driver_allowance(u: UAVRecord) -> float:
    """How far (m) the UAV's vehicle may stray from a flyable plan by its own account (a
    JSBSim aircraft: roll-in, speed and altitude wander), 0 when it does not say."""
    return float(getattr(u.driver, "tracking_allowance_m", 0.0))
