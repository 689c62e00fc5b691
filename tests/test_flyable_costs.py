"""The fixed-wings' cost oracle (sim/flyable_costs.py): the closed-form turn against the
planner's own start turns, never below the polyline, never above a flyable plan, equal to
the flyable planner's plan where it claims exactness, and wired in by default."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet import api
from uavfleet.assignment.costs import PlannerCosts
from uavfleet.planning.dubins import Line, path_from, start_turn
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.components import build, make_costs
from uavfleet.sim.engine import Simulator
from uavfleet.sim.flyable import FlyablePlans
from uavfleet.sim.flyable_costs import FlyableCosts, dubins_to_point
from uavfleet.world import UAVSpec, VehicleKind

coord = st.floats(-50.0, 50.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coord, coord, st.floats(-math.pi, math.pi), st.floats(0.5, 20.0), coord, coord)
def test_turn_to_a_point_is_the_planners_shorter_start_turn(
    x: float, y: float, h: float, r: float, gx: float, gy: float
) -> None:
    got = float(dubins_to_point((x, y), h, r, np.array([[gx, gy]]))[0])
    sides = [start_turn((x, y), h, r, d, (gx, gy)) for d in (1.0, -1.0)]
    if any(s is None for s in sides):
        assert got == 0.0  # inside a turning circle: no claim
        return
    lengths = [path_from([a, Line(p, (gx, gy))]).length for a, p in sides]  # type: ignore[misc]
    assert got == pytest.approx(min(lengths), rel=1e-9, abs=1e-9)
    assert got >= math.hypot(gx - x, gy - y) - 1e-9


def _scenario(seed: int):  # a dense generated fixed-wing map (turn radius ~7 m)
    return generate_scenario(4, 12, 14, 0, seed, margin=2.0)


@pytest.mark.parametrize("seed", range(4))
def test_never_below_the_polyline_never_above_the_plan_exact_where_claimed(seed: int) -> None:
    sc = _scenario(seed)
    planner = api.make_planner(sc)
    base = PlannerCosts(planner)
    plans = FlyablePlans.of(sc)
    oracle = FlyableCosts(PlannerCosts(planner), plans)
    rng = np.random.default_rng(seed)
    goals = [t.position for t in sc.tasks]
    exact = 0
    for u in sc.uavs:
        for _ in range(3):
            h = float(rng.uniform(-math.pi, math.pi))
            oracle.observe_poses({u.position: (u, h)})
            got = oracle.costs([u.position], goals)[0]
            poly = base.costs([u.position], goals)[0]
            assert np.all((got >= poly) | ~np.isfinite(poly))
            assert np.array_equal(np.isfinite(got), np.isfinite(poly))
            for j, g in enumerate(goals):
                value, is_exact = oracle.leg(u, u.position, h, g)
                assert value == got[j]
                res = plans.plan(u, u.position, h, g)
                if res.ok:  # admissible: no flyable plan is shorter, up to the polyline
                    # itself (exact fans circumscribed about the margin: a verified plan may
                    # undercut its lower bound by ~1e-6 relative, see test_flyable)
                    assert value <= max(res.length, res.lower_bound) * (1 + 1e-12)
                if is_exact:
                    exact += 1
                    assert res.ok and value == pytest.approx(res.length, rel=1e-9, abs=1e-6)
    assert exact > 0  # the claim is made (and so checked) somewhere


def test_some_legs_cost_more_than_their_polyline() -> None:
    """A task right behind the aircraft: the polyline says its distance, the turn more."""
    sc = _scenario(0)
    planner = api.make_planner(sc)
    oracle = FlyableCosts(PlannerCosts(planner), FlyablePlans.of(sc))
    u = sc.uavs[0]
    r = u.min_turn_radius_m
    goal = (
        u.position[0] - 3 * r * math.cos(u.heading_rad),
        u.position[1] - 3 * r * math.sin(u.heading_rad),
    )
    poly = float(PlannerCosts(planner).costs([u.position], [goal])[0, 0])
    oracle.observe_poses({u.position: (u, u.heading_rad)})
    got = float(oracle.costs([u.position], [goal])[0, 0])
    assert math.isfinite(poly) and got > poly + r
    oracle.observe_poses({})  # no pose, no correction
    assert float(oracle.costs([u.position], [goal])[0, 0]) == poly


def test_wired_by_default_with_flyable_fixed_wings_only() -> None:
    sc = _scenario(1)
    planner = api.make_planner(sc)
    assert isinstance(make_costs(sc, planner), FlyableCosts)
    off = dataclasses.replace(sc, planning=dataclasses.replace(sc.planning, flyable=False))
    assert isinstance(make_costs(off, planner), PlannerCosts)
    rotors = dataclasses.replace(
        sc,
        uavs=tuple(
            UAVSpec(u.id, u.position, u.heading_rad, u.speed_mps, VehicleKind.MULTIROTOR)
            for u in sc.uavs
        ),
    )
    assert isinstance(make_costs(rotors, planner), PlannerCosts)
    assert isinstance(build(sc, 0).costs, FlyableCosts)


def test_the_simulator_tells_the_oracle_the_fixed_wings_poses() -> None:
    sc = _scenario(2)
    sim = Simulator(sc)
    assert isinstance(sim.costs, FlyableCosts)
    seen: list[dict] = []
    inner = sim.costs.observe_poses

    def spy(poses):  # type: ignore[no-untyped-def]
        seen.append(dict(poses))
        inner(poses)

    sim.costs.observe_poses = spy  # type: ignore[method-assign]
    tr = sim.run()
    assert tr.summary["mission_completed"] is True
    assert seen and all(len(p) == len(sc.uavs) for p in seen[:1])
    first = seen[0]
    for u in sc.uavs:
        spec, heading = first[u.position]
        assert spec.id == u.id and heading == pytest.approx(u.heading_rad)
