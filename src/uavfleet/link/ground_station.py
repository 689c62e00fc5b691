"""The ground station: the simulator's mission loop flying real vehicles over MAVLink 2.

The paper's flight tests (§8) ran the framework on a ground station that received every
UAV's position and heading and sent task commands back. Here the same
:class:`~uavfleet.sim.engine.Simulator` runs against a :class:`GroundClock`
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
  counted per link and never acted on;
* each link listens to its vehicle's MAVLink system id only and, on ``udpin``, answers
  only the address the vehicle authenticated from (released when the vehicle is lost,
  since a restarted one sends from a new address); telemetry values out of range are
  dropped and counted.

Time: mission seconds run ``rate`` times faster than wall seconds (``rate`` must match
the simulated vehicles' ``--rate``; 1 for real aircraft). Link silence is measured in
mission seconds too. When the loop falls behind (a loaded machine), mission time does
not stretch: the late ticks' work is skipped (:class:`~uavfleet.link.clock.GroundClock`),
though never their reading of the links, the first lag over a tick is warned about and
the worst one is in the summary.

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

Why one module (about 520 lines, a fifth of them this description): it is one class, the
:class:`GroundStation` loop, whose connection, heartbeats, link monitoring (lost and
rejoined vehicles) and run share one state (the drivers, the link table, the simulator and
its clock); the helpers beside it (system ids, the tracking allowance and its planner) are
a few lines each and only it uses them. The MAVLink driver and the guidance above live in
:mod:`uavfleet.link.driver`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavfleet.errors import InputError
from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import system_id_for
from uavfleet.link.clock import MAX_SKIPPED_TICKS, GroundClock, ScaledClock
from uavfleet.link.driver import MavlinkVehicle, avoidance_target
from uavfleet.link.endpoint import SharedEndpoint
from uavfleet.link.vehicle_link import LinkError, VehicleLink
from uavfleet.planning.base import Planner
from uavfleet.sim.engine import ObserverFn
from uavfleet.sim.trace import Trace
from uavfleet.world import Scenario, SimConfig, UAVSpec, UAVState

__all__ = (
    "MAX_SKIPPED_TICKS",
    "REJOIN_AFTER_S",
    "GroundClock",
    "GroundStation",
    "LinkStatus",
    "MavlinkVehicle",
    "ScaledClock",
    "avoidance_target",
    "parse_link",
    "resolve_system_ids",
)

REJOIN_AFTER_S = 1.0
"""Mission seconds of fresh telemetry a lost vehicle must send before it rejoins."""


def parse_link(text: str) -> tuple[str, str]:
    """``uav1=udpin:127.0.0.1:14551`` → (``uav1``, ``udpin:127.0.0.1:14551``)."""
    uid, sep, url = text.partition("=")
    if not sep or not uid.strip() or not url.strip():
        raise InputError(f"--link: expected UAV=ADDRESS (uav1=udpin:127.0.0.1:14551), got {text!r}")
    return uid.strip(), url.strip()


def resolve_system_ids(uav_ids: Sequence[str], given: Mapping[str, int]) -> dict[str, int]:
    """Each UAV's MAVLink system id: ``given`` first, else the id's trailing number
    (``uav3`` -> 3), else its 1-based place in ``uav_ids``. Two UAVs with one id, or an id
    outside 1..254, is an :class:`~uavfleet.errors.InputError`."""
    unknown = sorted(set(given) - set(uav_ids))
    if unknown:
        raise InputError(f"--system-id: no such UAV in the scenario: {', '.join(unknown)}")
    out: dict[str, int] = {}
    for k, uid in enumerate(uav_ids):
        sid = int(given[uid]) if uid in given else system_id_for(uid, k + 1)
        if not 1 <= sid <= 254:
            raise InputError(f"--system-id: {uid}: must be 1..254, got {sid}")
        out[uid] = sid
    seen: dict[int, str] = {}
    for uid, sid in out.items():
        if sid in seen:
            raise InputError(
                f"--system-id: {seen[sid]} and {uid} would both be MAVLink system {sid}; "
                f"give one --system-id {uid}=N"
            )
        seen[sid] = uid
    return out


@dataclass
class LinkStatus:
    """What one link saw: messages rejected by signing (by type and reason), corrupt
    ones, well-formed ones from other systems or addresses, telemetry values dropped as
    out of range (by type), commands sent."""

    uav: str
    url: str
    system_id: int
    heard: bool
    silent_s: float
    rejected: int
    rejected_by_type: dict[str, int] = field(default_factory=dict)
    rejected_by_reason: dict[str, int] = field(default_factory=dict)
    bad_messages: int = 0
    foreign_messages: int = 0
    foreign_datagrams: int = 0
    bad_telemetry: dict[str, int] = field(default_factory=dict)
    commands_sent: int = 0
    detours_sent: int = 0


class GroundStation:
    """Fly ``scenario`` with the vehicles at ``links`` ({uav id: pymavlink address}).

    ``key``: MAVLink 2 signing key (32 bytes) for every link; ``rate``: mission seconds
    per wall second; ``lost_after_s``: silence (mission s) after which a vehicle is lost;
    ``t_max_s``: stop then (default: the scenario's ``sim.t_max_s``); ``status``: gets a
    one-line status about once a wall second (None: quiet); ``connect_timeout_s``: wall
    seconds to wait for every vehicle's first heartbeat and position.

    Several vehicles may share one address (``uav1`` and ``uav2`` both at
    ``udpin:0.0.0.0:14550``, as behind mavlink-router or MAVProxy): they share one socket
    (:class:`~uavfleet.link.vehicle_link.SharedEndpoint`) and are told apart by system id.

    ``system_ids``: each vehicle's MAVLink system id (default: the id's trailing number,
    ``uav3`` -> 3, else its 1-based place in the scenario); a link listens to that system
    only. ``signing_state``: a directory for each link's signing timestamps
    (``<uav>.signing.json``), kept across restarts. ``warn``: gets warnings (the loop
    running late); ``slow_hook``: called with the mission time in the work of every tick
    that is not skipped (tests make ticks slow with it).

    ``tracking_allowance_m``: the plans keep this much (m) beyond ``margin_m`` from every
    obstacle, for the autopilot's waypoint following (it flies a go-to's straight line and
    turns at its own rate: corners are cut or overshot), default
    :func:`tracking_allowance` of the fleet. Clearances and breaches are still measured
    against ``margin_m``.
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
        tracking_allowance_m: float | None = None,
        connect_timeout_s: float = 15.0,
        status: Callable[[str], None] | None = None,
        system_ids: Mapping[str, int] | None = None,
        signing_state: str | os.PathLike[str] | None = None,
        warn: Callable[[str], None] | None = None,
        slow_hook: Callable[[float], None] | None = None,
        observer: ObserverFn | None = None,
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
        self.system_ids = resolve_system_ids([u.id for u in scenario.uavs], system_ids or {})
        self.scenario = scenario
        self.warn = warn
        self.slow_hook = slow_hook
        self.observer = observer  # e.g. a live map's feed: (t_s, states, new events) per tick
        self.ground_clock: GroundClock | None = None
        self.origin = GeoOrigin.of(scenario.origin)
        self.rate = rate
        self.clock = ScaledClock(rate)
        self.lost_after_s = lost_after_s
        self.t_max_s = t_max_s
        self.alt_m = alt_m
        self.lead_m = lead_m
        if tracking_allowance_m is not None and not (
            math.isfinite(tracking_allowance_m) and tracking_allowance_m >= 0
        ):
            raise InputError(
                f"tracking_allowance_m: must be a number >= 0, got {tracking_allowance_m}"
            )
        self.tracking_allowance_m = (
            tracking_allowance(scenario) if tracking_allowance_m is None else tracking_allowance_m
        )
        self.connect_timeout_s = connect_timeout_s
        self.status = status
        self.links: dict[str, VehicleLink] = {}
        self.endpoints: dict[str, SharedEndpoint] = {}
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
            state_dir = Path(signing_state) if signing_state is not None else None
            if state_dir is not None and key is not None:
                state_dir.mkdir(parents=True, exist_ok=True)
            # several vehicles on one address (behind a router) share one socket
            by_url: dict[str, list[str]] = {}
            for uid in sorted(links):
                by_url.setdefault(links[uid], []).append(uid)
            for k, uid in enumerate(sorted(links)):
                url = links[uid]
                group = by_url[url]
                endpoint = self.endpoints.get(url)
                if len(group) > 1 and endpoint is None:
                    endpoint = SharedEndpoint(
                        url, key=key, link_id=k + 1,
                        signing_state=(
                            state_dir / f"{'+'.join(group)}.signing.json"
                            if state_dir is not None else None
                        ),
                    )  # fmt: skip
                    self.endpoints[url] = endpoint
                self.links[uid] = VehicleLink(
                    uid, url, self.origin, key=key, link_id=k + 1, clock=self.clock,
                    system_id=self.system_ids[uid],
                    signing_state=(
                        state_dir / f"{uid}.signing.json" if state_dir is not None else None
                    ),
                    endpoint=endpoint,
                )  # fmt: skip
        except BaseException:
            self.close()
            raise

    # -- life cycle -------------------------------------------------------------------

    def stop(self, reason: str = "stopped") -> None:
        """Ask the mission loop to end at its next tick (safe from a signal handler)."""
        self._stop = reason

    def close(self) -> None:
        for link in self.links.values():
            link.close()  # a shared endpoint closes with its last link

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
        scenario = flown_scenario(self.scenario, specs, sim_cfg, warn=self.warn)
        for spec in specs:
            self.drivers[spec.id] = MavlinkVehicle(
                spec, self.links[spec.id], alt_m=self.alt_m, lead_m=self.lead_m
            )
        gclock = GroundClock(self.clock, sim_cfg.dt_s, warn=self.warn)
        self.ground_clock = gclock
        slow_hook = self.slow_hook

        def tick_gate(t: float) -> bool:
            """Skip the work of ticks that are already late (the next tick's step then
            covers them), so mission time never stretches."""
            if gclock.behind():
                gclock.skipped_ticks += 1
                return False
            if slow_hook is not None:
                slow_hook(t)
            return True

        sim = api.simulator(
            scenario,
            planner=mission_planner(scenario, self.tracking_allowance_m),
            clock=gclock,
            drivers=self.drivers,
            monitor=self._monitor,
            tick_gate=tick_gate,
            observer=self.observer,
        )
        self._sim = sim
        for uid, drv in self.drivers.items():
            drv.assigned = _assigned_query(sim, uid)
        trace = sim.run()
        gclock.final_lag_s = max(0.0, gclock.now() - float(trace.times[-1]))
        # Stop the vehicles wandering off toward their last go-to: loiter where they are.
        for uid, link in self.links.items():
            if uid not in self._lost and link.target_system is not None:
                link.loiter(None)
        summary = dict(trace.summary)
        summary["ground_station"] = {
            "rate": self.rate,
            "lost_after_s": self.lost_after_s,
            "tracking_allowance_m": self.tracking_allowance_m,
            "signed": any(lk.signing is not None for lk in self.links.values()),
            "clock": gclock.report(),
            "bad_telemetry": sum(sum(lk.bad_telemetry.values()) for lk in self.links.values()),
            "links": {s.uav: dataclasses.asdict(s) for s in self.link_status()},
            "shared_endpoints": {
                url: {
                    "vehicles": sorted(lk.uav_id for lk in ep.links.values()),
                    "unrouted": ep.unrouted,
                    "bad_messages": ep.bad_messages,
                }
                for url, ep in sorted(self.endpoints.items())
            },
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
                    system_id=lk.system_id or 0,
                    rejected=sig.rejected if sig else 0,
                    rejected_by_type=dict(sig.rejected_by_type) if sig else {},
                    rejected_by_reason=dict(sig.rejected_by_reason) if sig else {},
                    bad_messages=lk.bad_messages,
                    foreign_messages=lk.foreign_messages,
                    foreign_datagrams=int(getattr(lk.conn, "foreign_datagrams", 0)),
                    bad_telemetry=dict(lk.bad_telemetry),
                    commands_sent=drv.commands_sent if drv else 0,
                    detours_sent=drv.detours_sent if drv else 0,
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
        """The simulator's monitor: poll every link, report losses and rejoins. It runs at
        every tick, a late one whose work is skipped included: a link left unread fills
        its socket, whose newest datagrams (the positions) the kernel then drops, and the
        vehicle looks silent; reading is what a skipped tick must still do (it costs what
        parsing the messages costs, which happens once either way)."""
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
                lk.release_peer()  # a restarted vehicle sends from a new address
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


TRACKING_ALLOWANCE_R = 0.1
"""A fixed-wing's tracking allowance for go-to flight, in turn radii: see
:func:`tracking_allowance`."""


def flown_scenario(
    scenario: Scenario,
    specs: Sequence[UAVSpec],
    sim_cfg: SimConfig,
    warn: Callable[[str], None] | None = None,
) -> Scenario:
    """The scenario the ground station flies (and writes as the run's ``scenario.yaml``):
    the UAVs where the vehicles really are. A vehicle outside ``area_m`` (on a runway
    beside the mission area, say) grows the area to take it in, with a warning; a start
    the scenario validator still refuses (inside an obstacle or its margin, in an
    enclosed pocket) is an :class:`~uavfleet.errors.InputError` before anything is
    commanded, so the written run always reads back (:func:`uavfleet.sim.trace.read_run`)."""
    from uavfleet.scenario.validate import check_scenario, fmt

    area = scenario.area_m
    if area is not None:
        xs = [u.position[0] for u in specs]
        ys = [u.position[1] for u in specs]
        grown = (min(area[0], *xs), min(area[1], *ys), max(area[2], *xs), max(area[3], *ys))
        if grown != tuple(area):
            outside = [
                u.id
                for u in specs
                if not (area[0] <= u.position[0] <= area[2] and area[1] <= u.position[1] <= area[3])
            ]
            if warn is not None:
                warn(
                    f"ground station: {', '.join(outside)} started outside area_m "
                    f"[{', '.join(fmt(v) for v in area)}]: the area flown (and written in "
                    f"scenario.yaml) is [{', '.join(fmt(v) for v in grown)}]"
                )
            area = grown
    flown = dataclasses.replace(scenario, uavs=tuple(specs), sim=sim_cfg, area_m=area)
    problems = check_scenario(flown)
    if problems:
        raise InputError(
            "the vehicles' start does not make a valid mission: "
            + "; ".join(str(p) for p in problems)
            + " (move the vehicle, or fix the scenario, before flying)"
        )
    return flown


def tracking_allowance(scenario: Scenario) -> float:
    """How far (m) beyond the margin the ground station's plans keep from obstacles:
    :data:`TRACKING_ALLOWANCE_R` times the largest fixed-wing turn radius (0 without
    fixed-wings: a multirotor stops at its go-to).

    Measured by flying the paper's two flights through the ground station's driver and the
    sim-vehicle's autopilot without the network (:mod:`uavfleet.link.loopback`): planned at
    the margin, the flown track came 0.05-0.16 m inside it (turn radius 30 m); planned
    1 m wider, still 0.04 m inside; 2 m and more wider, outside. 0.1 R = 3 m there."""
    radii = [u.min_turn_radius_m for u in scenario.uavs]
    return TRACKING_ALLOWANCE_R * max(radii, default=0.0)


def mission_planner(scenario: Scenario, allowance_m: float) -> Planner | None:
    """The scenario's planner at ``margin_m + allowance_m`` (m), or None (the simulator's
    own) when ``allowance_m`` is 0."""
    if allowance_m <= 0:
        return None
    from uavfleet import api

    wide = dataclasses.replace(scenario, margin_m=scenario.margin_m + allowance_m)
    return api.make_planner(wide)


def _assigned_query(sim: Any, uid: str) -> Callable[[], bool]:
    def assigned() -> bool:
        return sim.uavs[uid].task is not None

    return assigned
