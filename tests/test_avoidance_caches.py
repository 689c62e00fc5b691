"""The potential-field avoider's caches never change a decision: a long-lived avoider,
whose obstacle tables are found by the views' identity or by what they hold (a pop-up is a
new polygon every tick, usually with the same coordinates), decides every situation
exactly as a fresh avoider does, including when views say almost the same (same polygon
but another velocity or known flag, a hole, a vertex moved by one ulp, a zero's sign), one
call each and batched (where situations seeing the same polygon with other velocities or
flags must not share one obstacle table)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from uavfleet.avoidance.base import Neighbour, ObstacleView, Situation
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.world import Command, UAVSpec, UAVState, VehicleKind


def _spec(kind: VehicleKind) -> UAVSpec:
    if kind is VehicleKind.FIXED_WING:
        return UAVSpec("me", (0.0, 0.0), 0.0, 10.0, kind, math.radians(40.0))
    return UAVSpec("me", (0.0, 0.0), 0.0, 5.0, kind, math.radians(180.0), 2.0)


def _variants(rng: np.random.Generator) -> list[Polygon]:
    """A polygon ahead and look-alikes: rebuilt from its coordinates, shifted by one ulp,
    with a hole, with the same vertices in another order (another start vertex)."""
    cx, cy = float(rng.uniform(4.0, 14.0)), float(rng.uniform(-4.0, 4.0))
    w, h = rng.uniform(2.0, 8.0, 2)
    pts = [(cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2), (cx + w / 2, cy + h / 2)]
    pts.append((cx - w / 2, cy + h / 2))
    base = Polygon(pts)
    bumped = [(math.nextafter(pts[0][0], math.inf), pts[0][1]), *pts[1:]]
    hole = [(cx - w / 4, cy - h / 4), (cx + w / 4, cy - h / 4), (cx, cy + h / 4)]
    return [
        base,
        Polygon(list(base.exterior.coords)),
        Polygon(bumped),
        Polygon(pts, [hole]),
        Polygon([*pts[1:], pts[0]]),
    ]


def _situations(seed: int, kind: VehicleKind) -> list[Situation]:
    rng = np.random.default_rng(seed)
    spec = _spec(kind)
    polys = _variants(rng)
    out = []
    for _ in range(40):
        poly = polys[int(rng.integers(len(polys)))]
        # a new polygon object most of the time, as the simulator's pop-ups are
        if rng.random() < 0.7:
            poly = Polygon(poly.exterior.coords, [r.coords for r in poly.interiors])
        vx = float(rng.choice([0.0, -0.0, 1.5, -2.0]))
        view = ObstacleView("pop", poly, (vx, 0.0), known=bool(rng.random() < 0.3))
        views: tuple[ObstacleView, ...] = (view,)
        if rng.random() < 0.4:
            views = (view, ObstacleView("far", polys[0], (0.0, 0.0), known=True))
        nbs = tuple(
            Neighbour(f"n{j}", tuple(rng.uniform(-15.0, 15.0, 2)), tuple(rng.uniform(-3, 3, 2)))
            for j in range(int(rng.integers(0, 3)))
        )
        state = UAVState("me", 0.0, (0.0, 0.0), float(rng.uniform(-0.3, 0.3)), spec.speed_mps)
        out.append(
            Situation(
                state=state,
                spec=spec,
                waypoint=(40.0, float(rng.uniform(-5.0, 5.0))),
                obstacles=views,
                neighbours=nbs,  # type: ignore[arg-type]
                margin_m=1.0,
            )
        )
    return out


def _identical(a: Command, b: Command) -> None:
    assert (a.turn_rate_rad_s, a.speed_mps) == (b.turn_rate_rad_s, b.speed_mps)
    assert a.preview == b.preview


@pytest.mark.parametrize("kind", [VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING])
@pytest.mark.parametrize("seed", range(4))
def test_a_long_lived_avoider_decides_as_a_fresh_one(seed: int, kind: VehicleKind) -> None:
    sits = _situations(seed, kind)
    one, many = PotentialFieldAvoider(), PotentialFieldAvoider()
    turned = 0
    for sit in sits:
        fresh = PotentialFieldAvoider().command(sit)
        _identical(one.command(sit), fresh)
        (got,) = many.command_many([sit])
        _identical(got, fresh)
        turned += fresh.turn_rate_rad_s != 0.0
    assert turned >= 5  # the obstacles are in the way: the tables matter
    # and all of them in one batch, against the fresh decisions
    for sit, got in zip(sits, many.command_many(sits), strict=True):
        _identical(got, PotentialFieldAvoider().command(sit))
    # batches of a few, overlapping, again and again (the joined tables are cached too)
    rng = np.random.default_rng(seed)
    for _ in range(30):
        part = [sits[int(i)] for i in rng.choice(len(sits), int(rng.integers(2, 6)))]
        for sit, got in zip(part, many.command_many(part), strict=True):
            _identical(got, PotentialFieldAvoider().command(sit))


def test_views_saying_the_same_share_one_table_and_others_do_not() -> None:
    av = PotentialFieldAvoider()
    square = [(5.0, -2.0), (9.0, -2.0), (9.0, 2.0), (5.0, 2.0)]

    def table(poly: Polygon, v: tuple[float, float] = (0.0, 0.0), known: bool = False):
        return av._obstacle_table((ObstacleView("p", poly, v, known),))

    e, ob = table(Polygon(square))
    e2, ob2 = table(Polygon(square))  # a new polygon, same coordinates: the same arrays
    assert e2 is e and ob2 is ob
    e3, ob3 = table(Polygon(square), (1.0, 0.0))  # same edges, another velocity
    assert e3 is e and ob3 is not ob and ob3[0, 6] == 1.0
    _, ob4 = table(Polygon(square), known=True)
    assert ob4 is not ob and ob4[0, 8] == 1.0
    e5, _ = table(Polygon([(x + 1.0, y) for x, y in square]))  # moved: new edges
    assert e5 is not e and e5[0, 0] == e[0, 0] + 1.0


def test_an_empty_polygon_is_no_obstacle_like_in_the_reference() -> None:
    from uavfleet.avoidance.potential_field_reference import ReferencePotentialFieldAvoider

    spec = _spec(VehicleKind.MULTIROTOR)
    av = PotentialFieldAvoider()
    for _ in range(2):  # the second time from the caches
        sit = Situation(
            state=UAVState("me", 0.0, (0.0, 0.0), 0.0, 5.0),
            spec=spec,
            waypoint=(40.0, 0.0),
            obstacles=(ObstacleView("gone", Polygon()),),
            neighbours=(Neighbour("n", (6.0, 0.5), (-5.0, 0.0)),),
            margin_m=1.0,
        )
        ref = ReferencePotentialFieldAvoider().command(sit)
        got = av.command(sit)
        (batched,) = av.command_many([sit])
        _identical(got, batched)
        assert math.isclose(got.turn_rate_rad_s, ref.turn_rate_rad_s, rel_tol=1e-9)
        assert np.allclose(got.preview, ref.preview, rtol=1e-9, atol=1e-9)
