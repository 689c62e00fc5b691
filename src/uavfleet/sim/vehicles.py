"""Vehicle drivers: a simulated vehicle and a real one look alike to the mission loop.

Each tick the loop reads a driver's state and hands it an order: the avoidance layer's
turn-rate/speed command and the waypoint it steers for. A simulated vehicle integrates the
command with the kinematics; a MAVLink vehicle forwards the waypoint to its autopilot.
"""

from __future__ import annotations

from typing import Protocol

from uavfleet.world import Command, Dynamics, Origin, Point, UAVSpec, UAVState


class VehicleDriver(Protocol):
    spec: UAVSpec

    def state(self) -> UAVState: ...

    def apply(self, command: Command, target: Point | None, t_s: float, dt_s: float) -> UAVState:
        """Act on the order for the tick that starts at ``t_s`` and return the state at
        ``t_s + dt_s`` (s)."""
        ...


class SimulatedVehicle:
    """The uavfleet kinematic model (see :mod:`uavfleet.vehicles.kinematics`)."""

    follows_turn_rate = True
    """It flies the commanded turn rate (so a fixed-wing can fly a flyable plan's arcs)."""

    def __init__(self, spec: UAVSpec, state: UAVState | None = None) -> None:
        self.spec = spec
        self._state = state or UAVState(
            id=spec.id,
            t_s=0.0,
            position=spec.position,
            heading_rad=spec.heading_rad,
            speed_mps=spec.speed_mps,
        )

    def state(self) -> UAVState:
        return self._state

    def apply(self, command: Command, target: Point | None, t_s: float, dt_s: float) -> UAVState:
        from uavfleet.vehicles.kinematics import step

        self._state = step(self.spec, self._state, command, dt_s)
        return self._state


def make_driver(spec: UAVSpec, origin: Origin | None = None) -> VehicleDriver:
    """The simulated vehicle a scenario's UAV asks for: the kinematic model, or with
    ``dynamics: jsbsim`` its JSBSim aircraft (the ``jsbsim`` extra), started at the UAV's
    position and heading, trimmed level at its speed and at
    :data:`~uavfleet.vehicles.aircraft.CRUISE_ALTITUDE_M`, placed on the earth at the
    scenario's ``origin`` (or at 47° N 8° E when it has none)."""
    if spec.dynamics is not Dynamics.JSBSIM:
        return SimulatedVehicle(spec)
    from uavfleet.vehicles.aircraft import CRUISE_ALTITUDE_M
    from uavfleet.vehicles.jsbsim_model import JSBSimAircraft, JSBSimDriver

    lat, lon = (47.0, 8.0) if origin is None else (origin.lat_deg, origin.lon_deg)
    aircraft = JSBSimAircraft(
        spec.id,
        spec.aircraft or "c172x",
        spec.position,
        spec.heading_rad,
        spec.speed_mps,
        CRUISE_ALTITUDE_M,
        origin_lat_deg=lat,
        origin_lon_deg=lon,
    )
    return JSBSimDriver(aircraft, spec)
