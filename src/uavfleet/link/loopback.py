"""A vehicle link without the network: the simulated vehicle's autopilot
(:class:`~uavfleet.link.sim_vehicle.SimVehicle`'s GUIDED/LOITER guidance and its physics:
the kinematic model, or the UAV's JSBSim aircraft with ``dynamics: jsbsim``) flown in process, in mission time, behind the
:class:`~uavfleet.link.vehicle_link.VehicleLink` calls the ground station's
:class:`~uavfleet.link.driver.MavlinkVehicle` makes (``poll``, ``state``, ``goto``,
``loiter``, ``target_system``).

What a MAVLink flight does to a plan (go-to commands, an autopilot that circles its target,
telemetry at ``telemetry_hz``) without sockets, threads or wall clock: deterministic, and
fast enough to sweep (a test of the ground station's guidance, not of MAVLink).
"""

from __future__ import annotations

import math
from typing import Any

from uavfleet.link.sim_vehicle import (
    PLANE_MODE_GUIDED,
    PLANE_MODE_LOITER,
    SimVehicle,
    SimVehicleConfig,
    fly_step,
)
from uavfleet.world import Dynamics, Point, UAVSpec, UAVState


class LoopbackLink:
    """The vehicle ``spec`` (its start position and heading) flown by the sim-vehicle's
    autopilot at ``physics_hz``, reporting its state at ``telemetry_hz`` (mission time)."""

    def __init__(
        self,
        spec: UAVSpec,
        *,
        physics_hz: float = 20.0,
        telemetry_hz: float = 4.0,
        loiter_radius_m: float | None = None,
    ) -> None:
        self.uav_id = spec.id
        self.spec = spec
        self.target_system: int | None = 1
        self.config = SimVehicleConfig(id=spec.id, speed_mps=spec.speed_mps)
        # the attributes SimVehicle._guidance reads
        self.mode = PLANE_MODE_LOITER
        self.target: Point = spec.position
        self.loiter_radius_m = loiter_radius_m or 1.5 * spec.min_turn_radius_m
        self.state_now = UAVState(spec.id, 0.0, spec.position, spec.heading_rad, spec.speed_mps)
        self._dt = 1.0 / physics_hz
        self._tel_dt = 1.0 / telemetry_hz
        self._reported = self.state_now
        self._next_tel = 0.0
        self.commands = 0
        self.jsbsim: Any = None  # with dynamics: jsbsim, the aircraft (as the sim-vehicle's)
        if spec.dynamics is Dynamics.JSBSIM:
            from uavfleet.vehicles.aircraft import CRUISE_ALTITUDE_M
            from uavfleet.vehicles.jsbsim_model import JSBSimAircraft

            self.jsbsim = JSBSimAircraft(
                spec.id,
                spec.aircraft or "c172x",
                spec.position,
                spec.heading_rad,
                spec.speed_mps,
                CRUISE_ALTITUDE_M,
            )

    # -- the VehicleLink calls ---------------------------------------------------------
    def poll(self, max_messages: int = 1000) -> int:
        return 0

    def state(self, t_s: float | None = None) -> UAVState | None:
        """Fly to ``t_s`` (mission s) and return the last telemetry sent by then."""
        if t_s is not None:
            while self.state_now.t_s + self._dt <= t_s + 1e-9:
                if self.jsbsim is not None:
                    s = self.jsbsim.step(self._guidance(), self._dt)
                    self.state_now = UAVState(
                        s.id, self.state_now.t_s + self._dt, s.position, s.heading_rad, s.speed_mps
                    )
                else:
                    self.state_now = fly_step(self.spec, self.state_now, self._guidance(), self._dt)
                if self.state_now.t_s >= self._next_tel - 1e-9:
                    self._reported = self.state_now
                    self._next_tel = self.state_now.t_s + self._tel_dt
        return self._reported

    def goto(self, position_m: Point, alt_m: float = 100.0, method: str = "reposition") -> None:
        self.target = (float(position_m[0]), float(position_m[1]))
        self.mode = PLANE_MODE_GUIDED
        self.commands += 1

    def loiter(self, center_m: Point | None = None, radius_m: float = 0.0) -> None:
        self.target = self.state_now.position if center_m is None else center_m
        if radius_m > 0:
            self.loiter_radius_m = radius_m
        self.mode = PLANE_MODE_LOITER
        self.commands += 1

    # -- the autopilot ---------------------------------------------------------------------
    def _guidance(self) -> Any:
        view = _GuidanceView(self)
        return SimVehicle._guidance(view)  # type: ignore[arg-type]


class _GuidanceView:
    """What :meth:`SimVehicle._guidance` reads, taken from a :class:`LoopbackLink`."""

    def __init__(self, link: LoopbackLink) -> None:
        self.state = link.state_now
        self.target = link.target
        self.mode = link.mode
        self.loiter_radius_m = link.loiter_radius_m
        self.spec = link.spec

    def ground_velocity(self) -> tuple[float, float]:
        """East and north ground velocity (m/s): the air velocity (the loopback flies in
        still air)."""
        st = self.state
        return (st.speed_mps * math.cos(st.heading_rad), st.speed_mps * math.sin(st.heading_rad))


def loopback_drivers(scenario: Any, *, lead_m: float = 100.0) -> dict[str, Any]:
    """One ground-station driver (:class:`~uavfleet.link.driver.MavlinkVehicle`) per UAV of
    ``scenario``, each over a :class:`LoopbackLink`; pass them to the simulator as
    ``drivers`` and then :func:`bind` them to it (their go-to or loiter choice asks it)."""
    from uavfleet.link.driver import MavlinkVehicle

    return {
        u.id: MavlinkVehicle(u, LoopbackLink(u), lead_m=lead_m)  # type: ignore[arg-type]
        for u in scenario.uavs
    }


def bind(sim: Any, drivers: dict[str, Any]) -> None:
    """Let each driver ask ``sim`` whether its UAV has a task (as the ground station does)."""
    for uid, drv in drivers.items():
        drv.assigned = _assigned(sim, uid)


def _assigned(sim: Any, uid: str) -> Any:
    return lambda: sim.uavs[uid].task is not None


__all__ = ["LoopbackLink", "bind", "loopback_drivers"]
