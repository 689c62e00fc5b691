"""A fixed-wing flown by JSBSim (a shipped light aircraft) under our own autopilot loops.

Needs the ``jsbsim`` extra (``pip install -e '.[jsbsim]'``).

Frame and units: the vehicle lives in the core's local east-north frame (m, headings in
rad counter-clockwise from east); JSBSim's geodetic state is converted exactly (WGS-84
geodetic → ECEF → local east-north-up about the start point). Feet, knots and the
clockwise-from-north JSBSim heading stay inside this module.

Loops (all ours; the aircraft's own autopilot, if it has one, is not used), run at
``autopilot_hz`` (default 30 Hz; JSBSim integrates at ``fdm_hz``, default 120 Hz, and the
controls are held between autopilot updates):

* *turn → bank*: a commanded turn rate ``w`` (rad/s, > 0 left) becomes the bank of a
  coordinated level turn, ``φ = atan(w V / g)``, clipped to ``±bank_authority_deg``
  (default: ``max_bank_deg``, 30°; the simulator's aircraft get
  :data:`~uavfleet.vehicles.aircraft.BANK_AUTHORITY_DEG`, 40°: the turn radius stays the
  30° one and the 10° beyond are the arc tracker's authority to close a cross-track error;
  the MAVLink vehicle, steering for go-to points, keeps 30°);
* *bank hold*: aileron ``= k_φ (φ_c − φ) − k_p p`` plus the trim aileron;
* *altitude hold*: pitch ``θ_c = θ_trim + k_h (h_c − h) − k_ḣ ḣ`` (clipped to ±15°)
  plus the extra pitch a banked turn needs, then elevator ``= −(k_θ (θ_c − θ) − k_q q)``
  plus the trim elevator;
* *airspeed hold*: throttle ``= trim + k_v (V_c − V) + k_i ∫(V_c − V)``, in ``[0, 1]``.

The aircraft is trimmed first (``do_trim(1)``: steady level flight at the start airspeed),
then the trim controls are the loops' operating point. The reported state is the ground
track: position, course (direction of the horizontal ground velocity) and ground speed,
which is what the kinematic fixed-wing's state means (no wind by default).

The step interface is the kinematic fixed-wing's: :meth:`JSBSimAircraft.step` takes a
:class:`~uavfleet.world.Command` and a tick (s) and returns the next
:class:`~uavfleet.world.UAVState`; :attr:`JSBSimAircraft.spec` is the equivalent
:class:`~uavfleet.world.UAVSpec` whose turn radius comes from the aircraft:
``R = V² / (g tan φ_max)``. Same inputs → same track (JSBSim is deterministic).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from uavfleet.errors import InputError, require
from uavfleet.vehicles.aircraft import AIRCRAFT as _CATALOGUE
from uavfleet.vehicles.aircraft import MAX_BANK_DEG, planning_reserve_m
from uavfleet.world import Command, Dynamics, Point, UAVSpec, UAVState, VehicleKind

G = 9.80665  # m/s^2
FT = 0.3048  # m per foot
KT = 0.514444  # m/s per knot
_WGS_A = 6378137.0
_WGS_E2 = 6.69437999014e-3

AIRCRAFT = tuple(_CATALOGUE)  # shipped light aircraft this model is tuned for


def _jsbsim() -> Any:
    # JSBSim prints a banner and trim reports on stdout unless told not to, read from the
    # environment when the first FGFDMExec is built: a command's output is its own
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    return require("jsbsim", "jsbsim")


def _ecef(lat: float, lon: float, h: float) -> tuple[float, float, float]:
    n = _WGS_A / math.sqrt(1.0 - _WGS_E2 * math.sin(lat) ** 2)
    return (
        (n + h) * math.cos(lat) * math.cos(lon),
        (n + h) * math.cos(lat) * math.sin(lon),
        (n * (1.0 - _WGS_E2) + h) * math.sin(lat),
    )


@dataclass(frozen=True)
class Gains:
    """Autopilot gains (SI: rad, m, s; controls normalised to [-1, 1] or [0, 1])."""

    bank: float = 1.2  # aileron per rad of bank error
    roll_rate: float = 0.25  # aileron per rad/s of roll rate
    alt: float = 0.01  # rad of pitch per m of altitude error
    climb: float = 0.03  # rad of pitch per m/s of vertical speed
    pitch: float = 2.0  # elevator per rad of pitch error
    pitch_rate: float = 0.6  # elevator per rad/s of pitch rate
    speed: float = 0.08  # throttle per m/s of airspeed error
    speed_i: float = 0.02  # throttle per m of integrated airspeed error


class JSBSimAircraft:
    """One JSBSim aircraft at ``position`` (m, local frame), ``heading_rad`` (rad, CCW from
    east), ``airspeed_mps`` (m/s, true) and ``altitude_m`` (m above sea level), held level
    at that altitude and airspeed by the autopilot.

    ``origin_lat_deg``/``origin_lon_deg``: where the local frame's (0, 0) lies on the earth
    (the start point is placed at ``position`` from it). ``max_bank_deg``: the bank limit
    of the turn loop, which sets the turn radius; ``bank_authority_deg`` (≥ it, default
    it): the bank the loop may use to follow a commanded turn rate beyond that (the
    simulator gives :data:`~uavfleet.vehicles.aircraft.BANK_AUTHORITY_DEG`). Raises :class:`~uavfleet.errors.InputError`
    for an unknown aircraft or a trim that fails.
    """

    def __init__(
        self,
        uav_id: str = "jsbsim",
        aircraft: str = "c172x",
        position: Point = (0.0, 0.0),
        heading_rad: float = 0.0,
        airspeed_mps: float = 50.0,
        altitude_m: float = 1000.0,
        *,
        max_bank_deg: float = MAX_BANK_DEG,
        bank_authority_deg: float | None = None,
        fdm_hz: float = 120.0,
        autopilot_hz: float = 30.0,
        origin_lat_deg: float = 47.0,
        origin_lon_deg: float = 8.0,
        gains: Gains | None = None,
    ) -> None:
        if not (0.0 < max_bank_deg < 60.0):
            raise InputError(f"max_bank_deg: must be in (0, 60), got {max_bank_deg}")
        if bank_authority_deg is None:
            bank_authority_deg = max_bank_deg
        if not (max_bank_deg <= bank_authority_deg < 60.0):
            raise InputError(
                f"bank_authority_deg: must be in [max_bank_deg, 60), got {bank_authority_deg}"
            )
        if fdm_hz <= 0.0 or autopilot_hz <= 0.0 or fdm_hz % autopilot_hz > 1e-9:
            raise InputError(f"autopilot_hz: must divide fdm_hz, got {autopilot_hz} and {fdm_hz}")
        if airspeed_mps <= 0.0:
            raise InputError(f"airspeed_mps: must be positive, got {airspeed_mps}")
        jsbsim = _jsbsim()
        self.id = uav_id
        self.aircraft = aircraft
        self.gains = gains or Gains()
        self.max_bank_rad = math.radians(max_bank_deg)
        self.bank_authority_rad = math.radians(bank_authority_deg)
        self.fdm_dt = 1.0 / fdm_hz
        self.ap_every = round(fdm_hz / autopilot_hz)
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        if not fdm.load_model(aircraft):
            raise InputError(f"aircraft: JSBSim cannot load {aircraft!r}")
        # some shipped aircraft (c172x) declare a CSV log in their definition, opened in the
        # working directory at run_ic: nothing may be written behind the caller's back
        for k in range(16):
            if not fdm.set_output_filename(k, os.devnull):
                break
        fdm.disable_output()
        fdm.set_dt(self.fdm_dt)
        self._fdm = fdm
        # place the start point: origin + position (small offsets, exact enough: the
        # local frame is then defined from where the aircraft actually starts)
        lat0, lon0 = math.radians(origin_lat_deg), math.radians(origin_lon_deg)
        m_lat = _WGS_A * (1 - _WGS_E2) / (1 - _WGS_E2 * math.sin(lat0) ** 2) ** 1.5
        n_lon = _WGS_A / math.sqrt(1 - _WGS_E2 * math.sin(lat0) ** 2) * math.cos(lat0)
        fdm["ic/lat-geod-deg"] = math.degrees(lat0 + position[1] / m_lat)
        fdm["ic/long-gc-deg"] = math.degrees(lon0 + position[0] / n_lon)
        fdm["ic/h-sl-ft"] = altitude_m / FT
        fdm["ic/vt-kts"] = airspeed_mps / KT
        fdm["ic/psi-true-deg"] = math.degrees(math.pi / 2 - heading_rad) % 360.0
        fdm["ic/gamma-deg"] = 0.0
        fdm["propulsion/set-running"] = -1
        if not fdm.run_ic():
            raise InputError(f"aircraft: JSBSim could not initialise {aircraft!r}")
        try:
            fdm.do_trim(1)
        except Exception as exc:  # JSBSim raises its own TrimFailureError
            raise InputError(
                f"aircraft: {aircraft!r} does not trim at {airspeed_mps} m/s: {exc}"
            ) from exc
        self._origin = (
            fdm["position/lat-geod-rad"],
            fdm["position/long-gc-rad"],
            fdm["position/h-sl-meters"],
        )
        self._offset = (float(position[0]), float(position[1]))
        self.altitude_cmd_m = altitude_m
        self.airspeed_cmd_mps = airspeed_mps
        self._trim = {
            k: float(fdm[k])
            for k in ("fcs/aileron-cmd-norm", "fcs/elevator-cmd-norm", "fcs/throttle-cmd-norm")
        }
        self._theta_trim = float(fdm["attitude/theta-rad"])
        self._speed_int = 0.0
        self._steps = 0
        self.t_s = 0.0
        # positions (m) at every JSBSim step of the last tick, its start included: what
        # kinematics.sweep gives the kinematic model, for checks between ticks
        self.last_sweep: tuple[Point, ...] = ()

    # -- the equivalent kinematic vehicle ------------------------------------------------
    @property
    def turn_radius_m(self) -> float:
        """Radius (m) of a level turn at the commanded airspeed and the bank limit."""
        return self.airspeed_cmd_mps**2 / (G * math.tan(self.max_bank_rad))

    @property
    def spec(self) -> UAVSpec:
        """The kinematic fixed-wing this aircraft stands in for (same speed, turn rate
        ``g tan φ_max / V``)."""
        s = self.state
        return UAVSpec(
            self.id,
            s.position,
            s.heading_rad,
            self.airspeed_cmd_mps,
            VehicleKind.FIXED_WING,
            max_turn_rate_rad_s=G * math.tan(self.max_bank_rad) / self.airspeed_cmd_mps,
            dynamics=Dynamics.JSBSIM,
            aircraft=self.aircraft,
        )

    # -- state ------------------------------------------------------------------------------
    def _local(self) -> tuple[float, float, float]:
        f = self._fdm
        lat0, lon0, h0 = self._origin
        x0, y0, z0 = _ecef(lat0, lon0, h0)
        x, y, z = _ecef(
            f["position/lat-geod-rad"], f["position/long-gc-rad"], f["position/h-sl-meters"]
        )
        dx, dy, dz = x - x0, y - y0, z - z0
        sl, cl = math.sin(lat0), math.cos(lat0)
        so, co = math.sin(lon0), math.cos(lon0)
        east = -so * dx + co * dy
        north = -sl * co * dx - sl * so * dy + cl * dz
        up = cl * co * dx + cl * so * dy + sl * dz
        return east + self._offset[0], north + self._offset[1], up

    @property
    def altitude_m(self) -> float:
        """Height above sea level (m)."""
        return float(self._fdm["position/h-sl-meters"])

    @property
    def airspeed_mps(self) -> float:
        """True airspeed (m/s)."""
        return float(self._fdm["velocities/vt-fps"]) * FT

    @property
    def bank_rad(self) -> float:
        """Bank angle (rad, > 0 right wing down, JSBSim's sign)."""
        return float(self._fdm["attitude/phi-rad"])

    @property
    def state(self) -> UAVState:
        """Position (m, local frame), course (rad, CCW from east), ground speed (m/s)."""
        f = self._fdm
        x, y, _ = self._local()
        ve, vn = float(f["velocities/v-east-fps"]) * FT, float(f["velocities/v-north-fps"]) * FT
        return UAVState(self.id, self.t_s, (x, y), math.atan2(vn, ve), math.hypot(ve, vn))

    # -- flying -------------------------------------------------------------------------------
    def _autopilot(self, turn_rate: float) -> None:
        f, k = self._fdm, self.gains
        v = max(1.0, self.airspeed_mps)
        phi_c = -math.atan(turn_rate * v / G)  # left turn = negative JSBSim bank
        phi_c = max(-self.bank_authority_rad, min(self.bank_authority_rad, phi_c))
        phi = float(f["attitude/phi-rad"])
        ail = self._trim["fcs/aileron-cmd-norm"] + k.bank * (phi_c - phi)
        ail -= k.roll_rate * float(f["velocities/p-rad_sec"])
        f["fcs/aileron-cmd-norm"] = max(-1.0, min(1.0, ail))
        h_err = self.altitude_cmd_m - self.altitude_m
        hdot = float(f["velocities/h-dot-fps"]) * FT
        theta_c = self._theta_trim + k.alt * h_err - k.climb * hdot
        theta_c = max(-0.26, min(0.26, theta_c))
        # a banked turn needs 1/cos(phi) of the lift: pitch up in proportion
        theta_c += 0.5 * (1.0 / max(0.5, math.cos(phi)) - 1.0)
        theta = float(f["attitude/theta-rad"])
        q = float(f["velocities/q-rad_sec"])
        elev = self._trim["fcs/elevator-cmd-norm"] - (
            k.pitch * (theta_c - theta) - k.pitch_rate * q
        )
        f["fcs/elevator-cmd-norm"] = max(-1.0, min(1.0, elev))
        v_err = self.airspeed_cmd_mps - v
        self._speed_int += v_err * self.fdm_dt * self.ap_every
        self._speed_int = max(
            -10.0 / max(k.speed_i, 1e-9), min(10.0 / max(k.speed_i, 1e-9), self._speed_int)
        )
        thr = self._trim["fcs/throttle-cmd-norm"] + k.speed * v_err + k.speed_i * self._speed_int
        f["fcs/throttle-cmd-norm"] = max(0.0, min(1.0, thr))

    def step(self, command: Command, dt_s: float) -> UAVState:
        """Fly ``command`` (its turn rate; the speed is the airspeed hold's) for ``dt_s``
        seconds, rounded to whole JSBSim steps, and return the new state."""
        if dt_s <= 0.0:
            raise ValueError(f"dt_s: must be positive, got {dt_s}")
        n = max(1, round(dt_s / self.fdm_dt))
        x, y, _ = self._local()
        swept = [(x, y)]
        for _ in range(n):
            if self._steps % self.ap_every == 0:
                self._autopilot(command.turn_rate_rad_s)
            self._fdm.run()
            self._steps += 1
            x, y, _ = self._local()
            swept.append((x, y))
        self.t_s = self._steps * self.fdm_dt
        self.last_sweep = tuple(swept)
        return self.state


class JSBSimDriver:
    """A :class:`JSBSimAircraft` behind the mission loop's vehicle-driver interface
    (``spec``, ``state()``, ``apply(command, target, t_s, dt_s)``, as
    :class:`uavfleet.sim.vehicles.SimulatedVehicle`): the command's turn rate is flown, the
    target waypoint is not needed (the guidance already turned it into the command)."""

    follows_turn_rate = True  # it flies the commanded turn rate: plans may be arcs

    def __init__(self, aircraft: JSBSimAircraft, spec: UAVSpec | None = None) -> None:
        """``spec``: the scenario's UAV this aircraft flies (default: the aircraft's own
        equivalent, :attr:`JSBSimAircraft.spec`)."""
        self.aircraft = aircraft
        self.spec = spec if spec is not None else aircraft.spec

    @property
    def tracking_allowance_m(self) -> float:
        """How far (m) the aircraft may stray from a flyable plan it tracks: its
        aircraft's tracking bound (``AircraftType.tracking_r`` turn radii: roll-in, speed
        and altitude wander, far more than the kinematic model's exact arcs), which its
        plans keep beyond the margin
        (:func:`~uavfleet.vehicles.aircraft.planning_reserve_m`)."""
        return planning_reserve_m(self.aircraft.aircraft, self.spec.min_turn_radius_m)

    def state(self) -> UAVState:
        return self.aircraft.state

    def apply(self, command: Command, target: Point | None, t_s: float, dt_s: float) -> UAVState:
        """Fly the tick that starts at ``t_s`` (s) for ``dt_s`` (s); the state's time is
        the loop's ``t_s + dt_s``."""
        s = self.aircraft.step(command, dt_s)
        return UAVState(s.id, t_s + dt_s, s.position, s.heading_rad, s.speed_mps, s.alive)
