"""The JSBSim fixed-wing: trimmed level flight, our autopilot loops, the kinematic step
interface, a turn radius from the aircraft, a kilometre-scale flyable path flown within a
stated cross-track bound, and determinism."""

from __future__ import annotations

import itertools
import math
import random

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from shapely.geometry import LineString, Polygon

from uavfleet.errors import InputError
from uavfleet.planning.flyable import FlyablePlanner
from uavfleet.vehicles.arc_guidance import ArcTracker, fly_path, project
from uavfleet.vehicles.jsbsim_model import JSBSimAircraft, JSBSimDriver
from uavfleet.world import Command

SPEED = 50.0
RESERVE = 1.2  # the planner's radius: 20 % above the aircraft's level-turn radius at 30° bank
# two blocks of a few hundred metres, margin 100 m (the scale a light aircraft needs)
BLOCKS = [
    [(1500.0, -900.0), (2300.0, -900.0), (2300.0, 500.0), (1500.0, 500.0)],
    [(3300.0, -200.0), (4000.0, -200.0), (4000.0, 1600.0), (3300.0, 1600.0)],
]


def _fly(heading: float, guidance_dt: float = 0.1) -> tuple[list, float, JSBSimAircraft, object]:
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), heading, SPEED, 1000.0)
    radius = RESERVE * ac.turn_radius_m
    planner = FlyablePlanner(BLOCKS, margin_m=100.0, turn_radius_m=radius)
    st = ac.state
    res = planner.plan(st.position, st.heading_rad, (5500.0, 300.0))
    assert res.ok, res.reason
    spec = ac.spec
    tracker = ArcTracker.start(res.path, spec, radius, lookahead_radii=0.5, lead_s=0.5)
    states, tracker = fly_path(tracker, spec, st, lambda s, c, dt: ac.step(c, dt), guidance_dt)
    assert tracker.done
    return states, radius, ac, res


def test_trimmed_level_flight_holds_altitude_speed_and_heading() -> None:
    ac = JSBSimAircraft("a", "c172x", (100.0, -50.0), math.radians(30.0), SPEED, 1000.0)
    s0 = ac.state
    assert s0.position == pytest.approx((100.0, -50.0), abs=0.5)
    assert s0.heading_rad == pytest.approx(math.radians(30.0), abs=0.01)
    for _ in range(30):
        s = ac.step(Command(0.0, SPEED), 1.0)
    assert abs(ac.altitude_m - 1000.0) < 10.0
    assert abs(ac.airspeed_mps - SPEED) < 1.5
    assert s.heading_rad == pytest.approx(math.radians(30.0), abs=0.03)
    assert s.t_s == pytest.approx(30.0)
    # straight along the heading: 30 s at ~50 m/s
    d = math.hypot(s.position[0] - 100.0, s.position[1] + 50.0)
    assert d == pytest.approx(30 * SPEED, rel=0.03)


def test_turn_radius_comes_from_speed_and_bank_limit() -> None:
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.0, SPEED, 1000.0, bank_authority_deg=40.0)
    r = ac.turn_radius_m
    assert r == pytest.approx(SPEED**2 / (9.80665 * math.tan(math.radians(30.0))))
    spec = ac.spec
    assert spec.min_turn_radius_m == pytest.approx(r)
    # commanding more than the limit: the bank is clipped at the autopilot's authority
    # (40°: 10° beyond the plans' 30° to correct with) and the flown circle is close to
    # that bank's level-turn radius (within 10 %: roll-in, speed and altitude wander)
    r_auth = SPEED**2 / (9.80665 * math.tan(math.radians(40.0)))
    pts = []
    for i in range(90):
        s = ac.step(Command(1.0, SPEED), 1.0)  # 1 rad/s left: far beyond the limit
        if i >= 15:
            pts.append(s.position)
            assert abs(math.degrees(ac.bank_rad)) <= 41.0
    xs, ys = zip(*pts, strict=True)
    # fit a circle through the samples (algebraic least squares)
    a = np.column_stack([xs, ys, np.ones(len(xs))])
    b = -(np.array(xs) ** 2 + np.array(ys) ** 2)
    cx, cy, c = np.linalg.lstsq(a, b, rcond=None)[0]
    radius = math.sqrt(cx * cx / 4 + cy * cy / 4 - c)
    assert radius == pytest.approx(r_auth, rel=0.1)
    assert ac.bank_rad < 0.0  # a left turn banks left (JSBSim: right wing up)


def test_flies_a_kilometre_flyable_path_within_the_cross_track_bound() -> None:
    states, radius, _, res = _fly(0.6)
    path = res.path
    # the cross-track error along the whole flight: within 5 % of the turn radius
    s = 0.0
    worst = 0.0
    for st in states:
        pr = project(path, st.position, s - 50.0, s + 4 * radius + 400.0)
        s = max(s, pr.s)
        worst = max(worst, abs(pr.cross_track_m))
    print(f"cross-track max {worst:.1f} m, radius {radius:.0f} m")
    assert worst <= 0.05 * radius, worst
    # and so the flown track keeps most of the 100 m margin (here: at least 100 - 5 % R)
    track = LineString([st.position for st in states])
    clearance = min(track.distance(Polygon(b)) for b in BLOCKS)
    assert clearance >= 100.0 - 0.05 * radius
    end = states[-1].position
    assert math.hypot(end[0] - 5500.0, end[1] - 300.0) < 0.05 * radius + SPEED * 0.1


def test_same_inputs_same_track() -> None:
    def run() -> list[tuple[float, float, float]]:
        ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.2, SPEED, 800.0)
        out = []
        for i in range(40):
            s = ac.step(Command(0.08 if i < 20 else -0.05, SPEED), 0.5)
            out.append((s.position[0], s.position[1], s.heading_rad))
        return out

    assert run() == run()


def test_last_sweep_holds_every_fdm_step_of_the_tick() -> None:
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.0, SPEED, 1000.0)
    before = ac.state.position
    after = ac.step(Command(0.05, SPEED), 0.5)
    sw = ac.last_sweep
    assert len(sw) == 61  # 0.5 s at 120 Hz, and the start
    assert sw[0] == pytest.approx(before)
    assert sw[-1] == pytest.approx(after.position)
    steps = [math.dist(a, b) for a, b in itertools.pairwise(sw)]
    assert all(abs(d - SPEED / 120.0) < 0.05 for d in steps)


def test_writes_no_files(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The c172x definition asks JSBSim for a CSV log in the working directory: disabled."""
    monkeypatch.chdir(tmp_path)
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.0, SPEED, 1000.0)
    for _ in range(5):
        ac.step(Command(0.0, SPEED), 1.0)
    del ac
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments_are_input_errors() -> None:
    with pytest.raises(InputError, match="max_bank_deg"):
        JSBSimAircraft(max_bank_deg=80.0)
    with pytest.raises(InputError, match="aircraft"):
        JSBSimAircraft(aircraft="no_such_aircraft")
    with pytest.raises(InputError, match="autopilot_hz"):
        JSBSimAircraft(fdm_hz=120.0, autopilot_hz=50.0)
    with pytest.raises(InputError, match="bank_authority_deg"):
        JSBSimAircraft(bank_authority_deg=20.0)


def test_without_authority_the_bank_stays_at_the_turn_radius_limit() -> None:
    """The default (the MAVLink vehicle's): commanding more than the limit banks 30°."""
    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.0, SPEED, 1000.0)
    for _ in range(15):
        ac.step(Command(1.0, SPEED), 1.0)
    assert 28.0 <= abs(math.degrees(ac.bank_rad)) <= 31.0


@pytest.mark.parametrize(("aircraft", "speed"), [("J3Cub", 30.0), ("c172p", 50.0)])
def test_other_light_aircraft_hold_a_turn_and_level_off(aircraft: str, speed: float) -> None:
    ac = JSBSimAircraft("a", aircraft, (0.0, 0.0), 0.0, speed, 600.0)
    w = ac.spec.max_turn_rate_rad_s
    h = ac.state.heading_rad
    turned = 0.0
    for _ in range(20):
        s = ac.step(Command(w, speed), 1.0)
        turned += (s.heading_rad - h + math.pi) % (2 * math.pi) - math.pi
        h = s.heading_rad
    # 20 s at the limit: most of w * 20 s (less the roll-in), to the left, and not more
    assert 0.85 * w * 20.0 < turned < 1.02 * w * 20.0
    for _ in range(20):
        ac.step(Command(0.0, speed), 1.0)
    assert abs(math.degrees(ac.bank_rad)) < 2.0
    assert abs(ac.altitude_m - 600.0) < 15.0
    assert abs(ac.airspeed_mps - speed) < 1.5


def test_driver_looks_like_the_simulated_vehicle() -> None:
    from uavfleet.sim.vehicles import SimulatedVehicle

    ac = JSBSimAircraft("a", "c172x", (0.0, 0.0), 0.0, SPEED, 1000.0)
    drv = JSBSimDriver(ac)
    kin = SimulatedVehicle(drv.spec)
    for name in ("state", "apply"):
        assert callable(getattr(drv, name)) and callable(getattr(kin, name))
    s0 = drv.state()
    s1 = drv.apply(Command(0.0, SPEED), None, 10.0, 1.0)
    k1 = kin.apply(Command(0.0, SPEED), None, 10.0, 1.0)
    assert s1.t_s == pytest.approx(11.0)
    # straight and level for a second: both vehicles cover about the same ground
    assert math.dist(s0.position, s1.position) == pytest.approx(
        math.dist(s0.position, k1.position), rel=0.02
    )


def _tracking_flight(aircraft: str, speed: float, seed: int) -> tuple[float, float, float]:
    """Fly a planned path of arcs at the aircraft's own turn radius R (the radius the
    simulator plans it with) with the simulator's follower (its lead, lookahead and bank
    authority) at 5 Hz: the largest cross-track error (m) on arcs, on lines, and R."""
    from uavfleet.planning.dubins import Arc
    from uavfleet.sim.flyable import ArcFollower

    rng = random.Random(seed)
    ac = JSBSimAircraft(
        "a", aircraft, (0.0, 0.0), rng.uniform(-3, 3), speed, 1000.0, bank_authority_deg=40.0
    )
    r = ac.turn_radius_m
    blocks = []
    for i in range(4):
        cx, cy = (i + 1) * 5 * r, rng.uniform(-2, 2) * r
        blocks.append([(cx - r, cy - r), (cx + r, cy - r), (cx + r, cy + r), (cx - r, cy + r)])
    spec = ac.spec
    st = ac.state
    res = FlyablePlanner(blocks, margin_m=r / 3, turn_radius_m=r).plan(
        st.position, st.heading_rad, (25 * r, rng.uniform(-3, 3) * r)
    )
    assert res.ok, res.reason
    f = ArcFollower.start(res.path, spec)
    worst = {True: 0.0, False: 0.0}
    for _ in range(int(1.5 * res.path.length / (speed * 0.2)) + 100):
        pr = f.tracker.locate(st.position)
        i, _ = res.path.locate(pr.s)
        on_arc = isinstance(res.path.segments[i], Arc)
        worst[on_arc] = max(worst[on_arc], abs(pr.cross_track_m))
        f, cmd, _ = f.command(spec, st, 0.2)
        if f.done:
            break
        st = ac.step(cmd, 0.2)
    assert f.done
    return worst[True], worst[False], r


@pytest.mark.parametrize(
    ("aircraft", "speed", "seed"), [("c172x", 45.0, 1), ("c172p", 47.5, 6), ("J3Cub", 30.0, 6)]
)
def test_each_aircraft_keeps_its_tracking_bound_on_plans_at_its_turn_radius(
    aircraft: str, speed: float, seed: int
) -> None:
    """The bound its plans are kept beyond the margin by (``tracking_r`` turn radii) holds
    on arcs and on lines, the start turn from wings level included (the worst case)."""
    from uavfleet.vehicles.aircraft import AIRCRAFT

    arc, line, r = _tracking_flight(aircraft, speed, seed)
    bound = AIRCRAFT[aircraft].tracking_r * r
    print(f"{aircraft}: cross-track on arcs {arc / r:.3f} R, on lines {line / r:.3f} R")
    assert arc <= bound and line <= bound
    assert arc > 0.2 * bound  # the measurement sees the roll-in: the bound is not vacuous
