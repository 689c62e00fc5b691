"""The holding circle's distance screens (:func:`uavfleet.sim.hold_screen.surely_clear`,
:func:`~uavfleet.sim.hold_screen.surely_blocked`) against the verifier they stand in for:
neither overrules it, so the holding circles chosen are the verifier's own, on random
maps and poses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from uavfleet.planning.dubins import Arc, FlyablePath, Line
from uavfleet.sim.flyable import (
    HOLD_RADII,
    HOLD_RUNOUTS,
    FlyablePlans,
    planning_reserve_m,
    surely_blocked,
    surely_clear,
)
from uavfleet.world import UAVSpec


def _circles(r0: float, p: tuple[float, float], h: float) -> list[Arc]:
    """The candidate holding circles tangent to the pose, in the order they are tried."""
    out = []
    for k in HOLD_RADII:
        r = k * r0
        for side in (1.0, -1.0):
            cx = p[0] - side * r * math.sin(h)
            cy = p[1] + side * r * math.cos(h)
            out.append(Arc((cx, cy), r, math.atan2(p[1] - cy, p[0] - cx), side * 2.0 * math.pi))
    return out


def _hold_by_verifier(plans: FlyablePlans, spec: UAVSpec, p: tuple[float, float], h: float):  # type: ignore[no-untyped-def]
    """The oracle: :meth:`FlyablePlans.hold` asking the verifier for every candidate."""
    r0 = spec.min_turn_radius_m
    v = plans.planner(r0, planning_reserve_m(spec)).verifier
    for arc in _circles(r0, p, h):
        if v.segment_clear(arc):
            return FlyablePath((arc,))
    for d in HOLD_RUNOUTS:  # every run-out length (the shipped one stops at the first blocked)
        end = (p[0] + d * r0 * math.cos(h), p[1] + d * r0 * math.sin(h))
        run = Line((float(p[0]), float(p[1])), end)
        if not v.segment_clear(run):
            continue
        for arc in _circles(r0, end, h):
            if v.segment_clear(arc):
                return FlyablePath((run, arc))
    return None


@pytest.mark.parametrize("seed", range(6))
def test_holding_circles_screened_by_distance_are_the_verifiers(seed: int) -> None:
    rng = np.random.default_rng(seed)
    speed = float(rng.uniform(2, 15))
    spec = UAVSpec("u", (0.0, 0.0), 0.0, speed, max_turn_rate_rad_s=float(rng.uniform(0.2, 1.0)))
    r0 = spec.min_turn_radius_m
    field = 12 * r0
    obstacles = {}
    for i in range(int(rng.integers(3, 20))):
        cx, cy = rng.uniform(0, field, 2)
        w, h = rng.uniform(0.2, 3, 2) * r0
        obstacles[f"o{i}"] = Polygon([(cx, cy), (cx + w, cy), (cx + w, cy + h), (cx, cy + h)])
    margin = float(rng.choice([0.0, 0.5, 3.0]))
    plans = FlyablePlans(obstacles, margin)
    v = plans.planner(r0, planning_reserve_m(spec)).verifier
    sure = found = refused = blocked = 0
    for _ in range(150):
        p = (float(rng.uniform(0, field)), float(rng.uniform(0, field)))
        h = float(rng.uniform(-math.pi, math.pi))
        got = plans.hold(spec, p, h)
        want = _hold_by_verifier(plans, spec, p, h)
        assert got == want
        found += got is not None
        for k in HOLD_RADII:  # the screen never overrules a refusal
            arc = Arc(p, k * r0, h, float(rng.choice([-1.0, 1.0])) * 2.0 * math.pi)
            if surely_clear(v, arc):
                sure += 1
                assert v.segment_clear(arc) and not surely_blocked(v, arc)
            elif not v.segment_clear(arc):
                refused += 1
                blocked += surely_blocked(v, arc)
            else:  # the screen never refuses a circle the verifier finds clear
                assert not surely_blocked(v, arc)
    assert found and refused  # both outcomes met
    assert margin <= 1e-3 or (sure and blocked)  # the screens decided some circles
