"""Fair pop-ups: none appears where a UAV is too close to turn away from it.

A pop-up that appears on top of a UAV, or closer than the UAV can turn or brake, makes an
intrusion nobody could avoid. A generator can keep pop-ups clear of UAV starts and tasks,
but not of where the UAVs happen to fly. :func:`fair_popups` checks that by simulation:
pop-ups are taken in order of appearance; for each, the mission is simulated with the
pop-ups accepted so far, and its appearance time is kept if at that moment every UAV is at
least :func:`turn_away_m` from it, else moved to a later time where that holds (drawn from
a seeded generator), else to 0 s (the pop-up then exists from the start, unknown to the
planner, and the generator's clearance from the starts applies).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from shapely.geometry import Point

from uavfleet.sim.engine import Simulator
from uavfleet.sim.trace import Trace
from uavfleet.world import PopUp, Scenario, UAVSpec, VehicleKind


def turn_away_m(spec: UAVSpec, margin_m: float, dt_s: float) -> float:
    """Distance (m) a UAV needs from a pop-up when it appears to stay out of it: a
    fixed-wing flying straight at it turns away within a turn diameter; a multirotor brakes
    within ``v^2 / (2 a)``; plus the margin and one tick of travel (detection lag)."""
    v = spec.speed_mps
    if spec.kind is VehicleKind.MULTIROTOR:
        need = v * v / (2.0 * spec.max_accel_mps2)
    else:
        need = 2.0 * spec.min_turn_radius_m
    return need + margin_m + v * dt_s


def fair_popups(
    scenario: Scenario,
    *,
    seed: int = 0,
    tries: int = 20,
    progress: Callable[[int, int], None] | None = None,
) -> Scenario:
    """``scenario`` with every pop-up's ``appears_s`` such that no UAV is within
    :func:`turn_away_m` of it at that moment (see the module doc). Deterministic.
    ``progress(checked, total)`` is called after each pop-up's time is settled (a restarted
    pass counts again from the pop-ups it fixed at 0 s).

    A pop-up that no later time suits is fixed at 0 s and the pass starts again with it
    in place (at most once per pop-up), so every accepted time was checked against a
    simulation holding every pop-up that appears before it."""
    if not scenario.popups:
        return scenario
    at_start: set[str] = set()
    while True:
        result, failed = _pass(scenario, at_start, seed, tries, progress)
        if failed is None:
            return result
        at_start.add(failed)


def _pass(
    scenario: Scenario,
    at_start: set[str],
    seed: int,
    tries: int,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[Scenario, str | None]:
    rng = np.random.default_rng(seed)
    specs = {u.id: u for u in scenario.uavs}
    dt = scenario.sim.dt_s
    accepted = [dataclasses.replace(p, appears_s=0.0) for p in scenario.popups if p.id in at_start]
    last_t = 0.0
    rest = sorted(
        (p for p in scenario.popups if p.id not in at_start), key=lambda q: (q.appears_s, q.id)
    )
    for p in rest:
        trace = Simulator(dataclasses.replace(scenario, popups=tuple(accepted))).run()
        t_end = float(trace.times[-1])

        def fair(t: float, p: PopUp = p, trace: Trace = trace) -> bool:
            return _clear_at(trace, p, t, specs, scenario.margin_m, dt)

        draws = [round(float(rng.uniform(last_t, max(last_t, t_end))), 1) for _ in range(tries)]
        t_ok = next((t for t in [p.appears_s, *draws] if last_t <= t <= t_end and fair(t)), None)
        if t_ok is None:
            if p.id in at_start or not fair(0.0):
                t_ok = p.appears_s  # nothing better exists; the run counts any intrusion
            else:
                return scenario, p.id
        accepted.append(dataclasses.replace(p, appears_s=t_ok))
        last_t = max(last_t, t_ok)
        if progress is not None:
            progress(len(accepted), len(scenario.popups))
    order = {p.id: i for i, p in enumerate(scenario.popups)}
    popups = tuple(sorted(accepted, key=lambda q: order[q.id]))
    return dataclasses.replace(scenario, popups=popups), None


def _clear_at(
    trace: Trace, p: PopUp, t: float, specs: dict[str, UAVSpec], margin_m: float, dt: float
) -> bool:
    """Whether every UAV alive at ``t`` in ``trace`` keeps :func:`turn_away_m` from ``p``."""
    k = trace.at(t)
    shape = p.shape_at(t)
    for j, uid in enumerate(trace.uav_ids):
        if trace.alive[k, j]:
            need = turn_away_m(specs[uid], margin_m, dt)
            if shape.distance(Point(trace.states[k, j, :2])) < need:
                return False
    return True


__all__ = ["fair_popups", "turn_away_m"]
