"""The compiled potential field in dense scenes (a crowd of neighbours and obstacles at once,
some with holes, some moving, some unknown): its short cuts (a tick proved quiet before any
candidate is built; candidates left unscored once their lower bound is beyond the best
total's tie threshold) change no decision. Each situation is decided by the reference, by
the compiled avoider with and without the short cuts, and batched with a crowd table; the
commands must agree (the reference within 1e-9, the compiled ones bit for bit) and so must
the cost terms."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from uavfleet.avoidance import _pf_kernel as kern
from uavfleet.avoidance.base import Crowd, Neighbour, ObstacleView, Situation
from uavfleet.avoidance.harness import box
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.avoidance.potential_field_reference import ReferencePotentialFieldAvoider
from uavfleet.vehicles.guidance import heading_command
from uavfleet.world import AvoidanceConfig, UAVSpec, UAVState, VehicleKind

REF = ReferencePotentialFieldAvoider()
FAST = PotentialFieldAvoider()
FULL = PotentialFieldAvoider(shortcut=False)
BATCH = PotentialFieldAvoider()
TERMS = ("attraction", "progress", "obstacle", "uav", "hard", "bias")


def _shape(rng: np.random.Generator, cx: float, cy: float, size: float) -> Polygon:
    """A box, a box with a hole or a concave star around (cx, cy)."""
    kind = int(rng.integers(3))
    if kind == 0:
        w, h = rng.uniform(0.3, 1.0, 2) * size
        return box(cx, cy, float(w), float(h))
    if kind == 1:
        outer = box(cx, cy, size, size)
        return Polygon(outer.exterior.coords, [box(cx, cy, size / 3.0, size / 3.0).exterior.coords])
    n = int(rng.integers(5, 9))
    ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
    rad = rng.uniform(0.3, 1.0, n) * size / 2.0
    p = Polygon(
        [(cx + r * math.cos(a), cy + r * math.sin(a)) for a, r in zip(ang, rad, strict=True)]
    )
    return p if p.is_valid and p.area > 1e-3 else box(cx, cy, size / 2.0, size / 2.0)


def dense_scene(seed: int, kind: VehicleKind, crowd: int, obstacles: int) -> list[Situation]:
    """``crowd + 1`` UAVs within a 40 m square (random crossings, or a ring flying inward)
    among ``obstacles`` polygons; one situation per UAV, each seeing all the others."""
    rng = np.random.default_rng(seed)
    fixed = kind is VehicleKind.FIXED_WING
    speed = float(rng.choice([8.0, 12.0] if fixed else [3.0, 5.0]))
    turn = math.radians(float(rng.choice([40.0, 90.0, 180.0])))
    spec = (
        UAVSpec("u", (0.0, 0.0), 0.0, speed, kind, turn)
        if fixed
        else UAVSpec("u", (0.0, 0.0), 0.0, speed, kind, turn, 2.0)
    )
    n = crowd + 1
    ringed = rng.random() < 0.4
    states: list[UAVState] = []
    goals: list[tuple[float, float]] = []
    for i in range(n):
        if ringed:
            a = 2.0 * math.pi * i / n
            r = 20.0
            p = (r * math.cos(a), r * math.sin(a))
            h = a + math.pi + float(rng.normal(0.0, 0.05))
        else:
            p = (float(rng.uniform(-20, 20)), float(rng.uniform(-20, 20)))
            h = float(rng.uniform(-math.pi, math.pi))
        v = speed if fixed else float(rng.choice([0.0, speed, rng.uniform(0.0, speed)]))
        states.append(UAVState(f"u{i}", 0.0, p, h, v))
        goals.append((p[0] + 60.0 * math.cos(h), p[1] + 60.0 * math.sin(h)))
    views = []
    for j in range(obstacles):
        c = (float(rng.uniform(-25, 25)), float(rng.uniform(-25, 25)))
        vel = (0.0, 0.0)
        if rng.random() < 0.3:
            va, vs = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 5.0)
            vel = (float(vs * math.cos(va)), float(vs * math.sin(va)))
        poly = _shape(rng, c[0], c[1], float(rng.uniform(3.0, 15.0)))
        views.append(ObstacleView(f"o{j}", poly, vel, bool(rng.random() < 0.4)))
    cfg = AvoidanceConfig() if rng.random() < 0.6 else AvoidanceConfig(horizon_s=3.0, candidates=7)
    margin = float(rng.choice([0.0, 1.0, 2.0]))
    sits = []
    for i, s in enumerate(states):
        nbs = tuple(
            Neighbour(
                o.id,
                o.position,
                (o.speed_mps * math.cos(o.heading_rad), o.speed_mps * math.sin(o.heading_rad)),
            )
            for j, o in enumerate(states)
            if j != i
        )
        nominal = heading_command(spec, s, goals[i]) if rng.random() < 0.7 else None
        sits.append(
            Situation(
                state=s,
                spec=spec,
                waypoint=goals[i] if rng.random() < 0.95 else None,
                obstacles=tuple(views),
                neighbours=nbs,
                dt_s=0.1,
                margin_m=margin,
                separation_m=2.0,
                config=cfg,
                nominal=nominal,
            )
        )
    return sits


def _table(sits: list[Situation]) -> Crowd:
    """The crowd table of a scene whose every situation sees all the others, in order."""
    rows = []
    for s in sits:
        vel = (
            s.state.speed_mps * math.cos(s.state.heading_rad),
            s.state.speed_mps * math.sin(s.state.heading_rad),
        )
        rows.append((*s.state.position, *vel))
    return Crowd(np.array(rows, dtype=np.float64), np.arange(len(sits), dtype=np.int64))


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def check_scene(sits: list[Situation]) -> Counter[str]:
    """Every decider agrees on every situation of the scene; returns how the short-cut
    avoider decided (for coverage)."""
    how: Counter[str] = Counter()
    batched = BATCH.command_many(sits, _table(sits))
    for sit, b in zip(sits, batched, strict=True):
        a = FAST.command(sit)
        last = FAST._last
        how["quiet" if last is None else "lazy" if isinstance(last, Situation) else "scored"] += 1
        fa = FAST.last_scores
        f = FULL.command(sit)
        ff = FULL.last_scores
        r = REF.command(sit)
        fr = REF.last_scores
        assert a == f == b  # bit for bit: the short cuts and the batch change nothing
        assert _close(a.turn_rate_rad_s, r.turn_rate_rad_s) and _close(a.speed_mps, r.speed_mps)
        np.testing.assert_allclose(np.array(a.preview), np.array(r.preview), rtol=1e-9, atol=1e-9)
        assert (fa is None) == (fr is None)  # the quiet short cut: no scores (not so in FULL)
        if fa is not None and ff is not None and fr is not None:
            for name in TERMS:
                np.testing.assert_array_equal(getattr(fa, name), getattr(ff, name), err_msg=name)
                np.testing.assert_allclose(
                    getattr(fa, name), getattr(fr, name), rtol=1e-9, atol=1e-9, err_msg=name
                )
    return how


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.sampled_from([VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING]),
    crowd=st.integers(1, 24),
    obstacles=st.integers(0, 4),
)
def test_dense_scenes_same_decisions(
    seed: int, kind: VehicleKind, crowd: int, obstacles: int
) -> None:
    check_scene(dense_scene(seed, kind, crowd, obstacles))


@pytest.mark.parametrize("kind", [VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING])
def test_dense_sweep_exercises_the_short_cuts(kind: VehicleKind) -> None:
    """A seeded sweep: the same agreement, and the short cuts are really taken (some
    decisions scored lazily: proved quiet or left candidates unscored) next to fully scored
    ones, so the comparison above is not vacuous."""
    how: Counter[str] = Counter()
    partial = 0
    for seed in range(12):
        sits = dense_scene(seed, kind, 8 + 2 * seed % 17, seed % 4)
        how += check_scene(sits)
        for sit in sits:
            x, _, p, e, ob = FAST._inputs(sit)
            w = p.W.copy()
            if kern.decide(x, w, p.T, e, ob) >= 0 and w[kern.W_PARTIAL] != 0.0:
                partial += 1
    assert how["lazy"] > 0 and how["scored"] > 0, how
    assert partial > 0
