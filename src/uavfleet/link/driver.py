"""The ground station's vehicle driver: the mission loop's orders as autopilot go-to and
loiter commands over a :class:`~uavfleet.link.vehicle_link.VehicleLink` (the guidance and
avoidance rules are in :mod:`uavfleet.link.ground_station`)."""

from __future__ import annotations

import math
from collections.abc import Callable

from uavfleet.link.vehicle_link import VehicleLink
from uavfleet.world import Command, Point, UAVSpec, UAVState, VehicleKind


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


LEAD_TURN_RADII = 2.5
"""Smallest push beyond a vertex (m), in turn radii of the vehicle: see :class:`MavlinkVehicle`."""


class MavlinkVehicle:
    """A :class:`~uavfleet.sim.vehicles.VehicleDriver` over a :class:`VehicleLink`.

    :meth:`state` is the telemetry as of the last :meth:`apply` (so consecutive ticks
    see contiguous segments of the flown track); :meth:`apply` polls the link, sends a
    go-to or loiter only when the order changed, and returns the newest telemetry.
    ``assigned`` tells whether the mission loop's target is a path vertex (True) or a
    loiter centre (False); ``alt_m``: commanded height above home (m); ``lead_m``: how
    far beyond a vertex (m) the last go-to to it is pushed, at least
    :data:`LEAD_TURN_RADII` turn radii (a light aircraft's autopilot circles a point from
    a kilometre away).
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
        # the pushed point must lie beyond where the autopilot starts circling it (1.2
        # loiter radii = 1.8 turn radii) by the path follower's acceptance (half a turn
        # radius): else a large aircraft circles short of the vertex and never reaches it
        self.lead_m = max(lead_m, LEAD_TURN_RADII * spec.min_turn_radius_m)
        self.assigned: Callable[[], bool] = assigned or (lambda: True)
        self.commands_sent = 0
        self.detours_sent = 0  # go-tos to the avoider's detour point (part of commands_sent)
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
                    self.detours_sent += 1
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
