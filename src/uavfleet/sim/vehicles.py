"""Vehicle drivers: a simulated vehicle and a real one look alike to the mission loop.

Each tick the loop reads a driver's state and hands it an order: the avoidance layer's
turn-rate/speed command and the waypoint it steers for. A simulated vehicle integrates the
command with the kinematics; a MAVLink vehicle forwards the waypoint to its autopilot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, cast

from uavfleet.world import Command, Dynamics, Origin, Point, UAVSpec, UAVState, VehicleKind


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
    from uavfleet.vehicles.aircraft import BANK_AUTHORITY_DEG, CRUISE_ALTITUDE_M
    from uavfleet.vehicles.jsbsim_model import JSBSimAircraft, JSBSimDriver

    lat, lon = (47.0, 8.0) if origin is None else (origin.lat_deg, origin.lon_deg)
    aircraft = JSBSimAircraft(
        spec.id,
        spec.aircraft or "c172x",
        spec.position,
        spec.heading_rad,
        spec.speed_mps,
        CRUISE_ALTITUDE_M,
        bank_authority_deg=BANK_AUTHORITY_DEG,  # the arc tracker's room to correct
        origin_lat_deg=lat,
        origin_lon_deg=lon,
    )
    return JSBSimDriver(aircraft, spec)


WIND_ESTIMATE_S = 0.3
"""Time constant (s) of a wind-carried vehicle's wind estimate (a first-order low-pass of
the wind that moved it): the gust's slow part is corrected for like the steady wind, its
fast part is left to the guidance's feedback."""


class WindVehicle:
    """The kinematic model in a moving air mass (:mod:`uavfleet.vehicles.wind`): its state
    is what navigation sees, course over the ground (``heading_rad``) and ground speed;
    the air heading of a fixed-wing is kept inside. Before each :meth:`apply` the
    simulator sets the tick's wind with :meth:`set_wind`: ``steady`` (the forecast) and
    ``actual`` (steady plus gust, what moves it), east/north m/s.

    The autopilot corrects for the wind it *estimates*: the wind that moved it (ground
    velocity minus air velocity, what satellite navigation and the air data give),
    low-passed over :data:`WIND_ESTIMATE_S`, starting at the forecast. It flies the
    commanded course rate (``follows_turn_rate``), so a fixed-wing flies a flyable plan's
    ground arcs when they are planned with the radius it can hold in the wind
    (:func:`~uavfleet.planning.wind.ground_turn_radius_m`)."""

    follows_turn_rate = True
    """It flies the commanded course rate over the ground (arcs of the ground radius)."""

    def __init__(self, spec: UAVSpec, steady: Point, state: UAVState | None = None) -> None:
        from uavfleet.vehicles.wind import start_in_wind

        self.spec = spec
        start = state or UAVState(
            id=spec.id,
            t_s=0.0,
            position=spec.position,
            heading_rad=spec.heading_rad,
            speed_mps=spec.speed_mps,
        )
        self._state, self._air = start_in_wind(spec, start, steady)
        self._steady: Point = steady
        self._actual: Point = steady
        self._estimate: Point = steady

    @property
    def air_heading_rad(self) -> float:
        """Where the nose points (rad): the course plus the crab angle."""
        return self._air.heading_rad

    def set_wind(self, steady: Point, actual: Point) -> None:
        self._steady, self._actual = steady, actual

    @property
    def wind_estimate(self) -> Point:
        """The wind the autopilot corrects for (east, north m/s)."""
        return self._estimate

    @property
    def tracking_allowance_m(self) -> float:
        """How far (m) this vehicle may stray from a flyable plan in its wind and with its
        navigation: see :func:`~uavfleet.sim.disturbances.simulated_vehicle` (0 until the
        simulator tells it, :attr:`allowance_m`)."""
        return self.allowance_m

    allowance_m: float = 0.0

    def state(self) -> UAVState:
        return self._state

    def apply(self, command: Command, target: Point | None, t_s: float, dt_s: float) -> UAVState:
        from uavfleet.vehicles.wind import fixed_wing_step, multirotor_step

        est = self._estimate
        if self.spec.kind is VehicleKind.FIXED_WING:
            self._state, self._air = fixed_wing_step(
                self.spec, self._state, self._air, command, dt_s, est, self._actual
            )
        else:
            self._state = multirotor_step(self.spec, self._state, command, dt_s, est, self._actual)
        a = 1.0 - math.exp(-dt_s / WIND_ESTIMATE_S)
        ax, ay = self._actual
        self._estimate = (est[0] + a * (ax - est[0]), est[1] + a * (ay - est[1]))
        return self._state


def apply_orders(
    drivers: Sequence[VehicleDriver],
    commands: Sequence[Command | None],
    targets: Sequence[Point | None],
    t_s: float,
    dt_s: float,
) -> list[UAVState]:
    """Every driver acts on its order (``commands`` with its ``None`` dropped: one per
    driver) and its new state, in order. The plain kinematic vehicles
    (exactly :class:`SimulatedVehicle`, whose ``apply`` is
    :func:`~uavfleet.vehicles.kinematics.step` of its state) are stepped together by
    :func:`~uavfleet.vehicles.fleet_step.step_many` (the same states bit for bit); any
    other driver gets its own ``apply`` call."""
    from uavfleet.vehicles.fleet_step import step_many

    orders = [c for c in commands if c is not None]
    assert len(orders) == len(drivers)
    if len(drivers) > 1:  # a fleet of plain vehicles: one step, no lookups
        specs: list[UAVSpec] = []
        states: list[UAVState] = []
        for d in drivers:
            if type(d) is not SimulatedVehicle:
                break
            specs.append(d.spec)
            states.append(d._state)
        else:
            moved = step_many(specs, states, orders, dt_s)
            for sv, st in zip(cast(Sequence[SimulatedVehicle], drivers), moved, strict=True):
                sv._state = st  # what its apply would have set
            return moved
    plain = [i for i, d in enumerate(drivers) if type(d) is SimulatedVehicle]
    stepped: dict[int, UAVState] = {}
    if len(plain) > 1:
        got = step_many(
            [drivers[i].spec for i in plain],
            [drivers[i].state() for i in plain],
            [orders[i] for i in plain],
            dt_s,
        )
        for i, st in zip(plain, got, strict=True):
            drv = drivers[i]
            assert isinstance(drv, SimulatedVehicle)
            drv._state = st  # what its apply would have set
            stepped[i] = st
    out: list[UAVState] = []
    for i, (d, cmd, target) in enumerate(zip(drivers, orders, targets, strict=True)):
        st_i = stepped.get(i)
        out.append(st_i if st_i is not None else d.apply(cmd, target, t_s, dt_s))
    return out
