"""Flying in a moving air mass: ground velocity = air velocity + wind.

Frame and units: local east-north plane, metres, seconds, m/s, radians (CCW from east);
a wind is the air's velocity ``(east, north)`` m/s (where it blows *to*).

What the guidance above sees is the motion over the ground (what a satellite navigation
fix gives): a :class:`~uavfleet.world.UAVState` whose ``heading_rad`` is the **course**
over the ground and whose ``speed_mps`` is the **ground speed**. Turn-rate commands are
course rates. The vehicle's autopilot turns them into what the airframe does:

* ``fixed_wing`` (:func:`fixed_wing_step`): the aircraft flies at its airspeed with its
  nose ``crab`` radians off the course, into the wind, so that air velocity plus the
  *estimated* wind (the steady wind) points along the commanded course
  (:func:`air_heading_for_course`); the nose turns at most at the turn-rate limit. Over the
  tick it flies the exact arc of :func:`uavfleet.vehicles.kinematics.step` through the air,
  and the air moves it by the wind actually blowing (steady plus gust) times ``dt``.
* ``multirotor`` (:func:`multirotor_step`): it holds its track and spends airspeed on it:
  the ground speed along the course is the commanded one, limited to what an airspeed of
  ``spec.speed_mps`` can make good against the steady wind
  (:func:`track_speed_limit`); the gust (the wind's deviation from the steady value, which
  the autopilot does not know in advance) displaces it.

Without wind both reduce to the still-air kinematics (the simulator then uses those
unchanged, bit for bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavfleet.vehicles.kinematics import step, wrap_angle
from uavfleet.world import Command, Point, UAVSpec, UAVState, VehicleKind


def cross_wind(course: float, wind: Point) -> float:
    """The wind's component (m/s) to the left of ``course`` (rad)."""
    return math.cos(course) * wind[1] - math.sin(course) * wind[0]


def air_heading_for_course(course: float, airspeed: float, wind: Point) -> float:
    """The heading (rad) whose air velocity plus ``wind`` points along ``course``: the nose
    turned into the crosswind by ``asin(w_cross / airspeed)`` (clipped at 90 degrees when
    the crosswind is as fast as the aircraft).

    >>> round(math.degrees(air_heading_for_course(0.0, 15.0, (0.0, -5.0))), 3)  # wind to the south
    19.471
    """
    s = max(-1.0, min(1.0, cross_wind(course, wind) / airspeed))
    return wrap_angle(course - math.asin(s))


def ground_speed_on_course(course: float, airspeed: float, wind: Point) -> float:
    """Ground speed (m/s) of an aircraft at ``airspeed`` crabbing to hold ``course``:
    ``w_along + sqrt(v^2 - w_cross^2)`` (0 when it cannot make way along it)."""
    along = math.cos(course) * wind[0] + math.sin(course) * wind[1]
    c = cross_wind(course, wind)
    return max(0.0, along + math.sqrt(max(0.0, airspeed * airspeed - c * c)))


def track_speed_limit(course: float, max_airspeed: float, wind: Point) -> float:
    """The fastest ground speed (m/s) along ``course`` with an airspeed of at most
    ``max_airspeed`` in ``wind``: the same expression as :func:`ground_speed_on_course`
    (a multirotor's full airspeed spent on crossing and making way)."""
    return ground_speed_on_course(course, max_airspeed, wind)


@dataclass(frozen=True)
class AirState:
    """What the airframe does in the air: nose heading (rad) and airspeed (m/s)."""

    heading_rad: float
    airspeed_mps: float


def ground_state(state: UAVState, air: AirState, wind: Point) -> UAVState:
    """``state`` with course and ground speed from ``air`` plus ``wind`` (a course is kept
    when the ground speed is 0)."""
    vx = air.airspeed_mps * math.cos(air.heading_rad) + wind[0]
    vy = air.airspeed_mps * math.sin(air.heading_rad) + wind[1]
    v = math.hypot(vx, vy)
    course = math.atan2(vy, vx) if v > 1e-12 else state.heading_rad
    return UAVState(state.id, state.t_s, state.position, course, v, state.alive)


def fixed_wing_step(
    spec: UAVSpec,
    state: UAVState,
    air: AirState,
    command: Command,
    dt_s: float,
    steady: Point,
    actual: Point,
) -> tuple[UAVState, AirState]:
    """One tick of a fixed-wing aircraft in wind (see the module doc): ``state`` is the
    ground state (course, ground speed), ``air`` its nose heading and airspeed;
    ``command.turn_rate_rad_s`` asks for a course rate. ``steady`` is the wind the autopilot
    corrects for, ``actual`` the wind that blows over this tick (m/s). Returns the ground
    and air states ``dt_s`` later."""
    lim = spec.max_turn_rate_rad_s
    w = max(-lim, min(lim, command.turn_rate_rad_s))
    want = air_heading_for_course(state.heading_rad + w * dt_s, spec.speed_mps, steady)
    w_air = max(-lim, min(lim, wrap_angle(want - air.heading_rad) / dt_s))
    through_air = step(
        spec,
        UAVState(state.id, state.t_s, state.position, air.heading_rad, spec.speed_mps),
        Command(w_air, spec.speed_mps),
        dt_s,
    )
    x, y = through_air.position
    moved = UAVState(
        state.id,
        through_air.t_s,
        (x + actual[0] * dt_s, y + actual[1] * dt_s),
        state.heading_rad,
        state.speed_mps,
    )
    new_air = AirState(through_air.heading_rad, spec.speed_mps)
    return ground_state(moved, new_air, steady), new_air


def multirotor_step(
    spec: UAVSpec,
    state: UAVState,
    command: Command,
    dt_s: float,
    steady: Point,
    actual: Point,
) -> UAVState:
    """One tick of a multirotor in wind (see the module doc): the still-air kinematics over
    the ground with the commanded speed limited by :func:`track_speed_limit` on the course
    it turns to, then displaced by the gust ``actual - steady`` (m/s) over ``dt_s``."""
    lim = spec.max_turn_rate_rad_s
    w = max(-lim, min(lim, command.turn_rate_rad_s))
    cap = track_speed_limit(state.heading_rad + w * dt_s, spec.speed_mps, steady)
    nxt = step(spec, state, Command(w, min(command.speed_mps, cap)), dt_s)
    gx, gy = actual[0] - steady[0], actual[1] - steady[1]
    if gx == 0.0 and gy == 0.0:
        return nxt
    x, y = nxt.position
    return UAVState(nxt.id, nxt.t_s, (x + gx * dt_s, y + gy * dt_s), nxt.heading_rad, nxt.speed_mps)


def start_in_wind(spec: UAVSpec, state: UAVState, steady: Point) -> tuple[UAVState, AirState]:
    """The ground and air states of a vehicle starting on ``state.heading_rad`` as its
    course: a fixed-wing already crabbing at its airspeed, a multirotor at its state's
    speed (capped by what it can make good along that course)."""
    if spec.kind is VehicleKind.FIXED_WING:
        psi = air_heading_for_course(state.heading_rad, spec.speed_mps, steady)
        air = AirState(psi, spec.speed_mps)
        g = ground_state(state, air, steady)
        return UAVState(g.id, g.t_s, g.position, state.heading_rad, g.speed_mps, g.alive), air
    cap = track_speed_limit(state.heading_rad, spec.speed_mps, steady)
    v = min(state.speed_mps, cap)
    g = UAVState(state.id, state.t_s, state.position, state.heading_rad, v, state.alive)
    return g, AirState(state.heading_rad, v)
