"""Vehicle drivers: a simulated vehicle and a real one look alike to the mission loop.

Each tick the loop reads a driver's state and hands it an order: the avoidance layer's
turn-rate/speed command and the waypoint it steers for. A simulated vehicle integrates the
command with the kinematics; a MAVLink vehicle forwards the waypoint to its autopilot.
"""

from __future__ import annotations

from typing import Protocol

from uavfleet.world import Command, Point, UAVSpec, UAVState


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
