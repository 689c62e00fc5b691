"""The ground station's link to one vehicle over MAVLink 2 (pymavlink).

Non-blocking: :meth:`VehicleLink.poll` reads whatever has arrived and returns at once, so
one loop can drive many links. Telemetry (``GLOBAL_POSITION_INT``, or
``LOCAL_POSITION_NED`` placed with the vehicle's ``GPS_GLOBAL_ORIGIN``; ``VFR_HUD`` for
speed and heading) is converted into the core's frame: east-north metres about the
mission's :class:`~uavfleet.io.geo.GeoOrigin`, heading in radians counter-clockwise from
east. :attr:`VehicleLink.last_heard_s` (the injected clock) tells a silent link.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from uavfleet.errors import UAVFleetError
from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import connect, mavlink
from uavfleet.link.mission_protocol import (
    MISSION,
    MissionItem,
    TransferReport,
    download_mission,
    upload_mission,
)
from uavfleet.link.signing import SigningStats, enable_signing
from uavfleet.world import Point, UAVState

if TYPE_CHECKING:
    from uavfleet.link.endpoint import SharedEndpoint

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER
_MAV_TYPE_GCS = 6


class LinkError(UAVFleetError):
    """A vehicle link could not be opened, or the vehicle did not answer in time."""


@dataclass(frozen=True)
class Telemetry:
    """The latest known state of a vehicle in the mission frame.

    ``position_m``: (east, north) m about the mission origin; ``alt_m``: height above the
    vehicle's home (m); ``heading_rad``: CCW from east; ``speed_mps``: ground speed;
    ``lat_deg`` / ``lon_deg``: as reported; ``t_s``: clock time of the position message;
    ``source``: the message it came from.
    """

    position_m: Point
    alt_m: float
    heading_rad: float
    speed_mps: float
    lat_deg: float
    lon_deg: float
    t_s: float
    source: str


MAX_SPEED_MPS = 1000.0
"""Ground speeds at or above this (m/s) are taken for corrupt telemetry."""
MAX_LOCAL_M = 1.0e6
"""Local positions (m) and velocities farther from the EKF origin than this are corrupt."""
ALT_RANGE_M = (-1000.0, 50_000.0)
"""Heights (m) outside this range are corrupt."""


def _lat_lon_ok(lat: float, lon: float) -> bool:
    return -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0


def _alt_ok(alt: float) -> bool:
    return math.isfinite(alt) and ALT_RANGE_M[0] <= alt <= ALT_RANGE_M[1]


def _enu_heading(compass_deg: float) -> float:
    return (math.radians(90.0 - compass_deg) + math.pi) % (2 * math.pi) - math.pi


class VehicleLink:
    """One vehicle: ``url`` is a pymavlink address (``udpin:127.0.0.1:14551`` to listen for
    a vehicle that sends to us, ``udpout:HOST:PORT`` to send first). With ``key``, every
    message is signed and only correctly signed messages are accepted (rejects counted in
    :attr:`signing`)."""

    def __init__(
        self,
        uav_id: str,
        url: str,
        origin: GeoOrigin,
        key: bytes | None = None,
        source_system: int = GCS_SYSTEM_ID,
        source_component: int = GCS_COMPONENT_ID,
        link_id: int = 0,
        clock: Callable[[], float] = time.monotonic,
        *,
        system_id: int | None = None,
        signing_state: str | os.PathLike[str] | None = None,
        endpoint: SharedEndpoint | None = None,
    ) -> None:
        self.uav_id = uav_id
        self.url = url
        self.origin = origin
        self._clock = clock
        self.endpoint = endpoint
        self.signing: SigningStats | None
        if endpoint is not None:
            self.conn = endpoint.conn
            self.signing = endpoint.signing
        else:
            try:
                self.conn = connect(url, source_system, source_component)
            except OSError as exc:
                raise LinkError(
                    f"link {uav_id}: cannot open {url}: {exc.strerror or exc}"
                ) from None
            self.signing = (
                enable_signing(self.conn, key, link_id, state_path=signing_state)
                if key is not None
                else None
            )
        self.system_id = system_id
        self.peer_addr: tuple[str, int] | None = None
        self.target_system: int | None = None
        self.target_component: int = 1
        self.last_heard_s: float | None = None
        self.heartbeat: Any = None
        self.telemetry: Telemetry | None = None
        self.acks: dict[int, int] = {}
        self.bad_messages = 0
        self.foreign_messages = 0  # well-formed, from another system id: not ours
        self.bad_telemetry: dict[str, int] = {}  # dropped values (out of range, NaN) by type
        self._vehicle_origin: GeoOrigin | None = None
        self._hud: tuple[float, float] | None = None  # (groundspeed m/s, heading compass deg)
        self._closed = False
        if endpoint is not None:
            endpoint.add(self)

    # -- receiving --------------------------------------------------------------------

    def poll(self, max_messages: int = 1000) -> int:
        """Handle every message that has arrived (at most ``max_messages``); never blocks.
        Returns how many were handled."""
        if self.endpoint is not None:
            return self.endpoint.pump(max_messages)
        signer = getattr(self.conn, "uavfleet_signer", None)
        if signer is not None:
            signer.now()  # outgoing timestamps follow the wall clock
        n = 0
        while n < max_messages:
            msg = self.conn.recv_msg()
            if msg is None:
                break
            self.handle(msg)
            n += 1
        return n

    def handle(self, msg: Any) -> None:
        """Update the link state from one received message.

        Only the expected vehicle counts: with ``system_id`` given, messages from any other
        system are ignored (counted in :attr:`foreign_messages`); without it, the first
        vehicle heartbeat names the system. The first such message (signed, when the link
        signs) locks a ``udpin`` link to the address it came from. Values outside their
        range (latitude beyond ±90°, NaN, ...) are dropped and counted in
        :attr:`bad_telemetry`, never acted on.
        """
        kind = msg.get_type()
        if kind == "BAD_DATA":  # corrupt, or rejected by signing (counted there)
            self.bad_messages += 1
            return
        src = msg.get_srcSystem()
        if kind == "HEARTBEAT" and int(msg.type) == _MAV_TYPE_GCS:
            return
        if self.target_system is None:
            if self.system_id is not None:
                if src != self.system_id:
                    self.foreign_messages += 1
                    return
                self.target_system = src
            elif kind == "HEARTBEAT":
                self.target_system = src
            else:
                return  # nothing is known about who to listen to before a heartbeat
        if kind == "HEARTBEAT" and src == self.target_system and self.heartbeat is None:
            self.target_component = msg.get_srcComponent()
        if src != self.target_system:
            self.foreign_messages += 1
            return
        if self.signing is not None and not msg.get_signed():
            return  # cannot happen (the parser refuses unsigned input), but never trust it
        addr = getattr(self.conn, "last_src", None)
        if addr is not None and hasattr(self.conn, "lock_peer"):
            if self.peer_addr is None:
                self.peer_addr = addr  # the vehicle authenticated from there: talk to it only
                self.conn.lock_peer(addr)
            elif addr != self.peer_addr:
                self.foreign_messages += 1
                return
        if kind == "HEARTBEAT":
            self.heartbeat = msg
            self.last_heard_s = self._clock()
            return
        self.last_heard_s = self._clock()
        if kind == "GLOBAL_POSITION_INT":
            self._on_global(msg)
        elif kind == "LOCAL_POSITION_NED":
            self._on_local(msg)
        elif kind == "VFR_HUD":
            gs, hdg = float(msg.groundspeed), float(msg.heading)
            if not (math.isfinite(gs) and 0 <= gs < MAX_SPEED_MPS and 0 <= hdg <= 360):
                self._bad(kind)
                return
            self._hud = (gs, hdg)
        elif kind == "GPS_GLOBAL_ORIGIN":
            lat, lon, alt = msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0
            if not (_lat_lon_ok(lat, lon) and _alt_ok(alt)):
                self._bad(kind)
                return
            self._vehicle_origin = GeoOrigin(lat, lon, alt)
        elif kind == "COMMAND_ACK":
            if int(getattr(msg, "target_system", 0)) not in (0, self._own_system()):
                self.foreign_messages += 1
                return
            self.acks[int(msg.command)] = int(msg.result)

    def _own_system(self) -> int:
        return int(self.conn.mav.srcSystem)

    def _bad(self, kind: str) -> None:
        self.bad_telemetry[kind] = self.bad_telemetry.get(kind, 0) + 1

    def _speed_heading(self, vn: float, ve: float, hdg_deg: float | None) -> tuple[float, float]:
        speed = math.hypot(vn, ve)
        if self._hud is not None:
            speed = self._hud[0]
            if hdg_deg is None:
                hdg_deg = self._hud[1]
        if hdg_deg is None:
            return speed, math.atan2(vn, ve) if speed > 0 else 0.0
        return speed, _enu_heading(hdg_deg)

    def _on_global(self, msg: Any) -> None:
        lat, lon = msg.lat / 1e7, msg.lon / 1e7
        if not (_lat_lon_ok(lat, lon) and _alt_ok(msg.relative_alt / 1000.0)):
            self._bad("GLOBAL_POSITION_INT")
            return
        east, north = self.origin.point_to_local(lat, lon)
        hdg = None if int(msg.hdg) == 65535 else msg.hdg / 100.0
        speed, heading = self._speed_heading(msg.vx / 100.0, msg.vy / 100.0, hdg)
        self.telemetry = Telemetry(
            (east, north), msg.relative_alt / 1000.0, heading, speed, lat, lon,
            self._clock(), "GLOBAL_POSITION_INT",
        )  # fmt: skip

    def _on_local(self, msg: Any) -> None:
        # LOCAL_POSITION_NED is about the vehicle's own EKF origin: only usable once the
        # vehicle told us where that is, and only when no global position is coming in.
        if self._vehicle_origin is None:
            return
        values = (msg.x, msg.y, msg.z, msg.vx, msg.vy)
        if not all(math.isfinite(v) and abs(v) < MAX_LOCAL_M for v in values):
            self._bad("LOCAL_POSITION_NED")
            return
        tel = self.telemetry
        if tel is not None and tel.source == "GLOBAL_POSITION_INT" and self._clock() - tel.t_s < 2:
            return
        lat, lon, _ = self._vehicle_origin.to_geodetic(msg.y, msg.x, -msg.z)
        east, north = self.origin.point_to_local(float(lat), float(lon))
        speed, heading = self._speed_heading(float(msg.vx), float(msg.vy), None)
        self.telemetry = Telemetry(
            (east, north), -float(msg.z), heading, speed, float(lat), float(lon),
            self._clock(), "LOCAL_POSITION_NED",
        )  # fmt: skip

    # -- state ------------------------------------------------------------------------

    def silent_for_s(self) -> float:
        """Seconds since anything was heard from the vehicle (inf if never)."""
        if self.last_heard_s is None:
            return math.inf
        return self._clock() - self.last_heard_s

    def release_peer(self) -> None:
        """Forget the address a ``udpin`` link is locked to (the vehicle was lost: a
        restarted one sends from a new address); the next valid message from the
        vehicle's system locks it again."""
        addr, self.peer_addr = self.peer_addr, None
        if addr is None or not hasattr(self.conn, "release_peer"):
            return
        if self.endpoint is None or not self.endpoint.uses(addr):
            self.conn.release_peer(addr)

    def is_lost(self, timeout_s: float) -> bool:
        """True when the vehicle has been silent for longer than ``timeout_s`` (s)."""
        return self.silent_for_s() > timeout_s

    def state(self, t_s: float | None = None) -> UAVState | None:
        """The latest telemetry as a core :class:`~uavfleet.world.UAVState` (None before any)."""
        tel = self.telemetry
        if tel is None:
            return None
        return UAVState(
            self.uav_id,
            tel.t_s if t_s is None else t_s,
            tel.position_m,
            tel.heading_rad,
            tel.speed_mps,
        )

    def wait_heartbeat(self, timeout_s: float = 5.0) -> None:
        """Poll until the vehicle's heartbeat arrives; :class:`LinkError` after ``timeout_s``."""
        deadline = self._clock() + timeout_s
        while self.heartbeat is None:
            left = deadline - self._clock()
            if left <= 0:
                raise LinkError(
                    f"link {self.uav_id}: no heartbeat on {self.url} in {timeout_s:g} s"
                )
            self.conn.select(min(left, 0.05))
            self.poll()

    def wait_telemetry(self, timeout_s: float = 5.0) -> Telemetry:
        """Poll until a position is known; :class:`LinkError` after ``timeout_s``."""
        deadline = self._clock() + timeout_s
        while self.telemetry is None:
            left = deadline - self._clock()
            if left <= 0:
                raise LinkError(f"link {self.uav_id}: no position on {self.url} in {timeout_s:g} s")
            self.conn.select(min(left, 0.05))
            self.poll()
        return self.telemetry

    def wait_ack(self, command: int, timeout_s: float = 2.0) -> int | None:
        """Poll until a ``COMMAND_ACK`` for ``command`` arrives; its result, or None."""
        deadline = self._clock() + timeout_s
        while command not in self.acks:
            left = deadline - self._clock()
            if left <= 0:
                return None
            self.conn.select(min(left, 0.05))
            self.poll()
        return self.acks[command]

    # -- commanding -------------------------------------------------------------------

    def _target(self) -> tuple[int, int]:
        if self.target_system is None:
            raise LinkError(f"link {self.uav_id}: no vehicle heard yet (wait for its heartbeat)")
        return self.target_system, self.target_component

    def goto(self, position_m: Point, alt_m: float = 100.0, method: str = "reposition") -> None:
        """Fly to ``position_m`` (east, north m about the mission origin) at ``alt_m`` above
        home, in guided mode; replaces any earlier go-to. ``method``: ``reposition``
        (``COMMAND_INT`` ``MAV_CMD_DO_REPOSITION``, acknowledged) or ``position_target``
        (``SET_POSITION_TARGET_GLOBAL_INT``, not acknowledged)."""
        ts, tc = self._target()
        lat, lon = self.origin.point_to_geodetic(*position_m)
        mav = mavlink()
        frame = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        if method == "reposition":
            self.acks.pop(mav.MAV_CMD_DO_REPOSITION, None)
            self.conn.mav.command_int_send(
                ts, tc, frame, mav.MAV_CMD_DO_REPOSITION, 0, 0,
                -1.0, mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0, math.nan,
                round(lat * 1e7), round(lon * 1e7), float(alt_m),
            )  # fmt: skip
        elif method == "position_target":
            ignore_all_but_position = 0b0000_1111_1111_1000
            self.conn.mav.set_position_target_global_int_send(
                0, ts, tc, frame, ignore_all_but_position,
                round(lat * 1e7), round(lon * 1e7), float(alt_m),
                0, 0, 0, 0, 0, 0, 0, 0,
            )  # fmt: skip
        else:
            raise ValueError(f"method: expected 'reposition' or 'position_target', got {method!r}")

    def loiter(self, center_m: Point | None = None, radius_m: float = 0.0) -> None:
        """Circle ``center_m`` (east, north m; None: where the vehicle is) with
        ``MAV_CMD_NAV_LOITER_UNLIM`` (radius 0: the vehicle's default)."""
        ts, tc = self._target()
        mav = mavlink()
        x = y = 0
        if center_m is not None:
            lat, lon = self.origin.point_to_geodetic(*center_m)
            x, y = round(lat * 1e7), round(lon * 1e7)
        self.acks.pop(mav.MAV_CMD_NAV_LOITER_UNLIM, None)
        self.conn.mav.command_int_send(
            ts, tc, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_NAV_LOITER_UNLIM, 0, 0,
            0.0, 0.0, float(radius_m), math.nan, x, y, 0.0,
        )  # fmt: skip

    def send_heartbeat(self) -> None:
        """Tell the vehicle the ground station is alive (call about once a second)."""
        mav = mavlink()
        self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def upload_mission(
        self, items: Sequence[MissionItem], mission_type: int = MISSION, **kw: Any
    ) -> TransferReport:
        """Upload with the mission protocol; telemetry keeps flowing into this link meanwhile."""
        ts, tc = self._target()
        return upload_mission(self.conn, items, ts, tc, mission_type, on_other=self._other, **kw)

    def download_mission(self, mission_type: int = MISSION, **kw: Any) -> list[MissionItem]:
        ts, tc = self._target()
        return download_mission(self.conn, ts, tc, mission_type, on_other=self._other, **kw)

    def _other(self, msg: Any) -> None:
        """A message read during a transfer that is not part of it (another vehicle's, on a
        shared endpoint, goes to that vehicle's link)."""
        if self.endpoint is not None:
            self.endpoint.dispatch(msg)
        else:
            self.handle(msg)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self.endpoint is not None:
                self.endpoint.remove(self)
                return
            signer = getattr(self.conn, "uavfleet_signer", None)
            if signer is not None:
                signer.save()
            self.conn.close()

    def __enter__(self) -> VehicleLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
