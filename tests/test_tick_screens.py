"""The fleet tick's whole-fleet screens and its vehicle step against their per-UAV oracles: the closeness test
(numpy's nearest other, the band about the distance measured again), the pop-ups near each
UAV (one GEOS call per pop-up) and the safety monitor's pop-up measurements (a distance
bound decides the segments that cannot reach a pop-up), on random fleets and in runs."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from uavfleet import api
from uavfleet.avoidance.base import Neighbour
from uavfleet.geometry import MarginGeometry
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import events as ev
from uavfleet.sim import flight, nearby
from uavfleet.sim.flight import Flight
from uavfleet.sim.safety import SafetyMonitor
from uavfleet.sim.state import dist
from uavfleet.vehicles.fleet_step import step_many
from uavfleet.vehicles.kinematics import step
from uavfleet.world import Command, UAVSpec, UAVState, VehicleKind


@pytest.mark.parametrize("seed", range(8))
def test_the_fleet_closeness_screen_says_what_the_loop_says(seed: int) -> None:
    """Per UAV, "another within r" from the fleet's numpy screen equals the loop over the
    others, also for pairs exactly at r, at r give or take an ulp, and on top of each
    other."""
    rng = np.random.default_rng(seed)
    near_r = 0
    for _ in range(150):
        n = int(rng.integers(2, 60))
        r = float(rng.choice([1.0, 15.0, 37.5]))
        pts = rng.uniform(0, 10 * r * (1 + n // 10), (n, 2))
        if rng.random() < 0.5:
            pts[1] = pts[0] + (r, 0.0)  # exactly at the distance: not closer
        if n > 3 and rng.random() < 0.3:
            pts[3] = pts[2] + (np.nextafter(r, 0.0), 0.0)  # an ulp inside
        if n > 5 and rng.random() < 0.2:
            pts[5] = pts[4]  # on top of each other
        seen = [
            Neighbour(f"u{j}", (float(x), float(y)), (0.0, 0.0)) for j, (x, y) in enumerate(pts)
        ]
        xy = np.array([s.position for s in seen])
        got = Flight._crowded_all(seen, xy, r)
        for i in range(n):
            want = any(dist(o.position, seen[i].position) < r for j, o in enumerate(seen) if j != i)
            assert got[i] == want, (i, n, r)
            near_r += any(
                abs(dist(o.position, seen[i].position) - r) < 1e-6
                for j, o in enumerate(seen)
                if j != i
            )
    assert near_r > 50  # the band about r was exercised


def _polygon(rng: np.random.Generator, spread: float) -> Polygon:
    cx, cy = rng.uniform(0, spread, 2)
    w, h = rng.uniform(2, 15, 2)
    return Polygon([(cx, cy), (cx + w, cy), (cx + w, cy + h), (cx + w / 2, cy + h * 1.5)])


@pytest.mark.parametrize("seed", range(10))
def test_popup_measurements_of_the_fleet_match_one_flown_call_per_uav(seed: int) -> None:
    """With pop-ups (one drifting across the field, one still, one appearing late), the
    fleet's measurement gives the per-UAV calls' events in their order and the same
    counters: intrusions into the pop-ups, breaches of their margin, and episodes that end."""
    rng = np.random.default_rng(100 + seed)
    statics = {f"o{i}": _polygon(rng, 100) for i in range(int(rng.integers(0, 12)))}
    margin = float(rng.choice([0.0, 1.5, 4.0]))
    one = SafetyMonitor(MarginGeometry(statics, margin_m=margin), separation_m=2.0)
    many = SafetyMonitor(MarginGeometry(statics, margin_m=margin), separation_m=2.0)
    n = int(rng.integers(5, 40))
    ids = [f"u{i}" for i in range(n)]
    pos = rng.uniform(0, 100, (n, 2))
    shapes = [_polygon(rng, 80) for _ in range(3)]
    kinds: dict[str, int] = {}
    for k in range(120):
        new = pos + rng.normal(0, 2.5, (n, 2))
        if k % 9 == 0:
            new[0] = pos[0]  # a UAV holding still: a point, not a segment
        t = 0.1 * (k + 1)
        popups = {"p0": shapely.affinity.translate(shapes[0], 0.7 * k - 30, 0.0), "p1": shapes[1]}
        if k > 60:
            popups["p2"] = shapes[2]
        want = []
        for i, u in enumerate(ids):
            want += one.flown(t, u, tuple(map(float, pos[i])), tuple(map(float, new[i])), popups)
        got = many.flown_many(t, ids, pos, new, popups)
        assert [(e.t_s, e.type, e.data) for e in got] == [(e.t_s, e.type, e.data) for e in want]
        for e in want:
            key = f"{e.type}:{str(e.data['obstacle'])[0]}"
            kinds[key] = kinds.get(key, 0) + 1
        pos = new
    for attr in ("intrusions", "breaches", "min_clearance_m"):
        assert getattr(many, attr) == getattr(one, attr), attr
    assert many._breaching == one._breaching and many._intruding == one._intruding
    assert kinds.get(f"{ev.OBSTACLE_INTRUSION}:p", 0) > 0  # pop-ups were entered
    assert margin == 0 or kinds.get(f"{ev.MARGIN_BREACHED}:p", 0) > 0


@pytest.mark.parametrize(("share", "seed"), [(True, 2), (False, 2), (False, 7)])
def test_popups_near_each_uav_are_what_one_distance_per_uav_finds(
    share: bool, seed: int, monkeypatch: Any
) -> None:
    """In runs with pop-ups (shared detections or each UAV its own), the pop-ups near each
    UAV at every tick are those one GEOS distance per UAV and known pop-up finds, in the
    same order; and some ticks had pop-ups near some UAV."""
    s = generate_scenario(12, 24, 10, 8, seed=seed, kind="multirotor")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=40.0, share_detections=share))
    seen = {"ticks": 0, "near": 0}
    popup_ids = {p.id for p in s.popups}

    class Checking(nearby.Nearby):
        def near(self, alive: Any, states: Any, views: Any) -> Any:
            got = super().near(alive, states, views)
            want = self.near_one_by_one(alive, states, views)
            assert [[v.id for v in g] for g in got] == [[v.id for v in w] for w in want]
            assert all(
                a is b for g, w in zip(got, want, strict=True) for a, b in zip(g, w, strict=True)
            )
            seen["ticks"] += 1
            seen["near"] += sum(1 for g in got for v in g if v.id in popup_ids)
            return got

    monkeypatch.setattr(flight, "Nearby", Checking)
    api.simulate(s, seed=1)
    assert seen["ticks"] > 100 and seen["near"] > 0


def _bits(s: UAVState) -> tuple[object, ...]:
    """A state's fields with each float as its bits (tells -0.0 from 0.0)."""
    return (
        s.id,
        s.t_s.hex(),
        s.position[0].hex(),
        s.position[1].hex(),
        s.heading_rad.hex(),
        s.speed_mps.hex(),
        s.alive,
    )


@pytest.mark.parametrize("seed", range(6))
def test_the_fleet_step_is_each_vehicle_step_to_the_bit(seed: int) -> None:
    """The fleet's vectorised step (its tail in arrays: positions, wrapped headings, speeds
    floored at 0) gives each vehicle's own :func:`step` bit for bit, with headings about the
    wrap at ±pi, speeds stopping at 0 and turns that land on the wrap exactly."""
    rng = np.random.default_rng(seed)
    for _ in range(60):
        n = int(rng.integers(1, 70))
        specs, states, cmds = [], [], []
        for i in range(n):
            fixed = rng.random() < 0.5
            kind = VehicleKind.FIXED_WING if fixed else VehicleKind.MULTIROTOR
            top = float(rng.uniform(1, 30))
            lim = math.radians(float(rng.choice([40, 90, 180])))
            specs.append(UAVSpec(f"u{i}", (0.0, 0.0), 0.0, top, kind, lim, 2.0))
            h = float(rng.choice([math.pi - 1e-12, -math.pi, math.pi, rng.uniform(-4, 4)]))
            v = float(rng.choice([0.0, top, 1e-3, rng.uniform(0, top)]))
            pos = tuple(rng.uniform(-1e4, 1e4, 2).tolist())
            states.append(
                UAVState(f"u{i}", float(rng.uniform(0, 99)), pos, h, v, rng.random() > 0.03)
            )
            w = float(rng.choice([0.0, -0.0, 1e-5, rng.normal(0, 1), 10.0, -10.0]))
            cmds.append(Command(w, float(rng.choice([0.0, -1.0, top, rng.uniform(-1, 2 * top)]))))
        dt = float(rng.choice([0.05, 0.1, 0.25]))
        got = step_many(specs, states, cmds, dt)
        want = [step(sp, s, c, dt) for sp, s, c in zip(specs, states, cmds, strict=True)]
        assert [_bits(s) for s in got] == [_bits(s) for s in want]
