"""A simulated fixed-wing aircraft that speaks MAVLink 2 over UDP, ArduPlane-like.

It sends ``HEARTBEAT`` (``MAV_TYPE_FIXED_WING``, ``MAV_AUTOPILOT_ARDUPILOTMEGA``) at 1 Hz and
``GLOBAL_POSITION_INT``, ``LOCAL_POSITION_NED`` and ``VFR_HUD`` at ``telemetry_hz``; accepts
guided go-to commands (``SET_POSITION_TARGET_GLOBAL_INT``, ``MAV_CMD_DO_REPOSITION``),
loiter (``MAV_CMD_NAV_LOITER_UNLIM``) and mode changes, acknowledging commands with
``COMMAND_ACK``; and serves the mission protocol. With a signing key, anything not signed
with that key is rejected by the parser and counted, never acted on.

It flies at constant airspeed with a bounded turn rate (uavfleet's fixed-wing model), or
with ``dynamics="jsbsim"`` as a JSBSim aircraft (:mod:`uavfleet.vehicles.jsbsim_model`:
a shipped light aircraft under our bank, altitude and airspeed loops, its turn radius the
aircraft's), in a local east-north frame about its start point; on reaching a go-to target
it circles it, as ArduPlane does in GUIDED mode. It starts loitering about its start point.
In a steady wind (``wind_mps``, kinematic model only) the air mass carries it: its ground
velocity is the air velocity plus the wind, its guidance steers the course over the ground
(so it crabs into a crosswind) and its telemetry reports ground velocity
(``GLOBAL_POSITION_INT``) beside airspeed.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from uavfleet.io.geo import GeoOrigin
from uavfleet.link._mav import connect, lock_peer, mavlink, system_id_for
from uavfleet.link.mission_protocol import MissionServer
from uavfleet.link.signing import SigningStats, enable_signing
from uavfleet.world import Command, Dynamics, Point, UAVSpec, UAVState, VehicleKind

PEER_TIMEOUT_S = 5.0
"""A vehicle listening on ``udpin`` forgets its ground station's address after this many
wall seconds without a valid message from it (a restarted one has a new address)."""

PLANE_MODE_AUTO = 10
PLANE_MODE_LOITER = 12
PLANE_MODE_GUIDED = 15
MODE_NAMES = {PLANE_MODE_AUTO: "AUTO", PLANE_MODE_LOITER: "LOITER", PLANE_MODE_GUIDED: "GUIDED"}

_shared_step: Callable[[UAVSpec, UAVState, Command, float], UAVState] | None
try:  # the shared fixed-wing model, when present
    from uavfleet.vehicles.kinematics import step as _shared_step
except ImportError:  # pragma: no cover - depends on what else is installed
    _shared_step = None


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _own_step(spec: UAVSpec, state: UAVState, command: Command, dt_s: float) -> UAVState:
    """Constant speed, turn rate clipped to the spec, exact circular arc over ``dt_s``."""
    w = max(-spec.max_turn_rate_rad_s, min(spec.max_turn_rate_rad_s, command.turn_rate_rad_s))
    v = spec.speed_mps
    h0 = state.heading_rad
    if abs(w) < 1e-9:
        dx, dy = v * dt_s * math.cos(h0), v * dt_s * math.sin(h0)
    else:
        h1 = h0 + w * dt_s
        dx = v / w * (math.sin(h1) - math.sin(h0))
        dy = -v / w * (math.cos(h1) - math.cos(h0))
    x, y = state.position
    return UAVState(state.id, state.t_s + dt_s, (x + dx, y + dy), _wrap(h0 + w * dt_s), v)


def fly_step(spec: UAVSpec, state: UAVState, command: Command, dt_s: float) -> UAVState:
    """One tick of the fixed-wing model: :func:`uavfleet.vehicles.kinematics.step` if
    available, else a constant-speed bounded-turn-rate integrator."""
    if _shared_step is not None:
        return _shared_step(spec, state, command, dt_s)
    return _own_step(spec, state, command, dt_s)


def compass_deg(heading_rad: float) -> float:
    """Heading CCW from east (rad) → compass heading CW from north (deg, [0, 360))."""
    return (90.0 - math.degrees(heading_rad)) % 360.0


def enu_heading_rad(compass: float) -> float:
    """Compass heading (deg, CW from north) → heading CCW from east (rad, [-pi, pi))."""
    return _wrap(math.radians(90.0 - compass))


@dataclass(frozen=True)
class SimVehicleConfig:
    """A simulated aircraft: start point (deg), altitude above home (m), heading (compass
    deg: this interface speaks MAVLink, whose headings are clockwise from north), airspeed
    (m/s), turn-rate limit (deg/s), telemetry rate (Hz) and the MAVLink ids."""

    id: str = "uav1"
    lat_deg: float = 47.3968
    lon_deg: float = 8.5430
    alt_m: float = 100.0
    home_amsl_m: float = 400.0
    heading_deg: float = 0.0
    speed_mps: float = 15.0
    turn_rate_dps: float = 30.0
    telemetry_hz: float = 4.0
    physics_hz: float = 20.0
    system_id: int | None = None  # None: from the id (uav3 -> 3, see system_id_for)
    component_id: int = 1
    loiter_radius_m: float | None = None
    mission_drop_once: tuple[int, ...] = ()
    dynamics: str = "kinematic"  # or "jsbsim": fly ``aircraft`` in JSBSim
    aircraft: str = "c172x"
    wind_mps: tuple[float, float] = (0.0, 0.0)  # the air's velocity, east and north (m/s)

    @property
    def mav_system_id(self) -> int:
        """The MAVLink system id: ``system_id``, else the id's trailing number (uav3 -> 3)."""
        return self.system_id if self.system_id is not None else system_id_for(self.id)

    def spec(self) -> UAVSpec:
        """The kinematic vehicle this one is (with ``dynamics="jsbsim"``: the aircraft's
        turn rate at ``speed_mps``, whatever ``turn_rate_dps`` says)."""
        if self.dynamics == "jsbsim":
            from uavfleet.vehicles.aircraft import turn_rate_rad_s

            return UAVSpec(
                id=self.id,
                position=(0.0, 0.0),
                heading_rad=enu_heading_rad(self.heading_deg),
                speed_mps=self.speed_mps,
                kind=VehicleKind.FIXED_WING,
                max_turn_rate_rad_s=turn_rate_rad_s(self.speed_mps),
                dynamics=Dynamics.JSBSIM,
                aircraft=self.aircraft,
            )
        return UAVSpec(
            id=self.id,
            position=(0.0, 0.0),
            heading_rad=enu_heading_rad(self.heading_deg),
            speed_mps=self.speed_mps,
            kind=VehicleKind.FIXED_WING,
            max_turn_rate_rad_s=math.radians(self.turn_rate_dps),
        )


@dataclass
class SimVehicleStats:
    """What the vehicle did with what it received."""

    commands_accepted: list[str] = field(default_factory=list)
    commands_unsupported: list[str] = field(default_factory=list)
    gcs_heartbeats: int = 0


class SimVehicle:
    """The simulated aircraft on one MAVLink connection (default ``udpout`` to a ground
    station). Drive it with :meth:`run_once`, or run it in a thread with :meth:`start`."""

    def __init__(
        self,
        config: SimVehicleConfig,
        url: str,
        key: bytes | None = None,
        clock: Callable[[], float] = time.monotonic,
        *,
        signing_state: str | os.PathLike[str] | None = None,
    ) -> None:
        self.config = config
        self.system_id = config.mav_system_id
        self.url = url
        self.home = GeoOrigin(config.lat_deg, config.lon_deg, config.home_amsl_m)
        self.spec = config.spec()
        self._clock = clock
        self._t0 = clock()
        self._t_phys = self._t0
        self.state = UAVState(config.id, 0.0, (0.0, 0.0), self.spec.heading_rad, config.speed_mps)
        self.jsbsim: Any = None  # the JSBSimAircraft, with dynamics="jsbsim"
        if config.dynamics == "jsbsim":
            from uavfleet.vehicles.jsbsim_model import JSBSimAircraft

            self.jsbsim = JSBSimAircraft(
                config.id,
                config.aircraft,
                (0.0, 0.0),
                self.spec.heading_rad,
                config.speed_mps,
                config.home_amsl_m + config.alt_m,
                origin_lat_deg=config.lat_deg,
                origin_lon_deg=config.lon_deg,
            )
            self.state = self.jsbsim.state
        elif config.dynamics != "kinematic":
            raise ValueError(f"dynamics: kinematic or jsbsim, got {config.dynamics!r}")
        self.mode = PLANE_MODE_LOITER
        self.target: Point = (0.0, 0.0)
        self.alt_m = config.alt_m
        self.loiter_radius_m = config.loiter_radius_m or 1.5 * self.spec.min_turn_radius_m
        self.stats = SimVehicleStats()
        self.conn = connect(url, self.system_id, config.component_id)
        self.signing: SigningStats | None = (
            enable_signing(self.conn, key, 0, state_path=signing_state) if key else None
        )
        self.missions = MissionServer(self.conn, drop_once=config.mission_drop_once, clock=clock)
        self._peer_heard = time.monotonic()
        self._next_hb = self._t0
        self._next_tel = self._t0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- the loop ---------------------------------------------------------------------

    def run_once(self) -> None:
        """Handle what arrived, advance the flight to now, send what is due. Non-blocking."""
        with self._lock:
            signer = getattr(self.conn, "uavfleet_signer", None)
            if signer is not None:
                signer.now()  # outgoing timestamps follow the wall clock
            while (msg := self.conn.recv_msg()) is not None:
                self._handle(msg)
            if (
                getattr(self.conn, "peer", None) is not None
                and time.monotonic() - self._peer_heard > PEER_TIMEOUT_S
            ):
                self.conn.release_peer()  # a ground station that restarted has a new address
            now = self._clock()
            dt = 1.0 / self.config.physics_hz
            while now - self._t_phys >= dt:
                if self.jsbsim is not None:
                    self.state = self.jsbsim.step(self._guidance(), dt)
                else:
                    st = fly_step(self.spec, self.state, self._guidance(), dt)
                    self.state = self._drift(st, dt)
                self._t_phys += dt
            self.missions.tick()
            if now >= self._next_hb:
                self._send_heartbeat()
                self._next_hb = now + 1.0
            if now >= self._next_tel:
                self._send_telemetry(now)
                self._next_tel = now + 1.0 / self.config.telemetry_hz

    def serve(self, stop: threading.Event) -> None:
        """Run until ``stop`` is set."""
        period = 1.0 / self.config.physics_hz
        while not stop.is_set():
            self.run_once()
            self.conn.select(period / 2)

    def start(self) -> SimVehicle:
        """Run :meth:`serve` in a daemon thread (stop it with :meth:`close`)."""
        self._thread = threading.Thread(
            target=self.serve, args=(self._stop,), name=f"sim-vehicle-{self.config.id}", daemon=True
        )
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        signer = getattr(self.conn, "uavfleet_signer", None)
        if signer is not None:
            signer.save()
        self.conn.close()

    def __enter__(self) -> SimVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- views ------------------------------------------------------------------------

    def position_geodetic(self) -> tuple[float, float]:
        """(lat_deg, lon_deg) now."""
        with self._lock:
            return self.home.point_to_geodetic(*self.state.position)

    def snapshot(self) -> tuple[UAVState, int, Point]:
        """(state in the vehicle's own local frame, mode, target) under the lock."""
        with self._lock:
            return self.state, self.mode, self.target

    # -- wind -------------------------------------------------------------------------

    def _drift(self, state: UAVState, dt: float) -> UAVState:
        """``state`` moved ``dt`` seconds with the air mass (nothing without wind)."""
        we, wn = self.config.wind_mps
        if we == 0.0 and wn == 0.0:
            return state
        x, y = state.position
        pos = (x + we * dt, y + wn * dt)
        return UAVState(state.id, state.t_s, pos, state.heading_rad, state.speed_mps)

    def ground_velocity(self) -> tuple[float, float]:
        """East and north ground velocity (m/s): air velocity plus the wind."""
        st, (we, wn) = self.state, self.config.wind_mps
        return (
            st.speed_mps * math.cos(st.heading_rad) + we,
            st.speed_mps * math.sin(st.heading_rad) + wn,
        )

    # -- guidance ---------------------------------------------------------------------

    def _guidance(self) -> Command:
        """Head for the target in GUIDED; circle it (counter-clockwise, at the loiter
        radius) when there or when loitering."""
        x, y = self.state.position
        tx, ty = self.target
        dx, dy = tx - x, ty - y
        d = math.hypot(dx, dy)
        r = self.loiter_radius_m
        if self.mode == PLANE_MODE_GUIDED and d > 1.2 * r:
            desired = math.atan2(dy, dx)
        elif d < 1e-6:
            desired = self.state.heading_rad
        else:
            ux, uy = -dx / d, -dy / d  # unit vector from the centre to the vehicle
            k = max(-1.0, min(1.0, (r - d) / r))  # > 0 inside the circle: steer outwards
            desired = math.atan2(ux + k * uy, -uy + k * ux)
        ve, vn = self.ground_velocity()  # steer the course over the ground, not the nose
        course = math.atan2(vn, ve) if math.hypot(ve, vn) > 1e-9 else self.state.heading_rad
        err = _wrap(desired - course)
        wmax = self.spec.max_turn_rate_rad_s
        return Command(max(-wmax, min(wmax, 2.0 * err)), self.spec.speed_mps)

    # -- receiving --------------------------------------------------------------------

    def _for_me(self, msg: Any) -> bool:
        """A command or mission message names this vehicle: its target_system is this
        system id (broadcast 0 is refused: a command recorded for another vehicle, or for
        all, must not move this one) and its target_component is 0 or ours."""
        if not hasattr(msg, "target_system"):
            return False
        return int(msg.target_system) == self.system_id and int(
            getattr(msg, "target_component", 0)
        ) in (0, self.config.component_id)

    def _ack(self, msg: Any, command: int, result: int) -> None:
        self.conn.mav.command_ack_send(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )

    def _goto_geodetic(self, lat_deg: float, lon_deg: float, alt_m: float | None) -> None:
        self.target = self.home.point_to_local(lat_deg, lon_deg)
        if alt_m is not None and math.isfinite(alt_m) and alt_m > 0:
            self.alt_m = alt_m
            if self.jsbsim is not None:  # the altitude hold's setpoint (m above sea level)
                self.jsbsim.altitude_cmd_m = self.home.alt_m + alt_m
        self.mode = PLANE_MODE_GUIDED

    def _loiter_here(self, lat_deg: float | None = None, lon_deg: float | None = None) -> None:
        if lat_deg is None or lon_deg is None or (lat_deg == 0 and lon_deg == 0):
            self.target = self.state.position
        else:
            self.target = self.home.point_to_local(lat_deg, lon_deg)
        self.mode = PLANE_MODE_LOITER

    def _set_mode(self, custom_mode: int) -> bool:
        if custom_mode == PLANE_MODE_LOITER:
            self._loiter_here()
        elif custom_mode == PLANE_MODE_GUIDED:
            if self.mode != PLANE_MODE_GUIDED:
                self.target = self.state.position
            self.mode = PLANE_MODE_GUIDED
        else:
            return False
        return True

    def _command(self, msg: Any, is_int: bool) -> None:
        mav = mavlink()
        cmd = int(msg.command)
        name = mav.enums["MAV_CMD"][cmd].name if cmd in mav.enums["MAV_CMD"] else str(cmd)
        if is_int:
            lat, lon = msg.x / 1e7, msg.y / 1e7
            alt = float(msg.z)
        else:
            lat, lon, alt = float(msg.param5), float(msg.param6), float(msg.param7)
        ok = True
        if cmd == mav.MAV_CMD_DO_REPOSITION:
            if not (-90 <= lat <= 90 and -180 <= lon <= 180) or (lat == 0 and lon == 0):
                ok = False
            else:
                self._goto_geodetic(lat, lon, alt)
        elif cmd == mav.MAV_CMD_NAV_LOITER_UNLIM:
            self._loiter_here(lat, lon)
            if msg.param3 > 0:
                self.loiter_radius_m = float(msg.param3)
        elif cmd == mav.MAV_CMD_DO_SET_MODE:
            ok = self._set_mode(int(msg.param2))
        else:
            self.stats.commands_unsupported.append(name)
            self._ack(msg, cmd, mav.MAV_RESULT_UNSUPPORTED)
            return
        if ok:
            self.stats.commands_accepted.append(name)
        self._ack(msg, cmd, mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_DENIED)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":  # includes everything the signing layer rejected
            return
        if self.signing is not None and not msg.get_signed():
            return
        src = getattr(self.conn, "last_src", None)
        lock_peer(self.conn, src)
        if src is not None and src == getattr(self.conn, "peer", None):
            self._peer_heard = time.monotonic()
        if kind == "HEARTBEAT":
            self.stats.gcs_heartbeats += 1
            return
        if not self._for_me(msg):
            return
        if self.missions.handle(msg):
            return
        if kind == "COMMAND_INT":
            self._command(msg, is_int=True)
        elif kind == "COMMAND_LONG":
            self._command(msg, is_int=False)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            if int(msg.type_mask) & 0b111 == 0:  # position fields in use
                self._goto_geodetic(msg.lat_int / 1e7, msg.lon_int / 1e7, float(msg.alt))
                self.stats.commands_accepted.append(kind)
        elif kind == "SET_MODE" and self._set_mode(int(msg.custom_mode)):
            self.stats.commands_accepted.append(kind)

    # -- sending ----------------------------------------------------------------------

    def _send_heartbeat(self) -> None:
        mav = mavlink()
        base = (
            mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | mav.MAV_MODE_FLAG_SAFETY_ARMED
            | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
            | (mav.MAV_MODE_FLAG_GUIDED_ENABLED if self.mode == PLANE_MODE_GUIDED else 0)
        )
        self.conn.mav.heartbeat_send(
            mav.MAV_TYPE_FIXED_WING,
            mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
            base,
            self.mode,
            mav.MAV_STATE_ACTIVE,
        )
        # the EKF origin, so that LOCAL_POSITION_NED can be placed on the globe
        self.conn.mav.gps_global_origin_send(
            round(self.home.lat_deg * 1e7),
            round(self.home.lon_deg * 1e7),
            round(self.home.alt_m * 1000),
            0,
        )

    def _send_telemetry(self, now: float) -> None:
        boot_ms = int((now - self._t0) * 1000) & 0xFFFFFFFF
        st = self.state
        east, north = st.position
        lat, lon, _ = self.home.to_geodetic(east, north)
        ve, vn = self.ground_velocity()
        hdg = compass_deg(st.heading_rad)
        alt = self.alt_m if self.jsbsim is None else self.jsbsim.altitude_m - self.home.alt_m
        amsl = self.home.alt_m + alt
        mav = self.conn.mav
        mav.global_position_int_send(
            boot_ms,
            round(float(lat) * 1e7),
            round(float(lon) * 1e7),
            round(amsl * 1000),
            round(alt * 1000),
            round(vn * 100),
            round(ve * 100),
            0,
            round(hdg * 100) % 36000,
        )
        mav.local_position_ned_send(boot_ms, north, east, -alt, vn, ve, 0.0)
        mav.vfr_hud_send(st.speed_mps, math.hypot(ve, vn), round(hdg) % 360, 50, amsl, 0.0)
