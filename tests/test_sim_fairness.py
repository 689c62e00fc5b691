"""Fair pop-ups: appearance times checked by simulation so no UAV is too close to escape."""

from __future__ import annotations

from shapely.geometry import Point

from uavfleet import api
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim.fairness import fair_popups, turn_away_m
from uavfleet.world import UAVSpec, VehicleKind


def closest_at_appearance(s):  # type: ignore[no-untyped-def]
    """min over pop-ups of (distance of the nearest UAV at appears_s - what it needs)."""
    tr = api.simulate(s)
    specs = {u.id: u for u in s.uavs}
    worst = float("inf")
    for p in s.popups:
        if p.appears_s > tr.times[-1]:
            continue
        k = tr.at(p.appears_s)
        for j, uid in enumerate(tr.uav_ids):
            if tr.alive[k, j]:
                d = p.shape_at(p.appears_s).distance(Point(tr.states[k, j, :2]))
                worst = min(worst, d - turn_away_m(specs[uid], s.margin_m, s.sim.dt_s))
    return worst, tr


def test_turn_away_distance_by_kind():
    fw = UAVSpec("a", (0, 0), 0.0, 10.0, max_turn_rate_rad_s=1.0)
    mr = UAVSpec("b", (0, 0), 0.0, 10.0, kind=VehicleKind.MULTIROTOR, max_accel_mps2=5.0)
    assert turn_away_m(fw, 2.0, 0.1) == 2 * 10.0 + 2.0 + 1.0
    assert turn_away_m(mr, 2.0, 0.1) == 10.0 + 2.0 + 1.0


def test_a_popup_on_a_uavs_way_is_moved_and_the_intrusion_disappears():
    # seed 23, multirotors: threat1 appears at 4.3 s within 2 m of uav2 (an intrusion)
    s = generate_scenario(5, 10, 8, 3, seed=23, moving_fraction=0.34, kind="multirotor")
    before, tr0 = closest_at_appearance(s)
    assert before < 0 and tr0.summary["obstacle_intrusions"] >= 1
    fair = fair_popups(s, seed=23)
    assert fair == fair_popups(s, seed=23)  # deterministic
    assert [p.id for p in fair.popups] == [p.id for p in s.popups]
    assert [p.polygon for p in fair.popups] == [p.polygon for p in s.popups]
    after, tr = closest_at_appearance(fair)
    assert after >= 0
    assert tr.summary["obstacle_intrusions"] == 0 and tr.summary["mission_completed"]


def test_already_fair_popups_keep_their_times():
    s = generate_scenario(5, 10, 8, 3, seed=21, moving_fraction=0.34, kind="multirotor")
    assert closest_at_appearance(s)[0] >= 0
    assert fair_popups(s) == s
