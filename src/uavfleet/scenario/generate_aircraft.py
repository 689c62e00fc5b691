"""Random missions for JSBSim light aircraft: :func:`~uavfleet.scenario.generate.generate_scenario`
scaled to the aircraft (kilometres), every UAV ``dynamics: jsbsim``.

The scale follows the aircraft's turn radius ``R = V² / (g tan 30°)`` (m): obstacles about
``2 R`` across, free corridors of ``1.5 R`` between inflated obstacles (room to turn), a margin
of ``R / 3``, check points counted within ``R / 4``, UAVs kept ``R / 3`` apart, and the
potential field's reach and horizon stretched to match.
"""

from __future__ import annotations

import dataclasses
import math

from uavfleet.scenario.generate import generate_scenario
from uavfleet.scenario.validate import validate_scenario
from uavfleet.vehicles.aircraft import AIRCRAFT, turn_radius_m, turn_rate_rad_s
from uavfleet.world import AvoidanceConfig, Dynamics, Scenario, SimConfig


def generate_aircraft_scenario(
    seed: int,
    *,
    uavs: int = 3,
    tasks: int = 6,
    obstacles: int = 12,
    aircraft: str = "c172x",
    speed_mps: float | None = None,
) -> Scenario:
    """A seeded mission for ``uavs`` JSBSim ``aircraft`` at ``speed_mps`` (m/s; default
    the middle of the aircraft's range), ``tasks`` check points and ``obstacles`` zones;
    same arguments, same scenario."""
    t = AIRCRAFT[aircraft]
    v = 0.5 * (t.min_speed_mps + t.max_speed_mps) if speed_mps is None else speed_mps
    r = turn_radius_m(v)
    margin = round(r / 3.0, 1)
    sim = SimConfig(
        dt_s=0.2,
        t_max_s=3000.0,
        task_radius_m=round(r / 4.0, 1),
        separation_m=margin,
        sensor_range_m=4 * r,
        stall_timeout_s=600.0,
    )
    base = generate_scenario(
        uavs,
        tasks,
        obstacles,
        0,
        seed,
        margin=margin,
        speed_mps=v,
        max_turn_rate_dps=math.degrees(turn_rate_rad_s(v)),
        obstacle_size_m=2 * r,
        corridor_m=1.5 * r,
        name=f"aircraft-{aircraft}-u{uavs}-t{tasks}-o{obstacles}-s{seed}",
        sim=sim,
    )
    specs = tuple(
        dataclasses.replace(u, dynamics=Dynamics.JSBSIM, aircraft=aircraft) for u in base.uavs
    )
    s = dataclasses.replace(
        base,
        uavs=specs,
        avoidance=AvoidanceConfig(horizon_s=6.0, influence_m=1.5 * r),
    )
    return validate_scenario(s, source="generated scenario")
