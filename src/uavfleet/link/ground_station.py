"""The ground station: the simulator's mission loop flying real vehicles over MAVLink 2.

The paper's flight tests (§8) ran the framework on a ground station that received every
UAV's position and heading and sent task commands back. Here the same
:class:`~uavfleet.sim.engine.Simulator` runs against a :class:`~uavfleet.sim.clock.WallClock`
with one :class:`MavlinkVehicle` driver per vehicle instead of the kinematic model:

* negotiation and planning run exactly as in simulation, on the positions the vehicles
  report (east-north metres about the scenario's ``origin``);
* each vehicle is commanded in guided mode toward the next vertex of its path; a command is
  sent only when that vertex changes, and a new command replaces the old one (the
  autopilot forgets the previous go-to). When unassigned it is told to loiter;
* a vehicle silent for longer than ``lost_after_s`` is lost (``UAVLost``, its task
  renegotiated); heard again for ``REJOIN_AFTER_S`` (1 s: packets still in flight from
  a dead vehicle do not count), it rejoins (``UAVRejoined``, renegotiated);
* with a signing key every link is signed: unsigned or wrongly signed messages are
  counted per link and never acted on.

Time: mission seconds run ``rate`` times faster than wall seconds (``rate`` must match
the simulated vehicles' ``--rate``; 1 for real aircraft). Link silence is measured in
mission seconds too.

Guidance: an ArduPilot-like autopilot in GUIDED mode flies to the point and then circles
it (at its loiter radius), never passing over it. So a vertex farther than ``lead_m`` is
commanded as it is (the autopilot keeps aiming at it, whatever turn it starts with); once
the vehicle is within ``lead_m``, it is commanded once more, to the vertex pushed
``lead_m`` beyond it along the line from the vehicle: it flies straight through the vertex
(where a task counts as visited) and gets the next one before it reaches the pushed
point. So a vertex costs at most two commands.

Avoidance: an autopilot takes positions, not turn rates. While the avoidance layer's
command departs from plain guidance toward the vertex (another UAV or a pop-up in range),
the vehicle is sent to the end of the avoider's chosen candidate path, pushed ``lead_m``
further along its last heading (:func:`avoidance_target`), re-sent when that point moves
by more than a quarter of ``lead_m``; once the avoider agrees with plain guidance again,
the path vertex is commanded anew.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from uavfleet.errors import InputError
from uavfleet.io.geo import GeoOrigin
from uavfleet.link.vehicle_link import LinkError, VehicleLink
from uavfleet.sim.clock import WallClock
from uavfleet.sim.trace import Trace
from uavfleet.world import Command, Point, Scenario, UAVSpec, UAVState, VehicleKind

REJOIN_AFTER_S = 1.0
"""Mission seconds of fresh telemetry a lost vehicle must send before it rejoins."""


def avoidance_target(
    spec: UAVSpec, state: UAVState, command: Command, target: Point, lead_m: float
) -> Point | None:
    """Where to send an autopilot while the avoider steers away from plain guidance: the
    end of its chosen candidate path (``command.preview``, m) pushed ``lead_m`` further
    along the path's last direction; None while ``command`` equals the plain heading
    command toward ``target`` (nothing to avoid) or has no preview."""
    from uavfleet.vehicles.guidance import heading_command

    if len(command.preview) < 2:
        return None
    plain = heading_command(spec, state, target)
    if (
        abs(command.turn_rate_rad_s - plain.turn_rate_rad_s) < 1e-6
        and abs(command.speed_mps - plain.speed_mps) < 1e-6
    ):
        return None
    (x0, y0), (x1, y1) = command.preview[-2], command.preview[-1]
    d = math.hypot(x1 - x0, y1 - y0)
    if d < 1e-9:
        return (x1, y1)
    return (x1 + lead_m * (x1 - x0) / d, y1 + lead_m * (y1 - y0) / d)


class ScaledClock:
    """Mission seconds since construction: wall seconds × ``rate`` (monotonic)."""

    def __init__(self, rate: float = 1.0) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"--rate: must be a positive number, got {rate!r}")
        self.rate = rate
        self._t0 = time.monotonic()

    def __call__(self) -> float:
        return (time.monotonic() - self._t0) * self.rate


def parse_link(text: str) -> tuple[str, str]:
    """``uav1=udpin:127.0.0.1:14551`` → (``uav1``, ``udpin:127.0.0.1:14551``)."""
    uid, sep, url = text.partition("=")
    if not sep or not uid.strip() or not url.strip():
        raise InputError(f"--link: expected UAV=ADDRESS (uav1=udpin:127.0.0.1:14551), got {text!r}")
    return uid.strip(), url.strip()


class MavlinkVehicle:
    """A :class:`~uavfleet.sim.vehicles.VehicleDriver` over a :class:`VehicleLink`.

    :meth:`state` is the telemetry as of the last :meth:`apply` (so consecutive ticks
    see contiguous segments of the flown track); :meth:`apply` polls the link, sends a
    go-to or loiter only when the order changed, and returns the newest telemetry.
    ``assigned`` tells whether the mission loop's target is a path vertex (True) or a
    loiter centre (False); ``alt_m``: commanded height above home (m).
    """

    def __init__(
        self,
        spec: UAVSpec,
        link: VehicleLink,
        *,
        alt_m: float = 100.0,
        lead_m: float = 100.0,
        assigned: Callable[[], bool] | None = None,
    ) -> None:
        self.spec = spec
        self.link = link
        self.alt_m = alt_m
        self.lead_m = lead_m
        self.assigned: Callable[[], bool] = assigned or (lambda: True)
        self.commands_sent = 0
        self._order: tuple[str, Point, bool] | None = None
        self._state = link.state() or UAVState(
            spec.id, 0.0, spec.position, spec.heading_rad, spec.speed_mps
        )

    def state(self) -> UAVState:
        return self._state

    def sync(self, t_s: float) -> UAVState:
        """Take the newest telemetry as the current state (after a gap in :meth:`apply`)."""
        self.link.poll()
        s = self.link.state(t_s)
        if s is not None:
            self._state = s
        self._order = None  # whatever was commanded before may be gone (a restart)
        return self._state

    def apply(self, command: Command, target: Point | None, t_s: float, dt_s: float) -> UAVState:
        self.link.poll()
        detour = (
            avoidance_target(self.spec, self._state, command, target, self.lead_m)
            if target is not None and self.assigned()
            else None
        )
        if detour is not None:
            last = self._order
            if last is None or last[0] != "avoid" or math.dist(last[1], detour) > self.lead_m / 4:
                if self.link.target_system is not None:
                    self.link.goto(detour, alt_m=self.alt_m)
                    self.commands_sent += 1
                self._order = ("avoid", detour, False)
        elif target is not None:
            kind = "goto" if self.assigned() else "loiter"
            near = kind == "goto" and self._near(target)
            order = (kind, target, near)
            # once the pushed point is commanded, stay with it until the vertex changes
            if self._order != order and self._order != (kind, target, True):
                self._send(kind, target, near)
                self._order = order
        s = self.link.state(t_s + dt_s)
        if s is not None:
            self._state = s
        return self._state

    def _near(self, target: Point) -> bool:
        x, y = self._state.position
        return math.hypot(target[0] - x, target[1] - y) <= self.lead_m

    def _send(self, kind: str, target: Point, near: bool) -> None:
        if self.link.target_system is None:
            return
        if kind == "loiter":
            from uavfleet.vehicles.kinematics import loiter_radius

            radius = loiter_radius(self.spec) if self.spec.kind is VehicleKind.FIXED_WING else 0.0
            self.link.loiter(target, radius_m=radius)
        else:
            self.link.goto(self._lead_point(target) if near else target, alt_m=self.alt_m)
        self.commands_sent += 1

    def _lead_point(self, target: Point) -> Point:
        x, y = self._state.position
        dx, dy = target[0] - x, target[1] - y
        d = math.hypot(dx, dy)
        if d < 1e-6 or self.lead_m <= 0:
            return target
        return (target[0] + self.lead_m * dx / d, target[1] + self.lead_m * dy / d)


@dataclass
class LinkStatus:
    """What one link saw: messages rejected by signing, corrupt ones, commands sent."""

    uav: str
    url: str
    heard: bool
    silent_s: float
    rejected: int
    rejected_by_type: dict[str, int] = field(default_factory=dict)
    bad_messages: int = 0
    commands_sent: int = 0


class GroundStation:
    """Fly ``scenario`` with the vehicles at ``links`` ({uav id: pymavlink address}).

    ``key``: MAVLink 2 signing key (32 bytes) for every link; ``rate``: mission seconds
    per wall second; ``lost_after_s``: silence (mission s) after which a vehicle is lost;
    ``t_max_s``: stop then (default: the scenario's ``sim.t_max_s``); ``status``: gets a
    one-line status about once a wall second (None: quiet); ``connect_timeout_s``: wall
    seconds to wait for every vehicle's first heartbeat and position.
    """

    def __init__(
        self,
        scenario: Scenario,
        links: Mapping[str, str],
        *,
        key: bytes | None = None,
        rate: float = 1.0,
        lost_after_s: float = 5.0,
        t_max_s: float | None = None,
        alt_m: float = 100.0,
        lead_m: float = 100.0,
        connect_timeout_s: float = 15.0,
        status: Callable[[str], None] | None = None,
    ) -> None:
        if scenario.origin is None:
            raise InputError(
                f"scenario {scenario.name!r} has no origin: the ground station needs "
                "origin: {lat_deg, lon_deg, alt_m} to place it on the earth"
            )
        ids = {u.id for u in scenario.uavs}
        unknown = sorted(set(links) - ids)
        missing = sorted(ids - set(links))
        if unknown or missing:
            parts = []
            if unknown:
                parts.append(f"no such UAV in the scenario: {', '.join(unknown)}")
            if missing:
                parts.append(f"no --link for {', '.join(missing)}")
            raise InputError(
                f"--link: {'; '.join(parts)} (scenario UAVs: {', '.join(sorted(ids))})"
            )
        if not (math.isfinite(lost_after_s) and lost_after_s > 0):
            raise InputError(
                f"--lost-after: must be a positive number of seconds, got {lost_after_s}"
            )
        if t_max_s is not None and not (math.isfinite(t_max_s) and t_max_s > 0):
            raise InputError(f"--t-max: must be a positive number of seconds, got {t_max_s}")
        self.scenario = scenario
        self.origin = GeoOrigin(
            scenario.origin.lat_deg, scenario.origin.lon_deg, scenario.origin.alt_m
        )
        self.rate = rate
        self.clock = ScaledClock(rate)
        self.lost_after_s = lost_after_s
        self.t_max_s = t_max_s
        self.alt_m = alt_m
        self.lead_m = lead_m
        self.connect_timeout_s = connect_timeout_s
        self.status = status
        self.links: dict[str, VehicleLink] = {}
        self.drivers: dict[str, MavlinkVehicle] = {}
        self._lost: dict[str, float] = {}  # uav -> mission time it was declared lost
        # uav -> when telemetry started again after a loss: a rejoin needs REJOIN_AFTER_S
        # of fresh telemetry, so packets still in flight from a dead vehicle don't count
        self._back_since: dict[str, float] = {}
        self._stop: str | None = None
        self._sim: Any = None
        self._next_hb_wall = 0.0
        self._next_status_wall = 0.0
        try:
            for k, uid in enumerate(sorted(links)):
                self.links[uid] = VehicleLink(
                    uid, links[uid], self.origin, key=key, link_id=k, clock=self.clock
                )
        except BaseException:
            self.close()
            raise

    # -- life cycle -------------------------------------------------------------------

    def stop(self, reason: str = "stopped") -> None:
        """Ask the mission loop to end at its next tick (safe from a signal handler)."""
        self._stop = reason

    def close(self) -> None:
        for link in self.links.values():
            link.close()

    def __enter__(self) -> GroundStation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def connect(self) -> dict[str, UAVState]:
        """Wait until every vehicle sent its heartbeat and a position (``LinkError``
        naming the silent ones otherwise); returns their states."""
        deadline = time.monotonic() + self.connect_timeout_s
        while True:
            self._heartbeats(force=True)
            for link in self.links.values():
                link.poll()
            waiting = [u for u, lk in sorted(self.links.items()) if lk.telemetry is None]
            if not waiting:
                break
            if time.monotonic() > deadline:
                raise LinkError(
                    f"no position from {', '.join(waiting)} in {self.connect_timeout_s:g} s "
                    f"(is a vehicle sending to {', '.join(self.links[u].url for u in waiting)}?)"
                )
            time.sleep(0.02)
        out = {}
        for uid, lk in self.links.items():
            s = lk.state()
            assert s is not None
            out[uid] = s
        return out

    # -- the mission ------------------------------------------------------------------

    def run(self) -> Trace:
        """Connect, fly the mission to completion, ``t_max_s`` or :meth:`stop`; the trace."""
        from uavfleet import api

        start = self.connect()
        # The mission starts where the vehicles really are.
        specs = tuple(
            dataclasses.replace(
                u, position=start[u.id].position, heading_rad=start[u.id].heading_rad
            )
            for u in self.scenario.uavs
        )
        sim_cfg = self.scenario.sim
        if self.t_max_s is not None:
            sim_cfg = dataclasses.replace(sim_cfg, t_max_s=self.t_max_s)
        scenario = dataclasses.replace(self.scenario, uavs=specs, sim=sim_cfg)
        for spec in specs:
            self.drivers[spec.id] = MavlinkVehicle(
                spec, self.links[spec.id], alt_m=self.alt_m, lead_m=self.lead_m
            )
        sim = api.simulator(
            scenario,
            clock=WallClock(self.rate),
            drivers=self.drivers,
            monitor=self._monitor,
        )
        self._sim = sim
        for uid, drv in self.drivers.items():
            drv.assigned = _assigned_query(sim, uid)
        trace = sim.run()
        # Stop the vehicles wandering off toward their last go-to: loiter where they are.
        for uid, link in self.links.items():
            if uid not in self._lost and link.target_system is not None:
                link.loiter(None)
        summary = dict(trace.summary)
        summary["ground_station"] = {
            "rate": self.rate,
            "lost_after_s": self.lost_after_s,
            "signed": any(lk.signing is not None for lk in self.links.values()),
            "links": {s.uav: dataclasses.asdict(s) for s in self.link_status()},
        }
        return dataclasses.replace(trace, summary=summary)

    @property
    def events(self) -> tuple[Any, ...]:
        """The trace events so far (live, while :meth:`run` flies in another thread)."""
        return tuple(self._sim.events) if self._sim is not None else ()

    def mission_time(self) -> float:
        """Mission seconds since this ground station was built (the links' clock)."""
        return self.clock()

    def link_status(self) -> list[LinkStatus]:
        out = []
        for uid, lk in sorted(self.links.items()):
            sig = lk.signing
            drv = self.drivers.get(uid)
            silent = lk.silent_for_s()
            out.append(
                LinkStatus(
                    uav=uid,
                    url=lk.url,
                    heard=lk.last_heard_s is not None,
                    silent_s=round(silent, 3) if math.isfinite(silent) else -1.0,
                    rejected=sig.rejected if sig else 0,
                    rejected_by_type=dict(sig.rejected_by_type) if sig else {},
                    bad_messages=lk.bad_messages,
                    commands_sent=drv.commands_sent if drv else 0,
                )
            )
        return out

    def _heartbeats(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now >= self._next_hb_wall:
            self._next_hb_wall = now + 1.0
            for lk in self.links.values():
                lk.send_heartbeat()

    def _monitor(self, t_s: float) -> list[tuple[str, str]]:
        """The simulator's monitor: poll every link, report losses and rejoins."""
        self._heartbeats()
        news: list[tuple[str, str]] = []
        for uid, lk in sorted(self.links.items()):
            lk.poll()
            if uid in self._lost:
                tel = lk.telemetry
                if (
                    tel is not None
                    and tel.t_s > self._lost[uid]
                    and not lk.is_lost(self.lost_after_s)
                ):
                    since = self._back_since.setdefault(uid, tel.t_s)
                    if tel.t_s - since >= REJOIN_AFTER_S:
                        del self._lost[uid]
                        del self._back_since[uid]
                        self.drivers[uid].sync(t_s)
                        news.append(("rejoined", uid))
                else:
                    self._back_since.pop(uid, None)
            elif lk.is_lost(self.lost_after_s):
                self._lost[uid] = self.clock()
                news.append(("lost", uid))
        if self._stop is not None:
            news.append(("stop", self._stop))
        if self.status is not None and time.monotonic() >= self._next_status_wall:
            self._next_status_wall = time.monotonic() + 1.0
            self.status(self._status_line(t_s))
        return news

    def _status_line(self, t_s: float) -> str:
        sim = self._sim
        done = len(sim.completed) if sim is not None else 0
        total = len(sim.tasks) if sim is not None else len(self.scenario.tasks)
        heard = [u for u, lk in sorted(self.links.items()) if not lk.is_lost(self.lost_after_s)]
        rejected = sum(lk.signing.rejected for lk in self.links.values() if lk.signing)
        lost = sorted(self._lost)
        return (
            f"t={t_s:7.1f} s  tasks {done}/{total} done  vehicles heard {len(heard)}/{len(self.links)}"
            + (f" (lost: {', '.join(lost)})" if lost else "")
            + (f"  rejected {rejected}" if rejected else "")
        )


def _assigned_query(sim: Any, uid: str) -> Callable[[], bool]:
    def assigned() -> bool:
        return sim.uavs[uid].task is not None

    return assigned
